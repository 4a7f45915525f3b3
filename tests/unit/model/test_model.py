"""Eq. (31a) kernel: forces, derivatives and region flags (the one definition)."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.model.equation import Model, forces


def _params_all_asymmetric():
    return hc.baseline().replace(r_k=0.5, r_da=0.8, r_p=1.15, r_g=0.9, c_d=(0.05, 0.02), c_c=(0.01,),
                                 lambda_pc=(0.02, 0.01), k_c=(-0.05, 0.01, 0.02))


def test_derivatives_match_finite_differences_inside_regions():
    m = Model(_params_all_asymmetric())
    rng = np.random.default_rng(1)
    phi = rng.uniform(0, 2 * np.pi, 200)
    x = rng.uniform(-3, 3, 200)
    v = rng.uniform(-2, 2, 200)
    s = m.series(phi)
    flags = m.flags(x)
    N, Nx, Nv = m.forces(s, x, v, flags)
    h = 1e-6
    Nxp = m.forces(s, x + h, v, flags)[0]
    Nxm = m.forces(s, x - h, v, flags)[0]
    Nvp = m.forces(s, x, v + h, flags)[0]
    np.testing.assert_allclose((Nxp - Nxm) / (2 * h), Nx, atol=1e-7)
    np.testing.assert_allclose((Nvp - N) / h, Nv, atol=1e-7)


def test_series_rows_match_paper_indexing():
    p = hc.baseline().replace(k_d=(0.1, 0.2, 0.3), e=(0.4, 0.5, 0.0, 0.6))
    m = Model(p)
    phi = np.array([0.3, 1.7])
    s = m.series(phi)
    np.testing.assert_allclose(s[0], 1 + 0.1 * np.cos(phi) + 0.2 * np.sin(phi) + 0.3 * np.cos(2 * phi))
    e = 0.4 * np.cos(phi) + 0.5 * np.sin(phi) + 0.6 * np.sin(2 * phi)
    np.testing.assert_allclose(s[8], e)
    np.testing.assert_allclose(s[9], -0.4 * np.sin(phi) + 0.5 * np.cos(phi) + 1.2 * np.cos(2 * phi))
    np.testing.assert_allclose(s[10], -0.4 * np.cos(phi) - 0.5 * np.sin(phi) - 2.4 * np.sin(2 * phi))


def test_backlash_and_thresholds_as_printed():
    """(31j): f = x - 1, 0, x + 1; c, k, lambda switch at x = 1 (31f, h, l, m), g at x = 0 (31k)."""
    p = hc.baseline().replace(r_k=2.0, r_p=1.5, r_g=1.0, k_d=(), k_c=(), lambda_pd=(), lambda_pc=(),
                              lambda_gd=(), lambda_gc=(), Tp=0.0)
    m = Model(p)
    s = m.series(np.zeros(1))
    sig = p.sigma
    for x, f, k, g in [(1.5, 0.5, 1.0, 1 + sig), (0.5, 0.0, 2.0, 1 + sig), (-0.5, 0.0, 2.0, 1.5**2 + sig),
                       (-1.5, -0.5, 2.0, 1.5**2 + sig)]:
        N = m.forces(s, np.array([x]), np.array([0.0]))[0][0]
        assert N == pytest.approx(g / (1 + sig) * k * f)
        damp = m.forces(s, np.array([x]), np.array([1.0]))[0][0] - N
        assert damp == pytest.approx(2 * p.zeta * g)
    assert list(m.levels) == [-1.0, 0.0, 1.0]


def test_static_deflection_is_equilibrium():
    for p in (hc.baseline(), hc.baseline().replace(Tp=-0.2, r_k=0.5, r_p=1.1, r_g=0.9)):
        m = Model(p)
        x = m.static_deflection()
        s = m.mean.reshape(-1, 1)
        N = m.forces(s, np.array([x]), np.array([0.0]))[0][0]
        assert abs(N) < 1e-14
        assert (x > 1) == (p.Tp > 0)


def test_acceleration_is_forces_plus_excitation():
    """x'' = -N - e'' with e'' = omega^2 e_phiphi + omega' e_phi (Eq. 31a, erratum 46b,c)."""
    m = Model(hc.baseline())
    phi, x, v, w, dw = 0.7, 1.3, 0.2, 0.9, 0.05
    s = m.series(phi)
    N = m.forces(s, np.array([x]), np.array([v]))[0]
    e_pp = -(-0.5) * np.sin(phi)  # e = -0.5 sin(phi)
    e_p = -0.5 * np.cos(phi)
    assert m.acceleration(phi, x, v, w, dw)[0] == pytest.approx(-N[0] - (w**2 * e_pp + dw * e_p))
