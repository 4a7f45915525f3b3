"""``hbm-core map``: the files it writes, resume, and bad input as one line in rpm and N m (exit 2)."""

from __future__ import annotations

import csv
import json

import pytest

import hbm_core as hc
from hbm_core.cli import app

from procs import main_err, one_line

ARGS = ["map", "--gear-pair", "light-load", "--rpm", "4000", "4400", "--torque", "20", "40", "--torques", "2"]


@pytest.mark.slow   # a whole command with real work, twice (~10 s at load 5)
def test_map_writes_its_table_landmarks_and_colour_map_and_a_rerun_reuses_the_torques(tmp_path, capsys):
    out = tmp_path / "m"
    assert app.main(ARGS + ["--quantity", "dynamic_factor", "--out", str(out)]) == 0
    first = capsys.readouterr().out
    for f in ("map.csv", "map.csv.provenance.json", "landmarks.csv", "landmarks.csv.provenance.json", "map.json",
              "map.png", "torques/T_20.0.json", "torques/T_40.0.json"):
        assert (out / f).is_file(), f
    rows = list(csv.DictReader(open(out / "map.csv", encoding="utf-8")))
    assert {r["torque_Nm"] for r in rows} == {"20.0", "40.0"} and "dynamic_factor" in rows[0]
    m = hc.rpm_torque_map(hc.gear_pair_preset("light-load"), (4000.0, 4400.0), (20.0, 40.0), 2)
    assert (out / "map.csv").read_text(encoding="utf-8") == m.to_csv()           # the CLI is the API's table
    side = json.loads((out / "map.csv.provenance.json").read_text())
    assert side["inputs"]["torques_Nm"] == [20.0, 40.0]
    assert [p["T_p"] for p in side["inputs"]["at_torque"]] == [20.0, 40.0]
    assert side["provenance"]["command"][:2] == ["hbm-core", "map"]
    doc = json.loads((out / "map.json").read_text())
    assert doc["success"] and [t["reused"] for t in doc["torques"]] == [False, False]
    assert "T_p = 20 N m: " in first and "2 of 2 torques complete over 4000-4400 rpm" in first
    assert app.main(ARGS + ["--out", str(out), "--no-plot", "-q"]) == 0
    assert capsys.readouterr().out == ""
    doc = json.loads((out / "map.json").read_text())
    assert [t["reused"] for t in doc["torques"]] == [True, True]
    assert (out / "map.csv").read_text(encoding="utf-8") == m.to_csv()


@pytest.mark.parametrize("argv,needle", [
    (["--rpm", "4400", "4000", "--torque", "20", "40"], "--rpm 4400 4000 is invalid: MIN must be below MAX"),
    (["--rpm", "0", "4000", "--torque", "20", "40"], "--rpm 0 is invalid: a speed in rpm must be a finite number > 0"),
    (["--rpm", "1", "4000", "--torque", "20", "40"], "--rpm 1 is below the lowest speed computed for this gear pair"),
    (["--rpm", "4000", "1e7", "--torque", "20", "40"], "--rpm 1e+07 is above the highest speed computed"),
    (["--rpm", "4000", "4400", "--torque", "40", "20"], "--torque 40 20 is invalid: MIN must be below MAX in N m"),
    (["--rpm", "4000", "4400", "--torque", "20", "nan"], "--torque 20 nan is invalid: the torques in N m must be finite"),
    (["--rpm", "4000", "4400", "--torque", "20", "40", "--torques", "1"],
     "--torque 20 40 is invalid: one torque (--torques 1) needs MIN = MAX in N m"),
    (["--rpm", "4000", "4400", "--torque", "20", "40", "--torques", "0"], "--torques 0 is invalid: must be 1 ... 1000"),
    (["--rpm", "4000", "4400", "--torque", "20", "40", "--quantity", "dte_rms"],
     "--quantity 'dte_rms' is invalid: must be one of dte_rms_um"),
    (["--rpm", "4000", "4400", "--torque", "20", "40", "-R", "0"], "--harmonics = 0"),
    (["--rpm", "4000", "4400", "--torque", "20", "40", "--workers", "0"], "--workers = 0"),
    (["--rpm", "4000", "--torque", "20", "40"], "expected 2 arguments"),
    (["--torque", "20", "40"], "the following arguments are required: --rpm"),
])
def test_bad_input_is_one_line_in_rpm_and_newton_metres(argv, needle, tmp_path, capsys):
    code, err = main_err(["map", "--gear-pair", "light-load", *argv, "--out", tmp_path / "x"], capsys)
    assert code == 2 and needle in one_line(err)
    assert not (tmp_path / "x").exists()   # refused before anything was written
