"""HBMProblem.extrema in one compiled call (SamplingRule.extrema_range) is the min and max of x at the cell
edges and at the located roots of x' (SamplingRule.extrema), bit for bit, and brackets x on a fine grid: on
points of the baseline at R = 24 and at the R the adaptive harmonics raised them to (each with the problem of
its own R), and on a raised point padded with zeros to the branch's top R (problem_for, as a branch's file is
read back)."""

import numpy as np

import hbm_core as hc
from hbm_core.hbm import fourier
from hbm_core.hbm.problem import HBMProblem


def test_extrema_range_is_min_max_at_edges_and_roots(baseline_branch):
    br = baseline_branch
    s = br.solver
    base = s["harmonics"]
    raised = [p for p in br.points if p.harmonics > base]
    assert {p.harmonics for p in raised} == {2 * base, 4 * base}
    fine = np.linspace(0.0, 2 * np.pi, 4001)
    probs = {}
    top = hc.problem_for(br)
    cases = [(p, p.harmonics) for p in br.points[::15] + raised[::8]] + [(p, top.R) for p in raised[::20]]
    for p, R in cases:
        if R not in probs:
            probs[R] = HBMProblem(br.params, R=R, n_samples=s["samples"] * R // base)
        prob = probs[R]
        X = p.X[:prob.n]
        rule = prob.rule
        ph = np.concatenate((rule.cell_edges, rule.extrema(X)))
        vals = fourier.trig_poly(ph, X, prob.R)[0]
        lo, hi = prob.extrema(X)
        assert (lo, hi) == (float(vals.min()), float(vals.max()))
        x = fourier.trig_poly(fine, X, prob.R)[0]
        assert lo <= x.min() + 1e-12 and hi >= x.max() - 1e-12
        assert x.min() - lo < 1e-5 and hi - x.max() < 1e-5   # the grid comes close to the true extrema
        if R == p.harmonics:
            assert (lo, hi) == (p.min_x, p.max_x)   # what the trace stored: the same compiled call
