"""rpm x torque maps (hbm_core.studies.maps): the map at a torque is the frequency response at that torque,
the torque enters as Eq. (31a) says it must, and an interrupted map resumes from the torques it finished."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.nvh import SIColumns
from hbm_core.model.physical import gear_pair_with
from hbm_core.studies import maps

RPM = (3000.0, 7000.0)
TORQUES = (10.0, 40.0)


@pytest.fixture(scope="module")
def pair():
    return hc.gear_pair_preset("light-load")


@pytest.fixture(scope="module")
def made(pair, tmp_path_factory):
    out = tmp_path_factory.mktemp("map")
    return out, hc.rpm_torque_map(pair, RPM, TORQUES, 2, out=out)


def _frf_by_hand(pair, T):
    """The frequency response at torque T of a pair built from the fields by hand (not through at_torque)."""
    conv = gear_pair_with(pair.to_dict(), {"T_p": T}).dimensionless()
    br = hc.frequency_response(conv.params, conv.omega_from_rpm(RPM[0]), conv.omega_from_rpm(RPM[1]),
                               record=SIColumns(conv))
    return br, conv


def test_the_map_at_one_torque_is_the_frequency_response_at_that_torque(pair, made):
    _, m = made
    assert m.success and m.torques.tolist() == list(TORQUES)
    rows = list(csv.reader(io.StringIO(m.to_csv())))
    for T in TORQUES:
        br, conv = _frf_by_hand(pair, T)
        want = list(csv.reader(io.StringIO(br.to_csv())))
        assert rows[0] == ["torque_Nm"] + want[0]
        mine = [r[1:] for r in rows[1:] if float(r[0]) == T]
        assert mine == want[1:]                       # every point, every column, to the last digit
        sel = m.table["torque_Nm"] == T
        assert np.array_equal(m.table["dte_rms_um"][sel], br.columns["dte_rms_um"])
        assert np.array_equal(m.table["stable"][sel], br.stable.astype(int))
        lm = m.landmarks
        ev = sorted((e for e in br.events if e.type in maps.MAP_LANDMARKS), key=lambda e: e.omega)
        at = lm["torque_Nm"] == T
        assert lm["type"][at].tolist() == [e.type for e in ev]
        assert np.allclose(lm["rpm"][at], [conv.rpm_from_omega(e.omega) for e in ev], rtol=1e-14)
    # the light pair at 10 N m loses contact and folds inside the window: the map has landmarks to draw
    assert {"fold", "contact_loss"} <= set(m.landmarks["type"][m.landmarks["torque_Nm"] == 10.0])


def test_without_contact_loss_the_response_scales_with_the_torque():
    """Eq. (31a) without contact loss is linear in (x~, T~p): with mesh-stiffness variation as the only
    excitation (no TE), doubling T_p doubles the DTE and leaves the dynamic factor as it is. The window's
    ends are points of every branch, at the same omega~ (omega_n does not depend on T_p)."""
    d = hc.gear_pair_preset("light-load").to_dict()
    d.pop("te")
    gp = hc.GearPair(**d)
    m = hc.rpm_torque_map(gp, (2000.0, 9000.0), (200.0, 400.0), 2)
    assert m.success and not len(m.landmarks["type"])
    assert set(m.table["contact"]) == {"none"}
    t = m.table
    for rpm in (2000.0, 9000.0):
        a = (t["torque_Nm"] == 200.0) & np.isclose(t["rpm"], rpm, rtol=1e-12)
        b = (t["torque_Nm"] == 400.0) & np.isclose(t["rpm"], rpm, rtol=1e-12)
        assert a.sum() == b.sum() == 1
        assert t["dte_rms_um"][b][0] == pytest.approx(2.0 * t["dte_rms_um"][a][0], rel=1e-8)
        assert t["force_o1_N"][b][0] == pytest.approx(2.0 * t["force_o1_N"][a][0], rel=1e-8)
        assert t["dynamic_factor"][b][0] == pytest.approx(t["dynamic_factor"][a][0], rel=1e-8)
    assert t["dte_rms_um"][t["torque_Nm"] == 200.0].max() > 1e-3   # a response, not zeros


def test_a_second_call_reuses_the_finished_torques_and_recomputes_a_damaged_one(pair, made, tmp_path):
    out, m = made
    again = hc.rpm_torque_map(pair, RPM, TORQUES, 2, out=out)
    assert [r["reused"] for r in again.records] == [True, True]
    assert again.to_csv() == m.to_csv() and again.landmarks_to_csv() == m.landmarks_to_csv()
    # a torque file cut short (a machine that died while writing, or an edit) is reported and recomputed
    import shutil
    copy = tmp_path / "m"
    shutil.copytree(out, copy)
    f = copy / "torques" / maps._cache_name(40.0)
    f.write_text(f.read_text()[:100])
    heard = []
    third = hc.rpm_torque_map(pair, RPM, TORQUES, 2, out=copy, notify=heard.append)
    assert [r["reused"] for r in third.records] == [True, False]
    assert len(heard) == 1 and "is damaged" in heard[0] and "T_40.0.json" in heard[0]
    assert third.to_csv() == m.to_csv()
    assert json.loads(f.read_text())["status"] == "ok"   # saved again, whole
    # other settings (the rpm window) are not reused
    other = hc.rpm_torque_map(pair, (3000.0, 6000.0), TORQUES, 2, out=copy)
    assert [r["reused"] for r in other.records] == [False, False]


def test_the_grid_takes_the_largest_stable_solution_and_none_where_none_is_stable(made):
    _, m = made
    rpm, T, z = m.grid("dte_rms_um", n_rpm=401)
    assert z.shape == (2, 401) and rpm[0] == RPM[0] and rpm[-1] == RPM[1]
    for k, br in enumerate(m.branches):   # point by point, plainly: the max over the stable pieces
        r, v, st = br.columns["rpm"], br.columns["dte_rms_um"], br.stable
        for g, x in zip(z[k], rpm):
            vals = [v[j] + (x - r[j]) / (r[j + 1] - r[j]) * (v[j + 1] - v[j]) for j in range(len(r) - 1)
                    if st[j] and st[j + 1] and min(r[j], r[j + 1]) <= x <= max(r[j], r[j + 1]) and r[j] != r[j + 1]]
            assert (np.isnan(g) and not vals) or g == pytest.approx(max(vals), rel=1e-12)
    # 10 N m between its folds: two stable solutions, the grid holds the upper (contact-loss) one
    lo, hi = sorted(m.landmarks["rpm"][(m.landmarks["torque_Nm"] == 10.0) & (m.landmarks["type"] == "fold")])
    inside = (rpm > lo + 50) & (rpm < hi - 50)
    b0 = m.branches[0]
    assert np.all(z[0][inside] > b0.columns["dte_rms_um"][(b0.columns["rpm"] < lo) & b0.stable].max())
    with pytest.raises(hc.ParameterError):
        m.grid("rpm")
    with pytest.raises(hc.ParameterError):
        m.grid("dte_rms_um", n_rpm=1)


def test_a_failed_torque_is_reported_and_the_others_complete(pair, monkeypatch):
    real = maps.compute_torque

    def flaky(gear_pair, torque, *a):
        if torque == 40.0:
            raise RuntimeError("no convergence")
        return real(gear_pair, torque, *a)
    monkeypatch.setattr(maps, "compute_torque", flaky)
    m = hc.rpm_torque_map(pair, (3000.0, 3500.0), TORQUES, 2)
    assert not m.success and m.branches[1] is None and m.branches[0] is not None
    assert "T_p = 40 N m failed: RuntimeError: no convergence" in m.message
    assert set(m.table["torque_Nm"]) == {10.0}
