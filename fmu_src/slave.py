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

import numpy as np
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from hbm_core import __version__
from hbm_core.common import checks
from . import cosim
from hbm_core.model import params as _params
from .cosim import GearPairCoSim, validate_tolerances
from hbm_core.common.errors import ParameterError, show_value, is_interrupt
from hbm_core.frf.initial import NoSolution
from hbm_core.model.physical import PhysicalParams, Scales, dimensionless, pinion_scales

#: harmonics exposed as scalar FMU parameters per series (paper index 2 .. 2H+1)
SERIES_HARMONICS = 3

_SCALAR_UNITS = {"Tp": "1", "zeta": "1", "sigma": "1", "r_k": "1", "r_da": "1", "r_p": "1", "r_g": "1",
                 "x_switch": "1", "x_switch_g": "1"}
_INPUTS = ("omega", "Tp", "mesh_frequency", "pinion_torque", "pinion_speed")   # slots of GearPairSlave._in
_OUTPUT_KIND = {"x": cosim.X, "v": cosim.V, "phase": cosim.PHASE, "time_dimless": cosim.TIME, "dte": cosim.DTE,
                "mesh_force": cosim.FORCE_OUT, "dte_m": cosim.DTE_M, "mesh_force_N": cosim.FORCE_N,
                "x_m": cosim.X_M, "v_m_s": cosim.V_MS, "pinion_mesh_torque": cosim.TORQUE_P,
                "gear_mesh_torque": cosim.TORQUE_G,
                "contact": cosim.INT_CONTACT, "impacts": cosim.INT_IMPACTS,
                **{n: cosim.INPUT_BASE + i for i, n in enumerate(_INPUTS)}}
# steps the master can retry (fmi2Discard); the other step failures are errors of the call
_RETRYABLE = (cosim.BAD_STEP, cosim.BAD_INPUT, cosim.NEG_FREQ, cosim.FAILED)
_STATE_FORMAT = 3
#: closed ranges of the Integer parameters (checked at the set call, declared as min / max)
_INT_RANGES = {"z_p": (1, 10_000), "z_g": (1, 10_000), "hbm_index": (0, 999_999),
               "hbm_harmonics": (1, checks.MAX_HARMONICS)}


def _real_bounds(name):
    """(min, max) of a Real parameter: the closed bounds its set call enforces (None: unbounded, or an open
    bound such as > 0, which min / max cannot express), from the constants the checks use."""
    if name in _params.SCALARS:
        lo, lo_open = _params.RULE_BOUNDS[_params.SCALARS[name][0]]
        return (None if lo_open else lo), None
    if name == "rtol":
        return cosim.RTOL_MIN, cosim.RTOL_MAX
    if name == "atol":
        return cosim.ATOL_MIN, cosim.ATOL_MAX
    if name in ("hbm_omega_min", "hbm_omega_max"):
        return checks.OMEGA_MIN, None
    if name in ("b", "k_d1", "I_p", "lambda_pd1", "lambda_gd1", "I_g", "lambda_pc1", "lambda_gc1"):
        return checks.PHYS_MIN, checks.PHYS_MAX
    if name in ("k_c1", "c_d1", "c_c1"):
        return 0.0, checks.PHYS_MAX     # 0 or PHYS_MIN ... PHYS_MAX (the gap is checked at the set call)
    if name == "damping_ratio":
        return 0.0, None
    return None, None

#: FMI 2.0 enumeration types (TypeDefinitions/SimpleType): items in order, values 1, 2, ...
ENUMERATIONS = {
    "Units": (("dimensionless", "time, frequency and torque inputs dimensionless as in Eq. (31): inputs omega, Tp"),
              ("physical", "time in s, frequency inputs in rad/s (pinion_speed or mesh_frequency, see "
                           "frequency_input), torque input pinion_torque in N.m")),
    "InitMode": (("rest", "static balance under the starting torque at the start phase phi0, v = 0"),
                 ("state", "the state x0, v0 (dimensionless)"),
                 ("hbm", "an HBM period-one steady state at the starting frequency (see hbm_branch): no transient")),
    "HbmBranch": (("stable-max", "the stable solution with the largest RMS"),
                  ("stable-min", "the stable solution with the smallest RMS"),
                  ("max", "the solution with the largest RMS, stable or not"),
                  ("min", "the solution with the smallest RMS, stable or not"),
                  ("index", "solution number hbm_index in branch order (0 = the first met coming from low "
                            "frequency)")),
    "FrequencyInput": (("pinion_speed", "the input pinion_speed [rad/s]; mesh frequency = z_p pinion_speed"),
                       ("mesh_frequency", "the input mesh_frequency [rad/s] (tooth-pass frequency)")),
}

#: start values of the physical parameters: the quantities the paper's Section 4.1 / Table 2 quotes
PHYSICAL_DEFAULTS = dict(b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026, lambda_gd1=0.1119, z_p=10, z_g=43)
#: the scale quantities and tooth counts: SI parameters used in both unit modes
SHARED_SI = ("b", "k_d1", "I_p", "lambda_pd1", "lambda_gd1")
#: the SI parameters of units = physical only (the rest of hbm_core.model.physical.GearPair's fields), with
#: unit, description and the dimensionless parameter of Eq. (31) each replaces (issue 20, item 5)
SI_SCALARS = {
    "I_g": ("kg.m2", "gear inertia", "sigma = I_p lambda_gd1^2 / (I_g lambda_pd1^2), Eq. 31c"),
    "damping_ratio": ("1", "mesh damping ratio c_d1 / (2 sqrt(k_d1 m_ed1)); the coast side has the same "
                           "(give it or c_d1, not both)", "zeta = damping_ratio / (1 + sigma), Eq. 31b"),
    "c_d1": ("N.s/m", "mean drive-side mesh damping (give it or damping_ratio, not both)",
             "zeta, Eq. 31b"),
    "c_c1": ("N.s/m", "mean coast-side mesh damping (with c_d1; not set: c_d1)", "r_da = c_c1 / c_d1, Eq. 31g"),
    "k_c1": ("N/m", "mean coast-side mesh stiffness (not set: k_d1)", "r_k = k_c1 / k_d1, Eq. 31i"),
    "lambda_pc1": ("m", "mean pinion coast-side rotation radius (not set: lambda_pd1)",
                   "r_p = lambda_pc1 / lambda_pd1, Eq. 31n"),
    "lambda_gc1": ("m", "mean gear coast-side rotation radius (not set: lambda_gd1)",
                   "r_g = lambda_gc1 / lambda_gd1, Eq. 31o"),
}
#: SI series of units = physical: GearPair field -> (unit, description, dimensionless series it replaces)
SI_SERIES = {
    "k_d": ("N/m", "drive-side mesh stiffness variation", "k_d"),
    "k_c": ("N/m", "coast-side mesh stiffness variation", "k_c"),
    "lambda_pd": ("m", "pinion drive-side rotation-radius variation", "lambda_pd"),
    "lambda_pc": ("m", "pinion coast-side rotation-radius variation", "lambda_pc"),
    "lambda_gd": ("m", "gear drive-side rotation-radius variation", "lambda_gd"),
    "lambda_gc": ("m", "gear coast-side rotation-radius variation", "lambda_gc"),
    "te": ("m", "kinematic transmission error (zero mean)", "e"),
}


def si_series_names(key):
    """cos 1, sin 1, cos 2, ... of the mesh phase: the names of SI series ``key``'s coefficients
    (``key``_cos1, ``key``_sin1, ...), position for position with series_names of its dimensionless series."""
    return [f"{key}_{'cos' if i % 2 == 0 else 'sin'}{i // 2 + 1}" for i in range(2 * SERIES_HARMONICS)]


def _si_names():
    return list(SI_SCALARS) + [n for key in SI_SERIES for n in si_series_names(key)]


def _dimensionless_model_names():
    """The parameters of Eq. (31) that units = physical replaces by SI ones (not x_switch, x_switch_g:
    model choices in x~, used in both modes)."""
    return ([k for k in _params.SCALARS if k not in ("Tp", "x_switch", "x_switch_g")]
            + [n for key in _params.SERIES for n in series_names(key)])


def _si_equivalent(name):
    """What to set in the other unit mode instead of parameter ``name`` (for the error message)."""
    for k, (_, _, dimless) in SI_SCALARS.items():
        if name == k:
            return dimless
        if name == dimless.split(" ")[0]:
            return k if name != "zeta" else "damping_ratio or c_d1"
    for key, (_, _, dkey) in SI_SERIES.items():
        if name in si_series_names(key):
            mean = "b" if key == "te" else f"{key}1"   # TE in units of b (Eq. 30), the others of their mean
            return series_names(dkey)[si_series_names(key).index(name)] + f" (= {name} / {mean})"
        if name in series_names(dkey):
            return si_series_names(key)[series_names(dkey).index(name)]
    return None


def gear_pair_start_values(gp, torque=True):
    """The FMU's start values for a hbm_core.model.physical.GearPair in units = physical: its SI parameters
    (the fields it sets; coast sides and damping it leaves out follow the drive side, as in GearPair), every
    SI series coefficient (those it does not give: 0) and, with ``torque``, the input pinion_torque = T_p.
    ParameterError for a series longer than the FMU's SERIES_HARMONICS harmonics (use config_file then)."""
    d = gp.to_dict()
    out = {"units": "physical"}
    for k, v in d.items():
        if k in SI_SERIES:
            if any(v[2 * SERIES_HARMONICS:]):
                raise ParameterError(k, v, f"has more than the FMU's {SERIES_HARMONICS} harmonics: give the gear "
                                     "pair as a config_file [gear_pair] table instead")
            continue
        if k != "T_p":
            out[k] = v
    for key in SI_SERIES:
        out.update(_padded(si_series_names(key), getattr(gp, key)))
    if torque:
        out["pinion_torque"] = float(gp.T_p)
    return out


def si_starts():
    """Start values of the SI parameters: the dimensionless defaults (Table 1) for PHYSICAL_DEFAULTS, so
    that units = physical at its start values is the same model as units = dimensionless."""
    from hbm_core.model.physical import GearPair
    d = PHYSICAL_DEFAULTS
    gp = GearPair.from_dimensionless(_params.baseline(), **d)
    return _si_values(gp)


def _dimensionless_values(p):
    """{parameter of Eq. (31): value} of a Params (series padded to the FMU's coefficients)."""
    out = {k: float(getattr(p, k)) for k in _params.SCALARS if k != "Tp"}
    for key in _params.SERIES:
        out.update(_padded(series_names(key), getattr(p, key)))
    return out


def _padded(names, coeffs):
    """{name: coefficient} of a series over the FMU's coefficient names (those it does not give: 0)."""
    c = list(coeffs) + [0.0] * len(names)
    return {n: float(v) for n, v in zip(names, c)}


def _overlay(coeffs, names, touched, value):
    """A series' coefficients with those the importer set (``names`` in ``touched``, ``value(name)``) on
    top, trailing zeros dropped."""
    c = list(coeffs) + [0.0] * max(0, len(names) - len(coeffs))
    for i, n in enumerate(names):
        if n in touched:
            c[i] = value(n)
    while c and c[-1] == 0.0:
        c.pop()
    return c


def _si_values(gp):
    """{SI parameter: value in use} of a GearPair (coast sides and damping resolved, series padded)."""
    ph = gp.physical_params()
    out = {"I_g": gp.I_g, "damping_ratio": gp.damping_ratio_value, "c_d1": ph.c_d1, "c_c1": ph.c_c1,
           "k_c1": ph.k_c1, "lambda_pc1": ph.lambda_pc1, "lambda_gc1": ph.lambda_gc1}
    for key in SI_SERIES:
        out.update(_padded(si_series_names(key), getattr(gp, key)))
    return {k: float(v) for k, v in out.items()}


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


class _Bounded:
    """A variable with the closed ``min`` / ``max`` its setter enforces declared in the model description
    (pythonfmu 0.7 writes neither)."""

    def __init__(self, name, min=None, max=None, **kwargs):
        super().__init__(name, **kwargs)
        self.min, self.max = min, max

    def to_xml(self):
        el = super().to_xml()
        var = el[0]
        for key in ("min", "max"):
            value = getattr(self, key)
            if value is not None:
                var.set(key, repr(float(value)) if var.tag == "Real" else str(int(value)))
        return el


class BoundedInteger(_Bounded, Integer):
    pass


class BoundedReal(_Bounded, Real):
    pass


class Enumeration(Integer):
    """An FMI 2.0 Enumeration variable of the SimpleType ``declared_type`` (read and set as an Integer,
    fmi2GetInteger / fmi2SetInteger). pythonfmu 0.7 has no Enumeration; the build adds the type definitions."""

    def __init__(self, name, declared_type, **kwargs):
        super().__init__(name, **kwargs)
        self.declared_type = declared_type

    def to_xml(self):
        el = super().to_xml()
        var = el.find("Integer")
        var.tag = "Enumeration"
        var.set("declaredType", self.declared_type)
        return el


def series_names(key):
    return [f"{key}{i}" for i in range(2, 2 * SERIES_HARMONICS + 2)]


def _input_property(i):
    def set_(self, v):
        self._in[i] = v
        self._dirty = True   # in Initialization Mode the start is computed again when it is read
    return property(lambda self: float(self._in[i]), set_)


def physical_starts(sigma=None):
    """Start values of the physical inputs: the dimensionless defaults (omega = 0.5, Tp = 0.1) in SI units
    for PHYSICAL_DEFAULTS and sigma (Table 1's unless given)."""
    from hbm_core.model.physical import pinion_scales
    d = PHYSICAL_DEFAULTS
    sc = pinion_scales(_params.baseline().sigma if sigma is None else sigma, d["b"], d["k_d1"], d["I_p"],
                       d["lambda_pd1"], d["lambda_gd1"])
    return {"mesh_frequency": 0.5 * sc.omega_n, "pinion_speed": 0.5 * sc.omega_n / d["z_p"],
            "pinion_torque": 0.1 * sc.torque}


#: unit of every variable (post-processed into modelDescription.xml by build_fmu.py)
UNITS = {}


class GearPairSlave(Fmi2Slave):
    author = "hbm-core developers"
    description = ("Nonlinear hypoid/spiral bevel gear pair, Eq. (31a) of Yang & Lim (2011): backlash, "
                   "time-varying asymmetric mesh stiffness, damping and rotation radii; event-located "
                   "DOP853; optional start on an HBM steady state. Driveline ports (units = physical): pinion "
                   "speed and torque in, mesh force and the mesh torques on pinion and gear out (Eqs. 1a-b, "
                   "31l-m). DefaultExperiment in dimensionless time (units = dimensionless); see "
                   "documentation/index.html")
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
        self._dirty = True                 # knowns changed since the simulation was started
        super().__init__(**kwargs)
        base = _params.baseline()
        self._mode = "instantiated"       # instantiated -> initialization -> running -> terminated
        self._touched = set()             # parameters set by the importer
        self._sim = None
        self._start_time = 0.0
        self._p = None                    # the effective parameters and scales of the simulation
        self._scales_used = None
        self._enum_vars = {}              # name -> SimpleType name
        self._input_starts = {}
        # ---- parameters ----------------------------------------------------------------------
        self.units = "dimensionless"
        self._reg_enum("units", "Units", "units of time and of the inputs: 'dimensionless' (Eq. 31; the "
                       "DefaultExperiment's times) or 'physical' (time in s, pinion speed or mesh frequency in rad/s, "
                       "pinion torque in N.m). The outputs come in both: dimensionless x, v, dte, mesh_force and SI "
                       "x_m, v_m_s, dte_m, mesh_force_N, pinion_mesh_torque, gear_mesh_torque")
        self.config_file = ""
        self._reg_string("config_file", "optional TOML file. units = physical: one [gear_pair] table (the SI "
                         "description: z_p, z_g, I_p, I_g, ..., te; a term not given is zero), the SI parameters set "
                         "go on top. units = dimensionless: parameters of Eq. (31) (any series length), optionally "
                         "with a [physical] table (I_p, I_g, lambda_pd1, ..., b, T_p) for the scales, or a "
                         "[gear_pair] table alone. Empty: the parameters below")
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
        # physical quantities (the scales of Eqs. 18-31, the base radii and the tooth counts)
        for name, unit, desc in (
                ("b", "m", "half backlash b (Eq. 19): length scale, x_m = b x"),
                ("k_d1", "N/m", "mean drive-side mesh stiffness (Eq. 4): force scale k_d1 b"),
                ("I_p", "kg.m2", "pinion inertia: with lambda_pd1, k_d1 and sigma gives m_ed1 = I_p / (lambda_pd1^2 "
                                 "(1 + sigma)) and omega_n = sqrt(k_d1 / m_ed1) (Eqs. 18c, 20, 31c)"),
                ("lambda_pd1", "m", "mean pinion drive-side directional rotation radius (Eq. 10): torque scale "
                                    "b omega_n^2 I_p / lambda_pd1, base radius of pinion_mesh_torque"),
                ("lambda_gd1", "m", "mean gear drive-side directional rotation radius (Eq. 12): base radius of "
                                    "gear_mesh_torque")):
            setattr(self, name, float(PHYSICAL_DEFAULTS[name]))
            self._reg_param(name, f"{desc}; {checks.PHYS_MIN:g} ... {checks.PHYS_MAX:g}", unit)
        for name, desc in (("z_p", "pinion tooth count: mesh frequency = z_p pinion_speed"),
                           ("z_g", "gear tooth count: gear_ratio = z_g / z_p")):
            setattr(self, name, int(PHYSICAL_DEFAULTS[name]))
            self._reg_int(name, f"{desc}; {_INT_RANGES[name][0]} ... {_INT_RANGES[name][1]}")
        # the SI description of units = physical (hbm_core.model.physical.GearPair's fields); in units =
        # dimensionless they read back the values that the dimensionless set implies
        for name, value in si_starts().items():
            setattr(self, name, value)
        for name, (unit, desc, dimless) in SI_SCALARS.items():
            self._reg_param(name, f"{desc} (units = physical; replaces {dimless}; in units = dimensionless it "
                            "reads back the value the dimensionless parameters imply)", unit)
        for key, (unit, desc, dkey) in SI_SERIES.items():
            for i, name in enumerate(si_series_names(key)):
                h, kind = i // 2 + 1, ("cos" if i % 2 == 0 else "sin")
                self._reg_param(name, f"{desc}: coefficient of {kind}({h} phi) (units = physical; replaces "
                                f"{series_names(dkey)[i]})", unit)
        self.frequency_input = "pinion_speed"
        self._reg_enum("frequency_input", "FrequencyInput", "which input gives the mesh frequency when units = "
                       "'physical': 'pinion_speed' (mesh frequency = z_p pinion_speed) or 'mesh_frequency'")
        # initialisation
        self.init = "rest"
        self._reg_enum("init", "InitMode", "start: 'rest' (static deflection), 'state' (x0, v0) or 'hbm' (on an HBM "
                       "period-one steady state at the starting frequency, picked by hbm_branch)")
        self.hbm_branch = "stable-max"
        self._reg_enum("hbm_branch", "HbmBranch", "which HBM solution init = 'hbm' starts on: 'stable-max' (stable, "
                       "largest RMS), 'stable-min', 'max', 'min', or 'index' (solution hbm_index)")
        self.hbm_index = 0
        self._reg_int("hbm_index", "solution number for hbm_branch = 'index', in branch order (init_solutions tells "
                      "how many there are); {} ... {}".format(*_INT_RANGES["hbm_index"]))
        self.x0, self.v0, self.phi0 = 1.175, 0.0, 0.0
        self._reg_param("x0", "initial dynamic displacement x~ for init = 'state' (dimensionless: x / b)", "1")
        self._reg_param("v0", "initial velocity dx~/dt~ for init = 'state' (dimensionless)", "1")
        self._reg_param("phi0", "initial mesh phase", "rad")
        self.hbm_harmonics = 24
        self._reg_int("hbm_harmonics", "harmonics R of the HBM initialiser; {} ... {}".format(
            *_INT_RANGES["hbm_harmonics"]))
        self.hbm_omega_min, self.hbm_omega_max = 0.2, 2.5
        self._reg_param("hbm_omega_min", f"dimensionless start of the branch the initialiser follows; >= "
                        f"{checks.OMEGA_MIN:g}, < hbm_omega_max", "1")
        self._reg_param("hbm_omega_max", f"dimensionless end of the branch the initialiser follows; >= "
                        f"{checks.OMEGA_MIN:g}", "1")
        self.rtol, self.atol = 1e-8, 1e-10
        self._reg_param("rtol", f"relative tolerance of the integrator; {cosim.RTOL_MIN:g} ... {cosim.RTOL_MAX:g}",
                        "1")
        self._reg_param("atol", f"absolute tolerance of the integrator (dimensionless x); {cosim.ATOL_MIN:g} ... "
                        f"{cosim.ATOL_MAX:g}", "1")
        # ---- inputs ------------------------------------------------------------------------------
        starts = physical_starts()
        self.omega, self.Tp = 0.5, 0.1
        self._reg_input("omega", "mesh frequency omega~ = omega / omega_n (dimensionless; used when units = "
                        "'dimensionless')", "1")
        self._reg_input("Tp", "pinion torque T~p (dimensionless, Eq. 31d; used when units = 'dimensionless')", "1")
        self.mesh_frequency, self.pinion_torque = starts["mesh_frequency"], starts["pinion_torque"]
        self._reg_input("mesh_frequency", "mesh (tooth-pass) frequency (used when units = 'physical' and "
                        "frequency_input = 'mesh_frequency')", "rad/s")
        self._reg_input("pinion_torque", "pinion torque T_p (used when units = 'physical'); the gear's is "
                        "T_g = T_p lambda_gd1 / lambda_pd1 (static balance, Eq. 31e)", "N.m")
        self.pinion_speed = starts["pinion_speed"]
        self._reg_input("pinion_speed", "pinion shaft speed Omega_p (used when units = 'physical' and frequency_input "
                        "= 'pinion_speed'): mesh frequency = z_p Omega_p", "rad/s")
        self._input_starts = {n: float(getattr(self, n)) for n in _INPUTS}
        # ---- outputs: read from the simulation on demand (nothing is computed for unread outputs) ---
        self._reg_output("x", "dynamic displacement x~ = (delta - e)/b (Eq. 19)", "1")
        self._reg_output("v", "velocity dx~/dt~", "1")
        self._reg_output("dte", "dynamic transmission error delta~ = x~ + e~", "1")
        self._reg_output("mesh_force", "dynamic mesh force W / (k_d1 b) = k(x) f(x) + 2 zeta (1 + sigma) c(x) x~' "
                         "(restoring + damping)", "1")
        self._reg_output("phase", "mesh phase, mod 2 pi", "rad")
        self._reg_output("time_dimless", "dimensionless time t~ = omega_n t since the start", "1", exact=0.0)
        for name, desc, start in (
                ("contact", "contact state: 1 drive side (x >= 1), 0 separated, -1 coast side (x <= -1)", None),
                ("impacts", "number of impacts (entries into contact on either flank) since the start", 0)):
            self.register_variable(Integer(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                           initial=Fmi2Initial.exact if start is not None else Fmi2Initial.calculated,
                                           description=desc, getter=lambda n=name: self._output(n)))
        self._reg_output("x_m", "dynamic displacement x = b x~ (SI, both unit modes)", "m")
        self._reg_output("v_m_s", "velocity dx/dt = b omega_n x~' (SI, both unit modes)", "m/s")
        self._reg_output("dte_m", "dynamic transmission error delta = b (x~ + e~) (SI, both unit modes)", "m")
        self._reg_output("mesh_force_N", "dynamic mesh force W = k_d1 b mesh_force (SI, both unit modes)", "N")
        self._reg_output("pinion_mesh_torque", "dynamic mesh torque on the pinion, lambda_p(x) W = lambda_pd1 "
                         "lambda~_p(x~) W (Eqs. 1a, 31l): I_p theta_p'' = T_p - pinion_mesh_torque (it resists the "
                         "drive)", "N.m")
        self._reg_output("gear_mesh_torque", "dynamic mesh torque on the gear, lambda_g(x) W = lambda_gd1 "
                         "lambda~_g(x~) W (Eqs. 1b, 31m): I_g theta_g'' = gear_mesh_torque - T_g (it drives the "
                         "gear)", "N.m")
        # ---- calculated parameters (known after initialisation, or when read in Initialization Mode) ---
        self.omega_n = self.gear_ratio = self.init_rms = self.init_mean = 0.0
        self.init_stable = False
        self.init_solutions = 0
        for name, unit, desc in (
                ("omega_n", "rad/s", "natural frequency sqrt(k_d1 / m_ed1) (Eqs. 18c, 20-21): from k_d1, I_p, "
                                     "lambda_pd1 and sigma (units = physical: I_g, lambda_gd1), or config_file; "
                                     "dimensionless time t~ = omega_n t"),
                ("gear_ratio", "1", "z_g / z_p (pinion speed / gear speed)"),
                ("init_rms", "1", "RMS of x - mean of the HBM solution started on (init = 'hbm'; else 0)"),
                ("init_mean", "1", "mean of x of the HBM solution started on (init = 'hbm'; else 0)")):
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                        description=desc, getter=lambda n=name: self._calculated(n)))
            UNITS[name] = unit
        self.register_variable(Boolean("init_stable", causality=Fmi2Causality.calculatedParameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                       description="whether the HBM solution started on is stable (init = 'hbm')",
                                       getter=lambda: self._calculated("init_stable")))
        self.register_variable(Integer("init_solutions", causality=Fmi2Causality.calculatedParameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                       description="number of period-one HBM solutions at the starting frequency "
                                                   "(init = 'hbm'; else 0)",
                                       getter=lambda: self._calculated("init_solutions")))
        # ---- the Integer twins of the Enumerations, for masters that cannot set Enumerations (libcosim
        # drops them): variables of their own (own value reference, start 0 = follow the Enumeration), so no
        # two variables are aliases and a master that writes every start value cannot undo a choice
        self._enum_starts = {n: getattr(self, n) for n in self._enum_vars}
        self._twins = {}                  # twin name -> Enumeration name
        for name, type_name in self._enum_vars.items():
            twin = f"{name}_int"
            self._twins[twin] = name
            setattr(self, twin, 0)
            self._reg_int(twin, f"0: as the Enumeration {name}; 1 ... {len(ENUMERATIONS[type_name])}: the item ("
                          + ", ".join(f"{i} {it}" for i, (it, _) in enumerate(ENUMERATIONS[type_name], start=1))
                          + f") (for masters that cannot set Enumerations). Non-zero, it wins over {name} at its "
                          f"start value; with {name} set to another item, fmi2ExitInitializationMode fails",
                          lo=0, hi=len(ENUMERATIONS[type_name]))
        self._param_starts = {k: getattr(self, k) for k in self._readback_names()}
        # value reference -> kind of the native getters/setters (cosim.output_core), -1 = Python only
        self._vr_kind = np.full(len(self.vars), -1, dtype=np.int64)
        for vr, var in self.vars.items():
            self._vr_kind[vr] = _OUTPUT_KIND.get(var.name, -1)

    # ---- inputs: stored in self._in (the native setters write there) -----------------------------
    omega, Tp, mesh_frequency, pinion_torque, pinion_speed = (_input_property(i) for i in range(len(_INPUTS)))

    # ---- registration helpers -----------------------------------------------------------------
    def _setter(self, name, conv):
        def set_(value):
            try:
                v = conv(value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise FmiError(f"parameter {name}: bad value {show_value(value)} ({exc})") from None
            v = self._check(name, v)
            setattr(self, name, v)
            self._touched.add(name)
            self._dirty = True
        return set_

    def _check(self, name, v):
        """The value's own range (checked when it is set; combinations at fmi2ExitInitializationMode).
        Returns the value to store (an Enumeration's item name for its integer value)."""
        try:
            if name in self._twins:
                items = [it for it, _ in ENUMERATIONS[self._enum_vars[self._twins[name]]]]
                if not 0 <= v <= len(items):
                    raise ParameterError(name, v, f"must be 0 (as {self._twins[name]}), " + ", ".join(
                        f"{i + 1} ({n})" for i, n in enumerate(items)))
                return v
            if name in self._enum_vars:
                items = [it for it, _ in ENUMERATIONS[self._enum_vars[name]]]
                if not 1 <= v <= len(items):
                    raise ParameterError(name, v, "must be " + ", ".join(f"{i + 1} ({n})" for i, n in
                                                                         enumerate(items)))
                return items[v - 1]
            if name in _params.SCALARS:
                _params.baseline().replace(**{name: v})
            elif name in ("rtol", "atol"):
                validate_tolerances(v if name == "rtol" else 1e-8, v if name == "atol" else 1e-10)
            elif name in ("hbm_omega_min", "hbm_omega_max"):
                checks.frequency(name, v)
            elif name in _INT_RANGES:
                checks.integer(name, v, *_INT_RANGES[name])
            elif name in ("b", "k_d1", "I_p", "lambda_pd1", "lambda_gd1", "I_g", "lambda_pc1", "lambda_gc1"):
                checks.physical(name, v)  # PHYS_MIN ... PHYS_MAX: the scales stay normal floats
            elif name in ("k_c1", "c_d1", "c_c1"):
                checks.physical(name, v, zero_ok=True)
            elif name == "damping_ratio":
                checks.real(name, v, 0.0)
            elif isinstance(v, float):
                checks.real(name, v)
            if isinstance(v, str) and any("\udc80" <= c <= "\udcff" for c in v):
                raise ParameterError(name, v, "must be UTF-8 text")
        except ParameterError as exc:
            raise FmiError(f"parameter {exc}") from None
        return v

    def _reg_param(self, name, desc, unit):
        UNITS[name] = unit
        lo, hi = _real_bounds(name)
        self.register_variable(BoundedReal(name, min=lo, max=hi, causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed, description=desc,
                                           setter=self._setter(name, float)))

    def _reg_int(self, name, desc, lo=None, hi=None):
        """An Integer parameter; its range: lo ... hi, else _INT_RANGES's."""
        if lo is None and hi is None:
            lo, hi = _INT_RANGES.get(name, (None, None))
        self.register_variable(BoundedInteger(name, min=lo, max=hi, causality=Fmi2Causality.parameter,
                                              variability=Fmi2Variability.fixed, description=desc,
                                              setter=self._setter(name, int)))

    def _reg_enum(self, name, type_name, desc):
        self._enum_vars[name] = type_name
        items = [it for it, _ in ENUMERATIONS[type_name]]
        self.register_variable(Enumeration(name, type_name, causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed, description=desc,
                                           getter=lambda: items.index(getattr(self, name)) + 1,
                                           setter=self._setter(name, int)))

    def _reg_string(self, name, desc):
        self.register_variable(String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                      description=desc, setter=self._setter(name, str)))

    def _reg_input(self, name, desc, unit):
        UNITS[name] = unit
        self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    description=desc))

    def _reg_output(self, name, desc, unit, exact=None):
        """An output computed from the state; ``exact``: its start value, which holds after initialisation
        (else initial = calculated: the master reads it after, or during, initialisation)."""
        UNITS[name] = unit
        self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact if exact is not None else Fmi2Initial.calculated,
                                    description=desc, getter=lambda n=name: self._output(n)))

    def _ensure_started(self):
        """In Initialization Mode the initial unknowns are computed from the current parameters and inputs
        (FMI 2.0: a master reads them there to initialise what is connected to them); again after any of
        them changed."""
        if self._mode == "initialization" and (self._sim is None or self._dirty):
            self._start()

    def _output(self, name):
        self._ensure_started()
        s = self._sim
        if s is None or not s.started:
            # only before any start (the exact outputs' start values) or after a failed one
            return {"time_dimless": 0.0, "impacts": 0, "contact": 0}.get(name, math.nan)
        if name == "contact":
            return s.contact
        if name == "impacts":
            return s.impacts
        return s.output(_OUTPUT_KIND[name])

    def _calculated(self, name):
        self._ensure_started()
        return getattr(self, name)

    # ---- what the build writes into the model description -------------------------------------
    def model_interface(self):
        """Units, enumeration types and the dependencies of ModelStructure (names), for the build."""
        by_cause = {}
        for v in self.vars.values():
            by_cause.setdefault(v.causality, []).append(v.name)
        params, inputs = by_cause[Fmi2Causality.parameter], by_cause[Fmi2Causality.input]
        model = [n for n in params if n in _params.SCALARS or any(n in series_names(k) for k in _params.SERIES)]
        # the start state: the model, where its parameters come from, the start mode and its settings, the
        # frequency and torque in either unit system (omega_n from k_d1, I_p, lambda_pd1, sigma; torque
        # scale also b), the inputs. Not: rtol, atol (the start is computed to its own tolerance), z_g,
        # lambda_gd1.
        # lambda_gd1: both through sigma (units = physical: I_g, lambda_gd1) and the gear torque
        start = model + ["config_file", "units", "init", "x0", "v0", "phi0", "hbm_branch", "hbm_index",
                         "hbm_harmonics", "hbm_omega_min", "hbm_omega_max", "frequency_input", "z_p", "b", "k_d1",
                         "I_p", "lambda_pd1", "lambda_gd1"] + _si_names() + inputs
        hbm = [n for n in start if n not in ("x0", "v0", "phi0")]
        deps = {n: start for n in ("x", "v", "dte", "mesh_force", "contact", "x_m", "v_m_s", "dte_m",
                                   "mesh_force_N", "pinion_mesh_torque")}
        deps.update({"gear_mesh_torque": start, "phase": ["phi0"],
                     "omega_n": ["config_file", "units", "sigma", "k_d1", "I_p", "lambda_pd1", "lambda_gd1", "I_g"],
                     "gear_ratio": ["config_file", "units", "z_p", "z_g"],
                     "init_rms": hbm, "init_mean": hbm, "init_stable": hbm, "init_solutions": hbm})
        # what depends on an Enumeration depends on its Integer twin too
        deps = {k: v + [t for t, n in self._twins.items() if n in v] for k, v in deps.items()}
        order = {v.name: i for i, v in enumerate(self.vars.values())}
        deps = {k: sorted(set(v), key=order.__getitem__) for k, v in deps.items()}
        return {"units": dict(UNITS), "enumerations": ENUMERATIONS, "initial_dependencies": deps,
                "integer_twins": {n: f"{n}_int" for n in self._enum_vars},
                # within a step no output depends on an input: every output is a function of the state
                # (x, x', phase) and the parameters; the inputs act through the integration only
                "output_dependencies": {n: [] for n in by_cause[Fmi2Causality.output]}}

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

    def _read_config(self):
        path = self.config_file
        if not os.path.isabs(path) and not os.path.exists(path) and self.resources:
            cand = os.path.join(self.resources, path)
            path = cand if os.path.exists(cand) else path
        data = _params.read_toml(path, "config_file")  # regular, small, UTF-8 files only (names why not)
        if not isinstance(data, dict):
            raise ParameterError("config_file", path, "must hold a TOML table")
        return path, data

    #: parameters that read back the value in use (issue 20): those of Eq. (31), the scales, the tooth counts
    def _readback_names(self):
        names = [k for k in _params.SCALARS if k != "Tp"] + [n for key in _params.SERIES for n in series_names(key)]
        return names + list(SHARED_SI) + ["z_p", "z_g"] + _si_names()

    def _read_back(self, p, units, from_table=None, z=None, gp=None):
        """Every parameter reads back the value in use (issue 20), also when it came from config_file: the
        dimensionless set (p), the scale parameters (from a [physical] table's scales, or the gear pair
        ``gp``), the tooth counts (``z``) and the SI description (``gp``, else the one p implies with the
        scale parameters). Parameters the importer set keep their value where they have an effect; one set
        without effect is refused first (_refuse_unused), before anything changes. Without a table the scale
        parameters are the ones in use already (no round trip: they read back bit for bit)."""
        import warnings
        from hbm_core.model.physical import GearPair, PhysicalWarning
        vals = dict(self._param_starts)              # a previous config_file's values do not stay
        vals.update(_dimensionless_values(p))
        if gp is not None:
            vals.update({k: float(getattr(gp, k)) for k in SHARED_SI})
        elif from_table is not None:
            sc = from_table
            table = {"b": sc.length, "k_d1": sc.force / sc.length, "lambda_pd1": sc.lambda_pd1,
                     "lambda_gd1": sc.lambda_gd1, "I_p": sc.torque * sc.lambda_pd1 / (sc.length * sc.omega_n**2)}
            vals.update({k: float(v) for k, v in table.items() if math.isfinite(v)})
        vals.update({k: int(v) for k, v in (z or {}).items()})
        keep = self._touched - set(self._unused_names(units))
        if gp is None:   # the SI description p implies (damping variation c_d, c_c has no SI field)
            eff = {k: getattr(self, k) if k in keep else vals[k] for k in (*SHARED_SI, "z_p", "z_g")}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", (PhysicalWarning, RuntimeWarning))
                    gp = GearPair.from_dimensionless(p.replace(c_d=[], c_c=[]), z_p=int(eff["z_p"]),
                                                     z_g=int(eff["z_g"]), **{k: float(eff[k]) for k in SHARED_SI})
                    vals.update(_si_values(gp))
            except (ParameterError, ArithmeticError):   # not an SI gear pair (an extreme value): not a number
                vals.update(dict.fromkeys(_si_names(), math.nan))
        else:
            vals.update(_si_values(gp))
        self._refuse_unused(units, vals)
        for k, v in vals.items():
            if k not in keep:
                setattr(self, k, v)

    def _unused_names(self, units=None):
        """The parameters that have no effect in ``units`` (default: the effective choice)."""
        units = self._choices()["units"] if units is None else units
        return _dimensionless_model_names() if units == "physical" else _si_names()

    def _refuse_unused(self, units, in_use):
        """A parameter set to a value other than its start value and than the value in use (``in_use``: name
        -> the value the mode's parameters give it) that has no effect in this unit mode is an error naming it
        and what to set instead (a master that writes every start value, or writes back what it read, is not
        refused)."""
        same = lambda a, b: b is not None and math.isclose(a, b, rel_tol=1e-12)
        bad = [n for n in self._unused_names(units) if n in self._touched
               and getattr(self, n) != self._param_starts[n] and not same(getattr(self, n), in_use.get(n))]
        if not bad:
            return
        hints = "; ".join(f"{n}: {_si_equivalent(n)}" for n in bad[:3] if _si_equivalent(n))
        if units == "physical":
            why = ("has no effect in units = physical, where the model comes from the SI parameters (I_g, "
                   "damping_ratio or c_d1, k_c1, lambda_pc1, lambda_gc1, k_d_cos1 ..., te_cos1 ...) or a config_file "
                   "[gear_pair] table: set those instead (" + (hints or "damping variation has no SI parameter")
                   + "), or units = dimensionless")
        else:
            why = ("has no effect in units = dimensionless (SI parameters of units = physical): set units = "
                   "physical, or the dimensionless counterpart (" + hints + ")")
        if len(bad) == 1:
            raise ParameterError(bad[0], getattr(self, bad[0]), why)
        shown = ", ".join(f"{n} = {show_value(getattr(self, n))}" for n in bad[:4])
        more = f" and {len(bad) - 4} more" if len(bad) > 4 else ""
        raise ParameterError(f"{len(bad)} parameters", f"set ({shown}{more})", why.replace("has no effect",
                                                                                       "have no effect"))

    def _build_params(self, units="dimensionless"):
        """(Params, Scales from a table or the gear pair, or None). units = dimensionless: baseline <-
        config_file <- the dimensionless parameters set by the importer; units = physical: the SI description
        (the SI parameters, or a config_file [gear_pair] table) <- the SI parameters set by the importer."""
        self._z_from_config = self._gp_from_config = None
        if units == "physical":
            gp = self._physical_gear_pair()
            conv = gp.dimensionless()
            p = conv.params.replace(x_switch=float(self.x_switch), x_switch_g=float(self.x_switch_g))
            self._read_back(p, units, z={"z_p": gp.z_p, "z_g": gp.z_g}, gp=gp)
            return p, conv.scales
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
            gp_tab = data.pop("gear_pair", None)
            if gp_tab is not None:   # the SI description (issue 20): the whole parameter set and its scales
                p, phys = self._gear_pair_config(gp_tab, data, phys)
            p = _params.from_dict(data, base=p)
        changes = {}
        for k in _params.SCALARS:
            if k in self._touched:
                changes[k] = getattr(self, k)
        for key in _params.SERIES:
            names = series_names(key)
            if any(n in self._touched for n in names):
                changes[key] = _overlay(getattr(p, key), names, self._touched, lambda n: getattr(self, n))
        if changes:
            p = p.replace(**changes)
        self._read_back(p, units, phys if self._gp_from_config is None else None, self._z_from_config,
                        self._gp_from_config)
        return p, phys

    def _physical_gear_pair(self):
        """The GearPair of units = physical: a config_file [gear_pair] table, else the SI parameters' start
        values, with the SI parameters the importer set on top (coast sides not set: the drive side's).
        Its PhysicalWarnings are logged with status Warning, its conversion in logInit."""
        import warnings
        from hbm_core.model.physical import GearPair, PhysicalWarning, gear_pair_from_dict
        touched, starts = self._touched, self._param_starts
        value = lambda k: getattr(self, k) if k in touched else starts[k]
        if self.config_file:
            path, data = self._read_config()
            tab = data.pop("gear_pair", None)
            if tab is None or data:
                raise ParameterError("config_file", path, "with units = physical must hold one [gear_pair] table "
                                     "(the SI description: z_p, z_g, I_p, I_g, ..., te) and nothing else"
                                     + (f"; {', '.join(sorted(data))} are for units = dimensionless" if data else ""))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PhysicalWarning)   # logged once, for the gear pair in use
                fields = gear_pair_from_dict(tab, "config_file [gear_pair]").to_dict()
            T_file, T_in = fields.pop("T_p"), float(self._in[3])
            if T_file != T_in:   # the torque is an input: the master gives it
                self.log(f"config_file [gear_pair] T_p = {T_file!r} N.m is not used: the pinion torque is the input "
                         f"pinion_torque, now {T_in!r} N.m (set it to {T_file!r})", status=Fmi2Status.warning,
                         category="logStatusWarning")
            self.log(f"units = physical: the gear pair of config_file {path} [gear_pair]"
                     + (f", with {', '.join(sorted(touched & set(_si_names() + list(SHARED_SI))))} set"
                        if touched & set(_si_names() + list(SHARED_SI)) else ""), category="logInit")
        else:
            fields = {k: value(k) for k in (*SHARED_SI, "I_g", "z_p", "z_g")}
            fields["damping_ratio"] = starts["damping_ratio"]
            for key in SI_SERIES:
                fields[key] = [starts[n] for n in si_series_names(key)]
            # the importer described a gear pair of its own but left excitation terms at their start values
            # (Table 1's excitation for the Table 2 pair): said, not silently inherited (issue 20)
            kept = [n for key in SI_SERIES for n in si_series_names(key) if n not in touched and starts[n] != 0.0]
            if kept and touched & set(_si_names() + list(SHARED_SI) + ["z_p", "z_g"]):
                self.log(f"units = physical: {len(kept)} excitation terms keep their start values, Table 1's "
                         f"excitation for the Table 2 gear pair ({', '.join(f'{n} = {starts[n]:.4g}' for n in kept)}): "
                         "set each (0 for none), or give a config_file [gear_pair] table, where a term not given "
                         "is zero", status=Fmi2Status.warning, category="logStatusWarning")
        for k in (*SHARED_SI, "I_g", "z_p", "z_g", "k_c1", "lambda_pc1", "lambda_gc1"):
            if k in touched:
                fields[k] = getattr(self, k)
        for key in SI_SERIES:
            if key in fields or any(n in touched for n in si_series_names(key)):
                fields[key] = _overlay(fields.get(key, ()), si_series_names(key), touched, lambda n: getattr(self, n))
        set_c = sorted({"c_d1", "c_c1"} & touched)
        if "damping_ratio" in touched and set_c:
            raise ParameterError("damping_ratio, " + ", ".join(set_c), (self.damping_ratio, *(getattr(self, n) for n in
                                 set_c)), "give one: the mesh damping ratio, or c_d1 [N s/m] (and c_c1)")
        if "damping_ratio" in touched:
            fields.pop("c_d1", None), fields.pop("c_c1", None)
            fields["damping_ratio"] = self.damping_ratio
        elif set_c:
            c_d1 = getattr(self, "c_d1") if "c_d1" in touched else fields.get("c_d1")
            if c_d1 is None:   # the damping ratio in use, as c_d1
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", PhysicalWarning)
                    c_d1 = GearPair(**fields, T_p=0.0).c_d1_value
            fields.pop("damping_ratio", None)
            fields["c_d1"] = c_d1
            if "c_c1" in touched:
                fields["c_c1"] = self.c_c1
        T_p = float(self._in[3])
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", PhysicalWarning)
            gp = GearPair(**fields, T_p=T_p if math.isfinite(T_p) else 0.0)
        for w in seen:
            self.log(f"gear pair: {w.message}", status=Fmi2Status.warning, category="logStatusWarning")
        self.log("gear pair (SI): " + "; ".join(gp.dimensionless().summary()), category="logInit")
        return gp

    def _gear_pair_config(self, tab, rest, phys):
        """(Params, Scales) of a config_file's [gear_pair] table (hbm_core.model.physical.GearPair: I_g, the damping
        ratio or c_d1, TE in m, ...; nothing from Table 1). It is the whole parameter set: dimensionless keys or a
        [physical] table beside it are an error; each PhysicalWarning is logged with status Warning."""
        import warnings
        from hbm_core.model.physical import PhysicalWarning, gear_pair_from_dict
        if phys is not None or rest:
            raise ParameterError("config_file [gear_pair]", sorted(rest) or "[physical]",
                                 "is the whole parameter set (SI): put no dimensionless keys or [physical] table "
                                 "beside it")
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", PhysicalWarning)
            conv = gear_pair_from_dict(tab, "config_file [gear_pair]").dimensionless()
        for w in seen:
            self.log(f"config_file [gear_pair]: {w.message}", status=Fmi2Status.warning, category="logStatusWarning")
        self.log("config_file [gear_pair]: " + "; ".join(conv.summary()), category="logInit")
        self._z_from_config = {"z_p": conv.gear_pair.z_p, "z_g": conv.gear_pair.z_g}
        self._gp_from_config = conv.gear_pair
        return conv.params, conv.scales

    def _scales(self, p, from_config):
        """The physical scales (always known: the outputs come in SI units in both unit modes): the
        [physical] table's, else from b, k_d1, I_p, lambda_pd1, lambda_gd1 and sigma (Eqs. 18c, 20, 31c)."""
        if from_config is not None:
            return from_config
        return pinion_scales(p.sigma, self.b, self.k_d1, self.I_p, self.lambda_pd1, self.lambda_gd1)

    def _choices(self, values=None):
        """{Enumeration name: the item in effect}: its Integer twin's item if the twin is non-zero, else the
        Enumeration's own value (``values``: those of a saved state instead of the instance's). A twin that
        contradicts an Enumeration set away from its start value is a ParameterError naming both (a master
        that writes every start value writes the other one at its start: 0 for the twin, the start item for
        the Enumeration, and that never conflicts)."""
        g = (lambda n: values[n]) if values is not None else (lambda n: getattr(self, n))
        out = {}
        for twin, name in self._twins.items():
            items = [it for it, _ in ENUMERATIONS[self._enum_vars[name]]]
            k, own = int(g(twin)), g(name)
            if k == 0:
                out[name] = own
                continue
            if own != self._enum_starts[name] and items[k - 1] != own:
                raise ParameterError(f"{name}, {twin}", (f"{own} ({items.index(own) + 1})", f"{k} ({items[k - 1]})"),
                                     f"contradict each other: set one of them; {twin} = 0 follows {name}")
            out[name] = items[k - 1]
        return out

    def _choices_text(self, c):
        """The effective choices and where each comes from (for the log)."""
        return ", ".join(f"{n} = {c[n]}" + (f" (by {t} = {int(getattr(self, t))})" if int(getattr(self, t)) else "")
                         for t, n in self._twins.items())

    def _frequency_input(self, units=None, frequency_input=None, z_p=None):
        """(slot, name, mesh frequency per unit of the input) of the frequency input in use."""
        if units is None or frequency_input is None:
            c = self._choices()
            units = c["units"] if units is None else units
            frequency_input = c["frequency_input"] if frequency_input is None else frequency_input
        if units == "dimensionless":
            return 0, "omega", 1.0
        if frequency_input == "pinion_speed":
            return 4, "pinion_speed", float(self.z_p if z_p is None else z_p)
        return 2, "mesh_frequency", 1.0

    def _new_sim(self, p, scales, inputs=None, values=None):
        """The simulation for the parameters (``values``: those of a saved state instead of the instance's)."""
        g = (lambda n: values[n]) if values is not None else (lambda n: getattr(self, n))
        c = self._choices(values)
        slot, name, ratio = self._frequency_input(c["units"], c["frequency_input"], g("z_p"))
        physical = c["units"] == "physical"
        return GearPairCoSim(p, scales, rtol=float(g("rtol")), atol=float(g("atol")),
                             inputs=self._in if inputs is None else inputs, input_slots=(slot, 3 if physical else 1),
                             physical_io=physical, speed_ratio=ratio, frequency_name=name)

    def _unused_inputs(self, c):
        """Inputs set to something other than their start value that configuration ``c`` (the effective
        choices) does not read."""
        slot, _, _ = self._frequency_input(c["units"], c["frequency_input"])
        used = {slot, 3 if c["units"] == "physical" else 1}
        return [n for i, n in enumerate(_INPUTS) if i not in used and float(self._in[i]) != self._input_starts[n]]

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
            c = self._choices()
            units, init, branch = c["units"], c["init"], c["hbm_branch"]
            p, phys_scales = self._build_params(units)
            scales = self._scales(p, phys_scales)
            sim = self._new_sim(p, scales)
            slot, fname, ratio = self._frequency_input(units, c["frequency_input"])
            w_in, T_in = float(self._in[slot]), float(self._in[3 if units == "physical" else 1])
            self.log(f"choices: {self._choices_text(c)}", category="logInit")
            self.log(f"parameters: {json.dumps(p.to_dict())}", category="logInit")
            self.log(f"units: {units} (frequency input {fname}"
                     + (f", mesh frequency = {ratio:g} {fname}" if ratio != 1 else "")
                     + f"), scales {scales.to_dict()}" + ((" from the gear pair" if units == "physical" else " from config_file") if phys_scales else ""),
                     category="logInit")
            for n in self._unused_inputs(c):
                self.log(f"input {n} = {float(getattr(self, n))!r} is set but not used (units = {units}"
                         + (f", frequency_input = {c['frequency_input']}" if units == "physical" else "")
                         + f"): the mesh frequency comes from {fname}", status=Fmi2Status.warning,
                         category="logStatusWarning")
            rule = int(self.hbm_index) if branch == "index" else branch
            if init == "hbm":
                self.log(f"HBM initialiser: R = {self.hbm_harmonics}, branch over "
                         f"[{self.hbm_omega_min}, {self.hbm_omega_max}], rule {branch}"
                         + (f" {rule}" if branch == "index" else ""), category="logHBM")
                if branch != "index" and "hbm_index" in self._touched:
                    self.log(f"hbm_index = {self.hbm_index} is not used: hbm_branch = {branch} (set "
                             f"hbm_branch = index to start on solution {self.hbm_index})", status=Fmi2Status.warning,
                             category="logStatusWarning")
            msg = sim.start(self._start_time, w_in, T_in, init, self.x0, self.v0, self.phi0, rule,
                            int(self.hbm_harmonics), (self.hbm_omega_min, self.hbm_omega_max))
            st = sim.start_info
            rms = mean = 0.0
            stable, nsol = False, 0
            if st is not None:
                for i, q in enumerate(st.solutions):
                    self.log(f"  solution {i}: rms {q.rms:.8g}, mean {q.mean:.8g}, "
                             f"{'stable' if q.stable else 'unstable'}, |mu| max {max(abs(m) for m in q.multipliers):.4g}",
                             category="logHBM")
                rms, mean, stable, nsol = st.point.rms, st.point.mean, bool(st.point.stable), len(st.solutions)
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
                "vars": {v.name: getattr(self, v.local_name) for v in self.vars.values()
                         if v.causality != Fmi2Causality.output},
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
            raise bad(f"unknown mode {show_value(mode)}")
        by_name = {v.name: v for v in self.vars.values() if v.causality != Fmi2Causality.output}
        if set(values) != set(by_name):
            raise bad("its variables are not this FMU's")
        sim = p = scales = None
        try:
            if simst is not None:
                p = _params.from_dict(pd, base=_params.baseline())
                scales = Scales(**sd) if sd is not None else None
                sim = self._new_sim(p, scales, inputs=np.zeros(len(_INPUTS)), values=values)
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
        self._dirty = sim is None


def warm_up():
    """Compile (or load from numba's cache) every kernel the FMU uses: a start from rest, steps with
    impacts, the outputs, the native entry points and an HBM start. Returns False when there is nothing
    to compile (no numba)."""
    from hbm_core.common.jit import HAVE_NUMBA
    from hbm_core.frf.initial import start_state
    if not HAVE_NUMBA:
        return False
    p = _params.baseline()
    sim = GearPairCoSim(p)
    sim.start(0.0, 0.6, p.Tp, "rest")
    t = 0.0
    for _ in range(20):
        sim.step(t, 1.0, 0.6, p.Tp)
        t += 1.0
    for k in range(12):
        sim.output(k)
    cosim.native_functions()
    start_state(p, 0.6)
    return True
