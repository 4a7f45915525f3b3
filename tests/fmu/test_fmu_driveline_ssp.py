"""A driveline that runs in a real master: engine -- propshaft -- gear pair (coupling = flanges) -- axle --
vehicle, as an SSP of three FMUs (the plain-C Shaft.fmu and Inertia.fmu of fmu_src/driveline/, built here with
cc, and the session's gear FMU), run in libcosim and through fmpy, against the monolithic integration of the
same assembled equations (hbm_core.timedomain.driveline, one right-hand side with Eq. 31a from
model/equation.py): the co-simulation error falls as the communication step does, at first order (torques
held over a step), and the energy balance closes."""

import dataclasses
import re
import subprocess
import zipfile

import numpy as np
import pytest

from fmu_src import driveline as fd
from hbm_core.timedomain.driveline import integrate_driveline

T_END = 0.04                       # s: 200 and 400 steps
STEPS = (2e-4, 1e-4)               # s: dt and dt / 2
OBSERVE = {"engine": ["w", "work_drive", "kinetic"], "propshaft": ["tau", "spring_energy", "dissipated"],
           "gear": ["x", "pinion_speed_out", "gear_speed_out"], "axle": ["tau", "spring_energy", "dissipated"],
           "vehicle": ["w", "work_load", "kinetic"]}


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("c_fmus")
    return {"Shaft.fmu": fd.build_c_fmu(fd.SHAFT, d), "Inertia.fmu": fd.build_c_fmu(fd.INERTIA, d)}


@pytest.fixture(scope="module")
def runs(fmu_path, c_fmus, tmp_path_factory):
    """{dt: (libcosim samples, fmpy samples)} at steps 1 ... n (fmpy also at t = 0), and the example."""
    d = tmp_path_factory.mktemp("ssp")
    dl, speed, torque = fd.example()
    out = {}
    for h in STEPS:
        ssp = fd.write_driveline_ssp(d / f"Driveline_{h:g}.ssp", fmu_path, c_fmus, dl, speed, torque, h, T_END)
        n = int(round(T_END / h))
        out[h] = (fd.run_libcosim(ssp, int(round(h * 1e9)), n, OBSERVE), fd.run_fmpy(ssp, h, n, OBSERVE, initial=True))
    return out, d / f"Driveline_{STEPS[0]:g}.ssp"


@pytest.fixture(scope="module")
def reference(runs):
    """The monolithic integration from the co-simulation's start (the steady start with x~ as the gear FMU
    started: the master's initialisation iterations set its torque), sampled at every step of dt / 2."""
    out, _ = runs
    dl, speed, torque = fd.example()
    steady = fd.steady_start(dl, speed, torque)
    start = dataclasses.replace(steady, x=float(out[STEPS[0]][1]["gear", "x"][0]))
    params, fs = fd.gear_pair_model()
    h = STEPS[-1]
    ts = h * np.arange(int(round(T_END / h)) + 1)
    return integrate_driveline(params, fs, dl, start, T_END, ts), steady


def test_the_c_fmus_are_plain_c_fmi2_cosimulation_fmus(c_fmus, tmp_path):
    """Each validates (fmpy), declares the variables of the C source's enum in its order, and needs only libc
    and libm (no Python)."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    src = fd.SRC.read_text()
    for model in (fd.SHAFT, fd.INERTIA):
        name, macro = model[:2]
        path = c_fmus[f"{name}.fmu"]
        assert validate_fmu(str(path)) == []
        md = read_model_description(str(path))
        assert md.coSimulation.modelIdentifier == name and md.guid == model[2]
        block = src.split(f"#if defined({macro})" if macro == "MODEL_SHAFT" else f"#elif defined({macro})")[1]
        enum = re.search(r"enum \{([^}]*)\}", block).group(1)
        assert [e.strip().lower() for e in enum.split(",")][:-1] == [v.name.lower() for v in md.modelVariables]
        with zipfile.ZipFile(path) as z:
            so = tmp_path / f"{name}.so"
            so.write_bytes(z.read(f"binaries/linux64/{name}.so"))
        needed = re.findall(r"\(NEEDED\).*\[(.*)\]", subprocess.run(["readelf", "-d", str(so)], capture_output=True,
                                                                   text=True).stdout)
        assert needed and set(needed) <= {"libc.so.6", "libm.so.6"}, needed


def test_the_ssp_sets_the_structural_coupling_through_its_integer_twin(runs):
    from fmpy.ssp.ssd import read_ssd, read_ssv
    _, ssp = runs
    ssd = read_ssd(str(ssp), validate=True)
    assert [e.name for e in ssd.system.elements] == list(fd.COMPONENTS)
    assert len(ssd.system.connections) == len(fd.CONNECTIONS)
    gear = next(e for e in ssd.system.elements if e.name == "gear")
    values = {p.name: p for p in read_ssv(str(ssp), resource=gear.parameterBindings[0].source).parameters}
    assert values["coupling_int"].type == "Integer" and int(values["coupling_int"].value) == 2    # flanges
    assert int(values["units_int"].value) == 2 and int(values["init_int"].value) == 1            # physical, rest


def _errors(samples, ref, every):
    """Max deviations from the reference of the engine and vehicle speeds and both shaft torques over steps
    1 ... n (the reference sampled ``every`` steps of dt / 2)."""
    return np.array([np.max(np.abs(samples[k][-ref.t[every::every].size:] - r[every::every])) for k, r in (
        (("engine", "w"), ref.omega_e), (("vehicle", "w"), ref.omega_v), (("propshaft", "tau"), ref.T_prop),
        (("axle", "tau"), ref.T_axle))])


def test_libcosim_and_fmpy_converge_to_the_monolithic_reference_at_first_order(runs, reference):
    """The fmpy loop is libcosim's fixed-step scheme (its initialisation iterations, its nanosecond times):
    the same numbers bit for bit. The gear pair starts within 1e-3 of the steady start's x~ (five
    initialisation iterations of the propshaft torque); the errors in the speeds and shaft torques halve
    with the step (order 1: Jacobi with held torques) and are small against what they measure."""
    out, _ = runs
    ref, steady = reference
    for h in STEPS:
        lc, fm = out[h]
        for key in OBSERVE.items():
            for k in [(key[0], n) for n in key[1]]:
                assert np.array_equal(lc[k], fm[k][1:]), (h, k)
        assert np.array_equal(lc["t"], fm["t"][1:])
    fm0 = out[STEPS[0]][1]
    assert fm0["gear", "x"][0] == pytest.approx(steady.x, abs=1e-3)
    assert fm0["engine", "w"][0] == steady.omega_e and fm0["vehicle", "w"][0] == steady.omega_v
    e = [_errors(out[h][0], ref, int(round(h / STEPS[-1]))) for h in STEPS]
    order = np.log2(e[0] / e[1])
    assert np.all((order > 0.8) & (order < 1.3)), (e, order)
    # at dt / 2: speeds within 1e-4 of 150 and 35 rad/s, torques within 2 % of 30 and 129 N m
    assert np.all(e[1] < [0.015, 0.0035, 0.6, 2.6]), e[1]


def test_energy_balance_over_the_run_up(runs, reference):
    """Monolithic: drive work - load work = kinetic + spring + dissipated + what the mesh takes, to 1e-9 of
    the drive work. Co-simulation, from the ports (each FMU's own works and energies): the same balance
    without the mesh term misses the reference's E_mesh by the coupling's energy error (and the difference of
    the mesh's own energy between the runs), a few 1e-6 of the drive work, which falls with the step."""
    out, _ = runs
    ref, _ = reference
    E = ref.energy
    assert E["W_drive"][-1] > 200 and abs(E["residual"]).max() < 1e-9 * E["W_drive"][-1]
    assert 0 < E["D_mesh"][-1] and E["D_shafts"][-1] > 0
    params, fs = fd.gear_pair_model()
    miss = []
    for h in STEPS:
        s = out[h][1]       # fmpy: also the values at t = 0
        ke = s["engine", "kinetic"] + s["vehicle", "kinetic"] + 0.5 * (
            fs.I_p * s["gear", "pinion_speed_out"] ** 2 + fs.I_g * s["gear", "gear_speed_out"] ** 2)
        v = s["propshaft", "spring_energy"] + s["axle", "spring_energy"]
        bal = (s["engine", "work_drive"] - s["vehicle", "work_load"] - (ke - ke[0]) - (v - v[0])
               - s["propshaft", "dissipated"] - s["axle", "dissipated"])
        miss.append(abs(bal[-1] - E["E_mesh"][-1]))
    assert miss[1] < 0.8 * miss[0] and miss[0] < 2e-5 * E["W_drive"][-1], miss


def test_docs_driveline_ssp_example_runs_as_written(fmu_path, tmp_path):
    """docs/driveline.md's `py` example, from a scratch folder with the gear FMU in dist/: it builds the C
    FMUs, writes the SSP, runs it in libcosim and through fmpy, and prints what the page shows (both equal)."""
    import os
    import shutil
    import sys
    from pathlib import Path
    import procs
    root = Path(__file__).resolve().parents[2]
    text = (root / "docs" / "driveline.md").read_text(encoding="utf-8")
    (block,) = re.findall(r"^```py\n(.*?)^```", text, re.S | re.M)
    (tmp_path / "dist").mkdir()
    shutil.copy(fmu_path, tmp_path / "dist" / "HypoidGearPair.fmu")
    r = procs.run([sys.executable, "-c", block], cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(root)),
                  timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    m = re.search(r"engine speed after 0.1 s: ([\d.]+) rad/s in libcosim, ([\d.]+) rad/s in fmpy", r.stdout)
    assert m and m.group(1) == m.group(2), r.stdout
    assert m.group(0) in text
    assert 150.0 < float(m.group(1)) < 160.0          # the run-up under the 15 N m excess
