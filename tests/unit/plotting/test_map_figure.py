"""The rpm x torque colour map (plotting.mapfig.map_figure): what it draws, checked on its artists."""

from __future__ import annotations

import numpy as np
import pytest

from hbm_core.plotting.mapfig import MAP_LINES, NO_STABLE_COLOUR, map_figure
from hbm_core.results.branch import LANDMARK_KINDS

pytest.importorskip("matplotlib")


def _landmarks(rows):
    cols = ("torque_Nm", "branch", "type", "kind", "rpm")
    return {c: np.array([r[i] for r in rows]) for i, c in enumerate(cols)}


def test_the_colour_map_its_landmark_lines_and_the_blank_where_nothing_is_stable():
    import matplotlib.colors as mcolors
    from matplotlib.collections import QuadMesh
    rpm = np.linspace(1000.0, 5000.0, 9)
    T = np.array([10.0, 20.0, 30.0])
    z = np.tile(np.linspace(1.0, 9.0, 9), (3, 1))
    z[0, 6:] = np.nan                                         # between period doublings at 10 N m
    lm = _landmarks([(10.0, 0, "fold", "fold", 2000.0), (10.0, 0, "fold", "fold", 2600.0),
                     (20.0, 0, "fold", "fold", 2500.0), (20.0, 0, "fold", "fold", 3000.0),
                     (30.0, 0, "fold", "fold_nonsmooth", 3100.0), (30.0, 0, "fold", "fold", 3300.0),
                     (10.0, 0, "contact_loss", "contact_loss", 2300.0),
                     (20.0, 0, "contact_loss", "contact_loss", 2800.0),
                     (20.0, 0, "contact_loss", "contact_regained", 4500.0),   # appears at 20: not joined to 10
                     (30.0, 0, "contact_loss", "contact_loss", 3200.0),
                     (30.0, 0, "contact_loss", "contact_regained", 4200.0),
                     (10.0, 0, "period_doubling", "period_doubling", 3900.0)])
    fig = map_figure(rpm, T, z, lm, "RMS of DTE - its mean [µm]", title="pair: dte_rms_um", z_p=9)
    ax = fig.axes[0]
    mesh = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(mesh) == 1
    arr = mesh[0].get_array()
    assert arr.shape == (3, 9) and arr.mask[0, 6:].all() and not arr.mask[1:].any()
    assert mcolors.to_hex(mesh[0].get_cmap().get_bad()) == mcolors.to_hex(NO_STABLE_COLOUR)
    cbar = [a for a in fig.axes if a.get_ylabel() == "RMS of DTE - its mean [µm]"]
    assert len(cbar) == 1
    assert mesh[0].get_clim() == (1.0, 9.0)
    # lines: the k-th landmark of a torque joined to the k-th of the next where the counts agree
    segs = {typ: sorted((tuple(l.get_xdata()), tuple(l.get_ydata())) for l in ax.lines
                        if l.get_linestyle() == "-" and mcolors.to_hex(l.get_color()) == mcolors.to_hex(c))
            for typ, c in MAP_LINES.items()}
    assert segs["fold"] == [((2000.0, 2500.0), (10.0, 20.0)), ((2500.0, 3100.0), (20.0, 30.0)),
                            ((2600.0, 3000.0), (10.0, 20.0)), ((3000.0, 3300.0), (20.0, 30.0))]
    assert segs["contact_loss"] == [((2800.0, 3200.0), (20.0, 30.0)), ((4500.0, 4200.0), (20.0, 30.0))]
    assert segs["period_doubling"] == []
    # markers: each landmark at its (rpm, torque), in its kind's marker, and the legend names each kind
    marks = {l.get_label(): l for l in ax.lines if l.get_linestyle() in ("None", "none", "")}
    assert marks["contact regained (min x = 1)"].get_marker() == LANDMARK_KINDS["contact_regained"].marker
    assert list(marks["period doubling"].get_xdata()) == [3900.0] and list(marks["period doubling"].get_ydata()) == [10.0]
    assert sorted(marks["fold"].get_xdata()) == [2000.0, 2500.0, 2600.0, 3000.0, 3300.0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["fold", "non-smooth turning point (grazing corner)", "contact loss (min x = 1)",
                      "contact regained (min x = 1)", "period doubling", "no stable period-one solution"]
    assert ax.get_xlabel() == "pinion speed [rpm]" and ax.get_ylabel() == "pinion torque T_p [N m]"
    assert ax.get_xlim() == (1000.0, 5000.0)
    # torque cells centred on the torques; a mesh-Hz axis on top (z_p = 9: 1000 rpm = 150 Hz)
    assert ax.get_ylim() == (5.0, 35.0)
    top = [c for c in ax.child_axes if c.get_xlabel() == "mesh frequency [Hz]"]
    assert len(top) == 1
    assert ax.get_title() == "pair: dte_rms_um"


def test_one_torque_is_one_band_and_no_landmarks_no_legend():
    rpm = np.linspace(1000.0, 2000.0, 5)
    fig = map_figure(rpm, np.array([250.0]), np.ones((1, 5)), _landmarks([]), "dynamic factor [1]")
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert lo < 250.0 < hi
    assert ax.get_legend() is None and not ax.lines
