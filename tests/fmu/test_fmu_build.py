"""Building the FMU: on a full disk it names the FMU and leaves no part file (the command and build_fmu.py); where
it cannot be built the command says so in one line; a build leaves the caller's sys.path as it was."""

from __future__ import annotations

import errno
import os
import sys

import pytest

from procs import main_err, one_line


def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("how", ["cli", "script"])
def test_building_the_fmu_on_a_full_disk_names_it_and_leaves_no_part_file(tmp_path, monkeypatch, capsys, how):
    import zipfile
    real = zipfile.ZipFile.writestr

    def writestr(self, *a, **k):  # the destination folder is full (the build's temporary folder is not)
        f = self.filename   # the FMU is written through an open file (hbm_core.common.atomic): its descriptor
        if (os.readlink(f"/proc/self/fd/{f}") if isinstance(f, int) else str(f)).startswith(str(out)):
            real(self, *a, **k)  # something is written, then the disk is full
            _enospc()
        return real(self, *a, **k)
    out = tmp_path / "dist"
    monkeypatch.setattr(zipfile.ZipFile, "writestr", writestr)
    if how == "cli":
        from hbm_core.cli import main
        assert main(["build-fmu", "--out", str(out), "-q"]) == 2
    else:
        from fmu_src.build import main
        assert main(["--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "HypoidGearPair.fmu: No space left on device" in err, err
    assert not [p.name for p in out.iterdir()] if out.exists() else True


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
