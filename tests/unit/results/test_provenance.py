"""Provenance in every result file, and the same inputs give byte-identical files apart from the time stamp.

The record (hbm_core/results/provenance.py) holds the versions of hbm-core (and its git commit in a
checkout), Python, numpy, scipy, numba and fmpy, the command line or API call, the start time and every
setting of the run. JSON files carry it as ``provenance``; a CSV has a sidecar ``<file>.provenance.json``.
"""

from __future__ import annotations

import json
import platform
from importlib import metadata
from pathlib import Path

import pytest

import hbm_core as hc
from hbm_core.cli import main
from hbm_core.results import provenance

ROOT = Path(__file__).resolve().parents[3]


def _without_volatile(doc: dict) -> dict:
    doc = dict(doc)
    doc["provenance"] = provenance.stable_part(doc["provenance"])
    return doc


def _check_record(rec, command=None):
    assert rec["hbm_core"] == hc.__version__
    assert rec["python"] == platform.python_version()
    for dist in ("numpy", "scipy", "numba", "fmpy"):
        assert rec[dist] == metadata.version(dist), dist
    if (ROOT / ".git").exists():
        assert len(rec["git_commit"]) == 40
    assert rec["started"][:2] == "20" and rec["started"].endswith("+00:00")
    if command is not None:
        assert rec["command"] == ["hbm-core", *command]


def test_the_api_records_the_call_and_every_setting():
    br = hc.frequency_response(hc.baseline(), 0.3, 0.35, harmonics=12)
    rec = br.provenance
    _check_record(rec)
    assert "command" not in rec   # not run from the CLI
    assert rec["call"].startswith("frequency_response(params=Params(...), omega_min=0.3, omega_max=0.35, "
                                  "harmonics=12")
    s = rec["settings"]
    for key in ("harmonics", "samples", "aft", "newton_tol", "floquet_rtol", "omega_min", "omega_max",
                "period_doubling_depth", "stability", "events"):
        assert key in s, key
    assert s["continuation"]["ds_max"] == hc.ContinuationSettings().ds_max
    d = json.loads(br.to_json())
    assert d["provenance"]["settings"] == s and "time_total_s" in d["provenance"]["durations_s"]
    assert not any(k.startswith("time_") for k in d["stats"])   # wall times go with the provenance


def test_same_inputs_give_the_same_bytes_apart_from_the_time_stamp(tmp_path):
    a = hc.frequency_response(hc.baseline(), 0.3, 0.35)
    b = hc.frequency_response(hc.baseline(), 0.3, 0.35)
    ja, jb = json.loads(a.to_json()), json.loads(b.to_json())
    assert json.dumps(_without_volatile(ja)) == json.dumps(_without_volatile(jb))
    assert a.to_csv() == b.to_csv()


CLI = {
    "frf": (["frf", "--omega-min", "0.3", "--omega-max", "0.35", "-q"], "branch.json", ["branch.csv"]),
    "sweep": (["sweep", "--omega-min", "0.3", "--omega-max", "0.35", "--points", "2", "--max-periods", "300",
               "-q"], "sweep.json", ["sweep.csv"]),
    "bifurcation": (["bifurcation", "--omega-min", "0.3", "--omega-max", "0.35", "--points", "2", "--depth", "0",
                     "--samples", "8", "--max-periods", "300", "-q"], "bifurcation.json", ["bifurcation.csv"]),
}


@pytest.mark.parametrize("command", list(CLI))
@pytest.mark.slow
def test_cli_result_files_hold_provenance_and_repeat_byte_for_byte(tmp_path, command):
    argv, js, csvs = CLI[command]
    out = tmp_path / "o"
    argv = argv + ["--out", str(out)]
    runs = []
    for _ in range(2):
        assert main(argv) == 0
        files = {name: (out / name).read_bytes() for name in [js, *csvs]}
        files.update({f"{c}.provenance.json": (out / f"{c}.provenance.json").read_bytes() for c in csvs})
        runs.append(files)
    for run in runs:
        doc = json.loads(run[js])
        _check_record(doc["provenance"], argv)
        s = doc["provenance"]["settings"]
        assert s["omega_min"] == 0.3 and s["omega_max"] == 0.35
        if command != "frf":
            assert s["max_periods"] == 300 and "rtol" in s
        if command == "bifurcation":
            assert s["samples"] == 8 and s["depth"] == 0
        for c in csvs:
            side = json.loads(run[f"{c}.provenance.json"])
            assert side["file"] == c
            _check_record(side["provenance"], argv)
    for name in runs[0]:
        if name.endswith(".json"):
            a, b = json.loads(runs[0][name]), json.loads(runs[1][name])
            assert json.dumps(_without_volatile(a)) == json.dumps(_without_volatile(b)), name
        else:
            assert runs[0][name] == runs[1][name], name


def test_the_summary_of_run_holds_the_provenance(tmp_path):
    rec = provenance.collect({"call": "f()", "started": provenance.now()}, {"omega": 0.6})
    text = provenance.markdown(rec)
    assert text.startswith("## Provenance") and "omega = 0.6" in text and f"numpy: {metadata.version('numpy')}" in text


def test_a_study_document_and_its_csvs_hold_provenance(tmp_path, monkeypatch):
    from hbm_core.studies import runner
    st = runner.Study("small", "two curves", "-", "r_k", (runner.Curve("a", {"r_k": 2.0}), runner.Curve("b", {})),
                      omega_min=0.3, omega_max=0.35)
    monkeypatch.setitem(runner.STUDIES, "small", st)
    runner.run("small", str(tmp_path), runner.SerialExecutor(), plot=False)
    doc = json.loads((tmp_path / "small.json").read_text())
    rec = doc["provenance"]
    _check_record(rec)
    assert rec["settings"]["curves"] == {"a": {"r_k": 2.0}, "b": {}}
    assert rec["settings"]["signature"]["harmonics"] == 24 and rec["settings"]["omega_range"] == [0.3, 0.35]
    assert all("provenance" not in c["branch"] for c in doc["curves"])   # one record for the document
    side = json.loads((tmp_path / "small_a.csv.provenance.json").read_text())
    assert side["file"] == "small_a.csv" and side["provenance"] == rec


def test_an_si_csv_is_rebuilt_byte_for_byte_from_its_sidecar_alone(tmp_path, monkeypatch):
    """The sidecar of ``frf --gear-pair truck-axle`` holds the gear pair's fields (not a name or a path), the
    parameter set and the SI columns' settings: from it alone, in another folder, the same CSV."""
    from hbm_core.frf.rerun import rerun
    from hbm_core.model.physical import gear_pair_preset
    out = tmp_path / "o"
    assert main(["frf", "--gear-pair", "truck-axle", "--rpm", "1000", "8000", "--out", str(out), "-q"]) == 0
    csv_bytes = (out / "branch.csv").read_bytes()
    doc = json.loads((out / "branch.json").read_text())
    side = json.loads((out / "branch.csv.provenance.json").read_text())
    assert side["inputs"]["params"] == doc["params"]
    assert side["inputs"]["physical"]["gear_pair"] == gear_pair_preset("truck-axle").to_dict() == \
        doc["physical"]["gear_pair"]
    assert side["provenance"]["settings"]["record"]["kind"] == "si_columns"
    assert side["provenance"]["settings"]["record"]["n_per_mesh"] == 256
    alone = tmp_path / "elsewhere"
    alone.mkdir()
    (alone / "side.json").write_bytes((out / "branch.csv.provenance.json").read_bytes())
    for f in out.iterdir():
        f.unlink()
    monkeypatch.chdir(alone)
    br = rerun(alone / "side.json", alone / "again")
    assert (alone / "again" / "branch.csv").read_bytes() == csv_bytes
    assert br.columns["rpm"][0] == pytest.approx(1000.0) and br.columns["rpm"][-1] == pytest.approx(8000.0)
    again = json.loads((alone / "again" / "branch.csv.provenance.json").read_text())
    assert again["inputs"] == side["inputs"]
    assert again["provenance"]["settings"] == side["provenance"]["settings"]


def test_rerun_refuses_a_sidecar_that_does_not_record_a_frequency_response(tmp_path):
    from hbm_core.frf.rerun import rerun
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"file": "sweep.csv", "provenance": {"call": "sweep(...)", "settings": {}}}))
    with pytest.raises(hc.ParameterError, match="not the sidecar of a frequency response"):
        rerun(path)


@pytest.mark.parametrize("extra", [["--omega-min", "0.3", "--omega-max", "0.35", "--direction", "down"],
                                   ["--gear-pair", "truck-axle", "--rpm", "2000", "3000"]],
                         ids=["dimensionless", "si"])
def test_a_sweep_csv_is_rebuilt_byte_for_byte_from_its_sidecar_alone(tmp_path, extra):
    """The sweep's sidecar holds its parameter set (and the gear pair's fields), the frequencies, the
    direction and the SI columns' settings: from it alone, the same sweep.csv."""
    from hbm_core.cli.sweep import rerun_sweep
    out = tmp_path / "o"
    assert main(["sweep", *extra, "--points", "3", "--max-periods", "300", "--out", str(out), "-q"]) == 0
    text = (out / "sweep.csv").read_text()
    side = json.loads((out / "sweep.csv.provenance.json").read_text())
    s = side["provenance"]["settings"]
    assert s["direction"] == ("down" if "--direction" in extra else "both")   # the run's, not a default
    assert ("physical" in side["inputs"]) == ("--gear-pair" in extra) and ("si_columns" in s) == ("--gear-pair" in extra)
    alone = tmp_path / "side.json"
    alone.write_bytes((out / "sweep.csv.provenance.json").read_bytes())
    for f in out.iterdir():
        f.unlink()
    assert rerun_sweep(alone) == text
