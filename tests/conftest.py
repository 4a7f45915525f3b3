"""Shared fixtures: the baseline branch is computed once per test session; the suite leaves the checkout as it
found it (checked at the end of the session)."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

import hbm_core as hc

ROOT = Path(__file__).resolve().parents[1]


def _checkout_status():
    """``git status --porcelain`` of the checkout (untracked files included, ignored ones not), or None
    outside a git checkout."""
    try:
        r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return set(r.stdout.splitlines()) if r.returncode == 0 else None


@pytest.fixture(scope="session", autouse=True)
def checkout_left_as_found():
    """Tests write only into temporary folders: a file the suite created or changed in the checkout (an
    output folder of a relative --out, a lock file) fails the session's teardown, naming it."""
    before = _checkout_status()
    yield
    after = _checkout_status()
    if before is not None and after is not None:
        changed = sorted(after - before)
        assert not changed, f"the test suite changed the checkout {ROOT}: {changed}"


@pytest.fixture(scope="session", autouse=True)
def build_cache(tmp_path_factory):
    """The FMU builds of the session (and of the processes it starts) share one kernel cache in a temporary
    folder (fmu_src/kernelcache.py): the first build compiles the kernels, the others reuse them; the
    user's own ~/.cache is not touched."""
    import os
    old = os.environ.get("HBM_CORE_BUILD_CACHE")
    path = tmp_path_factory.mktemp("build_cache")
    os.environ["HBM_CORE_BUILD_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("HBM_CORE_BUILD_CACHE", None)
    else:
        os.environ["HBM_CORE_BUILD_CACHE"] = old


@pytest.fixture(scope="session")
def baseline_params():
    return hc.baseline()


@pytest.fixture(scope="session")
def baseline_branch(baseline_params):
    br = hc.frequency_response(baseline_params, 0.2, 2.5)
    assert br.success, br.message
    return br


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    from fmu_src.build import build
    path, problems = build(tmp_path_factory.mktemp("dist"), validate=True, quiet=True)
    assert problems == []
    return str(path)


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    from fmpy import extract
    return extract(fmu_path)


def pytest_configure(config):
    # a terminated pytest (CI's time limit, a closed terminal) takes the children's groups with it
    import signal
    import procs
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) == signal.SIG_DFL:
            signal.signal(sig, procs.kill_all_groups)


@pytest.fixture(scope="session", autouse=True)
def no_process_left_behind():
    """Issue 24, item 1: at the end of the session no child of pytest and no process that a test started
    (tests/procs.py) is still alive; any that is, is named and killed, and the session fails."""
    yield
    import os
    import signal
    import time
    import procs
    left = procs.leftovers()
    deadline = time.monotonic() + 10.0   # a child that was just killed may not have been reaped yet
    while left and time.monotonic() < deadline:
        time.sleep(0.2)
        left = procs.leftovers()
    for pid, _, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    assert not left, "processes left behind by the suite (now killed):\n" + "\n".join(
        f"  pid {pid} (parent {ppid}): {cmd[:200]}" for pid, ppid, cmd in left)
