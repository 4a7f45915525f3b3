"""The compiled corrector (analysis.hbm_step.corrector, continuation.correct's ``compiled``) is
the Python corrector: the same iterates, Jacobian, tangent and counts, bit for bit, on points of the
baseline's branch (smooth and impacting, at R = 24 and at the R the adaptive harmonics raised them to, each
with the problem of its own R) pushed off it along their tangents, and the same failure where Newton cannot
converge in the iterations allowed. A u of another R than the corrector's problem is refused."""

import numpy as np

from hbm_core.analysis.continuation import correct
from hbm_core.analysis.hbm_step import corrector
from hbm_core.common.jit import HAVE_NUMBA
from hbm_core.hbm.problem import HBMProblem

import pytest


def own_problem(br, R):
    """The problem of the branch's points solved with R harmonics (frf.adaptive.Levels: samples scaled with R)."""
    s = br.solver
    return HBMProblem(br.params, R=R, n_samples=s["samples"] * R // s["harmonics"], aft=s["aft"], period=s["period"])


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled corrector exists only with numba")
def test_compiled_corrector_is_the_python_corrector(baseline_branch):
    br = baseline_branch
    base = br.solver["harmonics"]
    raised = [p for p in br.points if p.harmonics > base]
    pts = br.points[5::20] + raised[::12] + [max(raised, key=lambda p: p.harmonics)]
    hit = sum(p.contact != "none" for p in pts)
    assert hit and hit < len(pts), "smooth and impacting points both"
    assert {p.harmonics for p in pts} >= {base, 2 * base, 4 * base}, "points at R, 2R and 4R"
    probs = {R: own_problem(br, R) for R in {p.harmonics for p in pts}}
    comps = {R: corrector(prob) for R, prob in probs.items()}
    rng = np.random.default_rng(3)
    ok_R, n_fail = [], 0
    for p in pts:
        prob, comp = probs[p.harmonics], comps[p.harmonics]
        u0 = np.append(p.X[:prob.n], p.omega)   # the point's own harmonics (the branch pads X to its top R)
        assert not np.any(p.X[prob.n:])
        w = np.ones(prob.n + 1)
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
                ok_R.append(p.harmonics)
            else:
                n_fail += 1
    # converged correctors at every R (the small steps; one, near a fold, not in 7 iterations) and failed ones
    assert len(ok_R) >= len(pts) - 2 and set(ok_R) == set(probs) and n_fail >= 1
    with pytest.raises(ValueError, match="harmonics"):
        comps[base](np.append(raised[0].X, raised[0].omega), t, np.ones(raised[0].X.size + 1), 1e-10, 7)
