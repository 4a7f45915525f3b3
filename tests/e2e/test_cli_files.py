"""The CLI's output folder as a whole: file modes under the umask, and one command at a time per folder."""

from __future__ import annotations

import os
import stat
import sys
import time

import procs
from procs import Child, one_line, run_cli as run


def test_cli_outputs_are_0644_under_umask_022(tmp_path):
    out = tmp_path / "o"
    r = procs.run(["bash", "-c", f"umask 022 && {sys.executable} -m hbm_core.cli frf --omega-min 0.3 "
                                 f"--omega-max 0.35 --out {out} -q"], timeout=600)
    assert r.returncode == 0, r.stderr
    assert {f: oct(stat.S_IMODE((out / f).stat().st_mode)) for f in os.listdir(out)} == \
           {"branch.json": "0o644", "branch.csv": "0o644", "branch.csv.provenance.json": "0o644",
            ".hbm-core.lock": "0o644"}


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
