"""Building the FMU on a full disk names the FMU and leaves no part file (the command and build_fmu.py)."""

from __future__ import annotations

import errno

import pytest


def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("how", ["cli", "script"])
def test_building_the_fmu_on_a_full_disk_names_it_and_leaves_no_part_file(tmp_path, monkeypatch, capsys, how):
    import zipfile
    real = zipfile.ZipFile.writestr

    def writestr(self, *a, **k):  # the destination folder is full (the build's temporary folder is not)
        if str(self.filename).endswith(".part"):
            real(self, *a, **k)  # something is written, then the disk is full
            _enospc()
        return real(self, *a, **k)
    monkeypatch.setattr(zipfile.ZipFile, "writestr", writestr)
    out = tmp_path / "dist"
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
