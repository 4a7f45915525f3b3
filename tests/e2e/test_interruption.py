"""Ctrl-C and termination of whole commands: the exit code 130, one line, no process or partial file left,
and what the next run makes of what was left."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time

import pytest

from hbm_core.cli.outdir import LOCK_NAME

import procs
from procs import Child, HBM_CORE as EXE, one_line


def _read_until(stream, pred, timeout):
    """Read a child's pipe until pred(text so far) or timeout; never blocks past the deadline."""
    buf = ""
    deadline = time.monotonic() + timeout
    fd = stream.fileno()
    while time.monotonic() < deadline and not pred(buf):
        if select.select([fd], [], [], 0.5)[0]:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            buf += chunk.decode(errors="replace")
    return buf


def _group_members(pgid) -> list:
    """The pids of a process group (from /proc: no pgrep needed)."""
    pids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                pids.append(int(d))
    return pids


def _group_alive(pgid) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_to_the_process_group_of_a_study_with_two_workers_exits_130_promptly(tmp_path):
    """A terminal sends SIGINT to the whole process group: the main process and its workers."""
    out = tmp_path / "st"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    pr = subprocess.Popen([sys.executable, "-m", "hbm_core.cli", "study", "fig5", "--workers", "2",
                           "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          start_new_session=True, env=env,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    pgid = pr.pid
    try:
        # wait for the workers to be computing: two of them in the group besides the main process
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(_group_members(pgid)) < 3 and pr.poll() is None:
            time.sleep(0.2)
        assert len(_group_members(pgid)) >= 3, _read_until(pr.stderr, lambda t: False, 2)
        time.sleep(2.0)
        err = ""
        os.killpg(pgid, signal.SIGINT)
        try:
            pr.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail("study --workers 2 still runs 60 s after Ctrl-C")
        err += _read_until(pr.stderr, lambda t: False, 5)
        assert pr.returncode == 130, (pr.returncode, err[-2000:])
        assert "interrupted" in err and "Traceback" not in err, err[-2000:]
        deadline = time.monotonic() + 15  # no worker left behind
        while _group_alive(pgid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group_alive(pgid)
        for f in (out / "curves").glob("*.json"):  # finished curves are complete
            json.loads(f.read_text())
        assert not list(out.rglob("*.tmp"))
    finally:
        if _group_alive(pgid):
            os.killpg(pgid, signal.SIGKILL)
        pr.wait(timeout=10)
        pr.stdout.close()
        pr.stderr.close()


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
    # nothing written yet: the folder the command made, holding only its lock, goes with it
    assert not out.exists() or [f for f in os.listdir(out) if f.endswith(".tmp")] == []


def test_ctrl_c_during_the_fmu_runs_is_an_interruption(tmp_path):
    """The Ctrl-C is sent once the FMU steps (its progress line on the terminal counts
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


def _wait_for(pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def _no_temp_files(folder):
    bad = []
    for root, _, files in os.walk(folder):
        bad += [f for f in files if f.endswith(".tmp")]
    return bad


def test_interrupted_study_leaves_no_partial_file_and_resumes(tmp_path):
    out = tmp_path / "st"
    cmd = [sys.executable, "-m", "hbm_core.cli", "study", "fig5", "--out", str(out), "-q"]
    cdir = out / "curves"
    with Child(cmd, sigint_default=True) as pr:
        assert _wait_for(lambda: cdir.exists() and len(list(cdir.glob("*.json"))) >= 2 or pr.proc.poll() is not None,
                         900), "no two curves within 900 s"
        pr.send_signal(signal.SIGINT)
        rc, _, err = pr.finish(timeout=120)
    assert rc == 130 and "interrupted" in err, (rc, err)
    assert _no_temp_files(out) == []
    done = {f.name: f.stat().st_mtime_ns for f in cdir.glob("*.json")}
    assert 2 <= len(done) < 5
    for f in cdir.glob("*.json"):
        json.loads(f.read_text())  # every file is complete
    assert not (out / "fig5.json").exists()
    r = procs.run(cmd, timeout=600)
    assert r.returncode == 0, r.stderr
    for name, mtime in done.items():  # the finished curves were reused, not recomputed
        assert (cdir / name).stat().st_mtime_ns == mtime
    doc = json.loads((out / "fig5.json").read_text())
    assert len(doc["curves"]) == 5 and not doc["failed"]


def test_interrupted_frf_leaves_no_partial_file(tmp_path):
    """Ctrl-C during the continuation (stderr is a terminal, so the progress line tells when it runs)."""
    out = tmp_path / "o"
    with Child([sys.executable, "-m", "hbm_core.cli", "frf", "--out", out, "--dp-max", "0.002"],
               stderr_pty=True, sigint_default=True) as pr:
        pr.wait_for(lambda err: "points" in err, key="err", timeout=900, what="the continuation's progress")
        pr.send_signal(signal.SIGINT)
        rc, _, err = pr.finish(timeout=120)
    assert rc == 130, err
    assert "interrupted" in err and "Traceback" not in err
    if out.exists():
        assert _no_temp_files(out) == []
        for f in out.glob("*.json"):
            json.loads(f.read_text())
