"""Speeds given in the user's units (--rpm, --mesh-hz, --at-rpm with --gear-pair) are checked in those
units, before any work: outside the computed range (omega~ 0.001 ... 50, the bounds of --omega-min /
--omega-max), not finite, not positive, reversed or equal, each is exit 2 with one line that quotes the
value as given and the limit in the same unit. Options that the SI ones replace (--omega-min with
--rpm, --preset beside --gear-pair) are refused, not dropped; an unknown --gear-pair names the presets."""

import pytest

from hbm_core.cli import main

RANGE_COMMANDS = {"frf": [], "sweep": ["--points", "3"], "bifurcation": ["--points", "3"], "runup": []}

CASES = [  # (speed options, the start of the line after "hbm-core: error: ", then a part of its rest)
    (["--mesh-hz", "1e9", "1e10"], "--mesh-hz 1e+09 is above the highest speed computed for this gear pair", "Hz (omega~ = 50"),
    (["--rpm", "1000", "1e300"], "--rpm 1e+300 is above the highest speed", "rpm (omega~ = 50"),
    (["--rpm", "0.001", "1"], "--rpm 0.001 is below the lowest speed computed for this gear pair", "rpm (omega~ = 0.001)"),
    (["--rpm", "4000", "inf"], "--rpm inf is invalid", "a speed in rpm must be a finite number > 0"),
    (["--rpm", "nan", "4000"], "--rpm nan is invalid", "finite number > 0"),
    (["--rpm", "-5", "4000"], "--rpm -5 is invalid", "finite number > 0"),
    (["--rpm", "3000", "3000"], "--rpm 3000 3000 is invalid", "MIN and MAX must differ"),
]


@pytest.mark.parametrize("command", list(RANGE_COMMANDS))
@pytest.mark.parametrize("speeds, start, part", CASES)
def test_a_speed_range_is_checked_in_the_users_unit(command, speeds, start, part, tmp_path, capsys):
    if command == "runup" and speeds[0] == "--mesh-hz":
        speeds = ["--rpm", "4000", "1e12"]     # runup takes --rpm only
        start, part = "--rpm 1e+12 is above the highest speed", "rpm (omega~ = 50"
    out = tmp_path / "out"
    code = main([command, "--gear-pair", "light-load", *speeds, *RANGE_COMMANDS[command], "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"hbm-core: error: {start}") and part in err[0], err
    assert not out.exists()


def test_a_reversed_range_is_refused_except_by_runup(tmp_path, capsys):
    assert main(["frf", "--gear-pair", "light-load", "--rpm", "7000", "4000", "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "--rpm 7000 4000 is invalid: MIN must be below MAX" in capsys.readouterr().err


@pytest.mark.parametrize("rpm, part", [("-5000", "--at-rpm -5000 is invalid: a speed in rpm must be a finite number"),
                                       ("nan", "--at-rpm nan is invalid"), ("inf", "--at-rpm inf is invalid"),
                                       ("1e-300", "--at-rpm 1e-300 is below the lowest speed"),
                                       ("1e9", "--at-rpm 1e+09 is above the highest speed")])
def test_at_rpm_is_checked_in_rpm_by_run_and_simulate(rpm, part, fmu_path, tmp_path, capsys):
    for argv in (["run", "--gear-pair", "truck-axle", "--at-rpm", rpm, "--out", str(tmp_path / "r"), "-q"],
                 ["simulate", fmu_path, "--gear-pair", "truck-axle", "--at-rpm", rpm, "--out", str(tmp_path / "s"), "-q"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"hbm-core: error: {part}"), (argv, err)


def test_run_at_a_speed_outside_its_curve_says_the_curves_range_in_rpm(tmp_path, capsys):
    assert main(["run", "--gear-pair", "truck-axle", "--at-rpm", "99999", "--out", str(tmp_path / "r"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "--at-rpm 99999 is outside the frequency response's range" in err and " rpm (give --rpm" in err, err


@pytest.mark.parametrize("extra, named", [(["--rpm", "4000", "6000", "--omega-min", "0.3"], "--omega-min"),
                                          (["--mesh-hz", "600", "900", "--omega-max", "2"], "--omega-max"),
                                          (["--rpm", "4000", "6000", "--omega-mi", "0.3"], "--omega-min")])
def test_a_dimensionless_range_beside_an_si_one_is_refused(extra, named, tmp_path, capsys):
    assert main(["frf", "--gear-pair", "light-load", *extra, "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{named} is a dimensionless speed" in err and "give one of them" in err, err


def test_preset_beside_gear_pair_is_refused_even_at_its_default(tmp_path, capsys):
    assert main(["frf", "--gear-pair", "light-load", "--preset", "baseline", "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "--gear-pair replaces --preset/--config/--set" in capsys.readouterr().err


def test_an_unknown_gear_pair_names_the_presets(tmp_path, capsys):
    assert main(["frf", "--gear-pair", "bogus", "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "--gear-pair bogus is neither a file nor a preset" in err
    assert all(p in err for p in ("paper-4.1", "truck-axle", "light-load")), err
