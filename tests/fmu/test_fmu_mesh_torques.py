"""A config_file with mesh data at several torques ([mesh_data] with a table per torque, units = physical): the
mesh follows pinion_torque. By time integration through the FMU, a slow torque ramp (in both coupling modes)
passes through the HBM solutions of the pair at the intermediate torques (GearPair.at_torque: the library's
interpolation) to 1e-4 in DTE RMS; outside the tables' torques the FMU clamps to the end table and says so once,
with status OK; a parameter the tables give, set to another value, is refused; a saved state brings its mesh."""

import math
import shutil
import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.initial import start_state
from hbm_core.frf.nvh import metrics, time_history
from fmu_helpers import Runner

LIGHT = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)
EX = hc.mesh_data_example(torques=True)
T0, T1 = 15.0, 35.0          # the ramp [N m], through the tables at 20 N m and between 20 and 40 N m
TARGETS = (20.0, 30.0)
N_SUB = 32                   # samples per mesh period where the DTE RMS is measured
PERIODS = 16000              # the ramp's length in mesh periods: its lag is first order in the rate (2.3e-4 at
                             # 2000 periods, 5.7e-5 at 8000 in the co-simulation layer), here ~3e-5


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    d = tmp_path_factory.mktemp("mesh")
    for p in EX["drive"] + EX["coast"]:
        shutil.copy(p, d)
    names = lambda f: "[" + ", ".join(f'"{p.rsplit("/", 1)[-1]}"' for p in EX[f]) + "]"   # noqa: E731
    body = "\n".join(f"{k} = {v!r}" for k, v in LIGHT.items())
    cfg = d / "pair.toml"
    cfg.write_text(f"[gear_pair]\n{body}\nT_p = {T0!r}\n\n[mesh_data]\ndrive = {names('drive')}\n"
                   f"coast = {names('coast')}\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp = hc.load_gear_pair(cfg)
    return cfg, gp


def _hbm_dte_rms(gp, T, Omega):
    """DTE RMS [m] of the stable HBM orbit of the pair at the torque T [N m] and mesh frequency Omega [rad/s]."""
    c = gp.at_torque(T).dimensionless()
    s0 = start_state(c.params, Omega / c.scales.omega_n)
    return metrics(time_history(s0.point, c.params, c, n_per_mesh=N_SUB))["dte_rms_um"] * 1e-6


def _ramp(run, Omega, set_torque):
    """One communication step per mesh period along the ramp T0 -> T1 (the torque at each step's middle), and
    at each target torque one period in N_SUB steps: {target: (the torque at that period's middle, DTE RMS)}."""
    Tm = 2 * math.pi / Omega
    rate = (T1 - T0) / (PERIODS * Tm)
    t, out = 0.0, {}
    for _ in range(PERIODS):
        hit = [x for x in TARGETS if T0 + rate * t <= x < T0 + rate * (t + Tm) and x not in out]
        if hit:
            d = []
            for j in range(N_SUB):
                set_torque(T0 + rate * (t + (j + 0.5) * Tm / N_SUB))
                assert run.step(Tm / N_SUB) == "ok"
                t += Tm / N_SUB
                d.append(run.get("dte_m"))
            d = np.array(d)
            out[hit[0]] = (T0 + rate * (t - 0.5 * Tm), float(np.sqrt(np.mean((d - d.mean()) ** 2))))
        else:
            set_torque(T0 + rate * (t + 0.5 * Tm))
            assert run.step(Tm) == "ok"
            t += Tm
    return out


@pytest.mark.parametrize("coupling", ["speed", "flanges"])
def test_a_slow_torque_ramp_passes_through_the_hbm_solutions_at_the_intermediate_torques(unzipdir, config, coupling):
    cfg, gp = config
    Omega = 0.6 * gp.omega_n                           # mesh frequency [rad/s]: omega~ = 0.6 at T0
    ratio = gp.lambda_gd1 / gp.lambda_pd1
    start = dict(units="physical", config_file=str(cfg), init="hbm", pinion_torque=T0)
    if coupling == "speed":
        start |= dict(frequency_input="mesh_frequency", mesh_frequency=Omega)
        set_torque = lambda T: run.set(pinion_torque=T)                               # noqa: E731
    else:   # balanced torques (Eq. 31e): the speed stays, the relative motion is Eq. (31a) at the torque
        start |= dict(coupling="flanges", pinion_speed_start=Omega / gp.z_p, gear_torque=T0 * ratio)
        set_torque = lambda T: run.set(pinion_torque=T, gear_torque=T * ratio)       # noqa: E731
    run = Runner(unzipdir, start)
    assert not run.messages("warning", "error"), run.log
    assert any("mesh follows pinion_torque" in m for m in run.messages("ok"))
    assert run.get("k_d1") == pytest.approx(gp.k_d1, rel=1e-12)       # reads back the mesh at the start
    got = _ramp(run, Omega, set_torque)
    assert not run.messages("warning", "error")
    run.free()
    hbm = {}
    for x, (T, rms) in got.items():
        hbm[x] = _hbm_dte_rms(gp, T, Omega)
        assert abs(rms / hbm[x] - 1) < 1e-4, (coupling, T, rms, hbm[x])
    assert abs(hbm[30.0] / hbm[20.0] - 1) > 0.03        # the torques' meshes differ: the check can fail


def test_outside_the_tables_torques_the_fmu_clamps_and_says_so_once_with_status_ok(unzipdir, config):
    """A start at 45 N m (above 40) starts on the HBM orbit of the 40 N m mesh under 45 N m; going below 10 N m
    and above 40 N m again later: one notice (status OK, logEvents) in all; the step statuses stay OK."""
    cfg, gp = config
    Omega = 0.6 * gp.omega_n
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), init="hbm", pinion_torque=45.0,
                                frequency_input="mesh_frequency", mesh_frequency=Omega))
    assert not run.messages("warning", "error"), run.log
    clamped = gp.at_torque(40.0)
    by_hand = hc.GearPair(**(clamped.to_dict() | {"T_p": 45.0}))      # the 40 N m mesh, loaded with 45 N m
    c = by_hand.dimensionless()
    s0 = start_state(c.params, Omega / c.scales.omega_n)
    assert run.get("init_rms") == pytest.approx(s0.point.rms, rel=1e-9)
    h = 2 * math.pi / Omega / 8
    for T in (45.0, 5.0, 0.0, 25.0, 50.0):
        assert run.set(pinion_torque=T) == "ok" and run.step(h) == "ok"
    notes = [(s, c, m) for s, c, m in run.log if "outside the torques of the mesh data" in m]
    run.free()
    assert len(notes) == 1 and notes[0][:2] == ("ok", "logEvents"), notes
    assert "10 ... 40 N.m" in notes[0][2] and "40 N.m table's" in notes[0][2]


def test_a_parameter_the_tables_give_is_refused_and_a_saved_state_brings_its_mesh(unzipdir, config):
    cfg, gp = config
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), k_d1=2e8), init=False)
    assert run.initialize() == "error"
    assert any("k_d1" in m and "mesh data" in m for m in run.errors()), run.errors()
    run.free()
    Omega = 0.6 * gp.omega_n
    h = 2 * math.pi / Omega / 16
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), init="hbm", pinion_torque=T0,
                                frequency_input="mesh_frequency", mesh_frequency=Omega))
    for _ in range(16):
        run.step(h)
    run.set(pinion_torque=33.0)
    state = run.fmu.serializeFMUstate(run.fmu.getFMUstate())
    t_saved = run.t
    first = []
    for _ in range(40):
        assert run.step(h) == "ok"
        first.append(run.get("dte_m"))
    run.free()
    other = Runner(unzipdir, dict(units="physical", config_file=str(cfg), init="hbm", pinion_torque=T0,
                                  frequency_input="mesh_frequency", mesh_frequency=Omega))
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(state))
    other.t = t_saved
    again = []
    for _ in range(40):
        assert other.step(h) == "ok"
        again.append(other.get("dte_m"))
    other.free()
    assert again == first
