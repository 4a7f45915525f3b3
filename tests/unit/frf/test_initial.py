"""The HBM start of a simulation (hbm_core/frf/initial.py) at the ends of its frequency range."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("omega", [0.001, 0.0015])
def test_hbm_start_at_the_lowest_valid_frequencies_is_the_quasi_static_orbit(omega):
    """The window is widened to 0.5 omega, but never below checks.OMEGA_MIN (it asked for 0.0005, a
    value the user never gave). Far below resonance the orbit is quasi-static: x(0) is the static
    balance at the start phase (Eq. 31a without inertia and damping)."""
    import hbm_core as hc
    from hbm_core.frf import initial
    p = hc.baseline()
    s = initial.start_state(p, omega)
    assert s.point.stable
    assert abs(s.x - hc.Model(p).static_deflection(0.0)) < 1e-4
