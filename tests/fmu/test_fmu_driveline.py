"""The gear pair in a driveline: two FMUs in libcosim.

SpeedSource.fmu (fmu_src/speed_source.py, built with the project's binary) drives the gear pair's
pinion_speed; the gear pair, in SI units, starts on the HBM orbit at that speed, and its mesh force and
mesh torques are checked against hbm_core's model on the orbit. docs/driveline.md's example runs as
written.
"""

import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.hbm.problem import HBMProblem, newton
from hbm_core.frf.initial import start_state

import procs
from test_fmu_interface import SCALES, Z_P, expected_port_outputs

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def speed_source(tmp_path_factory):
    from fmu_src.build import build_speed_source
    path, problems = build_speed_source(tmp_path_factory.mktemp("motor"))
    assert problems == []
    return str(path)


def _system(gear_fmu, motor_fmu, motor, gear_start, step_ns):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=step_ns)
    m = ex.add_local_slave(CosimLocalSlave(fmu_path=motor_fmu, instance_name="motor"))
    g = ex.add_local_slave(CosimLocalSlave(fmu_path=gear_fmu, instance_name="gear"))
    mv = {v.name.decode(): v.reference for v in ex.slave_variables(m)}
    gv = {v.name.decode(): v.reference for v in ex.slave_variables(g)}
    for k, v in motor.items():
        ex.real_initial_value(m, mv[k], v)
    for k, v in gear_start.items():
        (ex.integer_initial_value if isinstance(v, int) else ex.real_initial_value)(g, gv[k], v)
    ex.connect_real_variables(m, mv["speed"], g, gv["pinion_speed"])
    return ex, g, gv


def test_speed_source_drives_the_gear_pair_on_its_hbm_orbit_in_libcosim(fmu_path, speed_source):
    """Motor at 130 rad/s -> pinion_speed; gear pair physical, init = hbm (set through the Integer aliases:
    libcosim ignores Enumerations). libcosim passes the speed during initialisation, so the gear pair starts
    on the orbit at 130 rad/s (init_rms is that solution's, not the one at the start value's speed); over 10
    mesh periods x, the mesh force and both mesh torques are hbm_core's on that orbit."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver
    speed = 130.0
    w = speed * Z_P / SCALES.omega_n
    step_ns = 50_000                                   # 50 us (~97 steps per mesh period)
    n = int(10 * 2 * np.pi / (w * SCALES.omega_n) / 50e-6)
    ex, g, gv = _system(fmu_path, speed_source, dict(speed_start=speed, speed_end=speed),
                        dict(units_int=2, init_int=3), step_ns)
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    last = CosimObserver.create_last_value()
    ex.add_observer(last)
    names = ["time_dimless", "x", "v", "mesh_force_N", "pinion_mesh_torque", "gear_mesh_torque", "pinion_speed"]
    for k in names:
        obs.start_time_series(g, value_reference=gv[k], variable_type=CosimVariableType.REAL)
    assert ex.simulate_until(target_time=n * step_ns)
    a = {k: np.array(obs.time_series_real_samples(g, gv[k], 1, n)[2]) for k in names}
    t_ns = np.array(obs.time_series_real_samples(g, gv["x"], 1, n)[0])
    assert len(t_ns) == n and np.all(a["pinion_speed"] == speed)
    np.testing.assert_allclose(a["time_dimless"], t_ns * 1e-9 * SCALES.omega_n, rtol=1e-12)
    p = hc.baseline()
    s0 = start_state(p, w)
    (rms,) = last.last_real_values(g, [gv["init_rms"]])
    assert rms == pytest.approx(s0.point.rms, rel=1e-9)
    prob = HBMProblem(p, R=128)
    sol = newton(prob, np.pad(s0.point.X, (0, prob.n - s0.point.X.size)), w)
    x_h = prob.orbit(sol.X, w * a["time_dimless"])
    v_h = w * prob.orbit(sol.X, w * a["time_dimless"], 1)
    np.testing.assert_allclose(a["x"], x_h, atol=1e-5)
    W, tp, tg = expected_port_outputs(p, w, a["time_dimless"], x_h, v_h, SCALES)
    scale = np.max(np.abs(W))
    np.testing.assert_allclose(a["mesh_force_N"], W, atol=2e-5 * scale)
    np.testing.assert_allclose(a["pinion_mesh_torque"], tp, atol=2e-5 * scale * SCALES.lambda_pd1)
    np.testing.assert_allclose(a["gear_mesh_torque"], tg, atol=2e-5 * scale * SCALES.lambda_gd1)
    # a real dynamic load: on the impacting orbit the torque swings by many times the static 10.9 N m
    assert np.ptp(a["pinion_mesh_torque"]) > 10 * 0.1 * SCALES.torque


def test_docs_driveline_example_runs_as_written(tmp_path):
    """docs/driveline.md: its Python example, run from a scratch folder, builds both FMUs, runs the
    system and writes the plot; the jump at the fold shows in what it prints."""
    text = (ROOT / "docs" / "driveline.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)
    assert len(blocks) == 1
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    r = procs.run([sys.executable, "-c", blocks[0]], cwd=tmp_path, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "driveline.png").stat().st_size > 10_000
    m = re.search(r"fold at ([\d.]+) rad/s; pinion torque peak-to-peak (\d+) N m below it, (\d+) N m above it",
                  r.stdout)
    assert m, r.stdout
    assert m.group(0) in text                          # the page shows what it prints
    assert float(m.group(1)) == pytest.approx(0.8374 * SCALES.omega_n / Z_P, rel=1e-3)
    assert int(m.group(2)) > 3 * int(m.group(3))
