"""Passing grazing points of discontinuity levels, where the branch has a corner.

With r_p, r_g != 1 (or drive != coast damping) the forces of Eq. (31a) jump
across a switching level c. When an extremum of the orbit reaches c, a
crossing of depth d lasts ~sqrt(d) and the force jump acts as an impulse
~sqrt(d): omega - omega_graze ~ sqrt(d), the branch X(omega) has a corner,
and the residual a sqrt(d) singularity, so Newton at prescribed omega (or on
the arclength hyperplane) fails close to it.

The passage parametrises the branch by the signed gap of that extremum
instead: it solves S(X, omega) = 0 together with x(phi_ext) = c + gap for a
geometric sequence of gaps down to 0 (the grazing orbit itself) and on to the
other side, with omega free. In that parametrisation the corner is smooth.
The continuation then restarts from the last passage point.
"""

from __future__ import annotations

import numpy as np

from ..hbm import fourier


def _extrema(problem, X):
    """Phases and values of the located local extrema of x (with their kind: +1 max, -1 min)."""
    ph = problem.extremum_phases(X)
    if ph.size == 0:
        return ph, ph, ph
    x, _, xpp = fourier.trig_poly(ph, X, problem.R)
    return ph, x, -np.sign(xpp)


def closest_graze(problem, X, levels):
    """(gap, level, phase, kind) of the extremum nearest to a jump level; gap > 0 means the
    extremum does not cross the level (min above it, max below it)."""
    ph, x, kind = _extrema(problem, X)
    best = None
    for c in levels:
        gap = np.where(kind < 0, x - c, c - x)
        if gap.size == 0:
            continue
        i = int(np.argmin(np.abs(gap)))
        if best is None or abs(gap[i]) < abs(best[0]):
            best = (float(gap[i]), float(c), float(ph[i]), int(kind[i]))
    return best


def _solve_gap(problem, u, level, kind, phase, gap, tol, max_iter=40):
    """Newton on [S(X, omega); x(phi_e) - (level + kind_sign gap)] with phi_e the tracked extremum."""
    n = problem.n
    target = level + gap if kind < 0 else level - gap
    u = u.copy()
    for _ in range(max_iter):
        X = u[:-1]
        S, JX, Jw = problem.residual(X, u[-1])
        # track the extremum near the previous phase
        ph, x, k = _extrema(problem, X)
        sel = np.nonzero(k == kind)[0]
        if sel.size == 0:
            return None, phase
        d = np.abs(np.angle(np.exp(1j * (ph[sel] - phase))))
        j = sel[np.argmin(d)]
        phase = float(ph[j])
        g = float(x[j]) - target
        A = np.zeros((n + 1, n + 1))
        A[:n, :n], A[:n, n] = JX, Jw
        A[n, :n] = fourier.basis(phase, problem.R)[0]   # d x(phi_e)/dX (x' = 0 at phi_e)
        try:
            du = np.linalg.solve(A, -np.append(S, g))
        except np.linalg.LinAlgError:
            return None, phase
        u = u + du
        if max(np.max(np.abs(S)), abs(g)) < tol and np.max(np.abs(du)) < 1e-8:
            return u, phase
        if not np.all(np.isfinite(u)):
            return None, phase
    return None, phase


def passage(problem, u_last, levels, tol=1e-10, max_gap=0.02, smallest=1e-10, largest=1e-3, u_prev=None):
    """Points through (or away from) the grazing corner nearest to u_last, in the direction of travel.

    If the gap of the extremum was shrinking from u_prev to u_last (or u_prev is not given), the points go
    down to the grazing orbit (gap 0) and on to the other side; if it was growing (the corner is already
    behind), they continue away from it on the same side. [] if no extremum is within ``max_gap`` of a jump
    level or the passage does not get beyond its start.
    """
    if len(levels) == 0:
        return []
    g_last = closest_graze(problem, u_last[:-1], levels)
    if g_last is None or abs(g_last[0]) > max_gap:
        return []
    gap0, level, phase, kind = g_last
    sgn = 1.0 if gap0 >= 0 else -1.0
    mag = abs(gap0)
    receding = False
    if u_prev is not None:
        g_prev = closest_graze(problem, u_prev[:-1], [level])
        # the corner is behind if the gap changed sign since u_prev, or grew on this side
        receding = g_prev is not None and g_prev[3] == kind and (
            np.sign(g_prev[0]) != sgn or abs(g_prev[0]) < mag)
    if receding:
        k0 = np.floor(np.log10(max(mag, smallest))) + 1
        gaps = sgn * 10.0 ** np.arange(k0, np.log10(largest) + 0.5)
        need = 1
    else:
        ndown = int(np.floor(np.log10(mag / smallest))) if mag > smallest else 0
        down = sgn * mag * 10.0 ** -np.arange(1, ndown + 1)
        up = -sgn * 10.0 ** np.arange(np.log10(smallest), np.log10(largest) + 0.5)
        gaps = np.concatenate((down, [0.0], up))
        need = ndown + 2     # through the grazing orbit and at least one point beyond
    out = []
    u = u_last.copy()
    for gap in gaps:
        un, phase = _solve_gap(problem, u, level, kind, phase, float(gap), tol)
        if un is None:
            break
        out.append(un)
        u = un
    return out if len(out) >= need else []


def corner_between(problem, u_a, u_b, levels, tol=1e-10):
    """The grazing orbit (gap 0) between two branch points whose extremum crosses a jump level, or None."""
    if len(levels) == 0:
        return None
    ga = closest_graze(problem, u_a[:-1], levels)
    gb = closest_graze(problem, u_b[:-1], levels)
    if ga is None or gb is None or ga[1] != gb[1] or ga[3] != gb[3] or ga[0] * gb[0] > 0:
        return None
    start, info = (u_a, ga) if abs(ga[0]) <= abs(gb[0]) else (u_b, gb)
    u, _ = _solve_gap(problem, start, info[1], info[3], info[2], 0.0, tol)
    return u
