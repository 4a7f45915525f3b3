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
import re
import traceback

import numpy as np
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from . import __version__, checks, cosim
from . import params as _params
from .cosim import GearPairCoSim, validate_tolerances
from .errors import ParameterError, _show, is_interrupt
from .initial import RULES, NoSolution
from .physical import PhysicalParams, Scales, dimensionless, scales_from

#: harmonics exposed as scalar FMU parameters per series (paper index 2 .. 2H+1)
SERIES_HARMONICS = 3

_SCALAR_UNITS = {"Tp": "1", "zeta": "1", "sigma": "1", "r_k": "1", "r_da": "1", "r_p": "1", "r_g": "1",
                 "x_switch": "1", "x_switch_g": "1"}
_INPUTS = ("omega", "Tp", "mesh_frequency", "pinion_torque")   # slots of GearPairSlave._in
_OUTPUT_KIND = {"x": cosim.X, "v": cosim.V, "phase": cosim.PHASE, "time_dimless": cosim.TIME, "dte": cosim.DTE,
                "mesh_force": cosim.FORCE_OUT, "dte_m": cosim.DTE_M, "mesh_force_N": cosim.FORCE_N,
                "contact": cosim.INT_CONTACT, "impacts": cosim.INT_IMPACTS,
                **{n: cosim.INPUT_BASE + i for i, n in enumerate(_INPUTS)}}
# steps the master can retry (fmi2Discard); the other step failures are errors of the call
_RETRYABLE = (cosim.BAD_STEP, cosim.BAD_INPUT, cosim.NEG_FREQ, cosim.FAILED)
_STATE_FORMAT = 2


class FmiError(Exception):
    """A user-caused problem: the FMI call returns fmi2Error (the binding logs the message)."""
    fmi_status = int(Fmi2Status.error)


class FmiDiscard(Exception):
    """A step the master can retry: fmi2DoStep returns fmi2Discard, the state is unchanged."""
    fmi_status = int(Fmi2Status.discard)


def series_names(key):
    return [f"{key}{i}" for i in range(2, 2 * SERIES_HARMONICS + 2)]


def _input_property(i):
    return property(lambda self: float(self._in[i]), lambda self, v: self._in.__setitem__(i, v))


#: unit of every variable (post-processed into modelDescription.xml by build_fmu.py)
UNITS = {}


class GearPairSlave(Fmi2Slave):
    author = "hbm-core developers"
    description = ("Nonlinear hypoid/spiral bevel gear pair, Eq. (31a) of Yang & Lim (2011): backlash, "
                   "time-varying asymmetric mesh stiffness, damping and rotation radii; event-located "
                   "DOP853; optional start on an HBM steady state")
    version = __version__
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=300.0, step_size=0.05, tolerance=1e-8)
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
        self._in = np.zeros(len(_INPUTS))  # the inputs, shared with the simulation's native step
        super().__init__(**kwargs)
        base = _params.baseline()
        self._mode = "instantiated"       # instantiated -> initialization -> running -> terminated
        self._touched = set()             # parameters set by the importer
        self._sim = None
        self._start_time = 0.0
        self._p = None                    # the effective parameters and scales of the simulation
        self._scales_used = None
        # ---- parameters ----------------------------------------------------------------------
        self.units = "dimensionless"
        self._reg_string("units", "'dimensionless' (time, frequency, torque dimensionless as Eq. 31) or "
                         "'physical' (time in s, mesh frequency in rad/s, torque in N.m; needs omega_n, b)")
        self.config_file = ""
        self._reg_string("config_file", "TOML file of dimensionless parameters (any series length); an optional "
                         "[physical] table (I_p, I_g, lambda_pd1, ..., b, T_p) gives the physical scales")
        for k, (rule, desc) in _params.SCALARS.items():
            if k == "Tp":
                continue  # the torque is an input
            setattr(self, k, getattr(base, k))
            self._reg_param(k, f"{desc}; {rule}", _SCALAR_UNITS[k])
        for key, desc in _params.SERIES.items():
            coeffs = list(getattr(base, key)) + [0.0] * (2 * SERIES_HARMONICS)
            for i, name in enumerate(series_names(key)):
                setattr(self, name, coeffs[i])
                h, kind = i // 2 + 1, ("cos" if i % 2 == 0 else "sin")
                self._reg_param(name, f"{desc}: coefficient of {kind}({h} phi) (paper index {i + 2})", "1")
        # physical scales (used when units = 'physical' and no [physical] table is given)
        for name, unit, desc in (("omega_n", "rad/s", "natural frequency sqrt(k_d1/m_ed1) (Eq. 20-21)"),
                                 ("b", "m", "half backlash b (Eq. 19)"),
                                 ("k_d1", "N/m", "mean drive-side mesh stiffness (force scale k_d1 b)"),
                                 ("I_p", "kg.m2", "pinion inertia (torque scale b omega_n^2 I_p / lambda_pd1)"),
                                 ("lambda_pd1", "m", "mean pinion drive-side rotation radius (torque scale)")):
            setattr(self, name, 0.0)
            self._reg_param(name, f"{desc}; 0 = not given", unit)
        # initialisation
        self.init = "rest"
        self._reg_string("init", "'rest' (static deflection), 'state' (x0, v0) or 'hbm' (start on an HBM "
                         "period-one steady state at the starting frequency)")
        self.hbm_branch = "stable-max"
        self._reg_string("hbm_branch", "which HBM solution for init = 'hbm': 'stable-max' (stable, largest RMS), "
                         "'stable-min', 'max', 'min', or an index in branch order")
        self.x0, self.v0, self.phi0 = 1.175, 0.0, 0.0
        self._reg_param("x0", "initial dynamic displacement x~ for init = 'state'", "1")
        self._reg_param("v0", "initial velocity dx~/dt~ for init = 'state'", "1")
        self._reg_param("phi0", "initial mesh phase", "rad")
        self.hbm_harmonics = 24
        self.register_variable(Integer("hbm_harmonics", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="harmonics R of the HBM initialiser",
                                       setter=self._setter("hbm_harmonics", int)))
        self.hbm_omega_min, self.hbm_omega_max = 0.2, 2.5
        self._reg_param("hbm_omega_min", "dimensionless start of the branch the initialiser follows", "1")
        self._reg_param("hbm_omega_max", "dimensionless end of the branch the initialiser follows", "1")
        self.rtol, self.atol = 1e-8, 1e-10
        self._reg_param("rtol", "relative tolerance of the integrator", "1")
        self._reg_param("atol", "absolute tolerance of the integrator (dimensionless x)", "1")
        # ---- inputs ------------------------------------------------------------------------------
        self.omega, self.Tp = 0.5, 0.1
        self._reg_input("omega", "mesh frequency omega~ (dimensionless; used when units = 'dimensionless')", "1")
        self._reg_input("Tp", "pinion torque T~p (dimensionless, Eq. 31d; used when units = 'dimensionless')", "1")
        self.mesh_frequency, self.pinion_torque = 0.0, 0.0
        self._reg_input("mesh_frequency", "mesh frequency (used when units = 'physical')", "rad/s")
        self._reg_input("pinion_torque", "pinion torque T_p (used when units = 'physical')", "N.m")
        # ---- outputs: read from the simulation on demand (nothing is computed for unread outputs) ---
        self._start_outputs = {"x": 1.175, "v": 0.0, "dte": 1.175, "mesh_force": 0.0, "phase": 0.0, "dte_m": 0.0,
                               "mesh_force_N": 0.0, "time_dimless": 0.0, "contact": 1, "impacts": 0}
        self._reg_output("x", "dynamic displacement x~ = (delta - e)/b", "1")
        self._reg_output("v", "velocity dx~/dt~", "1")
        self._reg_output("dte", "dynamic transmission error delta~ = x~ + e~", "1")
        self._reg_output("mesh_force", "dynamic mesh force (restoring + damping) / (k_d1 b)", "1")
        self._reg_output("phase", "mesh phase, mod 2 pi", "rad")
        self._reg_output("dte_m", "dynamic transmission error (units = 'physical'; else 0)", "m")
        self._reg_output("mesh_force_N", "dynamic mesh force (units = 'physical' with k_d1; else 0)", "N")
        self._reg_output("time_dimless", "dimensionless time t~ since the start", "1")
        for name, desc in (("contact", "contact state: 1 drive side (x >= 1), 0 separated, -1 coast side (x <= -1)"),
                           ("impacts", "number of impacts (entries into contact on either flank) since the start")):
            self.register_variable(Integer(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                           initial=Fmi2Initial.exact, description=desc,
                                           getter=lambda n=name: self._output(n)))
        self.init_rms = self.init_mean = 0.0
        self.init_stable = False
        for name, desc in (("init_rms", "RMS of x - mean of the HBM solution started on (init = 'hbm')"),
                           ("init_mean", "mean of x of the HBM solution started on (init = 'hbm')")):
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                        description=desc))
            UNITS[name] = "1"
        self.register_variable(Boolean("init_stable", causality=Fmi2Causality.calculatedParameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                       description="whether the HBM solution started on is stable"))
        # value reference -> kind of the native getters/setters (cosim.output_core), -1 = Python only
        self._vr_kind = np.full(len(self.vars), -1, dtype=np.int64)
        for vr, var in self.vars.items():
            self._vr_kind[vr] = _OUTPUT_KIND.get(var.name, -1)

    # ---- inputs: stored in self._in (the native setters write there) -----------------------------
    omega, Tp, mesh_frequency, pinion_torque = (_input_property(i) for i in range(len(_INPUTS)))

    # ---- registration helpers -----------------------------------------------------------------
    def _setter(self, name, conv):
        def set_(value):
            try:
                v = conv(value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise FmiError(f"parameter {name}: bad value {_show(value)} ({exc})") from None
            self._check(name, v)
            setattr(self, name, v)
            self._touched.add(name)
        return set_

    def _check(self, name, v):
        """The value's own range (checked when it is set; combinations at fmi2ExitInitializationMode)."""
        try:
            if name in _params.SCALARS:
                _params.baseline().replace(**{name: v})
            elif name in ("rtol", "atol"):
                validate_tolerances(v if name == "rtol" else 1e-8, v if name == "atol" else 1e-10)
            elif name in ("hbm_omega_min", "hbm_omega_max"):
                checks.frequency(name, v)
            elif name == "hbm_harmonics":
                checks.integer(name, v, 1, checks.MAX_HARMONICS)
            elif name in ("omega_n", "b", "k_d1", "I_p", "lambda_pd1"):
                checks.real(name, v, 0.0)
            elif name == "init" and v not in ("rest", "state", "hbm"):
                raise ParameterError(name, v, "must be 'rest', 'state' or 'hbm'")
            elif name == "units" and v not in ("dimensionless", "physical"):
                raise ParameterError(name, v, "must be 'dimensionless' or 'physical'")
            elif name == "hbm_branch" and v not in RULES and not re.fullmatch(r"[0-9]{1,6}", v.strip()):
                raise ParameterError(name, v, f"must be one of {', '.join(RULES)} or a solution index 0, 1, ... "
                                     f"(at most 6 digits)")
            elif isinstance(v, float):
                checks.real(name, v)
            if isinstance(v, str) and any("\udc80" <= c <= "\udcff" for c in v):
                raise ParameterError(name, v, "must be UTF-8 text")
        except ParameterError as exc:
            raise FmiError(f"parameter {exc}") from None

    def _reg_param(self, name, desc, unit):
        UNITS[name] = unit
        self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description=desc, setter=self._setter(name, float)))

    def _reg_string(self, name, desc):
        self.register_variable(String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                      description=desc, setter=self._setter(name, str)))

    def _reg_input(self, name, desc, unit):
        UNITS[name] = unit
        self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    description=desc))

    def _reg_output(self, name, desc, unit):
        UNITS[name] = unit
        self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, description=desc,
                                    getter=lambda n=name: self._output(n)))

    def _output(self, name):
        s = self._sim
        if s is None or not s.started:
            return self._start_outputs[name]
        if name == "contact":
            return s.contact
        if name == "impacts":
            return s.impacts
        return s.output(_OUTPUT_KIND[name])

    # ---- lifecycle ----------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if start_time is not None and not math.isfinite(start_time):
            raise FmiError(f"startTime = {start_time!r} must be finite")
        self._start_time = float(start_time) if start_time is not None else 0.0

    def enter_initialization_mode(self):
        self._mode = "initialization"

    def _read_config(self):
        path = self.config_file
        if not os.path.isabs(path) and not os.path.exists(path) and self.resources:
            cand = os.path.join(self.resources, path)
            path = cand if os.path.exists(cand) else path
        data = _params.read_toml(path, "config_file")  # regular, small, UTF-8 files only (names why not)
        if not isinstance(data, dict):
            raise ParameterError("config_file", path, "must hold a TOML table")
        return path, data

    def _build_params(self):
        """Baseline <- config_file <- parameters set by the importer; (Params, Scales from [physical] or None)."""
        p = _params.baseline()
        phys = None
        if self.config_file:
            path, data = self._read_config()
            phys_tab = data.pop("physical", None)
            if phys_tab is not None:
                if not isinstance(phys_tab, dict):
                    raise ParameterError("config_file [physical]", phys_tab,
                                         "must be a table ([physical] with I_p, I_g, lambda_pd1, ... b, T_p)")
                try:
                    phys = PhysicalParams(**phys_tab)
                except TypeError as exc:
                    raise ParameterError("config_file [physical]", sorted(phys_tab), f"has wrong keys ({exc})")
                pp, scales = dimensionless(phys)
                p = p.replace(**{k: getattr(pp, k) for k in ("Tp", "zeta", "sigma", "r_k", "r_da", "r_p", "r_g")})
                phys = scales
            p = _params.from_dict(data, base=p)
        changes = {}
        for k in _params.SCALARS:
            if k in self._touched:
                changes[k] = getattr(self, k)
        for key in _params.SERIES:
            names = series_names(key)
            if any(n in self._touched for n in names):
                c = list(getattr(p, key)) + [0.0] * max(0, len(names) - len(getattr(p, key)))
                for i, n in enumerate(names):
                    if n in self._touched:
                        c[i] = getattr(self, n)
                while c and c[-1] == 0.0:
                    c.pop()
                changes[key] = c
        if changes:
            p = p.replace(**changes)
        return p, phys

    def _scales(self, from_config):
        if self.units == "dimensionless":
            return None
        if self.units != "physical":
            raise ParameterError("units", self.units, "must be 'dimensionless' or 'physical'")
        if from_config is not None:
            return from_config
        torque = (self.b * self.omega_n**2 * self.I_p / self.lambda_pd1) if (self.I_p > 0 and self.lambda_pd1 > 0) else None
        return scales_from(self.omega_n, self.b, self.k_d1 or None, torque)

    def _new_sim(self, p, scales):
        return GearPairCoSim(p, scales, rtol=self.rtol, atol=self.atol, inputs=self._in,
                             input_slots=(2, 3) if scales else (0, 1))

    def exit_initialization_mode(self):
        try:
            if not self.hbm_omega_min < self.hbm_omega_max:
                raise ParameterError("hbm_omega_min, hbm_omega_max", (self.hbm_omega_min, self.hbm_omega_max),
                                     "must satisfy hbm_omega_min < hbm_omega_max")
            p, phys_scales = self._build_params()
            scales = self._scales(phys_scales)
            sim = self._new_sim(p, scales)
            w_in, T_in = (self.mesh_frequency, self.pinion_torque) if scales else (self.omega, self.Tp)
            self.log(f"parameters: {json.dumps(p.to_dict())}", category="logInit")
            self.log(f"units: {self.units}" + (f", scales {scales.to_dict()}" if scales else ""), category="logInit")
            if self.init == "hbm":
                self.log(f"HBM initialiser: R = {self.hbm_harmonics}, branch over "
                         f"[{self.hbm_omega_min}, {self.hbm_omega_max}], rule {self.hbm_branch}", category="logHBM")
            msg = sim.start(self._start_time, w_in, T_in, self.init, self.x0, self.v0, self.phi0, self.hbm_branch,
                            int(self.hbm_harmonics), (self.hbm_omega_min, self.hbm_omega_max))
            st = sim.start_info
            if st is not None:
                for i, s in enumerate(st.solutions):
                    self.log(f"  solution {i}: rms {s.rms:.8g}, mean {s.mean:.8g}, "
                             f"{'stable' if s.stable else 'unstable'}, |mu| max {max(abs(m) for m in s.multipliers):.4g}",
                             category="logHBM")
                self.init_rms, self.init_mean, self.init_stable = st.point.rms, st.point.mean, bool(st.point.stable)
            self.log(msg, category="logHBM" if self.init == "hbm" else "logInit")
        except (ParameterError, NoSolution) as exc:
            raise FmiError(f"initialisation failed: {exc}") from None
        except Exception as exc:
            if is_interrupt(exc):
                raise KeyboardInterrupt from exc
            raise FmiError(f"initialisation failed (internal error): {exc!r}\n{traceback.format_exc()}") from None
        self._sim, self._p, self._scales_used = sim, p, scales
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
        return True

    def after_native_step(self, code, current_time, step_size):
        """Log the events a step saw for the first time (cosim.step_core's event bits)."""
        if code & cosim.EV_FIRST_IMPACT:
            self.log(f"first impact in the step ending at t = {current_time + step_size:.10g}", category="logEvents")
        if code & cosim.EV_COAST_CONTACT:
            self.log(f"coast-side contact (double-sided impact) at t = {current_time + step_size:.10g}",
                     category="logEvents")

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
        if s is None or self._mode != "running" or os.environ.get("HBM_CORE_FMU_NATIVE", "1") == "0":
            return None
        fns = cosim.native_functions()
        if fns is None:
            return None
        table, keep = s.native_context(self._vr_kind)
        return (*fns, int(table.ctypes.data), keep)

    # ---- FMU state: variables, effective parameters, and the integrator's whole state ----------------
    def _get_fmu_state(self):
        s = self._sim
        return {"format": _STATE_FORMAT, "hbm_core": __version__,
                "vars": {v.name: v.getter() for v in self.vars.values() if v.causality != Fmi2Causality.output},
                "mode": self._mode, "touched": sorted(self._touched), "start_time": self._start_time,
                "params": self._p.to_dict() if self._p is not None else None,
                "scales": self._scales_used.to_dict() if self._scales_used is not None else None,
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
            raise bad(f"unknown mode {_show(mode)}")
        by_name = {v.name: v for v in self.vars.values() if v.causality != Fmi2Causality.output}
        if set(values) != set(by_name):
            raise bad("its variables are not this FMU's")
        sim = p = scales = None
        try:
            if simst is not None:
                p = _params.from_dict(pd, base=_params.baseline())
                scales = Scales(**sd) if sd is not None else None
                rtol, atol = float(values["rtol"]), float(values["atol"])
                sim = GearPairCoSim(p, scales, rtol=rtol, atol=atol, inputs=np.zeros(len(_INPUTS)),
                                    input_slots=(2, 3) if scales else (0, 1))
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
        self._mode, self._touched, self._start_time = mode, touched, start_time


def warm_up():
    """Compile (or load from numba's cache) every kernel the FMU uses: a start from rest, steps with
    impacts, the outputs, the native entry points and an HBM start. Returns False when there is nothing
    to compile (no numba)."""
    from ._jit import HAVE_NUMBA
    from .initial import start_state
    if not HAVE_NUMBA:
        return False
    p = _params.baseline()
    sim = GearPairCoSim(p)
    sim.start(0.0, 0.6, p.Tp, "rest")
    t = 0.0
    for _ in range(20):
        sim.step(t, 1.0, 0.6, p.Tp)
        t += 1.0
    for k in range(8):
        sim.output(k)
    cosim.native_functions()
    start_state(p, 0.6)
    return True
