"""The HypoidGearPair FMU, driven by fmpy, against the library's HBM branches.

In this process the FMU runs the host's hbm_core (pythonfmu loads it in-process);
test_bundled_copy_runs_without_the_repo runs the bundled copy in a subprocess.
"""

import json
import math
import os
import re
import sys
import textwrap
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import hbm_core as hc
from hbm_core.frf.response import solutions_at
from hbm_core.hbm.problem import HBMProblem, newton

import procs
from fmu_helpers import Runner

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def hbm_orbit(branch, omega, rule, R=128):
    """The picked HBM solution at omega, refined to R harmonics (pointwise accurate to ~1e-6)."""
    sols = solutions_at(branch, omega)
    st = [s for s in sols if s.stable]
    s = max(st, key=lambda q: q.rms) if rule == "stable-max" else min(st, key=lambda q: q.rms)
    prob = HBMProblem(branch.params, R=R)
    X = np.zeros(prob.n)
    X[: s.X.size] = s.X
    r = newton(prob, X, omega)
    assert r.success
    return prob, r.X, s


# --------------------------------------------------------------------------------------------- quality
def test_model_description_quality(fmu_path):
    assert validate_fmu(fmu_path) == []
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        names = z.namelist()
    assert "resources/hbm_core/model/equation.py" in names and "resources/hypoid_gear_pair.py" in names
    assert "resources/hgp_runtime.py" in names and "resources/hgp_runtime.json" in names
    # the project's binaries only (pythonfmu 0.7's would turn every error into Fatal): linux64, and win64
    # where mingw-w64 built it
    import shutil
    expected = ["binaries/linux64/HypoidGearPair.so"] + (["binaries/win64/HypoidGearPair.dll"]
                                                         if shutil.which("x86_64-w64-mingw32-gcc") else [])
    assert sorted(n for n in names if n.startswith("binaries/")) == expected
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    de = root.find("DefaultExperiment")
    assert de is not None and float(de.get("stopTime")) > 0 and float(de.get("stepSize")) > 0
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    assert {"rad/s", "N.m", "m", "N", "rad"} <= units
    cats = {c.get("name") for c in root.find("LogCategories")}
    assert {"logInit", "logHBM", "logEvents", "logStatusError"} <= cats
    by_name = {}
    for sv in root.find("ModelVariables"):
        assert sv.get("description"), sv.get("name")
        real = sv.find("Real")
        if real is not None:
            assert real.get("unit") in units, sv.get("name")
        by_name[sv.get("name")] = sv
    for name in ("k_d2", "k_d3", "k_d4", "k_d5", "k_d6", "k_d7", "lambda_gc7", "e3", "zeta", "sigma", "r_k",
                 "r_da", "r_p", "r_g", "config_file", "init", "hbm_branch"):
        assert by_name[name].get("causality") == "parameter"
    for name in ("omega", "Tp", "mesh_frequency", "pinion_torque"):
        assert by_name[name].get("causality") == "input"
    assert by_name["mesh_frequency"].find("Real").get("unit") == "rad/s"
    assert by_name["pinion_torque"].find("Real").get("unit") == "N.m"
    assert by_name["dte_m"].find("Real").get("unit") == "m"
    assert by_name["mesh_force_N"].find("Real").get("unit") == "N"
    for name in ("contact", "impacts"):
        assert by_name[name].get("variability") == "discrete" and by_name[name].find("Integer") is not None


# --------------------------------------------------------------------------------------------- HBM start
@pytest.mark.parametrize("omega,rule", [(0.3, "stable-max"), (0.6, "stable-max"), (0.6, "stable-min"),
                                        (2.2, "stable-max")])
def test_hbm_start_stays_on_the_orbit(unzipdir, baseline_branch, omega, rule):
    """Low frequency (unique), both coexisting stable solutions at 0.6, above resonance: 50 periods within 1e-5."""
    prob, X, s = hbm_orbit(baseline_branch, omega, rule)
    run = Runner(unzipdir, dict(init="hbm", omega=omega, hbm_branch=rule))
    assert run.get("init_rms") == pytest.approx(s.rms, rel=1e-9)
    start = [(st, m) for st, c, m in run.log if c == "logHBM" and "HBM start" in m]
    assert start and all(st == "ok" for st, _ in start)   # a notice, never a Warning
    said = float(re.search(r"HBM state error (\S+) ", start[-1][1]).group(1))   # the same orbit's estimate:
    assert said == pytest.approx(s.state_error, rel=0.05) or max(said, s.state_error) < 1e-9   # (noise if smooth)
    T = 2 * np.pi / omega
    h = T / 50
    dev = []
    x0 = run.get("x")
    dev.append(abs(x0 - prob.orbit(X, 0.0)[0]))
    for k in range(1, 50 * 50 + 1):
        assert run.step(h) == "ok"
        if k % 5 == 0:
            x, phase = run.get("x", "phase")
            dev.append(abs(x - prob.orbit(X, omega * run.t)[0]))
    run.free()
    assert max(dev) < 1e-5, max(dev)


def _settle(run, omega, periods, per_step=10):
    T = 2 * np.pi / omega
    for _ in range(periods * per_step):
        assert run.step(T / per_step) == "ok"
    # mean / RMS over one more period, finely sampled (trapezoid on a periodic signal)
    n = 2000
    xs = []
    for _ in range(n):
        assert run.step(T / n) == "ok"
        xs.append(run.get("x"))
    xs = np.array(xs)
    mean = xs.mean()
    return mean, math.sqrt(max(np.mean(xs**2) - mean**2, 0.0))


def test_from_rest_converges_to_the_stable_solution(unzipdir, baseline_branch):
    run = Runner(unzipdir, dict(init="rest", omega=0.3))
    mean, rms = _settle(run, 0.3, 300)
    run.free()
    (s,) = solutions_at(baseline_branch, 0.3)
    assert mean == pytest.approx(s.mean, rel=1e-4) and rms == pytest.approx(s.rms, rel=1e-4)


def test_different_starts_reach_different_coexisting_solutions(unzipdir, baseline_branch):
    w = 0.6
    stable = [s for s in solutions_at(baseline_branch, w) if s.stable]
    assert len(stable) == 2
    reached = set()
    # the small solution's basin is a thin band (found by a scan with hbm_core.timedomain.sweeps.steady_state);
    # (1.5, 0.625) lies inside it, the others in the large solution's basin
    for x0, v0 in ((1.175, 0.0), (1.5, 0.625), (3.0, 0.0)):
        run = Runner(unzipdir, dict(init="state", omega=w, x0=x0, v0=v0))
        mean, rms = _settle(run, w, 400)
        run.free()
        best = min(range(2), key=lambda i: abs(stable[i].rms - rms))
        assert rms == pytest.approx(stable[best].rms, rel=1e-4)
        assert mean == pytest.approx(stable[best].mean, rel=1e-4)
        reached.add(best)
    assert reached == {0, 1}


# --------------------------------------------------------------------------------------------- unstable start
def test_unstable_start_departs_and_settles_on_a_stable_solution(unzipdir, baseline_branch):
    w = 0.6
    sols = solutions_at(baseline_branch, w)
    iu = next(i for i, s in enumerate(sols) if not s.stable)
    run = Runner(unzipdir, dict(init="hbm", omega=w, hbm_branch="index", hbm_index=iu))
    assert run.get("init_stable") is False or run.get("init_stable") == 0
    mean, rms = _settle(run, w, 400)
    run.free()
    assert abs(rms - sols[iu].rms) > 1e-2
    stable = [s for s in sols if s.stable]
    assert min(abs(s.rms - rms) / s.rms for s in stable) < 1e-4


def test_unstable_start_in_the_period_doubling_range_goes_non_period_one(unzipdir, baseline_branch):
    w = 1.2
    sols = solutions_at(baseline_branch, w)
    assert len(sols) == 1 and not sols[0].stable
    run = Runner(unzipdir, dict(init="hbm", omega=w, hbm_branch="index", hbm_index=0))
    T = 2 * np.pi / w
    poincare = []
    for k in range(400 * 10):
        assert run.step(T / 10) == "ok"
        if k % 10 == 9 and k > 300 * 10:
            poincare.append(run.get("x"))
    run.free()
    assert np.ptp(poincare) > 1e-2  # not period-one: Poincare samples spread
    # and it left the HBM orbit
    prob = HBMProblem(baseline_branch.params)
    assert abs(np.mean(poincare) - prob.orbit(sols[0].X, 0.0)[0]) > 1e-3 or np.ptp(poincare) > 1e-2


def test_no_stable_solution_is_an_error_with_the_reason(unzipdir):
    run = Runner(unzipdir, dict(init="hbm", omega=1.2, hbm_branch="stable-max"), init=False)
    assert run.initialize() == "error"
    errs = run.errors()
    assert any("none of the 1 period-one solutions at this frequency is stable" in m for m in errs), errs
    assert run.step(0.1) == "error"  # the instance stays failed (FMI error state) until reset or freed
    run.free()


# --------------------------------------------------------------------------------------------- run-up / down
def _stepped_sweep(unzipdir, omegas, per_step=20, max_periods=3000, tol=1e-8):
    """The frequency input stepped through ``omegas``, the state carried over; at each frequency the FMU
    runs until its Poincare samples (x, x' once per mesh period) repeat within tol, or max_periods.
    Returns the RMS of x over the last period at each frequency."""
    run = Runner(unzipdir, dict(init="hbm", omega=float(omegas[0]), hbm_branch="stable-max"))
    out = []
    for w in omegas:
        run.set(omega=float(w))
        T = 2 * np.pi / w
        last = None
        for _ in range(max_periods):
            xs = []
            for _ in range(per_step):
                assert run.step(T / per_step) == "ok"
                xs.append(run.get("x"))
            y = np.array(run.get("x", "v"))
            if last is not None and np.max(np.abs(y - last)) < tol:
                break
            last = y
        out.append(np.std(xs))
    run.free()
    return np.array(out)


def test_run_up_and_run_down_jump_at_the_hbm_folds(unzipdir, baseline_branch):
    """A stepped run-up and run-down of the frequency input from the upper (double-sided impact) resonance
    branch: the motion leaves that branch at the first frequency step past its HBM fold (resolution d)."""
    folds = [e.omega for e in baseline_branch.events_of("fold")]
    top, bottom = max(folds), min(folds)       # 0.8374 and 0.4419
    d = 0.002
    for fold, sign in ((top, 1.0), (bottom, -1.0)):
        omegas = fold + sign * d * np.array([-2.5, -1.5, -0.5, 0.5, 1.5])
        rms = _stepped_sweep(unzipdir, omegas)
        jumps = np.abs(np.diff(rms)) / rms[:-1] > 0.2
        assert list(jumps) == [False, False, True, False] or list(jumps) == [False, False, True, True], \
            (omegas, rms)


# --------------------------------------------------------------------------------------------- stepping
def test_coarse_and_variable_steps_give_the_same_trajectory(unzipdir):
    w = 2.2
    T = 2 * np.pi / w
    checkpoints = np.arange(1, 21) * T
    results = []
    rng = np.random.default_rng(3)
    for mode in ("fine", "coarse", "variable"):
        run = Runner(unzipdir, dict(init="hbm", omega=w))
        xs = []
        for tc in checkpoints:
            while run.t < tc - 1e-12:
                h = {"fine": T / 100, "coarse": T, "variable": rng.uniform(0.01, 0.6) * T}[mode]
                assert run.step(min(h, tc - run.t)) == "ok"
            xs.append(run.get("x"))
        run.free()
        results.append(np.array(xs))
    assert np.max(np.abs(results[0] - results[1])) < 1e-7
    assert np.max(np.abs(results[0] - results[2])) < 1e-7


def test_fmu_state_get_set_and_serialize_reproduce_exactly(unzipdir):
    def trajectory(r, n=300):
        out = []
        for _ in range(n):
            r.step(0.05)
            out.append(r.get("x", "v", "impacts"))
        return out

    run = Runner(unzipdir, dict(init="rest", omega=0.7))
    for _ in range(200):
        run.step(0.05)
    state = run.fmu.getFMUstate()
    blob = run.fmu.serializeFMUstate(state)
    t_save = run.t
    ref = trajectory(run)
    run.fmu.setFMUstate(state)
    run.t = t_save
    assert trajectory(run) == ref
    # a fresh instance from the serialized bytes
    other = Runner(unzipdir, dict(init="rest", omega=0.7))
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.t = t_save
    assert trajectory(other) == ref
    run.free()
    other.free()


def test_two_instances_stay_independent(unzipdir):
    def alone(start):
        r = Runner(unzipdir, start)
        xs = [r.get("x")] + [(r.step(0.1), r.get("x"))[1] for _ in range(200)]
        r.free()
        return xs
    a_ref = alone(dict(init="rest", omega=0.7))
    b_ref = alone(dict(init="rest", omega=1.1, r_k=0.5, sigma=0.9))
    a = Runner(unzipdir, dict(init="rest", omega=0.7))
    b = Runner(unzipdir, dict(init="rest", omega=1.1, r_k=0.5, sigma=0.9))
    xa, xb = [a.get("x")], [b.get("x")]
    for _ in range(200):
        a.step(0.1)
        b.step(0.1)
        xa.append(a.get("x"))
        xb.append(b.get("x"))
    a.free()
    b.free()
    assert xa == a_ref and xb == b_ref and xa != xb


# --------------------------------------------------------------------------------------------- physical units
def test_physical_units_follow_the_converter(unzipdir, tmp_path):
    """units = physical with a config_file [gear_pair] table (no excitation, damping as c_d1, c_c1): time
    in s, mesh frequency in rad/s, torque in N.m, DTE in m, force in N, and x the dimensionless integration
    of the table's conversion. A [physical] table (SI means, dimensionless series) is refused in either
    unit mode, naming [gear_pair]: the one SI input format. A [mesh_data] table is read in units = physical
    (a missing table is named) and refused in units = dimensionless, saying what to give instead
    (tests/fmu/test_fmu_mesh_torques.py runs one)."""
    from hbm_core.model.physical import GearPair, dumps_gear_pair
    phys = dict(I_p=0.03, I_g=0.08, lambda_pd1=0.026, lambda_pc1=0.026, lambda_gd1=0.1119, lambda_gc1=0.1119,
                k_d1=1.2e8, k_c1=1.2e8, c_d1=400.0, c_c1=400.0, b=20e-6, T_p=0.5)
    gp = GearPair(z_p=10, z_g=43, **phys)
    c = gp.dimensionless()
    p, sc = c.params, c.scales
    cfg = tmp_path / "pair.toml"
    cfg.write_text(dumps_gear_pair(gp), encoding="utf-8")
    w = 0.9
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), frequency_input="mesh_frequency",
                                mesh_frequency=w * sc.omega_n, pinion_torque=0.5, init="rest"))
    assert not run.errors() and run.get("omega_n") == pytest.approx(sc.omega_n, rel=1e-14)
    t_end = 30.0 / sc.omega_n
    for _ in range(100):
        assert run.step(t_end / 100) == "ok"
    x, dte, dte_m, f, f_n, tdl = run.get("x", "dte", "dte_m", "mesh_force", "mesh_force_N", "time_dimless")
    run.free()
    assert tdl == pytest.approx(30.0, rel=1e-12)
    assert dte_m == pytest.approx(dte * 20e-6, rel=1e-12)
    assert f_n == pytest.approx(f * 1.2e8 * 20e-6, rel=1e-12)
    # the same in dimensionless units
    r = hc.integrate(p, hc.Model(p).static_deflection(0.0), 0.0, (0, 30.0), omega=w)
    assert x == pytest.approx(r.integrator.x, abs=1e-7)
    old = tmp_path / "phys.toml"
    old.write_text("[physical]\n" + "\n".join(f"{k} = {v!r}" for k, v in phys.items()) + "\n")
    run = Runner(unzipdir, dict(units="physical", config_file=str(old)), init=False)
    assert run.initialize() == "error" and any("[gear_pair]" in m and "physical" in m for m in run.errors())
    run.free()
    run = Runner(unzipdir, dict(config_file=str(old)), init=False)     # nor in units = dimensionless
    assert run.initialize() == "error" and any("[physical]" in m and "[gear_pair]" in m for m in run.errors())
    run.free()
    mesh = tmp_path / "mesh.toml"       # mesh tables, fitted by the library: in units = physical only
    mesh.write_text(dumps_gear_pair(gp) + '\n[mesh_data]\ndrive = "drive.csv"\n', encoding="utf-8")
    for units, needles in (("physical", ("drive.csv", "readable")),
                           ("dimensionless", ("config_file [mesh_data]", "units = physical", "from_mesh_data"))):
        run = Runner(unzipdir, dict(units=units, config_file=str(mesh)), init=False)
        assert run.initialize() == "error"
        assert any(all(n in m for n in needles) for m in run.errors()), run.errors()
        run.free()


def test_physical_units_from_scale_parameters(unzipdir):
    """units = physical with the SI parameters b, k_d1, I_p, lambda_pd1 and I_g set (no config file):
    omega_n = sqrt(k_d1 / m_ed1), m_ed1 = 1 / (lambda_pd1^2 / I_p + lambda_gd1^2 / I_g) (Eqs. 18c, 20), mesh
    frequency input; the excitation stays what the SI start values say in metres and N/m (the TE does not
    scale with b), so x is the integration of that gear pair's conversion."""
    from fmu_src.si import PHYSICAL_DEFAULTS, si_starts
    from hbm_core.model.physical import GearPair
    b, k, Ip, lp, Ig = 30e-6, 2.0e8, 0.05, 0.03, 0.6
    d, si = PHYSICAL_DEFAULTS, si_starts()
    gp = GearPair(z_p=d["z_p"], z_g=d["z_g"], I_p=Ip, I_g=Ig, lambda_pd1=lp, lambda_gd1=d["lambda_gd1"], k_d1=k, b=b,
                  T_p=0.0, damping_ratio=si["damping_ratio"],
                  **{key: [si[f"{key}_{kind}{h}"] for h in (1, 2, 3) for kind in ("cos", "sin")]
                     for key in ("k_d", "k_c", "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc", "te")})
    c = gp.dimensionless()
    wn = np.sqrt(k / (1 / (lp**2 / Ip + d["lambda_gd1"]**2 / Ig)))
    torque_scale = b * wn**2 * Ip / lp
    run = Runner(unzipdir, dict(units="physical", frequency_input="mesh_frequency", b=b, k_d1=k, I_p=Ip, I_g=Ig,
                                lambda_pd1=lp, mesh_frequency=0.9 * wn, pinion_torque=0.1 * torque_scale, init="rest"))
    assert run.get("omega_n") == pytest.approx(wn, rel=1e-14)
    assert run.get("e3") == pytest.approx(-10e-6 / b, rel=1e-14)      # TE -10 µm, in units of this b
    for _ in range(50):
        assert run.step(20.0 / wn / 50) == "ok"
    x, tdl, dte, dte_m, f, f_n = run.get("x", "time_dimless", "dte", "dte_m", "mesh_force", "mesh_force_N")
    run.free()
    assert tdl == pytest.approx(20.0, rel=1e-12)
    assert dte_m == pytest.approx(dte * b, rel=1e-12) and f_n == pytest.approx(f * k * b, rel=1e-12)
    p = c.params.replace(Tp=0.1)
    r = hc.integrate(p, hc.Model(p).static_deflection(0.0), 0.0, (0, 20.0), omega=0.9)
    assert x == pytest.approx(r.integrator.x, abs=1e-7)


# --------------------------------------------------------------------------------------------- failures
def test_bad_parameter_is_an_error_at_the_call(unzipdir):
    run = Runner(unzipdir, init=False)
    assert run.set(sigma=-1.0) == "error"
    assert any("sigma" in m and "> 0" in m for m in run.errors())
    assert run.step(0.1) == "error"                          # error state: only reset, free, get
    run.reset()
    assert run.set(sigma=0.9) == "ok" and run.initialize() == "ok" and run.step(0.1) == "ok"
    run.free()


def test_nan_input_and_bad_steps_are_discarded_not_fatal(unzipdir):
    run = Runner(unzipdir, dict(init="rest", omega=0.5))
    assert run.step(0.1) == "ok"
    run.set(omega=float("nan"))
    assert run.step(0.1) == "discard"
    assert any("non-finite input" in m for m in run.messages("discard"))
    assert run.fmu.getRealStatus(2) == pytest.approx(0.1)     # fmi2LastSuccessfulTime: the failed step's start
    run.set(omega=0.5)
    assert run.step(0.1) == "ok"                             # retried: the step was rolled back
    assert run.step(0.0) == "discard"
    assert run.step(-0.1) == "discard"
    assert run.step(float("nan")) == "discard"
    assert run.step(0.1) == "ok"                             # the instance is still usable
    t = run.t
    run.t = t - 1.0                                          # a step that starts in the past: an error
    assert run.step(0.1) == "error"
    assert any("must continue from the last communication point" in m for m in run.errors())
    run.t = t
    assert run.step(0.1) == "error"                          # error state
    run.reset()
    run.set(init="rest", omega=0.5)
    assert run.initialize() == "ok" and run.step(0.1) == "ok"
    run.free()


def test_config_file_missing_or_malformed(unzipdir, tmp_path):
    run = Runner(unzipdir, dict(config_file=str(tmp_path / "nope.toml")), init=False)
    assert run.initialize() == "error"
    assert any("config_file" in m and "readable" in m for m in run.errors())
    run.free()
    bad = tmp_path / "bad.toml"
    bad.write_text("zeta = = 1\n")
    run = Runner(unzipdir, dict(config_file=str(bad)), init=False)
    assert run.initialize() == "error"
    assert any("line 1" in m for m in run.errors())
    run.free()


def test_misuse_is_an_error_and_recoverable(unzipdir):
    run = Runner(unzipdir, dict(omega=0.5), init=False)
    assert run.step(0.1) == "error"                          # doStep before initialisation
    assert any("illegal call sequence" in m for m in run.errors())
    run.reset()
    run.set(omega=0.5)
    assert run.initialize() == "ok" and run.step(0.1) == "ok"
    assert run.set(sigma=0.9) == "error"                     # fixed parameter after initialisation
    assert any("sigma is fixed" in m for m in run.errors())
    run.reset()
    assert run.initialize() == "ok"
    assert run.status(run.fmu.getReal, [99999]) == "error"   # unknown value reference: an error, not fatal
    assert any("unknown value reference 99999" in m for m in run.errors())
    run.reset()                                              # reset and run again
    run.set(omega=0.5)
    assert run.initialize() == "ok" and run.step(0.1) == "ok"
    run.free()


def test_reset_then_rerun_reproduces_the_first_run(unzipdir):
    run = Runner(unzipdir, dict(init="rest", omega=0.8))
    first = [(run.step(0.1), run.get("x"))[1] for _ in range(300)]
    run.fmu.reset()
    run.t = 0.0
    run.fmu.setupExperiment(startTime=0.0)
    run.set(init="rest", omega=0.8)
    run.initialize()
    second = [(run.step(0.1), run.get("x"))[1] for _ in range(300)]
    run.free()
    assert first == second


# --------------------------------------------------------------------------------------------- bundled copy
def test_bundled_copy_runs_without_the_repo(fmu_path, tmp_path):
    """A fresh interpreter in which the repo's hbm_core cannot be imported (and numba is not used):
    the FMU's bundled hbm_core runs, from its content-addressed copy in the cache folder, and gives the
    same trajectory as the library here (from rest: without numba an init = hbm start's detached-branch
    search runs ~20 s in plain Python)."""
    script = textwrap.dedent(f"""
        import importlib.util, json, os, sys
        sys.path = [p for p in sys.path if os.path.abspath(p or '.') != {ROOT!r}]
        sys.meta_path = [f for f in sys.meta_path if 'editable' not in type(f).__module__.lower()
                         and 'editable' not in getattr(f, '__name__', '').lower()]
        for k in list(sys.path_importer_cache):
            if k.startswith({ROOT!r}):
                del sys.path_importer_cache[k]
        assert importlib.util.find_spec('hbm_core') is None, 'repo hbm_core is importable'
        from fmpy import simulate_fmu
        r = simulate_fmu({fmu_path!r}, start_values={{'init': 1, 'omega': 2.2}}, stop_time=20.0,
                         output_interval=0.1, output=['x', 'v'])
        assert 'hbm_core' not in sys.modules   # the FMU's copy has a name of its own
        mod = [m for n, m in sys.modules.items() if n.startswith('hbm_core_') and '.' not in n]
        print(json.dumps({{'file': mod[0].__file__, 'x': float(r['x'][-1]), 'v': float(r['v'][-1])}}))
    """)
    cache = tmp_path / "cache"
    env = dict(os.environ, HBM_CORE_NO_JIT="1", PYTHONPATH="", HBM_CORE_FMU_CACHE=str(cache))
    out = procs.run([sys.executable, "-c", script], cwd=tmp_path, env=env, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert not res["file"].startswith(ROOT) and res["file"].startswith(str(cache))
    from fmpy import simulate_fmu
    r = simulate_fmu(fmu_path, start_values={"init": 1, "omega": 2.2}, stop_time=20.0, output_interval=0.1,
                     output=["x", "v"])
    assert res["x"] == pytest.approx(float(r["x"][-1]), abs=1e-8)
    assert res["v"] == pytest.approx(float(r["v"][-1]), abs=1e-8)


# --------------------------------------------------------------------------------------------- libcosim
def test_libcosim_master_agrees_with_fmpy(fmu_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.ERROR)
    step_ns = 50_000_000  # 0.05 time units: libcosim times are integer nanoseconds
    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu_path, instance_name="gear"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    ex.real_initial_value(idx, vr["omega"], 0.6)
    ex.integer_initial_value(idx, vr["init_int"], 3)   # libcosim ignores Enumerations: the Integer twin, hbm = 3
    assert ex.simulate_until(target_time=400 * step_ns)
    x_cosim, v_cosim = obs.last_real_values(idx, [vr["x"], vr["v"]])
    from fmpy import simulate_fmu
    r = simulate_fmu(fmu_path, start_values={"init": 3, "omega": 0.6}, stop_time=20.0, output_interval=0.05,
                     output=["x", "v"])
    assert x_cosim == pytest.approx(float(r["x"][-1]), abs=1e-9)
    assert v_cosim == pytest.approx(float(r["v"][-1]), abs=1e-9)
