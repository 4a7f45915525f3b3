"""The FMU's slave: FMI variables, lifecycle, logging and failure semantics over cosim.GearPairCoSim.

``fmu_src/hypoid_gear_pair.py`` (the script pythonfmu builds the model description from) only
subclasses :class:`GearPairSlave`. The FMU's binary is the project's own FMI 2.0 binding
(``fmu_src/binding.c`` with its Python half ``fmu_src/runtime.py``); it drives this slave through the
methods of pythonfmu's ``Fmi2Slave``. Needs the ``fmu`` extra (pythonfmu).

Failure semantics. A user-caused problem raises :class:`FmiError` (the call that caused it returns
fmi2Error: a bad parameter value at fmi2Set*, a failed start at fmi2ExitInitializationMode, a step
from the wrong time or longer than the limit) or :class:`FmiDiscard` (a step the master can retry:
NaN input, non-positive step size, integrator failure; the state is rolled back). The binding logs
the message (it names the parameter and its valid range) with that status. The generic FMI rules
(unknown value reference, setting an output or a fixed parameter after initialisation, the call
sequence) are the binding's. Anything else raised here is an internal error: fmi2Error with the
traceback in the log, never fmi2Fatal.
"""

import json
import math
import os
import traceback
import warnings

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from hbm_core import __version__
from hbm_core.common import checks
from hbm_core.common.errors import ParameterError, is_interrupt, show_value
from hbm_core.common.jit import CompileWatch
from hbm_core.frf.initial import NoSolution
from hbm_core.model import params as _params
from hbm_core.model.physical import PhysicalWarning, Scales, gear_pair_from_dict, pinion_scales
from . import cosim, si
from .cosim import FlangeCoSim, GearPairCoSim
from .si import PHYSICAL_DEFAULTS, gear_pair_start_values, physical_starts, si_starts  # noqa: F401
from .variables import (ENUMERATIONS, FLANGE_OUTPUTS, INPUTS, SERIES_HARMONICS, SHARED_SI, check_value, choices, enum_items,  # noqa: F401
                        fmi_variable, model_interface, series_names, si_names, si_series_names, twins, variables,
                        with_starts)

_OUTPUT_KIND = {"x": cosim.X, "v": cosim.V, "phase": cosim.PHASE, "time_dimless": cosim.TIME, "dte": cosim.DTE,
                "mesh_force": cosim.FORCE_OUT, "dte_m": cosim.DTE_M, "mesh_force_N": cosim.FORCE_N,
                "x_m": cosim.X_M, "v_m_s": cosim.V_MS, "pinion_mesh_torque": cosim.TORQUE_P,
                "gear_mesh_torque": cosim.TORQUE_G,
                **dict(zip(FLANGE_OUTPUTS, cosim.FLANGE_KINDS)),
                "contact": cosim.INT_CONTACT, "impacts": cosim.INT_IMPACTS,
                **{n: cosim.INPUT_BASE + i for i, n in enumerate(INPUTS)}}
# steps the master can retry (fmi2Discard); the other step failures are errors of the call
_RETRYABLE = (cosim.BAD_STEP, cosim.BAD_INPUT, cosim.NEG_FREQ, cosim.FAILED)
_STATE_FORMAT = 3

def _mesh_state(mesh):
    """The mesh data at several torques of a simulation (GearPair at the reference torque, its MeshByTorque)
    as plain data for the FMU state, or None."""
    if mesh is None:
        return None
    gp = mesh[0]
    return {"gear_pair": gp.to_dict(), "torques": list(gp.mesh.torques),
            "fields": [{k: (list(v[i]) if isinstance(v[i], tuple) else v[i]) for k, v in gp.mesh.fields}
                       for i in range(len(gp.mesh.torques))]}


def _mesh_from_state(d, p):
    """(GearPair, MeshFollower) of _mesh_state's data (the follower's switching levels: those of p)."""
    if d is None:
        return None
    from hbm_core.model.meshdata import MeshByTorque
    from hbm_core.model.meshfollow import MeshFollower
    from hbm_core.model.physical import gear_pair_with
    mesh = MeshByTorque(d["torques"], d["fields"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalWarning)
        gp = gear_pair_with({k: v for k, v in d["gear_pair"].items() if k not in mesh.names}, {}, mesh=mesh)
    return gp, MeshFollower(gp, x_switch=p.x_switch, x_switch_g=p.x_switch_g)


#: the FMU's variables, in value-reference order (fmu_src/variables.py), with the declarations' start values
VARIABLES = variables({**PHYSICAL_DEFAULTS, **si_starts()}, dict(omega=0.5, Tp=0.1, **physical_starts()))
#: the start values the FMU was built with (build-fmu --start: {name: value}), a file of its resources/ folder
#: (data, not code: the bundled packages, their digest and their compiled kernels are those of any build)
BUILD_STARTS = "hgp_starts.json"


def build_starts(resources):
    """{name: start value} of the FMU whose resources folder is ``resources`` (BUILD_STARTS), or {}."""
    f = os.path.join(resources, BUILD_STARTS) if resources else None
    if not f or not os.path.isfile(f):
        return {}
    with open(f, encoding="utf-8") as fh:
        return json.load(fh)


def default_experiment(variables):
    """The DefaultExperiment in the time of the start value of ``units``: dimensionless, 300 (about 40 mesh
    periods of the baseline at omega~ = 0.5) in steps of 0.05; physical, 0.5 s in steps of 0.1 ms (about 170 mesh
    periods of 2.9 ms at the SI start values, 29 steps each)."""
    units = next(v.start for v in variables if v.name == "units")
    if units == "physical":
        return DefaultExperiment(start_time=0.0, stop_time=0.5, step_size=1e-4, tolerance=1e-8)
    return DefaultExperiment(start_time=0.0, stop_time=300.0, step_size=0.05, tolerance=1e-8)
#: unit of every Real variable (post-processed into modelDescription.xml by the build)
UNITS = {v.name: v.unit for v in VARIABLES if v.type == "Real"}
_TWINS = twins(VARIABLES)                                # Integer twin -> its Enumeration
_CALCULATED_START = {"Real": 0.0, "Boolean": False, "Integer": 0}
#: parameters that read back the value in use: those of Eq. (31), the SI ones, the tooth counts
_READBACK = ([k for k in _params.SCALARS if k != "Tp"] + [n for key in _params.SERIES for n in series_names(key)]
             + list(SHARED_SI) + si_names())


def frequency_input(c, z_p):
    """(input slot, name, mesh frequency per unit of the input) of the frequency input of choices ``c``."""
    if c["units"] == "dimensionless":
        return 0, "omega", 1.0
    if c["frequency_input"] == "pinion_speed":
        return 4, "pinion_speed", float(z_p)
    return 2, "mesh_frequency", 1.0


def _warned(caught) -> str:
    """Caught warnings in one line: message (file:line), each once."""
    seen = []
    for w in caught:
        t = f"{w.category.__name__}: {w.message} ({os.path.basename(w.filename)}:{w.lineno})"
        if t not in seen:
            seen.append(t)
    return "; ".join(seen[:5]) + (f"; and {len(seen) - 5} more" if len(seen) > 5 else "")


class FmiError(Exception):
    """A user-caused problem: the FMI call returns fmi2Error (the binding logs the message)."""
    fmi_status = int(Fmi2Status.error)


class FmiDiscard(Exception):
    """A step the master can retry: fmi2DoStep returns fmi2Discard, the state is unchanged."""
    fmi_status = int(Fmi2Status.discard)


def _input_property(i):
    def set_(self, v):
        self._in[i] = v
        self._touched.add(INPUTS[i])   # set by the importer (pinion_torque: the config_file's T_p then yields)
        self._dirty = True   # in Initialization Mode the start is computed again when it is read
    return property(lambda self: float(self._in[i]), set_)


class GearPairSlave(Fmi2Slave):
    author = "hbm-core developers"
    description = ("Nonlinear hypoid/spiral bevel gear pair, Eq. (31a) of Yang & Lim (2011): backlash, "
                   "time-varying asymmetric mesh stiffness, damping and rotation radii; event-located "
                   "DOP853; optional start on an HBM steady state. Driveline ports (units = physical): pinion "
                   "speed and torque in, mesh force and the mesh torques on pinion and gear out (Eqs. 1a-b, "
                   "31l-m). DefaultExperiment in dimensionless time (in s for an FMU built with --start "
                   "units=physical); see documentation/index.html")
    version = __version__
    license = "MIT"
    default_experiment = default_experiment(VARIABLES)
    log_categories = {
        "logStatusWarning": "Messages with status Warning",
        "logStatusDiscard": "Messages with status Discard (a step the master can retry; the state is unchanged)",
        "logStatusError": "Messages with status Error (user-caused problems and internal errors: the call failed)",
        "logInit": "Initialisation: parameters, units, start state",
        "logHBM": "HBM initialiser: solutions found and the one picked",
        "logEvents": "Contact events: first impact, double-sided impacts, integrator trouble",
        "logAll": "All messages",
    }

    def __init__(self, **kwargs):
        self._in = np.zeros(len(INPUTS))  # the inputs, shared with the simulation's native step
        self._dirty = True                 # knowns changed since the simulation was started
        super().__init__(**kwargs)
        # the declarations with this FMU's start values; the model description pythonfmu makes at the build is
        # of an instance whose resources folder holds them too
        self._variables = with_starts(VARIABLES, build_starts(self.resources))
        self.default_experiment = default_experiment(self._variables)
        self._mode = "instantiated"       # instantiated -> initialization -> running -> terminated
        self._touched = set()             # parameters set by the importer
        self._sim = None
        self._start_time = 0.0
        self._p = None                    # the effective parameters and scales of the simulation
        self._scales_used = None
        self._mesh = None                 # config_file mesh data at several torques: (GearPair, MeshFollower)
        self._mesh_logged = False         # the torque outside the mesh data's torques: said once per start
        for v in self._variables:
            self._register(v)
        self._input_starts = {n: float(getattr(self, n)) for n in INPUTS}
        self._param_starts = {k: getattr(self, k) for k in _READBACK}
        # value reference -> kind of the native getters/setters (cosim.output_core), -1 = Python only
        self._vr_kind = np.full(len(self.vars), -1, dtype=np.int64)
        # the flange ports natively in coupling = flanges only (cosim.flange_output_core); in speed mode, where
        # they are 0, in Python
        self._vr_kind_flanges = np.full(len(self.vars), -1, dtype=np.int64)
        for vr, var in self.vars.items():
            kind = _OUTPUT_KIND.get(var.name, -1)
            self._vr_kind[vr] = -1 if kind in cosim.FLANGE_KINDS else kind
            self._vr_kind_flanges[vr] = kind

    # ---- inputs: stored in self._in (the native setters write there) -----------------------------
    omega, Tp, mesh_frequency, pinion_torque, pinion_speed, gear_torque = (_input_property(i)
                                                                            for i in range(len(INPUTS)))

    def _register(self, v):
        """Register declaration ``v``: its start value, and how it is read and set."""
        n = v.name
        if v.causality in ("output", "calculatedParameter"):
            if v.causality == "calculatedParameter":
                setattr(self, n, _CALCULATED_START[v.type])
            self.register_variable(fmi_variable(v, getter=lambda: self._read(n)))
            return
        if v.causality == "input":
            self._in[INPUTS.index(n)] = v.start   # its start value, not a value the importer set
            self.register_variable(fmi_variable(v))
            return
        setattr(self, n, v.start)
        getter = None
        if v.type == "Enumeration":
            items = enum_items(self._variables, n)
            getter = lambda: items.index(getattr(self, n)) + 1   # noqa: E731
        self.register_variable(fmi_variable(v, getter=getter, setter=self._setter(v)))

    def _setter(self, decl):
        conv = {"Real": float, "String": str}.get(decl.type, int)

        def set_(value):
            try:
                v = conv(value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise FmiError(f"parameter {decl.name}: bad value {show_value(value)} ({exc})") from None
            try:
                v = check_value(decl, v, self._variables)   # its own range; combinations at fmi2ExitInitializationMode
            except ParameterError as exc:
                raise FmiError(f"parameter {exc}") from None
            setattr(self, decl.name, v)
            self._touched.add(decl.name)
            self._dirty = True
        return set_

    def _read(self, name):
        """An output or calculated parameter. In Initialization Mode the initial unknowns are computed from the
        current parameters and inputs (FMI 2.0: a master reads them there to initialise what is connected to
        them); again after any of them changed."""
        if self._mode == "initialization" and (self._sim is None or self._dirty):
            self._start()
        if name not in _OUTPUT_KIND:
            return getattr(self, name)
        s = self._sim
        if s is None or not s.started:
            # only before any start (the exact outputs' start values) or after a failed one
            return {"time_dimless": 0.0, "impacts": 0, "contact": 0}.get(name, math.nan)
        if name == "contact":
            return s.contact
        if name == "impacts":
            return s.impacts
        return s.output(_OUTPUT_KIND[name])

    # ---- what the build writes into the model description -------------------------------------
    def to_xml(self, *args, **kwargs):
        """pythonfmu's model description, with this instance's DefaultExperiment (pythonfmu 0.7 takes the
        class's: the one of the declarations' start values, not of the build's --start units)."""
        root = super().to_xml(*args, **kwargs)
        ex, de = root.find("DefaultExperiment"), self.default_experiment
        for key, value in (("startTime", de.start_time), ("stopTime", de.stop_time), ("stepSize", de.step_size),
                           ("tolerance", de.tolerance)):
            ex.set(key, str(value))
        return root

    def model_interface(self):
        """Units, enumeration types and the dependencies of ModelStructure (names), for the build."""
        return model_interface([(v.name, v.causality) for v in self.vars.values()], UNITS, _TWINS)

    # ---- lifecycle ----------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """stop_time is enforced by the binding (a step past it is fmi2Error). A tolerance the master
        defines becomes the integrator's rtol (FMI 2.0, 2.1.6), unless the importer set rtol itself."""
        if start_time is not None and not math.isfinite(start_time):
            raise FmiError(f"startTime = {start_time!r} must be finite")
        if tolerance is not None:
            try:
                checks.real("tolerance (fmi2SetupExperiment)", tolerance, cosim.RTOL_MIN, cosim.RTOL_MAX)
            except ParameterError as exc:
                raise FmiError(f"{exc} (it is the integrator's relative tolerance)") from None
            if "rtol" in self._touched:
                self.log(f"the integrator keeps rtol = {self.rtol!r} (set as a parameter), not the master's "
                         f"tolerance {float(tolerance)!r}", category="logInit")
            else:
                self.rtol = float(tolerance)
                self.log(f"the integrator's rtol is the master's tolerance {self.rtol!r} (fmi2SetupExperiment)",
                         category="logInit")
        self._start_time = float(start_time) if start_time is not None else 0.0
        self._dirty = True

    def enter_initialization_mode(self):
        self._mode = "initialization"

    # ---- the parameter set: start values + config_file + set values -> Params (and GearPair), one conversion
    def _build_params(self, units):
        """(Params, Scales). units = physical: the SI description (a config_file [gear_pair] table, else the SI
        parameters' start values) with the SI parameters set on top, converted once. units = dimensionless:
        baseline <- config_file (parameters of Eq. 31, or a [gear_pair] table alone) <- the dimensionless
        parameters set."""
        path, data = si.read_config(self.config_file, self.resources) if self.config_file else (None, {})
        self._mesh = None
        if units == "physical":
            gp = self._physical_gear_pair(path, data)
            conv = gp.dimensionless()
            self.log("gear pair (SI): " + "; ".join(conv.summary()), category="logInit")
            switch = dict(x_switch=float(self.x_switch), x_switch_g=float(self.x_switch_g))
            p = conv.params.replace(**switch)
            if gp.mesh is not None:   # the mesh follows pinion_torque: the library's rule (model/meshfollow.py)
                from hbm_core.model.meshfollow import MeshFollower
                follower = MeshFollower(gp, **switch)
                p = follower.params()
                self._mesh = (gp, follower)
            self._read_back(p, units, conv.gear_pair)
            return p, conv.scales
        si.refuse_mesh_data(data)
        p, conv = _params.baseline(), None
        tab = data.pop("gear_pair", None)
        if tab is not None:   # the SI description: the whole parameter set and its scales
            if data:
                raise ParameterError("config_file [gear_pair]", sorted(data), "is the whole parameter set (SI): "
                                     "put no dimensionless keys beside it")
            with warnings.catch_warnings(record=True) as seen:
                warnings.simplefilter("always", PhysicalWarning)
                conv = gear_pair_from_dict(tab, "config_file [gear_pair]").dimensionless()
            for w in seen:
                self.log(f"config_file [gear_pair]: {w.message}", status=Fmi2Status.warning,
                         category="logStatusWarning")
            self.log("config_file [gear_pair]: " + "; ".join(conv.summary()), category="logInit")
            p = conv.params
        given = tab is not None or "Tp" in data
        if path is not None:
            p = _params.from_dict(data, base=p)
        if given:   # as pinion_torque in units = physical: the file's torque is the input's start value
            if "Tp" not in self._touched:
                self._in[1] = p.Tp
                self.log(f"Tp starts at config_file {'[gear_pair] T_p' if tab is not None else 'Tp'} = {p.Tp!r} "
                         "(dimensionless; the input was not set)", category="logInit")
            elif p.Tp != float(self._in[1]):
                self.log(f"config_file Tp = {p.Tp!r} (dimensionless) is not used: the pinion torque is the input Tp, "
                         f"set to {float(self._in[1])!r}", category="logInit")
        changes = {k: getattr(self, k) for k in _params.SCALARS if k in self._touched}
        for key in _params.SERIES:
            names = series_names(key)
            if any(n in self._touched for n in names):
                changes[key] = si.overlay(getattr(p, key), names, self._touched, lambda n: getattr(self, n))
        if changes:
            p = p.replace(**changes)
        self._read_back(p, units, conv.gear_pair if conv is not None else None)
        if conv is not None:
            return p, conv.scales
        # the physical scales (the outputs come in SI in both unit modes), Eqs. 18c, 20, 31c
        return p, pinion_scales(p.sigma, self.b, self.k_d1, self.I_p, self.lambda_pd1, self.lambda_gd1)

    def _physical_gear_pair(self, path, data):
        """The GearPair of units = physical: a config_file [gear_pair] table, else the SI parameters' start
        values, with the SI parameters the importer set on top (si.compose: the library's rules). Its
        PhysicalWarnings are logged with status Warning."""
        touched, starts = self._touched, self._param_starts
        mesh = None
        if path is not None:
            tab = data.pop("gear_pair", None)
            mesh_tab = data.pop("mesh_data", None)
            if tab is None or data:
                raise ParameterError("config_file", path, "with units = physical must hold one [gear_pair] table "
                                     "(the SI description: z_p, z_g, I_p, I_g, ..., te; and a [mesh_data] table) and "
                                     "nothing else"
                                     + (f"; {', '.join(sorted(data))} are for units = dimensionless" if data else ""))
            if mesh_tab is not None:   # mesh tables (CSV, relative to the config_file): fitted by the library
                base, mesh = self._mesh_data_gear_pair(path)
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", PhysicalWarning)   # logged once, for the gear pair in use
                    base = gear_pair_from_dict(tab, "config_file [gear_pair]").to_dict()
            T_file = base.pop("T_p")
            if "pinion_torque" not in touched:   # the table's torque is the input's start value (it reads back)
                self._in[3] = T_file
                self.log(f"pinion_torque starts at config_file [gear_pair] T_p = {T_file!r} N.m (the input was "
                         "not set)", category="logInit")
            elif T_file != float(self._in[3]):   # a notice: the torque is an input, the master gives it
                self.log(f"config_file [gear_pair] T_p = {T_file!r} N.m is not used: the pinion torque is the input "
                         f"pinion_torque, set to {float(self._in[3])!r} N.m", category="logInit")
            set_si = sorted(touched & set(si_names() + list(SHARED_SI)))
            self.log(f"units = physical: the gear pair of config_file {path} [gear_pair]"
                     + (f", with {', '.join(set_si)} set" if set_si else ""), category="logInit")
        else:
            base = si.start_fields(starts)
            kept = si.kept_starts(starts, touched)
            if kept:   # a notice, not a warning: the start values are the documented Table 2 excitation
                self.log(f"units = physical: {len(kept)} excitation terms keep their start values, Table 1's "
                         f"excitation for the Table 2 gear pair ({', '.join(f'{n} = {starts[n]:.4g}' for n in kept)}): "
                         "set each (0 for none), or give a config_file [gear_pair] table, where a term not given "
                         "is zero", category="logInit")
        gp, warned = si.compose(base, touched, lambda n: getattr(self, n), float(self._in[3]), mesh=mesh)
        for text in warned:
            self.log(f"gear pair: {text}", status=Fmi2Status.warning, category="logStatusWarning")
        if mesh is not None:
            self._mesh_parameters_unset(gp, mesh)
            self._mesh_logged = False
            T_in = float(self._in[3])
            self.log(f"mesh: config_file mesh data at the torques {', '.join(f'{t:g}' for t in mesh.torques)} N.m; "
                     f"the mesh follows pinion_torque (linear in each coefficient between neighbouring torques, held "
                     f"over a step), starting at {gp.T_p:g} N.m", category="logInit")
            if math.isfinite(T_in) and si.clamped_torque(mesh, T_in)[1]:
                self._log_mesh_outside(T_in, None, mesh.range)
        return gp

    def _mesh_data_gear_pair(self, path):
        """(fields with T_p, MeshByTorque or None) of a config_file with a [mesh_data] table: the library's
        read_gear_pair_file (tables relative to the file, fitted; PhysicalWarnings logged with status
        Warning). One table: its fitted fields (a fixed mesh)."""
        from hbm_core.model.physical import read_gear_pair_file
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", PhysicalWarning)
            gp_file, fit = read_gear_pair_file(path)
        for line in fit.summary():
            self.log(f"config_file [mesh_data]: {line}", category="logInit")
        for text in fit.warnings:   # the pair's own (usual ranges) are logged once by _physical_gear_pair
            self.log(f"config_file [mesh_data]: {text}", status=Fmi2Status.warning, category="logStatusWarning")
        return gp_file.to_dict(), gp_file.mesh

    def _mesh_parameters_unset(self, gp, mesh):
        """The SI parameters the mesh data give (k_d1, k_c1, k_d_cos1, ..., te_...) are not the importer's:
        one set to a value other than its start value and the value in use is refused; the others read back
        the value in use (at the start torque)."""
        names = si.mesh_parameter_names(mesh)
        in_use = dict(si.si_values(gp), **{k: float(getattr(gp, k)) for k in SHARED_SI})
        for n in names:
            if n not in self._touched:
                continue
            v = getattr(self, n)
            if v != self._param_starts[n] and not math.isclose(v, in_use.get(n, math.nan), rel_tol=1e-12):
                raise ParameterError(n, v, "is given by the config_file's mesh data at several torques (the tables' "
                                     "fits, interpolated at pinion_torque): leave it unset, or change the tables")
        self._touched -= set(names)

    def _log_mesh_outside(self, T, t, torque_range):
        """Once per start: the torque is outside the mesh data's torques, the end table's mesh is used."""
        if self._mesh_logged:
            return
        self._mesh_logged = True
        lo, hi = torque_range
        end = lo if T < lo else hi
        when = "at the start" if t is None else f"at t = {t:.10g} s"
        # a notice, status OK: the behaviour is the documented one (docs/fmu.md, Status), the run is right for
        # the end table's mesh, and a driveline that starts from 0 N.m would stop every strict master
        self.log(f"pinion_torque = {T:g} N.m {when} is outside the torques of the mesh data, {lo:g} ... {hi:g} "
                 f"N.m: the mesh is the {end:g} N.m table's (clamped, nothing extrapolated) while the torque stays "
                 "outside (said once)", category="logEvents")

    def _read_back(self, p, units, gp):
        """Every parameter reads back the value in use, also when it came from config_file: the dimensionless
        set p, the SI description gp (else the one p implies with the scale parameters). Parameters the
        importer set keep their value where they have an effect; one set without effect is refused first
        (si.refuse_unused), before anything changes."""
        keep = self._touched - set(si.unused_names(units))
        shared = {k: getattr(self, k) if k in keep else self._param_starts[k] for k in SHARED_SI}
        vals = si.read_back(p, self._param_starts, gp, shared)
        si.refuse_unused(units, self._touched, lambda n: getattr(self, n), self._param_starts, vals)
        for k, v in vals.items():
            if k not in keep:
                setattr(self, k, v)

    def _new_sim(self, p, scales, inputs=None, values=None, mesh=None):
        """The simulation for the parameters (``values``: those of a saved state instead of the instance's;
        ``mesh``: a MeshFollower, mesh data at several torques)."""
        g = (lambda n: values[n]) if values is not None else (lambda n: getattr(self, n))
        c = choices(self._variables, g)
        slot, name, ratio = frequency_input(c, g("z_p"))
        physical = c["units"] == "physical"
        if c["coupling"] == "flanges":
            from hbm_core.timedomain.flanges import FlangeScales
            if not physical:
                raise ParameterError("coupling", "flanges", "needs units = physical (torques in N.m, time in s): set "
                                     "units = physical (units_int = 2)")
            fs = FlangeScales.of({k: g(k) for k in ("b", "lambda_pd1", "lambda_gd1", "z_p", "I_p", "I_g")}, scales)
            return FlangeCoSim(p, scales, fs, rtol=float(g("rtol")), atol=float(g("atol")),
                               inputs=self._in if inputs is None else inputs, torque_slots=(3, 5), mesh=mesh)
        return GearPairCoSim(p, scales, rtol=float(g("rtol")), atol=float(g("atol")),
                             inputs=self._in if inputs is None else inputs, input_slots=(slot, 3 if physical else 1),
                             physical_io=physical, speed_ratio=ratio, frequency_name=name, mesh=mesh)

    def _start(self):
        """_start_checked, with the numerical warnings (numpy RuntimeWarnings of an overflow) caught: they go
        through the FMI logger (part of the error message if the start fails), not to the host's stderr."""
        import warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                self._start_checked()
            except FmiError as exc:
                if caught:
                    raise FmiError(f"{exc} (numerical warnings on the way: {_warned(caught)})") from None
                raise
        if caught:
            self.log(f"numerical warnings during initialisation: {_warned(caught)}", category="logInit")

    def _start_checked(self):
        """Build the simulation from the parameters and inputs and compute its start (the initial unknowns)."""
        try:
            if not self.hbm_omega_min < self.hbm_omega_max:
                raise ParameterError("hbm_omega_min, hbm_omega_max", (self.hbm_omega_min, self.hbm_omega_max),
                                     "must satisfy hbm_omega_min < hbm_omega_max")
            c = choices(self._variables, lambda n: getattr(self, n))
            units, init, branch = c["units"], c["init"], c["hbm_branch"]
            if "pinion_torque" not in self._touched:   # a previous start's config_file T_p does not stay
                self._in[3] = self._input_starts["pinion_torque"]
            if "Tp" not in self._touched:
                self._in[1] = self._input_starts["Tp"]
            p, scales = self._build_params(units)
            sim = self._new_sim(p, scales, mesh=self._mesh[1] if self._mesh else None)
            flanges = c["coupling"] == "flanges"
            slot, fname, ratio = frequency_input(c, self.z_p)
            w_in, T_in = float(self._in[slot]), float(self._in[3 if units == "physical" else 1])
            if flanges:   # the start speed is a parameter; the torques are the inputs
                w_in, fname, ratio = float(self.pinion_speed_start), "pinion_speed_start", float(self.z_p)
            self.log("choices: " + ", ".join(f"{n} = {c[n]}" + (f" (by {t} = {int(getattr(self, t))})"
                                                                if int(getattr(self, t)) else "")
                                              for t, n in _TWINS.items()), category="logInit")
            self.log(f"parameters: {json.dumps(p.to_dict())}", category="logInit")
            self.log(f"units: {units} (frequency input {fname}"
                     + (f", mesh frequency = {ratio:g} {fname}" if ratio != 1 else "")
                     + f"), scales {scales.to_dict()}", category="logInit")
            used = {3, 5} if flanges else {slot, 3 if units == "physical" else 1}
            unused = [n for i, n in enumerate(INPUTS) if i not in used and float(self._in[i]) != self._input_starts[n]]
            for n in unused:
                self.log(f"input {n} = {float(getattr(self, n))!r} is set but not used (units = {units}"
                         + (f", frequency_input = {c['frequency_input']}" if units == "physical" and not flanges else "")
                         + (", coupling = flanges: the torques pinion_torque and gear_torque drive the shafts, the "
                            "start speed is pinion_speed_start)" if flanges else
                            f"): the mesh frequency comes from {fname}" + (" (gear_torque is read in coupling = "
                                                                           "flanges)" if n == "gear_torque" else "")),
                         status=Fmi2Status.warning, category="logStatusWarning")
            rule = int(self.hbm_index) if branch == "index" else branch
            if init == "hbm":
                self.log(f"HBM initialiser: R = {self.hbm_harmonics}, branch over "
                         f"[{self.hbm_omega_min}, {self.hbm_omega_max}], rule {branch}"
                         + (f" {rule}" if branch == "index" else ""), category="logHBM")
                if branch != "index" and "hbm_index" in self._touched:
                    self.log(f"hbm_index = {self.hbm_index} is not used: hbm_branch = {branch} (set "
                             f"hbm_branch = index to start on solution {self.hbm_index})", status=Fmi2Status.warning,
                             category="logStatusWarning")
            # where the kernels were compiled on this machine, an HBM start's compile at its first use
            # (cosim.warm_up): say how many and how long, at OK level (fmi2Instantiate gave the one Warning)
            with CompileWatch() as watch:
                msg = sim.start(self._start_time, w_in, T_in, init, self.x0, self.v0, self.phi0, rule,
                                int(self.hbm_harmonics), (self.hbm_omega_min, self.hbm_omega_max),
                                c["hbm_fallback"])
            if watch.count:
                self.log(f"first {init} start with this numba, Python and CPU: compiled {watch.count} kernels of it "
                         f"once, in {watch.seconds:.1f} s (cached; later processes load them)", category="logInit")
            st = sim.start_info
            rms = mean = 0.0
            stable, nsol = False, len(sim.fallback_solutions)
            if st is not None:
                for i, q in enumerate(st.solutions):
                    self.log(f"  solution {i}: rms {q.rms:.8g}, mean {q.mean:.8g}, "
                             f"{'stable' if q.stable else 'unstable'}, |mu| max {max(abs(m) for m in q.multipliers):.4g}",
                             category="logHBM")
                rms, mean, stable, nsol = st.point.rms, st.point.mean, bool(st.point.stable), len(st.solutions)
            # with a fallback taken, this one line (status OK) says which, and why
            self.log(msg, category="logHBM" if init == "hbm" else "logInit")
        except (ParameterError, NoSolution) as exc:
            self._sim = None
            raise FmiError(f"initialisation failed: {exc}") from None
        except Exception as exc:
            self._sim = None
            if is_interrupt(exc):
                raise KeyboardInterrupt from exc
            raise FmiError(f"initialisation failed (internal error): {exc!r}\n{traceback.format_exc()}") from None
        self._sim, self._p, self._scales_used = sim, p, scales
        self.init_rms, self.init_mean, self.init_stable, self.init_solutions = rms, mean, stable, nsol
        self.omega_n, self.gear_ratio = scales.omega_n, self.z_g / self.z_p
        self._dirty = False

    def exit_initialization_mode(self):
        if self._sim is None or self._dirty:
            self._start()
        self._mode = "running"

    def do_step(self, current_time, step_size):
        s = self._sim
        if s is None or self._mode != "running":
            raise FmiError("fmi2DoStep before initialisation (call fmi2ExitInitializationMode first)")
        try:
            ok, msg, _ = s.step(current_time, step_size)
        except Exception as exc:
            if is_interrupt(exc):
                raise KeyboardInterrupt from exc
            raise
        code = s.last_code
        if code < 0:
            if code in _RETRYABLE:
                raise FmiDiscard(f"step from t = {current_time!r} discarded, the state is unchanged: {msg}")
            raise FmiError(msg)
        if code > 0:
            self.after_native_step(code, current_time, step_size)
        if s.mesh_outside is not None and not self._mesh_logged:
            self._log_mesh_outside(s.mesh_outside[1], s.mesh_outside[0], (s.mesh.torques[0], s.mesh.torques[-1]))
        return True

    def after_native_step(self, code, current_time, step_size):
        """Log the events a step saw for the first time (cosim.step_core's event bits)."""
        if code & cosim.EV_FIRST_IMPACT:
            self.log(f"first impact in the step ending at t = {current_time + step_size:.10g}", category="logEvents")
        if code & cosim.EV_COAST_CONTACT:
            self.log(f"coast-side contact (double-sided impact) at t = {current_time + step_size:.10g}",
                     category="logEvents")
        if code & cosim.EV_LONG_STEP:   # a notice, said once: the master chose the step
            T = self._sim.mesh_period()
            self.log(f"the communication step {step_size:.6g} s (from t = {current_time:.10g} s) is longer than one "
                     f"mesh period {T:.6g} s ({step_size / T:.3g} mesh periods per step): the outputs are sampled "
                     "below the mesh frequency (aliased); for the mesh dynamics use steps of a fraction of "
                     "2 pi / mesh frequency (fmpy: output_interval)", category="logEvents")

    def terminate(self):
        self._mode = "terminated"

    def fmi_time(self):
        """The FMU's current time (the end of the last step)."""
        s = self._sim
        return s.fmu_time() if s is not None and s.started else self._start_time

    # ---- native entry points (the binding calls them instead of do_step/get/set when offered) ------
    def native_interface(self):
        """(step, get_real, set_real, get_integer, ctx, keep) for the binding, or None (no numba, not running,
        or HBM_CORE_FMU_NATIVE=0)."""
        s = self._sim
        if s is None or self._mode != "running" or os.environ.get("HBM_CORE_FMU_NATIVE", "1") == "0" \
                or s.mesh is not None:   # a mesh at several torques: steps in Python
            return None
        fns = cosim.native_flange_functions() if isinstance(s, FlangeCoSim) else cosim.native_functions()
        if fns is None:
            return None
        table, keep = s.native_context(self._vr_kind_flanges if isinstance(s, FlangeCoSim) else self._vr_kind)
        return (*fns, int(table.ctypes.data), keep)

    # ---- FMU state: variables, effective parameters, and the integrator's whole state ----------------
    def _get_fmu_state(self):
        s = self._sim
        return {"format": _STATE_FORMAT, "hbm_core": __version__,
                "vars": {v.name: getattr(self, v.local_name) for v in self.vars.values()
                         if v.causality != Fmi2Causality.output},
                "mode": self._mode, "touched": sorted(self._touched), "start_time": self._start_time,
                "params": self._p.to_dict() if self._p is not None else None,
                "scales": self._scales_used.to_dict() if self._scales_used is not None else None,
                "mesh": _mesh_state(self._mesh), "mesh_logged": self._mesh_logged,
                "sim": s.get_state() if s is not None else None}

    def _set_fmu_state(self, state):
        """Restore a state of _get_fmu_state: the parameters it was computed with come back with it (the
        simulation is rebuilt from them), so the instance never mixes two parameter sets. A state that is
        not one of ours is FmiError and changes nothing."""
        def bad(why):
            return FmiError(f"the FMU state cannot be restored: {why}")
        if not isinstance(state, dict) or state.get("format") != _STATE_FORMAT:
            raise bad("it is not a state of this FMU (or of another version of it)")
        try:
            values = dict(state["vars"])
            mode = state["mode"]
            touched = set(state["touched"])
            start_time = float(state["start_time"])
            pd, sd, simst = state["params"], state["scales"], state["sim"]
        except (KeyError, TypeError, ValueError) as exc:
            raise bad(f"missing or malformed entry ({exc!r})") from None
        if mode not in ("instantiated", "initialization", "running", "terminated"):
            raise bad(f"unknown mode {show_value(mode)}")
        by_name = {v.name: v for v in self.vars.values() if v.causality != Fmi2Causality.output}
        if set(values) != set(by_name):
            raise bad("its variables are not this FMU's")
        sim = p = scales = mesh = None
        try:
            if simst is not None:
                p = _params.from_dict(pd, base=_params.baseline())
                scales = Scales(**sd) if sd is not None else None
                mesh = _mesh_from_state(state.get("mesh"), p)
                sim = self._new_sim(p, scales, inputs=np.zeros(len(INPUTS)), values=values,
                                    mesh=mesh[1] if mesh else None)
                sim.set_state(simst)
        except (ParameterError, TypeError, ValueError, KeyError) as exc:
            raise bad(str(exc)) from None
        # commit: nothing above changed the instance
        old_in = self._in.copy()
        try:
            for name, value in values.items():
                setattr(self, by_name[name].local_name, value)
        except Exception as exc:
            self._in[:] = old_in
            raise bad(f"a variable could not be restored ({exc!r})") from None
        if sim is not None:
            sim.inputs = self._in
        self._sim, self._p, self._scales_used = sim, p, scales
        self._mesh, self._mesh_logged = mesh, bool(state.get("mesh_logged", False))
        self._mode, self._touched, self._start_time = mode, touched, start_time
        self._dirty = sim is None


def check_starts(resources):
    """Start the slave as a master that sets nothing starts the FMU whose resources folder ``resources`` holds
    BUILD_STARTS: a combination that cannot start (coupling = flanges in units = dimensionless, init = hbm where
    there is no solution) is a ParameterError at the build, not an fmi2Error on the user's machine."""
    inst = GearPairSlave(instance_name="start-values", resources=str(resources))
    inst.setup_experiment(0.0)
    inst.enter_initialization_mode()
    try:
        inst.exit_initialization_mode()
    except (FmiError, ParameterError) as exc:
        given = ", ".join(f"{k}={v}" for k, v in build_starts(resources).items())
        raise ParameterError("--start", given, f"the FMU does not start at these start values: {exc}") from None
