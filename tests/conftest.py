"""Shared fixtures: the baseline branch is computed once per test session."""

import numpy as np
import pytest

import hbm_core as hc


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
