"""The commands that run the FMU (simulate, run): bad start values and arguments exit 2 in one line, a failed
FMU start is exit 1 with the FMU's reason, and the summary lists only what was written."""

from __future__ import annotations

import pytest

from procs import main_err, one_line, run_cli as run


@pytest.mark.parametrize("start,needle", [
    (["zeta=-1"], "zeta = -1.0 is invalid: must be >= 0"),
    (["omega=-1"], "omega = -1.0 is invalid: must be >= 0"),
    (["config_file=nonexist.toml"], "nonexist.toml"),
    (["init=hbm", "hbm_branch=index", "hbm_index=7"], "hbm_index"),
])
def test_simulate_start_values_the_fmu_refuses_exit_2(fmu_path, tmp_path, start, needle):
    """A start value the FMU refuses before its first step is bad input: exit 2 and one line with the
    FMU's reason (it was exit 1, 'simulation failed')."""
    args = [a for kv in start for a in ("--start", kv)]
    r = run("simulate", fmu_path, *args, "--stop-time", "1", "--out", tmp_path / "a", "--no-plot")
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert "the FMU did not start with these start values" in line and needle in line


def test_simulate_exits_1_with_the_fmus_reason(fmu_path, tmp_path):
    inp = tmp_path / "in.csv"
    inp.write_text("time,omega\n0,0.5\n0.5,nan\n")
    r = run("simulate", fmu_path, "--input", inp, "--stop-time", "1", "--out", tmp_path / "b", "--no-plot",
            timeout=120)
    assert r.returncode == 1
    assert "non-finite input" in r.stderr.splitlines()[-1]
    rows = (tmp_path / "b" / "simulation.csv").read_text().splitlines()
    assert len(rows) >= 2  # the samples before the failure are kept


@pytest.mark.parametrize("make,needle", [
    (lambda d: d / "x.fmu", "must be an existing .fmu file"),
    (lambda d: (d / "x.fmu").write_text("not a zip") and d / "x.fmu", "is not an FMU"),
])
def test_simulate_refuses_what_is_not_an_fmu(tmp_path, make, needle, capsys):
    code, err = main_err(["simulate", make(tmp_path), "--out", tmp_path / "o"], capsys)
    assert code == 2 and needle in one_line(err)


@pytest.mark.parametrize("extra,needle", [
    (["--start", "omega=abc"], "--start omega = 'abc' is invalid: must be a number"),
    (["--start", "hbm_harmonics=abc"], "--start hbm_harmonics = 'abc' is invalid: must be an integer"),
    (["--start", "nosuch=1"], "nosuch"),
    (["--start", "x=0.5"], "--start = 'x' is invalid: is an output of the FMU and takes no start value"),
    (["--start", "omega_n=5"], "is a calculated parameter of the FMU and takes no start value"),
    (["--stop-time", "inf"], "--stop-time = inf is invalid"),
    (["--stop-time", "1e9", "--step", "1e-3"], "at most 2000000"),
    (["--step", "0"], "--step = 0.0"),
    (["--input", "EMPTY"], "at least one row"),
    (["--input", "TEXT"], "line 2 holds a value that is not a number"),
    (["--input", "RAGGED"], "line 3 has 3 values, the header 2"),
    (["--input", "BADHEAD"], "not inputs: bogus"),
])
def test_simulate_bad_arguments_exit_2(fmu_path, tmp_path, extra, needle, capsys):
    files = {"EMPTY": "", "TEXT": "time,omega\n0,abc\n", "RAGGED": "time,omega\n0,0.5\n1,2,3\n",
             "BADHEAD": "time,bogus\n0,1\n"}
    extra = list(extra)
    if extra[0] == "--input":
        (tmp_path / "in.csv").write_text(files[extra[1]])
        extra[1] = tmp_path / "in.csv"
    code, err = main_err(["simulate", fmu_path, *extra, "--out", tmp_path / "o"], capsys)
    assert code == 2 and needle in one_line(err)


def test_run_reports_a_failed_fmu_start_instead_of_numbers(tmp_path):
    """At omega = 1.2 the baseline has no stable period-one solution: the HBM start must fail, loudly."""
    r = run("run", "--out", tmp_path, "--omega-min", "1.0", "--omega-max", "1.4", "--omega", "1.2",
            "--periods", "3", "-q")
    assert r.returncode == 1
    assert "the FMU run from the HBM initialiser failed" in r.stderr and "none of the" in r.stderr
    summary = (tmp_path / "summary.md").read_text()
    hbm_row = [l for l in summary.splitlines() if l.startswith("| hbm |")][0]
    assert "failed" in hbm_row and "1.175" not in hbm_row
    assert [l for l in summary.splitlines() if l.startswith("| rest |")][0].count("|") == 5


def test_run_lists_only_the_files_it_wrote_and_names_the_changed_parameters(tmp_path):
    """A run whose HBM start fails writes no fmu_hbm.csv: its summary must not list one, and an earlier
    run's fmu_hbm.csv in the same folder must not pass for this run's. Titles and the summary name the
    parameters (a title said 'baseline' for --set r_k=0.5)."""
    ok = run("run", "--out", tmp_path, "--omega-min", "0.5", "--omega-max", "0.7", "--periods", "3", "-q")
    assert ok.returncode == 0 and (tmp_path / "fmu_hbm.csv").exists()
    r = run("run", "--out", tmp_path, "--omega-min", "1.0", "--omega-max", "1.4", "--omega", "1.2",
            "--set", "r_k=0.9", "--periods", "3", "-q")
    assert r.returncode == 1
    summary = (tmp_path / "summary.md").read_text()
    assert summary.startswith("# hbm-core run: baseline + r_k=0.9\n")
    files = [l for l in summary.splitlines() if "Files:" in l][0]
    assert "fmu_rest.csv" in files and "fmu_hbm.csv" in files.split("not written")[1]
    assert "fmu_hbm.csv" not in files.split("not written")[0]
    assert not (tmp_path / "fmu_hbm.csv").exists() and (tmp_path / "fmu_rest.csv").exists()


# ------------------------------------------------------------------ simulate in both coupling modes
@pytest.fixture(scope="module")
def coupling_runs(fmu_path, tmp_path_factory):
    """simulate of the truck-axle pair at 3000 rpm from rest: speed mode, flanges mode with the default (balanced)
    gear torque, and flanges mode with a gear torque below the balance (the rigid body accelerates)."""
    import numpy as np
    d = tmp_path_factory.mktemp("coupling")
    common = ["--gear-pair", "truck-axle", "--at-rpm", "3000", "--stop-time", "0.01", "--step", "2e-5", "--no-plot",
              "-q"]
    runs = {}
    for name, extra in (("speed", []), ("balanced", ["--coupling", "flanges"]),
                        ("step", ["--coupling", "flanges", "--pinion-torque", "650", "--gear-torque", "2000"])):
        r = run("simulate", fmu_path, *common, *extra, "--out", d / name)
        assert r.returncode == 0, r.stderr
        runs[name] = np.genfromtxt(d / name / "simulation.csv", delimiter=",", names=True)
    return runs


def test_simulate_flanges_with_balanced_torques_is_speed_mode_and_the_torques_move_the_shafts_as_eq_1(coupling_runs):
    """--coupling flanges writes the flange torques, angles and speeds. With the default gear torque (the balance
    T_p lambda_gd1 / lambda_pd1) the mesh motion is speed mode's at --at-rpm; with other torques the flange columns
    obey the rigid-body equation of Eqs. (1a-b): I_p w_p + (I_g / n) w_g = J w0 + (T_p - T_g / n) t and the same
    for the angles, integrated once more."""
    import math
    import numpy as np
    from hbm_core.model.physical import gear_pair_preset
    gp = gear_pair_preset("truck-axle")
    n = gp.lambda_gd1 / gp.lambda_pd1
    J, w0 = gp.I_p + gp.I_g / n**2, 3000 * 2 * math.pi / 60
    speed, bal, step = coupling_runs["speed"], coupling_runs["balanced"], coupling_runs["step"]
    flange = {"pinion_torque", "gear_torque", "pinion_angle", "pinion_speed_out", "gear_angle", "gear_speed_out"}
    assert flange <= set(bal.dtype.names) and flange <= set(step.dtype.names)
    assert not flange & set(speed.dtype.names) - {"pinion_torque"}   # speed mode: no zero flange columns
    assert np.all(bal["pinion_torque"] == gp.T_p) and np.allclose(bal["gear_torque"], gp.T_p * n, rtol=1e-15)
    assert np.all(step["pinion_torque"] == 650.0) and np.all(step["gear_torque"] == 2000.0)
    assert np.array_equal(bal["time"], speed["time"]) and np.max(np.abs(bal["x"] - speed["x"])) < 1e-9
    for r, dT in ((bal, 0.0), (step, 650.0 - 2000.0 / n)):
        t = r["time"]
        L = gp.I_p * r["pinion_speed_out"] + gp.I_g / n * r["gear_speed_out"]
        A = gp.I_p * r["pinion_angle"] + gp.I_g / n * r["gear_angle"]
        assert np.max(np.abs(L - (J * w0 + dT * t))) < 1e-9 * J * w0
        assert np.max(np.abs(A - (J * w0 * t + dT * t**2 / 2))) < 1e-9 * J * w0 * t[-1]
    assert step["pinion_speed_out"][-1] - w0 == pytest.approx(dT / J * step["time"][-1], rel=0.05)  # + vibration


@pytest.mark.parametrize("extra,needle", [
    (["--coupling", "flanges"], "--coupling flanges needs --gear-pair PAIR"),
    (["--pinion-torque", "600"], "--pinion-torque needs --gear-pair PAIR"),
    (["--coupling", "sped"], "--coupling = 'sped' is invalid: must be one of speed, flanges (did you mean"),
    (["--gear-pair", "truck-axle", "--at-rpm", "3000", "--gear-torque", "5"], "--gear-torque is the gear flange's load "
                                                                             "of --coupling flanges"),
    (["--gear-pair", "truck-axle", "--at-rpm", "3000", "--coupling", "flanges", "--gear-torque", "nan"],
     "--gear-torque nan N.m is invalid: a torque must be a finite number [N.m]"),
    (["--gear-pair", "truck-axle", "--at-rpm", "3000", "--start", "coupling=flanges"], "leave --start coupling out"),
    (["--gear-pair", "truck-axle", "--coupling", "flanges", "--start", "pinion_speed=300"],
     "--coupling flanges does not read --start pinion_speed"),
    (["--gear-pair", "truck-axle", "--coupling", "flanges"], "needs the speed: --at-rpm RPM (or --start "
                                                             "pinion_speed_start=RAD_PER_S)"),
    (["--gear-pair", "truck-axle", "--at-rpm", "3000", "--pinion-torque", "1", "--start", "pinion_torque=2"],
     "--pinion-torque and --start pinion_torque both give the pinion torque"),
    (["--gear-pair", "truck-axle", "--at-rpm", "3000", "--coupling", "flanges", "--gear-torque", "1", "--input",
      "TORQUES"], "--gear-torque and the --input column gear_torque both give the input gear_torque"),
])
def test_simulate_coupling_options_refuse_bad_input_in_one_line(fmu_path, tmp_path, extra, needle, capsys):
    extra = list(extra)
    if "TORQUES" in extra:
        (tmp_path / "in.csv").write_text("time,gear_torque\n0,1\n")
        extra[extra.index("TORQUES")] = tmp_path / "in.csv"
    code, err = main_err(["simulate", fmu_path, *extra, "--out", tmp_path / "o"], capsys)
    assert code == 2 and needle in one_line(err)
