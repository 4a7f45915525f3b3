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

from . import __version__
from .errors import ParameterError, is_interrupt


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
    settings = ContinuationSettings(ds_max=args.ds_max, dp_max=args.dp_max)
    br = frequency_response(params, args.omega_min, args.omega_max, harmonics=args.harmonics,
                            n_samples=args.samples, aft=args.aft, direction=args.direction,
                            settings=settings, period_doubling_depth=args.period_doubling_depth,
                            progress=lambda w, n: prog(f"omega = {w:.4f}, {n} points"))
    prog.done()
    os.makedirs(args.out, exist_ok=True)
    br.to_json(os.path.join(args.out, "branch.json"))
    br.to_csv(os.path.join(args.out, "branch.csv"))
    if args.plot:
        from .plotting import frf_figure, save
        save(frf_figure(br, title=f"{args.preset}: period-one HBM, R = {args.harmonics}", omega_n=args.omega_n),
             os.path.join(args.out, "frf.png"))
    _say(args, f"{len(br.points)} points, {len(br.events)} events, "
               f"{br.stats['time_total_s']:.2f} s: {br.message}")
    for e in br.events:
        _say(args, f"  {e.type:20s} omega = {e.omega:.8f}  rms = {e.rms:.6g}")
    for sb in br.subbranches:
        _say(args, f"  period-{sb.period} branch from the period doubling at {sb.origin['omega']:.6f}: "
                   f"{len(sb.points)} points, omega {sb.omega.min():.4f}-{sb.omega.max():.4f} ({sb.message})")
    _say(args, f"wrote {args.out}/branch.json, branch.csv" + (", frf.png" if args.plot else ""))
    return 0 if br.success else 1


# -- sweep --------------------------------------------------------------------------------------
def cmd_sweep(args):
    import numpy as np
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


# -- build-fmu ----------------------------------------------------------------------------------
def _fmu_build():
    try:
        from fmu_src.build import build
    except ImportError as exc:
        raise ParameterError("build-fmu", str(exc), "needs the FMU extra: pip install 'hbm-core[fmu]'") from None
    return build


def cmd_build_fmu(args):
    path, problems = _fmu_build()(args.out, validate=True, quiet=args.quiet)
    return 1 if problems else 0


# -- simulate -----------------------------------------------------------------------------------
def _parse_start(items):
    out = {}
    for it in items:
        if "=" not in it:
            raise ParameterError("--start", it, "must be NAME=VALUE")
        k, _, v = it.partition("=")
        try:
            out[k.strip()] = float(v) if v.strip().lstrip("+-").replace(".", "", 1).replace("e", "", 1).replace("-", "", 1).isdigit() else v
        except ValueError:
            out[k.strip()] = v
    return out


def cmd_simulate(args):
    import csv
    try:
        from fmpy import read_model_description, simulate_fmu
    except ImportError:
        raise ParameterError("simulate", "fmpy", "needs the FMU extra: pip install 'hbm-core[fmu]'") from None
    if not os.path.isfile(args.fmu):
        raise ParameterError("FMU", args.fmu, "must be an existing .fmu file")
    if not (args.stop_time > 0 and args.step > 0):
        raise ParameterError("--stop-time/--step", (args.stop_time, args.step), "must be > 0")
    md = read_model_description(args.fmu)
    names = {v.name: v for v in md.modelVariables}
    start = _parse_start(args.start)
    for k in start:
        if k not in names:
            raise ParameterError("--start", k, "is not a variable of the FMU")
        if names[k].type == "Integer":
            start[k] = int(float(start[k]))
        elif names[k].type == "Real":
            start[k] = float(start[k])
        elif names[k].type == "String":
            start[k] = str(start[k])
    inp = None
    if args.input:
        import numpy as _np
        with open(args.input, newline="") as fh:
            rows = list(csv.reader(fh))
        head, data = rows[0], _np.array(rows[1:], dtype=float)
        if head[0] != "time" or any(h not in names for h in head[1:]):
            raise ParameterError("--input", args.input, "must be a CSV with a 'time' column and FMU input columns")
        inp = _np.array([tuple(r) for r in data], dtype=[(h, "f8") for h in head])
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    prog = Progress(args.quiet, "simulate")
    res = simulate_fmu(args.fmu, start_values=start, input=inp, stop_time=args.stop_time,
                       output_interval=args.step, step_size=args.step, output=outputs,
                       step_finished=(lambda t, rec: (prog(f"t = {t:.4g}"), True)[1]) if prog.on else None)
    prog.done()
    os.makedirs(args.out, exist_ok=True)
    from .atomic import write_text
    cols = res.dtype.names
    lines = [",".join(cols)] + [",".join(repr(float(r[c])) for c in cols) for r in res]
    write_text(os.path.join(args.out, "simulation.csv"), "\n".join(lines) + "\n")
    if not args.no_plot:
        from .plotting import _plt, save
        plt = _plt()
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
        a1.plot(res["time"], res["x"], lw=0.8)
        a1.axhline(1, color="0.5", lw=0.5, ls=":")
        a1.axhline(-1, color="0.5", lw=0.5, ls=":")
        a1.set_ylabel("x~")
        a2.step(res["time"], res["contact"], where="post", lw=0.8)
        a2.set_ylabel("contact")
        a2.set_xlabel("time")
        save(fig, os.path.join(args.out, "simulation.png"))
    _say(args, f"{len(res)} samples; wrote {args.out}/simulation.csv" + ("" if args.no_plot else ", simulation.png"))
    return 0


# -- run: the main job --------------------------------------------------------------------------
def cmd_run(args):
    import numpy as np
    from .atomic import write_text
    from .frf import frequency_response, solutions_at
    from .plotting import frf_figure, save, _plt
    params = params_from_args(args)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    _say(args, "1/4 building the FMU")
    fmu, problems = _fmu_build()(args.out, validate=True, quiet=True)
    _say(args, f"    {fmu} (fmpy validate: {'no problems' if not problems else problems})")
    _say(args, f"2/4 frequency response {args.omega_min}-{args.omega_max} with stability")
    prog = Progress(args.quiet, "frf")
    br = frequency_response(params, args.omega_min, args.omega_max,
                            progress=lambda w, n: prog(f"omega = {w:.4f}, {n} points"))
    prog.done()
    br.to_json(os.path.join(args.out, "branch.json"))
    br.to_csv(os.path.join(args.out, "branch.csv"))
    _say(args, f"    {len(br.points)} points, {len(br.events)} landmarks in {br.stats['time_total_s']:.2f} s")
    _say(args, f"3/4 FMU runs at omega = {args.omega}: from the HBM initialiser and from rest")
    from fmpy import simulate_fmu
    T = 2 * np.pi / args.omega
    stop = args.periods * T
    pset = {k: v for k, v in params.to_dict().items() if not isinstance(v, list) and k != "Tp"}
    runs = {}
    for name, init in (("hbm", "hbm"), ("rest", "rest")):
        sv = dict(pset, init=init, omega=args.omega, Tp=params.Tp)
        r = simulate_fmu(str(fmu), start_values=sv, stop_time=stop, output_interval=T / 100, step_size=T / 100,
                         output=["x", "v", "dte", "mesh_force", "contact", "impacts"])
        runs[name] = r
        cols = r.dtype.names
        write_text(os.path.join(args.out, f"fmu_{name}.csv"),
                   "\n".join([",".join(cols)] + [",".join(repr(float(q[c])) for c in cols) for q in r]) + "\n")
    sols = solutions_at(br, args.omega)
    _say(args, "4/4 plot and summary")
    marks = [(args.omega, float(np.std(runs[n]["x"][-101:-1])), float(np.mean(runs[n]["x"][-101:-1])), mk,
              f"FMU from {'the HBM initialiser' if n == 'hbm' else 'rest'}, last period")
             for n, mk in (("hbm", "D"), ("rest", "o"))]
    fig = frf_figure(br, title=f"{args.preset}: period-one HBM (R = {br.solver['harmonics']}) and the FMU",
                     markers=marks)
    save(fig, os.path.join(args.out, "frf.png"))
    plt = _plt()
    fig, axs = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    for a, name in zip(axs, ("hbm", "rest")):
        r = runs[name]
        a.plot(r["time"] / T, r["x"], lw=0.7)
        a.set_ylabel("x~")
        a.set_title(f"FMU from {'the HBM initialiser' if name == 'hbm' else 'rest'}, omega = {args.omega}",
                    loc="left", fontsize=9)
    axs[-1].set_xlabel("mesh periods")
    save(fig, os.path.join(args.out, "fmu_runs.png"))
    # summary
    rows = ["| landmark | omega | RMS | mean |", "|---|---|---|---|"]
    rows += [f"| {e.type} | {e.omega:.6f} | {e.rms:.5g} | {e.mean:.5g} |" for e in br.events]
    sol_rows = ["| solution | RMS | mean | stable | max abs(mu) |", "|---|---|---|---|---|"]
    sol_rows += [f"| {i} | {s.rms:.6g} | {s.mean:.6g} | {s.stable} | {np.max(np.abs(s.multipliers)):.4g} |"
                 for i, s in enumerate(sols)]
    fmu_rows = ["| FMU start | RMS, last period | mean, last period | closest stable HBM RMS |", "|---|---|---|---|"]
    for name in ("hbm", "rest"):
        x = runs[name]["x"][-101:-1]
        st = [s.rms for s in sols if s.stable]
        near = min(st, key=lambda v: abs(v - np.std(x))) if st else float("nan")
        fmu_rows.append(f"| {name} | {np.std(x):.6g} | {np.mean(x):.6g} | {near:.6g} |")
    text = "\n".join([f"# hbm-core run: {args.preset}", "",
                       f"Frequency response {args.omega_min}-{args.omega_max}: {len(br.points)} points, "
                       f"{br.stats['time_total_s']:.2f} s ({br.message}).", "", *rows, "",
                       f"## Period-one solutions at omega = {args.omega}", "", *sol_rows, "",
                       f"## FMU ({args.periods} mesh periods, step T/100; RMS from 100 samples)", "", *fmu_rows, "",
                       f"Total {time.perf_counter() - t0:.1f} s. Files: HypoidGearPair.fmu, branch.json, branch.csv, "
                       "frf.png, fmu_runs.png, fmu_hbm.csv, fmu_rest.csv, summary.md", ""])
    write_text(os.path.join(args.out, "summary.md"), text)
    _say(args, text)
    return 0 if br.success and not problems else 1


# -- bifurcation ----------------------------------------------------------------------------------
def cmd_bifurcation(args):
    import numpy as np
    from .atomic import write_text
    from .bifurcation import diagram
    from .frf import frequency_response
    params = params_from_args(args)
    if args.points < 2:
        raise ParameterError("--points", args.points, "must be >= 2")
    if not (0 < args.omega_min < args.omega_max) or not np.isfinite(args.omega_max):
        raise ParameterError("omega range", (args.omega_min, args.omega_max), "needs 0 < omega-min < omega-max")
    om = np.linspace(args.omega_min, args.omega_max, args.points)
    prog = Progress(args.quiet, "bifurcation")
    br = frequency_response(params, args.omega_min, args.omega_max, period_doubling_depth=args.depth,
                            progress=lambda w, n: prog(f"HBM omega = {w:.4f}"))
    pts = diagram(params, om, samples=args.samples, max_periods=args.max_periods,
                  progress=lambda k, n, p: prog(f"{k}/{n} omega = {p.omega:.4f} ({p.direction}): {p.classification}"))
    prog.done()
    os.makedirs(args.out, exist_ok=True)
    doc = {"params": params.to_dict(), "version": __version__, "points": [p.to_dict() for p in pts],
           "branches": {"period_doubling_depth": args.depth, "branch": br.to_dict(coefficients=False)}}
    write_text(os.path.join(args.out, "bifurcation.json"), json.dumps(doc, indent=1))
    rows = ["omega,direction,period,classification,lyapunov,poincare_x"]
    rows += [f"{p.omega!r},{p.direction},{p.period},{p.classification},{p.lyapunov!r},{v!r}"
             for p in pts for v in p.poincare]
    write_text(os.path.join(args.out, "bifurcation.csv"), "\n".join(rows) + "\n")
    from .plotting import bifurcation_figure, save
    save(bifurcation_figure([p.to_dict() for p in pts], br,
                            title=f"{args.preset}: Poincare samples (time integration) and HBM branches"),
         os.path.join(args.out, "bifurcation.png"))
    counts = {}
    for p in pts:
        counts[p.classification] = counts.get(p.classification, 0) + 1
    _say(args, f"{len(pts)} sweep points ({', '.join(f'{k}: {v}' for k, v in sorted(counts.items()))}); "
               f"wrote {args.out}/bifurcation.json, bifurcation.csv, bifurcation.png")
    return 0


# -- study --------------------------------------------------------------------------------------
def cmd_study(args):
    from . import studies
    names = list(studies.STUDIES) if args.name == "all" else [args.name]
    ex, close = studies.make_executor(args.workers, args.dask_scheduler)
    prog = Progress(args.quiet, f"study {args.name}")
    t0 = time.perf_counter()
    try:
        results = studies.run_many(names, args.out, ex, harmonics=args.harmonics, resume=not args.no_resume,
                                   progress=lambda k, n, label: prog(f"{k}/{n} curves ({label})"),
                                   subdirs=args.name == "all")
    finally:
        close()
        prog.done()
    failed = 0
    for res in results:
        n = res.study.name
        where = os.path.join(args.out, n) if args.name == "all" else args.out
        _say(args, f"{n}: {len(res.curves)} curves; wrote {where}/{n}.json, {n}.png and a CSV per curve")
        for c in res.failed:
            failed += 1
            print(f"hbm-core: curve {c['label']} ({c['changes']}) {c['status']}: {c['error']}", file=sys.stderr)
    _say(args, f"{time.perf_counter() - t0:.1f} s")
    return 0 if not failed else 1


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
    f.add_argument("--ds-max", type=float, default=0.15, help="largest continuation step (arclength)")
    f.add_argument("--dp-max", type=float, default=0.02,
                   help="largest frequency step (default 0.02: resolves super-harmonic peaks)")
    f.add_argument("--period-doubling-depth", type=int, default=0, metavar="K",
                   help="switch at every period doubling onto the period-2 branch, and so on to period 2^K")
    f.add_argument("--out", required=True, metavar="DIR")
    f.add_argument("--plot", action="store_true", help="also write DIR/frf.png")
    f.add_argument("--omega-n", type=float, default=None, metavar="RAD_PER_S",
                   help="natural frequency omega_n: adds a mesh-frequency axis in Hz to the plot")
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

    r = sub.add_parser("run", help="the main job: build the FMU, baseline FRF with stability, FMU runs, plot, summary",
                       description="Builds the FMU, computes the frequency response with stability, runs the FMU "
                       "from its HBM initialiser and from rest, and writes the plot and a summary table to DIR.")
    _param_options(r)
    r.add_argument("--out", default="out", metavar="DIR", help="output folder (default: out)")
    r.add_argument("--omega-min", type=_positive_float("--omega-min"), default=0.2)
    r.add_argument("--omega-max", type=_positive_float("--omega-max"), default=2.5)
    r.add_argument("--omega", type=_positive_float("--omega"), default=0.6,
                   help="frequency of the FMU runs (default 0.6, in the multi-valued range)")
    r.add_argument("--periods", type=int, default=150, help="mesh periods of each FMU run")
    _common(r)
    r.set_defaults(func=cmd_run)

    b = sub.add_parser("build-fmu", help="build and validate the HypoidGearPair FMU",
                       description="Builds DIR/HypoidGearPair.fmu (pythonfmu, hbm_core bundled), adds units, "
                       "validates it with fmpy.")
    b.add_argument("--out", default="dist", metavar="DIR")
    _common(b)
    b.set_defaults(func=cmd_build_fmu)

    m = sub.add_parser("simulate", help="run an FMU through fmpy and write CSV (and a plot)",
                       description="Simulates an FMU with fmpy: start values, an input CSV, stop time and step.")
    m.add_argument("fmu", metavar="FMU.fmu")
    m.add_argument("--start", metavar="NAME=VALUE", action="append", default=[], help="start value (repeatable)")
    m.add_argument("--input", metavar="CSV", help="input signals: a 'time' column and FMU input columns")
    m.add_argument("--stop-time", type=float, default=100.0)
    m.add_argument("--step", type=float, default=0.05, help="communication step")
    m.add_argument("--out", required=True, metavar="DIR")
    m.add_argument("--no-plot", action="store_true", help="write the CSV only")
    _common(m)
    m.set_defaults(func=cmd_simulate)

    d = sub.add_parser("bifurcation", help="bifurcation diagram: Poincare samples of time-integration sweeps "
                       "over the HBM period-one and period-n branches",
                       description="Up and down time-integration sweeps sampled once per mesh period, "
                       "classified (period-n, chaotic by the largest Lyapunov exponent, non-periodic), drawn over "
                       "the HBM branches with period doubling switched to the given depth.")
    _param_options(d)
    d.add_argument("--omega-min", type=_positive_float("--omega-min"), default=0.2)
    d.add_argument("--omega-max", type=_positive_float("--omega-max"), default=2.5)
    d.add_argument("--points", type=int, default=116, help="frequencies per sweep")
    d.add_argument("--depth", type=int, default=2, help="period-doubling depth of the HBM branches (2: period 4)")
    d.add_argument("--samples", type=int, default=64, help="Poincare samples of non-periodic motion")
    d.add_argument("--max-periods", type=int, default=3000)
    d.add_argument("--out", required=True, metavar="DIR")
    _common(d)
    d.set_defaults(func=cmd_bifurcation)

    y = sub.add_parser("study", help="the paper's studies fig3..fig7 (HBM branches, Fig. 3 with sweeps)",
                       description="Runs one of the paper's studies: fig3 (baseline HBM vs time integration), "
                       "fig4 (lambda variation), fig5 (lambda asymmetry r_p = r_g), fig6 (stiffness variation), "
                       "fig7 (stiffness asymmetry r_k). Curves finished by an earlier run in DIR are reused.")
    y.add_argument("name", choices=("fig3", "fig4", "fig5", "fig6", "fig7", "all"),
                   help="a study, or 'all' (each into DIR/<name>)")
    y.add_argument("--out", required=True, metavar="DIR")
    y.add_argument("--workers", type=int, default=1, help="local processes (default 1: serial)")
    y.add_argument("--dask-scheduler", metavar="ADDRESS", help="run the curves on a Dask cluster (tcp://host:port)")
    y.add_argument("--harmonics", "-R", type=int, default=None)
    y.add_argument("--no-resume", action="store_true", help="recompute curves already in DIR/curves")
    _common(y)
    y.set_defaults(func=cmd_study)
    return p


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        if getattr(args, "harmonics", 0) is None and args.command != "study":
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
    except (KeyboardInterrupt, SystemError) as e:
        if not is_interrupt(e):
            raise
        print("hbm-core: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
