"""The compiled batch of period maps (StabilityAnalyzer.analyze_many) is the point-by-point analysis: each
point's result does not depend on the others in the batch, and its monodromy and end state are those of the
Python integrator (Integrator.reset + advance with the variational matrix) from the same state. The points are
the baseline's at R = 24 and at the R the adaptive harmonics raised them to, each state from its own R."""

import numpy as np

from hbm_core.analysis.stability import StabilityAnalyzer
from hbm_core.hbm.problem import HBMProblem
from hbm_core.timedomain.integrator import Integrator


def test_batch_equals_single_points_and_the_integrator(baseline_branch):
    br = baseline_branch
    s0 = br.solver
    base = s0["harmonics"]
    pts = br.points[::12] + [p for p in br.points if p.harmonics > base][::10]
    assert {p.harmonics for p in pts} >= {base, 2 * base, 4 * base}
    probs = {R: HBMProblem(br.params, R=R, n_samples=s0["samples"] * R // base) for R in {p.harmonics for p in pts}}
    ys = np.array([probs[p.harmonics].state(p.X[:2 * p.harmonics + 1], p.omega) for p in pts])
    prob = probs[base]
    ws = np.array([p.omega for p in pts])
    an = StabilityAnalyzer(prob.model)
    order = np.random.default_rng(1).permutation(len(pts))
    batch = an.analyze_many(ys[order], ws[order])
    assert any(s.nfev > 0 and s.polished and not np.array_equal(s.y0, ys[k]) for s, k in zip(batch, order)), \
        "some point must have been polished (moved off its HBM state)"
    it = Integrator(prob.model, rtol=an.integ.rtol, atol=an.integ.atol, variational=True)
    for s, k in zip(batch, order):
        one = an.analyze(ys[k], ws[k])
        for f in ("multipliers", "monodromy", "y0", "shooting_residual", "state_error"):
            assert np.array_equal(getattr(s, f), getattr(one, f), equal_nan=True), f
        assert (s.stable, s.polished, s.nfev) == (one.stable, one.polished, one.nfev)
        # the monodromy used is the integrator's over one period from the state used
        it.reset(0.0, float(s.y0[0]), float(s.y0[1]), 0.0, float(ws[k]))
        assert it.advance(2 * np.pi / ws[k], float(ws[k]), wrap_phase=False).success
        assert np.array_equal(it.monodromy, s.monodromy)
        assert np.allclose(np.sort_complex(np.linalg.eigvals(s.monodromy)), np.sort_complex(s.multipliers),
                           rtol=1e-12, atol=1e-14)
        assert s.stable == bool(np.abs(s.multipliers).max() < 1.0)
