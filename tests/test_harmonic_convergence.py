"""Harmonic convergence: every landmark moves by < 1e-5 in omega from R to 2R at the default R."""

import numpy as np

import hbm_core as hc
from hbm_core.convergence import compare_landmarks
from hbm_core.hbm import DEFAULT_R


def test_landmarks_R_vs_2R(baseline_branch):
    fine = hc.frequency_response(hc.baseline(), 0.2, 2.5, harmonics=2 * DEFAULT_R)
    rep = compare_landmarks(baseline_branch, fine)
    assert rep.matched == len(baseline_branch.events) == len(fine.events) >= 8
    assert rep.max_domega < 1e-5, rep.rows
    # and the curve itself: peak RMS
    assert abs(np.max(baseline_branch.rms) - np.max(fine.rms)) < 1e-5 * np.max(fine.rms)
