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
    """The monolithic integration from the co-simulation's start, sampled at every step of dt / 2."""
    dl, speed, torque = fd.example()
    start = fd.steady_start(dl, speed, torque)
    params, fs = fd.gear_pair_model()
    h = STEPS[-1]
    ts = h * np.arange(int(round(T_END / h)) + 1)
    return integrate_driveline(params, fs, dl, start, T_END, ts), start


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


def _errors(samples, ref, every, first):
    """Max deviations from the reference of the engine and vehicle speeds and both shaft torques."""
    idx = np.arange(first, ref.t.size, every)[: samples["engine", "w"].size]
    return np.array([np.max(np.abs(samples[k][-idx.size:] - r[idx])) for k, r in (
        (("engine", "w"), ref.omega_e), (("vehicle", "w"), ref.omega_v), (("propshaft", "tau"), ref.T_prop),
        (("axle", "tau"), ref.T_axle))])


def test_libcosim_and_fmpy_converge_to_the_monolithic_reference_at_first_order(runs, reference):
    """fmpy starts where the reference does (the steady start: x~ the static deflection under the propshaft
    torque); both masters' errors in the speeds and shaft torques halve with the step (order 1: Jacobi with
    held torques), and are small against what they measure."""
    out, _ = runs
    ref, start = reference
    fm0 = out[STEPS[0]][1]
    assert fm0["gear", "x"][0] == pytest.approx(start.x, abs=1e-12)
    assert fm0["engine", "w"][0] == start.omega_e and fm0["vehicle", "w"][0] == start.omega_v
    for master in (0, 1):
        e = [_errors(out[h][master], ref, int(round(h / STEPS[-1])), int(round(h / STEPS[-1])) if master == 0 else 0)
             for h in STEPS]
        order = np.log2(e[0] / e[1])
        assert np.all((order > 0.8) & (order < 1.3)), (master, e, order)
        # speeds within 1e-4 of 150 rad/s and 35 rad/s, torques within 2 % of 30 and 129 N m at dt / 2
        assert np.all(e[1] < [0.015, 0.001, 0.6, 2.6]), (master, e[1])
    # the two masters run the same scheme: they differ by their initialisation, an effect that halves too
    d = [max(np.max(np.abs(out[h][0][k] - out[h][1][k][1:])) for k in (("engine", "w"), ("vehicle", "w")))
         for h in STEPS]
    assert d[1] < 0.6 * d[0]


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
