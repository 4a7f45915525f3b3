"""HBMProblem.extrema in one compiled call (SamplingRule.extrema_range) is the min and max of x at the cell
edges and at the located roots of x' (SamplingRule.extrema), bit for bit, and brackets x on a fine grid."""

import numpy as np

from hbm_core.hbm import fourier
from hbm_core.hbm.problem import HBMProblem


def test_extrema_range_is_min_max_at_edges_and_roots(baseline_branch):
    br = baseline_branch
    prob = HBMProblem(br.params, R=br.solver["harmonics"])
    rule = prob.rule
    fine = np.linspace(0.0, 2 * np.pi, 4001)
    for p in br.points[::15]:
        ph = np.concatenate((rule.cell_edges, rule.extrema(p.X)))
        vals = fourier.trig_poly(ph, p.X, prob.R)[0]
        lo, hi = prob.extrema(p.X)
        assert (lo, hi) == (float(vals.min()), float(vals.max()))
        x = fourier.trig_poly(fine, p.X, prob.R)[0]
        assert lo <= x.min() + 1e-12 and hi >= x.max() - 1e-12
        assert x.min() - lo < 1e-5 and hi - x.max() < 1e-5   # the grid comes close to the true extrema
