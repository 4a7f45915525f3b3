"""Hostile and careless input, round two: each case fails with one clear line (exit 2), a clear
ParameterError, or an honest exit 1 with the reason; nothing is lost or half-written; nothing hangs.
The cases are the catalogue of docs/reliability.md ("Round two")."""

from __future__ import annotations

import errno
import json
import os
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.cli import app as cli
from hbm_core.cli.outdir import LOCK_NAME
from hbm_core.common import atomic
from hbm_core.studies import runner as studies
from hbm_core.common.errors import ParameterError
from hbm_core.model.params import load_toml, parse_assignment

import procs
from procs import HBM_CORE as EXE, Child, run_cli as run


def main_err(argv, capsys):
    """hbm-core in this process: (exit code, stderr)."""
    code = cli.main([str(a) for a in argv])
    return code, capsys.readouterr().err


def one_line(err):
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------------------------ 1. studies
def test_study_with_sweeps_writes_them(tmp_path, monkeypatch):
    """fig3's path (a study with time-integration sweeps) raised NameError: cdir in studies._collect."""
    small = studies.Study("fig3", "fig3, small", "4.1", "baseline", (studies.Curve("baseline", {}),),
                          omega_min=0.3, omega_max=0.5, sweeps=True, sweep_omegas=(0.35, 0.45))
    monkeypatch.setitem(studies.STUDIES, "fig3", small)
    res = studies.run("fig3", str(tmp_path), plot=False)
    assert len(res.sweeps) == 4 and not res.failed
    doc = json.loads((tmp_path / "curves" / "sweep_up.json").read_text())
    assert [p["omega"] for p in doc["points"]] == [0.35, 0.45]


# ------------------------------------------------------------------------- 2. damaged curve files
@pytest.fixture(scope="module")
def fig7_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig7")
    studies.run("fig7", str(out), plot=False)
    return out


@pytest.mark.parametrize("content", [b"garbage{", b"", b'{"label": "r_k=1", "status": "ok"', b"[1,2,3]",
                                     b"\xff\xfe\x00\x01", b'{"label": "r_k=1", "status": "ok", "signature": "S", '
                                     b'"branch": {"points": [{"omega": 1}]}}'],
                         ids=["garbage", "empty", "truncated", "list", "non-utf8", "wrong-shape"])
def test_damaged_curve_file_is_reported_and_recomputed(fig7_dir, content, tmp_path):
    out = tmp_path / "st"
    import shutil
    shutil.copytree(fig7_dir, out)
    bad = out / "curves" / "r_k_1.json"    # the curve r_k=1 (file names without '=' since issue 24)
    if b'"signature": "S"' in content:
        content = content.replace(b'"S"', json.dumps(studies.signature()).encode())
    bad.write_bytes(content)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "curves").iterdir()}
    notes = []
    res = studies.run("fig7", str(out), plot=False, notify=notes.append)
    assert not res.failed
    assert len(notes) == 1 and "r_k_1.json is damaged" in notes[0] and "computing it again" in notes[0], notes
    rec = json.loads(bad.read_text())
    assert rec["status"] == "ok" and rec["label"] == "r_k=1"
    after = {p.name: p.stat().st_mtime_ns for p in (out / "curves").iterdir()}
    assert [n for n in after if after[n] != before.get(n)] == ["r_k_1.json"]  # only it was recomputed


def test_damaged_curve_file_through_the_cli_is_one_line(fig7_dir, tmp_path, capsys):
    import shutil
    out = tmp_path / "st"
    shutil.copytree(fig7_dir, out)
    (out / "curves" / "r_k_2.json").write_text("garbage{")
    code, err = main_err(["study", "fig7", "--out", out, "-q"], capsys)
    assert code == 0
    line = one_line(err)
    assert "r_k_2.json is damaged: not valid JSON" in line


# ----------------------------------------------------------------- 3. SIGTERM, killed writers
def test_sigterm_is_handled_like_sigint(tmp_path):
    out = tmp_path / "o"
    lock = out / LOCK_NAME
    with Child(EXE + ["frf", "--period-doubling-depth", "2", "--out", out], sigint_default=True) as p:
        # the command holds its output folder (its signal handlers are in place) and has started the work
        deadline = time.monotonic() + 300
        while not (lock.exists() and lock.read_text()):
            assert time.monotonic() < deadline and p.proc.poll() is None, p.err
            time.sleep(0.05)
        p.send_signal(signal.SIGTERM)
        rc, _, err = p.finish(timeout=120)
    assert rc == 143, err
    assert one_line(err) == "hbm-core: terminated (SIGTERM)"
    assert [f for f in os.listdir(out) if f.endswith(".tmp")] == []


def test_a_ctrl_c_swallowed_in_a_ctypes_callback_still_ends_the_command(monkeypatch, capsys, tmp_path):
    """Seen with SIGTERM during numba's compilation (issue 24, found by the SIGTERM test above once it no
    longer slept): the handler's exception, raised inside one of llvmlite's ctypes callbacks, was printed
    as "Exception ignored on calling ctypes callback function" with a traceback and dropped, and the
    command exited 0. Now it exits 130 with its one line."""
    import ctypes
    callback = ctypes.CFUNCTYPE(None)(lambda: os.kill(os.getpid(), signal.SIGINT))  # the handler raises in it

    def frf(args):
        callback()
        return 0
    monkeypatch.setattr(cli, "cmd_frf", frf)
    code, err = main_err(["frf", "--out", tmp_path / "o", "-q"], capsys)
    assert code == 130
    assert one_line(err) == "hbm-core: interrupted"


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait(timeout=120)
    return p.pid


def test_temporary_files_of_killed_writers_are_removed_by_the_next_run(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    stale = out / f".branch.json.{_dead_pid()}.0123abcd.tmp"
    live = out / f".branch.json.{os.getppid()}.89abcdef.tmp"  # a writer that still runs: not touched
    other = out / ".notes.tmp"                                 # not ours: not touched
    for f in (stale, live, other):
        f.write_text("partial")
    code, _ = main_err(["frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", out, "-q"], capsys)
    assert code == 0
    assert not stale.exists() and live.exists() and other.exists()


def test_killed_study_leaves_nothing_the_next_run_keeps(tmp_path, capsys):
    out = tmp_path / "st"
    (out / "curves").mkdir(parents=True)
    stale = out / "curves" / f".r_k=1.json.{_dead_pid()}.0badc0de.tmp"
    stale.write_text("{partial")
    code, _ = main_err(["study", "fig7", "--out", out, "-q"], capsys)
    assert code == 0 and not stale.exists()


# --------------------------------------------------------------------------------- 4. file modes
@pytest.mark.parametrize("mask,mode", [(0o022, 0o644), (0o027, 0o640), (0o002, 0o664)])
def test_output_files_follow_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        f = tmp_path / "branch.json"
        atomic.write_text(f, "{}")
        assert stat.S_IMODE(f.stat().st_mode) == mode
        f.chmod(0o644)
        atomic.write_text(f, "{}")  # overwriting: the umask's mode again, not mkstemp's 0600
        assert stat.S_IMODE(f.stat().st_mode) == mode
    finally:
        os.umask(old)


def test_cli_outputs_are_0644_under_umask_022(tmp_path):
    out = tmp_path / "o"
    r = procs.run(["bash", "-c", f"umask 022 && {sys.executable} -m hbm_core.cli frf --omega-min 0.3 "
                                 f"--omega-max 0.35 --out {out} -q"], timeout=600)
    assert r.returncode == 0, r.stderr
    assert {f: oct(stat.S_IMODE((out / f).stat().st_mode)) for f in os.listdir(out)} == \
           {"branch.json": "0o644", "branch.csv": "0o644", "branch.csv.provenance.json": "0o644",
            ".hbm-core.lock": "0o644"}


# ---------------------------------------------------------------------------- 6. tiny frequencies
@pytest.mark.parametrize("call", [
    lambda: hc.frequency_response(hc.baseline(), 1e-9, 1e-8),
    lambda: hc.frequency_response(hc.baseline(), 1e-4, 0.5),
    lambda: __import__("hbm_core.timedomain.sweeps", fromlist=["sweep"]).sweep(hc.baseline(), [1e-6]),
    lambda: __import__("hbm_core.frf.initial", fromlist=["x"]).start_state(hc.baseline(), 1e-7),
], ids=["frf", "frf-window", "sweep", "hbm-start"])
def test_tiny_frequencies_are_refused_with_the_bound(call):
    with pytest.raises(ParameterError, match=r">= 0.001 \(below it the response is quasi-static"):
        call()


def test_tiny_frequencies_in_the_cli(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # --out X is relative: never into the checkout
    for argv in (["frf", "--omega-min", "1e-9", "--omega-max", "1e-8", "--out", "X"],
                 ["sweep", "--omega-min", "1e-6", "--omega-max", "1e-6", "--points", "1", "--out", "X"]):
        code, err = main_err(argv, capsys)
        assert code == 2 and ">= 0.001" in one_line(err)


def test_the_lowest_allowed_frequency_is_cheap_and_right(baseline_params):
    """At omega = 1e-3 the response is quasi-static: x follows the static deflection minus e."""
    br = hc.frequency_response(baseline_params, 1e-3, 2e-3, harmonics=8)
    assert br.success and all(p.stable for p in br.points)
    stat_x = hc.Model(baseline_params).static_deflection()
    assert br.points[0].mean == pytest.approx(stat_x, abs=1e-3)


# ------------------------------------------------------------------------------ 8. unbounded reads
@pytest.mark.parametrize("path_kind", ["dev-zero", "fifo", "directory", "oversized"])
def test_config_must_be_a_small_regular_file(tmp_path, path_kind, capsys):
    if path_kind == "dev-zero":
        path = "/dev/zero"
    elif path_kind == "fifo":
        path = tmp_path / "fifo"
        os.mkfifo(path)
    elif path_kind == "directory":
        path = tmp_path
    else:
        path = tmp_path / "big.toml"
        path.write_text("# padding\n" * 200_000)
    code, err = main_err(["frf", "--config", path, "--out", tmp_path / "o"], capsys)
    line = one_line(err)
    assert code == 2 and "config file" in line
    assert ("regular file" in line) if path_kind != "oversized" else ("at most 1048576 bytes" in line)


# ------------------------------------------------------------------------------------- 9. sizes
@pytest.mark.parametrize("argv,needle", [
    (["frf", "-R", "4", "--samples", "100000000", "--out", "X"], "n_samples = 100000000 is invalid: must be an integer 9 ... 65536"),
    (["frf", "-R", "1000000", "--out", "X"], "harmonics = 1000000 is invalid: must be an integer 1 ... 256"),
    (["study", "fig7", "-R", "0", "--out", "X"], "--harmonics = 0"),
    (["study", "fig7", "-R", "100000", "--out", "X"], "--harmonics = 100000"),
    (["bifurcation", "--samples", "0", "--out", "X"], "--samples = 0"),
    (["bifurcation", "--samples", "-3", "--out", "X"], "--samples = -3"),
    (["sweep", "--omega-min", "0.5", "--omega-max", "0.6", "--points", "2", "--max-periods", "0", "--out", "X"],
     "--max-periods = 0"),
    (["sweep", "--omega-min", "0.5", "--omega-max", "0.6", "--points", "2", "--max-periods", "-4", "--out", "X"],
     "--max-periods = -4"),
    (["bifurcation", "--max-periods", "0", "--out", "X"], "--max-periods = 0"),
    (["run", "--omega", "5", "--out", "X"], "--omega = 5.0 is invalid: must be >= 0.2 and <= 2.5"),
    (["run", "--periods", "0", "--out", "X"], "--periods = 0"),
    (["run", "--periods", "-5", "--out", "X"], "--periods = -5"),
    (["frf", "--plot", "--omega-n", "nan", "--out", "X"], "--omega-n = nan"),
    (["study", "fig7", "--dask-scheduler", "not a url", "--out", "X"], "must be a scheduler address"),
    (["study", "fig7", "--workers", "2", "--dask-scheduler", "tcp://127.0.0.1:9", "--out", "X"],
     "--workers = 2 is invalid: is for local processes: with --dask-scheduler"),
    (["frf", "--omega-n", "4635", "--out", "X"], "--omega-n = 4635.0 is invalid: labels the plot's Hz axis only"),
    (["frf", "--set", "r_k=0.5\nzeta=5", "--out", "X"], "one KEY=VALUE on one line"),
    (["frf", "--set", "r_k=" + "1" * 100000, "--out", "X"], "cannot be read as a number"),
    (["frf", "--set", "r_k=1" + "0" * 400, "--out", "X"], "r_k = <an integer of 401 digits> is invalid: must be finite"),
], ids=lambda v: v if isinstance(v, str) and len(v) < 40 else None)
def test_bad_sizes_and_values_exit_2_with_one_line(argv, needle, capsys, tmp_path):
    argv = [str(tmp_path / "out") if a == "X" else a for a in argv]
    code, err = main_err(argv, capsys)
    assert code == 2
    assert needle in one_line(err)
    # refused before any work: no output folder, no lock file (hbm_core.cli.outdir.LOCK_NAME)
    assert not (tmp_path / "out").exists()


def test_set_with_a_newline_changes_nothing_silently():
    with pytest.raises(ParameterError, match="one KEY=VALUE"):
        parse_assignment("r_k=0.5\nzeta=5")


def test_huge_numbers_in_the_api_and_in_files(tmp_path):
    with pytest.raises(ParameterError, match="r_k = <an integer of 401 digits> is invalid: must be finite"):
        hc.baseline().replace(r_k=10**400)
    f = tmp_path / "p.toml"
    f.write_text("r_k = " + "9" * 5000 + "\n")
    with pytest.raises(ParameterError, match="more than 4300 digits"):
        load_toml(f)
    f.write_text("r_k = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match="r_k = <an integer of 401 digits>"):
        load_toml(f)


# ----------------------------------------------------------- 12, 13, 18. simulate and run with an FMU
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


# --------------------------------------------------------------------- 15, 21. encodings, numbers
@pytest.mark.parametrize("data,needle", [
    ("r_k = 0.5\n".encode("utf-16"), "UTF-16 byte-order mark"),
    (b"\xef\xbb\xbfr_k = 0.5\n", "UTF-8 byte-order mark"),
    ("# caf\xe9\nr_k = 0.5\n".encode("latin-1"), "is not UTF-8 (byte 0xe9 on line 1)"),
], ids=["utf16-bom", "utf8-bom", "latin1"])
def test_non_utf8_config_says_so(tmp_path, data, needle, capsys):
    f = tmp_path / "p.toml"
    f.write_bytes(data)
    code, err = main_err(["frf", "--config", f, "--out", tmp_path / "o"], capsys)
    assert code == 2 and needle in one_line(err)


def test_numpy_numbers_are_numbers(baseline_params):
    br = hc.frequency_response(baseline_params, np.int64(2), np.float32(2.5))
    assert br.success and br.points[0].omega == 2.0 and type(br.points[0].omega) is float
    assert hc.baseline().replace(r_k=np.int64(2)).r_k == 2.0


def test_messages_show_plain_numbers():
    with pytest.raises(ParameterError) as e:
        hc.frequency_response(hc.baseline(), np.float64(1e-6), 1.0)
    assert "np.float64" not in str(e.value) and "omega_min = 1e-06" in str(e.value)


def test_api_frequency_response_with_a_dict_says_what_to_pass():
    with pytest.raises(ParameterError, match=r"params = 'dict' is invalid: must be a hbm_core.Params.*from_dict"):
        hc.frequency_response({"r_k": 1}, 0.2, 2.5)


# ------------------------------------------------------------------------------------- 20. messages
def test_disk_full_names_the_file_not_the_temporary(tmp_path, monkeypatch, capsys):
    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(atomic.os, "fsync", full)
    out = tmp_path / "o"
    code, err = main_err(["frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", out, "-q"], capsys)
    assert code == 2
    assert one_line(err) == f"hbm-core: error: {out / 'branch.json'}: No space left on device"
    assert [f for f in os.listdir(out) if f.endswith(".tmp")] == []


def test_failed_rename_names_the_destination(tmp_path, monkeypatch):
    def deny(a, b):
        raise PermissionError(errno.EACCES, "Permission denied", a, None, b)
    monkeypatch.setattr(atomic.os, "replace", deny)
    with pytest.raises(OSError) as e:
        atomic.write_text(tmp_path / "a.json", "{}")
    assert e.value.filename == str(tmp_path / "a.json") and ".tmp" not in str(e.value)


def test_unreachable_dask_scheduler_is_one_line(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(studies, "DASK_CONNECT_TIMEOUT", 1)
    code, err = main_err(["study", "fig7", "--out", tmp_path, "--dask-scheduler", "tcp://127.0.0.1:9"], capsys)
    line = one_line(err)
    assert code == 2 and "no Dask scheduler answers there within 1 s" in line and ": None" not in line


# ------------------------------------------------------------------------------------ 22. too quiet
def test_quiet_still_says_why_a_run_failed(monkeypatch, capsys, tmp_path):
    import hbm_core.frf.response as frf
    real = frf.frequency_response

    def stalled(*a, **kw):
        br = real(*a, **kw)
        br.success, br.message = False, "step size below ds_min = 1e-07 at p = 0.31 (corrector did not converge)"
        return br
    monkeypatch.setattr(frf, "frequency_response", stalled)
    code, err = main_err(["frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", tmp_path, "-q"], capsys)
    assert code == 1
    assert "did not complete: step size below ds_min" in one_line(err)


def test_zero_damping_prints_no_numpy_warnings(tmp_path):
    r = run("frf", "--set", "zeta=0", "--omega-min", "0.2", "--omega-max", "0.25", "--out", tmp_path, "-q")
    assert "Warning" not in r.stderr, r.stderr


def test_bad_out_is_refused_before_the_work(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "sub"):
        code, err = main_err(["frf", "--out", out], capsys)
        assert code == 2 and "--out" in one_line(err)
        assert "points" not in capsys.readouterr().out


# ------------------------------------------------------------------ 23. Ctrl-C during the FMU runs
def test_ctrl_c_during_the_fmu_runs_is_an_interruption(tmp_path):
    """Issue 24 item 1: the Ctrl-C is sent once the FMU steps (its progress line on the terminal counts
    mesh periods), not at a fixed delay after the '3/4' line: that line sits in the pipe's buffer until
    the end when stdout is not a terminal and PYTHONUNBUFFERED is unset (env -i), and a cold numba
    cache moves the FMU runs by tens of seconds."""
    with Child(EXE + ["run", "--out", tmp_path, "--periods", "4000"], stderr_pty=True, sigint_default=True) as p:
        p.wait_for(lambda err: "of 4000 mesh periods" in err, key="err", timeout=900, what="the FMU's progress")
        p.send_signal(signal.SIGINT)
        rc, out, err = p.finish(timeout=300)
    assert rc == 130, err
    assert "3/4 FMU runs" in out and "4/4" not in out, out
    assert err.strip().splitlines()[-1] == "hbm-core: interrupted"
    assert "Traceback" not in err
    assert [f for f in os.listdir(tmp_path) if f.endswith(".tmp")] == []


def test_hbm_start_refuses_to_pick_from_an_incomplete_branch(monkeypatch):
    """stable-max over a list that may lack the largest stable orbit would start on the wrong one."""
    from hbm_core.frf import initial
    real = initial.frequency_response

    def cut(*a, **kw):
        br = real(*a, **kw)
        br.success, br.message = False, "not covered: the branch beyond omega = 0.7 (a test)"
        return br
    monkeypatch.setattr(initial, "frequency_response", cut)
    with pytest.raises(initial.NoSolution, match="may be incomplete .not covered: the branch beyond omega = 0.7"):
        initial.start_state(hc.baseline(), 0.6)


def test_fmu_that_cannot_be_built_here_is_one_line(monkeypatch, capsys, tmp_path):
    import fmu_src.build as fb

    def no_cc(*a, **kw):
        raise fb.BuildError("no C compiler found (cc or gcc; or set CC)\nmore detail")
    monkeypatch.setattr(fb, "build", no_cc)
    code, err = main_err(["build-fmu", "--out", tmp_path], capsys)
    assert code == 2
    assert one_line(err) == "hbm-core: error: the FMU cannot be built here: no C compiler found (cc or gcc; or set CC)"


def test_building_the_fmu_leaves_sys_path_as_it_was(tmp_path):
    """pythonfmu 0.7 put fmu_src/ on sys.path once per build (hbm-core run in a long process, the tests)."""
    from fmu_src.build import build
    before = list(sys.path)
    build(tmp_path, validate=False, quiet=True)
    assert sys.path == before


@pytest.mark.parametrize("lo,hi,points", [(0.5, 0.7, 1), (0.5, 0.5, 3)])
def test_sweep_refuses_a_degenerate_grid(tmp_path, lo, hi, points, capsys):
    """--points 1 over a range swept only omega-min (omega-max ignored); a zero range repeated one frequency."""
    code, err = main_err(["sweep", "--omega-min", lo, "--omega-max", hi, "--points", points,
                          "--out", tmp_path / "o"], capsys)
    assert code == 2 and "--points" in one_line(err) and "must be >= 2 for a range" in one_line(err)


def test_sweep_files_hold_the_nominal_frequencies(tmp_path):
    """np.linspace(0.5, 0.7, 5) holds 0.6499999999999999: the files carry 0.65, the value a user filters on."""
    r = run("sweep", "--omega-min", "0.5", "--omega-max", "0.7", "--points", "5", "--max-periods", "50",
            "--out", tmp_path, "-q")
    assert r.returncode == 0, r.stderr
    col = [ln.split(",")[0] for ln in (tmp_path / "sweep.csv").read_text().splitlines()[1:]]
    assert sorted(set(col)) == ["0.5", "0.55", "0.6", "0.65", "0.7"]


def test_two_commands_never_write_into_one_folder_at_once(tmp_path):
    """Two runs into the same --out at once both exited 0 with a mix of their files (the summary of one,
    the branch of the other). The second is refused at once with exit 2, naming the first; once the first
    has ended (also when it was killed), the folder is free again."""
    out = tmp_path / "o"
    with Child([sys.executable, "-m", "hbm_core.cli", "sweep", "--omega-min", "0.5", "--omega-max", "0.7",
                "--points", "30", "--max-periods", "4000", "--out", out, "-q"]) as first:
        deadline = time.monotonic() + 300
        while not ((out / ".hbm-core.lock").exists() and (out / ".hbm-core.lock").read_text()):
            assert time.monotonic() < deadline and first.proc.poll() is None, first.err
            time.sleep(0.05)
        r = run("frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", out, "-q")
        assert r.returncode == 2
        assert f"is in use by another hbm-core command (pid {first.pid})" in one_line(r.stderr)
        assert not (out / "branch.json").exists()
    # (leaving the block killed the first with SIGKILL)
    r = run("frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", out, "-q")   # the killed one's lock is gone
    assert r.returncode == 0, r.stderr


def test_a_physical_table_in_a_cli_config_says_it_is_the_fmus(tmp_path, capsys):
    """A [physical] table is right in the FMU's config_file; in --config it was 'unknown parameter'."""
    f = tmp_path / "p.toml"
    f.write_text("[physical]\nI_p = 0.03\n")
    code, err = main_err(["frf", "--config", f, "--out", tmp_path / "o"], capsys)
    assert code == 2 and "is the FMU's table (its config_file reads [physical]" in one_line(err)
