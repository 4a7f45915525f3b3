"""Floquet multipliers (Eqs. 49-50) against an independent variational integration.

The reference integrates x, x', the 2x2 variational matrix and int N_v dt with scipy's
DOP853 along the time-integrated orbit, restarting at every switching level (located by
scipy's own events) and applying the generic saltation matrix S = I + (f+ - f-) n^T / (n.f-).
It shares nothing with hbm_core's integrator but the equation of motion.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hbm_core as hc
from hbm_core.analysis.floquet import monodromy as hbm_series_monodromy
from hbm_core.frf.response import solutions_at
from hbm_core.hbm.problem import HBMProblem
from hbm_core.model.equation import Model
from hbm_core.timedomain.integrator import integrate


def scipy_monodromy(model, y0, w):
    T = 2 * np.pi / w
    levels = model.levels

    def region_flags(x, v):
        r = int(np.searchsorted(levels, x, side="right"))
        return r

    def rhs_factory(r):
        fl = tuple(model.region_flags[r])

        def rhs(t, y):
            s = model.series(w * t)
            N, Nx, Nv = model.forces(s, np.array([y[0]]), np.array([y[1]]), fl)
            a = -N[0] - w * w * s[10][0]
            P = y[2:6].reshape(2, 2)
            H = np.array([[0.0, 1.0], [-Nx[0], -Nv[0]]])
            return np.concatenate(([y[1], a], (H @ P).ravel(), [Nv[0]]))
        return rhs

    y = np.array([y0[0], y0[1], 1, 0, 0, 1, 0.0])
    t = 0.0
    r = region_flags(y[0], y[1])
    last = None  # (level index, direction) just crossed
    while t < T:
        evs = []
        for j, c in enumerate(levels):
            def ev(t, y, c=c):
                return y[0] - c
            ev.terminal = True
            ev.direction = 0.0
            if last is not None and last[0] == j:
                ev.direction = -last[1]
            evs.append(ev)
        sol = solve_ivp(rhs_factory(r), (t, T), y, method="DOP853", rtol=1e-12, atol=1e-14, events=evs)
        y = sol.y[:, -1].copy()
        t = sol.t[-1]
        if sol.status != 1:
            break
        j = next(k for k, te in enumerate(sol.t_events) if te.size)
        d = 1.0 if y[1] > 0 else -1.0
        y[0] = levels[j]
        r_new = j + 1 if d > 0 else j
        f_minus = rhs_factory(r)(t, y)[:2]
        f_plus = rhs_factory(r_new)(t, y)[:2]
        n = np.array([1.0, 0.0])
        S = np.eye(2) + np.outer(f_plus - f_minus, n) / (n @ f_minus)
        y[2:6] = (S @ y[2:6].reshape(2, 2)).ravel()
        r, last = r_new, (j, d)
    return y[2:6].reshape(2, 2), y[6]


CASES = [({}, 0.3, "stable"), ({}, 0.5, "stable"), ({}, 0.7, "stable"), ({}, 2.2, "stable"),
         ({}, 1.2, "unstable"), ({"r_p": 1.15, "r_g": 1.15}, 0.7, "stable"),
         ({"r_p": 1.15, "r_g": 1.15, "r_da": 0.6}, 1.2, "unstable")]


def _branch(kw, cache={}):
    key = tuple(sorted(kw.items()))
    if key not in cache:
        cache[key] = hc.frequency_response(hc.baseline().replace(**kw), 0.2, 2.5)
    return cache[key]


@pytest.mark.parametrize("kw,w,kind", CASES)
def test_multipliers_match_independent_variational_integration(kw, w, kind):
    br = _branch(kw)
    sols = solutions_at(br, w)
    sols = [s for s in sols if s.stable == (kind == "stable")]
    assert sols
    sol = max(sols, key=lambda s: s.rms)
    model = Model(br.params)
    from hbm_core.analysis.stability import StabilityAnalyzer
    prob = HBMProblem(br.params)
    st = StabilityAnalyzer(model).analyze(
        prob.state(sol.X, w), w)
    assert st.polished
    y0 = st.y0
    if kind == "stable":  # the orbit reached by time integration from the HBM state
        r = integrate(br.params, y0[0], y0[1], (0, 400 * 2 * np.pi / w), omega=w, rtol=1e-12, atol=1e-14)
        y0 = r.integrator.y[:2]
        assert np.max(np.abs(y0 - st.y0)) < 1e-8
    M, int_nv = scipy_monodromy(model, y0, w)
    mu_ref = np.linalg.eigvals(M)
    mu = sol.multipliers
    d = max(min(abs(mu[0] - m) for m in mu_ref), min(abs(mu[1] - m) for m in mu_ref))
    assert d < 1e-6, (mu, mu_ref)
    assert (np.max(np.abs(mu)) < 1) == (kind == "stable")
    # Liouville: det M = exp(-int tr H dt) = exp(-int N_v dt) (saltation matrices have det 1)
    assert np.linalg.det(st.monodromy) == pytest.approx(np.exp(-int_nv), rel=1e-8)


@pytest.mark.parametrize("w", [0.3, 2.2])
def test_collocation_along_hbm_series_agrees_at_high_R(baseline_branch, w):
    """floquet.monodromy (Gauss collocation on the AFT pieces along the Fourier series) converges to the
    same multipliers; R = 96 orbits are accurate to ~1e-9 here."""
    sols = solutions_at(baseline_branch, w)
    prob = HBMProblem(baseline_branch.params, R=96)
    from hbm_core.hbm.problem import newton
    for s in sols:
        X = np.zeros(prob.n)
        X[: s.X.size] = s.X
        r = newton(prob, X, w)
        fr = hbm_series_monodromy(prob, r.X, w)
        d = np.max(np.abs(np.sort_complex(fr.multipliers) - np.sort_complex(s.multipliers)))
        assert d < 1e-6
        assert np.linalg.det(fr.monodromy) == pytest.approx(fr.liouville_det, rel=1e-10)


def test_stability_at_points_next_to_a_non_smooth_fold():
    """r_p = r_g = 0.95 near the lower fold of the upper branch (double-sided corner, 0.433): every point's
    multipliers belong to its own orbit; points reported unstable are left by time integration from the
    polished orbit, points reported stable are kept."""
    from hbm_core.hbm.problem import HBMProblem
    from hbm_core.analysis.stability import StabilityAnalyzer
    from hbm_core.timedomain.sweeps import steady_state
    from hbm_core.timedomain.integrator import Integrator
    p = hc.baseline().replace(r_p=0.95, r_g=0.95)
    br = hc.frequency_response(p, 0.2, 0.9, events=False)
    prob = HBMProblem(p)
    near = [q for q in br.points if 0.43 < q.omega < 0.445 and q.rms > 0.9 and q.floquet_converged]
    assert len(near) >= 6
    for q in near:
        y0 = prob.state(q.X, q.omega)
        st = StabilityAnalyzer(prob.model).analyze(y0, q.omega)
        assert np.allclose(np.sort_complex(st.multipliers), np.sort_complex(q.multipliers), atol=1e-8)
        it = Integrator(p, rtol=1e-10, atol=1e-12)
        it.reset(0.0, st.y0[0], st.y0[1] * (1 + 1e-7), 0.0, q.omega)
        sp = steady_state(it, q.omega, tol=1e-9, max_period=4)
        stays = sp.period == 1 and abs(sp.rms - q.rms) < 1e-4 * q.rms
        assert stays == q.stable, (q.omega, q.multipliers, sp.rms, q.rms)
