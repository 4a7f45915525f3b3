"""Every figure a command writes is rendered on the baseline (small ranges) and is a real picture; the
figures carry what an NVH engineer needs to read them (issue 14)."""

import csv
import json
import os
import re

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.cli import main

mpimg = pytest.importorskip("matplotlib.image")
from matplotlib.colors import to_rgba  # noqa: E402

from hbm_core.plotting import figures as plotting  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plotting._plt().close("all")


def assert_real_picture(path, min_size=(700, 450)):
    """A PNG of at least min_size pixels with drawn content: not blank, not a solid block."""
    assert os.path.isfile(path), path
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert w >= min_size[0] and h >= min_size[1], (path, img.shape)
    rgb = img[..., :3]
    ink = np.mean(np.any(rgb < 0.9, axis=-1))          # fraction of non-white pixels
    assert 0.01 < ink < 0.6, (path, ink)
    colours = np.unique((rgb[::3, ::3] * 31).astype(int).reshape(-1, 3), axis=0)
    assert len(colours) >= 20, (path, len(colours))


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("figures")


def test_frf_plot_with_subbranches_and_hz_axis(out):
    d = out / "frf"
    assert main(["frf", "--omega-min", "0.4", "--omega-max", "0.9", "--period-doubling-depth", "1",
                 "--omega-n", "4635", "--out", str(d), "--plot", "-q"]) == 0
    assert_real_picture(d / "frf.png")


def test_sweep_plot(out):
    d = out / "sweep"
    assert main(["sweep", "--omega-min", "0.4", "--omega-max", "0.9", "--points", "6", "--out", str(d),
                 "--plot", "-q"]) == 0
    assert_real_picture(d / "sweep.png")


def test_run_figures(out):
    d = out / "run"
    assert main(["run", "--omega-min", "0.3", "--omega-max", "1.2", "--periods", "20", "--omega-n", "4635",
                 "--out", str(d), "-q"]) == 0
    assert_real_picture(d / "frf.png")
    assert_real_picture(d / "fmu_runs.png")
    text = (d / "summary.md").read_text()
    assert "reached p" not in text and " p = " not in text        # the continuation's parameter is omega
    omegas = [float(line.split("|")[2]) for line in text.splitlines() if line.startswith("| ") and
              line.split("|")[1].strip() in ("fold", "period doubling", "contact loss", "double-sided impact",
                                             "Neimark-Sacker", "contact regained", "coast flank left",
                                             "non-smooth turning point")]
    assert len(omegas) >= 5 and omegas == sorted(omegas)       # landmarks by frequency
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    for line in rows:   # one precision per column: every number of a column has the same decimals
        for cell in line.strip("|").split("|")[1:]:
            cell = cell.strip()
            if re.fullmatch(r"-?\d+\.\d+", cell):
                assert len(cell.split(".")[1]) in (4, 5, 6), line
    rows = list(csv.DictReader(open(d / "fmu_hbm.csv")))
    assert rows[0]["contact"] in ("-1", "0", "1") and rows[-1]["impacts"].isdigit()


def test_simulate_plot(out, fmu_path):
    d = out / "sim"
    assert main(["simulate", fmu_path, "--start", "init=hbm", "--start", "omega=0.6", "--stop-time", "40",
                 "--out", str(d), "-q"]) == 0
    assert_real_picture(d / "simulation.png")
    rows = list(csv.DictReader(open(d / "simulation.csv")))
    assert float(rows[-1]["mesh_force_N"]) != 0.0 and float(rows[-1]["dte_m"]) != 0.0  # SI in both modes
    assert all(r["contact"] in ("-1", "0", "1") and r["impacts"].isdigit() for r in rows)
    assert int(rows[-1]["impacts"]) > 0


def test_bifurcation_plot(out):
    d = out / "bif"
    assert main(["bifurcation", "--omega-min", "0.5", "--omega-max", "0.9", "--points", "5", "--samples", "16",
                 "--max-periods", "600", "--depth", "1", "--out", str(d), "-q"]) == 0
    assert_real_picture(d / "bifurcation.png")


@pytest.mark.parametrize("study", ["fig3", "fig4", "fig5", "fig6", "fig7"])
def test_study_plots(out, study):
    d = out / study
    assert main(["study", study, "--out", str(d), "-q"]) == 0
    assert_real_picture(d / f"{study}.png", (700, 900))


# -- what the figures show ------------------------------------------------------------------------


def _legend_texts(fig):
    return [t.get_text() for lg in fig.legends for t in lg.get_texts()]


def _markers(ax, kinds):
    return [ln for ln in ax.get_lines() if ln.get_marker() in kinds and len(ln.get_xdata()) == 1]


def test_frf_figure_labels_landmarks_and_legend(baseline_branch):
    fig = plotting.frf_figure(baseline_branch, markers=[(0.6, 1.47, 0.24, "hbm", "FMU from HBM"),
                                                        (0.6, 1.47, 0.24, "rest", "FMU from rest")])
    ax1, ax2 = fig.axes[:2]
    assert r"\mathrm{RMS}" in ax1.get_ylabel() and r"\tilde x" in ax1.get_ylabel()
    assert r"\tilde\omega" in ax1.get_xlabel()
    # no legend over the data: one figure legend, below the panels
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    fig.canvas.draw()
    lb = fig.legends[0].get_window_extent()
    for ax in (ax1, ax2):
        assert not lb.overlaps(ax.get_window_extent())
    # the fold at 0.441882 and the double-sided impact at 0.441892 (min x rises back through -1 as omega
    # rises there: "coast flank left", issue 24): two markers, different shape and size, the smaller on top
    near = [ln for ln in _markers(ax1, {"v", "P"}) if abs(ln.get_xdata()[0] - 0.44189) < 1e-4]
    assert {ln.get_marker() for ln in near} == {"v", "P"}
    fold = next(ln for ln in near if ln.get_marker() == "v")
    star = next(ln for ln in near if ln.get_marker() == "P")
    assert fold.get_markersize() > star.get_markersize() and star.get_zorder() > fold.get_zorder()
    # the FMU from rest is drawn inside, on top of, the HBM-start marker
    fmu = [ln for ln in ax1.get_lines() if ln.get_label() in ("FMU from HBM", "FMU from rest")]
    hbm, rest = sorted(fmu, key=lambda ln: ln.get_label())
    assert rest.get_markersize() < hbm.get_markersize() and rest.get_zorder() > hbm.get_zorder()
    assert to_rgba(hbm.get_markerfacecolor())[3] == 0        # open: the dot inside stays visible


def test_frf_figure_names_the_period_one_curve_with_subbranches():
    br = hc.frequency_response(hc.baseline(), 0.45, 0.7, period_doubling_depth=1)
    assert br.subbranches
    texts = _legend_texts(plotting.frf_figure(br))
    assert "period one (HBM)" in texts and "period 2 (HBM)" in texts


def test_study_figure_colours_landmarks_as_their_curve_and_interleaves_dashes():
    brs = [hc.frequency_response(hc.baseline().replace(r_k=v), 0.4, 1.0) for v in (0.5, 1.0)]
    fig = plotting.frf_figure(brs, labels=["0.5", "1"], zoom=(0.4, 1.0), legend_title="r_k")
    assert len(fig.axes) == 3 and "mean" in fig.axes[2].get_title(loc="left")      # (c) the mean
    ax = fig.axes[0]
    for i, br in enumerate(brs):
        colour = to_rgba(f"C{i}")
        for e in br.events:
            m = plotting.EVENT_STYLE[e.kind][0]
            lines = [ln for ln in _markers(ax, {m}) if ln.get_xdata()[0] == e.omega and ln.get_ydata()[0] == e.rms]
            assert any(colour in (to_rgba(ln.get_markeredgecolor()), to_rgba(ln.get_markerfacecolor()))
                       for ln in lines), e      # (curves that share a landmark have a marker each)
    dashed = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() != "-"]
    offsets = {ln._unscaled_dash_pattern[0] for ln in dashed}
    assert len(offsets) == 2        # the unstable curves' dashes are shifted against each other
    assert "$r_{k}$" in fig.legends[0].get_title().get_text()


def test_sweep_figure_markers_by_period_and_direction():
    from hbm_core.timedomain.sweeps import SweepPoint
    pts = [SweepPoint(0.5, d, 1.0, 0.1 * (k + 1), 1.0, 0.5, 1.5, per, 10, [])
           for k, per in enumerate((1, 2, 3, 4, 0)) for d in ("up", "down")]
    fig = plotting.sweep_figure(pts, title="t")
    ax = fig.axes[0]
    shapes = {}
    for ln in ax.get_lines():
        if ln.get_linestyle() in ("None", "none", ""):
            shapes.setdefault(ln.get_marker(), set()).add(ln.get_markersize())
    assert len(shapes) == 5                                   # one shape per period (and non-periodic)
    assert all(len(s) == 2 for s in shapes.values())         # up and down differ in size: both visible
    assert fig._suptitle is not None


def test_fmu_runs_figure_zooms_with_the_flanks_and_contact():
    T = 2 * np.pi / 0.6
    t = np.linspace(0, 30 * T, 3001)
    x = 1.4 * np.cos(0.6 * t) + 0.3
    contact = np.where(x >= 1, 1, np.where(x <= -1, -1, 0))
    imp = np.cumsum(np.r_[0, (np.diff(contact) != 0) & (contact[1:] != 0)])
    run = np.array(list(zip(t, x, contact, imp)), dtype=[("time", "f8"), ("x", "f8"), ("contact", "f8"),
                                                         ("impacts", "f8")])
    fig = plotting.fmu_runs_figure({"hbm": run, "rest": run}, 0.6, title="t", zoom_periods=5)
    zooms = [ax for ax in fig.axes if "last 5 mesh periods" in ax.get_title(loc="left")]
    assert len(zooms) == 2
    for ax in zooms:
        lo, hi = ax.get_xlim()
        assert hi - lo < 6
        levels = {round(ln.get_ydata()[0], 6) for ln in ax.get_lines() if len(set(ln.get_ydata())) == 1}
        assert {1.0, -1.0} <= levels
    contact_axes = [ax for ax in fig.axes if ax.get_ylabel() == "contact"]
    assert len(contact_axes) == 2 and all(list(ax.get_yticks()) == [-1, 0, 1] for ax in contact_axes)


def test_simulation_figure_units_and_integer_contact_ticks():
    t = np.linspace(0, 10, 101)
    res = np.array(list(zip(t, np.cos(t) * 2, np.sign(np.cos(t)).astype(int))),
                   dtype=[("time", "f8"), ("x", "f8"), ("contact", "i8")])
    fig = plotting.simulation_figure(res, physical=False, title="HypoidGearPair.fmu")
    assert list(fig.axes[1].get_yticks()) == [-1, 0, 1]
    assert "dimensionless" in fig.axes[1].get_xlabel()
    assert "[s]" in plotting.simulation_figure(res, physical=True).axes[1].get_xlabel()
    assert fig._suptitle.get_text() == "HypoidGearPair.fmu"


def test_bifurcation_figure_legend_outside_and_points_by_period(tmp_path):
    d = tmp_path / "b"
    assert main(["bifurcation", "--omega-min", "0.5", "--omega-max", "0.7", "--points", "3", "--samples", "8",
                 "--max-periods", "400", "--depth", "1", "--out", str(d), "-q"]) == 0
    doc = json.loads((d / "bifurcation.json").read_text())
    br = hc.frequency_response(hc.baseline(), 0.5, 0.7, period_doubling_depth=1)
    fig = plotting.bifurcation_figure(doc["points"], br)
    texts = _legend_texts(fig)
    assert "HBM stable" in texts and "HBM unstable" in texts
    periods = {p["period"] for p in doc["points"] if p["classification"].startswith("period")}
    for q in periods:
        assert ("time integration: period one" if q == 1 else f"time integration: period {q}") in texts
    assert all(ax.get_legend() is None for ax in fig.axes)


def test_a_windows_segments_are_not_joined_by_a_line():
    """[0.3, 0.45]: the branch leaves the window at 0.45 in contact and comes back on the impacting orbit
    through the fold at 0.4419; the plot must not draw a line between the two pieces."""
    import hbm_core as hc
    from hbm_core.plotting.figures import frf_figure
    br = hc.frequency_response(hc.baseline(), 0.3, 0.45)
    (s0, e0), (s1, e1) = br.stats["segments"]
    fig = frf_figure(br)
    ax = fig.axes[0]
    ends = {(br.omega[e0], br.rms[e0]), (br.omega[s1], br.rms[s1])}
    for line in ax.get_lines():
        pts = set(zip(line.get_xdata(), line.get_ydata()))
        assert not ends <= pts, "a line joins the end of one segment to the start of the next"


def test_simulate_plots_another_fmus_outputs(tmp_path):
    """simulate is a generic FMU runner: an FMU without the gear pair's x and contact is plotted too."""
    from fmu_src.build import build_speed_source
    path, _ = build_speed_source(tmp_path / "ss", validate=False)
    assert main(["simulate", str(path), "--stop-time", "1", "--step", "0.01", "--out", str(tmp_path / "o"),
                 "-q"]) == 0
    assert_real_picture(tmp_path / "o" / "simulation.png")


def test_simulate_in_physical_units_has_a_time_axis_in_seconds(fmu_path, tmp_path):
    import matplotlib.pyplot as plt
    from hbm_core.plotting import figures as plotting
    figs = []
    real = plotting.save
    plotting.save = lambda fig, path: (figs.append(fig.axes[-1].get_xlabel()), real(fig, path))
    try:
        assert main(["simulate", fmu_path, "--start", "units=physical", "--stop-time", "0.002", "--step", "1e-5",
                     "--out", str(tmp_path / "o"), "-q"]) == 0
    finally:
        plotting.save = real
    assert figs == ["time [s]"]


def test_bifurcation_figure_does_not_join_a_windows_segments():
    """[0.55, 0.7]: the period-one branch leaves the window and comes back twice (three segments); the
    diagram's HBM lines must not join one segment's end to the next one's start (false vertical lines at
    the window's edges), as frf_figure does not (draw_branch)."""
    from hbm_core.timedomain.bifurcation import hbm_poincare
    br = hc.frequency_response(hc.baseline(), 0.55, 0.7)
    segments = br.stats["segments"]
    assert len(segments) >= 2
    pc = hbm_poincare(br)
    fig = plotting.bifurcation_figure([], br)
    for ax in fig.axes[:2]:
        lines = [set(zip(ln.get_xdata(), ln.get_ydata())) for ln in ax.get_lines() if len(ln.get_xdata()) > 1]
        drawn = set().union(*lines)
        for (_, e), (s, _) in zip(segments, segments[1:]):
            ends = {(pc[e][0], pc[e][1][0]), (pc[s][0], pc[s][1][0])}
            assert ends <= drawn                               # both pieces are drawn ...
            assert not any(ends <= pts for pts in lines), (e, s)   # ... apart


def test_bifurcation_title_names_each_period_once(tmp_path, monkeypatch):
    """Depth 2 over [0.55, 0.7]: two period-doubling cascades (period 2 and 4 at each end); the title lists
    periods 1, 2 and 4 once each, not 'period 1, 2, 4, 2, 4'."""
    titles = []
    real = plotting.save
    monkeypatch.setattr(plotting, "save", lambda fig, path: (titles.append(fig._suptitle.get_text()),
                                                            real(fig, path)))
    assert main(["bifurcation", "--omega-min", "0.55", "--omega-max", "0.7", "--points", "2", "--samples", "4",
                 "--max-periods", "50", "--depth", "2", "--out", str(tmp_path / "b"), "-q"]) == 0
    assert len(titles) == 1 and titles[0].endswith("over the HBM period 1, 2 and 4 branches"), titles


def test_simulate_title_names_enumeration_items(fmu_path, tmp_path, monkeypatch):
    """--start init=hbm --start units=physical: the title shows the item names, not the Enumeration's
    integers ('init = 3', 'units = 2'); other start values as given."""
    titles = []
    real = plotting.save
    monkeypatch.setattr(plotting, "save", lambda fig, path: (titles.append(fig._suptitle.get_text()),
                                                            real(fig, path)))
    assert main(["simulate", fmu_path, "--start", "init=hbm", "--start", "units=physical", "--start",
                 "hbm_index=1", "--stop-time", "0.002", "--step", "1e-5", "--out", str(tmp_path / "o"), "-q"]) == 0
    assert titles == [f"{os.path.basename(fmu_path)}: init = hbm, units = physical, hbm_index = 1"], titles


def _tick_texts(fig):
    """(axis label, tick label) of every labelled tick of every axis, secondary axes too, and the
    axes' offset texts ('1e-5+1.175'); axes with fixed labels ('coast', 'drive') left out."""
    from matplotlib.ticker import FixedFormatter, FuncFormatter
    fig.canvas.draw()
    out = []
    for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
        for axis in (ax.xaxis, ax.yaxis):
            if isinstance(axis.get_major_formatter(), (FixedFormatter, FuncFormatter)):
                continue
            name = axis.get_label_text()
            out += [(name, t.get_text()) for t in axis.get_ticklabels(which="both") if t.get_text()]
            if axis.get_offset_text().get_text():
                out.append((name, "offset " + axis.get_offset_text().get_text()))
    return out


def _assert_plain_decimals(fig):
    texts = _tick_texts(fig)
    assert texts
    bad = [t for t in texts if not re.fullmatch(r"[-\u2212]?\d+(\.\d+)?", t[1])]
    assert not bad, bad


@pytest.mark.parametrize("window", [(1.0, 1.05), (0.01, 0.1), (0.3, 1.2)])
def test_tick_labels_are_plain_decimals(window):
    """Narrow windows: no '5.575x10^-1' on the RMS (log) axis, no offset '1e-5+1.175' on the mean axis, the
    Hz axis plain too; a wide window's log axis labels its decades 0.1, 1 (not 10^-1, 10^0)."""
    br = hc.frequency_response(hc.baseline(), *window)
    _assert_plain_decimals(plotting.frf_figure(br, omega_n=4635))
    _assert_plain_decimals(plotting.frf_figure(br, zoom=window))
    if window == (0.3, 1.2):
        labels = {t for _, t in _tick_texts(plotting.frf_figure(br))}
        assert {"0.1", "1"} <= labels


def test_tick_labels_are_plain_decimals_in_sweep_bifurcation_and_fmu_figures():
    from hbm_core.timedomain.sweeps import SweepPoint
    pts = [SweepPoint(w, d, 1.0, r, 1.0, 0.5, 1.5, 1, 10, []) for w, r in ((0.6, 0.6), (0.62, 2.0))
           for d in ("up", "down")]
    _assert_plain_decimals(plotting.sweep_figure(pts))                  # it labelled 6x10^-1 and 2x10^0
    diag = [{"omega": w, "direction": d, "period": 1, "classification": "period-1", "poincare": [1.2]}
            for w in (1.0, 1.0 + 1e-6) for d in ("up", "down")]          # omega: an offset '+1'
    _assert_plain_decimals(plotting.bifurcation_figure(diag))
    t = 1000.0 + np.linspace(0, 2e-3, 201)                            # an offset '+1e3'
    res = np.array(list(zip(t, 1e-6 * np.cos(t) + 1.0, np.zeros(201))),
                   dtype=[("time", "f8"), ("x", "f8"), ("contact", "f8")])
    _assert_plain_decimals(plotting.simulation_figure(res, physical=True))
    T = 2 * np.pi / 0.6
    tt = np.linspace(1e6 * T, (1e6 + 12) * T, 1201)                  # the zoom: an offset '+1e6'
    run = np.array(list(zip(tt, 1.0 + 1e-6 * np.cos(0.6 * tt), np.ones(1201), np.zeros(1201))),
                   dtype=[("time", "f8"), ("x", "f8"), ("contact", "f8"), ("impacts", "f8")])
    _assert_plain_decimals(plotting.fmu_runs_figure({"hbm": run}, 0.6, zoom_periods=5))
