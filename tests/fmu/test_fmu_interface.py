"""The FMU's interface for drivelines, in fmpy and in the C master tests/fmi2_master.c:

1. start values and InitialUnknowns: what initialisation computes is initial="calculated" (read in
   Initialization Mode it is what the start gives), its declared dependencies are true, and no output
   depends on an input within a step;
2. Enumerations with an Integer way to choose everything, and an SSP package that starts on the HBM orbit;
3. SI units throughout in physical mode, which runs at its start values;
4. driveline ports: pinion speed in, mesh force and the mesh torques on pinion and gear out (Eqs. 1a-b,
   31l-m), against hbm_core on the HBM orbit;
5. a deterministic GUID and documentation/index.html.
"""

import math
import os
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description

import hbm_core as hc
from fmu_src.si import PHYSICAL_DEFAULTS, physical_starts
from fmu_src.variables import (ENUMERATIONS, SI_SERIES, dimensionless_model_names as _dimensionless_model_names,
                               si_names as _si_names, si_series_names)
from hbm_core.hbm.problem import HBMProblem, newton
from hbm_core.frf.initial import start_state
from hbm_core.model.equation import Model, rotation_radii
from hbm_core.model.physical import pinion_scales

from fmu_helpers import FmpyScript, Runner, enum_items, run_c

SCALES = pinion_scales(hc.baseline().sigma, PHYSICAL_DEFAULTS["b"], PHYSICAL_DEFAULTS["k_d1"],
                       PHYSICAL_DEFAULTS["I_p"], PHYSICAL_DEFAULTS["lambda_pd1"], PHYSICAL_DEFAULTS["lambda_gd1"])
Z_P = PHYSICAL_DEFAULTS["z_p"]


@pytest.fixture(scope="module")
def md(unzipdir):
    return read_model_description(unzipdir)


def _root(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _initial_unknowns(md):
    return [u.variable.name for u in md.initialUnknowns]


def _read_in_init(unzipdir, start, names):
    """Set start values, enter Initialization Mode and read the initial unknowns there."""
    r = Runner(unzipdir, start, init=False)
    r.fmu.enterInitializationMode()
    vals = [r.get(n) for n in names]
    r.free()
    return vals


def _num(line):
    """A script output line with its numbers as floats (the C master prints %.17g, fmpy repr)."""
    def tok(t):
        try:
            return float(t)
        except ValueError:
            return t
    return [tok(t) for t in line.split()]


def _same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


# ----------------------------------------------------------------------------- 1. start values
@pytest.mark.parametrize("start,expect", [
    (dict(init="rest", omega=0.6), "rest"),
    (dict(init="rest", omega=0.6, Tp=0.2), "rest"),
    (dict(init="state", x0=2.5, v0=-0.3, phi0=1.0), "state"),
    (dict(init="hbm", omega=0.6), "hbm"),
    (dict(units="physical", init="hbm", pinion_speed=0.6 * SCALES.omega_n / Z_P), "hbm"),
])
def test_initial_unknowns_hold_what_initialisation_computes(unzipdir, md, start, expect):
    """Read in Initialization Mode, after fmi2ExitInitializationMode and from hbm_core, the start is the
    same; the outputs declared exact (time_dimless, impacts) hold their start. Before: x, v, dte and
    mesh_force were exact with start 1.175, 0, 1.175, 0 (after init = hbm at 0.6: 1.7594, -1.1208, ...)."""
    names = _initial_unknowns(md)
    r = Runner(unzipdir, start, init=False)
    r.fmu.enterInitializationMode()
    in_init = {n: r.get(n) for n in names}
    assert r.status(r.fmu.exitInitializationMode) == "ok"
    after = {n: r.get(n) for n in names}
    exact = {v.name: v for v in md.modelVariables if v.causality == "output" and v.initial == "exact"}
    assert set(exact) == {"time_dimless", "impacts"}
    for n, v in exact.items():
        assert float(r.get(n)) == float(v.start), n
    r.free()
    assert in_init == after
    p = hc.baseline()
    if expect == "rest":
        x = Model(p.replace(Tp=start.get("Tp", p.Tp))).static_deflection(start.get("phi0", 0.0))
        assert after["x"] == x and after["v"] == 0.0
    elif expect == "state":
        assert (after["x"], after["v"], after["phase"]) == (2.5, -0.3, 1.0)
    else:
        w = start.get("omega", 0.6)
        s0 = start_state(p, w)
        assert after["x"] == pytest.approx(s0.x, abs=1e-9) and after["v"] == pytest.approx(s0.v, abs=1e-9)
        assert after["init_rms"] == pytest.approx(s0.point.rms, rel=1e-9) and after["init_solutions"] == 3
    # what the start gives, in both unit systems
    b, wn = SCALES.length, SCALES.omega_n
    assert after["x_m"] == pytest.approx(b * after["x"], rel=1e-15)
    assert after["v_m_s"] == pytest.approx(b * wn * after["v"], rel=1e-14, abs=1e-300)
    assert after["mesh_force_N"] == pytest.approx(SCALES.force * after["mesh_force"], rel=1e-14)
    assert after["omega_n"] == pytest.approx(wn, rel=1e-15) and after["gear_ratio"] == 4.3


def test_model_structure_declares_calculated_outputs_and_empty_output_dependencies(fmu_path, md):
    root = _root(fmu_path)
    by_index = {i + 1: sv for i, sv in enumerate(root.find("ModelVariables"))}
    outs = root.find("ModelStructure/Outputs")
    assert len(outs) == sum(sv.get("causality") == "output" for sv in by_index.values())
    for u in outs:
        assert u.get("dependencies") == "", by_index[int(u.get("index"))].get("name")
    iu = root.find("ModelStructure/InitialUnknowns")
    idx = [int(u.get("index")) for u in iu]
    assert idx == sorted(idx)
    for u in iu:
        sv = by_index[int(u.get("index"))]
        assert sv.get("causality") in ("output", "calculatedParameter") and sv.get("initial") == "calculated"
        assert sv[0].get("start") is None                      # calculated: no start value
        deps = [by_index[int(d)] for d in u.get("dependencies").split()]
        assert deps and all(d.get("causality") in ("parameter", "input") for d in deps)


#: perturbed value of a known: (variable type, value) -> another valid value
def _other(var, value, items):
    if var.type == "Enumeration" or var.name in items:
        n = len(items[var.name])
        return value % n + 1
    if var.type == "Integer":
        return value + 1
    if var.type == "String":
        return None  # config_file: a file of its own (below)
    return value * 1.1 + 0.013 if var.name not in ("x_switch_g",) else value + 0.1


def _perturbed_runs(unzipdir, md, base, knowns, cfg):
    """{known: {unknown: value}} with one known changed at a time, and the unperturbed values."""
    names = _initial_unknowns(md)
    items = enum_items(md)
    items.update({f"{n}_int": it for n, it in list(items.items())})
    ref = dict(zip(names, _read_in_init(unzipdir, base, names)))
    out = {}
    starts = {v.name: v.start for v in md.modelVariables}
    for k in knowns:
        var = next(v for v in md.modelVariables if v.name == k)
        cur = base.get(k, starts[k])
        if isinstance(cur, str) and cur in items.get(k, {}):
            cur = items[k][cur]
        if var.type == "Real":
            cur = float(cur)
        elif var.type in ("Integer", "Enumeration"):
            cur = int(cur)
        new = cfg if var.type == "String" else _other(var, cur, items)
        try:
            out[k] = dict(zip(names, _read_in_init(unzipdir, dict(base, **{k: new}), names)))
        except Exception:   # a perturbation the start cannot take (an error: not a dependency question)
            continue
    return ref, out


def test_initial_unknowns_depend_on_nothing_they_do_not_declare(unzipdir, md, tmp_path):
    """Change one known (parameter or input) at a time, in each start mode and unit system: every
    initial unknown that does not list it keeps its value, bit for bit (the declared dependencies are
    true, not merely 'depends on everything'). Sanity: the listed ones do change some of them."""
    cfg = tmp_path / "zeta.toml"
    cfg.write_text("zeta = 0.05\nsigma = 0.8\n")
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    knowns = [v.name for v in md.modelVariables if v.causality in ("parameter", "input")]
    state_like = ("x", "v", "dte", "mesh_force", "contact", "x_m", "v_m_s", "gear_mesh_torque",
                  "init_rms", "init_solutions")
    # HBM starts cost ~0.2 s each: there, the knowns some state-like unknown does not list
    hbm_knowns = [k for k in knowns if any(k not in deps[u] for u in state_like)]
    hbm_knowns += ["hbm_branch", "omega", "pinion_speed"]      # and some they list (sanity, below)
    cases = [(dict(init="rest", omega=0.6), knowns), (dict(init="state", x0=2.5, v0=-0.3), knowns),
             (dict(units="physical", init="rest"), knowns),
             (dict(init="hbm", omega=0.6), hbm_knowns),
             (dict(units="physical", init="hbm", pinion_speed=0.6 * SCALES.omega_n / Z_P), hbm_knowns)]
    changed = set()
    for base, ks in cases:
        ref, runs = _perturbed_runs(unzipdir, md, base, ks, str(cfg))
        # the parameters of the other unit mode are refused (set but without effect)
        unused = set(_dimensionless_model_names() if base.get("units") == "physical" else _si_names())
        assert not unused & set(runs), (base, sorted(unused & set(runs)))
        valid = [k for k in ks if k not in unused]
        assert len(runs) >= 0.8 * len(valid), (base, sorted(set(valid) - set(runs)))
        for k, vals in runs.items():
            for u, val in vals.items():
                if not _same(val, ref[u]):
                    assert k in deps[u], f"{u} changed with {k} ({ref[u]!r} -> {val!r}) in {base}"
                    changed.add((u, k))
    assert {("x", "Tp"), ("x", "omega"), ("x", "pinion_speed"), ("init_rms", "hbm_branch"), ("x", "init"),
            ("omega_n", "I_p"), ("omega_n", "I_g"), ("x", "k_d_cos1"), ("gear_ratio", "z_g"), ("gear_mesh_torque", "lambda_gd1"),
            ("phase", "phi0"), ("x", "config_file")} <= changed


def _outputs(md):
    return [v for v in md.modelVariables if v.causality == "output"]


def test_no_output_depends_directly_on_an_input_fmpy(unzipdir, md):
    """After a step, setting every input to another value changes no output until the next step (the
    Outputs' empty dependencies are true); the step after it does change them."""
    for start in (dict(init="hbm", omega=0.6), dict(units="physical", init="rest")):
        r = Runner(unzipdir, start)
        for _ in range(20):
            assert r.step(0.05 if "units" not in start else 0.05 / SCALES.omega_n) == "ok"
        names = [v.name for v in _outputs(md)]
        before = [r.get(n) for n in names]
        r.set(omega=0.9, Tp=0.3, mesh_frequency=2000.0, pinion_torque=30.0, pinion_speed=170.0)
        assert [r.get(n) for n in names] == before
        assert r.step(0.05 if "units" not in start else 0.05 / SCALES.omega_n) == "ok"
        assert r.get("x") != before[names.index("x")]
        r.free()


def test_no_output_depends_directly_on_an_input_c_master(master, unzipdir, md, vr):
    outs = ",".join(str(v.valueReference) for v in _outputs(md) if v.type == "Real")
    cmds = ["inst", "g", "seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit",
            "runv", 20, 0.05, outs, "setr", vr["omega"], 0.9, "setr", vr["Tp"], 0.3, "setr", vr["pinion_speed"], 170]
    cmds += sum((["getr", v.valueReference] for v in _outputs(md) if v.type == "Real"), [])
    cmds += ["runv", 1, 0.05, outs, "free"]
    rc, out, _, err = run_c(master, unzipdir, cmds)
    assert rc == 0, err[-2000:]
    vlines = [ln for ln in out if ln.startswith("v ")]
    last = [float(q) for q in vlines[19].split()[2:]]
    got = [float(ln.split()[2]) for ln in out if ln.startswith("getr ok")]
    assert got == last and [float(q) for q in vlines[20].split()[2:]] != last
    fm, _ = FmpyScript(unzipdir).run(cmds)
    assert [_num(ln) for ln in fm] == [_num(ln) for ln in out]   # and the same numbers in fmpy


# ----------------------------------------------------------------------------- 2. enumerations
def test_enumerations_and_their_integer_twins(fmu_path, md):
    root = _root(fmu_path)
    types = {st.get("name"): [(it.get("name"), int(it.get("value"))) for it in st.find("Enumeration")]
             for st in root.find("TypeDefinitions")}
    assert types["InitMode"] == [("rest", 1), ("state", 2), ("hbm", 3)]
    assert types["HbmBranch"] == [("stable-max", 1), ("stable-min", 2), ("max", 3), ("min", 4), ("index", 5)]
    assert types["Units"] == [("dimensionless", 1), ("physical", 2)]
    assert types["HbmFallback"] == [("error", 1), ("rest", 2), ("nearest", 3)]
    assert types["Coupling"] == [("speed", 1), ("flanges", 2)]
    assert set(types) == set(ENUMERATIONS)
    by_name = {v.name: v for v in md.modelVariables}
    for name, typ in (("init", "InitMode"), ("hbm_branch", "HbmBranch"), ("units", "Units"),
                      ("frequency_input", "FrequencyInput"), ("hbm_fallback", "HbmFallback"),
                      ("coupling", "Coupling")):
        v, a = by_name[name], by_name[f"{name}_int"]
        assert v.type == "Enumeration" and v.declaredType.name == typ and v.causality == "parameter"
        # the twin: an Integer parameter of its own, 0 (= as the Enumeration) ... number of items
        assert a.type == "Integer" and a.causality == "parameter" and a.valueReference != v.valueReference
        assert (a.start, a.min, a.max) == ("0", "0", str(len(ENUMERATIONS[typ])))
        assert a.description.startswith(f"0: as the Enumeration {name}; 1 ... {len(ENUMERATIONS[typ])}: the item")
    assert by_name["hbm_index"].type == "Integer"
    # the only String is config_file, and nothing needs it
    assert [v.name for v in md.modelVariables if v.type == "String"] == ["config_file"]
    assert by_name["config_file"].start == ""


def test_no_two_variables_are_aliases(md):
    """FMI 2.0 (2.2.7): variables of one base type with the same value reference are aliases, and only one
    of an alias set may have a start value. Integer and Enumeration share fmi2GetInteger/fmi2SetInteger,
    so they are one value-reference space. The FMU has no aliases at all."""
    group = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}
    seen = {}
    for v in md.modelVariables:
        key = (group[v.type], v.valueReference)
        assert key not in seen, f"{v.name} and {seen[key]} share value reference {v.valueReference}"
        seen[key] = v.name


def test_declared_min_max_are_what_the_set_calls_enforce(unzipdir, md):
    """Every min / max of the model description is a bound the set call enforces: the bound itself is
    accepted, the next value beyond it (an Integer +-1, a Real the next double) is fmi2Error naming the
    parameter. The closed ranges the slave checks are all declared (open ones, > 0, cannot be)."""
    bounded = {v.name: v for v in md.modelVariables if v.min is not None or v.max is not None}
    assert set(bounded) == {"zeta", "r_k", "r_da", "z_p", "z_g", "hbm_index", "hbm_harmonics", "hbm_omega_min",
                            "hbm_omega_max", "rtol", "atol", "units_int", "frequency_input_int", "init_int",
                            "hbm_branch_int", "hbm_fallback_int", "coupling_int", "pinion_speed_start",
                            # the physical quantities, 1e-30 ... 1e30 (every scale a normal float)
                            "b", "k_d1", "I_p", "lambda_pd1", "lambda_gd1",
                            # and those of the SI description: 1e-30 ... 1e30, or 0 ... 1e30
                            "I_g", "lambda_pc1", "lambda_gc1", "k_c1", "c_d1", "c_c1", "damping_ratio"}
    for name, v in bounded.items():
        assert v.causality == "parameter" and v.type in ("Real", "Integer"), name
        conv = float if v.type == "Real" else int
        for bound, away in ((v.min, -math.inf), (v.max, math.inf)):
            if bound is None:
                continue
            b = conv(bound)
            beyond = math.nextafter(b, away) if v.type == "Real" else b + (1 if away > 0 else -1)
            for value, ok in ((b, True), (beyond, False)):
                r = Runner(unzipdir, init=False)
                st = r.set(**{name: value})
                errs = r.errors()
                r.free()
                assert (st == "ok") == ok, (name, value, st, errs)
                if not ok:
                    assert any(f"parameter {name} = " in m and "is invalid" in m for m in errs), (name, errs)


def test_generation_tool_names_hbm_core(md):
    from pythonfmu import __version__ as pythonfmu_version
    assert md.generationTool == f"hbm-core {hc.__version__} (model description by PythonFMU {pythonfmu_version})"


def _simulate(fmu_path, start, **kw):
    from fmpy import simulate_fmu
    return simulate_fmu(fmu_path, stop_time=1e-3, output_interval=1e-4, output=["time_dimless", "x_m"],
                        start_values=start, **kw)


def test_a_master_that_writes_every_start_value_keeps_the_users_choice(fmu_path):
    """fmpy's simulate_fmu with apply_default_start_values writes every start value in model-description
    order, the user's in place of the default. units = physical (2) stays physical: time in s, so the
    dimensionless time at 1 ms is omega_n x 1 ms (before, the Integer alias of the same value reference,
    written later with its start 1, switched it back to dimensionless). Setting only the twin units_int = 2
    does the same, and so do both set to the same item."""
    wn = SCALES.omega_n
    for start in ({"units": 2}, {"units_int": 2}, {"units": 2, "units_int": 2}):
        for defaults in (True, False):
            r = _simulate(fmu_path, start, apply_default_start_values=defaults)
            assert r["time"][-1] == pytest.approx(1e-3, rel=1e-12)
            assert r["time_dimless"][-1] == pytest.approx(1e-3 * wn, rel=1e-12), (start, defaults)
    r = _simulate(fmu_path, {"units_int": 0}, apply_default_start_values=True)
    assert r["time_dimless"][-1] == pytest.approx(1e-3, rel=1e-12)       # dimensionless: the Enumeration's


def test_the_twin_reads_its_own_value_and_the_log_names_the_choice(unzipdir):
    """units_int = 2 alone: physical; units reads its own value (1), units_int 2; logInit says which
    variable made the choice. hbm_branch = index through both (the same item) is no conflict."""
    r = Runner(unzipdir, dict(units_int=2, init="hbm", init_int=3, pinion_speed=0.6 * SCALES.omega_n / Z_P,
                              hbm_branch_int=2))
    assert not r.errors(), r.errors()
    assert r.get("units", "units_int", "init", "init_int", "hbm_branch", "hbm_branch_int") == [1, 2, 3, 3, 1, 2]
    assert r.step(1e-5) == "ok" and r.get("time_dimless") == pytest.approx(1e-5 * SCALES.omega_n, rel=1e-12)
    assert any(c == "logInit" and "choices: units = physical (by units_int = 2), frequency_input = pinion_speed, "
               "init = hbm (by init_int = 3), hbm_branch = stable-min (by hbm_branch_int = 2)" in m
               for _, c, m in r.log), r.log
    r.free()


def test_conflicting_enumeration_and_twin_fail_at_exit_of_initialisation(unzipdir):
    """units = physical and units_int = 1 (dimensionless): fmi2ExitInitializationMode is fmi2Error with a
    message naming both and what to do; the set calls themselves succeed (either order)."""
    for start in (dict(units="physical", units_int=1), dict(units_int=1, units="physical")):
        r = Runner(unzipdir, start, init=False)
        assert not r.errors()
        r.fmu.enterInitializationMode()
        assert r.status(r.fmu.exitInitializationMode) == "error"
        assert any("units, units_int = ('physical (2)', '1 (dimensionless)') is invalid: contradict each other: "
                   "set one of them; units_int = 0 follows units" in m for m in r.errors()), r.errors()
        r.free()
    r = Runner(unzipdir, dict(init_int=4), init=False)
    assert r.errors() and "init_int = 4 is invalid: must be 0 (as init), 1 (rest), 2 (state), 3 (hbm)" in \
        r.errors()[-1]
    r.free()


def test_twins_survive_state_save_restore_and_reset(unzipdir):
    """The twins are parameters of the FMU state: a state saved with units_int = 2 restores physical units
    (and the twin's value) into an instance started dimensionless; fmi2Reset sets them back to 0."""
    wn = SCALES.omega_n
    a = Runner(unzipdir, dict(units_int=2))
    b = Runner(unzipdir, dict())
    assert a.step(1e-5) == "ok" and b.step(1e-5) == "ok"
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    assert a.step(1e-5) == "ok"
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.t = a.t - 1e-5
    assert b.get("units_int", "units") == [2, 1]
    assert b.step(1e-5) == "ok"
    assert b.get("time_dimless") == a.get("time_dimless") == pytest.approx(2e-5 * wn, rel=1e-12)
    assert b.get("x_m") == a.get("x_m")
    b.reset()
    b.fmu.enterInitializationMode()
    assert b.get("units_int") == 0
    assert b.status(b.fmu.exitInitializationMode) == "ok"
    assert b.step(1e-5) == "ok" and b.get("time_dimless") == pytest.approx(1e-5, rel=1e-12)
    a.free()
    b.free()


def test_a_master_with_only_reals_and_integers_chooses_everything(master, unzipdir, vr, baseline_branch):
    """The C master sets only Reals and Integers (the Enumerations through fmi2SetInteger, once by their
    value references and once through the Integer twins): physical units, pinion speed, init = hbm on
    solution 1 (hbm_branch = index), 200 steps; both agree bit for bit, with fmpy, and start on solution 1."""
    from hbm_core.frf.response import solutions_at
    w = 0.6
    speed = w * SCALES.omega_n / Z_P
    h = 2 * np.pi / (w * SCALES.omega_n) / 50
    tail = ["setr", vr["pinion_speed"], speed, "seti", vr["hbm_index"], 1, "setup", 0, "enter", "exit",
            "getr", vr["init_rms"], "run", 200, h, vr["x"], "free"]
    by_enum = ["inst", "g", "seti", vr["units"], vr["units=physical"], "seti", vr["init"], vr["init=hbm"],
               "seti", vr["hbm_branch"], vr["hbm_branch=index"]] + tail
    by_twin = ["inst", "g", "seti", vr["units_int"], 2, "seti", vr["init_int"], 3, "seti", vr["hbm_branch_int"],
               5] + tail
    rc1, a, _, e1 = run_c(master, unzipdir, by_enum)
    rc2, b, _, e2 = run_c(master, unzipdir, by_twin)
    assert rc1 == rc2 == 0, (e1[-1500:], e2[-1500:])
    assert a == b and a[-2:] == ["run ok", "free done"]
    fm, _ = FmpyScript(unzipdir).run(by_enum)
    xs = lambda lines: np.array([float(ln.split()[2]) for ln in lines if ln.startswith("x ")])
    assert np.max(np.abs(xs(fm) - xs(a))) <= 1e-12
    rms = float(next(ln for ln in a if ln.startswith("getr ok")).split()[2])
    assert rms == pytest.approx(solutions_at(baseline_branch, w)[1].rms, rel=1e-6)


def test_the_fmu_runs_fully_without_config_file(unzipdir):
    """Every start mode and both unit systems with config_file left empty (its start value)."""
    for start in (dict(init="rest"), dict(init="hbm", omega=0.6, hbm_branch="stable-min"),
                  dict(units="physical", init="hbm", frequency_input="mesh_frequency",
                       mesh_frequency=0.6 * SCALES.omega_n)):
        r = Runner(unzipdir, start)
        assert r.get("config_file") == "" and not r.errors()
        assert all(r.step(1e-5 if "units" in start else 0.1) == "ok" for _ in range(50))
        r.free()


def test_what_the_configuration_does_not_read_is_warned_not_silently_dropped(unzipdir):
    """An input set away from its start value that the chosen units / frequency_input do not read, and an
    hbm_index without hbm_branch = index, are named in a Warning at initialisation (the start succeeds)."""
    r = Runner(unzipdir, dict(units="physical", mesh_frequency=1500.0, init="hbm", hbm_index=2, omega=0.7))
    warn = r.messages("warning")
    r.free()
    assert any("input mesh_frequency = 1500.0 is set but not used (units = physical, frequency_input = "
               "pinion_speed): the mesh frequency comes from pinion_speed" in m for m in warn), warn
    assert any("input omega = 0.7 is set but not used" in m for m in warn), warn
    assert any("hbm_index = 2 is not used: hbm_branch = stable-max" in m for m in warn), warn
    r = Runner(unzipdir, dict(units="physical", pinion_speed=150.0))   # what it reads: no warning
    assert r.messages("warning") == []
    r.free()


# ----------------------------------------------------------------------------- SSP
def test_ssp_references_resolve_and_start_on_the_hbm_orbit(fmu_path, tmp_path, baseline_branch):
    """python build_fmu.py --ssp: SystemStructure.ssd and hbm_start.ssv validate against the SSP 1.0
    schemas (fmpy's reader), the component's source and the parameter binding resolve inside the
    archive, every parameter names an FMU variable of its type; applied through fmpy they start the FMU on
    the HBM orbit; and libcosim, a third-party SSP loader, runs the .ssp itself with the same result."""
    from fmpy.ssp.ssd import read_ssd, read_ssv
    from fmu_src.ssp import HBM_OMEGA, write_hbm_ssp
    ssp = write_hbm_ssp(fmu_path, tmp_path / "HypoidGearPair.ssp")
    ssd = read_ssd(str(ssp), validate=True)
    (comp,) = ssd.system.elements
    with zipfile.ZipFile(ssp) as z:
        names = z.namelist()
        z.extract(comp.source, tmp_path)
    assert comp.source in names
    (binding,) = comp.parameterBindings
    assert binding.source in names
    pset = read_ssv(str(ssp), resource=binding.source, validate=True)
    md = read_model_description(str(tmp_path / comp.source))
    variables = {v.name: v for v in md.modelVariables}
    values = {}
    for p in pset.parameters:
        v = variables[p.name]
        assert p.type == {"Enumeration": "Integer"}.get(v.type, v.type), p.name
        values[p.name] = float(p.value) if p.type == "Real" else int(p.value)
    assert values["init_int"] == 3 and values["units_int"] == 2 and values["hbm_branch_int"] == 1
    assert {c.name for c in comp.connectors} <= set(variables)
    # applied through fmpy: the HBM start at omega~ = 0.6
    from fmpy import extract
    d = extract(str(tmp_path / comp.source))
    r = Runner(d, values)
    x0, rms = r.get("x", "init_rms")
    r.free()
    s0 = start_state(hc.baseline(), HBM_OMEGA)
    assert x0 == pytest.approx(s0.x, abs=1e-9) and rms == pytest.approx(s0.point.rms, rel=1e-9)
    # libcosim loads the archive, applies the parameter set and runs
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    T = 2 * np.pi / (HBM_OMEGA * SCALES.omega_n)
    target_ns = int(20 * T * 1e9)                     # libcosim times are integer nanoseconds
    assert ex.simulate_until(target_time=target_ns)
    x, rms_c, tdl = obs.last_real_values(0, [variables["x"].valueReference, variables["init_rms"].valueReference,
                                             variables["time_dimless"].valueReference])
    assert rms_c == pytest.approx(rms, rel=1e-12)
    prob = HBMProblem(hc.baseline(), R=96)
    sol = newton(prob, np.pad(s0.point.X, (0, prob.n - s0.point.X.size)), HBM_OMEGA)
    assert abs(tdl / SCALES.omega_n - 20 * T) <= T / 50 + 1e-9    # 20 periods, steps of T/50 (the SSD's)
    assert x == pytest.approx(prob.orbit(sol.X, HBM_OMEGA * tdl)[0], abs=1e-5)   # on the orbit after 20 periods


# ----------------------------------------------------------------------------- 3. SI units
def test_physical_mode_runs_at_its_start_values_in_si(unzipdir):
    """units = physical and nothing else: it starts and runs (before: fmi2ExitInitializationMode failed,
    omega_n = 0). Its start values are the dimensionless defaults (omega 0.5, Tp 0.1) in SI units, so the
    trajectory is the dimensionless run's in seconds and metres; v_m_s is the time derivative of x_m."""
    wn, b = SCALES.omega_n, SCALES.length
    phys = Runner(unzipdir, dict(units="physical"))
    dim = Runner(unzipdir, dict())
    assert not phys.errors() and phys.get("omega_n") == pytest.approx(wn, rel=1e-15)
    h = 0.02
    rows = []
    for _ in range(400):
        assert phys.step(h / wn) == "ok" and dim.step(h) == "ok"
        rows.append((phys.get("time_dimless"), phys.get("x_m"), phys.get("v_m_s"), phys.get("dte_m"),
                     phys.get("mesh_force_N"), dim.get("x"), dim.get("v"), dim.get("dte"), dim.get("mesh_force")))
    phys.free()
    dim.free()
    a = np.array(rows)
    assert a[-1, 0] == pytest.approx(400 * h, rel=1e-12)               # time in s: t~ = omega_n t
    np.testing.assert_allclose(a[:, 1], b * a[:, 5], rtol=1e-9, atol=1e-9 * b)
    np.testing.assert_allclose(a[:, 2], b * wn * a[:, 6], rtol=1e-9, atol=1e-9 * b * wn)
    np.testing.assert_allclose(a[:, 3], b * a[:, 7], rtol=1e-9, atol=1e-9 * b)
    np.testing.assert_allclose(a[:, 4], SCALES.force * a[:, 8], rtol=1e-8, atol=1e-8 * SCALES.force)
    # v [m/s] = d x [m] / d t [s] (central differences over the 0.02 / omega_n steps)
    dxdt = (a[2:, 1] - a[:-2, 1]) / (2 * h / wn)
    np.testing.assert_allclose(dxdt, a[1:-1, 2], atol=2e-3 * np.max(np.abs(a[:, 2])))


def test_physical_mode_runs_at_its_start_values_c_master(master, unzipdir, vr):
    cmds = ["inst", "g", "seti", vr["units"], vr["units=physical"], "setup", 0, "enter", "exit",
            "runv", 100, 1e-5, f"{vr['x_m']},{vr['time_dimless']}", "free"]
    rc, out, logs, err = run_c(master, unzipdir, cmds)
    assert rc == 0 and "runv ok" in out, err[-2000:]
    t, x_m, tdl = (float(q) for q in [ln for ln in out if ln.startswith("v ")][-1].split()[1:])
    assert tdl == pytest.approx(1e-3 * SCALES.omega_n, rel=1e-12) and 1e-6 < x_m < 1e-4


def test_default_experiment_and_units_per_mode_are_documented(fmu_path, md):
    de = md.defaultExperiment
    assert float(de.stopTime) == 300 and float(de.stepSize) == 0.05
    with zipfile.ZipFile(fmu_path) as z:
        doc = z.read("documentation/index.html").decode()
    wn = SCALES.omega_n
    assert "DefaultExperiment" in md.description and "dimensionless time" in md.description
    assert f"{300 / wn:.3f} s" in doc and f"{round(0.05 / wn * 1e6)} us" in doc and f"{wn:.0f} rad/s" in doc
    units = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
    for name, unit in (("x_m", "m"), ("v_m_s", "m/s"), ("dte_m", "m"), ("mesh_force_N", "N"),
                       ("pinion_mesh_torque", "N.m"), ("gear_mesh_torque", "N.m"), ("pinion_speed", "rad/s"),
                       ("mesh_frequency", "rad/s"), ("pinion_torque", "N.m"), ("omega_n", "rad/s"), ("b", "m"),
                       ("lambda_gd1", "m")):
        assert units[name] == unit, name


# ----------------------------------------------------------------------------- 4. driveline ports
def test_pinion_speed_gives_the_mesh_frequency_z_p_times_it(unzipdir):
    """frequency_input = pinion_speed with z_p = 12 and frequency_input = mesh_frequency at 12 x that
    speed: the same trajectory (rounding only)."""
    w = 0.75 * SCALES.omega_n
    a = Runner(unzipdir, dict(units="physical", z_p=12, pinion_speed=w / 12))
    b = Runner(unzipdir, dict(units="physical", frequency_input="mesh_frequency", mesh_frequency=w))
    xa, xb = [], []
    for _ in range(300):
        assert a.step(0.05 / SCALES.omega_n) == "ok" and b.step(0.05 / SCALES.omega_n) == "ok"
        xa.append(a.get("x"))
        xb.append(b.get("x"))
    a.set(pinion_speed=-1.0)                     # a negative speed is a negative mesh frequency
    assert a.step(1e-5) == "discard"
    assert any("pinion_speed -1.0 must be >= 0" in m for m in a.messages("discard"))
    a.free()
    b.free()
    np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-11)


def test_static_balance_mesh_torques_are_the_shaft_torques(unzipdir):
    """Without mesh variation or transmission error the gear pair at rest stays in static balance: the
    mesh torque on the pinion equals the pinion torque and the one on the gear T_p lambda_gd1 /
    lambda_pd1 = T_g (Eqs. 1a-b, 31e), for any torque, on the drive and on the coast side (r_p, r_g)."""
    flat = {n: 0.0 for key in SI_SERIES for n in si_series_names(key)}    # the SI series (units = physical)
    # (on the coast side with r_p = r_g: with r_p != r_g, T_g = sigma T~p is not the gear torque that balances)
    d = PHYSICAL_DEFAULTS
    coast = dict(lambda_pc1=0.9 * d["lambda_pd1"], lambda_gc1=0.9 * d["lambda_gd1"], k_c1=0.5 * d["k_d1"])
    for Tq, extra in ((10.0, {}), (55.0, dict(lambda_gd1=0.2)), (-8.0, coast)):
        r = Runner(unzipdir, dict(units="physical", pinion_torque=Tq, **flat, **extra))
        for _ in range(20):
            assert r.step(1e-4) == "ok"
        tp, tg, x = r.get("pinion_mesh_torque", "gear_mesh_torque", "x")
        lg = extra.get("lambda_gd1", PHYSICAL_DEFAULTS["lambda_gd1"])
        r.free()
        assert (x >= 1) == (Tq > 0) and (x <= -1) == (Tq < 0)
        assert tp == pytest.approx(Tq, rel=1e-9)
        assert tg == pytest.approx(Tq * lg / PHYSICAL_DEFAULTS["lambda_pd1"], rel=1e-9)


@pytest.mark.parametrize("phi0", [0.0, 1.0, 4.0])
def test_at_rest_with_the_shaft_standing_still_the_gear_pair_stays_there(unzipdir, phi0):
    """init = rest is the static balance at the start phase (Eq. 31a: x'' = 0 at x' = 0 with that phase's
    mesh coefficients), so with the pinion standing still (mesh frequency 0: the phase stays phi0) nothing
    moves: x, the mesh force and the torques stay at their start values. (With the balance of the mean
    coefficients the baseline gear pair rang at omega_n, its pinion torque 10.58-11.18 N m.)"""
    r = Runner(unzipdir, dict(units="physical", frequency_input="mesh_frequency", mesh_frequency=0.0,
                              phi0=phi0, init="rest"))
    x0, f0, tp0 = r.get("x", "mesh_force", "pinion_mesh_torque")
    xs = []
    for _ in range(200):
        assert r.step(1e-4) == "ok"
        xs.append(r.get("x", "v", "mesh_force", "pinion_mesh_torque"))
    r.free()
    xs = np.array(xs)
    assert np.max(np.abs(xs[:, 0] - x0)) < 1e-12 and np.max(np.abs(xs[:, 1])) < 1e-12
    assert np.max(np.abs(xs[:, 2] - f0)) < 1e-12 * abs(f0) and np.max(np.abs(xs[:, 3] - tp0)) < 1e-9 * abs(tp0)
    p = hc.baseline()
    assert abs(Model(p).acceleration(phi0, np.array([x0]), np.array([0.0]), 0.0)[0]) < 1e-13


def expected_port_outputs(params, omega, t_dimless, x, v, scales):
    """Mesh force [N] and the mesh torques [N m] from hbm_core's model at (phase, x, x') (Eqs. 1a-b,
    31l-m): W = k_d1 b W~, lambda_pd1 lambda~_p(x) W, lambda_gd1 lambda~_g(x) W."""
    m = Model(params)
    phi = np.atleast_1d(omega * np.asarray(t_dimless))
    s = m.series(phi)
    W = m.mesh_force(phi, x, v) * scales.force
    lam_p, lam_g = rotation_radii(s, m.flags(np.asarray(x))[2], m.P)
    return W, scales.lambda_pd1 * lam_p * W, scales.lambda_gd1 * lam_g * W


def test_mesh_force_and_torques_on_the_hbm_orbit_fmpy_and_c_master(master, unzipdir, vr, baseline_branch):
    """Physical units, pinion speed 130 rad/s (omega~ = 0.598), init = hbm: along 10 mesh periods the mesh
    force and both mesh torques equal hbm_core's on the HBM orbit (from model.py's mesh force and
    rotation radii), in the C master and in fmpy (bit for bit alike)."""
    speed = 130.0
    w = speed * Z_P / SCALES.omega_n
    T = 2 * np.pi / (w * SCALES.omega_n)
    ids = [vr[n] for n in ("time_dimless", "x", "v", "mesh_force_N", "pinion_mesh_torque", "gear_mesh_torque")]
    cmds = ["inst", "g", "seti", vr["units"], vr["units=physical"], "seti", vr["init"], vr["init=hbm"],
            "setr", vr["pinion_speed"], speed, "setup", 0, "enter", "exit",
            "runv", 500, T / 50, ",".join(map(str, ids)), "free"]
    rc, out, _, err = run_c(master, unzipdir, cmds)
    assert rc == 0, err[-2000:]
    fm, _ = FmpyScript(unzipdir).run(cmds)
    assert [_num(ln) for ln in fm if ln.startswith("v ")] == [_num(ln) for ln in out if ln.startswith("v ")]
    a = np.array([[float(q) for q in ln.split()[1:]] for ln in out if ln.startswith("v ")])
    p = hc.baseline()
    s0 = start_state(p, w)
    prob = HBMProblem(p, R=128)
    sol = newton(prob, np.pad(s0.point.X, (0, prob.n - s0.point.X.size)), w)
    assert sol.success
    tdl = a[:, 1]
    x_h = prob.orbit(sol.X, w * tdl)
    v_h = w * prob.orbit(sol.X, w * tdl, 1)
    np.testing.assert_allclose(a[:, 2], x_h, atol=1e-5)
    W, tp, tg = expected_port_outputs(p, w, tdl, x_h, v_h, SCALES)
    scale = np.max(np.abs(W))
    np.testing.assert_allclose(a[:, 4], W, atol=2e-5 * scale)
    np.testing.assert_allclose(a[:, 5], tp, atol=2e-5 * scale * SCALES.lambda_pd1)
    np.testing.assert_allclose(a[:, 6], tg, atol=2e-5 * scale * SCALES.lambda_gd1)
    # and from the FMU's own state, exactly the model's functions
    W2, tp2, tg2 = expected_port_outputs(p, w, tdl, a[:, 2], a[:, 3], SCALES)
    np.testing.assert_allclose(a[:, 5], tp2, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(a[:, 6], tg2, rtol=1e-12, atol=1e-12 * scale)


# ----------------------------------------------------------------------------- 5. GUID, documentation
def test_guid_is_the_model_descriptions_and_the_same_on_every_build(fmu_path, tmp_path, md, fmu_path_cache,
                                                                   monkeypatch):
    """A second build of the same source has the same GUID (before: uuid1, new on every build), which is
    uuid5 of the model description without guid and date; a changed description changes it. The second
    build ships the first one's compiled kernels, byte for byte, from the build's kernel cache (one entry,
    holding exactly those files: the folder fmu_path_cache holds only the session FMU's entry), and the
    same resources."""
    from fmu_src import kernelcache
    from fmu_src.build import build, model_guid
    root = _root(fmu_path)
    assert md.guid == model_guid(root)
    monkeypatch.setenv("HBM_CORE_BUILD_CACHE", str(fmu_path_cache))
    again, problems = build(tmp_path, validate=True, quiet=True)
    assert problems == [] and read_model_description(str(again)).guid == md.guid
    with zipfile.ZipFile(fmu_path) as a, zipfile.ZipFile(again) as b:
        assert a.namelist() == b.namelist()
        kern = [n for n in a.namelist() if n.endswith((".nbi", ".nbc"))]
        differ = [n for n in a.namelist() if n.startswith("resources/") and a.read(n) != b.read(n)]
        assert kern and not differ, differ
        (entry,) = list(fmu_path_cache.glob("*.zip"))
        with zipfile.ZipFile(entry) as c:
            cached = {n: c.read(n) for n in c.namelist() if n != "cache.json"}
        assert cached == {n: a.read(n) for n in a.namelist() if n in cached} and set(kern) <= set(cached)
    assert kernelcache.folder() == str(fmu_path_cache)
    root.set("generationDateAndTime", "2001-01-01T00:00:00Z")
    assert model_guid(root) == md.guid
    root.find("ModelVariables")[0].set("description", "changed")
    assert model_guid(root) != md.guid


def test_documentation_lists_every_variable_with_unit_start_and_meaning(fmu_path, md):
    import html
    with zipfile.ZipFile(fmu_path) as z:
        doc = z.read("documentation/index.html").decode()
    rows = {}
    for row in doc.split("<tr>")[1:]:
        cells = [html.unescape(c.split("</td>")[0]) for c in row.split("<td>")[1:]]
        if len(cells) == 7:
            rows[cells[0].replace("<code>", "").replace("</code>", "")] = cells
    items = enum_items(md)
    for v in md.modelVariables:
        name, caus, var, typ, unit, start, desc = rows[v.name]
        assert caus == v.causality and desc == v.description and unit == (v.unit or ""), v.name
        if v.start is not None and v.type == "Enumeration":
            assert start == f"{v.start} ({[k for k, i in items[v.name].items() if i == int(v.start)][0]})"
        elif v.start is not None:
            assert start == str(v.start)
        elif v.initial == "calculated":
            assert start == "(calculated)"
    for section in ("Start modes", "How the HBM start picks a solution", "Driveline ports", "Units",
                    "Enumeration types", "stable-max", "stable-min", "hbm_index", "Eq. 31l", "Eqs. 1a-b"):
        assert section in doc, section


def _documented_ports(fmu_path):
    """{mode: {variable: (causality, unit)}} and {mode: [inputs not read]} of the documentation's port table."""
    import html
    import re
    with zipfile.ZipFile(fmu_path) as z:
        doc = z.read("documentation/index.html").decode()
    table = doc.split('<table class="ports">')[1].split("</table>")[0]
    ports, unused, mode = {}, {}, None
    for row in re.findall(r'<tr class="(port|unused)">(.*?)</tr>', table, re.S):
        cells = [html.unescape(re.sub(r"<.*?>", "", c)) for c in re.findall(r"<td[^>]*>(.*?)</td>", row[1], re.S)]
        if 'rowspan' in row[1]:
            mode, cells = cells[0].split()[0], cells[1:]
        if row[0] == "unused":
            unused[mode] = [n.strip() for n in cells[1].split(",")]
        else:
            ports.setdefault(mode, {})[cells[1]] = (cells[0], cells[2])
    return ports, unused


def test_documentation_lists_the_ports_of_each_coupling_mode_as_the_model_description_declares(fmu_path, md):
    """The port table of documentation/index.html (generated from fmu_src/variables.py's COUPLING_PORTS) against
    modelDescription.xml: each port's causality and unit, every physical input and every flange output placed,
    the flange outputs (0 in speed mode, as their descriptions say) in flanges mode only."""
    ports, unused = _documented_ports(fmu_path)
    assert set(ports) == {"speed", "flanges", "both"}
    decl = {v.name: (v.causality, v.unit or "") for v in md.modelVariables}
    for mode, rows in ports.items():
        for name, (causality, unit) in rows.items():
            assert decl[name] == (causality, unit), (mode, name)
    physical_inputs = {n for n, (c, u) in decl.items() if c == "input" and u != "1"}
    for mode in ("speed", "flanges"):   # each input of units = physical is read or listed as not read
        read = {n for n, (c, _) in ports[mode].items() if c == "input"}
        assert read | set(unused[mode]) == physical_inputs and not read & set(unused[mode]), mode
    flange_outputs = {v.name for v in md.modelVariables if v.causality == "output" and "0 in coupling = 'speed'"
                      in v.description}
    assert flange_outputs == {"pinion_angle", "pinion_speed_out", "gear_angle", "gear_speed_out"}
    assert flange_outputs <= set(ports["flanges"]) and not flange_outputs & (set(ports["speed"]) | set(ports["both"]))
    si_outputs = {n for n, (c, u) in decl.items() if c == "output" and u not in ("", "1", "rad")} | flange_outputs
    assert si_outputs <= set(ports["speed"]) | set(ports["flanges"]) | set(ports["both"])


@pytest.mark.parametrize("mode", ["speed", "flanges"])
def test_the_inputs_documented_as_not_read_are_warned_and_the_ports_are_not(fmu_path, unzipdir, mode):
    """What the port table says a mode reads is what the FMU reads: each input it lists as not read, set away from
    its start value, is named in a Warning at initialisation; the mode's own inputs set so are not."""
    ports, unused = _documented_ports(fmu_path)
    own = [n for n, (c, _) in ports[mode].items() if c == "input" and n != "mesh_frequency"]  # frequency_input's
    starts = {v.name: float(v.start) for v in read_model_description(unzipdir).modelVariables if v.causality == "input"}
    r = Runner(unzipdir, dict(units="physical", coupling=mode, **{n: 1.25 * starts[n] + 1.0 for n in unused[mode] + own}))
    warn = r.messages("warning")
    r.free()
    for n in unused[mode]:
        assert any(f"input {n} = " in m and "is set but not used" in m for m in warn), (n, warn)
    for n in own:
        assert not any(f"input {n} = " in m for m in warn), (n, warn)


@pytest.mark.parametrize("given", [dict(c_c1=100.0), dict(damping_ratio=0.05, c_d1=100.0)])
def test_the_fmu_refuses_a_pair_the_library_refuses_with_its_message(unzipdir, given):
    """units = physical composes start values + set values -> GearPair, so a damping the library refuses
    (c_c1 beside a damping ratio; the ratio and c_d1 both) is fmi2Error at initialisation with the
    library's own message (before, c_c1 alone beside the ratio was accepted and changed the trajectory)."""
    from fmu_src.si import si_starts, start_fields
    starts = {**PHYSICAL_DEFAULTS, **si_starts()}
    base = start_fields(starts)
    from hbm_core.model.physical import gear_pair_with
    with pytest.raises(hc.ParameterError) as lib:
        gear_pair_with(dict(base, T_p=physical_starts()["pinion_torque"]), given)
    if "c_c1" in given and len(given) == 1:   # the pair GearPair(..., damping_ratio=..., c_c1=...) says the same
        with pytest.raises(hc.ParameterError) as direct:
            hc.GearPair(**base, T_p=0.0, c_c1=given["c_c1"])
        assert str(direct.value) == str(lib.value)
    run = Runner(unzipdir, dict(units="physical", **given), init=False)
    assert run.initialize() == "error"
    assert any(str(lib.value) in m for m in run.errors()), (str(lib.value), run.errors())
    run.free()
