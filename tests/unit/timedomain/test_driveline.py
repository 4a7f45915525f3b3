"""hbm_core.timedomain.driveline: the monolithic integration of engine -- propshaft -- two-flange gear pair --
axle -- vehicle keeps the laws the assembled equations have: the angular momentum referred to the pinion
changes by the external torques alone, and the energy balance closes."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.common.errors import ParameterError
from hbm_core.model.physical import GearPair
from hbm_core.timedomain.driveline import Driveline, DrivelineStart, Inertia, Shaft, integrate_driveline
from hbm_core.timedomain.flanges import FlangeScales

PAIR = dict(b=2e-5, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026, lambda_gd1=0.1119, z_p=10, z_g=43)   # Table 2


@pytest.fixture(scope="module")
def run():
    gp = GearPair.from_dimensionless(hc.baseline(), **PAIR)
    conv = gp.dimensionless()
    fs = FlangeScales.of(dict(PAIR, I_g=gp.I_g), conv.scales)
    T, n = 30.0, fs.n
    dl = Driveline(Inertia(0.15, T, 45.0, 0.0), Shaft(3000.0, 2.0), Shaft(20000.0, 10.0), Inertia(5.0, c0=n * T))
    x0 = hc.Model(conv.params.replace(Tp=T / fs.torque)).static_deflection(0.0)
    # a start that is not steady: the shafts untwisted, so the torques build up and the mesh rings
    start = DrivelineStart(0.0, 150.0, 0.0, 150.0, x0, 0.0, 0.0, 0.0, 150.0 / n)
    ts = np.linspace(0.0, 0.008, 41)
    return integrate_driveline(conv.params, fs, dl, start, 0.008, ts), fs, dl


def test_momentum_changes_by_the_external_torques_alone(run):
    r, fs, dl = run
    L = (dl.engine.J * r.omega_e + fs.I_p * r.omega_p + (fs.I_g * r.omega_g + dl.vehicle.J * r.omega_v) / fs.n)
    expected = L[0] + (dl.engine.T_drive1 - dl.vehicle.c0 / fs.n) * r.t
    np.testing.assert_allclose(L, expected, rtol=0, atol=1e-9 * L[0])
    assert np.ptp(r.T_prop) > 10.0 and r.events > 0          # the shafts and the mesh do work


def test_energy_balance_closes(run):
    r, _, _ = run
    E = r.energy
    assert E["W_drive"][-1] > 50.0
    assert np.max(np.abs(E["residual"])) < 1e-9 * E["W_drive"][-1]
    assert np.all(np.diff(E["D_shafts"]) >= 0) and np.all(np.diff(E["D_mesh"]) >= 0)


def test_bad_input_is_a_parameter_error(run):
    r, fs, dl = run
    start = DrivelineStart(0, 1, 0, 1, 1.2, 0, 0, 0, 0.2)
    with pytest.raises(ParameterError, match="t_end"):
        integrate_driveline(hc.baseline(), fs, dl, start, 0.0)
    with pytest.raises(ParameterError, match="t_samples"):
        integrate_driveline(hc.baseline(), fs, dl, start, 0.01, [0.0, 0.02])
    with pytest.raises(ParameterError, match="J"):
        Inertia(0.0)
    with pytest.raises(ParameterError, match="k"):
        Shaft(-1.0)
