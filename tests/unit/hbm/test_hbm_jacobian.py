"""The analytic AFT Jacobian (Toeplitz-Hankel products plus the Leibniz terms of moving
crossing phases where the forces jump) equals finite differences of the residual."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.hbm.problem import HBMProblem


def _fd(prob, X, w, h=1e-7):
    JX = np.array([(prob.residual(X + h * e, w, jac=False) - prob.residual(X - h * e, w, jac=False)) / (2 * h)
                   for e in np.eye(prob.n)]).T
    Jw = (prob.residual(X, w + h, jac=False) - prob.residual(X, w - h, jac=False)) / (2 * h)
    return JX, Jw


@pytest.mark.parametrize("kw", [{}, {"r_p": 1.15, "r_g": 0.85, "r_da": 0.7, "r_k": 2.0, "c_d": (0.1, 0.05)}])
@pytest.mark.parametrize("aft", ["exact", "uniform"])
def test_jacobian_matches_finite_differences(baseline_branch, kw, aft):
    p = hc.baseline().replace(**kw)
    prob = HBMProblem(p, R=10, aft=aft)
    # an orbit with double-sided impacts (crosses -1, 0 and 1): from the baseline branch near its peak
    pt = max(baseline_branch.points, key=lambda q: q.rms)
    X = np.zeros(prob.n)
    X[:] = pt.X[:prob.n]
    X[5] += 0.03  # off the solution: the Jacobian must hold anywhere
    w = pt.omega
    S, JX, Jw = prob.residual(X, w)
    smp = prob.samples(X)
    if aft == "exact":
        assert smp.cross_phi.size >= 4
    JXf, Jwf = _fd(prob, X, w)
    scale = np.max(np.abs(JX))
    assert np.max(np.abs(JX - JXf)) < 1e-6 * scale
    assert np.max(np.abs(Jw - Jwf)) < 1e-6 * max(1.0, np.max(np.abs(Jw)))


def test_dft_rule_is_the_papers_eqs_42_45():
    """The uniform rule is the DFT of n samples: the mean and first coefficients of a sampled force."""
    p = hc.baseline()
    prob = HBMProblem(p, R=4, n_samples=16, aft="uniform")
    X = np.zeros(prob.n)
    X[0] = 1.3
    X[1] = 0.2
    w = 0.7
    S = prob.residual(X, w, jac=False)
    phi = 2 * np.pi * np.arange(16) / 16
    x = 1.3 + 0.2 * np.cos(phi)
    v = -0.2 * w * np.sin(phi)
    m = prob.model
    N = m.forces(m.series(phi), x, v)[0]
    epp = -(-0.5) * np.sin(phi) * w**2            # e'' for e = -0.5 sin
    F1 = np.mean(N + epp)                           # (42a)-(45a) with erratum (46a)
    Fc1 = 2 / 16 * np.sum((N + epp) * np.cos(phi))  # (42b)
    assert S[0] == pytest.approx(F1, abs=1e-14)
    assert S[1] == pytest.approx(-w**2 * 0.2 + Fc1, abs=1e-14)


def test_pure_python_fallback_gives_the_same_residual(tmp_path):
    """aft.evaluate runs uncompiled with HBM_CORE_NO_JIT=1: the same S and J at an impacting orbit."""
    import os
    import procs
    import sys
    code = ("import numpy as np, hbm_core as hc; from hbm_core.common.jit import HAVE_NUMBA; assert not HAVE_NUMBA;"
            "from hbm_core.hbm.problem import HBMProblem; p = HBMProblem(hc.baseline().replace(r_p=1.15), R=10);"
            "X = np.zeros(p.n); X[0] = 0.2; X[1] = 1.6; X[4] = 0.1;"
            "S, J = p.residual_u(np.append(X, 0.8)); import sys; np.save(sys.argv[1], np.column_stack((S, J)))")
    # the arrays go through a file: np.save to a pipe fails in numpy 2.4 ("obtaining file position failed")
    path = tmp_path / "SJ.npy"
    out = procs.run([sys.executable, "-c", code, str(path)], env=dict(os.environ, HBM_CORE_NO_JIT="1"),
                    text=False, timeout=600)
    assert out.returncode == 0, out.stderr.decode()
    SJ = np.load(path)
    p = HBMProblem(hc.baseline().replace(r_p=1.15), R=10)
    X = np.zeros(p.n)
    X[0], X[1], X[4] = 0.2, 1.6, 0.1
    assert p.samples(X).cross_phi.size >= 4   # crosses -1, 0 and 1: split cells and Leibniz terms
    S, J = p.residual_u(np.append(X, 0.8))
    np.testing.assert_allclose(SJ, np.column_stack((S, J)), rtol=0, atol=1e-11 * np.max(np.abs(J)))
