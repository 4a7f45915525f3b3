"""A frequency-response window says what it covered: a window the continuation never reaches claims nothing."""

from __future__ import annotations

import pytest


@pytest.mark.slow   # ~40-80 s: the continuation runs to max_steps before it gives up
def test_a_window_the_continuation_never_reaches_claims_no_coverage():
    """frf 1e5..1e6: the continuation from the linear end at 0.2 stops (max_steps) near omega = 97,
    below the window: the message must not claim the window is covered "from 0.2 up to there"."""
    import hbm_core as hc
    br = hc.frequency_response(hc.baseline(), 1e5, 1e6, events=False, stability=False)
    assert not br.success and not br.points
    assert "covered along the branch" not in br.message
    assert "below omega 100000-1e+06" in br.message and "no part of the window is covered" in br.message
