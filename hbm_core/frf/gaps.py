"""A gap in a frequency response: where the primary branch stopped inside the window and a detached branch
stopped near it, what else was tried between the two ends and why nothing was found, in words.

Found on a random set (r_p = 0.83, the forces jump at the contact level x = 1): the primary branch ends at
omega = 0.48851 where an interior minimum of x, next to a maximum only ~5e-6 above it, reaches the level;
the exact periodic orbits (shooting continuation, DOP853 at rtol 1e-12) end at the same grazing point
(0.4885074, and the HBM's end moves there at R = 96), and the passage with the gap as parameter finds no
orbit beyond it. The branch from above ends at a grazing too (0.48941 at R = 96). Time integration finds no
stable period-one orbit between them (a period-2 orbit instead). So the gap is a property of Eq. (31a),
not of the continuation: the message says what was tried there and that both ends are grazing points.
"""

from __future__ import annotations

import numpy as np

from ..analysis import grazing
from ..hbm.problem import newton
from ..model.equation import jump_levels
from .adaptive import pad

#: frequencies inside the gap at which Newton is tried (from the chord and from either end)
N_TRIES = 4


def _ends(branch, omega_min, omega_max):
    """The first and last points of a branch that are not on the window's ends (where it was clipped)."""
    pts = [branch.points[0], branch.points[-1]] if branch.points else []
    return [q for q in pts if omega_min < q.omega < omega_max]


def explain_gap(ctx, br, tr, omega_min, omega_max) -> str | None:
    """Words for the gap between the primary branch's end (``tr``: response.WindowTrace, stopped inside the
    window) and the nearest end of a detached branch of ``br`` (within 5 % of its omega), after trying Newton
    at N_TRIES frequencies inside it (from the chord, and from either end); None if there is no such gap."""
    if tr.success or not tr.traced or not (omega_min < tr.end < omega_max):
        return None
    a = tr.traced[-1]
    cands = [q for d in br.detached for q in _ends(d, omega_min, omega_max)
             if abs(q.omega - a.omega) < 0.05 * a.omega]
    if not cands:
        return None
    b = min(cands, key=lambda q: abs(q.omega - a.omega))
    if b.omega == a.omega:
        return None
    prob = ctx.problem
    bX = pad(b.X, prob.R)   # a detached point may hold more harmonics (adaptive R): the asked R's part
    lo, hi = sorted((a.omega, b.omega))
    found, shot = [], []
    for w in np.linspace(lo, hi, N_TRIES + 2)[1:-1]:
        s = (w - a.omega) / (b.omega - a.omega)
        starts = (a.X + s * (bX - a.X), a.X, bX)
        for X0 in starts:
            r = newton(prob, X0, float(w), tol=ctx.settings.tol)
            if r.success and np.all(np.isfinite(r.X)):
                found.append(float(w))
                break
        else:   # shooting on the exact period map from the same starts (the polish of the Floquet analysis)
            if any(ctx.analyzer.analyze(prob.state(X0, float(w)), float(w), periods=prob.period).polished
                   for X0 in starts):
                shot.append(float(w))
    if found or shot:
        said = []
        if found:
            said.append(f"Newton from the chord converged at omega = {', '.join(f'{w:.6g}' for w in found)}")
        if shot:
            said.append(f"shooting found a periodic orbit at omega = {', '.join(f'{w:.6g}' for w in shot)} where "
                        f"the HBM at R = {prob.R} did not (more harmonics may resolve it)")
        return (f"between the primary branch's end at omega = {a.omega:.6g} and a detached branch's end at "
                f"{b.omega:.6g}, " + " and ".join(said) + ": solutions the continuation did not reach")
    words = (f"gap between omega = {lo:.6g} and {hi:.6g} (the primary branch's end and a detached branch's end): "
             f"no period-one solution found there by continuation from either side, nor at {N_TRIES} frequencies "
             "inside it by Newton on the HBM or by shooting on the exact period map, from the chord and from "
             "either end")
    levels = jump_levels(prob.model)
    ga = grazing.closest_graze(prob, a.X, levels) if levels.size else None
    gb = grazing.closest_graze(prob, bX, levels) if levels.size else None
    if ga is not None and gb is not None and max(abs(ga[0]), abs(gb[0])) < 1e-3:
        words += (f"; both ends are grazing points of the level x = {ga[1]:g}, where the forces jump (an extremum "
                  f"{abs(ga[0]):.1g} and {abs(gb[0]):.1g} from it): the period map is not smooth there (the time "
                  "across the level grows as the square root of the depth), so the branch ends may be true ends "
                  "of the period-one orbits (a stable orbit missing there would show in a time-integration sweep)")
    mine = [q for q in br.points if q.omega == a.omega]    # the primary's end as a BranchPoint
    errs = [mine[0].state_error if mine else np.nan, b.state_error]
    if np.all(np.isfinite(errs)):
        words += f"; state error at the ends {errs[0]:.1g} and {errs[1]:.1g}"
    return words
