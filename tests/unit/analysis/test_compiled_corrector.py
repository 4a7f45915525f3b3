"""The compiled corrector (analysis.hbm_step.corrector, continuation.correct's ``compiled``) is
the Python corrector: the same iterates, Jacobian, tangent and counts, bit for bit, on points of the
baseline's branch (smooth and impacting) pushed off it along their tangents, and the same failure where
Newton cannot converge in the iterations allowed."""

import numpy as np

from hbm_core.analysis.continuation import correct
from hbm_core.analysis.hbm_step import corrector
from hbm_core.common.jit import HAVE_NUMBA
from hbm_core.hbm.problem import HBMProblem

import pytest


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled corrector exists only with numba")
def test_compiled_corrector_is_the_python_corrector(baseline_branch):
    br = baseline_branch
    prob = HBMProblem(br.params, R=br.solver["harmonics"])
    comp = corrector(prob)
    rng = np.random.default_rng(3)
    pts = br.points[5::20]
    hit = sum(p.contact != "none" for p in pts)
    assert hit and hit < len(pts), "smooth and impacting points both"
    w = np.ones(prob.n + 1)
    n_ok = n_fail = 0
    for p in pts:
        u0 = np.append(p.X, p.omega)
        _, J = prob.residual_u(u0)
        t = np.linalg.svd(J)[2][-1]
        for ds, maxit in ((0.02, 7), (0.3, 2)):
            up = u0 + ds * t + 1e-3 * rng.standard_normal(u0.size)
            a = correct(prob.residual_u, up, t, w, 1e-10, maxit)
            b = correct(prob.residual_u, up, t, w, 1e-10, maxit, comp)
            assert a[2:5] == b[2:5]            # iterations, converged, evaluations
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            assert (a[5] is None) == (b[5] is None)
            if a[3]:
                assert np.array_equal(a[5], b[5])
                assert np.abs(prob.residual_u(b[0])[0]).max() < 1e-9   # on the branch
                n_ok += 1
            else:
                n_fail += 1
    assert n_ok >= len(pts) and n_fail >= 1

