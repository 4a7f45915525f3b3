"""Half orders of period-n orbits: the SI columns of the period-2 branch of ``period_doubling_depth``
against a time integration of Eq. (31a) over two mesh periods."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf import nvh
from hbm_core.hbm.fourier import trig_poly
from hbm_core.model import physical as ph
from hbm_core.model.equation import Model
from hbm_core.timedomain.integrator import integrate


@pytest.fixture(scope="module")
def light_10nm():
    """The light-load pair at 10 N m: period doubling near 7060 rpm, a stable period-2 branch above it."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ph.PhysicalWarning)
        conv = ph.GearPair(**(ph.light_load().to_dict() | {"T_p": 10.0})).dimensionless()
    br = hc.frequency_response(conv.params, conv.omega_from_rpm(6500.0), conv.omega_from_rpm(8000.0),
                               period_doubling_depth=1, record=nvh.SIColumns(conv))
    return conv, br


def _stable_period_two(br):
    (sb,) = [b for b in br.subbranches if b.period == 2]
    ok = [i for i, q in enumerate(sb.points) if q.stable and q.floquet_converged
          and np.max(np.abs(q.multipliers)) < 0.9]
    assert len(ok) >= 3
    return sb, ok[len(ok) // 2]


def test_half_order_of_a_period_two_orbit_equals_the_fft_of_a_time_integration(light_10nm):
    """dte_o0.5_um and dte_o1.5_um of a stable period-2 HBM point equal the harmonics 1 and 3 of an FFT of
    the DTE integrated over two mesh periods, after settling from the HBM state (1e-6 relative; measured 2e-9); orders 1
    and 2 equal its harmonics 2 and 4. The period-one branch's half orders are 0."""
    conv, br = light_10nm
    sb, i = _stable_period_two(br)
    q = sb.points[i]
    model = Model(conv.params)
    R = (len(q.X) - 1) // 2
    x0, dx0, _ = trig_poly(np.array([0.0]), np.asarray(q.X), R)
    T2 = 2 * 2 * np.pi / q.omega                     # two mesh periods
    settle = 100 * T2
    n = 512
    te = settle + T2 * np.arange(n) / n
    r = integrate(model, float(x0[0]), float(q.omega / 2 * dx0[0]), (0.0, settle + T2), omega=q.omega,
                  t_eval=te, rtol=1e-11, atol=1e-13)
    assert r.success
    dte = model.transmission_error(q.omega * te, r.y_eval[:, 0]) * conv.gear_pair.b * 1e6   # µm
    c = 2 * np.abs(np.fft.rfft(dte)) / n
    for col, k in (("dte_o0.5_um", 1), ("dte_o1.5_um", 3), ("dte_o1_um", 2), ("dte_o2_um", 4)):
        assert sb.columns[col][i] == pytest.approx(c[k], rel=1e-6), col
    assert sb.columns["dte_o0.5_um"][i] > 0.05 * sb.columns["dte_o1_um"][i]   # a real half order
    for h in nvh.HALF_ORDERS:
        assert np.all(br.columns[f"dte_o{h:g}_um"] == 0.0) and np.all(br.columns[f"force_o{h:g}_N"] == 0.0)


def test_order_amplitudes_denominator():
    """Orders k/n of a sampled signal: only those that are whole harmonics of the period are non-zero."""
    phi = 2 * np.pi * np.arange(96) / 96 * 4          # four mesh periods
    y = 0.25 * np.sin(phi / 4) + 0.5 * np.cos(phi / 2 + 0.3) + np.cos(phi)
    a = hc.order_amplitudes(y, period=4, orders=4, denominator=4)
    assert a == pytest.approx([0.25, 0.5, 0.0, 1.0], abs=1e-12)
    assert hc.order_amplitudes(y[:24], period=1, orders=2, denominator=2)[0] == 0.0   # no order 0.5 in one period
    with pytest.raises(hc.ParameterError, match="denominator"):
        hc.order_amplitudes(y, period=4, denominator=0)


def test_tracked_half_order_of_a_run_up_follows_the_stable_period_two_branch(light_10nm):
    """A run-up 7500 -> 7900 rpm at 1000 rpm/s (period one is unstable there): the tracked orders 0.5 and
    1 of each window equal those of a stable stretch of the HBM's period-2 branch at the window's speed,
    interpolated between its points (1 %; measured 0.24 %)."""
    from hbm_core.plotting.figures import _pieces
    from hbm_core.timedomain.runup import rate_from_rpm_per_s, run_up
    conv, br = light_10nm
    (sb,) = [b for b in br.subbranches if b.period == 2]
    ru = run_up(conv.params, conv.omega_from_rpm(7500.0), conv.omega_from_rpm(7900.0),
                rate_from_rpm_per_s(1000.0, conv), block=256).in_si(conv, 1000.0)
    assert ru.success and len(ru.rpm) > 40
    r2 = sb.columns["rpm"]
    for i, rpm in enumerate(ru.rpm):
        errs = []
        for a, b, s in _pieces(sb):
            o = np.argsort(r2[a:b])
            x = r2[a:b][o]
            if s and x[0] <= rpm <= x[-1]:
                errs.append(max(abs(np.interp(rpm, x, sb.columns[c][a:b][o]) / v - 1.0)
                                for c, v in (("dte_o0.5_um", ru.half_orders[i, 0]), ("dte_o1_um", ru.orders[i, 0]))))
        assert errs and min(errs) < 0.01, (rpm, errs)
    assert np.all(ru.half_orders[:, 0] > 0.5 * ru.orders[:, 0])   # the half order is large here


def test_track_orders_half_orders_of_a_known_signal():
    """Order 0.5 and 1.5 of a signal with a known half-order content, tracked over even windows; an odd
    window is refused for them (it holds no whole period of order 0.5)."""
    from hbm_core.timedomain.runup import track_orders
    phi = np.linspace(0.0, 2 * np.pi * 64, 64 * 64 + 1)
    y = 0.7 * np.cos(phi / 2 + 0.4) + 2.0 * np.sin(phi) + 0.2 * np.cos(1.5 * phi)
    _, a = track_orders(phi, y, window=8, orders=4, denominator=2)
    assert a.shape == (8, 4)
    assert np.allclose(a, [0.7, 2.0, 0.2, 0.0], atol=1e-3)
    _, whole = track_orders(phi, y, window=8, orders=2)
    assert np.allclose(whole, [2.0, 0.0], atol=1e-3)
    with pytest.raises(hc.ParameterError, match="window"):
        track_orders(phi, y, window=7, orders=2, denominator=2)
