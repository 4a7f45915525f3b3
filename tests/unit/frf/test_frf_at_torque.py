"""The frequency response of a gear pair with mesh data at several torques, at a torque between two tables,
is that of a gear pair built by hand from the two tables' fits interpolated at that torque (1e-12): frf
uses the mesh of the torque asked for, with the rule of GearPair.at_torque (linear in each SI coefficient)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.response import frequency_response

LIGHT = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)


def test_the_frf_at_a_torque_is_that_of_the_pair_built_from_the_interpolated_tables():
    ex = hc.mesh_data_example(torques=True)
    T = 30.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")                          # the example's tables are clean
        gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], T_p=T, **LIGHT)
        lo, hi = (hc.GearPair.from_mesh_data(d, c, **LIGHT) for d, c in zip(ex["drive"][1:], ex["coast"][1:]))
    w = (T - lo.T_p) / (hi.T_p - lo.T_p)                        # 20 ... 40 N m: half way
    mix = lambda a, b: a + w * (b - a)                          # noqa: E731 (another order of operations)
    by_hand = hc.GearPair(**(LIGHT | dict(T_p=T, k_d1=mix(lo.k_d1, hi.k_d1), k_c1=mix(lo.k_c1, hi.k_c1),
                                          **{k: [mix(a, b) for a, b in zip(getattr(lo, k), getattr(hi, k))]
                                             for k in ("te", "k_d", "k_c")})))
    assert by_hand.k_d1 == pytest.approx(1.06e8, rel=1e-9) and gp.mesh is not None and by_hand.mesh is None
    runs = [frequency_response(g.dimensionless().params, 0.5, 1.3, harmonics=8, search="none")
            for g in (gp, by_hand)]
    a, b = runs
    assert a.success and b.success and len(a.points) == len(b.points) > 20
    assert any(p.contact != "none" for p in a.points)                 # through the resonance, with contact loss
    for p, q in zip(a.points, b.points):
        assert abs(p.omega - q.omega) <= 1e-12
        np.testing.assert_allclose(p.X, q.X, rtol=0, atol=1e-12 * np.max(np.abs(q.X)))
    # and the torque matters: the pair at a table's torque responds otherwise
    other = frequency_response(gp.at_torque(20.0).dimensionless().params, 0.5, 1.3, harmonics=8, search="none")
    assert abs(max(p.rms for p in other.points) - max(p.rms for p in a.points)) > 1e-3
