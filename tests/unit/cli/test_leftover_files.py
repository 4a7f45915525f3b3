"""What killed writers leave behind (temporary files, partial curves) is removed or ignored by the next run."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from procs import main_err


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


@pytest.mark.slow
def test_killed_study_leaves_nothing_the_next_run_keeps(tmp_path, capsys):
    out = tmp_path / "st"
    (out / "curves").mkdir(parents=True)
    stale = out / "curves" / f".r_k=1.json.{_dead_pid()}.0badc0de.tmp"
    stale.write_text("{partial")
    code, _ = main_err(["study", "fig7", "--out", out, "-q"], capsys)
    assert code == 0 and not stale.exists()
