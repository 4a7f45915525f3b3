"""Atomic writes (hbm_core/common/atomic.py): the umask's modes, and a full disk or a failed rename names
the destination, not the temporary."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from hbm_core.common import atomic

from procs import main_err, one_line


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


def test_disk_full_names_the_file_not_the_temporary(tmp_path, monkeypatch, capsys):
    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(atomic.os, "fsync", full)
    out = tmp_path / "o"
    code, err = main_err(["frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", out, "-q"], capsys)
    assert code == 2
    assert one_line(err) == f"hbm-core: error: {out / 'branch.json'}: No space left on device"
    # no temporary file left; the folder the command made goes too when nothing else was written there
    assert not out.exists() or [f for f in os.listdir(out) if f.endswith(".tmp")] == []


def test_failed_rename_names_the_destination(tmp_path, monkeypatch):
    def deny(a, b):
        raise PermissionError(errno.EACCES, "Permission denied", a, None, b)
    monkeypatch.setattr(atomic.os, "replace", deny)
    with pytest.raises(OSError) as e:
        atomic.write_text(tmp_path / "a.json", "{}")
    assert e.value.filename == str(tmp_path / "a.json") and ".tmp" not in str(e.value)
