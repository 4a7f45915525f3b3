"""Detecting and locating landmarks between consecutive branch points.

Each landmark is the sign change of a scalar test function along the branch:

* fold: the omega component of the branch tangent (turning point);
* period_doubling: det(M + I) = 1 + tr M + det M (a real multiplier through -1);
* neimark_sacker: det M - 1 for a complex pair (|mu|^2 = det M). For Eq. (31a)
  det M = exp(-int 2 zeta c g dt) < 1 whenever zeta > 0, so it cannot occur;
  it is tested for completeness;
* contact_loss: min x - 1 (the orbit leaves the drive flank: single-sided impact begins);
* double_sided_impact: min x + 1 (the orbit reaches the coast flank).

Located by regula falsi (Illinois) in the chord parameter between the two
points, each trial corrected back onto the branch on the hyperplane normal to
the chord, until omega is known to ``omega_tol``.
"""

from __future__ import annotations

import numpy as np

from ..results.branch import EVENT_TYPES


def test_value(kind: str, info) -> float:
    """Test function ``kind`` at a point ``info`` (see frf.PointInfo; stability computed lazily)."""
    if kind == "fold":
        return float(info.tangent[-1])
    if kind == "contact_loss":
        return info.min_x - 1.0
    if kind == "double_sided_impact":
        return info.min_x + 1.0
    M = info.stability.monodromy
    tr = M[0, 0] + M[1, 1]
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    if kind == "period_doubling":
        return float(1.0 + tr + det)
    if kind == "neimark_sacker":
        return float(det - 1.0) if 0.25 * tr * tr - det < 0.0 else np.nan
    raise KeyError(kind)


def test_values(info) -> dict:
    return {k: test_value(k, info) for k in EVENT_TYPES}


def sign_changes(ga: dict, gb: dict) -> list:
    out = []
    for kind in EVENT_TYPES:
        a, b = ga[kind], gb[kind]
        if np.isfinite(a) and np.isfinite(b) and (a == 0.0 or a * b < 0.0):
            out.append(kind)
    return out


def locate(kind, evaluate, info_a, info_b, fa, fb, omega_tol=1e-10, max_iter=60):
    """Root of test ``kind`` in the chord parameter tau in [0, 1].

    ``evaluate(tau) -> info`` (or None if the corrector fails). Returns (info, located).
    Folds converge on tau (omega is stationary there); the others on omega.
    """
    a, b = 0.0, 1.0
    wa, wb = info_a.u[-1], info_b.u[-1]
    best = info_a if abs(fa) < abs(fb) else info_b
    side = 0
    for _ in range(max_iter):
        tau = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (a < tau < b):
            tau = 0.5 * (a + b)
        info = evaluate(tau)
        if info is None:
            tau = 0.5 * (a + b)
            info = evaluate(tau)
            if info is None:
                return best, False
        fc = test_value(kind, info)
        if not np.isfinite(fc):
            return best, False
        best = info
        if fc == 0.0:
            return info, True
        if (fc > 0) == (fb > 0):
            b, fb, wb = tau, fc, info.u[-1]
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa, wa = tau, fc, info.u[-1]
            if side == 1:
                fb *= 0.5
            side = 1
        if b - a < 1e-10 or (kind != "fold" and abs(wa - wb) < omega_tol):
            return info, True
    return best, False
