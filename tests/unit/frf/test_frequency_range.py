"""The lowest frequency (checks.OMEGA_MIN = 1e-3): below it every entry point refuses with the bound; at it the
response is the quasi-static one, and cheap."""

from __future__ import annotations

import pytest

import hbm_core as hc
from hbm_core.common.errors import ParameterError


@pytest.mark.parametrize("call", [
    lambda: hc.frequency_response(hc.baseline(), 1e-9, 1e-8),
    lambda: hc.frequency_response(hc.baseline(), 1e-4, 0.5),
    lambda: __import__("hbm_core.timedomain.sweeps", fromlist=["sweep"]).sweep(hc.baseline(), [1e-6]),
    lambda: __import__("hbm_core.frf.initial", fromlist=["x"]).start_state(hc.baseline(), 1e-7),
], ids=["frf", "frf-window", "sweep", "hbm-start"])
def test_tiny_frequencies_are_refused_with_the_bound(call):
    with pytest.raises(ParameterError, match=r">= 0.001 \(below it the response is quasi-static"):
        call()


def test_the_lowest_allowed_frequency_is_cheap_and_right(baseline_params):
    """At omega = 1e-3 the response is quasi-static: x follows the static deflection minus e."""
    br = hc.frequency_response(baseline_params, 1e-3, 2e-3, harmonics=8)
    assert br.success and all(p.stable for p in br.points)
    stat_x = hc.Model(baseline_params).static_deflection()
    assert br.points[0].mean == pytest.approx(stat_x, abs=1e-3)
