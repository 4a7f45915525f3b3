"""The frequency-response driver, shared by the period-one response and the period-n branches: the tracing
context, the trace of one branch by continuation through grazing corners, the segments and the clipping
to a window, the located landmarks, and the assembly of a Branch (Floquet and landmarks for its points).
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from .. import __version__
from . import adaptive
from ..analysis import grazing, hbm_step
from ..analysis.continuation import continuation, correct, solve_fixed, unit_tangent
from ..analysis.landmarks import locate, sign_changes, test_values
from ..hbm.problem import HBMProblem
from ..model.equation import jump_levels
from ..results.branch import Branch, BranchPoint, Event, contact_state


class PointInfo:
    """A solution u = (X, omega) with its tangent, extrema and (lazily) its stability.

    ``corner``: the point is the corner of a grazing point that the trace passed (grazing.passage);
    ``tau``: for a point located between two traced points a and b, its chord parameter (0 at a, 1 at b),
    else None.
    """

    __slots__ = ("ctx", "u", "J", "tangent", "X", "omega", "_ext", "corner", "tau", "_stab")

    def __init__(self, ctx, u, J, tangent, tau: float | None = None):
        self.ctx, self.u, self.J, self.tangent = ctx, u, J, tangent
        self.X, self.omega = u[:-1], float(u[-1])
        self._ext = None
        self.corner, self.tau = False, tau
        self._stab = None

    # the extrema are located when first read: the trial points of a landmark's bisection on a multiplier
    # or a fold need none (the same numbers whenever they are located: a function of X alone)
    @property
    def min_x(self) -> float:
        if self._ext is None:
            self._ext = self.ctx.problem.extrema(self.X)
        return self._ext[0]

    @property
    def max_x(self) -> float:
        if self._ext is None:
            self._ext = self.ctx.problem.extrema(self.X)
        return self._ext[1]

    @property
    def stability(self):
        if self._stab is None:
            p = self.ctx.problem
            y0 = p.state(self.X, self.omega)
            # the polish starts at this point's own HBM state: a start carried over from the neighbour
            # can converge onto the neighbouring orbit across a fold (measured: it did)
            self._stab = self.ctx.analyzer.analyze(y0, self.omega, periods=p.period)
        return self._stab

    def point(self, stability: bool = True, R: int | None = None) -> BranchPoint:
        """The BranchPoint of this solution; ``R``: its coefficients padded with zeros to R harmonics (a
        branch whose points have different R stores them all at its highest, adaptive.pad)."""
        X = self.X
        rms = float(np.sqrt(0.5 * np.sum(X[1:] ** 2)))  # Parseval
        if stability:
            st = self.stability
            mu, stable, conv, err = st.multipliers, st.stable, st.polished, st.state_error
        else:
            mu, stable, conv, err = np.full(2, np.nan + 0j), False, False, float("nan")
        X = X.copy() if R is None else adaptive.pad(X, R)
        # the graze distance is computed when it is read (a file is written, the validation asks), not
        # for every point: it locates the orbit's extrema again
        return BranchPoint(self.omega, X, float(X[0]), rms, float(math.hypot(X[0], rms)),
                           self.min_x, self.max_x, mu, stable, contact_state(self.min_x, self.max_x),
                           self.ctx.problem.period, conv, functools.partial(graze_distance, self.ctx.problem, self.X.copy()),
                           err, self.ctx.problem.R)


def analyze_all(ctx, infos):
    """The stability of every point of ``infos`` not yet analysed, in one compiled call (the same numbers as
    each point's own :attr:`PointInfo.stability`: StabilityAnalyzer.analyze_many). The points may have
    different R (frf.adaptive): each one's HBM state is taken with its own problem; the period maps do not
    depend on R (the model and the analyser are the branch's, ``ctx``'s)."""
    todo = [i for i in infos if i._stab is None]
    if not todo:
        return
    ys = np.array([i.ctx.problem.state(i.X, i.omega) for i in todo])
    for info, st in zip(todo, ctx.analyzer.analyze_many(ys, [i.omega for i in todo], periods=ctx.problem.period)):
        info._stab = st


def graze_distance(problem, X) -> float:
    """Smallest distance of an extremum of x (coefficients X) to a switching level of the problem's model."""
    g = grazing.closest_graze(problem, X, problem.model.levels)
    return abs(g[0]) if g is not None else float("nan")


def compiled_corrector(problem):
    """The compiled corrector of the problem (analysis.hbm_step) where it is an HBMProblem, else None: another
    problem is corrected through its residual_u."""
    return hbm_step.corrector(problem) if isinstance(problem, HBMProblem) else None


def contact_kept(problem, min_x, max_x, margin=1e-6) -> bool:
    """The orbit stays inside one region of Eq. (31a) that has mesh contact (no switching level is
    crossed, the mesh never separates): there the equation is linear, with one periodic solution."""
    m = problem.model
    r = m.region(min_x - margin)
    if r != m.region(max_x + margin):
        return False
    hi, lo = m.region_flags[r][:2]
    return bool(hi or lo)


class Context:
    """What the tracing needs: the problem (a :class:`~hbm_core.hbm.contract.PeriodicProblem`), the
    stability analyser of its model, the continuation settings and the tolerance on every point's state
    error (``state_tol``, adaptive.refine in make_branch; None: every point at the problem's R)."""

    __slots__ = ("problem", "analyzer", "settings", "state_tol")

    def __init__(self, problem, analyzer, settings, state_tol=None):
        self.problem, self.analyzer, self.settings = problem, analyzer, settings
        self.state_tol = state_tol


def trace(ctx, u_start, omega_min, omega_max, direction, orient=None, progress=None, stop=None, dp_max=None):
    """Continue one branch (through grazing corners) from the solution u_start until it leaves
    [omega_min, omega_max]. Returns (infos, res, passages). ``dp_max(omega)``: see continuation()."""
    problem, settings = ctx.problem, ctx.settings
    infos = []
    skip = [False]

    def on_point(u, J, t):
        if skip[0]:  # the restart point of a continuation after a grazing passage
            skip[0] = False
            return
        infos.append(PointInfo(ctx, u.copy(), J, t.copy()))
        if progress:
            progress(float(u[-1]), len(infos))

    levels = jump_levels(problem.model)
    compiled = compiled_corrector(problem)
    seen_passages = set()
    nsteps = nrej = nfev = npass = 0
    while True:
        res = continuation(problem.residual_u, u_start, omega_min, omega_max,
                           +1 if direction == "up" else -1, settings, on_point, orientation=orient, stop=stop,
                           dp_max=dp_max, compiled=compiled)
        nsteps, nrej, nfev = nsteps + res.nsteps, nrej + res.nrejected, nfev + res.nfev
        if res.success or levels.size == 0 or not infos or npass >= settings.max_steps // 50:
            break
        # stalled: a corner at a grazing point of a discontinuity level? pass it with the gap as parameter
        pts = grazing.passage(problem, infos[-1].u, levels, tol=settings.tol,
                              u_prev=infos[-2].u if len(infos) > 1 else None)
        if not pts:
            g = grazing.closest_graze(problem, infos[-1].X, levels)
            if g is not None and abs(g[0]) <= 0.02:   # passage's max_gap: it was tried and found nothing
                res.message += (f"; at the grazing of the level x = {g[1]:g}, where the forces jump (an extremum "
                                f"{abs(g[0]):.2g} from it): the grazing passage (the gap as parameter) found no "
                                "solution beyond it")
            break
        if not (omega_min <= pts[-1][-1] <= omega_max):
            break
        key = (round(float(infos[-1].u[-1]), 9), round(float(pts[-1][-1]), 9))
        if key in seen_passages:
            res.message += (f" (the continuation came back to the grazing corner at omega = {key[0]:.6g} that it had "
                            "passed before, and stopped there rather than go round again)")
            break
        seen_passages.add(key)
        npass += 1
        prev = infos[-1].u
        g_prev = None
        for u in pts:
            _, J = problem.residual_u(u)
            info = PointInfo(ctx, u, J, unit_tangent(J, u - prev, np.ones(u.size)))
            g = grazing.closest_graze(problem, u[:-1], levels)[0]
            info.corner = g == 0.0 or (g_prev is not None and abs(g) < 1e-9 < abs(g_prev))
            infos.append(info)
            prev, g_prev = u, g
        u_start, orient = pts[-1], pts[-1] - pts[-2]
        skip[0] = True
    res.nsteps, res.nrejected, res.nfev = nsteps, nrej, nfev
    return infos, res, npass


def make_branch(ctx, infos, res, npass, params, events, stability, t_start, extra=None, breaks=(),
                 stats_extra=None):
    """Branch of the points ``infos`` (Floquet and landmarks computed here, for these points only).
    ``breaks``: indices i where points i and i + 1 are not neighbours on the branch (it left the window
    between them): no landmark is looked for there."""
    problem, settings, analyzer = ctx.problem, ctx.settings, ctx.analyzer
    t_cont = time.perf_counter()
    tol = ctx.state_tol if stability else None
    refined = None
    if stability:   # the base points' stability in one compiled call (refine reads it)
        analyze_all(ctx, infos)
    if tol is not None and infos:   # R raised where a point's state error exceeds the tolerance
        infos, refined = adaptive.refine(ctx, infos, tol, analyze_all)
    top = max((q.ctx.problem.R for q in infos), default=problem.R)
    points = [info.point(stability, top if top != info.ctx.problem.R else None) for info in infos]
    if tol is not None:
        for p in points:
            p.state_tol_met = bool(p.state_error <= tol) if np.isfinite(p.state_error) else None
    t_stab = time.perf_counter()
    evs = locate_events(ctx, infos, breaks) if (events and stability and len(infos) > 1) else []
    t_ev = time.perf_counter()
    solver = {"method": "multi-term HBM with AFT, pseudo-arclength continuation",
              "harmonics": problem.R, "samples": problem.n_samples, "aft": problem.aft, "period": problem.period,
              "gauss_nodes": problem.rule.q, "newton_tol": settings.tol, "ds_max": settings.ds_max,
              "dp_max": settings.dp_max,
              "floquet": "shooting-polished orbit, event-located DOP853 variational integration",
              "floquet_rtol": analyzer.integ.rtol, "version": __version__,
              "harmonics_max": top, "samples_max": (refined["samples_by_harmonics"][str(top)] if refined
                                                    else problem.n_samples),
              "state_tol": ctx.state_tol, **(extra or {})}
    stats = {"grazing_passages": npass, "steps": res.nsteps, "rejected": res.nrejected, "nfev": res.nfev,
             **(stats_extra or {}), "state_error": state_error_summary(points),
             **({"state_tol": {k: v for k, v in refined.items() if k != "samples_by_harmonics"}} if refined else {}),
             "time_continuation_s": t_cont - t_start, "time_stability_s": t_stab - t_cont,
             "time_events_s": t_ev - t_stab, "time_total_s": t_ev - t_start}
    return Branch(params, solver, points, evs, res.success, res.message, stats)


def state_error_summary(points) -> dict:
    """The largest a-posteriori state error (BranchPoint.state_error) over the smooth points (no impact), over
    the impacting ones and over those whose polish converged (None where there are none or none was
    estimated), and how many points had only the first-order estimate (the polish did not converge: near a
    fold or a grazing point) and their largest, or none (stability off)."""
    def top(pts):
        v = [p.state_error for p in pts if np.isfinite(p.state_error)]
        return float(max(v)) if v else None
    smooth = [p for p in points if p.contact == "none"]
    hit = [p for p in points if p.contact != "none"]
    first = [p for p in points if np.isfinite(p.state_error) and not p.floquet_converged]
    return {"smooth": top(smooth), "impacting": top(hit),
            "converged": top([p for p in points if p.floquet_converged]),
            "first_order": len(first), "first_order_max": top(first),
            "not_estimated": sum(1 for p in points if not np.isfinite(p.state_error))}


def state_error_words(points) -> str:
    """The state-error summary of ``points`` in words, for a branch's message."""
    s = state_error_summary(points)
    if s["not_estimated"] == len(points):
        return "state error not estimated (stability off)"
    parts = [f"{'<=' if v is not None else 'no'} {v:.2g} {name}" if v is not None else f"no {name} points"
             for name, v in (("smooth", s["smooth"]), ("impacting", s["impacting"]))]
    out = ("state error (distance of the HBM state to the periodic orbit, a posteriori): " + ", ".join(parts))
    if s["first_order"]:
        out += (f" ({s['first_order']} of {len(points)} first-order only, up to {s['first_order_max']:.2g}: the polish "
                f"did not converge, near folds or grazing; the others <= {s['converged']:.2g})")
    if s["not_estimated"]:
        out += f" ({s['not_estimated']} not estimated)"
    return out


def crossing(ctx, a, b, c):
    """The branch point at omega = c between the traced points a and b (c between their omegas): Newton at
    omega = c from the chord's point there, else from the nearer of a and b, accepted within a chord length
    of the chord's point (not another solution at c). None if neither converges there."""
    s = (c - a.omega) / (b.omega - a.omega)
    chord = a.u + s * (b.u - a.u)
    reach = np.max(np.abs(b.u - a.u))
    for guess in (chord.copy(), (a.u if s < 0.5 else b.u).copy()):
        guess[-1] = c
        u, J, ok, _ = solve_fixed(ctx.problem.residual_u, guess, ctx.settings.tol)
        if ok and np.all(np.isfinite(u)) and np.max(np.abs(u - chord)) <= reach:
            return PointInfo(ctx, u, J, unit_tangent(J, b.u - a.u, np.ones(u.size)))
    return None


def clip(ctx, traced, omega_min, omega_max, out, breaks):
    """Append to ``out`` the traced points inside [omega_min, omega_max] and the branch's crossings of
    the window's ends (placed exactly on them); a segment boundary (the branch left the window) is
    recorded in ``breaks``. Returns (segments started, omegas of crossings that could not be solved)."""
    def inside(w):
        return omega_min <= w <= omega_max

    n_seg = 0
    missed = []
    outside = True            # the branch is outside the window since the last point in ``out``

    def add(info):
        nonlocal outside, n_seg
        if outside:
            if out:
                breaks.append(len(out) - 1)
            n_seg += 1
        out.append(info)
        outside = False

    for k, b in enumerate(traced):
        if k > 0:
            a = traced[k - 1]
            lo, hi = sorted((a.omega, b.omega))
            cs = [c for c in (omega_min, omega_max) if lo < c < hi]
            for c in (cs if b.omega > a.omega else cs[::-1]):   # in branch order
                q = crossing(ctx, a, b, c)
                if q is not None:
                    add(q)
                else:
                    missed.append(0.5 * (a.omega + b.omega))
        if inside(b.omega):
            add(b)
        else:
            outside = True
    return n_seg, missed


def segments(breaks, n):
    """Index ranges [first, last] of the pieces of n points that ``breaks`` (indices i: i, i + 1 are no
    neighbours) cut a branch into."""
    bounds = [-1] + sorted(breaks) + [n - 1]
    return [[bounds[k] + 1, bounds[k + 1]] for k in range(len(bounds) - 1)] if n else []


def locate_events(ctx, infos, breaks=()) -> list:
    """Find sign changes of the test functions between consecutive points (not across ``breaks``) and
    locate each."""
    st = ctx.settings
    tests = [test_values(i) for i in infos]
    out = []
    breaks = set(breaks)
    for i in range(len(infos) - 1):
        if i in breaks:
            continue
        kinds = sign_changes(tests[i], tests[i + 1])
        if not kinds:
            continue
        # between two points of different R (adaptive harmonics) the landmark is located with the higher
        a, b = adaptive.lift(infos[i], infos[i + 1])
        pctx = a.ctx
        prob = pctx.problem
        w = np.ones(a.u.size)
        compiled = compiled_corrector(prob)
        chord = b.u - a.u
        d = chord / np.linalg.norm(chord)

        def evaluate(tau, a=a, chord=chord, d=d, prob=prob, pctx=pctx, w=w, compiled=compiled):
            up = a.u + tau * chord
            u, J, _, ok, _, t = correct(prob.residual_u, up, d, w, st.tol, 2 * st.max_newton, compiled)
            if not ok:
                return None
            return PointInfo(pctx, u, J, t, tau=tau)  # tangent oriented from a to b

        found = []
        for kind in kinds:
            info, ok = locate(kind, evaluate, a, b, tests[i][kind], tests[i + 1][kind])
            X = info.X
            rms = float(np.sqrt(0.5 * np.sum(X[1:] ** 2)))
            mu = info.stability.multipliers if kind in ("period_doubling", "neimark_sacker", "fold") else None
            tau = info.tau if info.tau is not None else (0.0 if info is a else 1.0)
            corner = a if a.corner else (b if b.corner else None)
            if not ok and corner is None and prob.has_jumps:
                uc = grazing.corner_between(prob, a.u, b.u, jump_levels(prob.model), st.tol)
                if uc is not None:
                    _, Jc = prob.residual_u(uc)
                    corner = PointInfo(pctx, uc, Jc, unit_tangent(Jc, chord, w))
            if not ok and corner is not None:
                # the sign change is at the corner of a grazing point: the event is that point
                X, rms = corner.X, float(np.sqrt(0.5 * np.sum(corner.X[1:] ** 2)))
                mu = corner.stability.multipliers if kind in ("period_doubling", "neimark_sacker", "fold") else None
                found.append((0.0 if corner is a else 1.0,
                              Event(kind, corner.omega, i, float(X[0]), rms, corner.min_x, mu, True,
                                    "non-smooth: at the corner of a grazing point")))
                continue
            if not ok:
                # keep it, honestly marked, at the interpolated omega
                fa, fb = tests[i][kind], tests[i + 1][kind]
                s = fa / (fa - fb)
                wint = a.omega + s * (b.omega - a.omega)
                found.append((tau, Event(kind, float(wint), i, float(X[0]), rms, info.min_x, mu, False,
                                         "not converged: omega interpolated between points")))
            else:
                # the located solution is kept in memory for branch switching (perioddoubling.switch)
                found.append((tau, Event(kind, info.omega, i, float(X[0]), rms, info.min_x, mu, True, info=info)))
        for _, e in found:  # which way min x crosses its level as omega rises (the label says it)
            how = _crossing_direction(e.type, tests[i][e.type], tests[i + 1][e.type], a.omega, b.omega)
            if how:
                e.detail = f"{e.detail}; {how}" if e.detail else how
        found.sort(key=lambda te: te[0])  # branch order inside the interval
        out.extend(e for _, e in found)
    return out


def _crossing_direction(kind, ga, gb, wa, wb) -> str:
    """For contact_loss (min x - 1) and double_sided_impact (min x + 1): whether the level is crossed
    downwards (contact lost / coast flank reached) or upwards (regained / left) as omega rises."""
    if kind not in ("contact_loss", "double_sided_impact") or wb == wa:
        return ""
    falls = (gb - ga) * (wb - wa) < 0
    if kind == "contact_loss":
        return ("contact lost as omega rises (min x falls through 1)" if falls
                else "contact regained as omega rises (min x rises back through 1)")
    return ("coast flank reached as omega rises (min x falls through -1)" if falls
            else "coast flank left as omega rises (min x rises back through -1)")
