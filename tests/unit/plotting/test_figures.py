"""Every figure a command writes is rendered on the baseline (small ranges) and is a real picture; the
figures carry what an NVH engineer needs to read them."""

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


@pytest.mark.slow
def test_frf_plot_with_subbranches_and_hz_axis(out):
    d = out / "frf"
    assert main(["frf", "--omega-min", "0.4", "--omega-max", "0.9", "--period-doubling-depth", "1",
                 "--omega-n", "4635", "--out", str(d), "--plot", "-q"]) == 0
    assert_real_picture(d / "frf.png")


@pytest.mark.slow
def test_sweep_plot(out):
    d = out / "sweep"
    assert main(["sweep", "--omega-min", "0.4", "--omega-max", "0.9", "--points", "6", "--out", str(d),
                 "--plot", "-q"]) == 0
    assert_real_picture(d / "sweep.png")


@pytest.mark.slow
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


@pytest.mark.slow
def test_bifurcation_plot(out):
    d = out / "bif"
    assert main(["bifurcation", "--omega-min", "0.5", "--omega-max", "0.9", "--points", "5", "--samples", "16",
                 "--max-periods", "600", "--depth", "1", "--out", str(d), "-q"]) == 0
    assert_real_picture(d / "bifurcation.png")


@pytest.mark.parametrize("study", ["fig3", "fig4", "fig5", "fig6", "fig7"])
@pytest.mark.slow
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
    # rises there: "coast flank left"): two markers, different shape and size, the smaller on top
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


@pytest.mark.slow
def test_frf_figure_names_the_period_one_curve_with_subbranches():
    br = hc.frequency_response(hc.baseline(), 0.45, 0.7, period_doubling_depth=1)
    assert br.subbranches
    texts = _legend_texts(plotting.frf_figure(br))
    assert "period one (HBM)" in texts and "period 2 (HBM)" in texts


@pytest.mark.slow
def test_study_figure_colours_landmarks_as_their_curve_and_gives_each_curve_its_dashes():
    brs = [hc.frequency_response(hc.baseline().replace(r_k=v), 0.4, 1.0) for v in (0.5, 1.0)]
    fig = plotting.frf_figure(brs, labels=["0.5", "1"], zoom=(0.4, 1.0), legend_title="r_k")
    assert len(fig.axes) == 3 and "mean" in fig.axes[2].get_title(loc="left")      # (c) the mean
    ax = fig.axes[0]
    for i, br in enumerate(brs):
        colour = to_rgba(f"C{i}")
        for e in br.events:
            m = plotting.EVENT_STYLE[e.kind].marker
            lines = [ln for ln in _markers(ax, {m}) if ln.get_xdata()[0] == e.omega and ln.get_ydata()[0] == e.rms]
            assert any(colour in (to_rgba(ln.get_markeredgecolor()), to_rgba(ln.get_markerfacecolor()))
                       for ln in lines), e      # (curves that share a landmark have a marker each)
    dashed = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() != "-"]
    patterns = {tuple(ln._unscaled_dash_pattern[1]) for ln in dashed}
    assert len(patterns) == 2       # each curve's unstable stretches in a dash pattern of its own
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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
@pytest.mark.slow
def test_tick_labels_are_plain_decimals(window):
    """Narrow windows: no '5.575x10^-1' on the RMS (log) axis, no offset '1e-5+1.175' on the mean axis, the
    Hz axis plain too; a wide window's log axis labels its decades 0.1, 1 (not 10^-1, 10^0)."""
    br = hc.frequency_response(hc.baseline(), *window)
    _assert_plain_decimals(plotting.frf_figure(br, omega_n=4635))
    _assert_plain_decimals(plotting.frf_figure(br, zoom=window))
    if window == (0.3, 1.2):
        labels = {t for _, t in _tick_texts(plotting.frf_figure(br))}
        assert {"0.1", "1"} <= labels


@pytest.mark.slow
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


# -- what the figures draw: unstable stretches, panel limits, long runs, markers -----------------------------


@pytest.fixture(scope="module")
def rk_branches():
    """Fig. 7's outer curves: r_k = 4 has its upper fold at 1.17, beyond the study's zoom (0.4, 1.0)."""
    return [hc.frequency_response(hc.baseline().replace(r_k=v), 0.2, 2.5) for v in (0.25, 4.0)]


def _unstable_runs(br):
    """[first, last] point indices of each contiguous unstable stretch within each of the branch's segments
    (written out here, independent of the plotting code)."""
    runs = []
    for s0, s1 in (br.stats or {}).get("segments") or [[0, len(br.omega) - 1]]:
        k = s0
        while k <= s1:
            if br.stable[k]:
                k += 1
                continue
            j = k
            while j + 1 <= s1 and not br.stable[j + 1]:
                j += 1
            runs.append((k, j))
            k = j + 1
    return runs


def test_study_figure_draws_each_unstable_stretch_as_one_line_in_distinct_styles(rk_branches):
    """One Line2D per contiguous unstable stretch (its dash pattern runs on along the stretch, not
    restarted per piece), in the curve's colour; the curves in distinct colours and dash patterns, dashes
    with white gaps (coinciding curves: the top one shows, not stripes of every colour)."""
    fig = plotting.frf_figure(rk_branches, labels=["0.25", "4"], zoom=(0.4, 1.0), legend_title="r_k")
    ax = fig.axes[0]
    styles = set()
    for i, br in enumerate(rk_branches):
        colour = to_rgba(f"C{i}")
        dashed = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() != "-"
                  and to_rgba(ln.get_color()) == colour]
        runs = _unstable_runs(br)
        assert len(runs) >= 3 and len(dashed) == len(runs), (len(dashed), runs)
        for a, b in runs:
            pts = set(zip(br.omega[a:b + 1], br.rms[a:b + 1]))
            assert sum(pts <= set(zip(ln.get_xdata(), ln.get_ydata())) for ln in dashed) == 1, (a, b)
        assert all(to_rgba(ln.get_gapcolor()) == to_rgba("white") for ln in dashed)
        solid = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() == "-"
                 and to_rgba(ln.get_color()) == colour]
        assert solid and all(ln.get_zorder() > max(d.get_zorder() for d in dashed) for ln in solid)
        styles.add((colour, tuple(dashed[0]._unscaled_dash_pattern[1])))
    assert len({c for c, _ in styles}) == 2 and len({d for _, d in styles}) == 2


def test_enlarged_panel_contains_every_fold_of_the_curves(rk_branches):
    """The (b) panel's limits come from the data: every fold marker of the curves drawn in it lies
    inside its x and y limits (r_k = 4's fold at 1.17 was cut off by the fixed 0.4-1.0)."""
    fig = plotting.frf_figure(rk_branches, labels=["0.25", "4"], zoom=(0.4, 1.0), legend_title="r_k")
    axz = fig.axes[1]
    assert "enlarged" in axz.get_title(loc="left")
    (x0, x1), (y0, y1) = axz.get_xlim(), axz.get_ylim()
    folds = [e for br in rk_branches for b in br.all_branches() for e in b.events if e.type == "fold"]
    assert max(e.omega for e in folds) > 1.1
    for e in folds:
        assert x0 < e.omega < x1 and y0 < e.rms < y1, (e.omega, e.rms, (x0, x1), (y0, y1))
    drawn = {(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in _markers(axz, {"v"})}
    assert {(e.omega, e.rms) for e in folds} <= drawn
    assert x0 <= 0.4 and abs(x0 - 0.4) < 0.05                      # still the primary resonance, enlarged


def _run(periods, omega=0.6, per_period=100):
    T = 2 * np.pi / omega
    t = np.linspace(0, periods * T, periods * per_period + 1)
    x = (0.2 + 1.3 * (1 - np.exp(-t / (30 * T)))) * np.cos(omega * t) + 0.4
    contact = np.where(x >= 1, 1, np.where(x <= -1, -1, 0))
    imp = np.cumsum(np.r_[0, (np.diff(contact) != 0) & (contact[1:] != 0)])
    return np.array(list(zip(t, x, contact, imp)), dtype=[("time", "f8"), ("x", "f8"), ("contact", "f8"),
                                                        ("impacts", "f8")])


def test_fmu_runs_figure_draws_a_long_run_as_its_envelope_per_period():
    """150 periods at 100 samples each are no solid 'barcode': the whole-run panel draws each mesh
    period's max and min of x (lines and the band between), not the 15001 samples; the enlarged panel keeps
    the last periods at full resolution."""
    run = _run(150)
    fig = plotting.fmu_runs_figure({"hbm": run}, 0.6, zoom_periods=5)
    full = next(ax for ax in fig.axes if "impacts in all" in ax.get_title(loc="left"))
    zoom = next(ax for ax in fig.axes if "last 5 mesh periods" in ax.get_title(loc="left"))
    lines = [ln for ln in full.get_lines() if len(ln.get_xdata()) > 2]
    assert lines and all(len(ln.get_xdata()) <= 151 for ln in lines)   # (per period, and the end)
    x = run["x"][:-1].reshape(150, 100)
    ys = [np.asarray(ln.get_ydata()) for ln in lines]
    assert any(y.shape == (150,) and np.allclose(y, x.max(axis=1)) for y in ys)
    assert any(y.shape == (150,) and np.allclose(y, x.min(axis=1)) for y in ys)
    assert full.collections                                            # the band between them
    assert "max and min" in full.get_title(loc="left")
    dots = [ln for ln in full.get_lines() if ln.get_marker() == "."]      # and x once per period
    assert len(dots) == 1 and np.allclose(dots[0].get_ydata(), run["x"][::100])
    assert max(len(ln.get_xdata()) for ln in zoom.get_lines()) >= 5 * 100
    short = plotting.fmu_runs_figure({"hbm": _run(12)}, 0.6, zoom_periods=5)   # short runs: every sample
    full = next(ax for ax in short.axes if "impacts in all" in ax.get_title(loc="left"))
    assert max(len(ln.get_xdata()) for ln in full.get_lines()) == 12 * 100 + 1


def _diagram_points():
    pts = []
    for d in ("up", "down"):
        for k, (cls, per, n) in enumerate((("period-1", 1, 1), ("period-2", 2, 2), ("period-3", 3, 3),
                                           ("period-4", 4, 4), ("period-6", 6, 6), ("chaotic", 0, 16),
                                           ("non-periodic", 0, 16))):
            w = 0.5 + 0.03 * k
            pts.append({"omega": w, "direction": d, "period": per, "classification": cls,
                        "lyapunov": 0.05 if cls == "chaotic" else -0.01 * (k + 1),
                        "poincare": list(np.linspace(0.2, 1.4, n) + (0.01 if d == "up" else 0.0))})
    return pts


@pytest.mark.slow
def test_bifurcation_figure_separates_time_integration_and_hbm_colours_and_shows_lyapunov():
    """Time-integration markers in colours none of the HBM lines has; period 6 and 'not periodic,
    not chaotic' markers large enough to see, each class explained in the legend; a panel of the largest
    Lyapunov exponent against omega, every point's exponent drawn."""
    pts = _diagram_points()
    br = hc.frequency_response(hc.baseline(), 0.5, 0.7, period_doubling_depth=1)
    assert br.subbranches
    fig = plotting.bifurcation_figure(pts, br)
    assert len(fig.axes) == 3
    marker_colours, hbm_colours = set(), set()
    for ax in fig.axes[:2]:
        for ln in ax.get_lines():
            if ln.get_linestyle() in ("None", "none", ""):
                marker_colours.add(to_rgba(ln.get_markerfacecolor()))
                assert ln.get_markersize() >= 2.0
            elif len(ln.get_xdata()) > 2:
                hbm_colours.add(to_rgba(ln.get_color()))
    assert len(hbm_colours) >= 2 and len(marker_colours) == 7
    assert not marker_colours & hbm_colours
    rare = [ln for ax in fig.axes[:2] for ln in ax.get_lines() if ln.get_marker() in ("p", "X")]
    assert len(rare) == 4 and all(ln.get_markersize() >= 6 for ln in rare)    # period 6, non-periodic
    texts = _legend_texts(fig)
    for name in ("period one", "period 2", "period 3", "period 4", "period 6"):
        assert f"time integration: {name}" in texts
    chaotic = next(t for t in texts if t.startswith("time integration: chaotic"))
    other = next(t for t in texts if t.startswith("time integration: not periodic, not chaotic"))
    assert "Lyapunov exponent > 0" in chaotic and "Lyapunov exponent <= 0" in other
    lyap = fig.axes[2]
    assert "Lyapunov" in lyap.get_ylabel() and "Lyapunov" in lyap.get_title(loc="left")
    drawn = {(round(float(ln.get_xdata()[0]), 9), round(float(ln.get_ydata()[0]), 9), ln.get_markerfacecolor()
              == "white") for ln in lyap.get_lines() if len(ln.get_xdata()) == 1}
    want = {(round(p["omega"], 9), round(p["lyapunov"], 9), p["direction"] == "down") for p in pts}
    assert want <= drawn
    assert any(np.all(np.asarray(ln.get_ydata()) == 0.0) for ln in lyap.get_lines())   # the zero line


def test_driveline_figure_panels_units_torques_apart_and_the_jump_annotated():
    """docs/driveline.md's figure: a title and panel letters, x in µm, the pinion's and the gear's
    torque each on its own axis in its own colour and not hairline-thin, legend texts that read, and the
    jump (the amplitude falling for good at 0.44 s) found and annotated."""
    from matplotlib.text import Annotation
    t = np.arange(6000) * 1e-4
    speed = np.interp(t, [0.05, 0.55], [174.0, 188.0])
    tq = np.where(t < 0.44, 190.0, 45.0) * np.sin(2 * np.pi * 290 * t) + 10.9
    x = np.where(t < 0.44, 75e-6, 30e-6) * np.sin(2 * np.pi * 290 * t + 0.3)
    fig = plotting.driveline_figure(t, speed, tq, 4.3 * tq, x, fold_speed=182.2, title="a speed ramp")
    assert fig._suptitle.get_text() == "a speed ramp"
    axs = fig.axes
    assert [ax.get_title(loc="left")[:3] for ax in axs] == ["(a)", "(b)", "(c)", "(d)"]
    assert "µm" in axs[3].get_ylabel() and "um" not in axs[3].get_ylabel().replace("µm", "")
    longest = lambda ax: max(ax.get_lines(), key=lambda ln: len(ln.get_xdata()))
    np.testing.assert_allclose(longest(axs[3]).get_ydata(), x * 1e6)
    np.testing.assert_allclose(longest(axs[0]).get_ydata(), speed * 30 / np.pi)
    pin, gear = longest(axs[1]), longest(axs[2])
    np.testing.assert_allclose(pin.get_ydata(), tq)
    np.testing.assert_allclose(gear.get_ydata(), 4.3 * tq)
    assert to_rgba(pin.get_color()) != to_rgba(gear.get_color())
    assert min(pin.get_linewidth(), gear.get_linewidth()) >= 0.6
    assert "pinion" in axs[1].get_title(loc="left") and "gear" in axs[2].get_title(loc="left")
    texts = [t.get_text() for ax in axs if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any("fold" in s and "1740 rpm" in s for s in texts) and not any("lambda" in s for s in texts)
    notes = [c for c in axs[0].get_children() if isinstance(c, Annotation)]
    assert len(notes) == 1 and "jump" in notes[0].get_text() and "0.44 s" in notes[0].get_text()
    assert abs(notes[0].xy[0] - 0.44) < 0.01
    for ax in axs:   # the jump's line in every panel
        assert any(len(set(ln.get_xdata())) == 1 and abs(ln.get_xdata()[0] - 0.44) < 0.01 for ln in ax.get_lines())
    assert plotting.find_jump(t, np.sin(2 * np.pi * 290 * t)) is None      # no jump: none annotated
