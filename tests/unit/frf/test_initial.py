"""The HBM start of a simulation (hbm_core/frf/initial.py) at the ends of its frequency range."""

from __future__ import annotations

import pytest

import hbm_core as hc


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


def test_hbm_start_refuses_to_pick_from_an_incomplete_branch(monkeypatch):
    """stable-max over a list that may lack the largest stable orbit would start on the wrong one."""
    from hbm_core.frf import initial
    real = initial.frequency_response

    def cut(*a, **kw):
        br = real(*a, **kw)
        br.success, br.message = False, "not covered: the branch beyond omega = 0.7 (a test)"
        return br
    monkeypatch.setattr(initial, "frequency_response", cut)
    with pytest.raises(initial.NoSolution, match="may be incomplete .not covered: the branch beyond omega = 0.7"):
        initial.start_state(hc.baseline(), 0.6)
