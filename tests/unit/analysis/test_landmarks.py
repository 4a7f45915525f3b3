"""Landmark location (hbm_core/analysis/landmarks.py) on its own: the test functions and the regula falsi in
the chord parameter, on synthetic branches whose landmark is known in closed form, then the folds of the
baseline branch against what a fold is (omega extreme along the branch, a Floquet multiplier at +1)."""

from types import SimpleNamespace

import numpy as np
import pytest

from hbm_core.analysis import landmarks
from hbm_core.analysis.landmarks import locate, sign_changes
from hbm_core.hbm.problem import HBMProblem, newton
from hbm_core.results.branch import EVENT_TYPES


def _branch(omega, min_x=lambda tau: 0.5, monodromy=lambda tau: np.diag([0.5, 0.2]), domega=None):
    """evaluate(tau) of a synthetic branch u(tau) = (tau, omega(tau)); the tangent's omega component is
    d omega / d tau (its sign is all a fold test reads)."""
    def evaluate(tau):
        d = domega(tau) if domega else 0.0
        return SimpleNamespace(u=np.array([tau, omega(tau)]), tangent=np.array([1.0, d]) / np.hypot(1.0, d),
                               min_x=min_x(tau), stability=SimpleNamespace(monodromy=monodromy(tau)), tau=tau)
    return evaluate


def _locate(kind, evaluate):
    a, b = evaluate(0.0), evaluate(1.0)
    return locate(kind, evaluate, a, b, landmarks.test_value(kind, a), landmarks.test_value(kind, b))


def test_a_fold_is_located_where_d_omega_ds_changes_sign():
    # omega = 1 - (tau - 0.3)^2 turns at tau = 0.3: the tangent's omega component changes sign there
    ev = _branch(lambda t: 1.0 - (t - 0.3) ** 2, domega=lambda t: -2.0 * (t - 0.3))
    info, ok = _locate("fold", ev)
    assert ok
    assert info.tau == pytest.approx(0.3, abs=1e-9)
    assert info.u[-1] == pytest.approx(1.0, abs=1e-15)   # the omega extreme of the branch


def test_contact_loss_is_located_in_omega_where_min_x_reaches_1():
    # min x = 1.05 - 0.1 tau^2 reaches 1 at tau = 1/sqrt(2); omega = 0.4 + 0.2 tau there
    ev = _branch(lambda t: 0.4 + 0.2 * t, min_x=lambda t: 1.05 - 0.1 * t * t)
    info, ok = _locate("contact_loss", ev)
    assert ok
    assert info.u[-1] == pytest.approx(0.4 + 0.2 / np.sqrt(2.0), abs=1e-9)
    assert info.min_x == pytest.approx(1.0, abs=1e-8)


def test_double_sided_impact_is_located_where_min_x_reaches_minus_1():
    ev = _branch(lambda t: 2.0 - t, min_x=lambda t: -0.7 - 0.6 * t ** 3)   # -1 at tau = 0.5^(1/3)
    info, ok = _locate("double_sided_impact", ev)
    assert ok and info.u[-1] == pytest.approx(2.0 - 0.5 ** (1 / 3), abs=1e-9)


def test_period_doubling_is_located_where_a_multiplier_passes_minus_1():
    # multipliers -0.6 - 0.8 tau and 0.2: det(M + I) = (1 + mu1)(1 + mu2) vanishes at tau = 0.5
    ev = _branch(lambda t: 1.0 + t, monodromy=lambda t: np.array([[-0.6 - 0.8 * t, 0.3], [0.0, 0.2]]))
    info, ok = _locate("period_doubling", ev)
    assert ok and info.u[-1] == pytest.approx(1.5, abs=1e-9)
    assert np.min(np.abs(np.linalg.eigvals(info.stability.monodromy) + 1.0)) < 1e-8


def test_neimark_sacker_is_located_where_a_complex_pair_reaches_the_unit_circle():
    # a pair r e^(+-i 1.1) with r = 0.9 + 0.2 tau: |mu| = 1 at tau = 0.5; for a real pair the test is undefined
    def rot(t):
        r, a = 0.9 + 0.2 * t, 1.1
        return r * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    info, ok = _locate("neimark_sacker", _branch(lambda t: t, monodromy=rot))
    assert ok and info.u[-1] == pytest.approx(0.5, abs=1e-9)
    assert np.isnan(landmarks.test_value("neimark_sacker", _branch(lambda t: t)(0.0)))


def test_only_finite_sign_changes_are_landmarks():
    a = dict.fromkeys(EVENT_TYPES, 1.0)
    b = dict(a, fold=-1.0, contact_loss=0.5, neimark_sacker=np.nan, period_doubling=1.0)
    assert sign_changes(a, b) == ["fold"]
    assert sign_changes(dict(a, contact_loss=0.0), a) == ["contact_loss"]   # a point exactly on the level
    assert sign_changes(dict(a, neimark_sacker=np.nan), dict(a, neimark_sacker=-1.0)) == []


def test_a_failed_corrector_is_no_landmark():
    ev = _branch(lambda t: t, domega=lambda t: 0.5 - t)
    a, b = ev(0.0), ev(1.0)
    info, ok = locate("fold", lambda tau: None, a, b, landmarks.test_value("fold", a), landmarks.test_value("fold", b))
    assert not ok and (info is a or info is b)


def test_the_baseline_folds_are_omega_extremes_with_a_multiplier_at_plus_1(baseline_branch):
    """A fold of S(X, omega) = 0 is where the branch turns in omega, J_X = dS/dX is singular and (for the
    periodic orbit, from the shooting-polished time integration) a Floquet multiplier passes +1."""
    br = baseline_branch
    folds = [e for e in br.events if e.type == "fold"]
    assert len(folds) >= 2 and all(e.located for e in folds)
    w = br.omega
    for e in folds:
        i = e.index
        wa, wb = w[i], w[i + 1]
        before = w[i] - w[i - 1]      # the direction of travel before the fold
        if before > 0:
            assert e.omega >= max(wa, wb) - 1e-12, (e.omega, wa, wb)
        else:
            assert e.omega <= min(wa, wb) + 1e-12, (e.omega, wa, wb)
        assert (w[i + 2] - w[i + 1]) * before < 0     # and the opposite direction after it
        # a saddle-node: one real multiplier near +1 (it moves as sqrt(omega distance) near the fold, and the
        # HBM's fold is the truncated series', so 1.0000372-1.06 on this branch), the other well inside
        mu = np.sort_complex(np.asarray(e.multipliers))
        assert abs(mu[-1].imag) < 1e-12 and 0.99 < mu[-1].real < 1.1 and abs(mu[0]) < 0.6, mu
        # J_X at the fold against J_X at the point before it, both at the fold's R (adaptive harmonics locate a
        # landmark with the higher R of the two points around it; the point is solved again at that R if its
        # own is lower, so both are solutions of the same truncated problem)
        X = e.info.X
        prob = HBMProblem(br.params, R=(X.size - 1) // 2)
        JX = prob.residual(X, e.omega)[1]
        s = np.linalg.svd(JX, compute_uv=False)
        ra = newton(prob, br.points[i].X[:prob.n], wa, tol=1e-12)
        assert ra.success
        sa = np.linalg.svd(prob.residual(ra.X, wa)[1], compute_uv=False)
        assert s[-1] / s[0] < 1e-3 * sa[-1] / sa[0], (s[-1] / s[0], sa[-1] / sa[0])


def test_the_baseline_contact_landmarks_sit_on_their_levels(baseline_branch):
    kinds = {"contact_loss": 1.0, "double_sided_impact": -1.0}
    evs = [e for e in baseline_branch.events if e.type in kinds]
    assert {e.type for e in evs} == set(kinds)
    for e in evs:
        assert e.located and e.min_x == pytest.approx(kinds[e.type], abs=1e-9), (e.type, e.min_x)
        a, b = baseline_branch.points[e.index], baseline_branch.points[e.index + 1]
        assert (a.min_x - kinds[e.type]) * (b.min_x - kinds[e.type]) <= 0   # between the points that bracket it
