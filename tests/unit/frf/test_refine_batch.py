"""adaptive.refine with the stability of each doubling's raised points in one compiled call (driver.analyze_all,
as frequency_response runs it) is refine point by point (each point raised and analysed on its own): the same
R, coefficients, multipliers and state error at every point, bit for bit, on a window of the baseline where
points are raised to 2R and 4R."""

import numpy as np

import hbm_core as hc
from hbm_core.analysis.continuation import ContinuationSettings
from hbm_core.analysis.stability import StabilityAnalyzer
from hbm_core.frf import adaptive, driver
from hbm_core.frf.response import trace_window
from hbm_core.hbm.problem import HBMProblem


def test_refine_batched_is_refine_point_by_point():
    prob = HBMProblem(hc.baseline(), R=24)
    ctx = driver.Context(prob, StabilityAnalyzer(prob.model), ContinuationSettings(), adaptive.DEFAULT_STATE_TOL)
    infos = trace_window(ctx, 0.47, 0.5).infos

    def fresh():   # the traced points, not yet analysed
        return [driver.PointInfo(ctx, q.u.copy(), q.J, q.tangent) for q in infos]

    a, rec_a = adaptive.refine(ctx, fresh(), ctx.state_tol)
    first = fresh()
    driver.analyze_all(ctx, first)
    b, rec_b = adaptive.refine(ctx, first, ctx.state_tol, driver.analyze_all)
    assert {q.ctx.problem.R for q in b} == {24, 48, 96}
    assert rec_a == rec_b
    for p, q in zip(a, b):
        assert p.ctx.problem.R == q.ctx.problem.R and np.array_equal(p.u, q.u)
        for f in ("multipliers", "monodromy", "y0", "state_error", "polished", "nfev"):
            assert np.array_equal(getattr(p.stability, f), getattr(q.stability, f)), f
