"""HBM vs direct time integration (Section 4.1): at stable period-one frequencies of the
baseline, up and down sweeps settle on an HBM solution; mean and RMS agree within 1e-4."""

import numpy as np
import pytest

from hbm_core.frf.response import solutions_at
from hbm_core.timedomain.sweeps import sweep


def _stable_ranges(branch):
    w = branch.omega
    st = branch.stable
    return [(min(w[i], w[i + 1]), max(w[i], w[i + 1])) for i in range(len(w) - 1) if st[i] and st[i + 1]]


@pytest.mark.parametrize("direction", ["up", "down"])
def test_sweep_matches_stable_hbm_solutions(baseline_params, baseline_branch, direction):
    # frequencies across 0.2-2.5 where the HBM has a stable period-one solution
    ranges = _stable_ranges(baseline_branch)
    cand = np.concatenate((np.linspace(0.2, 0.84, 24), np.linspace(1.85, 2.5, 8)))
    om = [w for w in cand if any(a <= w <= b for a, b in ranges)]
    assert len(om) >= 24
    pts = sweep(baseline_params, om, direction, max_periods=3000)
    matched = 0
    for sp in pts:
        if sp.period != 1:
            continue
        sols = [s for s in solutions_at(baseline_branch, sp.omega) if s.stable]
        assert sols, f"time integration is period-one at {sp.omega} but no stable HBM solution exists"
        best = min(sols, key=lambda s: abs(s.rms - sp.rms))
        assert abs(best.rms - sp.rms) < 1e-4 * best.rms, (sp.omega, best.rms, sp.rms)
        assert abs(best.mean - sp.mean) < 1e-4 * abs(best.mean), (sp.omega, best.mean, sp.mean)
        assert abs(best.min_x - sp.min_x) < 1e-4 and abs(best.max_x - sp.max_x) < 1e-4
        matched += 1
    assert matched >= 20


def test_both_coexisting_stable_solutions_are_reached(baseline_params, baseline_branch):
    """Inside the multi-valued range the up and down sweeps end on different stable solutions."""
    w = 0.6
    sols = [s for s in solutions_at(baseline_branch, w) if s.stable]
    assert len(sols) == 2
    up = sweep(baseline_params, [0.45, 0.5, 0.55, w], "up")[-1]
    down = sweep(baseline_params, [0.8, 0.7, 0.65, w], "down")[-1]
    assert up.period == down.period == 1
    got = sorted([up.rms, down.rms])
    ref = sorted(s.rms for s in sols)
    np.testing.assert_allclose(got, ref, rtol=1e-4)


def test_period_detection_is_not_fooled_by_a_rotating_transient(baseline_params, baseline_branch):
    """Just above the period doubling at 1.805 the period-one orbit is stable with multipliers near -0.8 +- 0.3i:
    a transient rotates by ~160 degrees per period and matches lag 2 before lag 1. It is period one."""
    from hbm_core.hbm.problem import HBMProblem
    from hbm_core.timedomain.sweeps import steady_state
    from hbm_core.timedomain.integrator import Integrator
    for w in (1.85, 1.9):
        (s,) = solutions_at(baseline_branch, w)
        assert s.stable and abs(np.angle(s.multipliers[0])) > 2.5
        prob = HBMProblem(baseline_params)
        it = Integrator(baseline_params, rtol=1e-10, atol=1e-12)
        it.reset(0.0, *map(float, prob.state(s.X, w)), 0.0, w)
        sp = steady_state(it, w, tol=1e-9, max_period=4)
        assert sp.period == 1
        assert sp.rms == pytest.approx(s.rms, rel=1e-6)


def test_a_real_period_three_is_reported_with_its_three_poincare_points(baseline_params):
    """In the period-doubling range the sweep settles on period-3 motion at 1.5 (Fig. 3's crosses)."""
    (sp,) = sweep(baseline_params, [1.5], "up")
    assert sp.period == 3 and len(sp.poincare) == 3 and np.ptp(sp.poincare) > 1.0
