"""The FMU's variables as data (name, type, causality, variability, unit, min, max, start, description),
in value-reference order, and the pythonfmu variable each becomes.

The slave (fmu_src/slave.py) registers them in a loop; the parameters of Eq. (31) come from
``hbm_core.model.params``, the SI parameters from ``hbm_core.model.gear_fields.GEAR_PAIR_FIELDS``
(unit, range, description), so nothing here restates a unit or a range of either.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real, String

from hbm_core.common import checks
from hbm_core.common.errors import ParameterError
from hbm_core.model import params as _params
from hbm_core.model.gear_fields import GEAR_PAIR_FIELDS
from . import cosim

#: harmonics exposed as scalar FMU parameters per series (paper index 2 .. 2H+1)
SERIES_HARMONICS = 3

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
    "HbmFallback": (("error", "the start fails (fmi2Error at fmi2ExitInitializationMode), naming the solutions "
                              "there and their multipliers"),
                    ("rest", "start at rest (as init = 'rest') at the starting frequency"),
                    ("nearest", "start on the stable period-one orbit of the branch nearest in frequency (a "
                                "transient follows: it is not periodic at the starting frequency)")),
    "Coupling": (("speed", "the pinion speed (or mesh frequency) and the mean pinion torque in, the mesh torques out; "
                          "the rigid-body motion is the master's (the inertias are the neighbours')"),
                 ("flanges", "both flanges: pinion_torque and gear_torque in, the shafts' angles and speeds out "
                             "(pinion_angle, pinion_speed_out, gear_angle, gear_speed_out): the FMU holds I_p and I_g "
                             "and integrates the rigid-body motion with the mesh (units = physical)")),
    "FrequencyInput": (("pinion_speed", "the input pinion_speed [rad/s]; mesh frequency = z_p pinion_speed"),
                       ("mesh_frequency", "the input mesh_frequency [rad/s] (tooth-pass frequency)")),
}

#: the SI parameters used in both unit modes (the scale quantities and the tooth counts), then those of
#: units = physical only, in value-reference order (their units and ranges: GEAR_PAIR_FIELDS)
SHARED_SI = ("b", "k_d1", "I_p", "lambda_pd1", "lambda_gd1", "z_p", "z_g")
PHYSICAL_SI = ("I_g", "damping_ratio", "c_d1", "c_c1", "k_c1", "lambda_pc1", "lambda_gc1")
SI_SERIES = ("k_d", "k_c", "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc", "te")
#: the inputs, in the order of the slave's input slots (cosim.INPUT_BASE + i)
INPUTS = ("omega", "Tp", "mesh_frequency", "pinion_torque", "pinion_speed", "gear_torque")
#: the driveline ports of each coupling mode (units = physical): {mode: {variable: its role in that mode}}, in
#: the order the FMU's documentation lists them. The causality and unit of each are the variable's own (below);
#: the mesh outputs MESH_PORTS are ports of both modes. The documentation's port table (fmudoc.py) and the
#: CLI's simulate columns come from here.
COUPLING_PORTS = {
    "speed": {
        "pinion_speed": "the pinion shaft speed, prescribed (frequency_input = pinion_speed, the default): the "
                        "rigid-body motion is the master's; mesh frequency = z_p pinion_speed",
        "mesh_frequency": "the mesh frequency instead, with frequency_input = mesh_frequency",
        "pinion_torque": "the mean load of Eq. (31); the gear's is T_g = T_p lambda_gd1 / lambda_pd1 (Eq. 31e)",
        "pinion_mesh_torque": "the mesh's torque on the pinion, against the drive (Eq. 1a)",
        "gear_mesh_torque": "the mesh's torque on the gear, which it drives (Eq. 1b)",
    },
    "flanges": {
        "pinion_speed_start": "the pinion's speed at the start (the rigid body turns at it; init = hbm: on the "
                              "orbit at that speed)",
        "pinion_torque": "the drive torque on the pinion flange (propshaft, engine side)",
        "gear_torque": "the load torque on the gear flange (axle side): I_g theta_g'' = lambda_g W - T_g (Eq. 1b)",
        "pinion_angle": "the pinion flange's angle since the start",
        "pinion_speed_out": "the pinion flange's speed",
        "gear_angle": "the gear flange's angle since the start",
        "gear_speed_out": "the gear flange's speed",
        "pinion_mesh_torque": "the mesh's torque on the pinion, inside the FMU (Eq. 1a)",
        "gear_mesh_torque": "the mesh's torque on the gear, inside the FMU (Eq. 1b)",
    },
}
#: the mesh's outputs, ports of both coupling modes
MESH_PORTS = {
    "mesh_force_N": "the dynamic mesh force W (restoring + damping)",
    "x_m": "the dynamic displacement b x~",
    "v_m_s": "its velocity",
    "dte_m": "the dynamic transmission error",
}
#: the outputs of the two flanges, in the order of their native slots (cosim.FLANGE_KINDS): the ports of
#: coupling = flanges that are not ports of speed mode, not inputs and not its start parameter (0 in speed mode)
FLANGE_OUTPUTS = tuple(n for n in COUPLING_PORTS["flanges"]
                       if n not in COUPLING_PORTS["speed"] and n not in INPUTS and n != "pinion_speed_start")


def series_names(key):
    """The FMU's names of a dimensionless series' coefficients: key2, key3, ... (the paper's indices)."""
    return [f"{key}{i}" for i in range(2, 2 * SERIES_HARMONICS + 2)]


def si_series_names(key):
    """cos 1, sin 1, cos 2, ... of the mesh phase: the names of SI series ``key``'s coefficients
    (``key``_cos1, ``key``_sin1, ...), position for position with series_names of its dimensionless series."""
    return GEAR_PAIR_FIELDS[key].harmonic_names(SERIES_HARMONICS)


def si_names():
    """The SI parameters of units = physical only."""
    return list(PHYSICAL_SI) + [n for key in SI_SERIES for n in si_series_names(key)]


def dimensionless_model_names():
    """The parameters of Eq. (31) that units = physical replaces by SI ones (not x_switch, x_switch_g:
    model choices in x~, used in both modes)."""
    return ([k for k in _params.SCALARS if k not in ("Tp", "x_switch", "x_switch_g")]
            + [n for key in _params.SERIES for n in series_names(key)])


@dataclass(frozen=True)
class Variable:
    """One FMU variable. ``type``: Real, Integer, Boolean, String or Enumeration (``declared_type``: its
    SimpleType); ``min`` / ``max``: the closed range the set call enforces (None: none); ``check``: the
    value's own check at the set call (a ParameterError names it and its range), None: the type's."""

    name: str
    type: str
    causality: str
    variability: str
    description: str
    unit: str | None = None
    start: object = None
    min: float | None = None
    max: float | None = None
    initial: str | None = None
    declared_type: str | None = None
    check: Callable | None = field(default=None, compare=False)


def _param(name, description, start, unit="1", type="Real", lo=None, hi=None, check=None, **kw):
    return Variable(name, type, "parameter", "fixed", description, unit, start, lo, hi, check=check, **kw)


def _enum(name, type_name, description, start):
    return Variable(name, "Enumeration", "parameter", "fixed", description, None, start, declared_type=type_name)


def _scalar_check(name, v):
    _params.baseline().replace(**{name: v})   # the rule of Params (SCALARS)
    return v


def _tolerance_check(name, v):
    cosim.validate_tolerances(v if name == "rtol" else 1e-8, v if name == "atol" else 1e-10)
    return v


def _nonnegative(name, v):
    return checks.real(name, v, 0.0)


def _field_check(name, v):
    return GEAR_PAIR_FIELDS[name].check(v)


def _scalar_rule_bounds(k):
    lo, lo_open = _params.RULE_BOUNDS[_params.SCALARS[k][0]]
    return None if lo_open else lo


def _dimensionless(base):
    """The parameters of Eq. (31) (the torque is an input), checked as Params checks them."""
    out = []
    for k, (rule, desc) in _params.SCALARS.items():
        if k != "Tp":
            out.append(_param(k, f"{desc}; {rule}", float(getattr(base, k)), lo=_scalar_rule_bounds(k),
                              check=_scalar_check))
    for key, desc in _params.SERIES.items():
        coeffs = list(getattr(base, key)) + [0.0] * (2 * SERIES_HARMONICS)
        for i, name in enumerate(series_names(key)):
            kind = "cos" if i % 2 == 0 else "sin"
            out.append(_param(name, f"{desc}: coefficient of {kind}({i // 2 + 1} phi) (paper index {i + 2})",
                              float(coeffs[i])))
    return out


def _si(starts):
    """The SI parameters: unit, range and description from GEAR_PAIR_FIELDS; start values ``starts``."""
    out = []
    for k in SHARED_SI:
        f = GEAR_PAIR_FIELDS[k]
        lo, hi = f.bounds()
        role = f": {f.dimensionless}" if f.dimensionless else ""
        out.append(_param(k, f"{f.description}{role}; {f.range_text()}", starts[k], f.fmi_unit,
                          "Integer" if f.kind == "int" else "Real", lo, hi, check=_field_check))
    for k in PHYSICAL_SI:
        f = GEAR_PAIR_FIELDS[k]
        lo, hi = f.bounds()
        out.append(_param(k, f"{f.description} (units = physical; replaces {f.dimensionless}; in units = "
                          "dimensionless it reads back the value the dimensionless parameters imply)", starts[k],
                          f.fmi_unit, lo=lo, hi=hi, check=_field_check))
    for key in SI_SERIES:
        f = GEAR_PAIR_FIELDS[key]
        for i, name in enumerate(si_series_names(key)):
            kind = "cos" if i % 2 == 0 else "sin"
            out.append(_param(name, f"{f.description.split(' (')[0]}: coefficient of {kind}({i // 2 + 1} phi) "
                              f"(units = physical; replaces {series_names(f.dimensionless)[i]})", starts[name],
                              f.fmi_unit))
    return out


def _settings(input_starts):
    """Choices of the start and of the integrator."""
    int_range = lambda lo, hi: dict(type="Integer", lo=lo, hi=hi)
    return [
        _enum("frequency_input", "FrequencyInput", "which input gives the mesh frequency when units = 'physical': "
              "'pinion_speed' (mesh frequency = z_p pinion_speed) or 'mesh_frequency'", "pinion_speed"),
        _enum("init", "InitMode", "start: 'rest' (static deflection), 'state' (x0, v0) or 'hbm' (on an HBM "
              "period-one steady state at the starting frequency, picked by hbm_branch)", "rest"),
        _enum("hbm_branch", "HbmBranch", "which HBM solution init = 'hbm' starts on: 'stable-max' (stable, largest "
              "RMS), 'stable-min', 'max', 'min', or 'index' (solution hbm_index)", "stable-max"),
        _enum("hbm_fallback", "HbmFallback", "what init = 'hbm' does where hbm_branch = 'stable-max' or "
              "'stable-min' finds no stable period-one orbit at the starting frequency (an unstable band): "
              "'error', 'rest' or 'nearest' (the stable orbit of the branch nearest in frequency); one notice "
              "(category logHBM, status OK) says which was taken", "error"),
        _enum("coupling", "Coupling", "driveline causality (structural): 'speed' (pinion speed and mean torque in, "
              "mesh torques out) or 'flanges' (pinion and gear torques in, both shafts' angles and speeds out; "
              "units = physical)", "speed"),
        _param("hbm_index", "solution number for hbm_branch = 'index', in branch order (init_solutions tells how "
               "many there are); 0 ... 999999", 0, None, **int_range(0, 999_999)),
        _param("pinion_speed_start", "coupling = 'flanges': the pinion's speed at the start [rad/s] (the rigid body "
               "turns at it; init = 'hbm' starts on the orbit at this speed, mesh frequency z_p pinion_speed_start); "
               ">= 0", input_starts["pinion_speed"], "rad/s", lo=0.0, check=_nonnegative),
        _param("x0", "initial dynamic displacement x~ for init = 'state' (dimensionless: x / b)", 1.175),
        _param("v0", "initial velocity dx~/dt~ for init = 'state' (dimensionless)", 0.0),
        _param("phi0", "initial mesh phase", 0.0, "rad"),
        _param("hbm_harmonics", f"harmonics R of the HBM initialiser; 1 ... {checks.MAX_HARMONICS}", 24, None,
               **int_range(1, checks.MAX_HARMONICS)),
        _param("hbm_omega_min", f"dimensionless start of the branch the initialiser follows; >= "
               f"{checks.OMEGA_MIN:g}, < hbm_omega_max", 0.2, lo=checks.OMEGA_MIN, check=checks.frequency),
        _param("hbm_omega_max", f"dimensionless end of the branch the initialiser follows; >= {checks.OMEGA_MIN:g}",
               2.5, lo=checks.OMEGA_MIN, check=checks.frequency),
        _param("rtol", f"relative tolerance of the integrator; {cosim.RTOL_MIN:g} ... {cosim.RTOL_MAX:g}", 1e-8,
               lo=cosim.RTOL_MIN, hi=cosim.RTOL_MAX,
               check=_tolerance_check),
        _param("atol", f"absolute tolerance of the integrator (dimensionless x); {cosim.ATOL_MIN:g} ... "
               f"{cosim.ATOL_MAX:g}", 1e-10, lo=cosim.ATOL_MIN, hi=cosim.ATOL_MAX,
               check=_tolerance_check),
    ]


def _io(input_starts):
    def inp(name, desc, *, unit):
        return Variable(name, "Real", "input", "continuous", desc, unit, input_starts[name])

    def out(name, desc, unit, exact=False, type="Real"):
        return Variable(name, type, "output", "discrete" if type == "Integer" else "continuous", desc,
                        unit if type == "Real" else None, initial="exact" if exact else "calculated")

    def calc(name, desc, unit="1", type="Real"):
        return Variable(name, type, "calculatedParameter", "fixed", desc, unit if type == "Real" else None,
                        initial="calculated")
    return [
        inp("omega", "mesh frequency omega~ = omega / omega_n (dimensionless; used when units = "
            "'dimensionless')", unit="1"),
        inp("Tp", "pinion torque T~p (dimensionless, Eq. 31d; used when units = 'dimensionless')", unit="1"),
        inp("mesh_frequency", "mesh (tooth-pass) frequency (used when units = 'physical' and frequency_input = "
            "'mesh_frequency')", unit="rad/s"),
        inp("pinion_torque", "pinion torque T_p (used when units = 'physical'); the gear's is T_g = T_p lambda_gd1 / "
            "lambda_pd1 (static balance, Eq. 31e)", unit="N.m"),
        inp("pinion_speed", "pinion shaft speed Omega_p (used when units = 'physical' and frequency_input = "
            "'pinion_speed'): mesh frequency = z_p Omega_p", unit="rad/s"),
        inp("gear_torque", "coupling = 'flanges': the load torque T_g on the gear shaft (from the axle; it resists "
            "the gear's rotation as T_g in Eq. 1b); balanced with pinion_torque at T_g = T_p lambda_gd1 / lambda_pd1",
            unit="N.m"),
        out("x", "dynamic displacement x~ = (delta - e)/b (Eq. 19)", "1"),
        out("v", "velocity dx~/dt~", "1"),
        out("dte", "dynamic transmission error delta~ = x~ + e~", "1"),
        out("mesh_force", "dynamic mesh force W / (k_d1 b) = k(x) f(x) + 2 zeta (1 + sigma) c(x) x~' (restoring + "
            "damping)", "1"),
        out("phase", "mesh phase, mod 2 pi", "rad"),
        out("time_dimless", "dimensionless time t~ = omega_n t since the start", "1", exact=True),
        out("contact", "contact state: 1 drive side (x >= 1), 0 separated, -1 coast side (x <= -1)", None,
            type="Integer"),
        out("impacts", "number of impacts (entries into contact on either flank) since the start", None,
            exact=True, type="Integer"),
        out("x_m", "dynamic displacement x = b x~ (SI, both unit modes)", "m"),
        out("v_m_s", "velocity dx/dt = b omega_n x~' (SI, both unit modes)", "m/s"),
        out("dte_m", "dynamic transmission error delta = b (x~ + e~) (SI, both unit modes)", "m"),
        out("mesh_force_N", "dynamic mesh force W = k_d1 b mesh_force (SI, both unit modes)", "N"),
        out("pinion_mesh_torque", "dynamic mesh torque on the pinion, lambda_p(x) W = lambda_pd1 lambda~_p(x~) W "
            "(Eqs. 1a, 31l): I_p theta_p'' = T_p - pinion_mesh_torque (it resists the drive)", "N.m"),
        out("gear_mesh_torque", "dynamic mesh torque on the gear, lambda_g(x) W = lambda_gd1 lambda~_g(x~) W "
            "(Eqs. 1b, 31m): I_g theta_g'' = gear_mesh_torque - T_g (it drives the gear)", "N.m"),
        out("pinion_angle", "coupling = 'flanges': pinion shaft angle since the start, rigid body + its share of the "
            "mesh deflection (docs/driveline.md; 0 in coupling = 'speed')", "rad"),
        out("pinion_speed_out", "coupling = 'flanges': pinion shaft speed (0 in coupling = 'speed', where the speed "
            "is the input pinion_speed)", "rad/s"),
        out("gear_angle", "coupling = 'flanges': gear shaft angle since the start (0 in coupling = 'speed')", "rad"),
        out("gear_speed_out", "coupling = 'flanges': gear shaft speed, the pinion's / (lambda_gd1 / lambda_pd1) plus its "
            "share of the mesh vibration (0 in coupling = 'speed')", "rad/s"),
        calc("omega_n", "natural frequency sqrt(k_d1 / m_ed1) (Eqs. 18c, 20-21): from k_d1, I_p, lambda_pd1 and "
             "sigma (units = physical: I_g, lambda_gd1), or config_file; dimensionless time t~ = omega_n t", "rad/s"),
        calc("gear_ratio", "z_g / z_p (pinion speed / gear speed)"),
        calc("init_rms", "RMS of x - mean of the HBM solution started on (init = 'hbm', also the nearest stable "
             "orbit of hbm_fallback = 'nearest'; else 0)"),
        calc("init_mean", "mean of x of the HBM solution started on (init = 'hbm'; else 0)"),
        calc("init_stable", "whether the HBM solution started on is stable (init = 'hbm')", type="Boolean"),
        calc("init_solutions", "number of period-one HBM solutions at the starting frequency (init = 'hbm', also "
             "when a fallback was taken; else 0)",
             type="Integer"),
    ]


def _twins(enums):
    """The Integer twins of the Enumerations, for masters that cannot set Enumerations (libcosim drops them):
    variables of their own (own value reference, start 0 = follow the Enumeration), so no two variables are
    aliases and a master that writes every start value cannot undo a choice."""
    out = []
    for v in enums:
        items = ENUMERATIONS[v.declared_type]
        out.append(_param(f"{v.name}_int", f"0: as the Enumeration {v.name}; 1 ... {len(items)}: the item ("
                          + ", ".join(f"{i} {it}" for i, (it, _) in enumerate(items, start=1))
                          + f") (for masters that cannot set Enumerations). Non-zero, it wins over {v.name} at its "
                          f"start value; with {v.name} set to another item, fmi2ExitInitializationMode fails",
                          0, None, type="Integer", lo=0, hi=len(items)))
    return out


def variables(si_starts, input_starts):
    """Every variable of the FMU in value-reference order (``si_starts``, ``input_starts``: start values)."""
    head = [
        _enum("units", "Units", "units of time and of the inputs: 'dimensionless' (Eq. 31; the DefaultExperiment's "
              "times) or 'physical' (time in s, pinion speed or mesh frequency in rad/s, pinion torque in N.m). The "
              "outputs come in both: dimensionless x, v, dte, mesh_force and SI x_m, v_m_s, dte_m, mesh_force_N, "
              "pinion_mesh_torque, gear_mesh_torque", "dimensionless"),
        _param("config_file", "optional TOML file. units = physical: one [gear_pair] table (the SI description: z_p, "
               "z_g, I_p, I_g, ..., te; a term not given is zero) and optionally a [mesh_data] table (mesh tables, CSV "
               "relative to the file; a table per torque: the mesh follows pinion_torque), the SI parameters set go "
               "on top. units = "
               "dimensionless: parameters of Eq. (31) (any series length), or a [gear_pair] table alone. A "
               "[physical] table is refused: the SI description is the [gear_pair] table. Empty: the parameters "
               "below", "", None, type="String"),
    ]
    body = head + _dimensionless(_params.baseline()) + _si(si_starts) + _settings(input_starts) + _io(input_starts)
    enums = [v for v in body if v.type == "Enumeration"]
    return body + _twins(enums)


def enum_items(variables, name):
    """The items of Enumeration ``name``, in order (value 1, 2, ...)."""
    return [it for it, _ in ENUMERATIONS[next(v.declared_type for v in variables if v.name == name)]]


def twins(variables):
    """{Integer twin: its Enumeration} of the declarations."""
    return {f"{v.name}_int": v.name for v in variables if v.type == "Enumeration"}


def choices(variables, get):
    """{Enumeration name: the item in effect}, reading values through ``get(name)``: its Integer twin's item
    if the twin is non-zero, else the Enumeration's own value. A twin that contradicts an Enumeration set
    away from its start value is a ParameterError naming both (a master that writes every start value
    writes the other one at its start: 0 for the twin, the start item for the Enumeration, and that never
    conflicts)."""
    starts = {v.name: v.start for v in variables if v.type == "Enumeration"}
    out = {}
    for twin, name in twins(variables).items():
        items = enum_items(variables, name)
        k, own = int(get(twin)), get(name)
        if k == 0:
            out[name] = own
            continue
        if own != starts[name] and items[k - 1] != own:
            raise ParameterError(f"{name}, {twin}", (f"{own} ({items.index(own) + 1})", f"{k} ({items[k - 1]})"),
                                 f"contradict each other: set one of them; {twin} = 0 follows {name}")
        out[name] = items[k - 1]
    return out


def start_values(variables, assignments):
    """{name: start value} of ``assignments`` (``NAME=VALUE`` texts, as ``build-fmu --start`` takes them): a
    parameter or an input of ``variables``, its value checked as the FMU's set call checks it (an Enumeration by
    item name or number: ``coupling=flanges``, ``coupling=2``). Combinations are checked by starting the FMU
    (fmu_src.build). ParameterError naming the variable and its range."""
    by_name = {v.name: v for v in variables}
    tw = twins(variables)
    out = {}
    for text in assignments:
        name, sep, raw = (s.strip() for s in str(text).partition("="))
        decl = by_name.get(name)
        if not sep or decl is None or decl.causality not in ("parameter", "input"):
            raise ParameterError("--start", text, "must be NAME=VALUE, NAME a parameter or an input of the FMU (its "
                                 "documentation/index.html lists them)")
        if name == "config_file":   # a path of the build machine would not travel with the FMU
            raise ParameterError("--start", text, "config_file is a path on the machine that runs the FMU: give "
                                 "the gear pair's SI parameters with --start, or set config_file in the master")
        if name in tw:
            raise ParameterError("--start", text, f"set the Enumeration {tw[name]} itself ({tw[name]}=ITEM)")
        items = enum_items(variables, name) if decl.type == "Enumeration" else None
        try:
            v = (items.index(raw) + 1 if raw in items else int(raw)) if items else \
                int(raw) if decl.type == "Integer" else float(raw) if decl.type == "Real" else raw
        except ValueError:
            raise ParameterError(name, raw, "must be " + (" or ".join(items) if items else f"a number ({decl.type})")) \
                from None
        out[name] = check_value(decl, v, variables) if decl.causality == "parameter" else checks.real(name, v)
    return out


def with_starts(variables, starts):
    """``variables`` with the start values ``starts`` ({name: value}, :func:`start_values`) in place of theirs."""
    return [replace(v, start=starts[v.name]) if v.name in starts else v for v in variables]


def model_interface(variables, units, twins):
    """Units, enumeration types and the dependencies of ModelStructure (names) of the FMU whose variables are
    ``variables`` ((name, causality) in value-reference order), for the build; ``twins``: Integer twin ->
    Enumeration."""
    by_cause = {}
    for name, causality in variables:
        by_cause.setdefault(causality, []).append(name)
    params, inputs = by_cause[Fmi2Causality.parameter], by_cause[Fmi2Causality.input]
    model = [n for n in params if n in _params.SCALARS or any(n in series_names(k) for k in _params.SERIES)]
    # the start state: the model, where its parameters come from, the start mode and its settings, the
    # frequency and torque in either unit system (omega_n from k_d1, I_p, lambda_pd1, sigma; torque
    # scale also b), the inputs. Not: rtol, atol (the start is computed to its own tolerance), z_g.
    # lambda_gd1: both through sigma (units = physical: I_g, lambda_gd1) and the gear torque
    start = model + ["config_file", "coupling", "pinion_speed_start", "units", "init", "x0", "v0", "phi0", "hbm_branch", "hbm_fallback", "hbm_index",
                     "hbm_harmonics", "hbm_omega_min", "hbm_omega_max", "frequency_input", "z_p", "b", "k_d1",
                     "I_p", "lambda_pd1", "lambda_gd1"] + si_names() + inputs
    hbm = [n for n in start if n not in ("x0", "v0", "phi0")]
    deps = {n: start for n in ("x", "v", "dte", "mesh_force", "contact", "x_m", "v_m_s", "dte_m",
                               "mesh_force_N", "pinion_mesh_torque") + FLANGE_OUTPUTS}
    deps.update({"gear_mesh_torque": start, "phase": ["phi0"],
                 "omega_n": ["config_file", "units", "sigma", "k_d1", "I_p", "lambda_pd1", "lambda_gd1", "I_g"],
                 "gear_ratio": ["config_file", "units", "z_p", "z_g"],
                 "init_rms": hbm, "init_mean": hbm, "init_stable": hbm, "init_solutions": hbm})
    # what depends on an Enumeration depends on its Integer twin too
    deps = {k: v + [t for t, n in twins.items() if n in v] for k, v in deps.items()}
    order = {name: i for i, (name, _) in enumerate(variables)}
    deps = {k: sorted(set(v), key=order.__getitem__) for k, v in deps.items()}
    return {"units": dict(units), "enumerations": ENUMERATIONS, "initial_dependencies": deps,
            "integer_twins": {n: t for t, n in twins.items()},
            # within a step no output depends on an input: every output is a function of the state
            # (x, x', phase) and the parameters; the inputs act through the integration only
            "output_dependencies": {n: [] for n in by_cause[Fmi2Causality.output]}}


# ---- pythonfmu variables of the declarations -------------------------------------------------------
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


_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "calculatedParameter": Fmi2Causality.calculatedParameter}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "continuous": Fmi2Variability.continuous,
                "discrete": Fmi2Variability.discrete}
_INITIAL = {None: None, "exact": Fmi2Initial.exact, "calculated": Fmi2Initial.calculated}


def fmi_variable(v: Variable, getter=None, setter=None):
    """The pythonfmu variable of declaration ``v``, reading through ``getter`` and writing through ``setter``."""
    kw = dict(causality=_CAUSALITY[v.causality], variability=_VARIABILITY[v.variability], description=v.description)
    if v.initial is not None:
        kw["initial"] = _INITIAL[v.initial]
    if getter is not None:
        kw["getter"] = getter
    if setter is not None:
        kw["setter"] = setter
    if v.type == "Enumeration":
        return Enumeration(v.name, v.declared_type, **kw)
    if v.causality == "parameter" and v.type in ("Real", "Integer"):
        return (BoundedReal if v.type == "Real" else BoundedInteger)(v.name, min=v.min, max=v.max, **kw)
    return {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}[v.type](v.name, **kw)


def check_value(decl, v, variables):
    """The value of variable ``decl`` (one of ``variables``) set by the importer, checked against its own range
    when it is set
    (combinations are checked at fmi2ExitInitializationMode); ParameterError naming it and the range.
    Returns the value to store: an Enumeration's item name for its integer value."""
    name = decl.name
    if decl.type == "Enumeration":
        items = enum_items(variables, name)
        if not 1 <= v <= len(items):
            raise ParameterError(name, v, "must be " + ", ".join(f"{i + 1} ({n})" for i, n in enumerate(items)))
        return items[v - 1]
    twin_of = twins(variables).get(name)
    if twin_of is not None:
        items = enum_items(variables, twin_of)
        if not 0 <= v <= len(items):
            raise ParameterError(name, v, f"must be 0 (as {twin_of}), " + ", ".join(
                f"{i + 1} ({n})" for i, n in enumerate(items)))
        return v
    if decl.check is not None:
        decl.check(name, v)
    elif decl.type == "Integer":
        checks.integer(name, v, decl.min, decl.max)
    elif decl.type == "Real":
        checks.real(name, v)
    if isinstance(v, str) and any("\udc80" <= c <= "\udcff" for c in v):
        raise ParameterError(name, v, "must be UTF-8 text")
    return v
