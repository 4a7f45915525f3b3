"""The tests that a bare machine broke, run as on a bare machine.

Under ``env -i`` with a fresh HOME (the README's quick start on a new machine) two tests failed, and
one blocked pytest for good: a child process's stdout is block-buffered there (no PYTHONUNBUFFERED),
the FMU's per-user cache (~/.cache/hbm-core/fmu) is empty, so its first use compiles the kernels and
logs a warning first, and numba's cache is cold. On a developer's machine none of this holds, so the
tests passed there. Here they run in a child pytest whose environment holds only PATH, a fresh HOME
and a fresh numba cache folder: this catches a test that depends on a warm cache, on unbuffered
output or on a fixed delay, on every run of the suite, at the cost of one cold start (66 s of CPU,
measured: 3 min 38 s wall on 2 cores at a load of 10). The interpreter is the one running the suite: the failures came from the
environment and the caches, not from Debian's Python (3.11, as here).
"""

import os
import sys

import pytest

import procs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: the Ctrl-C tests that waited for a fixed first line or a fixed delay; [1] is the first use of the FMU
COLD = ["tests/fmu/test_fmu_binding.py::test_ctrl_c_in_an_fmpy_host_reaches_the_host_as_keyboard_interrupt[1]",
        "tests/e2e/test_interruption.py::test_ctrl_c_during_the_fmu_runs_is_an_interruption"]


@pytest.mark.slow
def test_the_ctrl_c_tests_pass_with_only_path_a_fresh_home_and_cold_caches(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(home),
           "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    r = procs.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", "--basetemp",
                   tmp_path / "basetemp", *COLD], cwd=ROOT, env=env, timeout=1800)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]
    assert f"{len(COLD)} passed" in r.stdout, r.stdout[-3000:]
    # the FMU really started cold in the fresh HOME: its cache folder was made there
    assert os.listdir(home / ".cache" / "hbm-core" / "fmu"), "the FMU did not use the fresh HOME's cache"
