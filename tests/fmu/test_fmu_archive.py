"""The FMU and the SSP as archives that travel: every zip entry a regular file with mode 0644, so that an
FMU unzipped by one user into a shared model folder runs for another; and a run that writes nothing
into the FMU's resources/ (no bytecode: the folder may be shared or read-only)."""

import os
import shutil
import stat
import subprocess
import tempfile
import zipfile

import pytest
from fmpy import read_model_description

from fmu_helpers import run_c, vr_of


def _modes(path):
    with zipfile.ZipFile(path) as z:
        return {i.filename: i.external_attr >> 16 for i in z.infolist()}


def test_every_entry_of_the_fmu_and_the_ssp_is_a_regular_file_with_mode_0644(fmu_path, tmp_path):
    from fmu_src.ssp import write_hbm_ssp
    ssp = write_hbm_ssp(fmu_path, tmp_path / "HypoidGearPair.ssp")
    for path in (fmu_path, ssp):
        modes = _modes(path)
        bad = {n: oct(m) for n, m in modes.items()
               if not (stat.S_ISREG(m) and stat.S_IMODE(m) == 0o644) and not n.endswith("/")}
        assert not bad, f"{path}: {len(bad)} of {len(modes)} entries are not 0644 regular files: {list(bad.items())[:5]}"
        assert all(m == 0o040755 for n, m in modes.items() if n.endswith("/"))


def _tree(d):
    return sorted(os.path.relpath(os.path.join(r, f), d) for r, _, fs in os.walk(d) for f in fs)


def test_a_run_writes_nothing_into_the_resources_folder(master, unzipdir, tmp_path):
    """The runtime and the slave script are imported from resources/ without writing their bytecode there
    (the packages' bytecode lives in their per-user copy)."""
    d = shutil.copytree(unzipdir, tmp_path / "fmu")
    before = _tree(d)
    vr = vr_of(read_model_description(d))
    rc, out, log, err = run_c(master, d, ["inst", "g", "setup", 0, "enter", "exit", "run", 3, 0.05, vr["x"], "free"],
                              env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path / "home"),
                                   "HBM_CORE_FMU_CACHE": str(tmp_path / "cache")})
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert _tree(d) == before, sorted(set(_tree(d)) - set(before))


@pytest.mark.slow
def test_an_fmu_unzipped_by_root_runs_as_another_user(master, fmu_path, tmp_path):
    """root unzips the FMU with `unzip` (which keeps the entries' modes) into a folder every user can read;
    user nobody runs it in a C host, with a venv of the system's CPython (numpy and scipy, no numba)."""
    if os.geteuid() != 0 or shutil.which("runuser") is None or shutil.which("unzip") is None:
        pytest.skip("needs root, runuser and unzip")
    system = shutil.which("python3", path="/usr/bin")
    if system is None:
        pytest.skip("no /usr/bin/python3")
    shared = tempfile.mkdtemp(prefix="hbm-core-archive-", dir="/tmp")
    try:
        os.chmod(shared, 0o755)
        venv = os.path.join(shared, "venv")
        subprocess.run([system, "-m", "venv", venv], check=True, capture_output=True, timeout=300)
        r = subprocess.run([os.path.join(venv, "bin", "pip"), "install", "-q", "numpy", "scipy"], capture_output=True,
                           text=True, timeout=900)
        if r.returncode != 0:
            pytest.skip(f"pip cannot install numpy and scipy for {system} here: {r.stderr[-300:]}")
        fmu = os.path.join(shared, "fmu")
        r = subprocess.run(["unzip", "-q", fmu_path, "-d", fmu], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        exe = shutil.copy(master, os.path.join(shared, "master"))
        os.chmod(exe, 0o755)
        md = read_model_description(fmu)
        vr = vr_of(md)
        cmds = ["inst", "g", "setup", 0, "enter", "exit", "run", 3, 0.05, vr["x"], "free"]
        r = subprocess.run(["runuser", "-u", "nobody", "--", "env", "-i", "PATH=/usr/bin:/bin", "HOME=/nonexistent",
                            "HBM_CORE_NO_JIT=1", f"HBM_CORE_PYTHON={venv}/bin/python", exe, fmu,
                            md.coSimulation.modelIdentifier, md.guid, *map(str, cmds)],
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0 and "run ok" in r.stdout.splitlines(), r.stderr[-3000:]
    finally:
        shutil.rmtree(shared, ignore_errors=True)
