"""Mesh data at several torques (hbm_core.model.meshdata.MeshByTorque, GearPair.at_torque): at each table's
torque the pair holds that table's fit exactly; between torques its stiffness and unloaded TE are the tables'
own columns interpolated linearly point by point; the loaded TE the pair implies at a table's torque is that
table's column; nothing is extrapolated; a pair with one table or none only gets the new T_p."""

from __future__ import annotations

import dataclasses
import math
import shutil
import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.model import meshdata as md
from hbm_core.model.physical import PhysicalWarning, load_gear_pair

LIGHT = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)
EX = hc.mesh_data_example(torques=True)
TORQUES = (10.0, 20.0, 40.0)


def _series(phi, coeffs):
    return sum((c * (np.cos((i // 2 + 1) * phi) if i % 2 == 0 else np.sin((i // 2 + 1) * phi))
                for i, c in enumerate(coeffs)), np.zeros_like(phi))


@pytest.fixture(scope="module")
def pair():
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # the example is clean: no PhysicalWarning
        return hc.GearPair.from_mesh_data(EX["drive"], EX["coast"], **LIGHT)


@pytest.fixture(scope="module")
def tables():
    return [(hc.read_mesh_table(d), hc.read_mesh_table(c)) for d, c in zip(EX["drive"], EX["coast"])]


def test_at_each_tables_torque_the_pair_is_that_tables_fit(pair):
    """at_torque(T_i) = GearPair.from_mesh_data(table i alone): the same fields, bit for bit (w = 0)."""
    assert pair.T_p == 10.0 and pair.mesh.torques == TORQUES        # T_p not given: the lowest torque
    for d, c, T in zip(EX["drive"], EX["coast"], TORQUES):
        one = hc.GearPair.from_mesh_data(d, c, **LIGHT)
        assert one.mesh is None and one.T_p == T
        at = pair.at_torque(T)
        assert at.T_p == T and at.mesh is pair.mesh
        for k in md.MESH_FIELDS:
            assert getattr(at, k) == getattr(one, k), (T, k)


def test_between_torques_the_tables_columns_are_interpolated_point_by_point(pair, tables):
    """The stiffness k(phi; T) and the unloaded TE e(phi; T) of the pair at 15 and 30 N m are the tables'
    own columns (k; loaded TE minus W_i / k_i, W_i = T_i / lambda_pd1 for constant radii) interpolated
    linearly in T at every roll angle; and at each table's torque the loaded TE the pair implies, e + W / k,
    is the table's column (up to the constant Eq. 30 leaves out)."""
    lp = LIGHT["lambda_pd1"]
    theta = tables[0][0].roll_angle
    phi = LIGHT["z_p"] * theta
    k_tab = [d.k for d, _ in tables]
    e_tab = [d.te - (T / lp) / d.k for (d, _), T in zip(tables, TORQUES)]
    for (d, c), T in zip(tables, TORQUES):
        assert np.array_equal(d.roll_angle, theta) and np.array_equal(c.roll_angle, theta)
        at = pair.at_torque(T)
        k = at.k_d1 + _series(phi, at.k_d)
        loaded = _series(phi, at.te) + (T / lp) / k
        np.testing.assert_allclose(k, d.k, rtol=1e-9)
        np.testing.assert_allclose(loaded - loaded.mean(), d.te - d.te.mean(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(at.k_c1 + _series(phi, at.k_c), c.k, rtol=1e-9)
    for T, i in ((15.0, 0), (30.0, 1)):
        w = (T - TORQUES[i]) / (TORQUES[i + 1] - TORQUES[i])
        at = pair.at_torque(T)
        k = at.k_d1 + _series(phi, at.k_d)
        np.testing.assert_allclose(k, (1 - w) * k_tab[i] + w * k_tab[i + 1], rtol=1e-9)
        e = _series(phi, at.te)
        hand = (1 - w) * e_tab[i] + w * e_tab[i + 1]
        np.testing.assert_allclose(e, hand - hand.mean(), rtol=0, atol=1e-12)
        # the check can fail: interpolating the loaded TE instead gives another e at 30 N m
        if T == 30.0:
            lo = (1 - w) * tables[i][0].te + w * tables[i + 1][0].te - (T / lp) / k
            assert np.max(np.abs(e - (lo - lo.mean()))) > 3e-8        # 0.039 µm


def test_outside_the_torques_is_refused_and_a_pair_with_one_table_only_gets_T_p(pair):
    for T in (9.99, 40.01, -20.0):
        with pytest.raises(hc.ParameterError, match=r"outside the torques of the mesh data, 10 \.\.\. 40 N m") as e:
            pair.at_torque(T)
        assert e.value.name == "T_p"
    with pytest.raises(hc.ParameterError, match="outside the torques"):
        hc.GearPair.from_mesh_data(EX["drive"], EX["coast"], T_p=50.0, **LIGHT)
    with pytest.raises(hc.ParameterError) as e:
        pair.at_torque(math.nan)
    assert e.value.name == "T_p"
    gp = hc.gear_pair_preset("light-load")
    assert gp.at_torque(55.0) == dataclasses.replace(gp, T_p=55.0) and gp.at_torque(55.0).te == gp.te
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalWarning)     # a T_p other than the table's: warned about
        one = hc.GearPair.from_mesh_data(EX["drive"][1], EX["coast"][1], **LIGHT)
    assert one.at_torque(30.0).k_d1 == one.k_d1 and one.at_torque(30.0).T_p == 30.0


def test_the_mesh_fields_are_the_meshs_own(pair):
    """A field the mesh gives, set to another value beside it, is refused (so is dataclasses.replace of T_p
    alone, which would keep the old torque's mesh: at_torque is the way); to_dict gives the fields at T_p."""
    with pytest.raises(hc.ParameterError, match=r"given by the mesh data at T_p = 20 N m.*at_torque") as e:
        dataclasses.replace(pair, T_p=20.0)
    assert e.value.name == "te"
    d = pair.at_torque(30.0).to_dict()
    assert "mesh" not in d and hc.GearPair(**d) == dataclasses.replace(pair.at_torque(30.0), mesh=None)
    assert hc.GearPair(**(d | {"k_d1": None, "te": ()}), mesh=pair.mesh) == pair.at_torque(30.0)
    assert pair.at_torque(30.0).describe()[-1].endswith("here at T_p = 30 N m")


def test_a_gear_pair_file_lists_one_table_per_torque(tmp_path):
    """[mesh_data] drive = [...], coast = [...]: the same pair as from_mesh_data with the lists, at its T_p."""
    for p in EX["drive"] + EX["coast"]:
        shutil.copy(p, tmp_path)
    names = lambda f: "[" + ", ".join(f'"{p.rsplit("/", 1)[-1]}"' for p in EX[f]) + "]"   # noqa: E731
    body = "\n".join(f"{k} = {v!r}" for k, v in LIGHT.items())
    toml = tmp_path / "pair.toml"
    toml.write_text(f"[gear_pair]\n{body}\nT_p = 30.0\n\n[mesh_data]\ndrive = {names('drive')}\n"
                    f"coast = {names('coast')}\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp = load_gear_pair(toml)
    assert gp == hc.GearPair.from_mesh_data(EX["drive"], EX["coast"], T_p=30.0, **LIGHT)
    assert gp.k_d1 == pytest.approx(1.06e8, rel=1e-9)
    toml.write_text(toml.read_text(encoding="utf-8").replace("drive = [", "drive = [5, "), encoding="utf-8")
    with pytest.raises(hc.ParameterError, match="mesh_data.drive"):
        load_gear_pair(toml)


def _table(T, k1, torque=True, flank="drive", n=80):
    theta = np.arange(n) * (2 * math.pi / 9) / n
    return hc.MeshTable(theta, k=k1 * (1 + 0.05 * np.cos(9 * theta)), torque=T if torque else None, flank=flank)


@pytest.mark.parametrize("call, needle", [
    (lambda: hc.fit_mesh_data([_table(10, 1e8), _table(10, 1.1e8)], z_p=9), "is the torque of another drive table"),
    (lambda: hc.fit_mesh_data([_table(10, 1e8), _table(20, 1e8, torque=False)], z_p=9), "says its torque"),
    (lambda: hc.fit_mesh_data([_table(10, 1e8), _table(20, 1e8)], [_table(10, 1e8, flank="coast")], z_p=9),
     "one coast table per drive table"),
    (lambda: hc.fit_mesh_data([_table(10, 1e8), _table(20, 1e8)],
                              [_table(10, 1e8, flank="coast"), _table(30, 1e8, flank="coast")], z_p=9),
     "must be the torque of the drive table beside it"),
    (lambda: hc.MeshByTorque([20.0, 10.0], [{"k_d1": 1e8}, {"k_d1": 1e8}]), "must increase"),
    (lambda: hc.MeshByTorque([10.0, 20.0], [{"k_d1": 1e8}, {"te": [0.0]}]), "the same fields at every torque"),
    (lambda: hc.MeshByTorque([10.0, 20.0], [{"k_d1": 1e8}, {"k_d1": -1.0}]), "k_d1"),
    (lambda: hc.MeshByTorque([10.0], [{"b": 1e-5}]), "is not a field of the mesh"),
])
def test_bad_tables_at_several_torques_are_refused(call, needle):
    with pytest.raises(hc.ParameterError, match=needle):
        call()


def test_the_rule_is_one_function_for_the_library_and_the_fmu():
    """torque_weights: w = 0 on a table's torque (its row exactly), the end table outside with the side."""
    T = np.array([10.0, 20.0, 40.0])
    assert md.torque_weights(T, 20.0) == (1, 0.0, 0) and md.torque_weights(T, 40.0) == (1, 1.0, 0)
    assert md.torque_weights(T, 30.0) == (1, 0.5, 0) and md.torque_weights(T, 10.0) == (0, 0.0, 0)
    assert md.torque_weights(T, 5.0) == (0, 0.0, -1) and md.torque_weights(T, 50.0) == (1, 1.0, 1)
    rows = np.array([[1.0, 3.0], [2.0, 5.0], [4.0, 9.0]])
    np.testing.assert_array_equal(md.blend_rows(np.empty(2), rows, 1, 0.5), [3.0, 7.0])
    assert hc.MeshByTorque([10.0, 20.0], [{"k_d1": 1e8}, {"k_d1": 2e8}]).at(99.0, clamp=True) == {"k_d1": 2e8}


@pytest.mark.parametrize("damping", [dict(damping_ratio=0.05), dict(c_d1=300.0)])
def test_the_mesh_followed_on_the_reference_scales_is_the_pair_at_that_torque(damping):
    """MeshFollower (the FMU's mesh at the current torque, on the scales of a reference torque): integrated at
    30 N m on the 10 N m pair's scales, the motion in SI (x in m at the same times in s) is that of
    at_torque(30) on its own scales, for a damping ratio (c_d1 then grows as sqrt(k_d1)) and for c_d1."""
    from hbm_core.model.meshfollow import MeshFollower
    from hbm_core.timedomain.integrator import Integrator
    fields = {k: v for k, v in LIGHT.items() if k != "damping_ratio"} | damping
    ref = hc.GearPair.from_mesh_data(EX["drive"], EX["coast"], T_p=10.0, **fields)
    fol = MeshFollower(ref)
    model = hc.Model(fol.params())
    T, Omega = 30.0, 0.7 * ref.omega_n          # mesh frequency [rad/s]
    assert fol.apply(model, T) == 0 and fol.apply(hc.Model(fol.params()), 45.0) == 1
    own = ref.at_torque(T).dimensionless()
    sc_ref, sc = ref.dimensionless().scales, own.scales
    runs = []
    for m, s, Tp in ((model, sc_ref, T / sc_ref.torque), (hc.Model(own.params), sc, own.params.Tp)):
        it = Integrator(m, rtol=1e-11, atol=1e-13)
        it.reset(0.0, x=1.5, v=0.0, phi=0.0, omega=Omega / s.omega_n)
        t_s = np.linspace(0.0, 20 * 2 * math.pi / Omega, 41)[1:]                  # 20 mesh periods [s]
        r = it.advance(t_s[-1] * s.omega_n, omega=Omega / s.omega_n, Tp=Tp, t_eval=t_s * s.omega_n)
        assert r.success
        runs.append(r.x * s.length)
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-9 * ref.b          # x [m]
    assert abs(own.scales.omega_n / sc_ref.omega_n - 1) > 0.1          # the scales do differ
