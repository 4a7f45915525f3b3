"""The ``hbm-core`` command.

Exit codes: 0 success; 1 a computation that ran but did not succeed (e.g. the
continuation stalled; the partial result is still written); 2 bad input, with
one line on stderr naming the problem.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from . import __version__
from .errors import ParameterError


class UserError(Exception):
    """Bad input: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage + error otherwise)
        raise UserError(f"{self.prog}: {message}")


class Progress:
    """A one-line progress indicator on stderr, only when stderr is a terminal and not --quiet."""

    def __init__(self, quiet: bool, label: str):
        self.on = (not quiet) and sys.stderr.isatty()
        self.label = label
        self.t0 = time.perf_counter()

    def __call__(self, text: str):
        if self.on:
            sys.stderr.write(f"\r[{self.label}] {text} ({time.perf_counter() - self.t0:.1f} s)\x1b[K")
            sys.stderr.flush()

    def done(self):
        if self.on:
            sys.stderr.write("\n")


def _say(args, *msg):
    if not args.quiet:
        print(*msg)


# -- parameters -------------------------------------------------------------------------------
def _param_options(p):
    g = p.add_argument_group("parameters")
    g.add_argument("--preset", default="baseline", help="built-in parameter set (default: baseline = Table 1)")
    g.add_argument("--config", metavar="FILE.toml", help="TOML file; its keys override the preset")
    g.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set r_k=0.5 --set 'k_d=[-0.0405,0.0294]' (repeatable)")


def params_from_args(args):
    from .params import from_dict, load_toml, parse_assignment, preset
    p = preset(args.preset)
    if args.config:
        p = load_toml(args.config, base=p)
    changes = dict(parse_assignment(s) for s in args.set)
    return from_dict(changes, base=p) if changes else p


def _common(p):
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def _positive_float(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        return v
    return conv


# -- frf ----------------------------------------------------------------------------------------
def cmd_frf(args):
    from .continuation import ContinuationSettings
    from .frf import frequency_response
    params = params_from_args(args)
    prog = Progress(args.quiet, "frf")
    settings = ContinuationSettings(ds_max=args.ds_max)
    br = frequency_response(params, args.omega_min, args.omega_max, harmonics=args.harmonics,
                            n_samples=args.samples, aft=args.aft, direction=args.direction,
                            settings=settings, progress=lambda w, n: prog(f"omega = {w:.4f}, {n} points"))
    prog.done()
    os.makedirs(args.out, exist_ok=True)
    br.to_json(os.path.join(args.out, "branch.json"))
    br.to_csv(os.path.join(args.out, "branch.csv"))
    if args.plot:
        from .plotting import frf_figure, save
        save(frf_figure(br, title=f"{args.preset}: period-one HBM, R = {args.harmonics}"),
             os.path.join(args.out, "frf.png"))
    _say(args, f"{len(br.points)} points, {len(br.events)} events, "
               f"{br.stats['time_total_s']:.2f} s: {br.message}")
    for e in br.events:
        _say(args, f"  {e.type:20s} omega = {e.omega:.8f}  rms = {e.rms:.6g}")
    _say(args, f"wrote {args.out}/branch.json, branch.csv" + (", frf.png" if args.plot else ""))
    return 0 if br.success else 1


# -- sweep --------------------------------------------------------------------------------------
def cmd_sweep(args):
    from .atomic import write_text
    from .sweeps import sweep
    params = params_from_args(args)
    if args.points < 1:
        raise ParameterError("--points", args.points, "must be >= 1")
    if not (0 < args.omega_min <= args.omega_max) or not np.isfinite(args.omega_max):
        raise ParameterError("omega range", (args.omega_min, args.omega_max), "needs 0 < omega-min <= omega-max")
    om = np.linspace(args.omega_min, args.omega_max, args.points)
    prog = Progress(args.quiet, "sweep")
    pts = sweep(params, om, args.direction, max_periods=args.max_periods,
                progress=lambda k, n, p: prog(f"{k}/{n} omega = {p.omega:.4f} ({p.direction})"))
    prog.done()
    os.makedirs(args.out, exist_ok=True)
    keys = ("omega", "direction", "mean", "rms", "rms_total", "min_x", "max_x", "period", "periods")
    doc = {"params": params.to_dict(), "points": [{k: getattr(p, k) for k in keys} | {"poincare": p.poincare}
                                                  for p in pts], "version": __version__}
    write_text(os.path.join(args.out, "sweep.json"), json.dumps(doc, indent=1))
    lines = [",".join(keys)] + [",".join(repr(getattr(p, k)) if k != "direction" else p.direction
                                         for k in keys) for p in pts]
    write_text(os.path.join(args.out, "sweep.csv"), "\n".join(lines) + "\n")
    if args.plot:
        from .plotting import _plt, draw_sweeps, save
        plt = _plt()
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 8), constrained_layout=True)
        draw_sweeps(a1, a2, pts)
        a1.set_yscale("log")
        a1.set_ylabel("RMS of x~ - mean")
        a2.set_ylabel("mean of x~")
        for a in (a1, a2):
            a.set_xlabel("dimensionless mesh frequency omega~")
            a.grid(True, lw=0.3)
        a1.legend(fontsize=7)
        save(fig, os.path.join(args.out, "sweep.png"))
    _say(args, f"{len(pts)} points; wrote {args.out}/sweep.json, sweep.csv" + (", sweep.png" if args.plot else ""))
    return 0


# -- parser -------------------------------------------------------------------------------------
def build_parser():
    p = _Parser(prog="hbm-core", description="Nonlinear dynamics of right-angle gear pairs (Eq. 31a): "
                "harmonic balance with stability, time integration, FMU.")
    p.add_argument("--version", action="version", version=f"hbm-core {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    f = sub.add_parser("frf", help="period-one frequency response with stability (HBM + continuation)",
                       description="Continuation of the period-one HBM solution over a frequency range, "
                       "with Floquet stability and located folds, bifurcations and impact onsets.")
    _param_options(f)
    f.add_argument("--omega-min", type=_positive_float("--omega-min"), default=0.2)
    f.add_argument("--omega-max", type=_positive_float("--omega-max"), default=2.5)
    f.add_argument("--harmonics", "-R", type=int, default=None, help="harmonics R (default 24)")
    f.add_argument("--samples", type=int, default=None, help="force samples per period (default from R)")
    f.add_argument("--aft", choices=("exact", "uniform"), default="exact",
                   help="sampling of the forces: crossing-located pieces (default) or the paper's uniform DFT")
    f.add_argument("--direction", choices=("up", "down"), default="up")
    f.add_argument("--ds-max", type=float, default=0.15, help="largest continuation step")
    f.add_argument("--out", required=True, metavar="DIR")
    f.add_argument("--plot", action="store_true", help="also write DIR/frf.png")
    _common(f)
    f.set_defaults(func=cmd_frf)

    s = sub.add_parser("sweep", help="time-integration frequency sweep (steady state, period detection)",
                       description="Up/down sweeps by event-located time integration, carrying the state "
                       "from one frequency to the next.")
    _param_options(s)
    s.add_argument("--omega-min", type=_positive_float("--omega-min"), required=True)
    s.add_argument("--omega-max", type=_positive_float("--omega-max"), required=True)
    s.add_argument("--points", type=int, required=True)
    s.add_argument("--direction", choices=("up", "down", "both"), default="both")
    s.add_argument("--max-periods", type=int, default=4000, help="periods per frequency before 'non-periodic'")
    s.add_argument("--out", required=True, metavar="DIR")
    s.add_argument("--plot", action="store_true")
    _common(s)
    s.set_defaults(func=cmd_sweep)
    return p


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        if getattr(args, "harmonics", 0) is None:
            from .hbm import DEFAULT_R
            args.harmonics = DEFAULT_R
        return args.func(args)
    except UserError as e:
        print(str(e), file=sys.stderr)
        return 2
    except ParameterError as e:
        print(f"hbm-core: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"hbm-core: error: {e.filename or ''}: {e.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hbm-core: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
