"""Adaptive harmonics: R raised where a point's a-posteriori state error exceeds a tolerance.

The HBM's error is not uniform along a branch. At R = 24 the smooth orbits of Eq. (31a) are exact to
round-off (their state error is ~1e-12), while an impacting orbit, whose force jumps or kinks at the
switching levels, converges algebraically in R: on the Table 1 baseline its state is off by up to 5e-4
at R = 24 and ~10 times less at R = 48. ``frequency_response(..., state_tol=...)`` therefore raises R only
where it is needed: every point whose ``state_error`` (``hbm_core.analysis.stability``, the distance of
the HBM state to the periodic orbit through it) exceeds ``state_tol`` is solved again with R doubled, up
to :data:`MAX_DOUBLINGS` doublings; a point still above the tolerance there is flagged
(``BranchPoint.state_tol_met`` False). The part of the branch above the tolerance is retraced on its own
points: each is corrected at its own omega (Newton at fixed omega from its coefficients padded with zeros;
at a fold, where that is singular, the pseudo-arclength corrector along its tangent), so the branch keeps
its sampling, its landmarks stay bracketed by the same points, and a landmark between two points of
different R is located with the higher one.

Every point carries its R (``BranchPoint.harmonics``). A branch stores every X padded with zeros to its
highest R (``solver["harmonics_max"]``, the same trigonometric polynomial), so that one problem,
``problem_for(branch)``, evaluates every point, and ``solutions_at`` interpolates between two points in
the higher R of the two.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..analysis import hbm_step
from ..analysis.continuation import correct, solve_fixed, unit_tangent
from ..common import checks
from ..common.errors import ParameterError
from ..hbm.problem import HBMProblem

#: The default tolerance on every point's state error (max norm over x and dx/dt, dimensionless, in half
#: backlashes): issue 32 asks 1e-4 on the impacting orbits of the baseline, and R = 48 meets it there.
DEFAULT_STATE_TOL = 1e-4
#: R is doubled at most this many times (R = 24 -> 48 -> 96), and never beyond checks.MAX_HARMONICS.
MAX_DOUBLINGS = 2


def check_state_tol(state_tol, name: str = "state_tol"):
    """``state_tol``: None or "off" (every point at the asked R), or a real number in [1e-12, 1] (a string
    of one, from the command line)."""
    if state_tol is None:
        return None
    if isinstance(state_tol, str):
        if state_tol.strip().lower() == "off":
            return None
        try:
            state_tol = float(state_tol)
        except ValueError:
            raise ParameterError(name, state_tol, 'must be a number in [1e-12, 1] or "off"') from None
    return checks.real(name, state_tol, 1e-12, 1.0)


def bound(problem) -> int:
    """The highest R a point of ``problem``'s branch may be raised to."""
    R = problem.R
    for _ in range(MAX_DOUBLINGS):
        if 2 * R > checks.MAX_HARMONICS * problem.period or \
                problem.n_samples * (2 * R // problem.R) > checks.MAX_SAMPLES * problem.period:
            break
        R *= 2
    return R


def pad(X, R) -> np.ndarray:
    """The coefficients X (mean, cos/sin pairs) with zeros up to harmonic R (the same trigonometric
    polynomial), or cut to R where X has more (only zeros above R in this module's use)."""
    X = np.asarray(X, dtype=float)
    n = 2 * int(R) + 1
    if X.size >= n:
        return X[:n].copy()
    return np.concatenate((X, np.zeros(n - X.size)))


def pad_u(u, R) -> np.ndarray:
    """u = (X, omega) with X padded (cut) to R harmonics."""
    return np.append(pad(u[:-1], R), u[-1])


def harmonics_of(X) -> int:
    """R of the coefficients X (2R + 1 of them)."""
    return (len(X) - 1) // 2


class Levels:
    """The contexts of one branch by R: the asked problem and its refinements (the same model, AFT and
    period; samples per period scaled with R, as default_samples does), made on first use."""

    def __init__(self, ctx):
        self.base = ctx
        self.by_R = {ctx.problem.R: ctx}

    def get(self, R: int):
        if R not in self.by_R:
            b = self.base
            p = b.problem
            prob = HBMProblem(p.model, R=R, n_samples=p.n_samples * R // p.R, aft=p.aft, q=p.rule.q,
                              period=p.period)
            self.by_R[R] = type(b)(prob, b.analyzer, b.settings, b.state_tol)   # a driver.Context
        return self.by_R[R]


def resolve(levels, info, R):
    """The point ``info`` (a driver.PointInfo) solved again with R harmonics, or None where Newton does not
    converge near it. Accepted within 10 state errors of the padded start (not another solution there)."""
    ctx = levels.get(R)
    prob, st = ctx.problem, ctx.settings
    u0 = pad_u(info.u, R)
    err = info.stability.state_error
    reach = 10.0 * (err if np.isfinite(err) else 1e-3) + 1e-8
    t0 = pad_u(info.tangent, R) if info.tangent is not None else None
    u, J, ok, _ = solve_fixed(prob.residual_u, u0, st.tol)
    if not (ok and np.all(np.isfinite(u)) and np.max(np.abs(u - u0)) <= reach) and t0 is not None:
        # at (or next to) a fold the fixed-omega Jacobian is singular: correct along the tangent instead
        u, J, _, ok, _, _ = correct(prob.residual_u, u0, t0, np.ones(u0.size), st.tol, 2 * st.max_newton,
                                    hbm_step.corrector(prob))
    if not (ok and np.all(np.isfinite(u)) and np.max(np.abs(u - u0)) <= reach):
        return None
    t = unit_tangent(J, t0 if t0 is not None else np.eye(u.size)[-1], np.ones(u.size))
    new = type(info)(ctx, u, J, t, tau=info.tau)
    new.corner = info.corner
    st = info.stability
    if st.polished and u[-1] == info.u[-1]:
        # the same omega, and the polish of the coarser point converged onto a periodic orbit (to the period
        # map's accuracy): where the finer HBM state lands near it (within half the coarser one's distance: the
        # HBM converging onto that orbit), its multipliers are this orbit's and the state error is the distance
        # to its state, without a second polish. Otherwise (near a grazing the coarse polish can find another
        # orbit nearby: seen on a random set, 5e-4 against a true 2.6e-5) the finer state is polished afresh
        d = float(np.max(np.abs(prob.state(new.X, new.omega) - st.y0)))
        if d <= 0.5 * st.state_error:
            new._stab = dataclasses.replace(st, state_error=d)
    return new


def refine(ctx, infos, tol, analyze=None):
    """The points ``infos`` with each one above ``tol`` solved again at 2R, 4R, ... until its state error is
    within it or R reaches :func:`bound`. Returns (infos, record): ``record`` counts the points by their
    final R, and lists the indices left above the tolerance (``flagged``) and why.

    The points are raised one doubling at a time, all of them together: ``analyze(ctx, points)`` (e.g.
    driver.analyze_all, one compiled call) gives the stability of every point solved again at that doubling
    before their errors are read. A point's solution and analysis depend on it alone, so the result is that
    of raising each point in turn (``analyze`` None: each point analysed on its own when it is read)."""
    levels = Levels(ctx)
    top = bound(ctx.problem)
    out = list(infos)
    failed = set()
    todo = [i for i, q in enumerate(out) if q.stability.state_error > tol and q.ctx.problem.R < top]
    while todo:
        for i in todo:
            new = resolve(levels, out[i], 2 * out[i].ctx.problem.R)
            if new is None:
                failed.add(i)
            else:
                out[i] = new
        todo = [i for i in todo if i not in failed]
        if analyze is not None:
            analyze(ctx, [out[i] for i in todo])
        todo = [i for i in todo if out[i].stability.state_error > tol and out[i].ctx.problem.R < top]
    flagged = [i for i, q in enumerate(out) if q.stability.state_error > tol]
    counts = {}
    for q in out:
        counts[q.ctx.problem.R] = counts.get(q.ctx.problem.R, 0) + 1
    return out, {"tol": float(tol), "bound": top, "points_by_harmonics": {str(k): v for k, v in sorted(counts.items())},
                 "flagged": flagged, "not_converged": sorted(i for i in failed if i in flagged),
                 "samples_by_harmonics": {str(R): c.problem.n_samples for R, c in sorted(levels.by_R.items())}}


def lift(a, b):
    """(a, b) in the higher R of the two (driver.PointInfo; the lower one padded, its stability kept: the
    same orbit)."""
    ra, rb = a.ctx.problem.R, b.ctx.problem.R
    if ra == rb:
        return a, b
    hi = a if ra > rb else b
    lo = b if ra > rb else a
    q = type(lo)(hi.ctx, pad_u(lo.u, hi.ctx.problem.R), None,
                  pad_u(lo.tangent, hi.ctx.problem.R) if lo.tangent is not None else None, tau=lo.tau)
    q.corner, q._stab = lo.corner, lo._stab
    return (a, q) if hi is a else (q, b)


def words(points, tol, base, top) -> str:
    """What the tolerance did over ``points`` (BranchPoints, asked R ``base``, bound ``top``), in words."""
    if tol is None:
        return ""
    by = {}
    for p in points:
        by[p.harmonics] = by.get(p.harmonics, 0) + 1
    raised = ", ".join(f"{by[R]} at R = {R}" for R in sorted(by) if R != base)
    out = f"state_tol = {tol:.2g}: " + (f"R raised from {base} where the state error exceeded it ({raised})"
                                        if raised else f"no point raised (every point at R = {base})")
    return out + unmet_words(points, f"with R at its bound {top} or its Newton not converging there")


def unmet_words(points, why: str) -> str:
    """"; NOT met at N points (where, by how much) ``why``" for the points of ``points`` flagged
    (``state_tol_met`` False), and how many were not checked (no state error); "" where there are none."""
    out = ""
    bad = sorted((p for p in points if p.state_tol_met is False), key=lambda p: p.omega)
    if bad:
        where = (", ".join(f"{p.omega:.6g} (state error {p.state_error:.4g})" for p in bad) if len(bad) <= 4 else
                 f"{bad[0].omega:.6g}-{bad[-1].omega:.6g}, state error up to {max(p.state_error for p in bad):.2g}")
        out += (f"; NOT met at {len(bad)} point{'s' if len(bad) > 1 else ''} (state_tol_met False; omega "
                f"{where}) {why}")
    nan = sum(1 for p in points if p.state_tol_met is None)
    if nan:
        out += f"; {nan} point{'s' if nan > 1 else ''} without a state error (its period map failed): not checked"
    return out


def check_points(branch, tol) -> None:
    """Flag each point of ``branch`` (a period-2^K sub-branch, whose R is not raised) against ``tol``
    (``state_tol_met``; None without a state error), record it in ``stats["state_tol"]`` and say it in the
    branch's message."""
    for p in branch.points:
        p.state_tol_met = bool(p.state_error <= tol) if np.isfinite(p.state_error) else None
    met = not any(p.state_tol_met is False for p in branch.points)
    branch.stats["state_tol"] = {"tol": float(tol), "met": met, "raised": False}
    if branch.points:
        branch.message += (f"; state_tol = {tol:.2g}: checked, not raised (period-{branch.period} branches keep "
                           f"R = {branch.solver['harmonics']})"
                           + unmet_words(branch.points, "at that R"))


def common_length(branches) -> None:
    """Pad every point of ``branches`` (the period-one branches of one response, sharing a problem_for) to
    the highest R of any of them, and record it in each one's solver."""
    bs = [b for b in branches if b.points]
    if not bs:
        return
    top = max(b.solver.get("harmonics_max", b.solver["harmonics"]) for b in bs)
    samples = max(b.solver.get("samples_max", b.solver["samples"]) for b in bs
                  if b.solver.get("harmonics_max", b.solver["harmonics"]) == top)
    for b in bs:
        if b.solver.get("harmonics_max", b.solver["harmonics"]) != top:
            for p in b.points:
                p.X = pad(p.X, top)
            b.solver["harmonics_max"], b.solver["samples_max"] = top, samples

