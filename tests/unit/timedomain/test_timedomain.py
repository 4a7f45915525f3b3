"""The event-located integrator: crossings on the switching levels, phase integration for run-ups,
agreement with scipy, determinism, and exact continuation from a saved state."""

import os
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hbm_core as hc
from hbm_core.model.equation import Model
from hbm_core.timedomain.integrator import Integrator, Profile, integrate

import procs


def test_crossings_lie_on_the_levels_and_alternate():
    p = hc.baseline()
    r = integrate(p, 1.1, 0.0, (0, 200.0), omega=0.7)
    assert r.success and len(r.crossings) > 20
    m = Model(p)
    it = Integrator(p)
    # re-integrate to each logged crossing time: x is on the logged level there
    for t_c, lev, d, v, _ in r.crossings[:10]:
        it.reset(0.0, 1.1, 0.0, 0.0, 0.7)
        res = it.advance(t_c, 0.7, wrap_phase=False)
        assert abs(it.x - m.levels[int(lev)]) < 1e-8
        assert np.sign(it.v) == d == np.sign(v)


def test_agrees_with_scipy_dop853_on_a_smooth_orbit():
    p = hc.baseline()
    m = Model(p)
    w = 0.3  # no contact loss: the right-hand side is smooth, scipy needs no events
    tt = np.linspace(0, 60, 301)
    r = integrate(p, 1.2, 0.0, (0, 60), omega=w, t_eval=tt, rtol=1e-11, atol=1e-13)
    ref = solve_ivp(lambda t, y: [y[1], m.acceleration(w * t, y[0], y[1], w)[0]], (0, 60), [1.2, 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=tt)
    np.testing.assert_allclose(r.y_eval[:, 0], ref.y[0], atol=1e-9)


def test_run_up_integrates_the_phase():
    """omega(t) linear: phi = omega0 t + a t^2 / 2 (not omega(t) t)."""
    p = hc.baseline()
    w0, w1, T = 0.4, 0.9, 500.0
    prof = Profile.ramp(0.0, w0, T, w1)
    tt = np.linspace(0, T, 11)
    r = integrate(p, 1.175, 0.0, (0, T), omega=prof, t_eval=tt)
    a = (w1 - w0) / T
    np.testing.assert_allclose(r.y_eval[:, 2], w0 * tt + 0.5 * a * tt**2, rtol=1e-12, atol=1e-9)


def test_torque_profile_changes_the_static_deflection():
    p = hc.baseline()
    r = integrate(p, 1.175, 0.0, (0, 400.0), omega=0.05, Tp=Profile.ramp(0, 0.1, 50, 0.2))
    x_static = Model(p.replace(Tp=0.2)).static_deflection()
    assert abs(r.integrator.x - x_static) < 0.02


def test_deterministic_bit_identical():
    p = hc.baseline()
    a = integrate(p, 1.1, 0.0, (0, 300.0), omega=1.1, t_eval=np.linspace(0, 300, 50))
    b = integrate(p, 1.1, 0.0, (0, 300.0), omega=1.1, t_eval=np.linspace(0, 300, 50))
    assert np.array_equal(a.y_eval, b.y_eval)
    assert np.array_equal(a.crossings, b.crossings)


def test_saved_state_continues_exactly():
    p = hc.baseline()
    it = Integrator(p)
    it.reset(0.0, 1.1, 0.0, 0.0, 1.3)
    it.advance(50.0, 1.3)
    st = it.get_state()
    it.advance(120.0, 1.3)
    ref = it.y.copy()
    it2 = Integrator(p)
    it2.set_state(st)
    it2.advance(120.0, 1.3)
    assert np.array_equal(it2.y, ref)


def test_many_short_advances_match_one_long_one():
    """(omega = 2.2: a stable orbit; at 0.9 the motion is chaotic and any two runs separate)"""
    p = hc.baseline()
    it = Integrator(p, rtol=1e-10, atol=1e-12)
    it.reset(0.0, 1.1, 0.0, 0.0, 2.2)
    for k in range(1, 1001):
        it.advance(0.1 * k, 2.2, wrap_phase=False)
    r = integrate(p, 1.1, 0.0, (0, 100.0), omega=2.2, rtol=1e-10, atol=1e-12)
    assert abs(it.x - r.integrator.x) < 1e-8 and abs(it.v - r.integrator.v) < 1e-8


def test_pure_python_fallback_gives_the_same_trajectory():
    code = ("import numpy as np, hbm_core as hc; from hbm_core.common.jit import HAVE_NUMBA; assert not HAVE_NUMBA;"
            "r = hc.integrate(hc.baseline(), 1.1, 0.0, (0, 20.0), omega=0.7); print(repr(r.integrator.x))")
    out = procs.run([sys.executable, "-c", code], env=dict(os.environ, HBM_CORE_NO_JIT="1"), timeout=600)
    assert out.returncode == 0, out.stderr
    x_py = float(out.stdout.strip().replace("np.float64(", "").rstrip(")"))
    r = integrate(hc.baseline(), 1.1, 0.0, (0, 20.0), omega=0.7)
    assert abs(x_py - r.integrator.x) < 1e-12
