"""The NVH figures of a gear pair that leaves period one: the SI frequency response with its period-2
branch and bifurcations marked, order levels in dB, the run-up's period-2 orders, the Campbell diagram."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf import nvh
from hbm_core.model import physical as ph

pytest.importorskip("matplotlib")
from matplotlib.colors import to_rgba  # noqa: E402

from hbm_core.plotting import figures as plotting  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plotting._plt().close("all")


@pytest.fixture(scope="module")
def pd_pair():
    """The light-load pair at 10 N m over 6500-8000 rpm: a period doubling near 7060 rpm, the period-2
    branch, and a run-up 7300 -> 7900 rpm through the crossing of order 1 with f_n (7559 rpm)."""
    from hbm_core.timedomain.runup import rate_from_rpm_per_s, run_up
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ph.PhysicalWarning)
        conv = ph.GearPair(**(ph.light_load().to_dict() | {"T_p": 10.0})).dimensionless()
    br = hc.frequency_response(conv.params, conv.omega_from_rpm(6500.0), conv.omega_from_rpm(8000.0),
                               period_doubling_depth=1, record=nvh.SIColumns(conv, n_per_mesh=64))
    ru = run_up(conv.params, conv.omega_from_rpm(7300.0), conv.omega_from_rpm(7900.0),
                rate_from_rpm_per_s(1000.0, conv), block=256).in_si(conv, 1000.0)
    return conv, br, ru


def _colour(ln):
    return to_rgba(ln.get_color())


def _markers(ax, marker):
    return [ln for ln in ax.get_lines() if ln.get_marker() == marker and len(ln.get_xdata()) == 1]


def _legend(fig):
    return [t.get_text() for lg in fig.legends for t in lg.get_texts()] + \
        [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def test_si_frf_figure_draws_the_period_two_branch_and_marks_the_period_doubling(pd_pair):
    conv, br, _ = pd_pair
    (pd,) = br.events_of("period_doubling")
    fig = plotting.si_frf_figure(br, panels=("dte", "half-orders"))
    ax = fig.axes[0]
    p2 = [ln for ln in ax.get_lines() if _colour(ln) == to_rgba(plotting.PERIOD_COLORS[2]) and len(ln.get_xdata()) > 1]
    assert p2, "the period-2 branch is drawn in its colour"
    (sb,) = br.subbranches
    drawn = np.concatenate([ln.get_xdata() for ln in p2])
    assert np.allclose(np.sort(drawn), np.sort(np.concatenate([sb.columns["rpm"][a:b]
                                                               for a, b, _ in plotting._pieces(sb)])))
    # the doubling marked on the period-one curve, at its rpm and DTE RMS (interpolated)
    sq = _markers(ax, plotting.EVENT_STYLE["period_doubling"].marker)
    rpm_pd = conv.rpm_from_omega(pd.omega)
    assert any(abs(ln.get_xdata()[0] - rpm_pd) < 1e-6 * rpm_pd for ln in sq)
    assert "period doubling" in _legend(fig) and "period 2 (HBM)" in _legend(fig)
    # the half orders: the period-2 curve's order 0.5 drawn, the period-one branch's (0 exactly) not on a log axis
    half = fig.axes[1]
    assert half.get_yscale() == "linear"
    assert any(np.allclose(ln.get_ydata(), sb.columns["dte_o0.5_um"][a:b]) for ln in half.get_lines()
               for a, b, _ in plotting._pieces(sb) if len(ln.get_ydata()) == b - a)


def test_order_panels_in_db_re_1_um_and_1_n(pd_pair):
    _, br, _ = pd_pair
    fig = plotting.si_frf_figure(br, panels=("dte", "orders", "force-orders"), db=True)
    axs = fig.axes[:3]
    assert axs[0].get_ylabel() == "DTE RMS [µm]" and axs[0].get_yscale() == "log"   # not an order panel
    assert axs[1].get_ylabel() == "DTE mesh-order level [dB re 1 µm]" and axs[1].get_yscale() == "linear"
    assert axs[2].get_ylabel() == "mesh-force order level [dB re 1 N]"
    a, b, _ = next(plotting._pieces(br))
    first = [ln for ln in axs[1].get_lines() if len(ln.get_xdata()) == b - a][0]   # order 1, first piece
    assert np.allclose(first.get_ydata(), 20 * np.log10(br.columns["dte_o1_um"][a:b]))
    top = 20 * np.log10(max(np.max(q.columns[f"dte_o{m}_um"]) for q in br.all_branches() for m in range(1, 6)))
    assert axs[1].get_ylim()[0] >= top - plotting.ORDER_RANGE_DB - 1e-9          # the order range in dB
    assert first.get_label() == "order 1"
    f = [ln for ln in axs[2].get_lines() if len(ln.get_xdata()) == b - a][0]
    assert np.allclose(f.get_ydata(), 20 * np.log10(br.columns["force_o1_N"][a:b]))


def test_runup_figure_draws_the_period_two_orders_where_the_run_leaves_period_one(pd_pair):
    _, br, ru = pd_pair
    fig = plotting.runup_figure([ru], br)
    ax = fig.axes[0]
    (sb,) = br.subbranches
    for col, colour in (("dte_o1_um", plotting.PERIOD_COLORS[2]), ("dte_o0.5_um", "C4")):
        lines = [ln for ln in ax.get_lines() if _colour(ln)[:3] == to_rgba(colour)[:3] and len(ln.get_xdata()) > 1]
        assert any(np.allclose(ln.get_ydata(), sb.columns[col][a:b]) for ln in lines
                   for a, b, _ in plotting._pieces(sb) if len(ln.get_ydata()) == b - a), col
    run_half = [ln for ln in ax.get_lines() if ln.get_label() == "run-up, order 0.5"]
    assert len(run_half) == 1 and np.allclose(run_half[0].get_ydata(), ru.half_orders[:, 0])
    labels = _legend(fig)
    assert "HBM period 2, order 0.5" in labels and "HBM period doubling (the run leaves period one)" in labels
    # in dB re 1 µm
    fig = plotting.runup_figure([ru], br, db=True)
    assert fig.axes[0].get_ylabel() == "DTE order 1 level [dB re 1 µm]"
    line = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("run-up 1000 rpm/s")][0]
    assert np.allclose(line.get_ydata(), 20 * np.log10(ru.orders[:, 0]))


def test_campbell_figure_draws_the_orders_f_n_and_the_crossing_speed(pd_pair):
    conv, _, ru = pd_pair
    f_n = conv.scales.omega_n / (2 * np.pi)
    assert ru.f_n_hz == pytest.approx(f_n, rel=1e-12)
    assert ru.rpm_at_fn == pytest.approx(60 * f_n / conv.z_p, rel=1e-12)   # mesh Hz = z_p rpm / 60
    fig = plotting.campbell_figure(ru)
    ax = fig.axes[0]
    lines = ax.get_lines()
    horiz = [ln for ln in lines if len(ln.get_ydata()) == 2 and np.allclose(ln.get_ydata(), f_n)]   # axhline
    assert horiz and "f_n = 1133.9 Hz" in horiz[0].get_label()
    rpm = np.asarray(ru.spectrum_rpm)
    for q in plotting.CAMPBELL_ORDERS:   # each order a line f = q z_p rpm / 60
        assert any(len(ln.get_xdata()) == rpm.size and np.allclose(ln.get_ydata(), q * ru.hz_per_rpm * rpm)
                   for ln in lines), q
    # only order 1 crosses f_n in 7300-7900 rpm: at 60 f_n / z_p
    vert = [ln for ln in lines if len(ln.get_xdata()) == 2 and np.allclose(ln.get_ydata(), [0, 1])]   # axvline
    assert [round(float(ln.get_xdata()[0]), 6) for ln in vert] == [round(ru.rpm_at_fn, 6)]
    assert [t.get_text() for t in ax.texts if t.get_text().startswith("order")] == [f"order 1: {ru.rpm_at_fn:.0f} rpm"]
    assert any(a.get_label() == "<colorbar>" and "dB re 1 µm" in a.get_xlabel() for a in fig.axes)
    assert ax.get_xlabel().startswith("pinion speed [rpm]")
    with pytest.raises(hc.ParameterError, match="orders"):
        plotting.campbell_figure(ru, orders=(0.0,))


def test_study_figure_around_a_gear_pair_in_rpm_and_um(pd_pair):
    """frf_figure(conversion=...) (the study's plot with --gear-pair): every curve, landmark and the zoom
    window in pinion rpm and µm (b x~), mesh Hz on top; the branches themselves unchanged."""
    conv, br, _ = pd_pair
    k_w, k_x = conv.rpm_from_omega(1.0), 1e6 * conv.gear_pair.b
    om, rms = br.omega.copy(), br.rms.copy()
    fig = plotting.frf_figure([br, br], labels=["a", "b"], conversion=conv, zoom=(0.9, 1.0),
                              xlim=(br.omega.min(), br.omega.max()))
    a1, az, a2 = [a for a in fig.axes if a.get_label() != "<colorbar>"][:3]
    assert a1.get_xlabel() == "pinion speed [rpm]" and a1.get_ylabel().startswith("RMS of x - mean [µm]")
    assert a2.get_ylabel().startswith("mean of x [µm]")
    assert a1.get_xlim() == pytest.approx((om.min() * k_w, om.max() * k_w))
    lo, hi = az.get_xlim()
    assert lo <= 0.9 * k_w and hi >= 1.0 * k_w and hi < 1.2 * k_w          # the zoom window in rpm
    a, b, _ = next(plotting._pieces(br))
    assert any(np.allclose(ln.get_xdata(), om[a:b] * k_w) and np.allclose(ln.get_ydata(), rms[a:b] * k_x)
               for ln in a1.get_lines())
    (pd,) = br.events_of("period_doubling")
    assert any(abs(ln.get_xdata()[0] - pd.omega * k_w) < 1e-9 * k_w and abs(ln.get_ydata()[0] - pd.rms * k_x) < 1e-9
               for ln in _markers(a1, plotting.EVENT_STYLE["period_doubling"].marker))
    assert any(ch.get_xlabel() == "mesh frequency [Hz]" for ch in a1.child_axes)
    assert np.array_equal(br.omega, om) and np.array_equal(br.rms, rms)


def test_the_cli_panels_are_the_figure_panels():
    from hbm_core.cli.options import PANELS
    assert PANELS == tuple(plotting.SI_PANELS)
