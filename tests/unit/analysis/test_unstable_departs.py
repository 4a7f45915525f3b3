"""HBM points with a Floquet multiplier of modulus > 1 are left by the time integration started on
them; points with all multipliers inside the unit circle converge onto the periodic orbit.

Distances are measured from the exact periodic orbit (the shooting-polished state y*): the HBM
state differs from it by the truncation error (up to ~1e-3 near grazing at R = 24, although mean
and RMS are accurate to ~1e-8), which is the initial perturbation here.
"""

import numpy as np

from hbm_core.hbm.problem import HBMProblem
from hbm_core.analysis.stability import StabilityAnalyzer
from hbm_core.timedomain.integrator import integrate


def _run(br, pt, periods):
    prob = HBMProblem(br.params, R=br.solver["harmonics"])
    w = pt.omega
    T = 2 * np.pi / w
    y_hbm = prob.state(pt.X, w)
    st = StabilityAnalyzer(prob.model).analyze(y_hbm, w)
    assert st.polished
    tt = np.arange(periods + 1) * T
    r = integrate(br.params, y_hbm[0], y_hbm[1], (0, tt[-1]), omega=w, t_eval=tt, rtol=1e-10, atol=1e-12)
    assert r.success
    d = np.abs(r.y_eval[:, 0] - st.y0[0])
    return d[0], d.max(), d[-1]


def test_unstable_points_depart_and_stable_points_converge(baseline_branch):
    br = baseline_branch
    # (points whose shooting polish did not converge - within the truncation shift of a fold - carry no
    # reliable multipliers; they are flagged floquet_converged = False)
    unstable = [p for p in br.points if np.max(np.abs(p.multipliers)) > 1.02 and p.floquet_converged]
    stable = [p for p in br.points if np.max(np.abs(p.multipliers)) < 0.98 and p.floquet_converged]
    assert len(unstable) >= 10 and len(stable) >= 10
    rng = np.random.default_rng(0)
    for p in rng.choice(unstable, 12, replace=False):
        mu = np.max(np.abs(p.multipliers))
        n = int(min(3000, np.ceil(np.log(1e8) / np.log(mu))))
        d0, dmax, _ = _run(br, p, n)
        assert dmax > max(1e-3, 100 * d0), (p.omega, mu, d0, dmax)
    for p in rng.choice(stable, 6, replace=False):
        d0, dmax, dend = _run(br, p, 300)
        assert dend < min(1e-6, 0.1 * d0 + 1e-9), (p.omega, d0, dend)
