"""Mesh data -> mesh-harmonic series (hbm_core.model.meshdata): the fit recovers a known series within its
noise, the mesh phase is z_p x the roll angle (roll angle 0 = phase 0), a loaded TE converts to the unloaded TE
of Eq. (30) as a hand computation and as Eq. (31a) at rest give it, and bad files are refused naming the row
or the column."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.model import meshdata as md
from hbm_core.model.physical import PhysicalWarning, gear_pair_preset, load_gear_pair

from procs import main_err, one_line

LIGHT = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)


def _series(phi, coeffs):
    return sum(c * (np.cos((i // 2 + 1) * phi) if i % 2 == 0 else np.sin((i // 2 + 1) * phi))
               for i, c in enumerate(coeffs))


def _csv(tmp_path, text, name="t.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ------------------------------------------------------------------ the fit
def test_a_noisy_known_series_is_fitted_back_within_the_noise():
    """TE = 3 harmonics + white noise (0.05 µm) over 3 mesh cycles: each coefficient within 4 of its standard
    errors (sigma sqrt(2 / N)), 3 harmonics kept (the 4th and up are noise), the residual the noise's RMS."""
    rng = np.random.default_rng(7)
    z_p, sigma = 11, 0.05e-6
    theta = np.linspace(0.0, 3 * 2 * math.pi / z_p, 3 * 120, endpoint=False)
    true = (0.8e-6, -1.5e-6, 0.0, 0.4e-6, -0.25e-6, 0.1e-6)
    noise = rng.normal(0.0, sigma, theta.size)
    y = 3e-6 + _series(z_p * theta, true) + noise
    f = md.fit_mesh_series(theta, y, z_p, name="te", unit="m")
    se = sigma * math.sqrt(2.0 / theta.size)
    assert f.harmonics == 3 and f.fitted == md.AUTO_HARMONICS and f.cycles == pytest.approx(3.0)
    np.testing.assert_allclose(f.coeffs, true, rtol=0, atol=4 * se)
    assert f.mean == pytest.approx(3e-6, abs=4 * se)
    # the residual is the noise less its part in the 7 fitted functions: rms(noise) sqrt(1 - 7/N) on average
    assert f.residual_rms == pytest.approx(np.sqrt(np.mean(noise**2)), rel=0.03)
    assert f.warning is None                                    # noise is not content at another order
    g = md.fit_mesh_series(theta, y, z_p, harmonics=2)         # asked: exactly 2 kept
    assert g.harmonics == 2 and len(g.coeffs) == 4 and g.residual_rms > 3 * sigma


def test_the_mesh_phase_is_the_roll_angle_times_z_p_from_roll_angle_zero():
    """A table shifted by half a mesh cycle (the curve moved by pi in mesh phase) has harmonic y times
    (-1)^y; a table whose rows start at 7 deg holds the same curve, so the same coefficients (phase 0 is
    roll angle 0, not the first row)."""
    z_p = 9
    cyc = 2 * math.pi / z_p
    coeffs = (1e-6, 2e-6, -0.5e-6, 0.3e-6, 0.2e-6, -0.1e-6)
    theta = np.arange(0.0, 2 * cyc - 1e-12, cyc / 90)
    base = md.fit_mesh_series(theta, _series(z_p * theta, coeffs), z_p)
    shifted = md.fit_mesh_series(theta, _series(z_p * (theta - cyc / 2), coeffs), z_p)
    sign = np.repeat([(-1.0) ** y for y in range(1, 4)], 2)
    np.testing.assert_allclose(base.coeffs, coeffs, atol=1e-15)
    np.testing.assert_allclose(shifted.coeffs, sign * np.array(coeffs), atol=1e-15)
    late = theta + math.radians(7.0)
    np.testing.assert_allclose(md.fit_mesh_series(late, _series(z_p * late, coeffs), z_p).coeffs, coeffs, atol=1e-15)


def test_content_that_is_not_mesh_periodic_is_warned_about():
    """Order 0.5 (a two-cycle period, as a runout over z_p = 2 cycles would give) and a drift are not
    mesh-periodic: the fit warns naming them; the mesh harmonics are still those of the data."""
    z_p = 9
    cyc = 2 * math.pi / z_p
    theta = np.arange(0.0, 2 * cyc - 1e-12, cyc / 90)
    phi = z_p * theta
    mesh = 2e-6 * np.sin(phi)
    f = md.fit_mesh_series(theta, mesh + 0.3e-6 * np.cos(0.5 * phi), z_p, source="rig.csv")
    assert f.warning is not None and "order 0.5 of the mesh" in f.warning and "0.3 µm" in f.warning
    assert f.non_mesh == pytest.approx(0.3e-6, rel=1e-6) and f.non_mesh_order == 0.5
    assert f.coeffs[1] == pytest.approx(2e-6, rel=1e-6)
    d = md.fit_mesh_series(theta, mesh + 0.4e-6 * (phi - phi.mean()) / np.ptp(phi), z_p, source="rig.csv")
    assert d.warning is not None and "drift of 0.4 µm" in d.warning
    one = theta[: 90]                                           # one cycle: a drift is still found
    assert "drift" in md.fit_mesh_series(one, 2e-6 * np.sin(z_p * one) + 0.2e-6 * one / one[-1], z_p).warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.warns(PhysicalWarning, match="not mesh-periodic"):
            t = hc.MeshTable(theta, te=mesh + 0.3e-6 * np.cos(0.5 * phi), te_kind="unloaded")
            hc.GearPair.from_mesh_data(t, copy_drive_to_coast=True, k_d1=1e8, T_p=20.0, **LIGHT)


# ------------------------------------------------------------------ loaded -> unloaded
def test_a_loaded_te_converts_as_the_hand_computation_gives():
    """Flat loaded TE 10 µm, k = 1e8 + 1e7 cos(phi) N/m, 20 N m on lambda_pd1 = 25 mm: W = 800 N, so the
    unloaded TE is 10 µm - W / k and e(0) - e(pi) = W (1/(k1 - a) - 1/(k1 + a)) = 800 x 2e7 / (1e16 - 1e14)
    = 1.61616... µm. The inertias do not enter with constant radii. The coast flank (radii both 0.8 x): W_c =
    20 / 0.02 = 1000 N with the other sign, e = TE + W_c / k_c, so e(0) - e(pi) = -1.25 x 1.61616... µm."""
    z_p = 10
    theta = np.arange(0.0, 2 * math.pi / z_p - 1e-12, 2 * math.pi / z_p / 64)
    k = 1e8 + 1e7 * np.cos(z_p * theta)
    hand = 800.0 * 2e7 / (1e16 - 1e14)
    for I_g in (0.05, 5.0):
        pair = dict(z_p=z_p, I_p=1e-3, I_g=I_g, lambda_pd1=0.025, lambda_gd1=0.1)
        t = hc.MeshTable(theta, te=np.full_like(theta, 10e-6), k=k, te_kind="loaded", torque=20.0)
        fit = hc.fit_mesh_data(t, harmonics=12, **pair)
        e = fit.fields["te"]
        assert _series(0.0, e) - _series(math.pi, e) == pytest.approx(hand, rel=1e-9)   # e = TE - W/k
        assert fit.fields["T_p"] == 20.0 and fit.fields["k_d1"] == pytest.approx(1e8)
        c = hc.MeshTable(theta, te=np.full_like(theta, 10e-6), k=k, te_kind="loaded", torque=20.0, flank="coast")
        coast = hc.fit_mesh_data(hc.MeshTable(theta, k=k, flank="drive"), c, harmonics=12, **pair,
                                 lambda_pc1=0.02, lambda_gc1=0.08)
        e = coast.fields["te"]
        assert _series(0.0, e) - _series(math.pi, e) == pytest.approx(-1000.0 / 800.0 * hand, rel=1e-9)


def test_a_loaded_te_without_a_k_column_uses_the_pairs_stiffness():
    """The same loaded TE converted with the k column or, without it, with the pair's k_d1 and k_d: the same
    unloaded TE (the deflection uses whichever stiffness the pair will have); without either, refused."""
    ex = hc.read_mesh_table(hc.mesh_data_example()["drive"])
    no_k = hc.MeshTable(ex.roll_angle, te=ex.te, te_kind="loaded", torque=ex.torque)
    a = hc.fit_mesh_data(ex, copy_drive_to_coast=True, **LIGHT)
    b = hc.fit_mesh_data(no_k, copy_drive_to_coast=True, k_d1=a.fields["k_d1"], k_d=a.fields["k_d"], **LIGHT)
    np.testing.assert_allclose(b.fields["te"], a.fields["te"], rtol=0, atol=1e-15)
    with pytest.raises(hc.ParameterError, match="a loaded TE needs the mesh stiffness"):
        hc.fit_mesh_data(no_k, copy_drive_to_coast=True, **LIGHT)


@pytest.mark.parametrize("flank", ["drive", "coast"])
def test_a_loaded_te_converts_as_eq_31a_at_rest_gives(flank):
    """The loaded TE of a pair with rotation-radius variation made by Eq. (31a) itself: a time integration at
    omega~ = 0.002 (quasi-static; the residue is of order omega~^2), delta = b x~ + e. Imported as a loaded
    table it gives the pair's unloaded TE back (the static force W_s includes the radii's variation)."""
    base = dict(LIGHT, k_d1=1e8, k_d=(8e6, 0.0), k_c=(8e6, 0.0), te=(0.0, 5e-6), T_p=20.0,
                lambda_pd=(0.02 * 0.03, 0.0), lambda_gd=(0.0, 0.03 * 0.12),
                lambda_pc=(0.02 * 0.024, 0.0), lambda_gc=(0.0, 0.03 * 0.096), lambda_pc1=0.024, lambda_gc1=0.096)
    if flank == "coast":
        base["T_p"] = -20.0
    gp = hc.GearPair(**base)
    conv = gp.dimensionless()
    om = 0.002
    T = 2 * math.pi / om
    x0 = (1.0 if flank == "drive" else -1.0) + gp.T_p / (gp.lambda_pd1 * gp.k_d1 * gp.b)
    phi = np.linspace(0.0, 2 * math.pi, 181)[:-1]
    r = hc.integrate(conv.params, x0, 0.0, (0.0, 2.0 * T), omega=om, t_eval=T + phi / om)   # the 2nd period
    delta = gp.b * r.x + _series(phi, gp.te)
    k = (gp.k_d1 + _series(phi, gp.k_d)) if flank == "drive" else (gp.coast_sides()[2] + _series(phi, gp.k_c))
    table = hc.MeshTable(phi / gp.z_p, te=delta, k=k, te_kind="loaded", torque=20.0, flank=flank)
    pair = {k_: v for k_, v in base.items() if k_ not in ("te", "k_d", "k_c", "k_d1", "T_p")}
    if flank == "drive":
        fit = hc.fit_mesh_data(table, harmonics=3, copy_drive_to_coast=True, **pair)
    else:
        fit = hc.fit_mesh_data(hc.MeshTable(phi / gp.z_p, k=gp.k_d1 + _series(phi, gp.k_d)), table, harmonics=3,
                               **pair)
    np.testing.assert_allclose(fit.fields["te"], (0.0, 5e-6, 0.0, 0.0, 0.0, 0.0), rtol=0, atol=2e-10)
    # without the radii's variation in W_s the TE would be off by about 0.1 µm: the check can fail
    plain = {k_: v for k_, v in pair.items() if not k_.startswith("lambda_") or k_.endswith("1")}
    if flank == "drive":
        wrong = hc.fit_mesh_data(table, harmonics=3, copy_drive_to_coast=True, **plain)
        assert np.max(np.abs(np.array(wrong.fields["te"]) - (0.0, 5e-6, 0.0, 0.0, 0.0, 0.0))) > 5e-8


def test_the_example_tables_give_the_light_load_preset():
    """The shipped example (a loaded TE at 20 N m, docs/generate_mesh_data.py) fits back to the light-load
    preset's te, k_d, k_c and T_p; the summary says what was kept and the residual in µm."""
    ex = hc.mesh_data_example()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], **LIGHT)
        fit = hc.fit_mesh_data(ex["drive"], ex["coast"], **LIGHT)
    ref = gear_pair_preset("light-load")
    np.testing.assert_allclose(gp.te, ref.te, atol=1e-14)
    np.testing.assert_allclose(gp.k_d, ref.k_d, rtol=0, atol=1e-9 * ref.k_d1)
    np.testing.assert_allclose(gp.k_c, ref.k_c, rtol=0, atol=1e-9 * ref.k_d1)
    assert gp.k_d1 == pytest.approx(ref.k_d1, rel=1e-9) and gp.T_p == ref.T_p
    text = "\n".join(fit.summary())
    assert "te: 1 mesh harmonics kept" in text and "µm" in text and "um " not in text


def test_drive_and_coast_are_separate_unless_copied():
    """No coast table: the coast keeps no variation and a PhysicalWarning says so; copy_drive_to_coast copies
    k_d1 and k_d; a coast table and the flag together, a table of the wrong flank, or a field also given by a
    table are refused."""
    ex = hc.mesh_data_example()
    with pytest.warns(PhysicalWarning, match="coast flank has no mesh data"):
        gp = hc.GearPair.from_mesh_data(ex["drive"], **LIGHT)
    assert gp.k_c == () and gp.k_d != ()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp = hc.GearPair.from_mesh_data(ex["drive"], copy_drive_to_coast=True, **LIGHT)
    assert gp.k_c == gp.k_d and gp.k_c1 == gp.k_d1
    for kw, needle in ((dict(coast=ex["coast"], copy_drive_to_coast=True), "not both"),
                       (dict(coast=ex["drive"]), "coast-flank table"),
                       (dict(copy_drive_to_coast=True, k_d1=1e8), "k_d1 = 100000000.0 is invalid: is given twice"),
                       (dict(copy_drive_to_coast=True, te=[1e-6]), "te = (1e-06) is invalid: is given twice")):
        with pytest.raises(hc.ParameterError, match=re.escape(needle)):
            hc.GearPair.from_mesh_data(ex["drive"], **(LIGHT | kw))
    with pytest.raises(hc.ParameterError, match="drive-flank table"):
        hc.fit_mesh_data(ex["coast"], **LIGHT)


def test_te_sign_gear_ahead_negates_the_column(tmp_path):
    head = "# te = unloaded\n# te_sign = {}\nroll_angle [deg],te [um]\n"
    rows = "".join(f"{a},{2.0 * math.sin(math.radians(9 * a)):.12f}\n" for a in np.arange(0.0, 40.0, 1.0))
    a = hc.fit_mesh_data(_csv(tmp_path, head.format("pinion_ahead") + rows), copy_drive_to_coast=True, z_p=9)
    b = hc.fit_mesh_data(_csv(tmp_path, head.format("gear_ahead") + rows), copy_drive_to_coast=True, z_p=9)
    assert a.fields["te"] == pytest.approx((0.0, 2e-6), abs=1e-15)
    assert b.fields["te"] == pytest.approx((0.0, -2e-6), abs=1e-15)


# ------------------------------------------------------------------ the file format and its refusals
GOOD = "# flank = drive\n# te = loaded\n# torque = 20 N m\nroll_angle [deg],te [µm],k [N/mm]\n"


def _rows(n=40, bad=None):
    out = []
    for i in range(n):
        out.append(f"{i * 1.0},{1.0 + 0.1 * math.sin(math.radians(9 * i))},{1e5}")
    if bad is not None:
        i, text = bad
        out[i] = text
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("text,needle", [
    (GOOD + _rows(bad=(6, "6.0,abc,100000")), "t.csv line 11 (row 7), column te [µm] = 'abc' is invalid: must be a finite number"),
    (GOOD + _rows(bad=(6, "6.0,1.0")), "t.csv line 11 = '6.0,1.0' is invalid: has 2 values; the header names 3"),
    (GOOD + _rows(bad=(6, "4.0,1.0,100000")), "t.csv: roll_angle row 7 = 0.0698"),
    (GOOD + _rows(bad=(6, "6.0,1.0,-5")), "t.csv: k row 7 = -5000.0 is invalid: must be > 0 N/m"),
    (GOOD.replace("[N/mm]", "[lbf/in]") + _rows(), "column k [lbf/in] = 'lbf/in' is invalid: unknown unit"),
    (GOOD.replace("te [µm]", "tee [µm]") + _rows(), "t.csv line 4: column = 'tee' is invalid: unknown; valid: roll_angle, te, k"),
    (GOOD.replace(" [µm]", "") + _rows(), "must be 'name [unit]'"),
    (GOOD.replace("# te = loaded\n", "") + _rows(), "t.csv: te = 'not said' is invalid: a table with a te column says"),
    (GOOD.replace("# torque = 20 N m\n", "") + _rows(), "t.csv: torque = None is invalid: a loaded TE needs the torque"),
    (GOOD.replace("20 N m", "20 lbft") + _rows(), "t.csv line 3: torque = '20 lbft' is invalid"),
    (GOOD.replace("# flank", "# flnak") + _rows(), "t.csv line 1: flnak = 'drive' is invalid: unknown key"),
    (GOOD + _rows(n=20), "t.csv: roll_angle = '19 deg' is invalid: must span at least one mesh cycle: 360 / z_p = 40 deg"),
    (GOOD, "t.csv = 'no rows' is invalid"),
], ids=["not-a-number", "short-row", "not-increasing", "k<=0", "unit", "column", "no-unit", "te-kind", "torque",
        "torque-unit", "key", "span", "empty"])
def test_bad_files_name_the_line_row_or_column(tmp_path, text, needle):
    with pytest.raises(hc.ParameterError) as e:
        hc.fit_mesh_data(_csv(tmp_path, text), copy_drive_to_coast=True, **LIGHT)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_read_mesh_table_converts_units_to_si(tmp_path):
    t = hc.read_mesh_table(_csv(tmp_path, "\ufeff" + GOOD.replace(",", ";") + _rows().replace(",", ";")))
    assert t.torque == 20.0 and t.te_kind == "loaded" and t.flank == "drive"
    assert t.roll_angle[1] == pytest.approx(math.radians(1.0)) and t.k[0] == pytest.approx(1e8)
    assert t.te[0] == pytest.approx(1e-6)
    with pytest.raises(hc.ParameterError, match="must be a file path"):
        hc.read_mesh_table(3)
    with pytest.raises(hc.ParameterError, match="readable regular file"):
        hc.read_mesh_table(tmp_path / "none.csv")


# ------------------------------------------------------------------ the TOML file and the CLI
def _pair_toml(tmp_path, mesh):
    d = {k: v for k, v in LIGHT.items()}
    body = "\n".join(f"{k} = {v!r}" for k, v in d.items())
    p = tmp_path / "pair.toml"
    p.write_text(f"[gear_pair]\n{body}\n\n[mesh_data]\n{mesh}\n", encoding="utf-8")
    return p


def test_a_gear_pair_file_references_its_mesh_tables(tmp_path):
    """[mesh_data] drive = "...", relative to the TOML file: the same pair as GearPair.from_mesh_data."""
    ex = hc.mesh_data_example()
    (tmp_path / "d.csv").write_bytes(open(ex["drive"], "rb").read())
    (tmp_path / "c.csv").write_bytes(open(ex["coast"], "rb").read())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp = load_gear_pair(_pair_toml(tmp_path, 'drive = "d.csv"\ncoast = "c.csv"'))
    assert gp == hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], **LIGHT)
    with pytest.raises(hc.ParameterError, match="mesh_data.drve"):
        load_gear_pair(_pair_toml(tmp_path, 'drve = "d.csv"'))


def test_the_cli_reports_the_fit_of_a_gear_pair_files_mesh_tables(tmp_path, capsys):
    """--gear-pair FILE with [mesh_data]: the harmonics kept and the fit residuals, then the warnings (here:
    no coast data), one line each on stderr."""
    from hbm_core.cli.options import load_gear_pair_arg
    (tmp_path / "d.csv").write_bytes(open(hc.mesh_data_example()["drive"], "rb").read())
    gp = load_gear_pair_arg(str(_pair_toml(tmp_path, 'drive = "d.csv"')))
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("hbm-core: mesh data: k_d: 1 mesh harmonics kept of 39 fitted over 2 mesh cycles")
    assert any(line.startswith("hbm-core: mesh data: te: 1 mesh harmonics kept") and "µm RMS" in line for line in err)
    assert err[-1].startswith("hbm-core: warning: d.csv: the coast flank has no mesh data")
    assert gp.T_p == 20.0 and gp.k_c == ()


def test_the_cli_refuses_a_bad_mesh_table_with_one_line(tmp_path, capsys):
    (tmp_path / "d.csv").write_text(GOOD + _rows(bad=(3, "3.0,x,100000")), encoding="utf-8")
    code, err = main_err(["frf", "--gear-pair", str(_pair_toml(tmp_path, 'drive = "d.csv"')), "--rpm", "1000",
                          "2000", "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert "d.csv line 8 (row 4), column te [µm] = 'x' is invalid: must be a finite number" in one_line(err)
    assert not (tmp_path / "o").exists()
