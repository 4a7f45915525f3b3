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
