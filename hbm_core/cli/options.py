"""The options that several commands share: the parameter set (--preset, --config, --set), ranges."""

from __future__ import annotations

import argparse
import math
import os


def _param_options(p):
    g = p.add_argument_group("parameters")
    g.add_argument("--preset", default="baseline", help="built-in parameter set (default: baseline = Table 1)")
    g.add_argument("--config", metavar="FILE.toml", help="TOML file; its keys override the preset")
    g.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set r_k=0.5 --set 'k_d=[-0.0405,0.0294]' (repeatable)")


def params_from_args(args):
    from ..model.params import from_dict, load_toml, parse_assignment, preset
    p = preset(args.preset)
    if args.config:
        p = load_toml(args.config, base=p)
    changes = dict(parse_assignment(s) for s in args.set)
    return from_dict(changes, base=p) if changes else p


def params_label(args):
    """What the parameters are, for titles and summaries: the preset and what changed it."""
    parts = [args.preset]
    if getattr(args, "config", None):
        parts.append(os.path.basename(args.config))
    parts += [s.strip() for s in getattr(args, "set", [])]
    return " + ".join(parts)


def _common(p):
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors (no progress line)")


def _positive_float(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        return v
    return conv


DEFAULT_R = 24   # = hbm.DEFAULT_R, written here so that --help imports no numerics (tests/test_cli_help.py)
DEFAULT_STATE_TOL = 1e-4   # = frf.adaptive.DEFAULT_STATE_TOL, for the same reason


_OMEGA = "dimensionless mesh frequency omega~ = mesh frequency / omega_n"


def _range_options(p, lo=0.2, hi=2.5, required=False):
    kw = {"required": True} if required else {}
    p.add_argument("--omega-min", type=_positive_float("--omega-min"), default=None if required else lo,
                   metavar="W", help=f"lowest {_OMEGA}", **kw)
    p.add_argument("--omega-max", type=_positive_float("--omega-max"), default=None if required else hi,
                   metavar="W", help=f"highest {_OMEGA}", **kw)


def _omega_n_option(p, needs=""):
    p.add_argument("--omega-n", type=float, default=None, metavar="RAD_PER_S",
                   help="natural frequency omega_n [rad/s] of the gear pair: adds a mesh-frequency axis in Hz "
                        f"to the plot{needs} (default: none, dimensionless axis only)")


# -- the SI gear pair and speed ranges in rpm / mesh Hz ----------------------------------------------------
#: a dimensionless range above this is refused as "looks like rpm or Hz" (50 x the natural frequency; the
#: paper's figures end at 2.5)
OMEGA_LOOKS_PHYSICAL = 50.0


PANELS = ("dte", "dte-pp", "force", "dynamic-factor", "orders", "force-orders", "half-orders")   # = plotting.figures.SI_PANELS


def _panels(s):
    items = [x.strip() for x in s.split(",") if x.strip()]
    bad = [x for x in items if x not in PANELS]
    if bad or not items:
        raise argparse.ArgumentTypeError(f"--panels must be a comma-separated list of {', '.join(PANELS)}, got {s!r}")
    return tuple(items)


def _gear_pair_fields():
    """The fields of a [gear_pair] table with their units, from GEAR_PAIR_FIELDS (required first)."""
    from hbm_core.model.gear_fields import GEAR_PAIR_FIELDS
    show = lambda f: f"{f.name} [{f.unit}]" if f.unit != "1" else f.name
    required = [show(f) for f in GEAR_PAIR_FIELDS.values() if not f.optional]
    optional = [show(f) for f in GEAR_PAIR_FIELDS.values() if f.optional]
    return f"{', '.join(required)}; optional {', '.join(optional)}"


def _si_options(p, fmu_speed=False, panels=False, mesh_hz=True,
                adds="the SI columns (rpm, mesh_hz, dte_rms_um, ..., force_o5_N, the half orders dte_o0.5_um ... "
                    "force_o4.5_N) to the output files"):
    g = p.add_argument_group("gear pair in SI units (instead of --preset/--config/--set)")
    g.add_argument("--gear-pair", metavar="PAIR",
                   help=f"the gear pair in SI: PAIR is a TOML file with a [gear_pair] table ({_gear_pair_fields()}; "
                        "every excitation term not given is zero; docs/units.md), or a preset: "
                        "paper-4.1, truck-axle, light-load. Adds " + adds)
    r = g.add_mutually_exclusive_group()
    r.add_argument("--rpm", nargs=2, type=_positive_float("--rpm"), metavar=("MIN", "MAX"),
                   help="speed range as pinion rpm (needs --gear-pair; replaces --omega-min/--omega-max)")
    if mesh_hz:
        r.add_argument("--mesh-hz", nargs=2, type=_positive_float("--mesh-hz"), metavar=("MIN", "MAX"),
                       help="speed range as mesh frequency in Hz (needs --gear-pair; replaces --omega-min/--omega-max)")
    if panels:
        g.add_argument("--panels", type=_panels, default=("dte", "force"), metavar="LIST",
                       help=f"panels of the SI plot (with --gear-pair and --plot), comma-separated from: "
                            f"{', '.join(PANELS)} (default: dte,force)")
        g.add_argument("--db", action="store_true",
                       help="the order panels (orders, force-orders, half-orders) as levels in dB re 1 µm and "
                            "re 1 N (default: amplitudes on a log axis)")
    if fmu_speed:
        g.add_argument("--at-rpm", type=_positive_float("--at-rpm"), metavar="RPM",
                       help="pinion speed of the FMU runs (needs --gear-pair; replaces --omega)")


def explicit_options(parser, argv) -> set:
    """The dests of the options given on the command line ``argv`` (not those at their defaults), for the
    command's own subparser; abbreviations as argparse takes them."""
    sub = parser
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            cmd = next((t for t in argv if t in a.choices), None)
            sub = a.choices.get(cmd, parser)
    out = set()
    for tok in argv:
        if tok == "--":
            break
        if not tok.startswith("--"):
            continue
        name = tok.split("=", 1)[0]
        act = sub._option_string_actions.get(name)
        if act is None:
            found = {id(a): a for s, a in sub._option_string_actions.items() if s.startswith(name)}
            act = next(iter(found.values())) if len(found) == 1 else None
        if act is not None:
            out.add(act.dest)
    return out


def speed_to_omega(conv, opt, value, unit):
    """omega~ of a speed the user gave in ``unit`` ('rpm': pinion rpm, 'Hz': mesh frequency) for option
    ``opt``; refused in that unit, before any work, outside the range that is computed (omega~ from
    checks.OMEGA_MIN to OMEGA_LOOKS_PHYSICAL, the same bounds as --omega-min/--omega-max)."""
    from ..common.checks import OMEGA_MIN
    from .console import UserError
    to, back = ((conv.omega_from_rpm, conv.rpm_from_omega) if unit == "rpm" else
                (conv.omega_from_mesh_hz, conv.mesh_hz_from_omega))
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise UserError(f"hbm-core: error: {opt} {value:g} is invalid: a speed in {unit} must be a finite number > 0")
    w = float(to(value))
    if w < OMEGA_MIN:
        raise UserError(f"hbm-core: error: {opt} {value:g} is below the lowest speed computed for this gear pair, "
                        f"{back(OMEGA_MIN):.4g} {unit} (omega~ = {OMEGA_MIN:g})")
    if w > OMEGA_LOOKS_PHYSICAL:
        raise UserError(f"hbm-core: error: {opt} {value:g} is above the highest speed computed for this gear pair, "
                        f"{back(OMEGA_LOOKS_PHYSICAL):.6g} {unit} (omega~ = {OMEGA_LOOKS_PHYSICAL:g}: "
                        f"{OMEGA_LOOKS_PHYSICAL:g} x its natural frequency)")
    return w


def speed_range(conv, opt, values, unit, either_order=False):
    """(omega~ of MIN, of MAX) of --rpm or --mesh-hz MIN MAX, each refusal in the user's unit."""
    from .console import UserError
    a, b = values
    w = tuple(speed_to_omega(conv, opt, v, unit) for v in values)
    if a == b:
        raise UserError(f"hbm-core: error: {opt} {a:g} {b:g} is invalid: MIN and MAX must differ")
    if a > b and not either_order:
        raise UserError(f"hbm-core: error: {opt} {a:g} {b:g} is invalid: MIN must be below MAX")
    return w


def load_gear_pair_arg(spec):
    """The GearPair of --gear-pair PAIR (a preset name, or a TOML file with a [gear_pair] table); each
    PhysicalWarning as one line on stderr."""
    from ..model import physical
    from .console import UserError
    import sys
    import warnings
    if spec not in physical.GEAR_PAIR_PRESETS and not os.path.exists(spec):
        raise UserError(f"hbm-core: error: --gear-pair {spec} is neither a file nor a preset (the presets: "
                        f"{', '.join(physical.GEAR_PAIR_PRESETS)})")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", physical.PhysicalWarning)
        gp, fit = (physical.gear_pair_preset(spec), None) if spec in physical.GEAR_PAIR_PRESETS \
            and not os.path.exists(spec) else physical.read_gear_pair_file(spec)
    for line in (fit.summary() if fit is not None else ()):   # [mesh_data]: harmonics kept, fit residuals
        print(f"hbm-core: mesh data: {line}", file=sys.stderr)
    for w in seen:
        print(f"hbm-core: warning: {w.message}", file=sys.stderr)
    return gp


def gear_pair_from_args(args):
    """(Params, Conversion or None) and, with a gear pair, the ranges in rpm / mesh Hz converted into
    args.omega_min/omega_max (and --at-rpm into args.omega). Every refusal before any work (ParameterError or
    UserError, exit 2). A dimensionless range that looks like rpm or Hz is refused with the conversion."""
    from .console import UserError
    spec = getattr(args, "gear_pair", None)
    conv = None
    if spec is None:
        for opt in ("rpm", "mesh_hz", "at_rpm"):
            if getattr(args, opt, None) is not None:
                raise UserError(f"hbm-core: error: --{opt.replace('_', '-')} needs --gear-pair PAIR "
                                "(the tooth count and omega_n convert it to omega~)")
        params = params_from_args(args)
    else:
        args.omega_min = getattr(args, "omega_min", None)
        args.omega_max = getattr(args, "omega_max", None)
        given = getattr(args, "explicit", ())   # the options given on the command line (app.main)
        if getattr(args, "config", None) or getattr(args, "set", None) or "preset" in given \
                or getattr(args, "preset", "baseline") != "baseline":
            raise UserError("hbm-core: error: --gear-pair replaces --preset/--config/--set (the gear pair is the "
                            "whole parameter set; put every value into its [gear_pair] table)")
        ranged = args.rpm is not None or getattr(args, "mesh_hz", None) is not None
        for dest, by in (("omega_min", "--rpm or --mesh-hz"), ("omega_max", "--rpm or --mesh-hz"), ("omega", "--at-rpm")):
            if dest in given and (ranged if dest != "omega" else getattr(args, "at_rpm", None) is not None):
                raise UserError(f"hbm-core: error: --{dest.replace('_', '-')} is a dimensionless speed, and {by} "
                                f"replaces it: give one of them")
        conv = load_gear_pair_arg(spec).dimensionless()
        params = conv.params
        either = getattr(args, "command", None) == "runup"   # a run-up goes MIN -> MAX and back: either order
        if args.rpm is not None:
            args.omega_min, args.omega_max = speed_range(conv, "--rpm", args.rpm, "rpm", either)
        elif getattr(args, "mesh_hz", None) is not None:
            args.omega_min, args.omega_max = speed_range(conv, "--mesh-hz", args.mesh_hz, "Hz", either)
        if getattr(args, "at_rpm", None) is not None:
            args.omega = speed_to_omega(conv, "--at-rpm", args.at_rpm, "rpm")
    for name in ("omega_min", "omega_max", "omega"):
        v = getattr(args, name, None)
        if v is not None and v > OMEGA_LOOKS_PHYSICAL and (conv is None or (args.rpm is None and getattr(args, "mesh_hz", None) is None)):
            opt = "--" + name.replace("_", "-")
            give = "--at-rpm RPM" if name == "omega" else "--rpm MIN MAX or --mesh-hz MIN MAX"
            if conv is not None:
                how = (f"with this gear pair omega~ = {v:g} is {conv.rpm_from_omega(v):.6g} pinion rpm "
                       f"({conv.mesh_hz_from_omega(v):.6g} mesh Hz); {v:g} rpm is omega~ = {conv.omega_from_rpm(v):.4g}, "
                       f"{v:g} mesh Hz is omega~ = {conv.omega_from_mesh_hz(v):.4g}: give {give}")
            else:
                how = ("omega~ = z_p x 2 pi rpm / 60 / omega_n = 2 pi f_mesh / omega_n (the paper's Section 4.1 pair: "
                       f"1000 rpm is omega~ = {1000 * 10 * 2 * 3.141592653589793 / 60 / 4635.34:.4g}); give --gear-pair "
                       f"FILE.toml with {give}")
            raise UserError(f"hbm-core: error: {opt} = {v:g} looks like a speed in rpm or Hz, not the dimensionless "
                            f"omega~ (mesh frequency / natural frequency, usually 0.1 ... 5; refused above "
                            f"{OMEGA_LOOKS_PHYSICAL:g}): {how}")
    return params, conv


def gear_pair_label(args, conv):
    if conv is None:
        return params_label(args)
    return os.path.basename(args.gear_pair)
