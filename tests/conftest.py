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
