"""A driveline SSP around the gear pair in ``coupling = flanges``, and two masters that run it.

    engine (Inertia.fmu) --propshaft (Shaft.fmu)-- gear (HypoidGearPair.fmu, flanges) --axle (Shaft.fmu)-- vehicle (Inertia.fmu)

Shaft.fmu and Inertia.fmu are plain C (``fmu_src/driveline/driveline_fmu.c``, no Python: libc and libm),
compiled here with cc. Their variables are declared below (:data:`SHAFT`, :data:`INERTIA`, in value-reference
order, as the C enums); ``hbm_core.timedomain.driveline`` integrates the same equations with the gear pair's
in one right-hand side (the monolithic reference).

The SSP (``SystemStructure.ssd``, the three FMUs, one ``.ssv`` parameter set per component) sets the gear pair's
Enumerations through their Integer twins (``units_int = 2`` physical, ``coupling_int = 2`` flanges): libcosim
drops Enumeration variables. :func:`run_libcosim` runs it in libcosim (libcosimpy; times in integer ns),
:func:`run_fmpy` in a plain Python master loop over fmpy with libcosim's fixed-step scheme (Jacobi: every
FMU steps with the outputs all others had at the step's start, held; the initialisation iterates set inputs /
read outputs once per component).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import asdict
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from .ssp import NS, _pretty, _q, _units_element, parameter_set

SRC = Path(__file__).resolve().parent / "driveline" / "driveline_fmu.c"

# (name, causality, unit, start, description); variability: continuous for inputs and outputs, fixed for
# parameters. The order is the value reference (the C enum).
SHAFT = ("Shaft", "MODEL_SHAFT", "{6a1f3c52-3b0e-4d7e-9a59-5f0c2d7b1a01}",
         "a massless torsional spring-damper: tau = k (phi_a - phi_b - twist0) + d (w_a - w_b)", [
             ("phi_a", "input", "rad", 0.0, "angle of flange a (it drives: tau resists it)"),
             ("w_a", "input", "rad/s", 0.0, "speed of flange a"),
             ("phi_b", "input", "rad", 0.0, "angle of flange b (tau drives it)"),
             ("w_b", "input", "rad/s", 0.0, "speed of flange b"),
             ("tau", "output", "N.m", None, "shaft torque, of the inputs moved on with their speeds since they "
                                            "were set (to the step's end after a step)"),
             ("k", "parameter", "N.m/rad", 1e4, "torsional stiffness, >= 0"),
             ("d", "parameter", "N.m.s/rad", 1.0, "torsional damping, >= 0"),
             ("twist0", "parameter", "rad", 0.0, "twist at zero torque"),
             ("spring_energy", "output", "J", None, "k twist^2 / 2"),
             ("dissipated", "output", "J", None, "energy dissipated by d since the start (speeds held over each step)"),
         ])
INERTIA = ("Inertia", "MODEL_INERTIA", "{6a1f3c52-3b0e-4d7e-9a59-5f0c2d7b1a02}",
           "a rotating inertia: J w' = T_drive(t) + tau_in - tau_out - (c0 + c1 w + c2 w^2) (RK4 sub-steps)", [
               ("tau_in", "input", "N.m", 0.0, "torque driving the inertia (the axle's, on the vehicle)"),
               ("tau_out", "input", "N.m", 0.0, "torque resisting the inertia (the propshaft's, on the engine)"),
               ("phi", "output", "rad", None, "angle"),
               ("w", "output", "rad/s", None, "speed"),
               ("J", "parameter", "kg.m2", 1.0, "inertia, > 0"),
               ("phi_start", "parameter", "rad", 0.0, "angle at the start"),
               ("w_start", "parameter", "rad/s", 0.0, "speed at the start"),
               ("T_drive0", "parameter", "N.m", 0.0, "drive torque at t = 0"),
               ("T_drive1", "parameter", "N.m", 0.0, "drive torque from t_ramp on (linear ramp from T_drive0)"),
               ("t_ramp", "parameter", "s", 0.0, "end of the drive torque ramp (0: T_drive1 throughout)"),
               ("c0", "parameter", "N.m", 0.0, "constant load torque"),
               ("c1", "parameter", "N.m.s/rad", 0.0, "load torque per speed"),
               ("c2", "parameter", "N.m.s2/rad2", 0.0, "load torque per speed squared"),
               ("max_substep", "parameter", "s", 1e-5, "longest RK4 sub-step, > 0"),
               ("work_drive", "output", "J", None, "work of T_drive since the start"),
               ("work_load", "output", "J", None, "work against the load since the start"),
               ("work_ports", "output", "J", None, "work of tau_in - tau_out since the start (inputs held over "
                                                   "each step)"),
               ("kinetic", "output", "J", None, "J w^2 / 2"),
               ("T_drive", "output", "N.m", None, "drive torque now"),
           ])
#: the outputs that depend directly on inputs (indices into the variable list): the rest have none
FEEDTHROUGH = {"tau": ("phi_a", "w_a", "phi_b", "w_b"), "spring_energy": ("phi_a", "w_a", "phi_b", "w_b")}

UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N.m": {"kg": 1, "m": 2, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
         "kg.m2": {"kg": 1, "m": 2}, "s": {"s": 1}, "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
         "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2}}


def model_description(model) -> bytes:
    name, _, guid, desc, variables = model
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": name, "guid": guid, "description": desc,
        "generationTool": "hbm-core fmu_src/driveline.py (plain C)", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": name, "canHandleVariableCommunicationStepSize": "true",
                                         "canNotUseMemoryManagementFunctions": "true"})
    ud = ET.SubElement(root, "UnitDefinitions")
    for u in sorted({v[2] for v in variables}):
        ET.SubElement(ET.SubElement(ud, "Unit", {"name": u}), "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
    mv = ET.SubElement(root, "ModelVariables")
    for vr, (vname, caus, unit, start, vdesc) in enumerate(variables):
        attrs = {"name": vname, "valueReference": str(vr), "causality": caus, "description": vdesc,
                 "variability": "fixed" if caus == "parameter" else "continuous"}
        if caus == "output":
            attrs["initial"] = "calculated"
        elif caus == "parameter":
            attrs["initial"] = "exact"
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        real = {"unit": unit}
        if start is not None:
            real["start"] = repr(float(start))
        ET.SubElement(sv, "Real", real)
    index = {v[0]: i + 1 for i, v in enumerate(variables)}
    ms = ET.SubElement(root, "ModelStructure")
    outs = [v[0] for v in variables if v[1] == "output"]
    for tag in ("Outputs", "InitialUnknowns"):
        el = ET.SubElement(ms, tag)
        for o in outs:
            attrs = {"index": str(index[o])}
            if tag == "Outputs":
                attrs["dependencies"] = " ".join(str(index[d]) for d in FEEDTHROUGH.get(o, ()))
            ET.SubElement(el, "Unknown", attrs)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "utf-8") + b"\n"


def build_c_fmu(model, dest, cc: str | None = None) -> Path:
    """Compile one of the plain-C FMUs (:data:`SHAFT`, :data:`INERTIA`) for this platform into dest/<name>.fmu."""
    from .archive import zip_entry
    from .build import BuildError
    name, macro, guid = model[:3]
    cc = cc or os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found (cc or gcc; or set CC) to build the driveline's C FMUs")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="driveline_fmu_") as tmp:
        so = Path(tmp) / f"{name}.so"
        cmd = [cc, "-shared", "-fPIC", "-O2", "-std=c11", "-Wall", "-Wextra", "-Werror", f"-D{macro}",
               f"-I{SRC.parent.parent}", str(SRC), "-o", str(so), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode:
            raise BuildError(f"{name}.fmu: {cc} failed:\n{r.stderr}")
        out = dest / f"{name}.fmu"
        from hbm_core.common.atomic import atomic_open
        with atomic_open(out, "wb") as fh, zipfile.ZipFile(fh, "w") as z:
            z.writestr(zip_entry("modelDescription.xml"), model_description(model))
            z.writestr(zip_entry(f"binaries/linux64/{name}.so"), so.read_bytes())
            z.writestr(zip_entry(f"sources/{SRC.name}"), SRC.read_bytes())
            z.writestr(zip_entry("sources/fmi2.h"), (SRC.parent.parent / "fmi2.h").read_bytes())
    return out


# ----------------------------------------------------------------------------------------- the system
#: the components: name -> FMU file
COMPONENTS = {"engine": "Inertia.fmu", "propshaft": "Shaft.fmu", "gear": "HypoidGearPair.fmu",
              "axle": "Shaft.fmu", "vehicle": "Inertia.fmu"}
#: (from component, output) -> (to component, input)
CONNECTIONS = [
    ("engine", "phi", "propshaft", "phi_a"), ("engine", "w", "propshaft", "w_a"),
    ("gear", "pinion_angle", "propshaft", "phi_b"), ("gear", "pinion_speed_out", "propshaft", "w_b"),
    ("propshaft", "tau", "engine", "tau_out"), ("propshaft", "tau", "gear", "pinion_torque"),
    ("gear", "gear_angle", "axle", "phi_a"), ("gear", "gear_speed_out", "axle", "w_a"),
    ("vehicle", "phi", "axle", "phi_b"), ("vehicle", "w", "axle", "w_b"),
    ("axle", "tau", "gear", "gear_torque"), ("axle", "tau", "vehicle", "tau_in"),
]


def gear_pair_model():
    """(Params, FlangeScales) of the gear FMU at its start values in units = physical (Table 2's pair,
    Table 1's excitation): what the FMU integrates."""
    import hbm_core as hc
    from hbm_core.model.physical import GearPair
    from hbm_core.timedomain.flanges import FlangeScales
    from .si import PHYSICAL_DEFAULTS
    gp = GearPair.from_dimensionless(hc.baseline(), **PHYSICAL_DEFAULTS)
    conv = gp.dimensionless()
    return conv.params, FlangeScales.of(dict(PHYSICAL_DEFAULTS, I_g=gp.I_g), conv.scales)


def example():
    """The documented example (docs/driveline.md): (Driveline, pinion speed [rad/s], propshaft torque [N m]).
    A 0.15 kg m^2 engine whose drive torque ramps from 30 to 45 N m in 20 ms, a propshaft of 3000 N m/rad
    (2 N m s/rad), the gear pair (Table 2, I_p = 0.03, I_g = 0.741 kg m^2), an axle of 20000 N m/rad
    (10 N m s/rad) and a 5 kg m^2 vehicle inertia against a constant load n 30 N m: a steady start at
    150 rad/s (1432 rpm at the pinion), then a run-up under the 15 N m excess."""
    from hbm_core.timedomain.driveline import Driveline, Inertia, Shaft
    _, fs = gear_pair_model()
    torque = 30.0
    dl = Driveline(engine=Inertia(J=0.15, T_drive0=torque, T_drive1=45.0, t_ramp=0.02),
                   propshaft=Shaft(k=3000.0, d=2.0), axle=Shaft(k=20000.0, d=10.0),
                   vehicle=Inertia(J=5.0, c0=fs.n * torque))
    return dl, 150.0, torque


def steady_start(dl, speed: float, torque: float, phi0: float = 0.0):
    """The start of a driveline turning with the gear pair's rigid body at the pinion speed ``speed``
    [rad/s], the propshaft carrying ``torque`` [N m] and the axle its balance n torque: the gear pair at rest
    relative to it (init = rest: x~ the static deflection at phi0 under that torque, x~' = 0), the engine and
    the vehicle turning with the flanges they drive (the flange speeds carry the mesh's share of the
    transmission error's rate) and twisting the shafts by torque / k_prop and n torque / k_axle against the
    flanges' start angles. Returns a DrivelineStart."""
    from hbm_core.model.equation import E, E_PHI, Model
    from hbm_core.timedomain.driveline import DrivelineStart
    params, fs = gear_pair_model()
    m = Model(params.replace(Tp=torque / fs.torque))
    x0 = m.static_deflection(phi0)
    s = m.series(phi0)[:, 0]
    d0, dd0 = x0 + s[E], s[E_PHI] * fs.z_p * speed / fs.omega_n
    share, sg, n = fs.eps / (1.0 + params.sigma) / fs.z_p, params.sigma, fs.n
    th_p, th_g = share * d0, -sg * share * d0 / n
    w_p, w_g = speed + share * dd0 * fs.omega_n, (speed - sg * share * dd0 * fs.omega_n) / n
    return DrivelineStart(th_p + dl.propshaft.twist0 + torque / dl.propshaft.k, w_p, 0.0, speed, x0, 0.0, phi0,
                          th_g - dl.axle.twist0 - n * torque / dl.axle.k, w_g)


def parameter_values(dl, start, speed: float, torque: float):
    """{component: {variable: value}}: the .ssv of each component."""
    from .si import PHYSICAL_DEFAULTS  # noqa: F401  (the gear FMU's own start values are its defaults)
    _, fs = gear_pair_model()
    e, v = asdict(dl.engine), asdict(dl.vehicle)
    return {
        "engine": dict(e, phi_start=start.theta_e, w_start=start.omega_e),
        "propshaft": asdict(dl.propshaft),
        "gear": {"units_int": 2, "coupling_int": 2, "init_int": 1, "pinion_speed_start": speed, "phi0": start.phi,
                 "pinion_torque": torque, "gear_torque": fs.n * torque},
        "axle": asdict(dl.axle),
        "vehicle": dict(v, phi_start=start.theta_v, w_start=start.omega_v),
    }


def write_driveline_ssp(out, gear_fmu, c_fmus: dict, dl, speed: float, torque: float, step: float, stop: float,
                        phi0: float = 0.0) -> Path:
    """Driveline.ssp: SystemStructure.ssd (five components, their connectors and the connections of
    :data:`CONNECTIONS`, a parameter binding each, the fixed step as libcosim's OSP annotation), the FMUs in
    resources/, a .ssv per component. ``c_fmus``: {"Shaft.fmu": path, "Inertia.fmu": path}. Returns the path."""
    from .archive import zip_entry
    from .ssp import _md
    from hbm_core.common.atomic import atomic_open
    out = Path(out)
    files = dict(c_fmus, **{"HypoidGearPair.fmu": Path(gear_fmu)})
    start = steady_start(dl, speed, torque, phi0)
    values = parameter_values(dl, start, speed, torque)
    used = {c: set() for c in COMPONENTS}
    for a, o, b, i in CONNECTIONS:
        used[a].add(o)
        used[b].add(i)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": "Driveline", "generationTool": "hbm-core fmu_src/driveline.py"})
    system = ET.SubElement(root, _q("ssd", "System"), {
        "name": "Driveline", "description": "engine - propshaft - gear pair (coupling = flanges) - axle - vehicle"})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units, md_units = set(), {}
    for comp, fmu in COMPONENTS.items():
        md, variables, mdu, _ = _md(files[fmu])
        md_units.update(mdu)
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": comp, "type": "application/x-fmu-sharedlibrary", "source": f"resources/{fmu}"})
        cons = ET.SubElement(el, _q("ssd", "Connectors"))
        for c in sorted(used[comp], key=lambda n: variables[n].valueReference):
            v = variables[c]
            con = ET.SubElement(cons, _q("ssd", "Connector"), {"name": c, "kind": v.causality})
            ET.SubElement(con, _q("ssc", "Real"), {"unit": v.unit} if v.unit else {})
            if v.unit:
                units.add(v.unit)
        ET.SubElement(ET.SubElement(el, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
                      {"source": f"resources/{comp}.ssv"})
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for a, o, b, i in CONNECTIONS:
        ET.SubElement(conns, _q("ssd", "Connection"),
                      {"startElement": a, "startConnector": o, "endElement": b, "endConnector": i})
    root.append(_units_element("ssd", units, md_units))
    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(float(stop))})
    ann = ET.SubElement(ET.SubElement(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        {"type": "com.opensimulationplatform"})
    ET.SubElement(ET.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                  {"baseStepSize": repr(float(step))})
    with atomic_open(out, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zip_entry("SystemStructure.ssd"), _pretty(root))
        for fmu in sorted(set(COMPONENTS.values())):
            z.writestr(zip_entry(f"resources/{fmu}"), Path(files[fmu]).read_bytes())
        for comp, fmu in COMPONENTS.items():
            z.writestr(zip_entry(f"resources/{comp}.ssv"),
                       parameter_set(files[fmu], values[comp], comp, f"the {comp}'s parameters"))
    return out


# -------------------------------------------------------------------------------------------- masters
def run_libcosim(ssp, step_ns: int, n_steps: int, observe: dict) -> dict:
    """Run the SSP in libcosim (its fixed-step algorithm at ``step_ns`` integer nanoseconds) for ``n_steps``;
    ``observe``: {component: [output, ...]}. Returns {"t": [s], (component, output): array} at steps 1 ... n."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(step_ns))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    obs = CosimObserver.create_time_series(buffer_size=max(n_steps + 10, 10))
    ex.add_observer(obs)
    refs = {}
    for comp, names in observe.items():
        vars_ = {v.name.decode(): v.reference for v in ex.slave_variables(index[comp])}
        for n in names:
            refs[comp, n] = (index[comp], vars_[n])
            obs.start_time_series(index[comp], value_reference=vars_[n], variable_type=CosimVariableType.REAL)
    if not ex.simulate_until(target_time=int(step_ns) * int(n_steps)):
        raise RuntimeError("libcosim: the simulation failed")
    out = {}
    for key, (s, vr) in refs.items():
        t_ns, _, vals = obs.time_series_real_samples(s, vr, 1, n_steps)
        out[key] = np.array(vals)
        out["t"] = np.array(t_ns) / 1e9
    return out


class FmpySystem:
    """The SSP's components in fmpy, stepped by a plain Python master loop (module docstring's scheme)."""

    def __init__(self, ssp, tmp):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.ssp.ssd import read_ssd, read_ssv
        ssd = read_ssd(str(ssp))
        with zipfile.ZipFile(ssp) as z:
            z.extractall(tmp)
        self.comps, self.vr = {}, {}
        for el in ssd.system.elements:
            d = extract(os.path.join(tmp, el.source), unzipdir=os.path.join(tmp, el.name))
            md = read_model_description(d)
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=el.name)
            fmu.instantiate()
            vr = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
            for b in el.parameterBindings:
                for p in read_ssv(os.path.join(tmp, b.source)).parameters:
                    ref, typ = vr[p.name]
                    if p.type == "Real":
                        fmu.setReal([ref], [float(p.value)])
                    else:
                        fmu.setInteger([ref], [int(p.value)])
            self.comps[el.name], self.vr[el.name] = fmu, {k: r for k, (r, _) in vr.items()}
        self.conns = [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections]
        self.t, self.k = 0.0, 0

    def get(self, comp, name):
        return self.comps[comp].getReal([self.vr[comp][name]])[0]

    def _read(self):
        """Read every connected output into the pending inputs (libcosim's transfer into its caches)."""
        self.pending = [(b, i, self.get(a, o)) for a, o, b, i in self.conns]

    def _apply(self):
        for b, i, x in self.pending:
            self.comps[b].setReal([self.vr[b][i]], [x])

    def initialize(self):
        """As libcosim's fixed-step algorithm (src/cosim/algorithm/fixed_step_algorithm.cpp, initialize): in
        Initialization Mode one iteration per component of (set the pending inputs, read the outputs), then
        set the last ones and exit Initialization Mode; the first step reads the outputs again."""
        for f in self.comps.values():
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        self.pending = []
        for _ in self.comps:
            self._apply()
            self._read()
        self._apply()
        for f in self.comps.values():
            f.exitInitializationMode()

    def step(self, h):
        """Read every output, set the inputs, step every FMU from t to t + h (Jacobi). Times as libcosim's:
        integer nanoseconds, t = ns / 1e9, the step t_next - t (src/cosim/time.hpp, to_double_duration)."""
        self._read()
        self._apply()
        ns = round(h * 1e9)
        t1 = (self.k + 1) * ns / 1e9
        for f in self.comps.values():
            f.doStep(currentCommunicationPoint=self.t, communicationStepSize=t1 - self.t)
        self.k += 1
        self.t = t1

    def free(self):
        for f in self.comps.values():
            f.terminate()
            f.freeInstance()


def run_fmpy(ssp, step: float, n_steps: int, observe: dict, initial: bool = False) -> dict:
    """Run the SSP through fmpy (:class:`FmpySystem`): as :func:`run_libcosim`, the step in s; with
    ``initial`` also the values at t = 0 (first row)."""
    with tempfile.TemporaryDirectory(prefix="driveline_fmpy_") as tmp:
        s = FmpySystem(ssp, tmp)
        try:
            s.initialize()
            rows, ts = [], []
            if initial:
                rows.append([s.get(c, n) for c, ns in observe.items() for n in ns])
                ts.append(0.0)
            for k in range(1, n_steps + 1):
                s.step(step)
                rows.append([s.get(c, n) for c, ns in observe.items() for n in ns])
                ts.append(s.t)
        finally:
            s.free()
    a = np.array(rows)
    keys = [(c, n) for c, ns in observe.items() for n in ns]
    out = {key: a[:, j] for j, key in enumerate(keys)}
    out["t"] = np.array(ts)
    return out
