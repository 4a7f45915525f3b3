"""The ``hbm-core`` command.

Exit codes: 0 success; 1 a computation that ran but did not succeed (e.g. the
continuation stalled; the partial result is still written); 2 bad input, with
one line on stderr naming the problem. A frequency response that covers its
window but misses --state-tol at some points is a success (exit 0): those
points are flagged (state_tol_met 0) and named in the output.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys

from .. import __version__
from ..common import checks
from ..common.errors import ParameterError
from .bifurcation import cmd_bifurcation
from .build_fmu import cmd_build_fmu
from .console import UserError
from .frf import cmd_frf
from .map import cmd_map
from .options import DEFAULT_R, DEFAULT_STATE_TOL, explicit_options, _common, _omega_n_option, _param_options, _positive_float, _range_options, _si_options
from .outdir import _discard_if_unused, _discard_out, _made, _unlock_out
from .progress import _run_command
from .run import cmd_run
from .runup import cmd_runup
from .signals import _install_signals, _interrupted, _signalled
from .simulate import cmd_simulate
from .study import cmd_study
from .sweep import cmd_sweep


class _HelpFormatter(argparse.HelpFormatter):
    """Every option's help line ends with its default: "(default: X)", "(default: off)" for a flag,
    "(required)". A help text that states its default itself is left as it is."""

    def _get_help_string(self, action):
        text = action.help or ""
        if not action.option_strings or action.default is argparse.SUPPRESS or "(default" in text:
            return text
        if action.required:
            return f"{text} (required)"
        d = action.default
        if isinstance(action, argparse._StoreTrueAction):
            shown = "off"
        elif d is None or d == []:
            shown = "none"
        else:
            shown = "%(default)s"
        return f"{text} (default: {shown})"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*a, **kw)

    def error(self, message):  # one line, exit 2 (argparse prints usage + error otherwise)
        m = re.fullmatch(r"argument (\S+): invalid choice: '(.*)' \(choose from (.*)\)", message)
        if m:  # "study fig8": the valid values in words, and the likely one if the value is a near miss
            arg, value = m.group(1).split("/")[0], m.group(2)
            if arg == "name":  # the positional of "study"
                arg = self.prog.split()[-1]
            valid = [c.strip().strip("'") for c in m.group(3).split(",")]
            message = (f"{arg} = {value!r} is invalid: must be one of {', '.join(valid)}"
                       f"{checks.did_you_mean(value, valid, cutoff=0.8)}")
        raise UserError(f"{self.prog}: {message}")


def build_parser():
    p = _Parser(prog="hbm-core", description="Nonlinear dynamics of right-angle gear pairs (Eq. 31a): "
                "harmonic balance with stability, time integration, FMU.")
    p.add_argument("--version", action="version", version=f"hbm-core {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    f = sub.add_parser("frf", help="period-one frequency response with stability (HBM + continuation)",
                       description="Continuation of the period-one HBM solution over a frequency range, "
                       "with Floquet stability and located folds, bifurcations and impact onsets.")
    _param_options(f)
    _range_options(f)
    _si_options(f, panels=True)
    f.add_argument("--harmonics", "-R", type=int, default=None, metavar="R",
                   help=f"harmonics R of the HBM solution (default: {DEFAULT_R})")
    f.add_argument("--samples", type=int, default=None, metavar="N",
                   help="force samples per period of the AFT, > 2R (default: 8 Gauss nodes in each of max(16, 2R) "
                        "cells for --aft exact, i.e. 384 at R = 24; 8R rounded up to a power of 2 for uniform)")
    f.add_argument("--aft", choices=("exact", "uniform"), default="exact",
                   help="sampling of the forces: Gauss pieces split at the located contact crossings (exact), "
                        "or the paper's uniform DFT (uniform)")
    f.add_argument("--direction", choices=("up", "down"), default="up",
                   help="start at omega-min and continue up, or at omega-max and continue down")
    f.add_argument("--ds-max", type=float, default=0.15, metavar="DS",
                   help="largest continuation step (arclength in coefficients and omega)")
    f.add_argument("--dp-max", type=float, default=0.02, metavar="DW",
                   help="largest frequency step per continuation step (0.02 resolves the super-harmonic peaks)")
    f.add_argument("--period-doubling-depth", type=int, default=0, metavar="K",
                   help="switch at every period doubling onto the period-2 branch, and so on to period 2^K "
                        "(0: period one only)")
    f.add_argument("--state-tol", default=f"{DEFAULT_STATE_TOL:g}", metavar="TOL",
                   help="tolerance on every point's state error (distance of the HBM state to the periodic orbit, "
                        "dimensionless): R is doubled, up to 4 R, where a point exceeds it; 'off': every point at "
                        f"--harmonics (default: {DEFAULT_STATE_TOL:g})")
    f.add_argument("--search", choices=("none", "default", "thorough"), default="default",
                   help="budget of the search for detached period-one branches (isolas, high-amplitude branches "
                        "not connected to the low-frequency end): none; default = time integration from 2 "
                        "high-energy starts and Newton from 2 impact shapes at those of 12 frequencies where a "
                        "known solution impacts; thorough = 6 starts and 8 deflated-Newton shapes at 20 "
                        "frequencies")
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    f.add_argument("--plot", action="store_true", help="also write DIR/frf.png")
    _omega_n_option(f, needs=" (with --plot)")
    _common(f)
    f.set_defaults(func=cmd_frf, compiles=True)

    s = sub.add_parser("sweep", help="time-integration frequency sweep (steady state, period detection)",
                       description="Up/down sweeps by event-located time integration, carrying the state "
                       "from one frequency to the next.")
    _param_options(s)
    _range_options(s, lo=None, hi=None)   # required: these or --rpm / --mesh-hz (checked in cmd_sweep)
    _si_options(s)
    s.add_argument("--points", type=int, required=True, metavar="N", help="frequencies, evenly spaced")
    s.add_argument("--direction", choices=("up", "down", "both"), default="both",
                   help="sweep up, down, or up and then down")
    s.add_argument("--max-periods", type=int, default=4000, metavar="N",
                   help="mesh periods per frequency before the motion is called non-periodic")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    s.add_argument("--plot", action="store_true",
                   help="also write DIR/sweep.png, over the HBM period-one branch of the same range")
    _common(s)
    s.set_defaults(func=cmd_sweep, compiles=True)

    r = sub.add_parser("run", help="the main job: build the FMU, baseline FRF with stability, FMU runs, plot, summary",
                       description="Builds the FMU, computes the frequency response with stability, runs the FMU "
                       "from its HBM initialiser and from rest, and writes the plot and a summary table to DIR.")
    _param_options(r)
    r.add_argument("--out", default="out", metavar="DIR", help="output folder (created if needed)")
    _range_options(r)
    r.add_argument("--omega", type=_positive_float("--omega"), default=0.6, metavar="W",
                   help="frequency of the FMU runs (0.6 lies in the multi-valued range)")
    r.add_argument("--periods", type=int, default=150, metavar="N", help="mesh periods of each FMU run")
    _si_options(r, fmu_speed=True)
    _omega_n_option(r)
    _common(r)
    r.set_defaults(func=cmd_run, compiles=True)

    u = sub.add_parser("runup", help="run-up / run-down of an SI gear pair at a rate in rpm/s: order tracking of the "
                       "mesh orders over the HBM's order-1 response, and a waterfall",
                       description="Time integration through a speed ramp (pinion rpm at --rate rpm/s) after a "
                       "steady start, order tracking of the mesh orders of the DTE [µm], the HBM frequency "
                       "response of the same range (the runs jump just after its folds, by a delay that grows with the "
                       "rate: the output says by how much), and a waterfall.")
    _si_options(u, mesh_hz=False)
    u.add_argument("--rate", type=_positive_float("--rate"), default=1000.0, metavar="RPM_PER_S",
                   help="pinion speed rate of the ramp [rpm/s]")
    u.add_argument("--direction", choices=("up", "down", "both"), default="both",
                   help="run-up (from the lower --rpm), run-down (from the higher), or both")
    u.add_argument("--orders", type=int, default=3, metavar="N", help="mesh orders tracked (1 ... 8)")
    u.add_argument("--window", type=int, default=8, metavar="N", help="mesh periods per order-tracking window")
    u.add_argument("--no-hbm", action="store_true", help="skip the HBM frequency response under the runs")
    u.add_argument("--period-doubling-depth", type=int, default=1, metavar="K",
                   help="the HBM also on the period-2 ... 2^K branches from its period doublings (where the run "
                        "leaves period one; drawn with their order 0.5; 0: period one only; default 1)")
    u.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    u.add_argument("--plot", action="store_true", help="also write DIR/runup.png (order 1 over the HBM, waterfall) "
                                                       "and DIR/campbell.png (the orders, f_n and their crossings)")
    u.add_argument("--db", action="store_true", help="order levels in runup.png in dB re 1 µm (default: µm)")
    _common(u)
    u.set_defaults(func=cmd_runup, compiles=True)

    b = sub.add_parser("build-fmu", help="build and validate the HypoidGearPair FMU",
                       description="Builds DIR/HypoidGearPair.fmu (pythonfmu, hbm_core bundled), adds units, "
                       "validates it with fmpy.")
    b.add_argument("--out", default="dist", metavar="DIR", help="output folder (created if needed)")
    b.add_argument("--ssp", action="store_true", help="also write DIR/HypoidGearPair.ssp (SSP 1.0: the FMU and a "
                   "parameter set that starts it on the HBM orbit, in physical units)")
    from fmu_src.build import add_build_options   # declared once, for build_fmu.py too (stdlib imports only)
    add_build_options(b)
    _common(b)
    b.set_defaults(func=cmd_build_fmu)

    m = sub.add_parser("simulate", help="run an FMU through fmpy and write CSV (and a plot)",
                       description="Simulates an FMU with fmpy: start values, an input CSV, stop time and step.")
    m.add_argument("fmu", metavar="FMU.fmu", help="the FMU file, e.g. out/HypoidGearPair.fmu")
    m.add_argument("--start", metavar="NAME=VALUE", action="append", default=[],
                   help="start value of an FMU variable, e.g. --start init=hbm --start omega=0.6 (repeatable)")
    m.add_argument("--input", metavar="CSV", help="input signals: a 'time' column and FMU input columns")
    m.add_argument("--stop-time", type=float, default=None, metavar="T",
                   help="end of the simulation, in the FMU's time unit, dimensionless unless units = physical "
                        "(default: 100, or 50 mesh periods [s] with --gear-pair)")
    m.add_argument("--step", type=float, default=None, metavar="H",
                   help="communication step (and output interval), same unit (default: 0.05, or 1/100 mesh period "
                        "with --gear-pair)")
    g = m.add_argument_group("gear pair in SI units (the project's HypoidGearPair.fmu)")
    g.add_argument("--gear-pair", metavar="PAIR",
                   help="start the FMU in units = physical with this gear pair's SI parameters (I_g, damping_ratio or "
                        "c_d1, k_d_cos1 ... [N/m], te_cos1 ... [m]; pinion_torque = its T_p): a preset (paper-4.1, "
                        "truck-axle, light-load) or a TOML file with a [gear_pair] table; --start values go on top")
    g.add_argument("--at-rpm", type=_positive_float("--at-rpm"), metavar="RPM",
                   help="pinion speed [rpm] (with --gear-pair, which needs it or --start pinion_speed=RAD_PER_S): the "
                        "input pinion_speed, constant; with --coupling flanges the start speed pinion_speed_start")
    g.add_argument("--coupling", choices=("speed", "flanges"), default="speed",
                   help="the FMU's driveline causality: speed (the pinion speed in, the mesh torques out) or flanges "
                        "(both flange torques in, both shafts' angles and speeds out: the FMU holds I_p and I_g and "
                        "integrates the rigid-body motion; needs --gear-pair). The CSV gets the flange columns "
                        "pinion_torque, gear_torque [N.m], pinion_angle, gear_angle [rad], pinion_speed_out, "
                        "gear_speed_out [rad/s]")
    g.add_argument("--pinion-torque", type=_positive_float("--pinion-torque"), metavar="N_M",
                   help="pinion torque [N.m], constant: the input pinion_torque (the mean load in speed mode, the "
                        "drive torque on the pinion flange in flanges mode; needs --gear-pair) (default: the gear "
                        "pair's T_p)")
    g.add_argument("--gear-torque", type=_positive_float("--gear-torque"), metavar="N_M",
                   help="--coupling flanges: the load torque on the gear flange [N.m], constant: the input gear_torque "
                        "(default: the balance T_p lambda_gd1 / lambda_pd1 of the pinion torque, a constant speed)")
    m.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    m.add_argument("--no-plot", action="store_true", help="write the CSV only, not DIR/simulation.png")
    _common(m)
    m.set_defaults(func=cmd_simulate, compiles=True)

    d = sub.add_parser("bifurcation", help="bifurcation diagram: Poincare samples of time-integration sweeps "
                       "over the HBM period-one and period-n branches",
                       description="Up and down time-integration sweeps sampled once per mesh period, "
                       "classified (period-n, chaotic by the largest Lyapunov exponent, non-periodic), drawn over "
                       "the HBM branches with period doubling switched to the given depth.")
    _param_options(d)
    _range_options(d)
    _si_options(d, adds="the columns rpm, mesh_hz and poincare_x_um (x at phase 0 in µm) to bifurcation.csv, the "
                        "gear pair and the branch's SI columns to bifurcation.json")
    d.add_argument("--points", type=int, default=116, metavar="N", help="frequencies per sweep, evenly spaced")
    d.add_argument("--depth", type=int, default=2, metavar="K",
                   help="period-doubling depth of the HBM branches (2: up to period 4)")
    d.add_argument("--samples", type=int, default=64, metavar="N",
                   help="Poincare samples drawn for motion that is not periodic")
    d.add_argument("--max-periods", type=int, default=3000, metavar="N",
                   help="mesh periods per frequency before the motion is called non-periodic")
    d.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    _common(d)
    d.set_defaults(func=cmd_bifurcation, compiles=True)

    a = sub.add_parser("map", help="rpm x torque map of an SI gear pair: the frequency response at each torque, "
                       "a CSV and a colour map with the folds, contact losses and period doublings",
                       description="The period-one frequency response (HBM with stability and landmarks) of the gear "
                       "pair at each of --torques pinion torques over the --rpm window, on local processes or Dask "
                       "(torques finished by an earlier run in DIR are reused). Writes DIR/map.csv (every point of "
                       "every torque: branch.csv's columns with torque_Nm in front), DIR/landmarks.csv, DIR/map.json "
                       "and DIR/map.png (a colour map of --quantity against rpm and torque: where solutions coexist "
                       "the largest stable one; grey where none is stable).")
    a.add_argument("--gear-pair", metavar="PAIR", required=True,
                   help="the gear pair in SI: a TOML file with a [gear_pair] table (docs/units.md), or a preset: "
                        "paper-4.1, truck-axle, light-load")
    a.add_argument("--rpm", nargs=2, type=_positive_float("--rpm"), metavar=("MIN", "MAX"), required=True,
                   help="pinion speed window [rpm]")
    a.add_argument("--torque", nargs=2, type=_positive_float("--torque"), metavar=("MIN", "MAX"), required=True,
                   help="pinion torque range T_p [N m]")
    a.add_argument("--torques", type=int, default=10, metavar="N",
                   help="torques evenly spaced from MIN to MAX, 1 ... 1000 (1: MIN = MAX)")
    a.add_argument("--quantity", default="dte_rms_um", metavar="COLUMN",
                   help="the colour map's quantity, an SI column: dte_rms_um, dte_pp_um, dynamic_factor, force_rms_N, "
                        "force_max_N, mean_deflection_um, dte_o1_um ... dte_o5_um (order amplitudes), force_o1_N ... "
                        "force_o5_N")
    a.add_argument("--harmonics", "-R", type=int, default=None, metavar="R",
                   help=f"harmonics R of the HBM solutions (default: {DEFAULT_R})")
    a.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    a.add_argument("--workers", type=int, default=1, metavar="N", help="local processes (1: serial)")
    a.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="run the torques on a Dask cluster, e.g. tcp://host:8786 (default: none, local)")
    a.add_argument("--no-resume", action="store_true", help="recompute torques already in DIR/torques")
    a.add_argument("--no-plot", action="store_true", help="write the files but not DIR/map.png")
    _common(a)
    a.set_defaults(func=cmd_map, compiles=True)

    y = sub.add_parser("study", help="the paper's studies fig3..fig7 (HBM branches, Fig. 3 with sweeps)",
                       description="Runs one of the paper's studies: fig3 (baseline HBM vs time integration), "
                       "fig4 (lambda variation), fig5 (lambda asymmetry r_p = r_g), fig6 (stiffness variation), "
                       "fig7 (stiffness asymmetry r_k). Curves finished by an earlier run in DIR are reused.")
    y.add_argument("name", choices=("fig3", "fig4", "fig5", "fig6", "fig7", "all"),
                   help="a study, or 'all' (each into DIR/<name>)")
    y.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    y.add_argument("--workers", type=int, default=1, metavar="N", help="local processes (1: serial)")
    y.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="run the curves on a Dask cluster, e.g. tcp://host:8786 (default: none, local)")
    y.add_argument("--harmonics", "-R", type=int, default=None, metavar="R",
                   help=f"harmonics R of the HBM solutions (default: {DEFAULT_R})")
    y.add_argument("--state-tol", default=f"{DEFAULT_STATE_TOL:g}", metavar="TOL",
                   help="tolerance on every point's state error, as for frf: R doubled, up to 4 R, where a point "
                        f"exceeds it; 'off': every point at --harmonics (default: {DEFAULT_STATE_TOL:g})")
    y.add_argument("--no-resume", action="store_true", help="recompute curves already in DIR/curves")
    y.add_argument("--gear-pair", metavar="PAIR",
                   help="run the study around this SI gear pair instead of Table 1's baseline (a preset: paper-4.1, "
                        "truck-axle, light-load, or a TOML file with a [gear_pair] table): each curve is the pair's "
                        "conversion with the study's dimensionless change on top; the CSVs gain the SI columns "
                        "(default: none, the paper's baseline)")
    _common(y)
    y.set_defaults(func=cmd_study, compiles=True)
    return p


def main(argv=None):
    parser = build_parser()
    _signalled.clear()
    _made.clear()
    old_handlers = _install_signals()
    old_hook = sys.unraisablehook

    def quiet_interrupts(u):  # an interrupt raised where Python can only print it (a ctypes callback of
        if not (u.exc_type and issubclass(u.exc_type, KeyboardInterrupt) and _signalled):  # numba's compiler)
            old_hook(u)
    sys.unraisablehook = quiet_interrupts
    try:
        args = parser.parse_args(argv)
        args.explicit = sorted(explicit_options(parser, sys.argv[1:] if argv is None else list(argv)))
        from ..results import provenance   # stdlib only: the command line goes into every result file
        provenance.set_command(sys.argv[1:] if argv is None else argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        if getattr(args, "harmonics", 0) is None and args.command != "study":
            args.harmonics = DEFAULT_R
        code = _run_command(args)
        # a signal whose exception was swallowed (raised in a ctypes callback of numba's compiler: "Exception
        # ignored on calling ctypes callback function") still ends the command as an interruption
        if _signalled:
            _discard_if_unused()
            return _interrupted(None)
        return code
    except UserError as e:
        print(str(e), file=sys.stderr)
        _discard_out()
        return 2
    except ParameterError as e:
        code = _interrupted(e)
        if code:
            _discard_if_unused()
            return code
        _discard_out()
        return _error_line(e)
    except OSError as e:
        code = _interrupted(e)
        _discard_if_unused()   # the folder stays if anything was written: a failed write (a full disk) is not
        if code:               # a refusal of the arguments; one that holds only our lock file goes
            return code
        where = f"{e.filename}: " if e.filename else ""
        print(f"hbm-core: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except BaseException as e:
        code = _interrupted(e)
        if code:
            _discard_if_unused()
            return code
        raise
    finally:
        sys.unraisablehook = old_hook
        _unlock_out()
        sys.modules.get("hbm_core.results.provenance") and sys.modules["hbm_core.results.provenance"].set_command(None)
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)


def _error_line(e) -> int:
    print(f"hbm-core: error: {e}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
