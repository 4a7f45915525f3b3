"""HBM against time integration, point by point, for validation reports.

For every stable period-one point of a branch and of its detached branches, the equation is
integrated from the HBM state (the truncated series at phase 0, not polished) until the Poincare
samples repeat, and the mean
and RMS of x over one period are compared with the HBM's. A point where time integration does not
settle on period-one motion is reported as such.
"""

from __future__ import annotations

import numpy as np

from ..results.branch import Branch
from ..hbm.problem import HBMProblem
from ..timedomain.sweeps import steady_state
from ..timedomain.integrator import Integrator


def hbm_vs_time_integration(branch_dict: dict, mu_max: float = 0.98, max_periods: int = 3000,
                            tol: float = 1e-9, min_graze: float = 1e-3) -> dict:
    """Rows (omega, hbm_mean, td_mean, hbm_rms, td_rms, period) for the stable points with
    max |mu| < mu_max (closer to 1 the transient is too slow to be worth it), and a summary.

    Excluded and counted: points whose Floquet polish did not converge (within the truncation shift
    of a fold, where R = 24 cannot decide stability), and points whose orbit grazes a switching level
    (an extremum within ``min_graze``: a grazing bifurcation, where any perturbation changes the
    contact pattern)."""
    br = Branch.from_dict(branch_dict)
    s = br.solver
    prob = HBMProblem(br.params, R=s.get("harmonics_max", s["harmonics"]),   # every point's length
                      n_samples=s.get("samples_max", s["samples"]), aft=s.get("aft", "exact"))
    it = Integrator(prob.model, rtol=1e-10, atol=1e-12)
    rows = []
    excluded = {"floquet_not_converged": 0, "grazing": 0}
    # the primary branch's points, then those of its detached branches (an isola's repeated
    # first point once)
    pts = list(br.points) + [p for d in br.detached
                             for p in (d.points[:-1] if (d.origin or {}).get("closed") else d.points)]
    for p in pts:
        if not p.stable or not np.all(np.isfinite(p.multipliers)) or np.max(np.abs(p.multipliers)) >= mu_max:
            continue
        if not p.floquet_converged:
            excluded["floquet_not_converged"] += 1
            continue
        if np.isfinite(p.graze_distance) and p.graze_distance < min_graze:
            excluded["grazing"] += 1
            continue
        w = p.omega
        x0, v0 = map(float, prob.state(p.X, w))
        it.reset(0.0, x0, v0, 0.0, w)
        sp = steady_state(it, w, max_periods=max_periods, tol=tol, max_period=4)
        rows.append((w, p.mean, sp.mean, p.rms, sp.rms, sp.period))
    out = summarize(rows)
    out["excluded"] = excluded
    return out


def summarize(rows) -> dict:
    a = np.array(rows, dtype=float).reshape(-1, 6)
    per1 = a[a[:, 5] == 1]
    # the mean relative to the total RMS (the mean itself can be ~0 with double-sided impacts)
    rel_mean = np.abs(per1[:, 2] - per1[:, 1]) / np.hypot(per1[:, 1], per1[:, 3])
    rel_rms = np.abs(per1[:, 4] - per1[:, 3]) / np.maximum(np.abs(per1[:, 3]), 1e-300)
    return {"rows": [list(map(float, r)) for r in a], "n": int(a.shape[0]), "n_period_one": int(per1.shape[0]),
            "not_period_one": [float(w) for w in a[a[:, 5] != 1, 0]],
            "max_rel_mean": float(rel_mean.max()) if rel_mean.size else float("nan"),
            "median_rel_mean": float(np.median(rel_mean)) if rel_mean.size else float("nan"),
            "max_rel_rms": float(rel_rms.max()) if rel_rms.size else float("nan"),
            "median_rel_rms": float(np.median(rel_rms)) if rel_rms.size else float("nan")}


def non_period_one_ranges(points, direction: str, step: float | None = None):
    """Frequency intervals [a, b] of consecutive sweep points (one direction) that are not period-one."""
    pts = sorted((p for p in points if p["direction"] == direction), key=lambda p: p["omega"])
    out, cur = [], None
    for p in pts:
        if p["period"] != 1:
            cur = [p["omega"], p["omega"]] if cur is None else [cur[0], p["omega"]]
        elif cur is not None:
            out.append(cur)
            cur = None
    if cur is not None:
        out.append(cur)
    return out
