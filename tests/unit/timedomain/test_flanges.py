"""The two-flange gear pair of hbm_core.timedomain.flanges (monolithic, torques piecewise constant): with
balanced torques (T_g = n T_p, Eq. 31e) the relative motion is Eq. (31a)'s, bit for bit, at a constant speed;
with unbalanced ones the rigid-body law J theta_r'' = T_p - T_g / n holds through the shafts' speeds and angles."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.model.physical import pinion_scales
from hbm_core.timedomain.flanges import FlangeScales, integrate_flanges
from hbm_core.timedomain.integrator import Integrator

G = dict(b=2e-5, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026, lambda_gd1=0.1119, z_p=10)


@pytest.fixture(scope="module")
def pair():
    p = hc.baseline()
    sc = pinion_scales(p.sigma, G["b"], G["k_d1"], G["I_p"], G["lambda_pd1"], G["lambda_gd1"])
    n = G["lambda_gd1"] / G["lambda_pd1"]
    return p, FlangeScales.of({**G, "I_g": n ** 2 * G["I_p"] / p.sigma}, sc)


def test_balanced_torques_are_eq_31a_at_a_constant_speed(pair):
    p, fs = pair
    w, T = 0.6, 2 * np.pi / 0.6
    ts = np.linspace(0.0, 20 * T, 401)
    rows = integrate_flanges(p, fs, 1.2, 0.0, w, ts, [p.Tp] * 400, [p.Tp] * 400, rtol=1e-8, atol=1e-10)
    it = Integrator(p, rtol=1e-8, atol=1e-10)
    it.reset(0.0, 1.2, 0.0, 0.0, w)
    ref = []
    for t in ts[1:]:
        it.advance(float(t), omega=w)
        ref.append((it.x, it.v))
    assert np.array_equal(rows[1:, 1:3], np.array(ref))          # the relative motion: Eq. (31a) itself
    assert np.all(rows[:, 3] == w)                                # the rigid body keeps its speed
    wz = fs.omega_n / fs.z_p
    # the shafts: the rigid speed plus their shares of the mesh vibration, which carry no momentum
    L = fs.I_p * rows[:, 5] + fs.I_g / fs.n * rows[:, 7]
    assert L == pytest.approx(fs.inertia * w * wz, rel=1e-12)
    assert np.ptp(rows[:, 5]) > 1e-3 * w * wz                      # the pinion does vibrate


def test_a_torque_step_changes_the_speeds_as_the_rigid_body_equation_says(pair):
    p, fs = pair
    w, T = 0.6, 2 * np.pi / 0.6
    ts = np.linspace(0.0, 40 * T, 801)
    Tp = np.where(ts[:-1] < 10 * T, p.Tp, 1.5 * p.Tp)             # a step of the drive torque at 10 periods
    rows = integrate_flanges(p, fs, 1.2, 0.0, w, ts, Tp, [p.Tp] * 800)
    # SI: J dOmega_r/dt = dT, with t = t~ / omega_n and T = T~ torque scale
    dT = 0.5 * p.Tp * fs.torque
    t_si = (ts - 10 * T) / fs.omega_n
    after = ts >= 10 * T
    L = fs.I_p * rows[:, 5] + fs.I_g / fs.n * rows[:, 7]
    L0 = fs.inertia * w * fs.omega_n / fs.z_p
    assert L[~after] == pytest.approx(L0, rel=1e-12)
    assert L[after] - L0 == pytest.approx(dT * t_si[after], rel=1e-9, abs=1e-12)
    A = fs.I_p * rows[:, 4] + fs.I_g / fs.n * rows[:, 6]
    t_all = ts / fs.omega_n
    expect = L0 * t_all + 0.5 * dT * np.clip(t_si, 0, None) ** 2
    assert A == pytest.approx(expect, rel=1e-9, abs=1e-12)
    # the mesh frequency of the rigid body: d omega~/dt~ = kappa (T~p - T~gp)
    kappa = fs.eps * p.sigma / (1 + p.sigma)
    assert rows[-1, 3] == pytest.approx(w + kappa * 0.5 * p.Tp * 30 * T, rel=1e-12)
