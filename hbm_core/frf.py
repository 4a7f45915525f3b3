"""Frequency response with stability: HBM + continuation + Floquet + landmarks -> Branch.

The driver on top of the layers (params -> model -> hbm -> continuation ->
stability -> branch). The continuation sees only ``HBMProblem.residual_u``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import __version__, checks
from .branch import Branch, BranchPoint, Event, contact_state
from .continuation import ContinuationSettings, _tangent, continuation, correct
from .errors import ParameterError
from .hbm import DEFAULT_R, HBMProblem
from . import grazing
from .grazing import jump_levels
from .landmarks import locate, sign_changes, test_value, test_values
from .params import Params
from .stability import StabilityAnalyzer


class PointInfo:
    """A solution u = (X, omega) with its tangent, extrema and (lazily) its stability."""

    def __init__(self, ctx, u, J, tangent):
        self.ctx, self.u, self.J, self.tangent = ctx, u, J, tangent
        self.X, self.omega = u[:-1], float(u[-1])
        self.min_x, self.max_x = ctx.problem.extrema(self.X)
        self._stab = None

    @property
    def stability(self):
        if self._stab is None:
            p = self.ctx.problem
            y0 = p.state(self.X, self.omega)
            # the polish starts at this point's own HBM state: a start carried over from the neighbour
            # can converge onto the neighbouring orbit across a fold (measured: it did)
            self._stab = self.ctx.analyzer.analyze(y0, self.omega, periods=p.period)
        return self._stab

    def point(self, stability: bool = True) -> BranchPoint:
        X = self.X
        rms = float(np.sqrt(0.5 * np.sum(X[1:] ** 2)))  # Parseval
        if stability:
            mu, stable, conv = self.stability.multipliers, self.stability.stable, self.stability.polished
        else:
            mu, stable, conv = np.full(2, np.nan + 0j), False, False
        return BranchPoint(self.omega, X.copy(), float(X[0]), rms, float(math.hypot(X[0], rms)),
                           self.min_x, self.max_x, mu, stable, contact_state(self.min_x, self.max_x),
                           self.ctx.problem.period, conv, self.graze_distance)

    @property
    def graze_distance(self) -> float:
        g = grazing.closest_graze(self.ctx.problem, self.X, self.ctx.problem.model.levels)
        return abs(g[0]) if g is not None else float("nan")


class _Context:
    def __init__(self, problem, analyzer, settings):
        self.problem, self.analyzer, self.settings = problem, analyzer, settings


def _check_range(omega_min, omega_max):
    omega_min, omega_max = checks.frequency("omega_min", omega_min), checks.frequency("omega_max", omega_max)
    if not omega_min < omega_max:
        raise ParameterError("omega range", (omega_min, omega_max), "needs omega_min < omega_max")
    return omega_min, omega_max


def _trace(ctx, u_start, omega_min, omega_max, direction, orient=None, progress=None, stop=None):
    """Continue one branch (through grazing corners) from the solution u_start. Returns (infos, res, passages)."""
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
    seen_passages = set()
    nsteps = nrej = nfev = npass = 0
    while True:
        res = continuation(problem.residual_u, u_start, omega_min, omega_max,
                           +1 if direction == "up" else -1, settings, on_point, orientation=orient, stop=stop)
        nsteps, nrej, nfev = nsteps + res.nsteps, nrej + res.nrejected, nfev + res.nfev
        if res.success or levels.size == 0 or not infos or npass >= settings.max_steps // 50:
            break
        # stalled: a corner at a grazing point of a discontinuity level? pass it with the gap as parameter
        pts = grazing.passage(problem, infos[-1].u, levels, tol=settings.tol,
                              u_prev=infos[-2].u if len(infos) > 1 else None)
        if not pts or not (omega_min <= pts[-1][-1] <= omega_max):
            break
        key = (round(float(infos[-1].u[-1]), 9), round(float(pts[-1][-1]), 9))
        if key in seen_passages:
            res.message += " (the branch returned to a grazing corner it had passed: a closed loop)"
            break
        seen_passages.add(key)
        npass += 1
        prev = infos[-1].u
        g_prev = None
        for u in pts:
            _, J = problem.residual_u(u)
            info = PointInfo(ctx, u, J, _tangent(J, u - prev, np.ones(u.size)))
            g = grazing.closest_graze(problem, u[:-1], levels)[0]
            info.corner = g == 0.0 or (g_prev is not None and abs(g) < 1e-9 < abs(g_prev))
            infos.append(info)
            prev, g_prev = u, g
        u_start, orient = pts[-1], pts[-1] - pts[-2]
        skip[0] = True
    res.nsteps, res.nrejected, res.nfev = nsteps, nrej, nfev
    return infos, res, npass


def _make_branch(ctx, infos, res, npass, params, events, stability, t_start, extra=None):
    problem, settings, analyzer = ctx.problem, ctx.settings, ctx.analyzer
    t_cont = time.perf_counter()
    points = [info.point(stability) for info in infos]
    t_stab = time.perf_counter()
    evs = locate_events(ctx, infos) if (events and stability and len(infos) > 1) else []
    t_ev = time.perf_counter()
    solver = {"method": "multi-term HBM with AFT, pseudo-arclength continuation",
              "harmonics": problem.R, "samples": problem.n_samples, "aft": problem.aft, "period": problem.period,
              "gauss_nodes": problem.rule.q, "newton_tol": settings.tol, "ds_max": settings.ds_max,
              "dp_max": settings.dp_max,
              "floquet": "shooting-polished orbit, event-located DOP853 variational integration",
              "floquet_rtol": analyzer.integ.rtol, "version": __version__, **(extra or {})}
    stats = {"grazing_passages": npass, "steps": res.nsteps, "rejected": res.nrejected, "nfev": res.nfev,
             "time_continuation_s": t_cont - t_start, "time_stability_s": t_stab - t_cont,
             "time_events_s": t_ev - t_stab, "time_total_s": t_ev - t_start}
    br = Branch(params, solver, points, evs, res.success, res.message, stats)
    br.infos = infos  # kept in memory for branch switching (not serialised)
    return br


def frequency_response(params: Params, omega_min: float = 0.2, omega_max: float = 2.5, *,
                       harmonics: int = DEFAULT_R, n_samples: int | None = None, aft: str = "exact",
                       direction: str = "up", settings: ContinuationSettings | None = None,
                       events: bool = True, stability: bool = True, period_doubling_depth: int = 0,
                       progress=None) -> Branch:
    """Period-one branch over [omega_min, omega_max] with Floquet stability and located landmarks.

    direction: "up" starts at omega_min, "down" at omega_max.
    stability=False skips Floquet (and events): points then carry NaN multipliers.
    period_doubling_depth: K > 0 switches at every located period doubling onto the period-2 branch,
    and from those on to period 4, ..., 2^K (``Branch.subbranches``).
    progress(omega, n_points) is called for every accepted point.
    """
    omega_min, omega_max = _check_range(omega_min, omega_max)
    if direction not in ("up", "down"):
        raise ParameterError("direction", direction, 'must be "up" or "down"')
    if isinstance(period_doubling_depth, bool) or not isinstance(period_doubling_depth, (int, np.integer)) \
            or not 0 <= period_doubling_depth <= 4:
        raise ParameterError("period_doubling_depth", period_doubling_depth, "must be an integer 0 ... 4")
    settings = settings or ContinuationSettings()
    t_start = time.perf_counter()
    problem = HBMProblem(params, R=harmonics, n_samples=n_samples, aft=aft)
    analyzer = StabilityAnalyzer(problem.model)
    ctx = _Context(problem, analyzer, settings)
    w0 = omega_min if direction == "up" else omega_max
    u0 = np.append(problem.initial_guess(w0), w0)
    infos, res, npass = _trace(ctx, u0, omega_min, omega_max, direction, progress=progress)
    br = _make_branch(ctx, infos, res, npass, params, events, stability, t_start,
                      {"direction": direction, "omega_min": omega_min, "omega_max": omega_max})
    if period_doubling_depth and stability and events:
        from .perioddoubling import period_doubling_branches
        br.subbranches = period_doubling_branches(ctx, br, period_doubling_depth, omega_min, omega_max, progress)
    return br


def locate_events(ctx, infos) -> list:
    """Find sign changes of the test functions between consecutive points and locate each."""
    prob, st = ctx.problem, ctx.settings
    tests = [test_values(i) for i in infos]
    w = np.ones(infos[0].u.size) if infos else None
    out = []
    for i in range(len(infos) - 1):
        a, b = infos[i], infos[i + 1]
        kinds = sign_changes(tests[i], tests[i + 1])
        if not kinds:
            continue
        chord = b.u - a.u
        d = chord / np.linalg.norm(chord)

        def evaluate(tau, a=a, chord=chord, d=d):
            up = a.u + tau * chord
            u, J, _, ok, _, t = correct(prob.residual_u, up, d, w, st.tol, 2 * st.max_newton)
            if not ok:
                return None
            info = PointInfo(ctx, u, J, t)  # tangent oriented from a to b
            info.tau = tau
            return info

        found = []
        for kind in kinds:
            info, ok = locate(kind, evaluate, a, b, tests[i][kind], tests[i + 1][kind])
            X = info.X
            rms = float(np.sqrt(0.5 * np.sum(X[1:] ** 2)))
            mu = info.stability.multipliers if kind in ("period_doubling", "neimark_sacker", "fold") else None
            tau = getattr(info, "tau", 0.0 if info is a else 1.0)
            corner = a if getattr(a, "corner", False) else (b if getattr(b, "corner", False) else None)
            if not ok and corner is None and prob.has_jumps:
                uc = grazing.corner_between(prob, a.u, b.u, jump_levels(prob.model), st.tol)
                if uc is not None:
                    _, Jc = prob.residual_u(uc)
                    corner = PointInfo(ctx, uc, Jc, _tangent(Jc, chord, w))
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
                ev = Event(kind, info.omega, i, float(X[0]), rms, info.min_x, mu, True)
                ev.info = info  # in memory: the located solution (for branch switching)
                found.append((tau, ev))
        found.sort(key=lambda te: te[0])  # branch order inside the interval
        out.extend(e for _, e in found)
    return out


def problem_for(branch: Branch) -> HBMProblem:
    """The HBMProblem a branch was computed with."""
    s = branch.solver
    return HBMProblem(branch.params, R=s["harmonics"], n_samples=s["samples"], aft=s.get("aft", "exact"))


def solutions_at(branch: Branch, omega: float, problem: HBMProblem | None = None,
                 analyzer: StabilityAnalyzer | None = None, tol: float = 1e-10) -> list:
    """All period-one solutions of the branch at ``omega``, in branch order, each corrected
    exactly onto omega (Newton from the interpolated coefficients) with its stability."""
    from .hbm import newton
    problem = problem or problem_for(branch)
    analyzer = analyzer or StabilityAnalyzer(problem.model)
    ctx = _Context(problem, analyzer, None)
    out = []
    pts = branch.points
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        if not ((a.omega - omega) * (b.omega - omega) <= 0.0 and a.omega != b.omega):
            continue
        s = (omega - a.omega) / (b.omega - a.omega)
        r = newton(problem, a.X + s * (b.X - a.X), omega, tol=tol)
        if not r.success:
            continue
        if any(np.max(np.abs(r.X - q.X)) < 1e-7 for q in out):
            continue  # the same solution reached from both sides of a point
        out.append(PointInfo(ctx, np.append(r.X, omega), None, None).point())
    return out
