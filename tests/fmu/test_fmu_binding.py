"""The FMU's own binary (fmu_src/binding.c) in a C master and in fmpy.

The C master (tests/fmi2_master.c, compiled here with cc) dlopen()s the binary of the unzipped FMU in a
fresh process whose environment holds only PATH, as any FMI tool on this machine would; the same scripts
of FMI calls run through fmpy in this process: the binary, the status of every call, the cold start, the
state, interrupts and the host's process.
"""

import os
import pickle
import signal
import sys
import textwrap

import numpy as np
import pytest
from fmpy import read_model_description

import hbm_core as hc
from hbm_core.model import physical as ph
from fmu_src.si import PHYSICAL_DEFAULTS
from fmu_src.variables import SHARED_SI, si_names

from fmu_helpers import FmpyScript, Runner, only_path_env, run_c
import procs
from procs import Child


def _xs(lines):
    return np.array([[float(a), float(b)] for k, a, b in (ln.split() for ln in lines if ln.startswith("x "))])


def _hbm_run(vr):
    """init = hbm at omega = 0.6, 100 time units at steps of 0.05, x after every step; free; unload."""
    return ["inst", "gear", "seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit",
            "run", 2000, 0.05, vr["x"], "free", "unload"]


# ----------------------------------------------------------------------------------------- C host
def test_c_host_runs_20_times_cleanly_and_agrees_with_fmpy(master, unzipdir, vr):
    """20 fresh processes with only PATH in the environment: every one exits 0 (no crash at exit: the
    binary never finalises Python), finds the Python and venv that built the FMU by itself, runs the
    bundled hbm_core from the same content-addressed folder, compiles the kernels at most once, and
    gives x(t) equal to fmpy's run of the same script to 1e-12."""
    ref, _ = FmpyScript(unzipdir).run(_hbm_run(vr))
    x_ref = _xs(ref)
    assert x_ref.shape == (2000, 2) and ref[-3:] == ["run ok", "free done", "unload 0"]
    folders, compiled = set(), 0
    md = read_model_description(unzipdir)
    cmd = [master, unzipdir, md.coSimulation.modelIdentifier, md.guid, *map(str, _hbm_run(vr))]

    def check(rc, out, err):
        assert rc == 0, (rc, err[-2000:])
        lines = out.splitlines()
        assert lines[-3:] == ["run ok", "free done", "unload 0"], lines[-5:]
        x = _xs(lines)
        assert np.array_equal(x[:, 0], x_ref[:, 0])
        assert np.max(np.abs(x[:, 1] - x_ref[:, 1])) <= 1e-12
        used = [ln for ln in err.splitlines() if "using the FMU's bundled hbm_core from" in ln]
        assert len(used) == 1, err[-2000:]
        folders.add(used[0].rsplit(" from ", 1)[1])
        assert "fatal" not in err
        return sum("compiled the time-stepping kernels once" in ln for ln in err.splitlines())

    # the first may compile the kernels (once per machine); the other 19 load them, two at a time
    r = procs.run(cmd, env=only_path_env(), timeout=600)
    compiled += check(r.returncode, r.stdout, r.stderr)
    runs = 1
    while runs < 20:
        children = [Child(cmd, env=only_path_env()) for _ in range(min(2, 20 - runs))]
        try:
            for p in children:
                rc, out, err = p.finish(timeout=600)
                compiled += check(rc, out, err)
                runs += 1
        finally:
            for p in children:
                p.close()
    assert runs == 20
    assert len(folders) == 1 and compiled <= 1, (folders, compiled)


def test_c_host_native_and_python_paths_agree_bit_for_bit(master, unzipdir, vr):
    """The compiled entry points (doStep, outputs and inputs without Python) and the Python path give the
    same trajectory, bit for bit (one step implementation: cosim.step_core)."""
    cmds = ["inst", "g", "seti", vr["init"], vr["init=rest"], "setr", vr["omega"], 0.7, "setup", 0, "enter", "exit",
            "run", 400, 0.1, vr["dte"], "setr", vr["omega"], 0.9, "run", 400, 0.07, vr["mesh_force"],
            "geti", vr["impacts"], "free"]
    rc1, a, _, e1 = run_c(master, unzipdir, cmds)
    rc2, b, _, e2 = run_c(master, unzipdir, cmds, env=dict(only_path_env(), HBM_CORE_FMU_NATIVE="0"))
    assert rc1 == rc2 == 0, (e1[-1000:], e2[-1000:])
    assert a == b and any(ln.startswith("geti ok") and int(ln.split()[2]) > 0 for ln in a)


def test_two_instances_free_reinstantiate_and_reset_in_one_c_process(master, unzipdir, vr):
    def alone(omega, extra=()):
        return ["inst", "solo", *extra, "setr", vr["omega"], omega, "setup", 0, "enter", "exit",
                "run", 200, 0.1, vr["x"], "free"]
    rc, solo_a, _, err = run_c(master, unzipdir, alone(0.7))
    assert rc == 0, err
    rc, solo_b, _, err = run_c(master, unzipdir, alone(1.1, ("setr", vr["r_k"], 0.5, "setr", vr["sigma"], 0.9)))
    assert rc == 0, err
    xa, xb = _xs(solo_a), _xs(solo_b)
    cmds = ["inst", "a", "setr", vr["omega"], 0.7, "setup", 0, "enter", "exit",
            "inst", "b", "setr", vr["omega"], 1.1, "setr", vr["r_k"], 0.5, "setr", vr["sigma"], 0.9, "setup", 0,
            "enter", "exit"]
    for _ in range(4):                                    # interleaved: 4 x 50 steps each
        cmds += ["@0", "run", 50, 0.1, vr["x"], "@1", "run", 50, 0.1, vr["x"]]
    cmds += ["@0", "free",                                # free one, a new instance beside the other
             "inst", "c", "setr", vr["omega"], 0.7, "setup", 0, "enter", "exit", "run", 200, 0.1, vr["x"],
             "reset", "setr", vr["omega"], 0.7, "setup", 0, "enter", "exit", "run", 200, 0.1, vr["x"],
             "@1", "free", "@2", "free"]
    rc, out, _, err = run_c(master, unzipdir, cmds)
    assert rc == 0 and "fatal" not in err, err[-2000:]
    runs, cur = [], []
    for ln in out:
        if ln.startswith("x "):
            cur.append(ln)
        elif ln.startswith("run "):
            assert ln == "run ok"
            runs.append(_xs(cur))
            cur = []
    a = np.concatenate(runs[0:8:2])
    b = np.concatenate(runs[1:8:2])
    assert np.array_equal(a, xa) and np.array_equal(b, xb) and not np.array_equal(a[:, 1], b[:, 1])
    assert np.array_equal(runs[8], xa) and np.array_equal(runs[9], xa)  # re-instantiated, then reset


def test_logging_off_still_passes_on_errors_and_discards(master, unzipdir, vr):
    """With loggingOn = false only messages with a status other than OK reach the logger, so a host
    without debug logging still sees why a call failed; SetDebugLogging turns the others on."""
    cmds = ["instquiet", "q", "setup", 0, "enter", "exit", "setr", vr["omega"], "nan", "step", 0.1,
            "debug", 1, "logEvents", "setr", vr["omega"], 0.9, "run", 100, 0.5, vr["x"], "setr", vr["sigma"], 2, "free"]
    rc, out, logs, err = run_c(master, unzipdir, cmds)
    assert rc == 0, err[-2000:]
    assert any(" discard logStatusDiscard " in m and "non-finite input" in m for m in logs)
    assert any(" error logStatusError " in m and "sigma is fixed" in m for m in logs)
    ok = [m for m in logs if m.startswith("LOG q ok ")]
    assert ok and all(" logEvents " in m for m in ok), ok   # only the category switched on


def test_ctrl_c_still_stops_a_c_host(master, unzipdir, vr):
    """The embedded Python must not take over the host's SIGINT (its signal module installs a handler
    on first import): Ctrl-C during a long step ends the C host as it would without the FMU."""
    md = read_model_description(unzipdir)
    cmd = [master, unzipdir, md.coSimulation.modelIdentifier, md.guid, "inst", "g", "setup", 0, "enter", "exit"]
    cmd += ["step", 9e5] * 20 + ["free"]
    with Child(cmd, env=only_path_env(), sigint_default=True) as pr:
        # initialised (after a first-use compile, if any): the host goes on into the first of the long steps
        out = pr.wait_for_line(lambda ln: ln == "exit ok", timeout=900, what="'exit ok'")
        assert out.startswith("inst 0 ok"), out
        pr.send_signal(signal.SIGINT)
        rc, out, err = pr.finish(timeout=120)
    assert rc == -signal.SIGINT, (rc, out[-500:], err[-1000:])


def test_wrong_guid_or_model_exchange_is_refused_with_a_message(master, unzipdir):
    md = read_model_description(unzipdir)
    r = procs.run([master, unzipdir, md.coSimulation.modelIdentifier, "not-the-guid", "inst", "g"],
                  env=only_path_env(), timeout=300)
    assert r.returncode == 0 and "inst 0 null" in r.stdout
    assert "GUID not-the-guid does not match" in r.stderr


# ------------------------------------------------------------------------------------- status table
def _gear_pair_toml(**changes):
    """A config_file [gear_pair] table: the light-load pair with ``changes``."""
    return ph.dumps_gear_pair(ph.GearPair(**(ph.light_load().to_dict() | changes))).encode()


CONFIGS = {
    "utf16": "zeta = 0.05\n".encode("utf-16"),
    "latin1": "# Zahnradpaar Übersetzung\nzeta = 0.05\n".encode("latin-1"),
    "physical5": b"physical = 5\n",
    "good": b"zeta = 0.05\n",
    "torque250": _gear_pair_toml(T_p=250.0),
    "torque100": _gear_pair_toml(T_p=100.0),
    "damping05": _gear_pair_toml(damping_ratio=0.5),   # outside the usual 0.005 ... 0.2
    # the light-load pair's mesh data at 10, 20, 40 N m (the package's example tables, absolute paths)
    "mesh_torques": ("[gear_pair]\nz_p = 9\nz_g = 41\nI_p = 2e-3\nI_g = 0.25\nlambda_pd1 = 0.03\nlambda_gd1 = 0.12\n"
                     "b = 50e-6\ndamping_ratio = 0.05\n\n[mesh_data]\n"
                     + "".join(f"{f} = [{', '.join(repr(p) for p in ps)}]\n"
                               for f, ps in hc.mesh_data_example(torques=True).items())).encode(),
}


def _rest_x(p):
    """x at rest: the static balance at the start phase 0 (Eq. 31a with x'' = 0, x' = 0)."""
    return hc.Model(p).static_deflection(0.0)


def _status_rows(vr, cfg):
    """(id, function, state, input, commands, expected last line, message in the log)."""
    nan, R = "nan", []
    state = {
        "Instantiated": [],
        "InitializationMode": ["setup", 0, "enter"],
        "StepComplete": ["setup", 0, "enter", "exit"],
        "StepFailed": ["setup", 0, "enter", "exit", "step", 0.1, "setr", vr["omega"], nan, "step", 0.1],
        "Terminated": ["setup", 0, "enter", "exit", "term"],
        "Error": ["setup", 0, "enter", "exit", "stepat", 5, 0.1],
        "StepComplete, stopTime 1": ["setupstop", 0, 1, "enter", "exit"],
    }

    def row(id_, fn, st, inp, cmds, expected, msg=None):
        R.append((id_, fn, st, inp, state[st] + cmds, expected, msg))

    ill = "illegal call sequence"
    row("setup", "fmi2SetupExperiment", "Instantiated", "startTime 0", ["setup", 0], "setup ok")
    row("setup-twice", "fmi2SetupExperiment", "InitializationMode", "", ["setup", 0], "setup error", ill)
    row("setup-stop-before-start", "fmi2SetupExperiment", "Instantiated", "startTime 1, stopTime 0",
        ["setupstop", 1, 0], "setupstop error", "stopTime = 0.0 must be >= startTime")
    row("setup-tolerance", "fmi2SetupExperiment", "Instantiated", "tolerance 0.0625 (rtol not set): rtol follows",
        ["setuptol", 0, 0.0625, "enter", "getr", vr["rtol"]], "getr ok 0.0625")
    row("setup-tolerance-rtol-set", "fmi2SetupExperiment", "Instantiated", "rtol 0.03125 set, then tolerance 0.0625",
        ["setr", vr["rtol"], 0.03125, "setuptol", 0, 0.0625, "enter", "getr", vr["rtol"]], "getr ok 0.03125")
    row("setup-tolerance-0", "fmi2SetupExperiment", "Instantiated", "tolerance 0", ["setuptol", 0, 0],
        "setuptol error", "tolerance (fmi2SetupExperiment) = 0.0 is invalid: must be >= 1e-14 and <= 0.1")
    row("enter", "fmi2EnterInitializationMode", "Instantiated", "", ["enter"], "enter ok")
    row("enter-twice", "fmi2EnterInitializationMode", "InitializationMode", "", ["enter"], "enter error", ill)
    row("exit", "fmi2ExitInitializationMode", "InitializationMode", "", ["exit"], "exit ok")
    row("exit-warning", "fmi2ExitInitializationMode", "InitializationMode", "units dimensionless, mesh_frequency 1500",
        ["setr", vr["mesh_frequency"], 1500, "exit"], "exit warning", "input mesh_frequency = 1500.0 is set but not used")
    row("exit-without-enter", "fmi2ExitInitializationMode", "Instantiated", "", ["exit"], "exit error", ill)
    row("exit-twice", "fmi2ExitInitializationMode", "StepComplete", "", ["exit"], "exit error", ill)
    row("exit-hbm-no-stable", "fmi2ExitInitializationMode", "InitializationMode", "init hbm, omega 1.2",
        ["seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 1.2, "exit"], "exit error",
        "none of the 1 period-one solutions at this frequency is stable")
    row("exit-physical", "fmi2ExitInitializationMode", "InitializationMode", "units physical (start values)",
        ["seti", vr["units"], vr["units=physical"], "exit"], "exit ok")
    phys = ["seti", vr["units"], vr["units=physical"]]
    # notices are status OK (a strict master stops on a Warning); the Warnings that remain follow each
    row("exit-physical-one-si", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, damping_ratio 0.08 (the excitation keeps its start values)",
        phys + ["setr", vr["damping_ratio"], 0.08, "exit"], "exit ok", "excitation terms keep their start values")
    row("exit-physical-config-torque", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, config_file T_p 250, pinion_torque not set: it reads 250",
        phys + ["sets", vr["config_file"], cfg["torque250"], "exit", "getr", vr["pinion_torque"]], "getr ok 250",
        "pinion_torque starts at config_file [gear_pair] T_p = 250.0 N.m")
    row("exit-physical-config-torque-set", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, config_file T_p 250, pinion_torque 100 set (the input wins)",
        phys + ["sets", vr["config_file"], cfg["torque250"], "setr", vr["pinion_torque"], 100, "exit"], "exit ok",
        "T_p = 250.0 N.m is not used: the pinion torque is the input pinion_torque, set to 100.0 N.m")
    row("exit-warning-unusual-si", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, damping_ratio 0.5 (outside the usual range)",
        phys + ["setr", vr["damping_ratio"], 0.5, "exit"], "exit warning",
        "damping_ratio = 0.5 is outside the usual range 0.005 ... 0.2")
    row("exit-warning-unusual-config", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, config_file damping_ratio 0.5", phys + ["sets", vr["config_file"], cfg["damping05"], "exit"],
        "exit warning", "damping_ratio = 0.5 is outside the usual range")
    row("exit-warning-unusual-config-dimensionless", "fmi2ExitInitializationMode", "InitializationMode",
        "units dimensionless, config_file [gear_pair] damping_ratio 0.5", ["sets", vr["config_file"], cfg["damping05"],
        "exit"], "exit warning", "config_file [gear_pair]: damping_ratio = 0.5 is outside the usual range")
    row("exit-warning-index-unused", "fmi2ExitInitializationMode", "InitializationMode",
        "init hbm, omega 0.6, hbm_index 1 without hbm_branch index", ["seti", vr["init"], vr["init=hbm"], "setr",
        vr["omega"], 0.6, "seti", vr["hbm_index"], 1, "exit"], "exit warning",
        "hbm_index = 1 is not used: hbm_branch = stable-max")
    row("exit-physical-hbm-standstill", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, init hbm, pinion_speed 0", ["seti", vr["units"], vr["units=physical"], "seti", vr["init"],
        vr["init=hbm"], "setr", vr["pinion_speed"], 0, "exit"], "exit error",
        "pinion_speed = 0.0 is invalid: must be > 0 for init = hbm")
    row("exit-omega-min-above-max", "fmi2ExitInitializationMode", "InitializationMode",
        "init hbm, hbm_omega_min 2 > hbm_omega_max 1",
        ["seti", vr["init"], vr["init=hbm"], "setr", vr["hbm_omega_min"], 2, "setr", vr["hbm_omega_max"], 1, "exit"],
        "exit error", "must satisfy hbm_omega_min < hbm_omega_max")
    row("exit-config-missing", "fmi2ExitInitializationMode", "InitializationMode", "config_file missing",
        ["sets", vr["config_file"], "/nonexistent/gear.toml", "exit"], "exit error", "must be a readable file")
    row("exit-config-utf16", "fmi2ExitInitializationMode", "InitializationMode", "config_file UTF-16",
        ["sets", vr["config_file"], cfg["utf16"], "exit"], "exit error", "starts with a UTF-16 byte-order mark")
    row("exit-config-latin1", "fmi2ExitInitializationMode", "InitializationMode", "config_file Latin-1",
        ["sets", vr["config_file"], cfg["latin1"], "exit"], "exit error", "is not UTF-8 (byte 0xdc on line 1)")
    row("exit-config-physical-5", "fmi2ExitInitializationMode", "InitializationMode", "config: physical = 5",
        ["sets", vr["config_file"], cfg["physical5"], "exit"], "exit error", "[physical] = 5 is invalid: no such table is read: a gear pair in SI is a [gear_pair] table")
    row("exit-config", "fmi2ExitInitializationMode", "InitializationMode", "config_file zeta = 0.05",
        ["sets", vr["config_file"], cfg["good"], "exit"], "exit ok")
    row("set-sigma", "fmi2SetReal", "Instantiated", "sigma 0.9", ["setr", vr["sigma"], 0.9], "setr ok")
    row("set-sigma-negative", "fmi2SetReal", "Instantiated", "sigma -1", ["setr", vr["sigma"], -1],
        "setr error", "sigma = -1.0 is invalid: must be > 0")
    row("set-rtol-absurd", "fmi2SetReal", "Instantiated", "rtol 1e10", ["setr", vr["rtol"], 1e10], "setr error",
        "rtol = 10000000000.0 is invalid: must be >= 1e-14 and <= 0.1")
    row("set-nan-parameter", "fmi2SetReal", "Instantiated", "x0 nan", ["setr", vr["x0"], nan], "setr error",
        "x0 = nan is invalid: must be finite")
    row("set-fixed-after-init", "fmi2SetReal", "StepComplete", "sigma 0.9", ["setr", vr["sigma"], 0.9],
        "setr error", "parameter sigma is fixed")
    row("set-output", "fmi2SetReal", "StepComplete", "x 1", ["setr", vr["x"], 1], "setr error",
        "x is an output and cannot be set")
    row("set-calculated", "fmi2SetReal", "StepComplete", "init_rms 1", ["setr", vr["init_rms"], 1], "setr error",
        "init_rms is a calculated parameter")
    row("set-unknown", "fmi2SetReal", "Instantiated", "value reference 99999", ["setr", 99999, 1], "setr error",
        "unknown value reference 99999")
    row("set-real-on-integer", "fmi2SetReal", "Instantiated", "hbm_harmonics (Integer)",
        ["setr", vr["hbm_harmonics"], 3], "setr error", "hbm_harmonics (value reference")
    row("set-input", "fmi2SetReal", "StepComplete", "omega 0.7", ["setr", vr["omega"], 0.7], "setr ok")
    row("set-input-nan", "fmi2SetReal", "StepComplete", "omega nan (the step discards)", ["setr", vr["omega"], nan],
        "setr ok")
    row("set-input-after-discard", "fmi2SetReal", "StepFailed", "omega 0.5", ["setr", vr["omega"], 0.5], "setr ok")
    row("set-in-terminated", "fmi2SetReal", "Terminated", "omega 0.5", ["setr", vr["omega"], 0.5], "setr error", ill)
    row("set-init-7", "fmi2SetInteger", "Instantiated", "init (Enumeration) 7", ["seti", vr["init"], 7],
        "seti error", "init = 7 is invalid: must be 1 (rest), 2 (state), 3 (hbm)")
    row("set-init-as-string", "fmi2SetString", "Instantiated", "init (Enumeration) 'hbm'",
        ["sets", vr["init"], "hbm"], "sets error",
        "is an Enumeration (read and set with fmi2GetInteger / fmi2SetInteger), not a String")
    row("set-branch-0", "fmi2SetInteger", "Instantiated", "hbm_branch (Enumeration) 0", ["seti", vr["hbm_branch"], 0],
        "seti error", "hbm_branch = 0 is invalid: must be 1 (stable-max), 2 (stable-min), 3 (max), 4 (min), 5 (index)")
    row("set-index-negative", "fmi2SetInteger", "Instantiated", "hbm_index -1", ["seti", vr["hbm_index"], -1],
        "seti error", "hbm_index = -1 is invalid: must be an integer 0 ... 999999")
    row("set-units-3", "fmi2SetInteger", "Instantiated", "units (Enumeration) 3", ["seti", vr["units"], 3],
        "seti error", "units = 3 is invalid: must be 1 (dimensionless), 2 (physical)")
    row("set-units-int-3", "fmi2SetInteger", "Instantiated", "units_int (Integer twin of units) 3",
        ["seti", vr["units_int"], 3], "seti error", "units_int = 3 is invalid: must be 0 (as units), 1 (dimensionless), "
        "2 (physical)")
    row("set-units-int-physical", "fmi2SetInteger", "Instantiated", "units_int 2", ["seti", vr["units_int"], 2],
        "seti ok")
    row("exit-units-twin-conflict", "fmi2ExitInitializationMode", "InitializationMode",
        "units physical, units_int 1 (dimensionless)", ["seti", vr["units"], vr["units=physical"], "seti",
        vr["units_int"], 1, "exit"], "exit error", "contradict each other: set one of them; units_int = 0 follows units")
    row("exit-units-twin-agree", "fmi2ExitInitializationMode", "InitializationMode", "units physical, units_int 2",
        ["seti", vr["units"], vr["units=physical"], "seti", vr["units_int"], 2, "exit"], "exit ok")
    row("set-teeth-0", "fmi2SetInteger", "Instantiated", "z_p 0", ["seti", vr["z_p"], 0], "seti error",
        "z_p = 0 is invalid: must be an integer 1 ... 10000")
    row("set-b-0", "fmi2SetReal", "Instantiated", "b 0", ["setr", vr["b"], 0], "setr error",
        "b = 0.0 is invalid: must be >= 1e-30 and <= 1e+30")
    row("set-omega_n", "fmi2SetReal", "Instantiated", "omega_n (calculated)", ["setr", vr["omega_n"], 5000],
        "setr error", "omega_n is a calculated parameter")
    row("set-harmonics-0", "fmi2SetInteger", "Instantiated", "hbm_harmonics 0", ["seti", vr["hbm_harmonics"], 0],
        "seti error", "hbm_harmonics = 0 is invalid: must be an integer 1 ... 256")
    row("get-in-instantiated", "fmi2GetReal", "Instantiated", "x", ["getr", vr["x"]], "getr error 0.0", ill)
    row("get-in-init", "fmi2GetReal", "InitializationMode", "v", ["getr", vr["v"]], "getr ok 0.0")
    row("get-start-in-init", "fmi2GetReal", "InitializationMode", "x at rest (computed there)", ["getr", vr["x"]],
        f"getr ok {_rest_x(hc.baseline())!r}")
    row("get-start-in-init-failed", "fmi2GetReal", "InitializationMode", "x, init hbm at omega 1.2 (no stable)",
        ["seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 1.2, "getr", vr["x"]], "getr error 0.0",
        "none of the 1 period-one solutions at this frequency is stable")
    row("get-then-set-then-exit", "fmi2ExitInitializationMode", "InitializationMode", "get x, set Tp, exit, get x",
        ["getr", vr["x"], "setr", vr["Tp"], 0.2, "exit", "getr", vr["x"]], f"getr ok {_rest_x(hc.baseline().replace(Tp=0.2))!r}")
    row("get-after-error", "fmi2GetReal", "Error", "time_dimless", ["getr", vr["time_dimless"]], "getr ok 0.0")
    row("get-unknown", "fmi2GetReal", "StepComplete", "value reference 99999", ["getr", 99999], "getr error 0.0",
        "unknown value reference 99999")
    row("get-real-of-integer", "fmi2GetReal", "StepComplete", "contact (Integer)", ["getr", vr["contact"]],
        "getr error 0.0", "contact (value reference")
    row("get-string", "fmi2GetString", "StepComplete", "config_file", ["gets", vr["config_file"]], "gets ok")
    row("get-enumeration", "fmi2GetInteger", "StepComplete", "init (Enumeration)", ["geti", vr["init"]],
        "geti ok 1")
    row("step", "fmi2DoStep", "StepComplete", "h 0.1", ["step", 0.1], "step ok")
    row("step-zero", "fmi2DoStep", "StepComplete", "h 0", ["step", 0], "step discard", "must be a finite number > 0")
    row("step-physical-torque-outside-the-mesh-data", "fmi2DoStep", "InitializationMode",
        "units physical, config_file mesh data at 10 ... 40 N m, pinion_torque 50: clamped, a notice", phys
        + ["sets", vr["config_file"], cfg["mesh_torques"], "setr", vr["pinion_torque"], 50, "exit", "step", 1e-4,
           "setr", vr["pinion_torque"], 5, "step", 1e-4], "step ok",
        "pinion_torque = 50 N.m at the start is outside the torques of the mesh data, 10 ... 40 N.m")
    row("step-physical-longer-than-a-mesh-period", "fmi2DoStep", "InitializationMode",
        "units physical, h 0.01 s (1.7 mesh periods at the start values): a notice", phys + ["exit", "step", 0.01],
        "step ok", "is longer than one mesh period 0.0057768 s")
    row("step-negative", "fmi2DoStep", "StepComplete", "h -0.1", ["step", -0.1], "step discard",
        "must be a finite number > 0")
    row("step-nan-input", "fmi2DoStep", "StepComplete", "omega nan", ["setr", vr["omega"], nan, "step", 0.1],
        "step discard", "non-finite input")
    row("step-retry-after-discard", "fmi2DoStep", "StepFailed", "omega 0.5 again", ["setr", vr["omega"], 0.5,
        "step", 0.1], "step ok")
    row("step-wrong-time", "fmi2DoStep", "StepComplete", "from t = 3", ["stepat", 3, 0.1], "stepat error",
        "must continue from the last communication point")
    row("step-at-nan", "fmi2DoStep", "StepComplete", "currentCommunicationPoint NaN", ["stepat", nan, 0.1],
        "stepat error", "must continue from the last communication point")
    row("step-at-nan-last-time", "fmi2GetRealStatus", "StepComplete", "fmi2LastSuccessfulTime after a step at NaN",
        ["step", 0.1, "stepat", nan, 0.1, "grstatus", 2], "grstatus ok 0.1")
    row("step-tiny", "fmi2DoStep", "StepComplete", "h 5e-324 (below the integrator's resolution)", ["step", 5e-324],
        "step discard", "and at least 1e-12 x max(1, |t|) dimensionless time units")
    row("set-atol-tiny", "fmi2SetReal", "Instantiated", "atol 1e-200 (cannot be met)", ["setr", vr["atol"], 1e-200],
        "setr error", "atol = 1e-200 is invalid: must be >= 1e-100 and <= 0.1")
    row("step-huge", "fmi2DoStep", "StepComplete", "h 1e9", ["step", 1e9], "step error",
        "exceeds the limit of 1e+06 dimensionless time units")
    row("step-to-stop", "fmi2DoStep", "StepComplete, stopTime 1", "h 0.5 twice (ends at stopTime)",
        ["step", 0.5, "step", 0.5], "step ok")
    row("step-past-stop", "fmi2DoStep", "StepComplete, stopTime 1", "h 0.5 three times",
        ["step", 0.5, "step", 0.5, "step", 0.5], "step error", "goes past stopTime = 1 (fmi2SetupExperiment)")
    row("step-before-init", "fmi2DoStep", "InitializationMode", "h 0.1", ["step", 0.1], "step error", ill)
    row("step-after-terminate", "fmi2DoStep", "Terminated", "h 0.1", ["step", 0.1], "step error", ill)
    row("step-after-error", "fmi2DoStep", "Error", "h 0.1", ["step", 0.1], "step error", ill)
    row("terminate", "fmi2Terminate", "StepComplete", "", ["term"], "term ok")
    row("terminate-after-discard", "fmi2Terminate", "StepFailed", "", ["term"], "term ok")
    row("terminate-before-init", "fmi2Terminate", "Instantiated", "", ["term"], "term error", ill)
    row("reset-after-error", "fmi2Reset", "Error", "then a new run",
        ["reset", "setup", 0, "enter", "exit", "step", 0.1], "step ok")
    row("reset-in-init", "fmi2Reset", "InitializationMode", "", ["reset"], "reset ok")
    row("status-dostep", "fmi2GetStatus", "StepFailed", "fmi2DoStepStatus", ["gstatus", 0], "gstatus ok discard")
    row("status-last-time", "fmi2GetRealStatus", "StepFailed", "fmi2LastSuccessfulTime", ["grstatus", 2],
        "grstatus ok 0.1")
    row("status-terminated", "fmi2GetBooleanStatus", "StepFailed", "fmi2Terminated", ["gbstatus", 3], "gbstatus ok 0")
    row("status-integer", "fmi2GetIntegerStatus", "StepComplete", "fmi2DoStepStatus", ["gistatus", 0],
        "gistatus discard -1", "no Integer status")
    row("status-pending", "fmi2GetStringStatus", "StepComplete", "fmi2PendingStatus", ["gsstatus", 1],
        "gsstatus discard", "no step is pending")
    row("status-wrong-kind", "fmi2GetRealStatus", "StepComplete", "fmi2DoStepStatus", ["grstatus", 0],
        "grstatus discard -1.0", "answered by fmi2GetStatus")
    row("status-invalid-kind", "fmi2GetStatus", "StepComplete", "kind 9", ["gstatus", 9], "gstatus error ok",
        "invalid fmi2StatusKind 9")
    row("status-before-init", "fmi2GetStatus", "Instantiated", "fmi2DoStepStatus", ["gstatus", 0], "gstatus error ok",
        ill)
    row("debug-logging", "fmi2SetDebugLogging", "StepComplete", "on, category logHBM", ["debug", 1, "logHBM"],
        "debug ok")
    row("debug-unknown-category", "fmi2SetDebugLogging", "Instantiated", "on, category logBogus",
        ["debug", 1, "logBogus"], "debug error", "unknown log category logBogus")
    row("cancel", "fmi2CancelStep", "StepComplete", "", ["cancel"], "cancel error", "no step is pending")
    row("input-derivatives", "fmi2SetRealInputDerivatives", "StepComplete", "omega, order 1",
        ["setrd", vr["omega"]], "setrd error", "canInterpolateInputs is false")
    row("output-derivatives", "fmi2GetRealOutputDerivatives", "StepComplete", "x, order 1", ["getrd", vr["x"]],
        "getrd error", "maxOutputDerivativeOrder is 0")
    row("directional-derivative", "fmi2GetDirectionalDerivative", "StepComplete", "dx/domega",
        ["dirder", vr["x"], vr["omega"]], "dirder error", "providesDirectionalDerivative is false")
    rnd = bytes(np.random.default_rng(5).integers(0, 256, 64, dtype=np.uint8)).hex()
    row("deser-random", "fmi2DeSerializeFMUstate", "StepComplete", "64 random bytes", ["deserhex", rnd],
        "deserhex error", "the 64 bytes are not a serialized state of this FMU")
    row("deser-empty", "fmi2DeSerializeFMUstate", "StepComplete", "0 bytes", ["deserhex", ""], "deserhex error",
        "the 0 bytes are not a serialized state")
    row("deser-pickle", "fmi2DeSerializeFMUstate", "StepComplete", "a pickle",
        ["deserhex", pickle.dumps({"sim": [1, 2]}).hex()], "deserhex error", "are not a serialized state")
    row("deser-three-times", "fmi2DeSerializeFMUstate", "StepComplete", "random bytes, three times",
        ["deserhex", rnd, "deserhex", rnd[:20], "deserhex", "00"], "deserhex error", "bytes are not a serialized state")
    row("deser-own-marker-bad-body", "fmi2DeSerializeFMUstate", "StepComplete", "our marker, bad header",
        ["deserhex", b"HGP-FMU-STATE\n{not json\n".hex()], "deserhex error", "malformed header")
    row("state-roundtrip", "fmi2SetFMUstate", "StepComplete", "a state of this instance",
        ["getstate", "step", 0.1, "setstate"], "setstate ok")
    row("state-after-error", "fmi2SetFMUstate", "StepComplete", "restore after an error, then step",
        ["getstate", "stepat", 3, 0.1, "setstate", "step", 0.1], "step ok")
    row("state-serialized", "fmi2DeSerializeFMUstate", "StepComplete", "serialize, deserialize, restore, step",
        ["step", 0.1, "getstate", "ser", "deser", "setstate", "stepat", 0.1, 0.1], "stepat ok")
    # FMI 2.0 allows fmi2SetFMUstate after fmi2Terminate and fmi2Reset: the instance is then as it was when
    # the state was saved, its mode included (a state saved while stepping steps again at once)
    row("state-after-terminate", "fmi2SetFMUstate", "StepComplete", "a state saved before fmi2Terminate, then step",
        ["getstate", "term", "setstate", "step", 0.1], "step ok")
    row("state-after-reset", "fmi2SetFMUstate", "StepComplete", "a state saved before fmi2Reset, then step",
        ["getstate", "reset", "setstate", "step", 0.1], "step ok")
    row("step-after-terminate", "fmi2DoStep", "Terminated", "", ["step", 0.1], "step error", ill)
    row("step-after-reset", "fmi2DoStep", "StepComplete", "after fmi2Reset, no initialisation",
        ["reset", "step", 0.1], "step error", ill)
    return R


@pytest.fixture(scope="module")
def status_rows(vr, tmp_path_factory):
    d = tmp_path_factory.mktemp("cfg")
    cfg = {}
    for k, data in CONFIGS.items():
        (d / f"{k}.toml").write_bytes(data)
        cfg[k] = str(d / f"{k}.toml")
    return _status_rows(vr, cfg)


def _by_row(rows, lines, logs):
    """Split a run of all rows (inst rK ... free) into the output lines and log lines of each row."""
    out, cur = {}, None
    for ln in lines:
        if ln.startswith("inst "):
            cur = rows[int(ln.split()[1])][0]
            out[cur] = []
        elif cur is not None:
            out[cur].append(ln)
    msgs = {r[0]: [ln for ln in logs if ln.startswith(f"LOG r{i} ")] for i, r in enumerate(rows)}
    return out, msgs


def _script(rows):
    cmds = []
    for i, r in enumerate(rows):
        cmds += ["inst", f"r{i}", *r[4], "free"]
    return cmds


def _norm(line):
    """Numbers compared as numbers (the C master prints %.17g, fmpy repr)."""
    def tok(t):
        try:
            return repr(float(t))
        except ValueError:
            return t
    return " ".join(tok(t) for t in line.split())


def _check_table(rows, lines, logs):
    out, msgs = _by_row(rows, lines, logs)
    bad = []
    for id_, fn, st, inp, _, expected, msg in rows:
        got = out[id_][-2] if len(out[id_]) >= 2 else out[id_]
        assert out[id_][-1] == "free done", (id_, out[id_])
        if _norm(got) != _norm(expected):
            bad.append(f"{id_} ({fn} in {st}, {inp}): expected '{expected}', got '{got}'")
        if msg is not None and not any(msg in m for m in msgs[id_]):
            bad.append(f"{id_}: no log message with {msg!r}: {[m[:160] for m in msgs[id_]]}")
        if any(" fatal " in m for m in msgs[id_]):
            bad.append(f"{id_}: a fatal message")
    assert not bad, "\n".join(bad)


def test_status_table_in_the_c_master(master, unzipdir, status_rows):
    rc, lines, logs, err = run_c(master, unzipdir, _script(status_rows))
    assert rc == 0, err[-3000:]
    _check_table(status_rows, lines, logs)


def test_status_table_in_fmpy(unzipdir, status_rows):
    lines, logs = FmpyScript(unzipdir).run(_script(status_rows))
    _check_table(status_rows, lines, logs)


# ---------------------------------------------------------------- strict masters: notices are status OK
#: every SI parameter of units = physical (the variable table), set alone
SI_PARAMETERS = [*SHARED_SI, *si_names()]


def _si_value(name, start):
    """A valid value other than the start value: 1.1 x the start, one tooth more, or for a series coefficient
    that starts at 0 one per cent of its mean (TE: of the backlash)."""
    if isinstance(start, int):
        return start + 1
    if start != 0.0:
        return 1.1 * start
    means = (("te_", "b"), ("k_", "k_d1"), ("lambda_p", "lambda_pd1"), ("lambda_g", "lambda_gd1"))
    mean = next(m for prefix, m in means if name.startswith(prefix))
    return 0.01 * PHYSICAL_DEFAULTS[mean]


def _si_alone_script(vr, starts):
    """One instance per SI parameter: units physical, that parameter set, initialise, one step of 1e-5 s.
    c_c1 goes with c_d1 (GearPair's rule: a damping ratio gives the coast side the drive side's damping),
    so c_d1 is set beside it at its own start value."""
    cmds = []
    for n in SI_PARAMETERS:
        cmds += ["inst", n, "seti", vr["units"], vr["units=physical"]]
        if n == "c_c1":
            cmds += ["setr", vr["c_d1"], starts["c_d1"]]
        cmds += ["seti" if n in ("z_p", "z_g") else "setr", vr[n], _si_value(n, starts[n]), "setup", 0, "enter",
                 "exit", "step", 1e-5, "free"]
    return cmds


def _per_instance(lines, logs):
    """{instance name: (its output lines, its log lines)} of a script of _si_alone_script."""
    out, cur = {}, None
    for ln in lines:
        if ln.startswith("inst "):
            cur = SI_PARAMETERS[int(ln.split()[1])]
            out[cur] = []
        elif cur is not None:
            out[cur].append(ln)
    return {n: (out[n], [m for m in logs if m.startswith(f"LOG {n} ")]) for n in SI_PARAMETERS}


@pytest.fixture(scope="module")
def si_alone_runs(master, unzipdir, vr):
    """The script of _si_alone_script in the C master and in fmpy."""
    md = read_model_description(unzipdir)
    starts = {v.name: (int(v.start) if v.type == "Integer" else float(v.start)) for v in md.modelVariables
              if v.name in SI_PARAMETERS}
    script = _si_alone_script(vr, starts)
    rc, lines, logs, err = run_c(master, unzipdir, script)
    assert rc == 0, err[-3000:]
    return {"c": _per_instance(lines, logs), "fmpy": _per_instance(*FmpyScript(unzipdir).run(script))}


@pytest.mark.parametrize("host", ["c", "fmpy"])
@pytest.mark.parametrize("name", SI_PARAMETERS)
def test_any_single_si_parameter_set_initialises_with_status_ok(si_alone_runs, name, host):
    """units = physical with one SI parameter set to a valid value of its own: fmi2ExitInitializationMode and
    the first step return fmi2OK, and nothing is logged with status Warning (the excitation terms left at
    their start values are a notice: a strict master, fmusim, stops on any status above OK)."""
    out, logs = si_alone_runs[host][name]
    assert out[-4:-1] == ["enter ok", "exit ok", "step ok"], (out, [m[:200] for m in logs if " ok " not in m])
    assert not [m for m in logs if " warning " in m], logs


# ---------------------------------------------------------------- the config_file's torque
def _torque_script(vr, cfg, torque=None):
    cmds = ["inst", "g", "seti", vr["units"], vr["units=physical"], "sets", vr["config_file"], cfg]
    if torque is not None:
        cmds += ["setr", vr["pinion_torque"], torque]
    return cmds + ["setup", 0, "enter", "exit", "getr", vr["pinion_torque"], "getr", vr["pinion_mesh_torque"],
                   "run", 200, 1e-4, vr["x_m"], "free"]


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_the_config_files_torque_is_the_start_of_pinion_torque_unless_it_is_set(master, unzipdir, vr, tmp_path,
                                                                                host):
    """units = physical, a config_file [gear_pair] with T_p = 250 N m and pinion_torque not set: the run is the
    same pair with pinion_torque = 250 set (x_m to 1e-12 m over 200 steps), pinion_torque reads 250, and the
    mesh torque at rest balances it (static balance, Eq. 31e). pinion_torque set to 100 beside T_p = 250: the
    input wins (the run of a file with T_p = 100), and it is a notice, not a Warning."""
    cfg = {}
    for k in ("torque250", "torque100"):
        (tmp_path / f"{k}.toml").write_bytes(CONFIGS[k])
        cfg[k] = str(tmp_path / f"{k}.toml")

    def run(c, torque=None):
        script = _torque_script(vr, c, torque)
        if host == "c":
            rc, lines, logs, err = run_c(master, unzipdir, script)
            assert rc == 0, err[-3000:]
        else:
            lines, logs = FmpyScript(unzipdir).run(script)
        assert "run ok" in lines and "exit ok" in lines, lines[-5:]
        assert not [m for m in logs if " warning " in m or " error " in m], logs
        got = [float(ln.split()[2]) for ln in lines if ln.startswith("getr ok")]
        return got, _xs(lines)[:, 1], logs

    (T_in, T_mesh), x_file, logs = run(cfg["torque250"])
    assert T_in == 250.0 and T_mesh == pytest.approx(250.0, rel=1e-9)
    assert any("pinion_torque starts at config_file [gear_pair] T_p = 250.0 N.m" in m for m in logs)
    (T_set, _), x_set, _ = run(cfg["torque250"], 250.0)
    assert T_set == 250.0 and np.max(np.abs(x_file - x_set)) <= 1e-12
    (T_in, _), x_wins, logs = run(cfg["torque250"], 100.0)
    assert T_in == 100.0 and any("T_p = 250.0 N.m is not used" in m and " ok " in m for m in logs)
    (_, _), x_100, _ = run(cfg["torque100"])
    assert np.max(np.abs(x_wins - x_100)) <= 1e-12 and np.max(np.abs(x_wins - x_file)) > 1e-7


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_in_dimensionless_units_the_config_files_torque_is_the_start_of_tp_unless_it_is_set(master, unzipdir, vr,
                                                                                           tmp_path, host):
    """units = dimensionless with a config_file that gives the torque (a [gear_pair] T_p = 250 N m, or a
    dimensionless Tp = 0.2) and the input Tp not set: Tp starts at the file's torque (Eq. 31d's T~p of that
    gear pair), reads it back, and the run is the same as with Tp set to it (1e-12); Tp set beside the file
    wins, as a notice. (It was silently the input's start value 0.1.)"""
    (tmp_path / "gp.toml").write_bytes(CONFIGS["torque250"])
    (tmp_path / "tp.toml").write_text("Tp = 0.2\n")
    from hbm_core.model.params import read_toml
    gp = ph.gear_pair_from_dict(read_toml(tmp_path / "gp.toml")["gear_pair"])
    Tp_250 = gp.dimensionless().params.Tp

    def run(cfg, Tp=None):
        cmds = ["inst", "g", "sets", vr["config_file"], str(tmp_path / cfg)]
        if Tp is not None:
            cmds += ["setr", vr["Tp"], Tp]
        script = cmds + ["setup", 0, "enter", "exit", "getr", vr["Tp"], "run", 100, 0.05, vr["x"], "free"]
        if host == "c":
            rc, lines, logs, err = run_c(master, unzipdir, script)
            assert rc == 0, err[-3000:]
        else:
            lines, logs = FmpyScript(unzipdir).run(script)
        assert "run ok" in lines and "exit ok" in lines, lines[-5:]
        assert not [m for m in logs if " warning " in m or " error " in m], logs
        got = [float(ln.split()[2]) for ln in lines if ln.startswith("getr ok")]
        return got[0], _xs(lines)[:, 1], logs

    for cfg, T_file in (("gp.toml", Tp_250), ("tp.toml", 0.2)):
        T_in, x_file, logs = run(cfg)
        assert T_in == pytest.approx(T_file, rel=1e-15) and T_in != 0.1
        assert any("Tp starts at config_file" in m and " ok " in m for m in logs), logs
        T_set, x_set, _ = run(cfg, T_file)
        assert T_set == T_file and np.max(np.abs(x_file - x_set)) <= 1e-12
        T_wins, x_wins, logs = run(cfg, 0.1)
        assert T_wins == 0.1 and any("is not used: the pinion torque is the input Tp" in m and " ok " in m
                                     for m in logs), logs
        assert np.max(np.abs(x_wins - x_file)) > 1e-7


# ---------------------------------------------------------------- the communication step and the mesh period
@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_a_physical_step_longer_than_a_mesh_period_is_said_once(master, unzipdir, vr, host):
    """units = physical at the start values (mesh frequency 0.5 omega_n, period 2 pi / (0.5 omega_n) s):
    steps shorter than a mesh period say nothing; the first step longer than one gives one notice (status OK,
    logEvents) naming the mesh period and the step, later ones none; units = dimensionless says nothing."""
    def run(script):
        if host == "c":
            rc, lines, logs, err = run_c(master, unzipdir, script)
            assert rc == 0, err[-3000:]
            return lines, logs
        return FmpyScript(unzipdir).run(script)
    lines, logs = run(["inst", "g", "seti", vr["units"], vr["units=physical"], "setup", 0, "enter", "exit",
                       "getr", vr["omega_n"], "run", 5, 1e-3, vr["x"], "run", 3, 0.02, vr["x"], "free"])
    assert lines.count("run ok") == 2
    omega_n = float(next(ln for ln in lines if ln.startswith("getr ok")).split()[2])
    period = 2 * np.pi / (0.5 * omega_n)
    said = [m for m in logs if "longer than one mesh period" in m]
    assert len(said) == 1 and " ok logEvents " in said[0], said
    assert f"mesh period {period:.6g} s" in said[0] and "step 0.02 s (from t = 0.005 s)" in said[0], said
    lines, logs = run(["inst", "g", "setup", 0, "enter", "exit", "run", 3, 20.0, vr["x"], "free"])
    assert "run ok" in lines and not [m for m in logs if "mesh period" in m]


# -------------------------------------------------------------------------------------- FMU state
def test_the_masters_tolerance_drives_the_integrator_unless_rtol_was_set(master, unzipdir, vr):
    """fmi2SetupExperiment's tolerance is the integrator's rtol (FMI 2.0, 2.1.6): a coarse tolerance moves
    the trajectory (by about its size, not more), the DefaultExperiment's 1e-8 equals rtol's start value
    (bit for bit), and an rtol the importer set wins over the master's tolerance."""
    def run(*setup, rtol=None):
        cmds = ["inst", "g", "setr", vr["omega"], 0.7]
        if rtol is not None:
            cmds += ["setr", vr["rtol"], rtol]
        cmds += [*setup, "enter", "exit", "run", 40, 2.0, vr["x"], "free"]
        rc, out, _, err = run_c(master, unzipdir, cmds)
        assert rc == 0 and "run ok" in out, err[-1000:]
        return _xs(out)[:, 1]
    ref = run("setup", 0)
    assert np.array_equal(run("setuptol", 0, 1e-8), ref)
    coarse = run("setuptol", 0, 1e-4)
    assert 1e-7 < np.max(np.abs(coarse - ref)) < 1e-2
    assert np.array_equal(run("setuptol", 0, 1e-4, rtol=1e-8), ref)


def test_restoring_a_state_of_an_instance_with_other_parameters_restores_them(unzipdir):
    """The state carries the parameters it was computed with; restoring it into an
    instance with r_k = 1 makes that instance report and integrate with r_k = 4."""
    a = Runner(unzipdir, dict(init="rest", omega=0.7, r_k=4.0))
    b = Runner(unzipdir, dict(init="rest", omega=0.7, r_k=1.0))
    for _ in range(100):
        assert a.step(0.05) == "ok" and b.step(0.05) == "ok"
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    t_save = a.t
    ref = [(a.step(0.05), a.get("x"))[1] for _ in range(200)]
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.t = t_save
    assert b.get("r_k") == 4.0
    got = [(b.step(0.05), b.get("x"))[1] for _ in range(200)]
    a.free()
    b.free()
    assert got == ref


# ------------------------------------------------------------------------------- interrupt (fmpy)
@pytest.mark.parametrize("native", ["1", "0"])
def test_ctrl_c_in_an_fmpy_host_reaches_the_host_as_keyboard_interrupt(fmu_path, tmp_path, native):
    """Ctrl-C while fmpy is inside the FMU gives the host a KeyboardInterrupt (not an
    FMI error or a fatal status); the instance can still be freed.

    The test waits for the state it needs, whatever comes before it (on a cold cache the
    first-use compile logs a warning first, and takes tens of seconds): a thread of the host says
    'stepping' once the main thread is inside fmi2DoStep (a step takes seconds), and the host says where
    the KeyboardInterrupt came from."""
    script = textwrap.dedent(f"""
        import sys, threading, time
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave
        d = extract({fmu_path!r})
        md = read_model_description(d)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName='g')
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        calls = done = 0

        def watch():   # runs whenever the main thread gives up the GIL: in a step, natively or in its Python
            while not calls > done:
                time.sleep(0.01)
            print('stepping', flush=True)
        threading.Thread(target=watch, daemon=True).start()
        t = 0.0
        try:
            while True:
                calls += 1
                fmu.doStep(t, 5e5)
                done += 1
                t += 5e5
        except KeyboardInterrupt:
            print('interrupted', 'inside fmi2DoStep' if calls > done else 'between steps', flush=True)
            fmu.freeInstance()
            sys.exit(130)
        except FMICallException as e:
            print('fmi error', e, flush=True)
            sys.exit(1)
    """)
    env = dict(os.environ, HBM_CORE_FMU_NATIVE=native)
    with Child([sys.executable, "-c", script], env=env, cwd=tmp_path, sigint_default=True) as pr:
        pr.wait_for_line(lambda ln: ln == "stepping", timeout=900, what="'stepping' (inside fmi2DoStep)")
        pr.send_signal(signal.SIGINT)
        rc, out, err = pr.finish(timeout=300)
    assert rc == 130 and "interrupted inside fmi2DoStep" in out, (rc, out, err[-2000:])


# ----------------------------------------------------------------------------------- cold start
def test_first_use_loads_the_kernels_compiled_at_build_and_the_next_process_reuses_the_copy(master, unzipdir, vr,
                                                                                             tmp_path):
    """In a fresh cache folder the first process copies the bundled hbm_core there and loads the numba
    kernels that build-fmu compiled and shipped in the FMU (this machine is of the build's kind: same
    numba, Python and CPU), so it compiles nothing; the next process uses the same folder."""
    env = dict(only_path_env(), HBM_CORE_FMU_CACHE=str(tmp_path / "cache"))
    cmds = ["inst", "g", "seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit",
            "run", 10, 0.05, vr["x"], "free"]
    logs = []
    for _ in range(2):
        rc, out, log, err = run_c(master, unzipdir, cmds, env=env)
        assert rc == 0 and "run ok" in out, err[-2000:]
        logs.append(log)
    assert not any("compiled the numerical kernels" in m for lg in logs for m in lg), logs
    loaded = [m for m in logs[0] if "loaded the numerical kernels compiled at build" in m]
    assert len(loaded) == 1 and " ok logInit " in loaded[0], logs[0]
    assert not any("loaded the numerical kernels" in m for m in logs[1])
    used = [[m for m in lg if "using the FMU's bundled hbm_core from" in m] for lg in logs]
    assert used[0] == used[1] and len(used[0]) == 1 and str(tmp_path / "cache") in used[0][0]
    folder = used[0][0].rsplit(" from ", 1)[1]
    assert os.path.isfile(os.path.join(folder, "fmu_src", "cosim.py"))
