"""Beyond period one: period-n HBM, branch switching at period doubling, and the bifurcation diagram."""

import json
import re

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.timedomain.bifurcation import diagram, hbm_poincare
from hbm_core.hbm.fourier import trig_poly
from hbm_core.hbm.problem import HBMProblem
from hbm_core.frf.perioddoubling import embed, odd_norm
from hbm_core.timedomain.sweeps import steady_state
from hbm_core.timedomain.integrator import Integrator


@pytest.fixture(scope="module")
def deep_branch():
    br = hc.frequency_response(hc.baseline(), 0.2, 2.5, period_doubling_depth=2)
    assert br.success
    return br


@pytest.mark.slow
def test_period_two_branches_start_at_the_period_doublings(deep_branch):
    br = deep_branch
    pd1 = [e for e in br.events if e.type == "period_doubling"]
    p2 = [b for b in br.subbranches if b.period == 2]
    assert len(p2) >= 2
    prob1 = HBMProblem(br.params)
    for b in p2:
        e = min(pd1, key=lambda q: abs(q.omega - b.origin["omega"]))
        assert abs(e.omega - b.origin["omega"]) < 1e-12          # born at a located doubling
        first = b.points[0]
        assert abs(first.omega - e.omega) < 1e-3
        # its even harmonics are the period-one solution at the doubling, its odd ones small and growing
        X1 = e.info.X
        X2 = first.X
        even = np.concatenate(([0], [i for k in range(2, b.solver["harmonics"] + 1, 2) for i in (2 * k - 1, 2 * k)]))
        assert np.max(np.abs(X2[even] - embed(X1, prob1.R)[even])) < 1e-2
        R2 = b.solver["harmonics"]
        assert 0 < odd_norm(X2, R2) < 0.2 * max(odd_norm(q.X, R2) for q in b.points)
        # and it ends where it rejoins the period-one branch at another doubling
        assert b.message.startswith("rejoined the period-1 branch")
        end = float(re.search(r"period doubling near omega = ([-+0-9.e]+)", b.message).group(1))
        assert min(abs(end - q.omega) for q in pd1 if q is not e) < 1e-3
        # every point solves the period-2 HBM equations
        p2prob = HBMProblem(br.params, R=R2, period=2)
        for q in b.points[::7]:
            assert np.max(np.abs(p2prob.residual(q.X, q.omega, jac=False))) < 1e-9


@pytest.mark.slow
def test_stable_period_two_points_match_time_integration(deep_branch):
    """Mean, RMS and the two Poincare points within 1e-4."""
    b = next(b for b in deep_branch.subbranches if b.period == 2 and b.omega.max() > 1.7)
    stable = [q for q in b.points if q.stable and q.floquet_converged and np.max(np.abs(q.multipliers)) < 0.95
              and q.graze_distance > 1e-3]
    assert len(stable) >= 5
    R2 = b.solver["harmonics"]
    prob = HBMProblem(b.params, R=R2, period=2)
    for q in stable[:: max(1, len(stable) // 6)]:
        w = q.omega
        it = Integrator(prob.model, rtol=1e-10, atol=1e-12)
        it.reset(0.0, *map(float, prob.state(q.X, w)), 0.0, w)
        sp = steady_state(it, w, tol=1e-9, max_period=4)
        assert sp.period == 2, (w, sp.period)
        assert sp.rms == pytest.approx(q.rms, rel=1e-4) and sp.mean == pytest.approx(q.mean, rel=1e-4)
        hbm_pc = sorted(trig_poly(np.array([0.0, np.pi]), q.X, R2)[0])
        np.testing.assert_allclose(sorted(sp.poincare), hbm_pc, atol=1e-4)


@pytest.mark.slow
def test_no_stable_period_one_or_two_is_where_time_integration_is_higher_period(deep_branch):
    """Where the HBM has no stable period-one or period-2 solution, both sweeps show period >= 3 or
    non-periodic motion; where the sweeps show period 1 or 2, a stable HBM solution of that period exists
    with the same RMS; where they show more although a stable period-1/2 solution exists, that solution is
    confirmed stable by time integration started on it (coexisting attractors)."""
    br = deep_branch
    om = np.round(np.linspace(0.2, 2.5, 24), 4)
    pts = diagram(br.params, om, samples=16, lyapunov_periods=50, max_periods=2000)

    def stable_at(b, w):
        from hbm_core.frf.response import solutions_at
        from hbm_core.frf.response import problem_for
        prob = HBMProblem(b.params, R=b.solver["harmonics"], period=b.period)
        return [s for s in solutions_at(b, w, problem=prob) if s.stable and s.floquet_converged]

    branches = [b for b in br.all_branches() if b.period in (1, 2)]
    for p in pts:
        sols = [(b.period, s) for b in branches for s in stable_at(b, p.omega)]
        if p.period in (1, 2):
            same = [s for n, s in sols if n == p.period]
            assert same, (p.omega, p.direction, p.period)
            assert min(abs(s.rms - p.rms) / s.rms for s in same) < 1e-3
        elif sols:
            # coexistence: a time integration started on the HBM solution stays there
            n, s = sols[0]
            prob = HBMProblem(br.params, R=24 * n, period=n)
            it = Integrator(prob.model, rtol=1e-10, atol=1e-12)
            it.reset(0.0, *map(float, prob.state(s.X, p.omega)), 0.0, p.omega)
            sp = steady_state(it, p.omega, tol=1e-9, max_period=4)
            assert sp.period == n and abs(sp.rms - s.rms) < 1e-3 * s.rms, (p.omega, n)
        else:
            assert p.period == 0 or p.period >= 3, (p.omega, p.direction, p.period)


@pytest.mark.slow
def test_lyapunov_sign(deep_branch):
    """Negative on a stable period-one orbit (= ln|mu|/T), positive in the chaotic band."""
    from hbm_core.timedomain.bifurcation import largest_lyapunov
    from hbm_core.frf.response import solutions_at
    m = hc.Model(hc.baseline())
    w = 0.3
    (s,) = solutions_at(deep_branch, w)
    prob = HBMProblem(hc.baseline())
    lam = largest_lyapunov(m, *map(float, prob.state(s.X, w)), 0.0, w, 100)
    assert lam == pytest.approx(np.log(np.max(np.abs(s.multipliers))) * w / (2 * np.pi), rel=1e-3)
    (p,) = diagram(hc.baseline(), [1.05], ["up"], samples=8, lyapunov_periods=300)
    assert p.period == 0 and p.classification == "chaotic" and p.lyapunov > 1e-2


@pytest.mark.slow
def test_cli_frf_with_period_doubling_and_bifurcation(tmp_path):
    from hbm_core.cli import main
    assert main(["frf", "--omega-min", "1.6", "--omega-max", "2.0", "--period-doubling-depth", "1",
                 "--out", str(tmp_path / "f"), "-q"]) == 0
    doc = json.loads((tmp_path / "f" / "branch.json").read_text())
    assert doc["period"] == 1 and doc["subbranches"]
    sb = doc["subbranches"][0]
    assert sb["period"] == 2 and sb["origin"]["type"] == "period_doubling"
    assert all(p["period"] == 2 for p in sb["points"])
    assert main(["bifurcation", "--omega-min", "1.6", "--omega-max", "1.9", "--points", "4", "--depth", "1",
                 "--out", str(tmp_path / "b"), "-q"]) == 0
    d = json.loads((tmp_path / "b" / "bifurcation.json").read_text())
    assert len(d["points"]) == 8 and {"omega", "direction", "period", "classification", "lyapunov", "poincare"} <= set(d["points"][0])
    assert (tmp_path / "b" / "bifurcation.png").stat().st_size > 20000
    assert (tmp_path / "b" / "bifurcation.csv").read_text().startswith("omega,direction,period")
