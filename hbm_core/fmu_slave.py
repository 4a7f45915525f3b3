"""The FMU's slave: FMI variables, lifecycle, logging and failure semantics over cosim.GearPairCoSim.

``fmu_src/hypoid_gear_pair.py`` (the script pythonfmu builds) only subclasses
:class:`GearPairSlave`: pythonfmu 0.7 compiles and executes that script's source
for every instance and never frees the result (measured: ~61 KB per instance for
the 441-line slave), so the script is kept to a few lines and the implementation
lives here, imported once per process. Needs the ``fmu`` extra (pythonfmu).

Failure semantics. pythonfmu 0.7 turns any Python exception into fmi2Fatal
and has no way to return fmi2Error from Python, so nothing here raises: a
user-caused problem is logged with status Error (category logStatusError)
and reported by the next fmi2DoStep returning fmi2Discard. An instance whose
initialisation failed keeps discarding every step (with the reason) until it
is reset or freed.
"""

import json
import math
import os
import sys
import traceback

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from . import __version__
from . import params as _params
from .cosim import GearPairCoSim
from .errors import ParameterError
from .initial import NoSolution
from .physical import PhysicalParams, dimensionless, scales_from

#: harmonics exposed as scalar FMU parameters per series (paper index 2 .. 2H+1)
SERIES_HARMONICS = 3

_SCALAR_UNITS = {"Tp": "1", "zeta": "1", "sigma": "1", "r_k": "1", "r_da": "1", "r_p": "1", "r_g": "1",
                 "x_switch": "1", "x_switch_g": "1"}


def series_names(key):
    return [f"{key}{i}" for i in range(2, 2 * SERIES_HARMONICS + 2)]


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
        "logStatusError": "Messages with status Error (user-caused problems; the step is discarded)",
        "logStatusFatal": "Messages with status Fatal (internal errors)",
        "logInit": "Initialisation: parameters, units, start state",
        "logHBM": "HBM initialiser: solutions found and the one picked",
        "logEvents": "Contact events: first impact, double-sided impacts, integrator trouble",
        "logAll": "All messages",
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu inserts the resources folder into sys.path for every instance: keep one entry
        res = kwargs.get("resources")
        while res and sys.path.count(res) > 1:
            sys.path.remove(res)
        base = _params.baseline()
        self._mode = "instantiated"       # instantiated -> initialization -> running (or failed)
        self._failed = ""                 # reason: every step is discarded
        self._pending = ""                # one-shot error: the next step is discarded
        self._touched = set()             # parameters set by the importer
        self._sim = None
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

    # ---- registration helpers -----------------------------------------------------------------
    def _setter(self, name, conv):
        def set_(value):
            if self._mode not in ("instantiated", "initialization"):
                self._error(f"parameter {name} cannot be changed after initialisation (variability fixed); "
                            f"the value {value!r} is ignored", pending=True)
                return
            try:
                setattr(self, name, conv(value))
                self._touched.add(name)
            except Exception as exc:  # e.g. int('abc')
                self._error(f"parameter {name}: bad value {value!r} ({exc})", pending=True)
        return set_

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
        if name == "time_dimless":
            return s.integ.t
        return getattr(s, name)

    # ---- logging ------------------------------------------------------------------------------
    def _error(self, msg, pending=False, fatal_state=False):
        self.log(msg, Fmi2Status.error, "logStatusError")
        if fatal_state:
            self._failed = msg
        elif pending:
            self._pending = msg

    # ---- get/set guarded against unknown value references (pythonfmu would raise -> Fatal) ---
    def _guard(self, kind, vrs):
        bad = [vr for vr in vrs if vr not in self.vars]
        if bad:
            self._error(f"{kind}: unknown value reference(s) {bad}", pending=True)
        return bad

    def _get(self, kind, vrs, var_type, conv, default, getter):
        try:
            if self._guard(kind, vrs):
                return [conv(self.vars[v].getter()) if v in self.vars and isinstance(self.vars[v], var_type)
                        else default for v in vrs]
            return getter(vrs)
        except Exception as exc:
            self._error(f"{kind} failed: {exc}", pending=True)
            return [default] * len(vrs)

    def get_real(self, vrs):
        return self._get("fmi2GetReal", vrs, Real, float, 0.0, super().get_real)

    def get_integer(self, vrs):
        return self._get("fmi2GetInteger", vrs, Integer, int, 0, super().get_integer)

    def get_boolean(self, vrs):
        return self._get("fmi2GetBoolean", vrs, Boolean, bool, False, super().get_boolean)

    def get_string(self, vrs):
        return self._get("fmi2GetString", vrs, String, str, "", super().get_string)

    def _set(self, kind, vrs, values, setter):
        try:
            good = [(vr, val) for vr, val in zip(vrs, values) if vr in self.vars]
            if len(good) != len(vrs):
                self._guard(kind, vrs)
            for vr, val in good:
                var = self.vars[vr]
                if var.causality in (Fmi2Causality.output, Fmi2Causality.calculatedParameter) or var.setter is None:
                    self._error(f"{kind}: {var.name} is an output and cannot be set", pending=True)
                    continue
                setter([vr], [val])
        except Exception as exc:
            self._error(f"{kind} failed: {exc}", pending=True)

    def set_real(self, vrs, values):
        self._set("fmi2SetReal", vrs, values, super().set_real)

    def set_integer(self, vrs, values):
        self._set("fmi2SetInteger", vrs, values, super().set_integer)

    def set_boolean(self, vrs, values):
        self._set("fmi2SetBoolean", vrs, values, super().set_boolean)

    def set_string(self, vrs, values):
        self._set("fmi2SetString", vrs, values, super().set_string)

    # ---- lifecycle ----------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time) if start_time is not None else 0.0

    def enter_initialization_mode(self):
        self._mode = "initialization"

    def _build_params(self):
        """Baseline <- config_file <- parameters set by the importer."""
        p = _params.baseline()
        phys = None
        if self.config_file:
            path = self.config_file
            if not os.path.isabs(path) and not os.path.exists(path) and self.resources:
                cand = os.path.join(self.resources, path)
                path = cand if os.path.exists(cand) else path
            data = _params.read_toml(path, "config_file")
            phys_tab = data.pop("physical", None)
            if phys_tab is not None:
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

    def exit_initialization_mode(self):
        try:
            p, phys_scales = self._build_params()
            scales = self._scales(phys_scales)
            self._sim = GearPairCoSim(p, scales, rtol=self.rtol, atol=self.atol)
            w_in, T_in = (self.mesh_frequency, self.pinion_torque) if scales else (self.omega, self.Tp)
            t0 = getattr(self, "_start_time", 0.0)
            self.log(f"parameters: {json.dumps(p.to_dict())}", category="logInit")
            self.log(f"units: {self.units}" + (f", scales {scales.to_dict()}" if scales else ""), category="logInit")
            if self.init == "hbm":
                self.log(f"HBM initialiser: R = {self.hbm_harmonics}, branch over "
                         f"[{self.hbm_omega_min}, {self.hbm_omega_max}], rule {self.hbm_branch}", category="logHBM")
            msg = self._sim.start(t0, w_in, T_in, self.init, self.x0, self.v0, self.phi0, self.hbm_branch,
                                  int(self.hbm_harmonics), (self.hbm_omega_min, self.hbm_omega_max))
            st = self._sim.start_info
            if st is not None:
                for i, s in enumerate(st.solutions):
                    self.log(f"  solution {i}: rms {s.rms:.8g}, mean {s.mean:.8g}, "
                             f"{'stable' if s.stable else 'unstable'}, |mu| max {max(abs(m) for m in s.multipliers):.4g}",
                             category="logHBM")
                self.init_rms, self.init_mean, self.init_stable = st.point.rms, st.point.mean, bool(st.point.stable)
            self.log(msg, category="logHBM" if self.init == "hbm" else "logInit")
            self._mode = "running"
            self._first_impact_logged = False
            self._double_logged = False
        except (ParameterError, NoSolution) as exc:
            self._mode = "failed"
            self._error(f"initialisation failed: {exc}", fatal_state=True)
        except Exception as exc:  # internal error: still never Fatal, never a hang
            self._mode = "failed"
            self._error(f"initialisation failed (internal error): {exc!r}\n{traceback.format_exc()}", fatal_state=True)

    def do_step(self, current_time, step_size):
        try:
            if self._failed:
                self._error(f"step discarded: {self._failed}")
                return False
            if self._pending:
                msg, self._pending = self._pending, ""
                self._error(f"step discarded after an earlier error: {msg}")
                return False
            if self._mode != "running":
                self._error("fmi2DoStep called before initialisation (call fmi2ExitInitializationMode first)")
                return False
            s = self._sim
            w_in, T_in = (self.mesh_frequency, self.pinion_torque) if s.scales else (self.omega, self.Tp)
            ok, msg, n_imp = s.step(current_time, step_size, w_in, T_in)
            if not ok:
                self._error(f"step discarded: {msg}")
                return False
            if n_imp and not self._first_impact_logged:
                self._first_impact_logged = True
                self.log(f"first impact in the step ending at t = {current_time + step_size:.10g}", category="logEvents")
            if s.contact == -1 and not self._double_logged:
                self._double_logged = True
                self.log(f"coast-side contact (double-sided impact) at t = {current_time + step_size:.10g}",
                         category="logEvents")
            return True
        except Exception as exc:
            self._error(f"step discarded (internal error): {exc!r}\n{traceback.format_exc()}")
            return False

    def terminate(self):
        self._mode = "terminated"

    # ---- FMU state: the registered variables and the integrator's whole state ------------------
    def _get_fmu_state(self):
        try:
            st = {"vars": {v.name: v.getter() for v in self.vars.values()
                           if v.causality != Fmi2Causality.output},
                  "mode": self._mode, "failed": self._failed, "pending": self._pending,
                  "touched": sorted(self._touched),
                  "first_impact": getattr(self, "_first_impact_logged", False),
                  "double": getattr(self, "_double_logged", False),
                  "sim": self._sim.get_state() if self._sim is not None else None,
                  "start_time": getattr(self, "_start_time", 0.0)}
            return st
        except Exception as exc:
            self._error(f"fmi2GetFMUstate failed: {exc!r}", pending=True)
            return {}

    def _set_fmu_state(self, state):
        try:
            if not state:
                self._error("fmi2SetFMUstate: empty state", pending=True)
                return
            by_name = {v.name: v for v in self.vars.values()}
            for name, value in state["vars"].items():
                if name in by_name:
                    setattr(self, by_name[name].local_name, value)
            self._mode, self._failed, self._pending = state["mode"], state["failed"], state["pending"]
            self._touched = set(state["touched"])
            self._first_impact_logged, self._double_logged = state["first_impact"], state["double"]
            self._start_time = state["start_time"]
            if state["sim"] is not None:
                if self._sim is None:
                    p, sc = self._build_params()
                    self._sim = GearPairCoSim(p, self._scales(sc), rtol=self.rtol, atol=self.atol)
                self._sim.set_state(state["sim"])
        except Exception as exc:
            self._error(f"fmi2SetFMUstate failed: {exc!r}", pending=True)
