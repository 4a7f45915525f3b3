"""What an interrupted or failed command leaves in its output folder. A folder the command created and
that holds only its lock file goes again (Ctrl-C, SIGTERM or a failed write before any output);
build-fmu writes the FMU through a temporary file of its own process that no interruption leaves
behind; and two build-fmu into one folder at once: the second is refused, naming the first."""

import os
import sys
import time
import zipfile

import pytest

import procs
from hbm_core.cli import main
from hbm_core.cli.signals import Terminated


@pytest.mark.parametrize("exc, code", [(KeyboardInterrupt, 130), (Terminated, 143)])
def test_an_interrupted_frf_leaves_no_folder_holding_only_its_lock(tmp_path, monkeypatch, exc, code):
    from hbm_core.frf import response

    def interrupted(*a, **k):
        raise exc()
    monkeypatch.setattr(response, "frequency_response", interrupted)
    out = tmp_path / "new" / "frf"
    assert main(["frf", "--out", str(out), "-q"]) == code
    assert not (tmp_path / "new").exists()


def test_an_interrupted_command_keeps_a_folder_that_holds_other_files(tmp_path, monkeypatch):
    from hbm_core.frf import response

    def interrupted(*a, **k):
        raise KeyboardInterrupt()
    monkeypatch.setattr(response, "frequency_response", interrupted)
    out = tmp_path / "frf"
    out.mkdir()
    (out / "mine.txt").write_text("kept")
    assert main(["frf", "--out", str(out), "-q"]) == 130
    assert (out / "mine.txt").read_text() == "kept"


@pytest.mark.slow   # two FMU builds
@pytest.mark.parametrize("exc, code", [(KeyboardInterrupt, 130), (Terminated, 143)])
def test_build_fmu_interrupted_while_it_writes_leaves_no_partial_file(tmp_path, monkeypatch, exc, code):
    real = zipfile.ZipFile.writestr
    out = tmp_path / "dist"
    calls = []

    def writestr(self, *a, **k):
        f = self.filename   # the FMU's zip is written through an open file: its descriptor
        if (os.readlink(f"/proc/self/fd/{f}") if isinstance(f, int) else str(f)).startswith(str(out)):
            calls.append(1)
            if len(calls) == 20:   # some entries written, then the signal
                raise exc()
        return real(self, *a, **k)
    monkeypatch.setattr(zipfile.ZipFile, "writestr", writestr)
    assert main(["build-fmu", "--out", str(out), "-q"]) == code
    assert len(calls) == 20
    assert not out.exists() or os.listdir(out) == [], os.listdir(out)


@pytest.mark.slow
def test_a_second_build_fmu_into_the_same_folder_is_refused_naming_the_first(tmp_path):
    out = tmp_path / "dist"
    exe = os.path.join(os.path.dirname(sys.executable), "hbm-core")
    with procs.Child([exe, "build-fmu", "--out", str(out), "-q"]) as first:
        lock = out / ".hbm-core.lock"
        deadline = time.monotonic() + 120
        while not (lock.exists() and lock.read_text().strip()) and time.monotonic() < deadline:
            time.sleep(0.05)
        pid = lock.read_text().strip()
        second = procs.run([exe, "build-fmu", "--out", str(out), "-q"], timeout=300)
        rc, _, err = first.finish(900)
    assert second.returncode == 2, second.stderr
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and "is in use by another hbm-core command" in lines[0] and f"(pid {pid})" in lines[0], lines
    assert rc == 0, err
    assert sorted(os.listdir(out)) == [".hbm-core.lock", "HypoidGearPair.fmu"]
