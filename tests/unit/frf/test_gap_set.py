"""A random set whose response has a gap (r_p = 0.83: the forces jump at the contact level x = 1): the primary
branch stops at omega = 0.488505 and the branch from above at 0.4894-0.4896 (where its trace arrives from its
seed: 0.4894147 is the exact orbits' end, R = 96), each at a grazing point of that level.
The message names the gap, what was tried in it and why nothing was found; time integration inside the gap
finds only orbits the response has (no stable period-one orbit is missing there)."""

from __future__ import annotations

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.response import problem_for

GAP_SET = dict(Tp=0.056227391468, zeta=0.020351799652, sigma=0.668550154204, r_k=0.432664975483, r_da=1.0,
               r_p=0.834689645623, r_g=1.0, k_d=(-0.0624586135953, 0.0453403269062),
               k_c=(-0.0266745856987, 0.019363773322), lambda_pd=(0.010403052051, 0.0),
               lambda_pc=(0.010403052051, 0.0), lambda_gd=(0.0051942649759, 0.0),
               lambda_gc=(0.0051942649759, 0.0), e=(0.0, -0.408475302466))


@pytest.fixture(scope="module")
def gap_branch():
    return hc.frequency_response(hc.baseline().replace(**GAP_SET), 0.2, 2.5)


@pytest.mark.slow
def test_the_gap_is_named_with_what_was_tried_and_why_nothing_was_found(gap_branch):
    br = gap_branch
    assert not br.success
    m = br.message
    import re
    gap = re.search(r"gap between omega = ([\d.]+) and ([\d.]+) ", m)
    assert gap and gap.group(1) == "0.488505" and 0.4894 <= float(gap.group(2)) <= 0.4896, m
    assert ("no period-one solution found there by continuation from either side, nor at 4 frequencies inside it "
            "by Newton on the HBM or by shooting on the exact period map") in m
    assert "both ends are grazing points of the level x = 1, where the forces jump" in m
    # the primary's stop says that the grazing passage was tried there (the detached branch's trace, since the
    # cheaper search seeds it from below, arrives at its end 0.489415 with a plain ds_min stop)
    assert m.count("the grazing passage (the gap as parameter) found no solution beyond it") >= 1


@pytest.mark.slow
def test_time_integration_inside_the_gap_finds_only_orbits_of_the_response(gap_branch):
    """From both ends' states and the chord's, at omega = 0.489: where the run settles on a period-one orbit,
    it is a stable solution of the response there (its HBM state within 3 state errors)."""
    br = gap_branch
    prob = problem_for(br)
    a, b = br.points[-1], br.detached[0].points[0]
    assert a.omega < 0.489 < b.omega
    sols = [s for s in hc.solutions_at(br, 0.489) if s.stable]
    assert sols
    settled = 0
    for X in (a.X, b.X, 0.5 * (a.X + b.X)):
        y = prob.state(X, 0.489)
        it = hc.Integrator(br.params, rtol=1e-10, atol=1e-12)
        it.reset(0.0, float(y[0]), float(y[1]), 0.0, 0.489)
        P = it.advance(2000 * 2 * np.pi / 0.489, 0.489, poincare=True, wrap_phase=False).poincare[-40:, 1:3]
        if np.max(np.abs(np.diff(P, axis=0))) < 1e-8:      # period one
            settled += 1
            d = [np.max(np.abs(P[-1] - prob.state(s.X, 0.489))) / s.state_error for s in sols]
            assert min(d) < 3.0, d
    assert settled >= 1


def test_a_gap_with_solutions_inside_says_where_newton_converged(baseline_branch):
    """The other outcome: a gap made by hand on the baseline above its resonances (the branch cut after a point, a
    'detached' branch from the next point on): Newton from the chord converges inside, and the words say so."""
    from types import SimpleNamespace
    from hbm_core.analysis.continuation import ContinuationSettings
    from hbm_core.analysis.stability import StabilityAnalyzer
    from hbm_core.frf.driver import Context, PointInfo
    from hbm_core.frf.gaps import explain_gap
    br = baseline_branch
    prob = problem_for(br)
    ctx = Context(prob, StabilityAnalyzer(prob.model), ContinuationSettings())
    i = next(k for k, q in enumerate(br.points) if q.omega > 2.0)   # steps of ~0.02: 1 % apart
    a = br.points[i]
    host = hc.Branch(br.params, br.solver, br.points[:i + 1])
    host.detached = [hc.Branch(br.params, br.solver, br.points[i + 1:i + 4])]
    tr = SimpleNamespace(success=False, traced=[PointInfo(ctx, np.append(a.X, a.omega), None, None)], end=a.omega)
    words = explain_gap(ctx, host, tr, 0.2, 2.5)
    assert words.startswith(f"between the primary branch's end at omega = {a.omega:.6g}")
    assert "Newton from the chord converged at omega = " in words and "gap between" not in words


@pytest.mark.slow
def test_at_R_48_the_message_names_where_the_points_end():
    """The primary's words at R = 48 (fixed): a helper saw "the branch beyond omega = 0.367687" and "(... a closed
    loop)" there while the points reached 0.4885; the message must name the end the points reach, and the gap."""
    br = hc.frequency_response(hc.baseline().replace(**GAP_SET), 0.2, 2.5, harmonics=48, state_tol=None)
    m = br.message
    end = br.points[-1].omega
    assert 0.4885 < end < 0.4886 and max(br.omega) == end
    assert m.startswith(f"not covered: the branch beyond omega = {end:.6g} (inside the window)"), m[:200]
    assert "came back to the grazing corner" not in m and "after it had reached" not in m
    assert f"gap between omega = {end:.6g} and " in m


def test_a_trace_that_turned_back_says_how_far_it_had_reached(baseline_branch, monkeypatch):
    """What a helper saw at R = 48 on an earlier version of this set: the continuation went up to 0.4885, came
    back down through a grazing corner it had passed and stopped at 0.367687, and the message said only "the
    branch beyond omega = 0.367687" (and "a closed loop"). Its words now say where the continuation had reached
    before it stopped (a trace made by hand from the baseline's points: up to 0.48, back down to 0.37)."""
    from hbm_core.analysis.continuation import ContinuationResult, ContinuationSettings
    from hbm_core.analysis.stability import StabilityAnalyzer
    from hbm_core.frf import response
    from hbm_core.frf.adaptive import pad
    from hbm_core.frf.driver import Context, PointInfo
    prob = hc.HBMProblem(hc.baseline())
    ctx = Context(prob, StabilityAnalyzer(prob.model), ContinuationSettings())
    pts = [q for q in baseline_branch.points if q.harmonics == 24]
    up = [q for q in pts if q.omega <= 0.48 and pts.index(q) < 60]
    down = [q for q in reversed(up) if q.omega >= 0.37]
    infos = [PointInfo(ctx, np.append(pad(q.X, 24), q.omega), None, None) for q in up + down[1:]]
    res = ContinuationResult(success=False, message="step size below ds_min = 1e-07 at p = 0.37 (corrector did not "
                             "converge)", nsteps=len(infos), nrejected=0, nfev=0)
    monkeypatch.setattr(response.driver, "trace", lambda *a, **k: (infos, res, 0))
    tr = response.trace_window(ctx, 0.2, 2.5)
    top = max(q.omega for q in infos)
    assert top > 0.45 and infos[-1].omega < 0.38
    assert tr.message.startswith(f"not covered: the branch beyond omega = {infos[-1].omega:.6g} (inside the window), "
                                 f"where the continuation stopped after it had reached omega = {top:.6g}: "), tr.message
