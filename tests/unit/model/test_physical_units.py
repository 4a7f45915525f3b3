"""Physical units first: the SI gear pair, its conversion to Eq. (31), the SI outputs (DTE, mesh
force, orders), the CLI's physical path and the run-up.

The two gear pairs: the paper's Section 4.1 / Table 2 numbers (``paper-4.1``: light load, impacts near
resonance) and a loaded truck-axle hypoid defined in hbm_core.model.physical (``truck-axle``)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from hbm_core import ParameterError
from hbm_core.model import physical as ph
from fmu_src.si import PHYSICAL_DEFAULTS
from hbm_core.model.equation import Model

PAIRS = {"paper-4.1": ph.paper_section_41, "truck-axle": ph.truck_axle}


def _quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ph.PhysicalWarning)   # the presets are plausible: no warning
        return fn(*a, **kw)


# ------------------------------------------------------------------ 1. the SI description and its conversion
@pytest.mark.parametrize("name", PAIRS)
def test_conversion_follows_eqs_18_31(name):
    """Each dimensionless parameter from its defining equation, written out here (1e-12)."""
    gp = _quiet(PAIRS[name])
    c = gp.dimensionless()
    p, sc = c.params, c.scales
    m_e = 1.0 / (gp.lambda_pd1**2 / gp.I_p + gp.lambda_gd1**2 / gp.I_g)                 # (18c)
    wn = math.sqrt(gp.k_d1 / m_e)
    sigma = gp.lambda_gd1**2 * gp.I_p / (gp.lambda_pd1**2 * gp.I_g)                       # (31c)
    rel = dict(rel=1e-12, abs=0)
    assert sc.omega_n == pytest.approx(wn, **rel)
    assert p.sigma == pytest.approx(sigma, **rel)
    assert p.Tp == pytest.approx(gp.lambda_pd1 * gp.T_p / (gp.b * wn**2 * gp.I_p), **rel)  # (31d) consistent
    # the mesh damping ratio c / (2 sqrt(k m_e)) is zeta (1 + sigma) of Eq. (31a), (31b)
    c_d1 = 2 * gp.damping_ratio * math.sqrt(gp.k_d1 * m_e)
    assert p.zeta == pytest.approx(gp.lambda_pd1**2 * c_d1 / (2 * gp.I_p * wn), **rel)
    assert p.e == pytest.approx(tuple(v / gp.b for v in gp.te), **rel)
    assert p.k_d == pytest.approx(tuple(v / gp.k_d1 for v in gp.k_d), **rel)
    assert p.lambda_gd == pytest.approx(tuple(v / gp.lambda_gd1 for v in gp.lambda_gd), **rel)
    assert p.r_k == pytest.approx((gp.k_c1 or gp.k_d1) / gp.k_d1, **rel)
    # nothing from Table 1: damping series are empty, and so is every series the pair does not give
    assert p.c_d == () and p.c_c == ()
    for k in c.zero:
        assert getattr(p, {"te": "e"}.get(k, k)) == ()


def test_damping_ratio_is_the_mesh_modes():
    """In Eq. (31a) at the mean coefficients (no radius variation) the linear mesh oscillator has
    stiffness dN/dx and damping dN/dx': its damping ratio is the one given."""
    gp = ph.truck_axle()
    m = Model(gp.dimensionless().params)
    x = np.array([3.0])
    _, kx, cv = m.forces(m.mean.reshape(-1, 1), x, np.array([0.0]))
    assert cv[0] / (2 * math.sqrt(kx[0])) == pytest.approx(gp.damping_ratio, rel=1e-12)
    # c_d1 instead of the ratio: the same pair
    gc = ph.GearPair(**(gp.to_dict() | {"damping_ratio": None, "c_d1": gp.c_d1_value}))
    assert gc.dimensionless().params.zeta == pytest.approx(gp.dimensionless().params.zeta, rel=1e-12)
    assert gc.damping_ratio_value == pytest.approx(gp.damping_ratio, rel=1e-12)


def test_nothing_inherited_and_zero_terms_reported():
    gp = ph.GearPair(z_p=10, z_g=43, I_p=0.03, I_g=0.08, lambda_pd1=0.026, lambda_gd1=0.1119, k_d1=1.2e8,
                     b=50e-6, T_p=20.0, damping_ratio=0.05)
    c = gp.dimensionless()
    p = c.params
    for k in ("k_d", "k_c", "c_d", "c_c", "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc", "e"):
        assert getattr(p, k) == (), k
    assert set(c.zero) == {"k_d", "k_c", "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc", "te"}
    assert "zero (not given): k_d, k_c" in "\n".join(c.summary())
    # changing b does not change a TE given in metres
    te = ph.GearPair(**(gp.to_dict() | {"te": (0.0, 2e-6)}))
    te2 = ph.GearPair(**(gp.to_dict() | {"te": (0.0, 2e-6), "b": 100e-6}))
    assert te.dimensionless().params.e[1] * 50e-6 == pytest.approx(te2.dimensionless().params.e[1] * 100e-6,
                                                                   rel=1e-15)


def test_section_41_preset_states_the_papers_numbers():
    gp = ph.paper_section_41()
    assert (gp.z_p, gp.z_g, gp.I_p, gp.I_g, gp.lambda_pd1, gp.lambda_gd1, gp.k_d1, gp.b, gp.T_p) == \
        (10, 43, 0.03, 0.08, 0.026, 0.1119, 1.2e8, 20e-6, 0.5)
    p = gp.dimensionless().params
    # Table 1's excitation, now in SI and back
    assert p.k_d == pytest.approx((-0.0405, 0.0294), rel=1e-14) and p.e == pytest.approx((0.0, -0.5), rel=1e-14)
    assert p.lambda_pd == pytest.approx((0.01, 0.0), rel=1e-14)
    text = "\n".join(gp.describe())
    for field in ph.GEAR_PAIR_FIELDS:
        if getattr(gp, field) is not None:
            assert text.count(f"\n{field} = ") + text.startswith(f"{field} = ") == 1, field


@pytest.mark.parametrize("changes, name", [
    ({"damping_ratio": 0.05, "c_d1": 100.0}, "damping_ratio/c_d1"),
    ({"damping_ratio": None}, "damping_ratio/c_d1"),
    ({"c_c1": 10.0}, "c_c1"),
    ({"b": 0.0}, "b"),
    ({"k_d1": -1.0}, "k_d1"),
    ({"z_p": 0}, "z_p"),
    ({"te": "0.1"}, "te"),
    ({"k_d": [1.0, float("nan")]}, "k_d[1]"),
])
def test_refusals(changes, name):
    d = ph.truck_axle().to_dict() | changes
    d = {k: v for k, v in d.items() if v is not None}
    with pytest.raises(ParameterError) as e:
        ph.GearPair(**d)
    assert e.value.name == name


@pytest.mark.parametrize("changes, words", [
    ({"damping_ratio": 0.3}, "damping_ratio = 0.3 is outside the usual range 0.005 ... 0.2"),
    ({"damping_ratio": 0.001}, "outside the usual range 0.005 ... 0.2"),
    ({"te": (80e-6, 0.0)}, "exceeds the half backlash"),
    ({"k_d1": 1e5}, "k_d1 = 1e+05 N/m is outside the usual range"),
    ({"b": 5e-3}, "b = 0.005 m is outside the usual range"),
    ({"k_d": (2e8, 0.0)}, "exceeds 50 % of the mean"),
    ({"lambda_pd": (0.02, 0.0)}, "exceeds 25 % of the mean"),
    ({"k_c1": 1e7}, "x the drive side"),
])
def test_warnings_name_the_usual_range(changes, words):
    d = ph.truck_axle().to_dict() | changes
    with pytest.warns(ph.PhysicalWarning, match=words.replace("+", r"\+").replace(".", r"\.")):
        ph.GearPair(**d)


def test_toml_table_same_fields_same_checks(tmp_path):
    gp = ph.truck_axle()
    f = tmp_path / "pair.toml"
    f.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    assert ph.load_gear_pair(f) == gp
    f.write_text("[gear_pair]\nz_p = 10\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="is required"):
        ph.load_gear_pair(f)
    f.write_text(ph.dumps_gear_pair(gp).replace("[gear_pair]", "[gear_pair]\nzeta = 0.1"), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"give damping_ratio = zeta \(1 \+ sigma\) = 0.1 x"):
        ph.load_gear_pair(f)          # zeta is Eq. (31b)'s, not the mesh damping ratio: the number is given
    f.write_text(ph.dumps_gear_pair(gp).replace("[gear_pair]", "[gear_pair]\nzetta = 0.1"), encoding="utf-8")
    with pytest.raises(ParameterError, match="unknown field"):
        ph.load_gear_pair(f)
    f.write_text(ph.dumps_gear_pair(gp) + "c_d1 = 100.0\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="give exactly one"):
        ph.load_gear_pair(f)
    f.write_text("r_k = 0.5\n", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"needs a \[gear_pair\] table"):
        ph.load_gear_pair(f)
    # the dimensionless reader points to the SI one
    from hbm_core.model.params import load_toml
    f.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    with pytest.raises(ParameterError, match="--gear-pair"):
        load_toml(f)


def test_speed_axes():
    c = ph.paper_section_41().dimensionless()
    rpm = 3000.0
    w = c.omega_from_rpm(rpm)
    assert c.mesh_hz_from_omega(w) == pytest.approx(10 * rpm / 60, rel=1e-14)
    assert c.rpm_from_omega(w) == pytest.approx(rpm, rel=1e-14)
    assert c.omega_from_mesh_hz(500.0) == pytest.approx(2 * math.pi * 500 / c.scales.omega_n, rel=1e-14)


# ------------------------------------------------------------------ 3. SI outputs from the HBM coefficients
from hbm_core.frf import nvh  # noqa: E402


@pytest.fixture(scope="module")
def branches():
    from hbm_core.frf.response import frequency_response
    out = {}
    for name, make in PAIRS.items():
        c = make().dimensionless()
        out[name] = (c, nvh.attach(frequency_response(c.params, 0.3, 1.5), c))
    return out


def _hand_params(gp):
    """Eq. (31) written out from the SI numbers (independent of GearPair.dimensionless)."""
    from hbm_core.model.params import Params
    m_e = 1.0 / (gp.lambda_pd1**2 / gp.I_p + gp.lambda_gd1**2 / gp.I_g)
    wn = math.sqrt(gp.k_d1 / m_e)
    sigma = gp.lambda_gd1**2 * gp.I_p / (gp.lambda_pd1**2 * gp.I_g)
    kc = gp.k_c1 or gp.k_d1
    p = Params(Tp=gp.lambda_pd1 * gp.T_p / (gp.b * wn**2 * gp.I_p), zeta=gp.damping_ratio / (1 + sigma),
               sigma=sigma, r_k=kc / gp.k_d1, k_d=[v / gp.k_d1 for v in gp.k_d], k_c=[v / kc for v in gp.k_c],
               c_d=[], c_c=[], lambda_pd=[v / gp.lambda_pd1 for v in gp.lambda_pd],
               lambda_pc=[v / gp.lambda_pd1 for v in gp.lambda_pc],
               lambda_gd=[v / gp.lambda_gd1 for v in gp.lambda_gd],
               lambda_gc=[v / gp.lambda_gd1 for v in gp.lambda_gc], e=[v / gp.b for v in gp.te])
    return p, wn


@pytest.mark.parametrize("name", PAIRS)
def test_si_dte_rms_equals_the_dimensionless_path(name, branches):
    """DTE RMS [µm] at several pinion speeds: the SI API (GearPair -> solutions_at -> nvh columns) against the
    dimensionless path by hand (Params from the equations, omega~ = z_p 2 pi rpm / 60 / omega_n, x~ + e~ of
    the HBM orbit, times b), to 1e-12, for every solution there (the detached-branch search finds a
    double-sided-impact branch of paper-4.1 beside the primary one)."""
    from hbm_core.frf.response import solutions_at
    from hbm_core.hbm.fourier import basis
    from hbm_core.hbm.problem import HBMProblem, newton
    c, br = branches[name]
    gp = c.gear_pair
    hp, wn = _hand_params(gp)
    rpm_max = c.rpm_from_omega(1.5)
    for rpm in (0.25 * rpm_max, 0.4 * rpm_max, 0.95 * rpm_max):
        sols = solutions_at(br, c.omega_from_rpm(rpm))
        assert len(sols) >= 1
        for sol in sols:
            si = nvh.point_columns(sol, br.params, c)
            w = gp.z_p * 2 * math.pi * rpm / 60 / wn
            # by hand at the solution's own R (adaptive harmonics raise it where its state error asks; its X has
            # the branch's length, zeros above that R)
            prob = HBMProblem(hp, R=sol.harmonics)
            assert not np.any(sol.X[prob.n:])
            r = newton(prob, sol.X[:prob.n], w, tol=1e-13)
            assert r.success
            phi = 2 * np.pi * np.arange(512) / 512
            te = sum(e * (np.cos if j % 2 == 0 else np.sin)((j // 2 + 1) * phi) for j, e in enumerate(hp.e))
            dte = basis(phi, prob.R) @ r.X + te                                   # Eq. (16): delta = x + e
            assert si["dte_rms_um"] == pytest.approx(1e6 * gp.b * np.std(dte), rel=1e-12)
            assert si["rpm"] == pytest.approx(rpm, rel=1e-13)


def test_mean_mesh_force_is_the_static_force(branches):
    """Without rotation-radius variation g is constant, and the mean of x'' over a period vanishes: the mean of
    the mesh force W is T_p / lambda_pd1 exactly (Eq. 31a), also with contact loss."""
    c, br = branches["truck-axle"]
    for p in br.points[::10]:
        h = nvh.time_history(p, br.params, c)
        assert np.mean(h.force) == pytest.approx(c.static_force, rel=1e-8)


def test_dimensionless_history_and_absent_columns(branches, tmp_path):
    c, br = branches["truck-axle"]
    p = br.points[5]
    h0, h1 = nvh.time_history(p, br.params), nvh.time_history(p, br.params, c)
    assert not h0.si and h1.si
    np.testing.assert_allclose(h1.dte, h0.dte * c.gear_pair.b, rtol=1e-15)
    np.testing.assert_allclose(h1.t, h0.t / c.scales.omega_n, rtol=1e-15)
    # files: the SI columns by name in the CSV and in every JSON point; a dimensionless branch has none
    from hbm_core.results.branch import Branch
    br.to_csv(tmp_path / "b.csv")
    br.to_json(tmp_path / "b.json")
    head = (tmp_path / "b.csv").read_text().splitlines()[0].split(",")
    assert head[-len(nvh.COLUMN_NAMES):] == list(nvh.COLUMN_NAMES)
    back = Branch.from_json(tmp_path / "b.json")
    np.testing.assert_array_equal(back.columns["dte_rms_um"], br.columns["dte_rms_um"])
    assert back.physical["zero"] == list(c.zero)
    plain = Branch(br.params, br.solver, br.points)
    assert "dte_rms_um" not in plain.to_csv() and "dte_rms_um" not in plain.to_json()


def _integrated_period(params, point, n=256, settle=0):
    """One period of the time integration started on the HBM orbit's state at phase 0 (after ``settle``
    periods), n samples: DTE and mesh force (dimensionless) through the same nvh code path."""
    from hbm_core.timedomain.integrator import integrate
    from hbm_core.timedomain.sweeps import SweepPoint
    x0, v0 = nvh.time_history(point, params).x[0], nvh.time_history(point, params).v[0]
    T = 2 * np.pi / point.omega
    if settle:
        r = integrate(params, x0, v0, (0.0, settle * T), omega=point.omega, rtol=1e-12, atol=1e-14)
        x0, v0 = r.integrator.x, r.integrator.v
    sp = SweepPoint(point.omega, "", 0, 0, 0, 0, 0, 1, 1, [], x0, v0)
    return nvh.sweep_time_history(sp, params, n_per_mesh=n, rtol=1e-12, atol=1e-14)


def test_orders_from_coefficients_equal_fft_of_time_integration(branches):
    """No contact loss (the truck axle at low speed): the HBM's order amplitudes equal the FFT of one
    integrated period to 1e-8 (relative to the order-1 amplitude)."""
    c, br = branches["truck-axle"]
    pts = [p for p in br.points if p.min_x > 1.05 and p.stable][:: 6]
    assert len(pts) >= 3
    for p in pts:
        h = nvh.time_history(p, br.params, n_per_mesh=256)
        ti = _integrated_period(br.params, p)
        for a, b in ((h.dte, ti.dte), (h.force, ti.force)):
            oa, ob = nvh.order_amplitudes(a, 1), nvh.order_amplitudes(b, 1)
            assert np.max(np.abs(oa - ob)) <= 1e-8 * oa[0], (p.omega, oa, ob)


def test_orders_on_an_impacting_orbit_within_the_truncation(branches):
    """An impacting stable orbit (the paper's pair near resonance, contact loss): the HBM (R = 24) order
    amplitudes against the FFT of the settled time integration differ by no more than twice the difference
    between the R and 2R HBM solutions (the HBM's own truncation), plus 1e-9 of the order-1 amplitude."""
    from hbm_core.hbm.problem import HBMProblem, newton
    c, br = branches["paper-4.1"]
    pts = [p for p in br.points if p.contact != "none" and p.stable]
    assert pts
    p = min(pts, key=lambda q: np.max(np.abs(q.multipliers)))   # the fastest to settle
    assert np.max(np.abs(p.multipliers)) < 0.8
    R = (len(p.X) - 1) // 2
    X2 = np.zeros(4 * R + 1)
    X2[: len(p.X)] = p.X
    r2 = newton(HBMProblem(br.params, R=2 * R), X2, p.omega, tol=1e-12)
    assert r2.success
    p2 = dataclasses.replace(p, X=r2.X)   # (BranchPoint has slots: no __dict__)
    ti = _integrated_period(br.params, p, n=512, settle=200)
    for which in ("dte", "force"):
        # the same 512 samples per period on both sides: the force is kinked at contact loss, and its DFT
        # carries an aliasing error O(n^-2) that is the same for both orbits (this compares the orbits)
        o1 = nvh.order_amplitudes(getattr(nvh.time_history(p, br.params, n_per_mesh=512), which), 1)
        o2 = nvh.order_amplitudes(getattr(nvh.time_history(p2, br.params, n_per_mesh=512), which), 1)
        ot = nvh.order_amplitudes(getattr(ti, which), 1)
        trunc = np.abs(o1 - o2)
        assert np.all(np.abs(o1 - ot) <= 2 * trunc + 1e-9 * o1[0]), (which, o1 - ot, trunc)


# ------------------------------------------------------------------ 2. the command line's physical path
import csv  # noqa: E402
import json  # noqa: E402

from procs import run_cli as _cli  # noqa: E402


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_cli_frf_in_rpm_equals_the_api(tmp_path):
    """frf --gear-pair FILE --rpm: the branch of the converted parameters over the converted range, with the
    SI columns of the API (the same numbers), and the summary lists what was zero."""
    from hbm_core.frf.response import frequency_response
    gp = ph.truck_axle()
    f = tmp_path / "pair.toml"
    f.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    r = _cli("frf", "--gear-pair", str(f), "--rpm", "2000", "6000", "--out", str(tmp_path / "o"), "--plot",
             "--panels", "dte,force,dynamic-factor,orders")
    assert r.returncode == 0, r.stderr
    assert "zero (not given): lambda_pd, lambda_pc, lambda_gd, lambda_gc" in r.stdout
    rows = _rows(tmp_path / "o" / "branch.csv")
    c = gp.dimensionless()
    br = nvh.attach(frequency_response(c.params, c.omega_from_rpm(2000.0), c.omega_from_rpm(6000.0)), c)
    assert len(rows) == len(br.points)
    for name in ("rpm", "dte_rms_um", "force_max_N", "dynamic_factor", "dte_o1_um", "force_o3_N"):
        np.testing.assert_allclose([float(q[name]) for q in rows], br.columns[name], rtol=1e-12)
    assert float(rows[0]["rpm"]) == pytest.approx(2000.0, rel=1e-12)
    doc = json.loads((tmp_path / "o" / "branch.json").read_text())
    assert doc["physical"]["gear_pair"]["z_p"] == 11 and "dte_o5_um" in doc["points"][0]
    assert (tmp_path / "o" / "frf.png").stat().st_size > 10_000


def test_cli_dimensionless_has_no_si_columns(tmp_path):
    r = _cli("frf", "--omega-min", "0.3", "--omega-max", "0.5", "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 0, r.stderr
    head = (tmp_path / "o" / "branch.csv").read_text().splitlines()[0]
    assert "rpm" not in head and "dte_rms_um" not in head
    assert "dte_rms_um" not in json.loads((tmp_path / "o" / "branch.json").read_text())["points"][0]


def test_cli_sweep_in_rpm_matches_the_hbm(tmp_path):
    """sweep --gear-pair --rpm: time integration at nominal rpm; each period-one point's DTE RMS [µm] equals
    the stable HBM solution's there (1e-6: both resolve the same orbit)."""
    from hbm_core.frf.response import frequency_response, solutions_at
    r = _cli("sweep", "--gear-pair", "truck-axle", "--rpm", "2000", "4000", "--points", "3", "--direction", "up",
             "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "o" / "sweep.csv")
    assert [float(q["rpm"]) for q in rows] == [2000.0, 3000.0, 4000.0]
    c = ph.truck_axle().dimensionless()
    br = frequency_response(c.params, c.omega_from_rpm(1900.0), c.omega_from_rpm(4100.0))
    for q in rows:
        assert q["period"] == "1"
        (s,) = [s for s in solutions_at(br, float(q["omega"])) if s.stable]
        hbm = nvh.point_columns(s, br.params, c)
        for k in ("dte_rms_um", "force_max_N", "dte_o1_um", "dte_o2_um"):
            assert float(q[k]) == pytest.approx(hbm[k], rel=1e-6), k


@pytest.mark.parametrize("args, words", [
    (["frf", "--omega-min", "1000", "--omega-max", "5000"], "--omega-min = 1000 looks like a speed in rpm"),
    (["frf", "--gear-pair", "paper-4.1", "--omega-min", "1000", "--omega-max", "5000"],
     "1000 rpm is omega~ = 0.2259"),
    (["sweep", "--omega-min", "0.5", "--omega-max", "3000", "--points", "3"], "--omega-max = 3000 looks like"),
    (["run", "--omega", "4000"], "--at-rpm RPM"),
    (["frf", "--rpm", "1000", "2000"], "--rpm needs --gear-pair"),
    (["sweep", "--mesh-hz", "100", "200", "--points", "3"], "--mesh-hz needs --gear-pair"),
    (["frf", "--gear-pair", "truck-axle", "--set", "r_k=1"], "--gear-pair replaces --preset/--config/--set"),
    (["frf", "--gear-pair", "truck-axle", "--omega-n", "100"], "--omega-n"),
    (["frf", "--gear-pair", "no-such-pair"], "--gear-pair no-such-pair is neither a file nor a preset"),
    (["sweep", "--points", "3"], "are required (or --rpm MIN MAX"),
    (["frf", "--panels", "dte,bogus"], "--panels must be"),
])
def test_cli_refusals_before_any_work(tmp_path, args, words):
    out = tmp_path / "o"
    r = _cli(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert not out.exists()


def test_cli_warns_in_one_line(tmp_path):
    gp = ph.truck_axle().to_dict() | {"damping_ratio": 0.5}
    f = tmp_path / "pair.toml"
    with pytest.warns(ph.PhysicalWarning):
        f.write_text(ph.dumps_gear_pair(ph.GearPair(**gp)), encoding="utf-8")
    r = _cli("frf", "--gear-pair", str(f), "--rpm", "1000", "1500", "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == ("hbm-core: warning: damping_ratio = 0.5 is outside the usual range 0.005 ... 0.2 "
                                "(the mesh damping ratio; c_d1 = 2 ratio sqrt(k_d1 m_ed1))")


def test_run_passes_every_series_to_the_fmu():
    """run's FMU start values: every series coefficient the FMU has, 0 where the parameter set has none (not the
    FMU's Table 1 start values)."""
    from hbm_core.cli.run import _fmu_params
    p = ph.truck_axle().dimensionless().params
    s = _fmu_params(p)
    assert (s["k_d2"], s["k_d3"], s["k_d4"], s["k_d5"], s["k_d6"]) == (p.k_d[0], 0.0, p.k_d[2], 0.0, 0.0)
    assert s["lambda_pd2"] == 0.0 and s["e2"] == p.e[0] and s["e5"] == p.e[3]
    with pytest.raises(ParameterError, match="harmonics"):
        _fmu_params(p.replace(k_d=[0.0] * 7 + [0.01]))


# ------------------------------------------------------------------ 5. run-up / run-down with order tracking
@pytest.fixture(scope="module")
def light_load_runs():
    """The light-load pair (contact loss and folds near resonance): its HBM branch with SI columns and a slow
    run-up and run-down (2000 rpm/s: the mesh mode's decay time 1 / (zeta omega_n) = 2.8 ms is 6 rpm)."""
    from hbm_core.frf.response import frequency_response
    from hbm_core.timedomain.runup import rate_from_rpm_per_s, run_up
    c = ph.light_load().dimensionless()
    lo, hi = c.omega_from_rpm(4000.0), c.omega_from_rpm(7000.0)
    br = nvh.attach(frequency_response(c.params, lo, hi), c)
    w = rate_from_rpm_per_s(2000.0, c)
    runs = {d: run_up(c.params, a, b, w).in_si(c, 2000.0) for d, (a, b) in (("up", (lo, hi)), ("down", (hi, lo)))}
    runs["down_slow"] = run_up(c.params, hi, lo, rate_from_rpm_per_s(250.0, c)).in_si(c, 250.0)
    return c, br, runs


def _stable_pieces(br, name="dte_o1_um"):
    from hbm_core.plotting.figures import _pieces
    rpm, y = br.columns["rpm"], br.columns[name]
    return [(rpm[a:b], y[a:b]) for a, b, s in _pieces(br) if s and b - a >= 2]


def _fold_rpms(c, br):
    return sorted(c.rpm_from_omega(e.omega) for e in br.events_of("fold"))


def test_runup_follows_the_stable_hbm_branch(light_load_runs):
    """Away from the folds (3 % in rpm) the tracked order-1 DTE amplitude equals that of a stable HBM solution at
    the same speed within 2 %, on the run-up and on the run-down."""
    c, br, runs = light_load_runs
    folds = _fold_rpms(c, br)
    assert len(folds) == 2
    pieces = _stable_pieces(br)
    for d, r in ((d, runs[d]) for d in ("up", "down")):
        assert r.success
        checked = 0
        for rpm, amp in zip(r.rpm, r.orders[:, 0]):
            if min(abs(rpm - f) / f for f in folds) < 0.03 or not 4100 < rpm < 6900:
                continue
            cands = [np.interp(rpm, x[np.argsort(x)], y[np.argsort(x)]) for x, y in pieces
                     if x.min() <= rpm <= x.max()]
            assert cands, (d, rpm)
            err = min(abs(amp - v) / v for v in cands)
            assert err < 0.02, (d, rpm, amp, cands)
            checked += 1
        assert checked > 50


def test_runup_jumps_after_the_folds_by_a_delay_that_grows_with_the_rate(light_load_runs):
    """The largest step of the tracked order-1 amplitude follows the HBM's fold: the upper fold on the run-up
    (jump up), the lower fold on the run-down (jump down), after it in the run's direction (the motion takes
    time to leave the vanished orbit while the speed ramps on) and within 2 % of it at 2000 rpm/s; a run-down
    at 250 rpm/s jumps nearer the fold than at 2000 rpm/s, by more than their windows' resolution."""
    from hbm_core.timedomain.runup import jump_after_fold
    c, br, runs = light_load_runs
    lower, upper = _fold_rpms(c, br)
    jumps = {}
    for d, fold, sign in (("up", upper, 1), ("down", lower, -1), ("down_slow", lower, -1)):
        r = runs[d]
        step = np.diff(r.orders[:, 0])
        i = int(np.argmax(np.abs(step)))
        j = jumps[d] = jump_after_fold(r.rpm, r.orders[:, 0], [lower, upper], r.direction)
        assert j.fold == fold and -j.resolution < j.delay < 0.02 * fold, (d, j, fold)
        assert np.sign(step[i]) == sign
        # a jump, not a slope: across 2 % of speed around it the amplitude changes by more than 30 %
        rc = 0.5 * (r.rpm[i] + r.rpm[i + 1])
        a0, a1 = (np.interp(rc * (1 - sign * 0.01 * k), r.rpm[::sign], r.orders[::sign, 0]) for k in (1, -1))
        assert abs(a1 - a0) > 0.3 * min(a0, a1), (d, a0, a1)
    assert jumps["down_slow"].delay + jumps["down_slow"].resolution < jumps["down"].delay - jumps["down"].resolution


def test_order_tracking_of_a_known_signal():
    """track_orders on y = 2 cos(phi) + 0.5 sin(3 phi) sampled unevenly in phase: the amplitudes 2, 0, 0.5."""
    from hbm_core.timedomain.runup import track_orders, waterfall
    t = np.linspace(0, 40, 20001)
    phi = 3.0 * t + 0.05 * t**2
    y = 2 * np.cos(phi) + 0.5 * np.sin(3 * phi)
    _, a = track_orders(phi, y, window=4, orders=3)
    np.testing.assert_allclose(a, np.tile([2.0, 0.0, 0.5], (len(a), 1)), atol=2e-4)
    st, f, spec = waterfall(t, 1.5 * np.sin(2 * np.pi * 1.25 * t), block=2048)
    assert f[np.argmax(spec[3])] == pytest.approx(1.25, abs=f[1])
    assert spec[3].max() == pytest.approx(1.5, rel=0.02)


@pytest.mark.parametrize("kw, name", [({"rate": 0.0}, "rate"), ({"omega_end": 0.5}, "omega_start/omega_end"),
                                      ({"orders": 20}, "orders"), ({"omega_start": 0.0}, "omega_start")])
def test_runup_refusals(kw, name):
    from hbm_core.timedomain.runup import run_up
    args = dict(omega_start=0.5, omega_end=0.6, rate=1e-4) | kw
    with pytest.raises(ParameterError) as e:
        run_up(ph.light_load().dimensionless().params, **args)
    assert e.value.name == name


@pytest.mark.slow
def test_cli_runup(tmp_path):
    r = _cli("runup", "--gear-pair", "light-load", "--rpm", "4000", "7000", "--rate", "4000", "--out",
             str(tmp_path / "o"), "--plot")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "o" / "runup.csv")
    assert {q["direction"] for q in rows} == {"up", "down"} and "dte_o3_um" in rows[0]
    assert "HBM fold (a jump of a run-up or run-down) at" in r.stdout
    assert r.stdout.count("the run jumps after the fold by a delay that grows with the rate") == 2, r.stdout
    import json
    jumps = [run["jump"] for run in json.loads((tmp_path / "o" / "runup.json").read_text())["runs"]]
    assert all(j["after_fold_rpm"] and j["delay_rpm"] > -j["window_rpm"] for j in jumps), jumps
    assert (tmp_path / "o" / "runup.png").stat().st_size > 20_000
    assert (tmp_path / "o" / "campbell.png").stat().st_size > 20_000
    for args, words in ((["--rpm", "4000", "7000"], "runup needs --gear-pair"),
                        (["--gear-pair", "light-load"], "runup needs --rpm"),
                        (["--gear-pair", "light-load", "--rpm", "4000", "7000", "--rate", "1e-6"], "mesh periods")):
        r = _cli("runup", *args, "--out", str(tmp_path / "x"))
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "x").exists()


# ------------------------------------------------------------------ the FMU in physical mode (its current interface)
@pytest.mark.parametrize("name, rpms", [("truck-axle", (2500.0, 4000.0)), ("light-load", (3000.0, 8000.0))])
def test_fmu_physical_mode_dte_rms_equals_the_si_path(unzipdir, name, rpms):
    """The FMU in units = physical with the gear pair's SI parameters (I_g, the damping ratio, k_c1, the
    stiffness harmonics in N/m, TE in m: fmu_src.si.gear_pair_start_values), started on the HBM orbit
    (init = hbm) at a pinion speed in rad/s and the pinion torque in N.m: the RMS of dte_m over one mesh
    period equals the SI column of the HBM solution at that speed, to 1e-7 (time integration at rtol 1e-10
    on a trapezoidal rule of 256 samples of a smooth orbit)."""
    from fmu_helpers import Runner
    from fmu_src.si import gear_pair_start_values
    from hbm_core.frf.response import frequency_response, solutions_at
    gp = PAIRS.get(name, ph.light_load)()
    c = gp.dimensionless()
    for rpm in rpms:
        w = c.omega_from_rpm(rpm)
        (s,) = solutions_at(frequency_response(c.params, 0.9 * w, 1.1 * w), w)
        si = nvh.point_columns(s, c.params, c)
        start = gear_pair_start_values(gp) | dict(frequency_input="pinion_speed", pinion_speed=rpm * 2 * math.pi / 60,
                                                  init="hbm", rtol=1e-10, atol=1e-12)
        assert start["I_g"] == gp.I_g and start["damping_ratio"] == gp.damping_ratio and "sigma" not in start
        run = Runner(unzipdir, start)
        assert not run.errors() and run.get("sigma") == pytest.approx(c.params.sigma, rel=1e-14)
        T = 2 * math.pi / (w * c.scales.omega_n)      # one mesh period [s]
        dte = []
        for _ in range(256):
            assert run.step(T / 256) == "ok"
            dte.append(run.get("dte_m"))
        run.free()
        rms = 1e6 * float(np.std(dte))
        assert rms == pytest.approx(si["dte_rms_um"], rel=1e-7), (name, rpm)


# ------------------------------------------------------------------ 4. figures
def test_si_figures(branches, tmp_path):
    from hbm_core.plotting.figures import SI_PANELS, save, si_frf_figure
    from hbm_core.results.branch import Branch
    c, br = branches["paper-4.1"]
    fig = si_frf_figure(br, panels=tuple(SI_PANELS))
    axes = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    assert [a.get_ylabel() for a in axes[:len(SI_PANELS)]] == [v[1] for v in SI_PANELS.values()]
    assert axes[-1].get_xlabel() == "pinion speed [rpm]"
    assert any(ch.get_xlabel() == "mesh frequency [Hz]" for a in axes for ch in a.child_axes)
    save(fig, tmp_path / "f.png")
    with pytest.raises(ParameterError, match="needs a gear pair"):
        si_frf_figure(Branch(br.params, br.solver, br.points))
    with pytest.raises(ParameterError, match="panels"):
        si_frf_figure(br, panels=("bogus",))


def test_fmu_config_file_gear_pair_table(unzipdir, tmp_path):
    """The FMU's config_file takes the [gear_pair] table (the SI description: I_g, damping ratio, TE in m):
    in units = physical with the pinion speed and torque in SI, the DTE RMS of one mesh period equals the SI
    path's (1e-7); the table's PhysicalWarnings are logged as Warnings; dimensionless keys beside it: Error."""
    from fmu_helpers import Runner
    from hbm_core.frf.response import frequency_response, solutions_at
    gp = ph.light_load()
    c = gp.dimensionless()
    cfg = tmp_path / "pair.toml"
    cfg.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    rpm = 3000.0
    w = c.omega_from_rpm(rpm)
    (s,) = solutions_at(frequency_response(c.params, 0.9 * w, 1.1 * w), w)
    si = nvh.point_columns(s, c.params, c)
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), frequency_input="pinion_speed",
                                pinion_speed=rpm * 2 * math.pi / 60, pinion_torque=gp.T_p, z_p=gp.z_p, z_g=gp.z_g,
                                init="hbm", rtol=1e-10, atol=1e-12))
    T = 2 * math.pi / (w * c.scales.omega_n)
    dte = []
    for _ in range(256):
        assert run.step(T / 256) == "ok"
        dte.append(run.get("dte_m"))
    run.free()
    assert 1e6 * float(np.std(dte)) == pytest.approx(si["dte_rms_um"], rel=1e-7)
    bad = tmp_path / "bad.toml"
    with pytest.warns(ph.PhysicalWarning):
        bad.write_text(ph.dumps_gear_pair(ph.GearPair(**(gp.to_dict() | {"damping_ratio": 0.5}))), encoding="utf-8")
    run = Runner(unzipdir, dict(units="physical", config_file=str(bad), init="rest"))
    assert any("damping_ratio = 0.5" in m and "usual range" in m for m in run.messages("warning"))
    run.free()
    bad.write_text("zeta = 0.05\n" + ph.dumps_gear_pair(gp), encoding="utf-8")
    run = Runner(unzipdir, dict(units="physical", config_file=str(bad)), init=False)
    assert run.initialize() == "error"
    assert any("must hold one [gear_pair] table" in m and "zeta are for units = dimensionless" in m
               for m in run.errors())
    run.free()


def test_fmu_parameters_read_back_the_values_in_use(unzipdir, tmp_path):
    """After initialisation every parameter reads back the value in use, also from config_file. units =
    physical with a [gear_pair] table: the SI parameters give the table's values (I_g, the damping ratio and
    the c_d1 it means, TE in m), the dimensionless ones those of Eq. (31) in use (sigma, zeta, the series), the
    tooth counts the table's; an SI parameter the importer set (k_c1) keeps its value and acts (r_k).
    units = dimensionless: the SI parameters read back what the dimensionless set implies (I_g from sigma,
    TE = e b). Without a file the start values read back unchanged, bit for bit."""
    from fmu_helpers import Runner
    gp = ph.light_load()
    c = gp.dimensionless()
    cfg = tmp_path / "pair.toml"
    cfg.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    run = Runner(unzipdir, dict(units="physical", config_file=str(cfg), init="rest", k_c1=0.9 * gp.k_d1,
                                pinion_torque=gp.T_p))
    names = ("sigma", "zeta", "r_k", "r_da", "k_d2", "k_d3", "e3", "lambda_pd2", "b", "k_d1", "I_p", "lambda_pd1",
             "lambda_gd1", "z_p", "z_g", "omega_n", "I_g", "damping_ratio", "c_d1", "c_c1", "k_c1", "te_sin1",
             "te_cos1", "k_d_cos1", "k_c_cos1")
    got = dict(zip(names, run.get(*names)))
    assert not run.messages("warning"), run.messages("warning")
    run.free()
    c_d1 = 2 * gp.damping_ratio * math.sqrt(gp.k_d1 * gp.m_ed1)
    want = dict(sigma=c.params.sigma, zeta=c.params.zeta, r_k=0.9, r_da=1.0, k_d2=0.08, k_d3=0.0, e3=0.1,
                lambda_pd2=0.0, b=gp.b, k_d1=gp.k_d1, I_p=gp.I_p, lambda_pd1=gp.lambda_pd1, lambda_gd1=gp.lambda_gd1,
                z_p=9, z_g=41, omega_n=c.scales.omega_n, I_g=gp.I_g, damping_ratio=gp.damping_ratio, c_d1=c_d1,
                c_c1=c_d1, k_c1=0.9 * gp.k_d1, te_sin1=5e-6, te_cos1=0.0, k_d_cos1=8e6, k_c_cos1=8e6)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-300), k
    # units = dimensionless, sigma and e3 set: I_g, the damping ratio and the TE in m follow them
    run = Runner(unzipdir, dict(init="rest", sigma=1.5, e3=0.25))
    d = PHYSICAL_DEFAULTS
    assert run.get("I_g") == pytest.approx(d["I_p"] * d["lambda_gd1"]**2 / (1.5 * d["lambda_pd1"]**2), rel=1e-14)
    assert run.get("te_sin1") == pytest.approx(0.25 * d["b"], rel=1e-14)
    assert run.get("damping_ratio") == pytest.approx(0.03 * 2.5, rel=1e-14)
    run.free()
    run = Runner(unzipdir, dict(init="rest"))
    md_start = {v.name: v.start for v in run.md.modelVariables}
    for k in ("sigma", "zeta", "k_d2", "e3", "b", "k_d1", "I_p", "z_p", "I_g", "damping_ratio", "te_sin1", "k_d_cos1"):
        assert run.get(k) == type(run.get(k))(md_start[k]), k
    run.free()


def test_fmu_parameters_without_effect_in_the_mode_are_errors(unzipdir, tmp_path):
    """A parameter set away from its start value that has no effect in the unit mode is fmi2Error at
    fmi2ExitInitializationMode naming it and what to set instead: a dimensionless one (sigma, a series
    coefficient) in units = physical, an SI one (I_g) in units = dimensionless. Setting its start value, or
    writing back the value it read (a master that copies every parameter), is not refused. Both damping
    forms at once is an error, with the library's message; the config_file's T_p that a set torque input
    overrides is a notice (status OK: the master gives the torque). (The
    inputs that the mode does not read are Warnings: test_fmu_interface.)"""
    from fmu_helpers import Runner
    from fmu_src.si import si_starts
    for start, words in ((dict(units="physical", sigma=0.5, e3=0.2), ("2 parameters", "sigma = 0.5, e3 = 0.2", "sigma: I_g",
                                                                     "e3: te_sin1")),
                         (dict(units="physical", c_d3=0.1), ("c_d3", "damping variation has no SI parameter")),
                         (dict(I_g=0.5), ("I_g", "units = dimensionless", "I_g: sigma")),
                         (dict(te_cos2=1e-6), ("te_cos2", "te_cos2: e4 (= te_cos2 / b)")),
                         (dict(units="physical", damping_ratio=0.05, c_d1=100.0),     # GearPair's own message
                          ("damping_ratio/c_d1 = (0.05, 100.0)", "give exactly one"))):
        r = Runner(unzipdir, start, init=False)
        assert r.initialize() == "error", start
        assert any(all(w in m for w in words) for m in r.errors()), (start, r.errors())
        r.free()
    # start values, and what a start read back, are accepted
    r = Runner(unzipdir, dict(units="physical", sigma=ph.Params().sigma, e3=ph.Params().e[1],
                              I_g=si_starts()["I_g"]))
    assert not r.errors()
    got = dict(zip(("sigma", "zeta", "k_d2"), r.get("sigma", "zeta", "k_d2")))
    r.free()
    r = Runner(unzipdir, dict(units="physical", I_g=0.3), init=False)
    r.initialize()
    back = r.get("sigma", "zeta", "k_d2")
    r.free()
    r = Runner(unzipdir, dict(units="physical", I_g=0.3, sigma=back[0], zeta=back[1], k_d2=back[2]))
    assert not r.errors() and back[0] != got["sigma"]
    r.free()
    gp = ph.light_load()
    cfg = tmp_path / "pair.toml"
    cfg.write_text(ph.dumps_gear_pair(gp), encoding="utf-8")
    r = Runner(unzipdir, dict(units="physical", config_file=str(cfg), init="rest", pinion_torque=30.0))
    assert any("T_p = 20.0 N.m is not used" in m and "pinion_torque, set to 30.0" in m for m in r.messages("ok"))
    assert not r.messages("warning") and r.get("pinion_torque") == 30.0
    r.free()
    # SI parameters of one's own beside excitation terms left at their start values: listed at initialisation
    # (not inherited silently), as a notice (status OK, logInit: a Warning would stop a strict master);
    # with every term set, or nothing set at all, not listed
    from fmu_src.si import gear_pair_start_values
    r = Runner(unzipdir, dict(units="physical", I_g=0.3, k_d_cos1=1e7))
    kept = [m for m in r.messages("ok") if "excitation terms keep their start values" in m]
    assert not [m for m in r.messages("warning") if "excitation terms" in m]
    r.free()
    assert len(kept) == 1 and "k_d_sin1 = 3.528e+06" in kept[0] and "te_sin1 = -1e-05" in kept[0]
    assert "k_d_cos1" not in kept[0] and "a term not given is zero" in kept[0]
    for start in (gear_pair_start_values(gp), dict(units="physical")):
        r = Runner(unzipdir, start)
        assert not [m for m in r.messages("ok", "warning") if "excitation terms" in m], start
        r.free()


def test_cli_simulate_a_gear_pair_in_si(fmu_path, tmp_path):
    """simulate FMU --gear-pair light-load --at-rpm 3000 --start init=hbm: the FMU in units = physical with the
    gear pair's SI parameters; the DTE RMS over the last 10 of its 50 mesh periods (100 samples each, the
    defaults) equals the HBM solution's SI column at that speed (1e-6), and the plot is in µm, N and s.
    Refused in one line, exit 2: --at-rpm without --gear-pair, --gear-pair without a speed or with units
    given, and a dimensionless parameter on top of it."""
    from hbm_core.frf.response import frequency_response, solutions_at
    from hbm_core.plotting.figures import simulation_figure
    gp = ph.light_load()
    c = gp.dimensionless()
    w = c.omega_from_rpm(3000.0)
    (s,) = solutions_at(frequency_response(c.params, 0.9 * w, 1.1 * w), w)
    want = nvh.point_columns(s, c.params, c)["dte_rms_um"]
    r = _cli("simulate", fmu_path, "--gear-pair", "light-load", "--at-rpm", "3000", "--start", "init=hbm",
             "--start", "rtol=1e-10", "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "o" / "simulation.csv")
    assert len(rows) == 5001
    t = np.array([float(q["time"]) for q in rows])
    assert t[-1] == pytest.approx(50 * 2 * math.pi / (9 * 3000 * 2 * math.pi / 60), rel=1e-12)   # 50 periods [s]
    dte = np.array([float(q["dte_m"]) for q in rows])[-1000:]      # the last 10 periods, 100 samples each
    assert 1e6 * float(np.std(dte)) == pytest.approx(want, rel=1e-6)
    res = np.array([tuple(float(q[k]) for k in ("time", "x", "x_m", "dte_m", "mesh_force_N", "contact")) for q in rows],
                   dtype=[(k, float) for k in ("time", "x", "x_m", "dte_m", "mesh_force_N", "contact")])
    fig = simulation_figure(res, physical=True)
    labels = [a.get_ylabel() for a in fig.axes]
    assert labels[0].startswith("x, DTE [µm]") and "±50 µm" in labels[0] and labels[1] == "mesh force [N]"
    assert fig.axes[-1].get_xlabel() == "time [s]"
    for args, words in ((["--at-rpm", "3000"], "--at-rpm needs --gear-pair"),
                        (["--gear-pair", "light-load"], "--gear-pair needs the speed: --at-rpm RPM"),
                        (["--gear-pair", "light-load", "--at-rpm", "3000", "--start", "units=dimensionless"],
                         "leave --start units out"),
                        (["--gear-pair", "light-load", "--at-rpm", "3000", "--start", "sigma=0.4"], "sigma: I_g")):
        r = _cli("simulate", fmu_path, *args, "--out", str(tmp_path / "bad"))
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.slow
def test_cli_bifurcation_around_a_gear_pair(tmp_path):
    """bifurcation --gear-pair light-load --rpm: the diagram of the pair's conversion over the converted
    range (the same Poincare samples as diagram() of the API), with rpm, mesh_hz and the samples in µm
    (1e6 b x~) as columns, the SI branch columns in the JSON, and x in µm against an rpm axis in the plot."""
    from hbm_core.timedomain.bifurcation import diagram
    gp = ph.light_load()
    c = gp.dimensionless()
    r = _cli("bifurcation", "--gear-pair", "light-load", "--rpm", "4500", "6500", "--points", "4", "--depth", "0",
             "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "o" / "bifurcation.csv")
    doc = json.loads((tmp_path / "o" / "bifurcation.json").read_text())
    om = sorted({float(q["omega"]) for q in rows})
    assert om[0] == pytest.approx(c.omega_from_rpm(4500.0), rel=1e-9) and len(om) == 4
    api = {(p.omega, p.direction): p.poincare for p in diagram(c.params, om)}
    for q in rows:
        w = float(q["omega"])
        assert float(q["rpm"]) == pytest.approx(c.rpm_from_omega(w), rel=1e-14)
        assert float(q["poincare_x_um"]) == pytest.approx(1e6 * gp.b * float(q["poincare_x"]), rel=1e-14)
        assert any(float(q["poincare_x"]) == pytest.approx(v, rel=1e-12) for v in api[(w, q["direction"])])
    assert doc["physical"]["gear_pair"]["z_p"] == 9 and "dte_rms_um" in doc["branches"]["branch"]["points"][0]
    d0 = _cli("bifurcation", "--omega-min", "0.8", "--omega-max", "0.9", "--points", "2", "--depth", "0",
              "--out", str(tmp_path / "d"), "-q")
    assert d0.returncode == 0 and "rpm" not in (tmp_path / "d" / "bifurcation.csv").read_text().splitlines()[0]


@pytest.mark.slow
def test_cli_study_around_a_gear_pair(tmp_path):
    """study fig7 --gear-pair light-load: each curve is the pair's conversion with the curve's r_k (the same
    branch as the API's), its CSV has the SI columns, the document names the gear pair; the same folder
    without --gear-pair does not reuse those curves (the base is part of the cache's signature)."""
    from hbm_core.frf.response import frequency_response
    gp = ph.light_load()
    c = gp.dimensionless()
    r = _cli("study", "fig7", "--gear-pair", "light-load", "--out", str(tmp_path / "s"))
    assert r.returncode == 0, r.stderr
    # light-load never reaches the coast flank: r_k changes nothing, and the run says so
    assert "the 5 curves coincide: r_k has no effect" in r.stdout and "coast flank is never reached" in r.stdout
    doc = json.loads((tmp_path / "s" / "fig7.json").read_text())
    assert doc["gear_pair"]["z_p"] == 9 and doc["gear_pair"]["b"] == gp.b
    rows = _rows(tmp_path / "s" / "fig7_r_k_0.25.csv")
    br = nvh.attach(frequency_response(c.params.replace(r_k=0.25), 0.2, 2.5), c)
    assert len(rows) == len(br.points)
    np.testing.assert_allclose([float(q["rms"]) for q in rows], br.rms, rtol=1e-12)
    np.testing.assert_allclose([float(q["dte_rms_um"]) for q in rows], br.columns["dte_rms_um"], rtol=1e-12)
    r = _cli("study", "fig7", "--out", str(tmp_path / "s"))
    assert r.returncode == 0 and "reused" not in r.stdout + r.stderr
    assert "gear_pair" not in json.loads((tmp_path / "s" / "fig7.json").read_text())
    assert "dte_rms_um" not in (tmp_path / "s" / "fig7_r_k_0.25.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("name, rpms", [("paper-4.1", (1500.0, 6000.0)), ("truck-axle", (2500.0, 4000.0))])
def test_fmu_physical_mode_equals_its_dimensionless_mode_after_conversion(unzipdir, name, rpms):
    """The same gear pair through the FMU twice, started on the HBM orbit at each speed: in units = physical
    with its SI parameters (time in s, pinion speed in rad/s, torque in N m) and in units = dimensionless
    with its conversion (run's _fmu_params, omega~, T~p, steps of omega_n h): dte_m equals b dte, and the
    DTE RMS over one mesh period agrees, to 1e-12 (relative, the same integration in two unit systems)."""
    from fmu_helpers import Runner
    from fmu_src.si import gear_pair_start_values
    from hbm_core.cli.run import _fmu_params
    gp = PAIRS[name]()
    c = gp.dimensionless()
    for rpm in rpms:
        w = c.omega_from_rpm(rpm)
        T = 2 * math.pi / (w * c.scales.omega_n)      # one mesh period [s]
        si = Runner(unzipdir, gear_pair_start_values(gp) | dict(pinion_speed=rpm * 2 * math.pi / 60, init="hbm"))
        dl = Runner(unzipdir, _fmu_params(c.params) | dict(omega=w, Tp=c.params.Tp, init="hbm"))
        assert not si.errors() and not dl.errors()
        a, b = [], []
        for _ in range(128):
            assert si.step(T / 128) == "ok" and dl.step(T / 128 * c.scales.omega_n) == "ok"
            a.append(si.get("dte_m"))
            b.append(gp.b * dl.get("dte"))
        si.free()
        dl.free()
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * gp.b)
        assert float(np.std(a)) == pytest.approx(float(np.std(b)), rel=1e-12)


# ------------------------------------------------------------------ the SI fields, declared once (gear_fields)
def test_the_whole_physical_range_is_checked_at_construction():
    """A quantity that sets a scale must lie in PHYS_MIN ... PHYS_MAX, where every scale (m_ed1, omega_n,
    its square, force, torque) is a normal float: refused by GearPair itself, naming the field and range."""
    d = ph.truck_axle().to_dict()
    for k, v in (("I_g", 1e300), ("k_d1", 1e-300), ("b", 5e-324), ("c_d1", 1e31)):
        dd = {kk: vv for kk, vv in d.items() if kk != "damping_ratio"} | {"c_d1": 10.0} if k == "c_d1" else dict(d)
        with pytest.raises(ParameterError) as e:
            ph.GearPair(**(dd | {k: v}))
        assert e.value.name == k and "1e-30" in str(e.value) and "1e+30" in str(e.value)


def test_the_field_table_is_the_gear_pairs_fields():
    """GEAR_PAIR_FIELDS lists every GearPair field once; its required fields are those without a default,
    and each field's FMI unit is declared."""
    import dataclasses
    from hbm_core.model.gear_fields import GEAR_PAIR_FIELDS, REQUIRED
    names = [f.name for f in dataclasses.fields(ph.GearPair) if f.name != "mesh"]   # mesh: data at several
    assert sorted(names) == sorted(GEAR_PAIR_FIELDS)                                 # torques, not a field
    assert set(REQUIRED) == {f.name for f in dataclasses.fields(ph.GearPair) if f.default is dataclasses.MISSING}
    assert {f.fmi_unit for f in GEAR_PAIR_FIELDS.values()} <= {"1", "m", "kg.m2", "N/m", "N.s/m", "N.m"}


def test_units_md_holds_the_generated_field_table():
    """docs/units.md's field table is the one generated from GEAR_PAIR_FIELDS (regenerate it with
    hbm_core.model.gear_fields.markdown_table() when a field changes)."""
    import pathlib
    from hbm_core.model.gear_fields import markdown_table
    text = (pathlib.Path(__file__).resolve().parents[3] / "docs" / "units.md").read_text(encoding="utf-8")
    start = "<!-- gear-pair-fields: generated by hbm_core.model.gear_fields.markdown_table() -->\n"
    assert start in text
    block = text.split(start, 1)[1].split("<!-- /gear-pair-fields -->", 1)[0]
    assert block == markdown_table()


def _declarations_elsewhere(root=None):
    """(file, line, field) of literals pairing an SI field name with a unit or a bound constant, outside
    hbm_core/model/gear_fields.py: dict entries {"I_g": ("kg.m2", ...)} or {"b": (1e-6, 1e-3)}, and tuples
    ("I_g", "kg m^2", ...) in hbm_core/ and fmu_src/; markdown table rows '| I_g | kg m^2 |' in docs/."""
    import ast
    import pathlib
    import re
    from hbm_core.model.gear_fields import FMI_UNITS, GEAR_PAIR_FIELDS
    root = root or pathlib.Path(__file__).resolve().parents[3]
    units = (set(FMI_UNITS) | set(FMI_UNITS.values())) - {"1"}
    names = set(GEAR_PAIR_FIELDS)

    def unit_or_bound(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return node.value in units
        if isinstance(node, ast.Tuple) and node.elts:
            first = node.elts[0]
            if isinstance(first, ast.Constant) and isinstance(first.value, str) and first.value in units:
                return True
            return len(node.elts) == 2 and all(isinstance(e, ast.Constant) and isinstance(e.value, (int, float))
                                                and not isinstance(e.value, bool) for e in node.elts)
        return False
    hits = []
    for base in ("hbm_core", "fmu_src"):
        for path in sorted((root / base).rglob("*.py")):
            if path.name == "gear_fields.py" and path.parent.name == "model":
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                pairs = []
                if isinstance(node, ast.Dict):
                    pairs = [(k, v) for k, v in zip(node.keys, node.values) if k is not None]
                elif isinstance(node, ast.Tuple) and len(node.elts) >= 2:
                    pairs = [(node.elts[0], node.elts[1])]
                for k, v in pairs:
                    if isinstance(k, ast.Constant) and k.value in names and unit_or_bound(v):
                        hits.append((str(path.relative_to(root)), node.lineno, k.value))
    row = re.compile(r"^\|\s*`?(\w+)`?\s*\|\s*([^|]+?)\s*\|")
    for path in sorted((root / "docs").glob("*.md")):
        text = path.read_text(encoding="utf-8")
        generated = text.split("<!-- gear-pair-fields:", 1)
        outside = generated[0] + (generated[1].split("<!-- /gear-pair-fields -->", 1)[1] if len(generated) > 1 else "")
        for i, line in enumerate(outside.splitlines(), 1):
            m = row.match(line)
            if m and m.group(1) in names and m.group(2) in units:
                hits.append((str(path.relative_to(root)), i, m.group(1)))
    return hits


def test_no_si_field_is_declared_outside_the_table():
    """Each SI field's unit and range is written once (hbm_core/model/gear_fields.py); a second literal
    pairing a field with a unit or a range is a copy that can drift."""
    assert _declarations_elsewhere() == []


def test_the_declaration_scan_finds_a_copy(tmp_path):
    """The scan above can fail: a module pairing I_g with its unit, as slave.py's SI_SCALARS did, is found."""
    fake = tmp_path / "repo"
    for sub in ("hbm_core", "fmu_src", "docs", "tests"):
        (fake / sub).mkdir(parents=True)
    (fake / "fmu_src" / "copy.py").write_text('SI = {"I_g": ("kg.m2", "gear inertia")}\nU = {"b": (1e-6, 1e-3)}\n')
    (fake / "docs" / "x.md").write_text("| `c_d1` | N s/m | mean damping |\n")
    assert sorted(h[2] for h in _declarations_elsewhere(fake)) == ["I_g", "b", "c_d1"]


def test_gear_pair_with_applies_the_gear_pairs_rules():
    """Set values on top of a base pair: a damping given replaces the base's (the ratio replaces c_d1 and
    c_c1 and vice versa); c_c1 beside a damping ratio is refused with GearPair's own message."""
    base = ph.truck_axle().to_dict()
    gp = ph.gear_pair_with(base, {"c_d1": 300.0, "c_c1": 200.0})
    assert gp.damping_ratio is None and (gp.c_d1, gp.c_c1) == (300.0, 200.0)
    assert ph.gear_pair_with(gp.to_dict(), {"damping_ratio": 0.07}).c_c1 is None
    with pytest.raises(ParameterError) as lib:
        ph.GearPair(**base, c_c1=100.0)
    with pytest.raises(ParameterError) as composed:
        ph.gear_pair_with(base, {"c_c1": 100.0})
    assert str(composed.value) == str(lib.value) and "goes with c_d1" in str(lib.value)


def test_zeta_comes_from_the_damping_ratio_directly():
    """Eq. (31b): zeta = damping_ratio / (1 + sigma) exactly (no round trip through c_d1); the same pair
    given by the equivalent c_d1 = 2 ratio sqrt(k_d1 m_ed1) has the same zeta to rounding."""
    gp = ph.truck_axle()
    p = gp.dimensionless().params
    assert p.zeta == gp.damping_ratio / (1.0 + p.sigma)
    d = {k: v for k, v in gp.to_dict().items() if k != "damping_ratio"}
    q = ph.GearPair(**d, c_d1=gp.c_d1_value).dimensionless().params
    assert q.zeta == pytest.approx(p.zeta, rel=1e-14) and q.r_da == p.r_da == 1.0


@pytest.mark.parametrize("key, value, words", [
    ("damping_ratio", 0.05, "zeta = damping_ratio / (1 + sigma) = 0.05 / (1 + 0.75) = 0.0285714 for this set"),
    ("te", 1e-6, "here it is e = te / b"),
    ("T_p", 50.0, "T~p = lambda_pd1 T_p / (b omega_n^2 I_p)"),
    ("pinion_torque", 50.0, "T~p = lambda_pd1 T_p / (b omega_n^2 I_p)"),    # the FMU's SI input, not Tp
    ("I_g", 0.1, "sigma = I_p lambda_gd1^2 / (I_g lambda_pd1^2)"),
])
def test_an_si_word_in_the_dimensionless_set_gives_the_conversion(key, value, words):
    """The SI damping_ratio is zeta (1 + sigma), not zeta: 'did you mean zeta' would steer the user to a
    number 1 + sigma times off; the refusal names the conversion (with sigma of the set)."""
    import hbm_core as hc
    with pytest.raises(ParameterError) as e:
        hc.baseline().replace(**{key: value})
    assert e.value.name == key and words in str(e.value)
