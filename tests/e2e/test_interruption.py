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
