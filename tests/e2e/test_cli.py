"""The hbm-core command: output schemas, exit codes, one-line errors, --help everywhere."""

import csv
import json
import os

import pytest

from hbm_core.cli import main

from procs import run_cli as run


def test_frf_outputs_match_the_schema(tmp_path):
    out = tmp_path / "o"
    r = run("frf", "--omega-min", "0.3", "--omega-max", "1.0", "--out", str(out), "--plot", "--omega-n", "4635", "-q")
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    doc = json.loads((out / "branch.json").read_text())
    assert {"params", "solver", "points", "events"} <= set(doc)
    assert set(doc["params"]) >= {"Tp", "zeta", "sigma", "r_k", "r_da", "r_p", "r_g", "k_d", "k_c", "c_d", "c_c",
                                  "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc", "e"}
    assert {"harmonics", "samples", "version"} <= set(doc["solver"])
    for p in doc["points"]:
        assert {"omega", "mean", "rms", "rms_total", "min_x", "max_x", "stable", "multipliers", "contact"} <= set(p)
        assert p["contact"] in ("none", "single", "double")
        assert len(p["multipliers"]) == 2 and all(len(m) == 2 for m in p["multipliers"])
        assert isinstance(p["stable"], bool)
        assert p["rms_total"] ** 2 == pytest.approx(p["mean"] ** 2 + p["rms"] ** 2)
    types = [e["type"] for e in doc["events"]]
    assert {"contact_loss", "double_sided_impact", "fold", "period_doubling"} <= set(types)
    assert all(t in ("fold", "period_doubling", "neimark_sacker", "contact_loss", "double_sided_impact") for t in types)
    idx = [e["index"] for e in doc["events"]]
    assert idx == sorted(idx)  # branch order
    rows = list(csv.DictReader(open(out / "branch.csv")))
    assert len(rows) == len(doc["points"])
    assert (out / "frf.png").stat().st_size > 10000


def test_sweep_outputs_match_the_schema(tmp_path):
    out = tmp_path / "s"
    r = run("sweep", "--omega-min", "0.3", "--omega-max", "0.5", "--points", "3", "--direction", "both",
            "--out", str(out), "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "sweep.json").read_text())
    assert len(doc["points"]) == 6
    for p in doc["points"]:
        assert {"omega", "direction", "mean", "rms", "min_x", "max_x", "period"} <= set(p)
        assert p["direction"] in ("up", "down") and p["period"] == 1
    assert [p["direction"] for p in doc["points"]] == ["up"] * 3 + ["down"] * 3


def test_config_and_set(tmp_path):
    cfg = tmp_path / "p.toml"
    cfg.write_text("r_k = 0.5\n")
    out = tmp_path / "o"
    assert main(["frf", "--config", str(cfg), "--set", "r_p=1.05", "--set", "k_d=[-0.081,0.0588]",
                 "--omega-min", "0.3", "--omega-max", "0.4", "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "branch.json").read_text())
    assert doc["params"]["r_k"] == 0.5 and doc["params"]["r_p"] == 1.05 and doc["params"]["k_d"] == [-0.081, 0.0588]


@pytest.mark.parametrize("args,needle", [
    (["frf", "--out", "X", "--set", "sigma=-1"], "sigma"),
    (["frf", "--out", "X", "--set", "bogus=1"], "bogus"),
    (["frf", "--out", "X", "--set", "k_d=[1,"], "k_d"),
    (["frf", "--out", "X", "--config", "/nonexistent.toml"], "config"),
    (["frf", "--out", "X", "--omega-min", "2", "--omega-max", "1"], "omega"),
    (["frf", "--out", "X", "--omega-min", "abc"], "omega-min"),
    (["frf", "--out", "X", "--harmonics", "0"], "harmonics"),   # frequency_response names its keyword
    (["sweep", "--omega-min", "1", "--omega-max", "2", "--points", "0", "--out", "X"], "points"),
    (["frf"], "--out"),
    (["nosuchcommand"], "nosuchcommand"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr


def test_malformed_toml_names_the_line(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("Tp = 0.1\nzeta = = 3\n")
    r = run("frf", "--config", str(cfg), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "line 2" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("cmd", [[], ["frf"], ["sweep"], ["run"], ["simulate"], ["build-fmu"]])
def test_help_everywhere(cmd):
    r = run(*cmd, "--help")
    assert r.returncode == 0 and "usage" in r.stdout


def test_simulate_writes_csv_and_plot(fmu_path, tmp_path):
    inp = tmp_path / "in.csv"
    inp.write_text("time,omega\n0,0.5\n10,0.7\n20,0.7\n")
    r = run("simulate", fmu_path, "--start", "init=rest", "--start", "r_k=0.5", "--input", str(inp),
            "--stop-time", "20", "--step", "0.05", "--out", str(tmp_path / "sim"), "-q")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "sim" / "simulation.csv")))
    assert len(rows) >= 400 and {"time", "x", "v", "contact", "impacts", "dte", "mesh_force"} <= set(rows[0])
    assert (tmp_path / "sim" / "simulation.png").stat().st_size > 5000


def test_simulate_bad_input(fmu_path, tmp_path):
    r = run("simulate", fmu_path, "--start", "nosuch=1", "--out", str(tmp_path))
    assert r.returncode == 2 and "nosuch" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run("simulate", str(tmp_path / "none.fmu"), "--out", str(tmp_path))
    assert r.returncode == 2 and "FMU" in r.stderr


def test_build_fmu_command(tmp_path):
    r = run("build-fmu", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "no problems" in r.stdout and (tmp_path / "HypoidGearPair.fmu").exists()


def test_main_job(tmp_path):
    """The quick start's first command (after the install): hbm-core run on the baseline."""
    r = run("run", "--out", str(tmp_path / "out"), "--periods", "60", "-q")
    assert r.returncode == 0, r.stderr
    for f in ("HypoidGearPair.fmu", "branch.json", "branch.csv", "frf.png", "fmu_runs.png", "fmu_hbm.csv",
              "fmu_rest.csv", "summary.md"):
        assert (tmp_path / "out" / f).stat().st_size > 0, f
    text = (tmp_path / "out" / "summary.md").read_text()
    assert "| fold |" in text and "| hbm |" in text and "| rest |" in text


def test_build_fmu_writes_the_ssp_as_build_fmu_py_does(tmp_path):
    """The README calls build-fmu the same as python build_fmu.py, which has --ssp; build-fmu had not."""
    import zipfile
    r = run("build-fmu", "--out", tmp_path, "--ssp", "-q")
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(tmp_path / "HypoidGearPair.ssp") as z:
        names = z.namelist()
        assert "SystemStructure.ssd" in names and any(n.endswith("HypoidGearPair.fmu") for n in names)


@pytest.mark.parametrize("args", [
    ["frf", "--omega-min", "1.0", "--omega-max", "0.3"],
    ["frf", "-R", "0"],
    ["frf", "--omega-min", "0"],
    ["sweep", "--omega-min", "1", "--omega-max", "2", "--points", "0"],
    ["frf", "--set", "bogus=1"],
], ids=["range", "R0", "omega0", "points0", "key"])
def test_a_refused_command_creates_no_folder_and_no_lock(tmp_path, args):
    """Bad arguments exit 2 and leave nothing: not the --out folder (nor its missing parents), and in a folder
    that existed, no lock file (its earlier content stays as it was)."""
    new = tmp_path / "a" / "b"
    assert main(args + ["--out", str(new), "-q"]) == 2
    assert not (tmp_path / "a").exists()
    old = tmp_path / "old"
    old.mkdir()
    (old / "branch.json").write_text("{}")
    assert main(args + ["--out", str(old), "-q"]) == 2
    assert sorted(os.listdir(old)) == ["branch.json"]


def test_a_dangling_symlink_as_out_is_named(tmp_path):
    link = tmp_path / "gone"
    link.symlink_to(tmp_path / "nowhere")
    r = run("frf", "--out", str(link))
    assert r.returncode == 2 and "dangling symbolic link" in r.stderr and len(r.stderr.strip().splitlines()) == 1
