"""The options that several commands share: the parameter set (--preset, --config, --set), ranges."""

from __future__ import annotations

import argparse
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
