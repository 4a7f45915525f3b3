"""Random valid parameter sets from the documented ranges (docs/reliability.md): Tp in [0.05, 0.3], zeta in
[0.01, 0.08], sigma in [0.3, 3], r_k in [0.25, 4], r_da in [0.5, 2], r_p and r_g in [0.85, 1.15], k_d2 = k_c2 and
k_d3 = k_c3 in [-0.1, 0.1], lambda_*2 in [0, 0.2], e3 in [-0.8, -0.1]: the continuation terminates and every
point solves the HBM; the time integration is deterministic and finite."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import hbm_core as hc
from hbm_core.analysis.continuation import ContinuationSettings
from hbm_core.hbm.problem import HBMProblem


PARAMS = st.fixed_dictionaries({
    "Tp": st.floats(0.05, 0.3), "zeta": st.floats(0.01, 0.08), "sigma": st.floats(0.3, 3.0),
    "r_k": st.floats(0.25, 4.0), "r_da": st.floats(0.5, 2.0), "r_p": st.floats(0.85, 1.15),
    "r_g": st.floats(0.85, 1.15), "k2": st.floats(-0.1, 0.1), "k3": st.floats(-0.1, 0.1),
    "lam": st.floats(0.0, 0.2), "e3": st.floats(-0.8, -0.1),
})


def make(d):
    lam = (d["lam"], 0.0)
    return hc.baseline().replace(Tp=d["Tp"], zeta=d["zeta"], sigma=d["sigma"], r_k=d["r_k"], r_da=d["r_da"],
                                 r_p=d["r_p"], r_g=d["r_g"], k_d=(d["k2"], d["k3"]), k_c=(d["k2"], d["k3"]),
                                 lambda_pd=lam, lambda_pc=lam, lambda_gd=lam, lambda_gc=lam, e=(0.0, d["e3"]))


SLOW = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


@SLOW
@given(PARAMS)
@pytest.mark.slow
def test_continuation_terminates_and_every_point_solves_the_hbm(d):
    p = make(d)
    cs = ContinuationSettings(max_steps=300, dp_max=0.05)
    br = hc.frequency_response(p, 0.35, 1.0, settings=cs)
    assert br.stats["steps"] + br.stats["rejected"] <= cs.max_steps * 3  # bounded (restarts after passages)
    assert br.success or br.message  # a result, or a clear reason
    probs = {}
    for q in br.points:   # each point solves the HBM at its own R (adaptive harmonics: X padded to the top R)
        R = q.harmonics or br.solver["harmonics"]
        prob = probs.setdefault(R, HBMProblem(p, R=R))
        assert not np.any(np.asarray(q.X)[2 * R + 1:])
        assert np.max(np.abs(prob.residual(np.asarray(q.X)[:2 * R + 1], q.omega, jac=False))) < 1e-9
        vals = [q.omega, q.mean, q.rms, q.rms_total, q.min_x, q.max_x]
        assert all(math.isfinite(v) for v in vals)
        assert np.all(np.isfinite(q.multipliers))
    for e in br.events:
        assert math.isfinite(e.omega)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(PARAMS, st.floats(0.2, 2.5), st.floats(-2.0, 3.0), st.floats(-1.0, 1.0))
def test_time_integration_is_deterministic_and_finite(d, w, x0, v0):
    p = make(d)
    tt = np.linspace(0, 60, 31)
    a = hc.integrate(p, x0, v0, (0, 60.0), omega=w, t_eval=tt)
    b = hc.integrate(p, x0, v0, (0, 60.0), omega=w, t_eval=tt)
    assert np.array_equal(a.y_eval, b.y_eval) and np.array_equal(a.crossings, b.crossings)
    if a.success:
        assert np.all(np.isfinite(a.y_eval)) and math.isfinite(a.mean) and math.isfinite(a.rms)
    else:
        assert a.message
