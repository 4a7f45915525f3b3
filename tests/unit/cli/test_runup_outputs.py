"""hbm-core runup's files and figure: runup.json has a provenance key and runup.csv a sidecar (with the gear
pair's fields), both the same bytes again apart from the time stamps; the waterfall is in dB re 1 µm with a
colour bar and without its 0 Hz row, and no label says "um"."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.cli import main
from hbm_core.results import provenance

ARGV = ["runup", "--gear-pair", "light-load", "--rpm", "4000", "4300", "--rate", "5000", "--no-hbm",
        "--direction", "up", "--orders", "2", "-q"]


def _stable(doc):
    doc = dict(doc)
    doc["provenance"] = provenance.stable_part(doc["provenance"])
    return json.dumps(doc, sort_keys=True)


def test_runup_files_hold_provenance_and_repeat(tmp_path):
    out = tmp_path / "o"
    docs = []
    for _ in range(2):
        assert main(ARGV + ["--out", str(out)]) == 0
        docs.append({n: json.loads((out / n).read_text()) for n in ("runup.json", "runup.csv.provenance.json")}
                    | {"csv": (out / "runup.csv").read_text()})
    doc, side = docs[0]["runup.json"], docs[0]["runup.csv.provenance.json"]
    rec = doc["provenance"]
    assert rec["command"][:2] == ["hbm-core", "runup"] and rec["call"].startswith("run_up(")
    s = rec["settings"]
    assert s["rate"] == 5000.0 and s["orders"] == 2 and s["window"] == 8 and s["settle_periods"] == 300
    assert s["block"] == 1024 and s["rtol"] == 1e-8 and "hbm" not in s
    assert side["file"] == "runup.csv" and side["provenance"] == rec
    assert side["inputs"]["physical"]["gear_pair"] == hc.gear_pair_preset("light-load").to_dict()
    assert side["inputs"]["params"] == hc.gear_pair_preset("light-load").dimensionless().params.to_dict()
    assert docs[0]["csv"] == docs[1]["csv"]
    head = docs[0]["csv"].splitlines()[0].split(",")
    assert head == ["direction", "rpm", "mesh_hz", "dte_o1_um", "dte_o2_um", "dte_o0.5_um", "dte_o1.5_um"]
    assert len(doc["runs"][0]["half_orders_um"]) == len(doc["runs"][0]["rpm"])
    f_n = hc.gear_pair_preset("light-load").dimensionless().scales.omega_n / (2 * np.pi)
    assert doc["f_n_hz"] == pytest.approx(f_n, rel=1e-12)
    for name in ("runup.json", "runup.csv.provenance.json"):
        assert _stable(docs[0][name]) == _stable(docs[1][name]), name


def test_the_runup_figure_waterfall_in_db_re_1_um_with_a_colour_bar():
    from hbm_core.plotting import figures
    conv = hc.gear_pair_preset("light-load").dimensionless()
    lo, hi = conv.omega_from_rpm(4000.0), conv.omega_from_rpm(4600.0)
    from hbm_core.timedomain.runup import rate_from_rpm_per_s
    r = hc.run_up(conv.params, lo, hi, rate_from_rpm_per_s(5000.0, conv), settle_periods=50, block=256)
    si = r.in_si(conv, 5000.0)
    fig = figures.runup_figure([si], None, title="t")
    try:
        bars = [a for a in fig.axes if a.get_label() == "<colorbar>"]
        assert len(bars) == 1 and bars[0].get_xlabel() == "DTE amplitude [dB re 1 µm]"
        water = [a for a in fig.axes if a.collections and a.get_ylabel() == "frequency [Hz]"][0]
        mesh = water.collections[0]
        lo_db, hi_db = mesh.get_clim()
        assert hi_db == pytest.approx(20 * np.log10(si.spectrum[:, 1:].max())) and hi_db - lo_db == 80.0
        assert mesh.get_array().size == si.spectrum.shape[0] * (si.spectrum.shape[1] - 1)   # no 0 Hz row
        assert mesh.get_coordinates()[..., 1].min() > 0.0
        texts = [fig._suptitle.get_text()] + [t for a in fig.axes for t in (a.get_xlabel(), a.get_ylabel())]
        texts += [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
        assert "DTE order 1 amplitude [µm]" in texts and not any(" um" in t or "[um]" in t for t in texts)
        assert not any("HBM" in t for t in texts)       # no HBM legend entries without the HBM
    finally:
        figures._plt().close(fig)


@pytest.mark.slow   # 4.7 s at load 6 (an HBM with its period-2 branch and a run)
def test_runup_names_the_period_doubling_and_tracks_order_one_half(tmp_path, capsys):
    """The light-load pair at 10 N m, run up through its period doubling (7063 rpm): the output names the
    HBM's doubling in rpm and the run's largest order 0.5; runup.csv's order 0.5 is ~0 before the doubling
    and large where the run has left period one."""
    import csv
    import warnings
    from hbm_core.model import physical as ph
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ph.PhysicalWarning)
        gp = ph.GearPair(**(ph.light_load().to_dict() | {"T_p": 10.0}))
    pair = tmp_path / "pair.toml"
    pair.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    out = tmp_path / "o"
    assert main(["runup", "--gear-pair", str(pair), "--rpm", "6900", "7700", "--rate", "4000", "--direction", "up",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "HBM period doubling (the motion leaves period one: order 0.5) at 7063.3 rpm" in text
    assert "run-up: largest order 0.5" in text
    with open(out / "runup.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    before = [float(r["dte_o0.5_um"]) for r in rows if float(r["rpm"]) < 7000.0]
    after = [float(r["dte_o0.5_um"]) for r in rows if float(r["rpm"]) > 7600.0]
    assert before and after and max(before) < 1e-3 * float(rows[0]["dte_o1_um"]) and min(after) > 1.0
