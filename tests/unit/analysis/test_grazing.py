"""Grazing-corner location (hbm_core/analysis/grazing.py) on its own: the gap of an extremum to a jump level
in closed form, and the grazing orbit of r_p = r_g = 1.15 (where lambda_p jumps at x = 1, Eq. 31a) found
two ways, on the level to round-off, and against time integration."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.analysis import grazing
from hbm_core.hbm.problem import HBMProblem
from hbm_core.model.equation import jump_levels
from hbm_core.timedomain.integrator import Integrator
from hbm_core.timedomain.sweeps import steady_state

P = hc.baseline().replace(r_p=1.15, r_g=1.15)


def test_the_gap_of_a_pure_cosine_is_its_closed_form():
    # x = 0.5 + 0.45 cos(phi - 1): max 0.95 at phi = 1 is 0.05 below the level 1; min 0.05 at 1 + pi is 1.05
    # above -1
    prob = HBMProblem(hc.baseline(), R=4)
    X = np.zeros(9)
    X[0], X[1], X[2] = 0.5, 0.45 * np.cos(1.0), 0.45 * np.sin(1.0)
    gap, level, phase, kind = grazing.closest_graze(prob, X, [1.0, -1.0])
    assert (level, kind) == (1.0, 1) and gap == pytest.approx(0.05, abs=1e-14)
    assert abs(np.angle(np.exp(1j * (phase - 1.0)))) < 1e-12
    gap, level, phase, kind = grazing.closest_graze(prob, X, [-1.0])
    assert (level, kind) == (-1.0, -1) and gap == pytest.approx(1.05, abs=1e-14)
    assert abs(np.angle(np.exp(1j * (phase - 1.0 - np.pi)))) < 1e-12
    # a crossing extremum has a negative gap: the max 1.2 crosses 1 by 0.2
    X[1], X[2] = 0.7 * np.cos(1.0), 0.7 * np.sin(1.0)
    assert grazing.closest_graze(prob, X, [1.0])[0] == pytest.approx(-0.2, abs=1e-14)


@pytest.fixture(scope="module")
def corner():
    """Branch points that bracket the contact-loss corner (min x 1e-7 or more from the level on either side:
    the traced branch also holds the grazing orbit itself), the one before, the problem and its levels. At a
    fixed R = 24 (state_tol off): these tests locate the corner of the R = 24 HBM between two of its points,
    which adaptive harmonics would give different R."""
    br = hc.frequency_response(P, 0.45, 0.52, state_tol=None)
    assert br.success, br.message
    prob = HBMProblem(P, R=br.solver["harmonics"])
    levels = jump_levels(prob.model)
    assert 1.0 in levels
    pts = br.points
    j = next(i for i, q in enumerate(pts) if q.min_x < 1.0 - 1e-7)          # contact lost as omega rises
    k = max(i for i in range(j) if pts[i].min_x > 1.0 + 1e-7)
    u = [np.append(q.X, q.omega) for q in (pts[k - 1], pts[k], pts[j])]
    return prob, levels, u


def test_the_corner_between_two_points_is_the_grazing_orbit(corner):
    prob, levels, (_, ua, ub) = corner
    u = grazing.corner_between(prob, ua, ub, levels)
    assert u is not None
    assert np.max(np.abs(prob.residual(u[:-1], u[-1], jac=False))) < 1e-9    # a solution of the HBM
    assert prob.extrema(u[:-1])[0] == pytest.approx(1.0, abs=1e-10)          # min x on the level
    assert min(ua[-1], ub[-1]) < u[-1] < max(ua[-1], ub[-1])


def test_the_passage_goes_through_the_same_grazing_orbit(corner):
    prob, levels, (u_prev, ua, ub) = corner
    pts = grazing.passage(prob, ua, levels, u_prev=u_prev)
    assert pts
    gaps = [grazing.closest_graze(prob, p[:-1], levels)[0] for p in pts]
    i = int(np.argmin(np.abs(gaps)))
    assert abs(gaps[i]) < 1e-10 and np.sign(gaps[0]) != np.sign(gaps[-1])   # through the corner, beyond it
    uc = grazing.corner_between(prob, ua, ub, levels)
    assert pts[i][-1] == pytest.approx(uc[-1], abs=1e-9)


def test_the_grazing_orbit_is_the_time_integrated_orbit(corner):
    """At the located corner's frequency, the orbit time integration settles on just touches x = 1: its min x
    is 1 to the HBM's pointwise truncation error at R = 24 with a jump (1e-4)."""
    prob, levels, (_, ua, ub) = corner
    u = grazing.corner_between(prob, ua, ub, levels)
    X, omega = u[:-1], float(u[-1])
    it = Integrator(P, rtol=1e-11, atol=1e-13)
    x0, v0 = prob.state(X, omega)[:2]
    it.reset(0.0, float(x0), float(v0), 0.0, omega)
    sp = steady_state(it, omega)
    assert sp.period == 1
    assert sp.min_x == pytest.approx(1.0, abs=1e-4)
    assert sp.rms == pytest.approx(float(np.sqrt(0.5 * np.sum(X[1:] ** 2))), rel=1e-4)
