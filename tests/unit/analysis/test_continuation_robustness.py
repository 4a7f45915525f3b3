"""Continuation passes the whole range for asymmetric parameters, including the grazing corners of
discontinuous right-hand sides, and every point it returns solves the HBM equations."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.hbm.problem import HBMProblem
from hbm_core.timedomain.sweeps import steady_state
from hbm_core.timedomain.integrator import Integrator


@pytest.mark.parametrize("kw", [{"r_p": 0.85, "r_g": 0.85}, {"r_p": 1.15, "r_g": 1.15}, {"r_k": 0.25}, {"r_k": 4.0}])
def test_full_range_without_stalling(kw):
    p = hc.baseline().replace(**kw)
    br = hc.frequency_response(p, 0.2, 2.5)
    assert br.success, br.message
    w = br.omega
    assert w[0] == pytest.approx(0.2) and w[-1] == pytest.approx(2.5)
    probs = {}
    for pt in br.points:   # each point solves the HBM at its own R (adaptive harmonics: X padded to the top R)
        R = pt.harmonics
        prob = probs.setdefault(R, HBMProblem(p, R=R))
        assert R >= br.solver["harmonics"] and not np.any(pt.X[2 * R + 1:])
        assert np.max(np.abs(prob.residual(pt.X[:2 * R + 1], pt.omega, jac=False))) < 1e-9
    # success is coverage; the tolerance is checked point by point: a point is flagged exactly where its state
    # error exceeds it, only with R at its bound (or the refinement's Newton failing there), and named
    tol = br.solver["state_tol"]
    for pt in br.points:
        assert pt.state_tol_met is (pt.state_error <= tol) or (pt.state_tol_met is None and np.isnan(pt.state_error))
    st = br.stats["state_tol"]
    for i in st["flagged"]:
        assert br.points[i].harmonics == st["bound"] or i in st["not_converged"]
    bad = sorted(q.omega for b in br.period_one_branches() for q in b.points if q.state_tol_met is False)
    assert all(br.points[i].state_tol_met is False for i in st["flagged"])
    if bad:   # where: the lowest and highest flagged frequencies (each one where there are few)
        assert f"{bad[0]:.6g}" in br.message and f"{bad[-1]:.6g}" in br.message
    assert br.state_tol_met is (not bad)
    # every located landmark is flagged as located
    assert all(e.located for e in br.events), [e for e in br.events if not e.located]
    if "r_p" in kw:
        assert br.stats["grazing_passages"] >= 1


def test_point_past_a_grazing_corner_is_the_time_integrated_orbit():
    """r_p = r_g = 1.15: just past the contact-loss corner (a shallow crossing where lambda_p jumps)
    the HBM point is the periodic orbit time integration settles on."""
    p = hc.baseline().replace(r_p=1.15, r_g=1.15)
    br = hc.frequency_response(p, 0.45, 0.52)
    cand = [q for q in br.points if q.stable and 0.9985 < q.min_x < 0.9995]
    assert cand
    q = cand[0]
    it = Integrator(p, rtol=1e-11, atol=1e-13)
    it.reset(0.0, None, 0.0, 0.0, q.omega)
    sp = steady_state(it, q.omega, tol=1e-11)
    assert sp.period == 1
    assert sp.rms == pytest.approx(q.rms, rel=1e-4)
    assert sp.min_x == pytest.approx(q.min_x, abs=1e-4)  # pointwise truncation error of R = 24 with a jump


def test_downward_continuation_finds_the_same_landmarks(baseline_branch):
    down = hc.frequency_response(hc.baseline(), 0.2, 2.5, direction="down")
    assert down.success and down.omega[0] == pytest.approx(2.5) and down.omega[-1] == pytest.approx(0.2)
    up = sorted((e.type, round(e.omega, 6)) for e in baseline_branch.events)
    dn = sorted((e.type, round(e.omega, 6)) for e in down.events)
    assert up == dn
