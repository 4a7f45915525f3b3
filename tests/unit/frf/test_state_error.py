"""The a-posteriori state error of every HBM point (BranchPoint.state_error) against an independent shooting:
scipy's DOP853 at rtol 1e-12, restarted at every crossing of a switching level (terminal events; the forces
of the region entered are then fixed, so no step spans a kink or a jump), Newton on the period map with a
finite-difference Jacobian from the HBM state. The true distance is max |y_hbm - y*| at phase 0 over
(x, x'); the estimate must be within a factor 3 of it on impacting orbits (at R = 24 they are 1e-7 ... 1e-3
off), and both tiny (< 1e-9) on smooth ones."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hbm_core as hc
from hbm_core.frf.adaptive import DEFAULT_STATE_TOL
from hbm_core.frf.response import problem_for
from hbm_core.model.equation import excitation


def flow(model, y0, omega, rtol=1e-12, atol=1e-14):
    """y(T) of Eq. (31a) from y(0) = y0 at mesh phase 0, one mesh period T = 2 pi / omega."""
    lv = model.levels
    T = 2 * np.pi / omega
    t, y = 0.0, np.array(y0, float)
    r = int(np.searchsorted(lv, y[0], side="right"))   # the region: levels[r-1] <= x < levels[r]
    while t < T:
        fl = tuple(model.region_flags[r][:, None])

        def rhs(tt, yy, fl=fl):
            s = model.series(omega * tt)
            N = model.forces(s, np.array([yy[0]]), np.array([yy[1]]), fl)[0]
            return [yy[1], float((-N + excitation(s, omega, 0.0))[0])]

        evs = []
        for c, way in ((lv[r - 1] if r > 0 else None, -1), (lv[r] if r < lv.size else None, 1)):
            if c is not None:
                ev = (lambda tt, yy, c=c: yy[0] - c)
                ev.terminal, ev.direction = True, way
                evs.append(ev)
        sol = solve_ivp(rhs, (t, T), y, method="DOP853", rtol=rtol, atol=atol, events=evs)
        assert sol.status >= 0, sol.message
        if sol.status == 1:   # a level crossed: restart on it, in the region entered
            k = next(i for i, te in enumerate(sol.t_events) if te.size)
            t, y = float(sol.t_events[k][0]), sol.y_events[k][0].copy()
            up = evs[k].direction > 0
            y[0] = lv[r] if up else lv[r - 1]
            r += 1 if up else -1
        else:
            t, y = T, sol.y[:, -1]
    return y


def shoot(model, y0, omega, tol=1e-11):
    """The periodic orbit's state at phase 0 near y0: Newton with a finite-difference Jacobian."""
    def f(z):
        return flow(model, z, omega) - z
    y = np.array(y0, float)
    r = f(y)
    for _ in range(8):
        J = np.column_stack([(f(y + 1e-7 * e) - r) / 1e-7 for e in np.eye(2)])
        y = y + np.linalg.solve(J, -r)
        r = f(y)
        if np.max(np.abs(r)) < tol:
            return y
    raise AssertionError(f"the shooting did not converge: residual {np.max(np.abs(r)):.2g}")


def true_distance(prob, q):
    y = prob.state(q.X, q.omega)
    return float(np.max(np.abs(shoot(prob.model, y, q.omega) - y)))


def check_within_3(prob, points, tol=DEFAULT_STATE_TOL):
    """The estimate within 3 of the true distance; with a tolerance (the branches' default), the true distance
    within it (issue 32's check of the adaptive harmonics: the shooting decides, not the estimate)."""
    for q in points:
        true = true_distance(prob, q)
        assert 1e-9 < true and true / 3 <= q.state_error <= 3 * true, (q.omega, q.contact, q.state_error, true)
        if tol is not None:
            assert q.state_tol_met and true <= tol, (q.omega, q.contact, q.harmonics, q.state_error, true)


@pytest.fixture(scope="module")
def base_sols(baseline_branch):
    """The three impacting orbits of the baseline at omega = 0.807 (two double-sided, one single-sided) and
    the smooth one at 0.466, from solutions_at (the FMU's init = hbm picks from these)."""
    return hc.solutions_at(baseline_branch, 0.807), hc.solutions_at(baseline_branch, 0.466)


def test_state_error_of_the_baselines_orbits_is_within_3_of_independent_shooting(baseline_branch, base_sols):
    prob = problem_for(baseline_branch)
    hit, low = base_sols
    assert {q.contact for q in hit} == {"single", "double"}
    check_within_3(prob, hit)
    smooth = [q for q in low if q.contact == "none"]
    assert smooth
    for q in smooth:   # the HBM is exact to round-off on a smooth orbit: both below the period map's accuracy
        assert q.state_error < 1e-9 and true_distance(prob, q) < 1e-9


def test_state_error_is_in_the_message_the_stats_and_both_files(baseline_branch):
    br = baseline_branch
    e, c = br.array("state_error"), br.array("contact")
    assert np.all(np.isfinite(e))
    s = br.stats["state_error"]
    assert s["smooth"] == e[c == "none"].max() and s["impacting"] == e[c != "none"].max()
    assert s["smooth"] < 1e-9 < s["impacting"]
    assert f"<= {s['smooth']:.2g} smooth, <= {s['impacting']:.2g} impacting" in br.message
    again = hc.Branch.from_dict(json.loads(br.to_json()))
    assert np.array_equal(again.array("state_error"), e) and "state_error" not in again.columns
    rows = [r for r in csv.DictReader(io.StringIO(br.to_csv())) if r["branch"] == "0"]
    assert [float(r["state_error"]) for r in rows] == list(e)


def random_sets(n, seed=32):
    """Sets within x[0.5, 2] of Table 1 in Tp, zeta, sigma, r_k and the error e3 (clipped to its range)."""
    rng = np.random.default_rng(seed)
    b = hc.baseline()
    for _ in range(n):
        f = 2.0 ** rng.uniform(-1, 1, 5)
        yield b.replace(Tp=b.Tp * f[0], zeta=b.zeta * f[1], sigma=b.sigma * f[2], r_k=min(4.0, b.r_k * f[3]),
                        e=(0.0, float(np.clip(b.e[1] * f[4], -0.8, -0.1))))


@pytest.mark.slow
def test_state_error_on_random_sets_is_within_3_of_independent_shooting(baseline_branch):
    """Three orbits on each of four random sets, impacting, away from folds (|mu - 1| > 0.1: there the period
    map's fixed point is ill-conditioned for both): 1e-7 ... 7e-4 off, the estimate within 3 of it; and the
    baseline's other impacting orbits at 0.466, 0.6, 0.983 and 1.3; with the default state_tol every one of
    them is within it of the shooting. The issue's orbits at R = 24 (state_tol off), 1e-4 ... 6e-4 off, the
    estimate within 3 of that too."""
    check_within_3(problem_for(baseline_branch), [q for w in (0.466, 0.6, 0.983, 1.3)
                                                  for q in hc.solutions_at(baseline_branch, w) if q.contact != "none"])
    fixed = hc.frequency_response(hc.baseline(), 0.2, 2.5, search="none", events=False, state_tol=None)
    # the six impacting orbits (0.466: two, 0.807: three, 0.983: one), 4e-5 ... 5e-4 off at R = 24
    at24 = [q for w in (0.466, 0.807, 0.983) for q in hc.solutions_at(fixed, w) if q.contact != "none"]
    assert len(at24) == 6 and {q.harmonics for q in at24} == {24} and max(q.state_error for q in at24) > 1e-4
    check_within_3(problem_for(fixed), at24, tol=None)
    for p in random_sets(4):
        br = hc.frequency_response(p, 0.3, 1.6, search="none", events=False)
        pts = [q for q in br.points if q.contact != "none" and q.floquet_converged
               and np.min(np.abs(q.multipliers - 1)) > 0.1]
        assert len(pts) >= 3
        check_within_3(problem_for(br), pts[:: len(pts) // 3][:3])


def test_the_hbm_start_names_its_state_error_and_starts_on_the_orbit():
    """init = hbm: the start's log line quotes the picked solution's state error, and the start itself is the
    shooting orbit (not the HBM state 1e-4 away from it)."""
    from hbm_core.frf.initial import start_state
    p = hc.baseline()
    s = start_state(p, 0.807, rule="max")
    assert s.point.contact == "double" and s.polished
    assert f"HBM state error {s.point.state_error:.2g}" in s.describe()
    y_star = shoot(hc.Model(p), [s.x, s.v], 0.807)
    assert np.max(np.abs(np.array([s.x, s.v]) - y_star)) < 1e-8 < 1e-2 * s.point.state_error
