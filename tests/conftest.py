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
