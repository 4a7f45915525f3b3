"""coupling = flanges: the gear pair between two flanges (torques in, both shafts' angles and speeds out), on the
session's FMU (a structural parameter, no other build): with balanced torques the relative motion is the HBM
orbit, a torque step changes the speeds as the rigid-body equation says, and a strict C master runs it (status
OK throughout, state save/restore, retryable and refused steps) as fmpy does."""

import math

import numpy as np
import pytest

from fmu_src.si import PHYSICAL_DEFAULTS
from fmu_helpers import FmpyScript, Runner, only_path_env, run_c
from test_fmu import hbm_orbit

D = PHYSICAL_DEFAULTS
N = D["lambda_gd1"] / D["lambda_pd1"]            # the rigid-body ratio of Eq. 16 at the mean radii
W = 0.6                                          # omega~: two stable orbits coexist (the upper one impacts)


def _flanges(unzipdir, **kw):
    r = Runner(unzipdir, dict(units="physical", coupling="flanges", init="hbm", **kw), init=False)
    r.fmu.enterInitializationMode()
    return r


def _scales(r):
    """(omega_n, torque scale, I_g) of the instance in Initialization Mode."""
    wn = r.get("omega_n")
    return wn, D["b"] * wn ** 2 * D["I_p"] / D["lambda_pd1"], r.get("I_g")


def test_balanced_torques_give_the_hbm_orbit_and_a_torque_step_the_rigid_body_law(unzipdir, baseline_branch):
    prob, X, s = hbm_orbit(baseline_branch, W, "stable-max")
    probe = _flanges(unzipdir)
    wn, tq, I_g = _scales(probe)
    probe.free()
    speed = W * wn / D["z_p"]
    Tp = 0.1 * tq                                   # the baseline's T~p = 0.1
    r = _flanges(unzipdir, pinion_speed_start=speed, pinion_torque=Tp, gear_torque=Tp * N)
    assert r.status(r.fmu.exitInitializationMode) == "ok" and not r.messages("warning", "error")
    assert r.get("init_rms") == pytest.approx(s.rms, rel=1e-9)
    # at the start: on the orbit, turning at the start speed (pinion), the gear at speed / n, plus the
    # shares of the mesh vibration
    assert r.get("pinion_speed_out") == pytest.approx(speed, rel=0.02)
    assert r.get("gear_speed_out") == pytest.approx(speed / N, rel=0.02)
    T = 2 * np.pi / (W * wn)
    dev = []
    for k in range(50 * 50):                         # 50 mesh periods at T/50
        assert r.step(T / 50) == "ok"
        if k % 5 == 4:
            x, td = r.get("x", "time_dimless")
            dev.append(abs(x - prob.orbit(X, W * td)[0]))
    assert max(dev) < 1e-6, max(dev)
    # the rigid body: 50 mesh periods are 5 pinion revolutions (z_p = 10) at the start speed
    assert r.get("pinion_angle") == pytest.approx(50 * 2 * np.pi / D["z_p"], rel=1e-3)

    # a torque step on the pinion: J theta_r'' = T_p - T_g / n (J = I_p + I_g / n^2) through the ports alone,
    # I_p theta_p' + (I_g / n) theta_g' = J theta_r' (the mesh's shares cancel)
    J = D["I_p"] + I_g / N ** 2
    L = lambda: D["I_p"] * r.get("pinion_speed_out") + I_g / N * r.get("gear_speed_out")   # noqa: E731
    A = lambda: D["I_p"] * r.get("pinion_angle") + I_g / N * r.get("gear_angle")          # noqa: E731
    L0, A0, w0, t0 = L(), A(), L() / J, r.t
    assert L0 == pytest.approx(J * speed, rel=1e-12)
    dT = 0.3 * Tp
    r.set(pinion_torque=Tp + dT)
    speeds = []
    for k in range(20 * 50):
        assert r.step(T / 50) == "ok"
        speeds.append(r.get("pinion_speed_out"))
    dt = r.t - t0
    assert L() - L0 == pytest.approx(dT * dt, rel=1e-9)
    assert A() - A0 == pytest.approx(J * (w0 * dt + 0.5 * dT / J * dt ** 2), rel=1e-9)
    # the pinion speed itself follows the rigid body's ramp, within its share of the mesh vibration
    ts = t0 + T / 50 * np.arange(1, len(speeds) + 1)
    ramp = speed + dT / J * (ts - t0)
    assert np.max(np.abs(np.array(speeds) - ramp)) < 0.02 * speed
    assert speeds[-1] > speed + 0.5 * dT / J * dt
    r.free()


def test_flanges_in_a_strict_c_master_and_in_fmpy(master, unzipdir, vr):
    """Status OK at every call of a run (no Warning: fmusim would stop), the state saved and restored
    bit for bit, a NaN torque discarded (the step can be retried), torques that would turn the pinion
    backwards discarded, the same numbers in fmpy; coupling = flanges in dimensionless units refused."""
    tq = 109.2                                       # N m per unit of T~p at the start values
    out = ",".join(str(vr[n]) for n in ("x", "pinion_speed_out", "gear_speed_out", "pinion_angle", "gear_angle",
                                        "mesh_force_N"))
    h = 2e-5
    script = ["inst", "g", "seti", vr["coupling_int"], 2, "seti", vr["units_int"], 2, "seti", vr["init_int"], 3,
              "setr", vr["pinion_speed_start"], 130.0, "setr", vr["pinion_torque"], 0.1 * tq,
              "setr", vr["gear_torque"], 0.1 * tq * N, "setup", 0, "enter", "exit",
              "runv", 20, h, out, "getstate", "runv", 10, h, out, "setstate", "stepat", 20 * h, h, "runv", 9, h, out,
              "setr", vr["pinion_torque"], "nan", "step", h, "setr", vr["pinion_torque"], 0.1 * tq,
              "setr", vr["gear_torque"], 1e9, "step", h, "setr", vr["gear_torque"], 0.1 * tq * N, "step", h,
              "setr", vr["pinion_torque"], 0.13 * tq, "runv", 20, h, out, "free",   # a torque step
              "inst", "d", "seti", vr["coupling_int"], 2, "setup", 0, "enter", "exit", "free"]
    rc, lines, logs, err = run_c(master, unzipdir, script)
    assert rc == 0, err[-2000:]
    st = [ln for ln in lines if not ln.startswith("v ")]
    assert st[st.index("exit ok"):st.index("free done")] == [
        "exit ok", "runv ok", "getstate ok", "runv ok", "setstate ok", "stepat ok", "runv ok", "setr ok", "step discard",
        "setr ok", "setr ok", "step discard", "setr ok", "step ok", "setr ok", "runv ok"], st
    assert st[-2:] == ["exit error", "free done"]
    rows = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
    assert rows.shape == (59, 7) and np.array_equal(rows[21:30, 1:], rows[30:39, 1:])   # restored: bit for bit
    first = logs.index(next(ln for ln in logs if " g " in ln))
    assert not [ln for ln in logs[first:] if " g " in ln and ln.split()[2] not in ("ok", "discard")]
    assert any("would turn the pinion backwards" in ln for ln in logs)
    assert any("coupling = flanges needs units = physical" in ln or
               ("coupling" in ln and "needs units = physical" in ln) for ln in logs)
    # the speeds turn at 130 rad/s (pinion) and 130 / n (gear), with the mesh's shares
    assert np.all(np.abs(rows[:, 2] - 130.0) < 3.0) and np.all(np.abs(rows[:, 3] * N - 130.0) < 3.0)
    fm, _ = FmpyScript(unzipdir).run(script)
    frows = np.array([[float(v) for v in ln.split()[1:]] for ln in fm if ln.startswith("v ")])
    assert np.max(np.abs(frows[:, 1:] - rows[:, 1:]), axis=0).tolist() == [0.0] * 6   # the same code: bit for bit
    assert math.isfinite(rows[-1, -1])
    # the binary steps natively (cosim.flange_step_core); without its native entry points it steps the flange
    # model in Python (TwoFlanges.advance): the same numbers, bit for bit, also after the torque step
    rc, plines, _, err = run_c(master, unzipdir, script, env={**only_path_env(), "HBM_CORE_FMU_NATIVE": "0"})
    assert rc == 0, err[-2000:]
    prows = np.array([[float(v) for v in ln.split()[1:]] for ln in plines if ln.startswith("v ")])
    assert np.array_equal(prows, rows)
    I_g = D["I_p"] * N ** 2 / 0.75                            # the start values: sigma = 0.75 (Eq. 18c)
    L = D["I_p"] * rows[:, 2] + I_g / N * rows[:, 3]          # the torque step: dL/dt = T_p - T_g / n
    assert L[-1] - L[38] == pytest.approx(0.03 * tq * 20 * h, rel=1e-9)    # the 20 steps of the last runv
