"""Harmonic convergence: every landmark moves by < 1e-5 in omega from R to 2R at the default R."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.convergence import compare_landmarks
from hbm_core.hbm.problem import DEFAULT_R


@pytest.mark.slow
def test_landmarks_R_vs_2R(baseline_branch):
    fine = hc.frequency_response(hc.baseline(), 0.2, 2.5, harmonics=2 * DEFAULT_R)
    rep = compare_landmarks(baseline_branch, fine)
    assert rep.matched == len(baseline_branch.events) == len(fine.events) >= 8
    assert rep.max_domega < 1e-5, rep.rows
    # and the response there (the peak RMS is the RMS at the upper fold)
    for a, b in zip(baseline_branch.events, fine.events):
        assert abs(a.rms - b.rms) < 1e-5 * b.rms and abs(a.mean - b.mean) < 1e-5 * abs(b.mean)
