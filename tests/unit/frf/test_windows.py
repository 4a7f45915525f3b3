"""Frequency-response windows: any window [omega_min, omega_max] gives every
period-one solution the full curve 0.2-2.5 has inside it, whatever the start, and ``success`` is True only
when the whole window was covered."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

import hbm_core as hc
from hbm_core.analysis.continuation import ContinuationSettings
from hbm_core.frf.response import problem_for, solutions_at
from hbm_core.frf.initial import periodic_solutions
from hbm_core.timedomain.sweeps import steady_state
from hbm_core.timedomain.integrator import Integrator

# sets whose windows once missed solutions (random parameter sets within x[0.5, 2] of Table 1)
P_START = hc.baseline().replace(   # every window started inside the impact range: Newton failed at the start
    Tp=0.0510419, zeta=0.0319291, sigma=0.779491, r_k=0.467369, r_da=1, r_p=1, r_g=1, k_d=(-0.0372538, 0.0270435),
    k_c=(-0.0306207, 0.0222283), lambda_pd=(0.00517099, 0), lambda_pc=(0.00517099, 0), lambda_gd=(0.00593867, 0),
    lambda_gc=(0.00593867, 0), e=(0, -0.544764))
P_FOLD1 = hc.baseline().replace(   # [0.55, 1.0] gave 7 points, omega 0.55-0.56, with success
    Tp=0.0676508, zeta=0.0301022, sigma=0.586509, r_k=0.661781, r_da=0.836997, r_p=1, r_g=1,
    k_d=(-0.0372253, 0.0270228), k_c=(-0.0593226, 0.0430638), lambda_pd=(0.00902859, 0), lambda_pc=(0.00902859, 0),
    lambda_gd=(0.019526, 0), lambda_gc=(0.019526, 0), e=(0, -0.3229))
P_FOLD2 = hc.baseline().replace(   # [0.8, 2.0] gave 38 points, omega 0.80-0.923, with success
    Tp=0.147508, zeta=0.0300506, sigma=0.635657, r_k=1.82061, r_da=1, r_p=1, r_g=1, k_d=(-0.0554194, 0.0402304),
    k_c=(-0.0437485, 0.0317582), lambda_pd=(0.0151077, 0), lambda_pc=(0.0151077, 0), lambda_gd=(0.0157601, 0),
    lambda_gc=(0.0157601, 0), e=(0, -0.374289))


def turning_omegas(br):
    """omega of the branch's turning points (folds), from the points' omega sequence."""
    w = br.omega
    dw = np.diff(w)
    i = np.nonzero(dw[1:] * dw[:-1] < 0)[0] + 1
    return w[i]


def assert_same_solutions(window, full, omegas, rtol=1e-6):
    """At each omega the window has the full curve's solutions: same count, same RMS (and mean) to rtol."""
    for w in omegas:
        a = sorted(solutions_at(window, w), key=lambda s: s.rms)
        b = sorted(solutions_at(full, w), key=lambda s: s.rms)
        assert len(a) == len(b), (w, [s.rms for s in a], [s.rms for s in b])
        for sa, sb in zip(a, b):
            assert sa.rms == pytest.approx(sb.rms, rel=rtol, abs=rtol), w
            assert sa.mean == pytest.approx(sb.mean, rel=rtol, abs=rtol), w
            if np.all(np.isfinite(sa.multipliers)) and np.all(np.isfinite(sb.multipliers)):
                assert sa.stable == sb.stable, w


def interior(a, b, n=20):
    return np.linspace(a, b, n + 2)[1:-1]


# --------------------------------------------------------------------- a window that starts past a fold (baseline)
@pytest.mark.parametrize("a,b", [(0.55, 1.0), (0.45, 0.7), (0.5, 0.7)])
def test_baseline_windows_agree_with_the_full_curve(baseline_branch, a, b):
    br = hc.frequency_response(hc.baseline(), a, b)
    assert br.success, br.message
    assert a <= br.omega.min() and br.omega.max() <= b
    assert br.omega.min() == a and br.omega.max() == b     # both ends reached, placed exactly
    assert_same_solutions(br, baseline_branch, interior(a, b))
    # the landmarks inside the window are the full curve's
    inside = sorted((e.type, round(e.omega, 6)) for e in baseline_branch.events if a < e.omega < b)
    assert sorted((e.type, round(e.omega, 6)) for e in br.events) == inside


def test_window_that_folds_back_out_of_its_start_has_the_three_solutions(baseline_branch):
    """frf 0.55-1.0 reported success with 8 points over 0.55-0.567 and solutions_at(0.8) = []."""
    br = hc.frequency_response(hc.baseline(), 0.55, 1.0)
    sols = solutions_at(br, 0.8)
    assert len(sols) == 3
    assert len(br.stats["segments"]) == 2               # the branch leaves the window at 0.55 and comes back


def test_cli_window_writes_every_solution(tmp_path, baseline_branch):
    """frf --omega-min 0.55 --omega-max 1.0 exited 0 with 8 points over 0.55-0.567."""
    from hbm_core.results.branch import Branch
    from hbm_core.cli import main
    assert main(["frf", "--omega-min", "0.55", "--omega-max", "1.0", "--out", str(tmp_path), "-q"]) == 0
    br = Branch.from_json(tmp_path / "branch.json")
    assert br.success, br.message
    seg = br.stats["segments"]            # it leaves the window at 0.55 and comes back
    assert len(seg) == 2 and seg[0][0] == 0 and seg[1][0] == seg[0][1] + 1 and seg[1][1] == len(br.points) - 1
    assert_same_solutions(br, baseline_branch, [0.6, 0.8, 0.95])


# --------------------------------------------------------------- sets whose windows once missed solutions
@pytest.fixture(scope="module")
def full_curves():
    cache = {}

    def get(p):
        key = repr(p)
        if key not in cache:
            cache[key] = hc.frequency_response(p, 0.2, 2.5, stability=False)
            assert cache[key].success, cache[key].message
        return cache[key]
    return get


@pytest.mark.parametrize("a,b", [(0.4, 0.7), (0.55, 1.0), (0.8, 2.0)])
def test_windows_starting_inside_the_impact_range(full_curves, a, b):
    br = hc.frequency_response(P_START, a, b)
    assert br.success, br.message
    assert br.omega.min() == a and br.omega.max() == b
    assert_same_solutions(br, full_curves(P_START), interior(a, b, 10))


@pytest.mark.parametrize("p,a,b", [(P_FOLD1, 0.55, 1.0), (P_FOLD2, 0.8, 2.0)])
def test_windows_the_branch_folds_back_out_of(full_curves, p, a, b):
    br = hc.frequency_response(p, a, b)
    assert br.success, br.message
    assert br.omega.max() == b
    assert_same_solutions(br, full_curves(p), interior(a, b, 10))


# ------------------------------------------------------------------------------------------------ physics
def test_branch_that_leaves_a_window_in_contact_still_comes_back():
    """Baseline [0.3, 0.45]: the branch leaves at 0.45 with the mesh in contact (linear there), and yet it
    comes back at the fold at 0.4419 on the double-sided-impact orbit. At 0.445 three solutions coexist
    (linear, unstable single-sided, stable double-sided); the two stable ones are the periodic orbits
    time integration settles on from them."""
    br = hc.frequency_response(hc.baseline(), 0.3, 0.45)
    assert br.success, br.message
    first_exit = next(q for q in br.points if q.omega == 0.45)
    assert first_exit.min_x > 1.0                                  # left the window keeping contact
    sols = solutions_at(br, 0.445)
    assert len(sols) == 3
    sols.sort(key=lambda s: s.rms)
    assert [s.contact for s in sols] == ["none", "single", "double"]
    assert [s.stable for s in sols] == [True, False, True]
    prob = problem_for(br)
    stable = [sols[0], sols[2]]
    for s in stable:
        it = Integrator(prob.model, rtol=1e-11, atol=1e-13)
        y = prob.state(s.X, 0.445)
        it.reset(0.0, float(y[0]), float(y[1]), 0.0, 0.445)
        sp = steady_state(it, 0.445, tol=1e-10)
        assert sp.period == 1
        assert sp.rms == pytest.approx(s.rms, rel=1e-4)
        assert sp.min_x == pytest.approx(s.min_x, abs=2e-3)


# ------------------------------------------------------------------------------------- success and messages
def test_stalled_continuation_is_not_success_and_names_what_is_missing():
    br = hc.frequency_response(hc.baseline(), 0.55, 1.0, settings=ContinuationSettings(max_steps=120))
    assert not br.success
    assert br.message.startswith("not covered: the branch beyond omega = ")
    assert "max_steps = 120" in br.message
    w_end = float(br.message.split("omega = ")[1].split()[0])
    assert all(q.omega <= 1.0 for q in br.points) and 0.2 < w_end < 2.5


def test_a_trace_that_turns_back_is_never_success():
    """An asymmetric set whose contact-loss corner (r_p != 1: the torque term jumps) the uniform AFT steps
    across: the continuation turned round there and traced the branch back to 0.2, reporting success with
    every solution twice. Whatever the continuation does at that corner, success means no duplicates."""
    p = hc.baseline().replace(
        Tp=0.12198592176406409, zeta=0.025283698542770364, sigma=0.9070723554371469, r_k=0.7151261974731662,
        r_da=0.9170706973398444, r_p=0.8969504658500781, r_g=0.8244574325706925,
        k_d=(-0.03920386664412325, 0.028459103193511692), k_c=(-0.041909327926617675, 0.030423067680063202),
        lambda_pd=(0.011991618279488785, 0.0), lambda_pc=(0.011991618279488785, 0.0),
        lambda_gd=(0.0066265767633587, 0.0), lambda_gc=(0.0066265767633587, 0.0), e=(0.0, -0.9487514893631005))
    br = hc.frequency_response(p, 0.2, 2.5, aft="uniform", stability=False)
    if br.success:
        for w in interior(0.2, 2.5, 40):
            X = [s.X for s in solutions_at(br, w)]
            assert all(np.max(np.abs(X[i] - X[j])) > 1e-6 for i in range(len(X)) for j in range(i))
    else:
        assert br.message.startswith("not covered: the branch beyond omega = ")
    # and no solution is listed twice among the points either
    X = np.array([q.X for q in br.points])
    d = np.max(np.abs(X[:, None, :] - X[None, :, :]), axis=2) + np.eye(len(X))
    assert d.min() > 1e-8


@pytest.mark.slow
def test_down_gives_the_same_solutions_from_the_other_end(baseline_branch):
    up = hc.frequency_response(hc.baseline(), 0.45, 0.7)
    dn = hc.frequency_response(hc.baseline(), 0.45, 0.7, direction="down")
    assert dn.success and dn.solver["direction"] == "down"
    assert dn.omega[0] == 0.7 and dn.omega[-1] == up.omega[0]
    assert np.array_equal(dn.omega, up.omega[::-1])
    assert sorted((e.type, round(e.omega, 7)) for e in dn.events) == \
        sorted((e.type, round(e.omega, 7)) for e in up.events)
    assert [list(s) for s in dn.stats["segments"]] == \
        [[len(up.points) - 1 - j, len(up.points) - 1 - i] for i, j in reversed(up.stats["segments"])]
    assert_same_solutions(dn, baseline_branch, interior(0.45, 0.7, 5))


def test_narrow_window_is_resolved_and_complete(baseline_branch):
    br = hc.frequency_response(hc.baseline(), 0.6, 0.601)
    assert br.success, br.message
    assert len(br.stats["segments"]) == 3                    # three solutions across the whole window
    assert all(j - i >= 10 for i, j in br.stats["segments"])  # resolved inside, not two end points
    assert_same_solutions(br, baseline_branch, [0.6003, 0.6007])


@pytest.mark.parametrize("a,b,lo,hi", [(0.1, 0.3, 0.1, 2.5), (2.3, 3.0, 0.2, 3.0)])
def test_windows_beyond_the_reference_range(a, b, lo, hi):
    br = hc.frequency_response(hc.baseline(), a, b)
    assert br.success, br.message
    assert br.omega.min() == a and br.omega.max() == b
    full = hc.frequency_response(hc.baseline(), lo, hi, stability=False)
    assert_same_solutions(br, full, interior(a, b, 6))


@pytest.mark.parametrize("omega", [0.6, 0.8, 0.99])
def test_hbm_start_over_a_window_sees_every_solution(baseline_branch, omega):
    """The FMU's HBM start (hbm_omega_min = 0.55, hbm_omega_max = 1.0) rests on the same routine; at 0.99
    it found no solution (its branch started at 0.495, in the impact range, and folded back out)."""
    sols, br = periodic_solutions(hc.baseline(), omega, omega_range=(0.55, 1.0))
    assert br.success, br.message
    ref = sorted(s.rms for s in solutions_at(baseline_branch, omega))
    assert len(ref) == (3 if omega < 0.83 else 1)
    assert sorted(s.rms for s in sols) == pytest.approx(ref, rel=1e-9)


# --------------------------------------------------------------------------------------------- property
FACTOR = st.floats(np.log(0.5), np.log(2.0)).map(np.exp)
ASYM = st.one_of(st.just((1.0, 1.0, 1.0)), st.tuples(*[st.floats(np.log(0.8), np.log(1.25)).map(np.exp)] * 3))


def scaled(f, asym):
    """Table 1 with each value (and each series as a whole) scaled by its factor; r_da, r_p, r_g from asym."""
    b = hc.baseline()
    sc = lambda key, k: tuple(c * f[k] for c in getattr(b, key))  # noqa: E731
    return b.replace(Tp=b.Tp * f[0], zeta=b.zeta * f[1], sigma=b.sigma * f[2], r_k=b.r_k * f[3],
                     k_d=sc("k_d", 4), k_c=sc("k_c", 5), lambda_pd=sc("lambda_pd", 6), lambda_pc=sc("lambda_pc", 6),
                     lambda_gd=sc("lambda_gd", 7), lambda_gc=sc("lambda_gc", 7), e=sc("e", 8),
                     r_da=asym[0], r_p=asym[1], r_g=asym[2])


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(FACTOR, min_size=9, max_size=9), ASYM, st.floats(0.2, 2.4), st.floats(0.05, 1.0))
@pytest.mark.slow
def test_any_window_on_any_parameter_set_has_the_full_curves_solutions(f, asym, a, width):
    p = scaled(f, asym)
    b = min(2.5, a + width)
    full = hc.frequency_response(p, 0.2, 2.5, stability=False)
    assume(full.success)             # a stalled full curve is no reference (its failure is reported, tested above)
    # the same R on both sides (the reference has no stability, so no state tolerance): the window's logic,
    # not the adaptive harmonics (those: the baseline's windows above, with the tolerance on both sides)
    br = hc.frequency_response(p, a, b, state_tol=None)
    assert br.success, br.message
    assert br.omega.min() == a and br.omega.max() == b
    folds = np.concatenate((turning_omegas(full), turning_omegas(br)))
    ws = [w for w in interior(a, b, 8) if folds.size == 0 or np.min(np.abs(folds - w)) > 1e-3]
    assert_same_solutions(br, full, ws)


def test_solutions_outside_the_window_are_refused_not_an_empty_list():
    """solutions_at(frequency_response(p, 0.5, 0.6), 0.9) gave [], which reads as 'no solution at 0.9'."""
    br = hc.frequency_response(hc.baseline(), 0.5, 0.6)
    with pytest.raises(hc.ParameterError, match=r"omega = 0.9 is invalid: is outside the branch's window \[0.5, 0.6\]"):
        solutions_at(br, 0.9)
    assert len(solutions_at(br, 0.6)) >= 1     # the window's ends belong to it


@pytest.mark.slow
def test_a_window_has_the_period_two_branches_born_outside_it():
    """frf over [0.8, 1.0] with period_doubling_depth = 1 had no sub-branch: the baseline's period-2 branch
    is born at the doubling at 0.657, outside the window, and crosses it. The window's sub-branches must
    give what the full range's give inside it, and the stable period-2 orbit at 0.95 is what time
    integration started on it settles to."""
    p = hc.baseline()
    win = hc.frequency_response(p, 0.8, 1.0, period_doubling_depth=1)
    full = hc.frequency_response(p, 0.2, 2.5, period_doubling_depth=1)
    assert win.subbranches and all(0.8 <= q.omega <= 1.0 for s in win.subbranches for q in s.points)

    def sols(br, w):
        return sorted((x.rms, x.stable) for s in br.subbranches for x in solutions_at(s, w))
    for w in np.linspace(0.805, 0.995, 9):
        a, b = sols(win, w), sols(full, w)
        assert len(a) == len(b) >= 1, (w, a, b)
        assert all(abs(x[0] - y[0]) < 1e-6 and x[1] == y[1] for x, y in zip(a, b)), (w, a, b)
    (s,) = [x for b in win.subbranches for x in solutions_at(b, 0.95) if x.stable]
    assert s.period == 2
    prob = problem_for(win.subbranches[0])
    it = Integrator(prob.model, rtol=1e-11, atol=1e-13)
    y = prob.state(s.X, 0.95)
    it.reset(0.0, float(y[0]), float(y[1]), 0.0, 0.95)
    sp = steady_state(it, 0.95, tol=1e-10)
    assert sp.period == 2 and sp.rms == pytest.approx(s.rms, rel=1e-4)
