"""The ``hbm-core`` command.

Exit codes: 0 success; 1 a computation that ran but did not succeed (e.g. the
continuation stalled; the partial result is still written); 2 bad input, with
one line on stderr naming the problem.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import time

from . import __version__
from .errors import ParameterError, is_interrupt


class UserError(Exception):
    """Bad input: printed as one line, exit code 2."""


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
        raise UserError(f"{self.prog}: {message}")


class Progress:
    """A one-line progress indicator on stderr, only when stderr is a terminal and not --quiet.

    The line is redrawn every second with the elapsed time even when no new text arrives (a long
    compilation or the stability of a long branch), so the command never looks stalled.
    """

    active = []   # started and not done (the compile notice writes into the newest one)

    def __init__(self, quiet: bool, label: str, tick: float = 1.0):
        self.on = (not quiet) and sys.stderr.isatty()
        self.label = label
        self.t0 = time.perf_counter()
        self.text, self.note = "", ""
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._wrote = False
        Progress.active.append(self)
        if self.on:
            threading.Thread(target=self._ticker, args=(tick,), daemon=True).start()

    def _ticker(self, tick):
        while not self._stop.wait(tick):
            self._draw()

    def _draw(self):
        if not self.on or self._stop.is_set():
            return
        with self._lock:
            text = "; ".join(t for t in (self.text, self.note) if t) or "working"
            self._wrote = True   # first: a Ctrl-C during the write must still end the line (done())
            sys.stderr.write(f"\r[{self.label}] {text} ({time.perf_counter() - self.t0:.1f} s)\x1b[K")
            sys.stderr.flush()

    def __call__(self, text: str):
        self.text = text
        self._draw()

    def set_note(self, note: str):
        self.note = note
        self._draw()

    def above(self, line: str):
        """Print a line of its own above the progress line."""
        with self._lock:
            sys.stderr.write(("\r\x1b[K" if self._wrote else "") + line + "\n")
            sys.stderr.flush()
            self._wrote = False
        self._draw()

    def say(self, args, line: str):
        """A line on stdout (unless --quiet) while the progress line stays at the bottom of the terminal."""
        if args.quiet:
            return
        with self._lock:
            if self.on and self._wrote:
                sys.stderr.write("\r\x1b[K")
                sys.stderr.flush()
                self._wrote = False
            print(line, flush=True)
        self._draw()

    def done(self):
        if self._stop.is_set():
            return
        self._stop.set()
        with self._lock:
            if self.on and self._wrote:
                sys.stderr.write("\n")
                sys.stderr.flush()
        if self in Progress.active:
            Progress.active.remove(self)

    @classmethod
    def stop_all(cls):
        for p in list(cls.active):
            p.done()


@contextlib.contextmanager
def _compile_notice(quiet: bool):
    """One line on stderr when the first kernel compiles (a fresh install: numba compiles once and caches
    on disk), and on a terminal the kernel being compiled in the progress line."""
    from ._jit import CompileWatch
    said = [False]

    def start(name):
        prog = Progress.active[-1] if Progress.active else None
        if not said[0] and not quiet:
            said[0] = True
            line = ("hbm-core: compiling the numerical kernels; this happens once (numba caches them on disk, "
                    "later runs start in about a second)")
            if prog is not None and prog.on:
                prog.above(line)
            else:
                print(line, file=sys.stderr, flush=True)
        if prog is not None:
            prog.set_note(f"compiling {name}")

    def end(name, dt):
        for prog in Progress.active:
            prog.set_note("")

    with CompileWatch(start, end) as watch:
        yield watch


def _compiled() -> float:
    """Seconds the running command has spent compiling kernels so far (0 with a warm numba cache)."""
    return _WATCH.seconds if _WATCH is not None else 0.0


def _compile_note(since: float) -> str:
    dt = _compiled() - since
    return f", {dt:.1f} s of it compiling the numerical kernels (once)" if dt > 0.05 else ""


def _plain(message: str) -> str:
    """The continuation's message in the words of a frequency response (its parameter p is omega)."""
    if message.startswith("reached p = "):
        return f"complete up to omega = {message[len('reached p = '):]}"
    return message.replace(" p = ", " omega = ")


def _csv_value(v) -> str:
    """A plain number (numpy 2's repr of its scalars is np.float64(...)), an integer without '.0', or text."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(int(v))
    if hasattr(v, "dtype") and v.dtype.kind in "iub" or isinstance(v, int):
        return str(int(v))
    return repr(float(v))


def _say(args, *msg):
    if not args.quiet:
        print(*msg)


def _fail(msg: str):
    """Why a computation did not succeed (exit 1): on stderr, also with --quiet."""
    print(f"hbm-core: {msg}", file=sys.stderr)


def _prepare_out(path: str):
    """Create the output folder before any computation (a bad --out fails at once, not after the work)
    and remove temporary files that a killed earlier run left there."""
    from .atomic import remove_stale
    if os.path.exists(path) and not os.path.isdir(path):
        raise ParameterError("--out", path, "must be a folder (a file of that name exists)")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ParameterError("--out", path, f"cannot be created ({exc.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ParameterError("--out", path, "must be a writable folder")
    _lock_out(path)
    for folder in (path, os.path.join(path, "curves")):
        remove_stale(folder)


#: the lock on this command's output folder (an open file; released when the command ends or the process dies)
_out_lock = None
LOCK_NAME = ".hbm-core.lock"


def _lock_out(path: str):
    """Only one hbm-core command writes into a folder at a time: two at once mixed their files (one run's
    summary beside the other's branch.json) or lost one silently. flock is released by the kernel when the
    process ends, also on SIGKILL, so no stale lock can block a later run."""
    global _out_lock
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return
    _unlock_out()
    fd = os.open(os.path.join(path, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        pid = os.read(fd, 32).decode(errors="replace").strip()
        os.close(fd)
        raise ParameterError("--out", path, "is in use by another hbm-core command" + (f" (pid {pid})" if pid else "")
                             + ": wait for it to finish or choose another folder") from None
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())
    _out_lock = fd


def _unlock_out():
    global _out_lock
    if _out_lock is not None:
        os.close(_out_lock)
        _out_lock = None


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


def _n(count, noun, plural=None):
    """'1 landmark', '11 landmarks'."""
    return f"{count} {noun if count == 1 else plural or noun + 's'}"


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


# -- frf ----------------------------------------------------------------------------------------
def _branch_progress(prog, what="HBM"):
    """progress(omega, n) of frequency_response, naming the branch: a count that starts again is the next
    (period-doubling) branch."""
    state = {"branch": 0, "n": 0}

    def cb(w, n):
        if n < state["n"]:
            state["branch"] += 1
        state["n"] = n
        where = "period-one branch" if state["branch"] == 0 else f"period-doubling sub-branch {state['branch']}"
        prog(f"{what} {where}: omega = {w:.4f}, {n} points")
    return cb


def _landmark_lines(br):
    """Landmarks of a branch by frequency (the JSON keeps the branch order)."""
    from .plotting import EVENT_STYLE
    return [f"  {EVENT_STYLE[e.type][1]:34s} omega = {e.omega:.6f}  RMS = {e.rms:.5f}  mean = {e.mean:.5f}"
            + ("" if e.located else "  (not located: interpolated)")
            for e in sorted(br.events, key=lambda e: e.omega)]


def cmd_frf(args):
    from .continuation import ContinuationSettings
    from .frf import frequency_response
    from . import checks
    params = params_from_args(args)
    if args.omega_n is not None:
        checks.real("--omega-n", args.omega_n, 0.0, lo_open=True)
        if not args.plot:
            raise ParameterError("--omega-n", args.omega_n, "labels the plot's Hz axis only: give --plot too")
    checks.integer("--period-doubling-depth", args.period_doubling_depth, 0, 4)
    settings = ContinuationSettings(ds_max=args.ds_max, dp_max=args.dp_max)
    _prepare_out(args.out)
    prog = Progress(args.quiet, "frf")
    t0, c0 = time.perf_counter(), _compiled()
    br = frequency_response(params, args.omega_min, args.omega_max, harmonics=args.harmonics,
                            n_samples=args.samples, aft=args.aft, direction=args.direction,
                            settings=settings, period_doubling_depth=args.period_doubling_depth,
                            progress=_branch_progress(prog))
    wall = time.perf_counter() - t0
    prog.done()
    br.to_json(os.path.join(args.out, "branch.json"))
    br.to_csv(os.path.join(args.out, "branch.csv"))
    if args.plot:
        from .plotting import frf_figure, save
        save(frf_figure(br, title=_frf_title(params_label(args), br), omega_n=args.omega_n),
             os.path.join(args.out, "frf.png"))
    t1 = br.stats["time_total_s"]
    _say(args, f"period-one branch: {len(br.points)} points, {_n(len(br.events), 'landmark')} in {t1:.2f} s "
               f"({_plain(br.message)}{_compile_note(c0)})")
    for line in _landmark_lines(br):
        _say(args, line)
    for sb in br.subbranches:
        _say(args, f"period-{sb.period} branch from the period doubling at omega = {sb.origin['omega']:.6f}: "
                   f"{len(sb.points)} points, omega {sb.omega.min():.4f}-{sb.omega.max():.4f} ({_plain(sb.message)})")
    if br.subbranches:
        _say(args, f"{_n(len(br.subbranches), 'period-doubling sub-branch', 'period-doubling sub-branches')} in {wall - t1:.2f} s; total {wall:.2f} s")
    _say(args, f"wrote {args.out}/branch.json, branch.csv" + (", frf.png" if args.plot else ""))
    if not br.success:
        _fail(f"the frequency response did not complete: {br.message}")
    return 0 if br.success else 1


def _frf_title(preset, br, extra=""):
    periods = sorted({sb.period for sb in br.subbranches})
    what = "period-one HBM" if not periods else \
        "HBM, period one and period " + ", ".join(str(q) for q in periods) + " (period doubling)"
    return f"{preset}: {what} (R = {br.solver['harmonics']}){extra}"


# -- sweep --------------------------------------------------------------------------------------
def _grid(lo, hi, n):
    """n equally spaced frequencies, rounded to 12 digits: the nominal values (0.65, not 0.6499999999999999)
    in the files, so that a user can pick a frequency by its value."""
    import numpy as np
    return np.round(np.linspace(lo, hi, n), 12)


def cmd_sweep(args):
    import numpy as np
    from .atomic import write_text
    from .sweeps import sweep
    from . import checks
    params = params_from_args(args)
    checks.integer("--points", args.points, 1, 100_000)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo <= hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min <= omega-max")
    if (lo < hi) != (args.points > 1):
        raise ParameterError("--points", args.points, "must be >= 2 for a range (omega-min < omega-max) and 1 for "
                                                      "a single frequency (omega-min = omega-max)")
    checks.integer("--max-periods", args.max_periods, 1, checks.MAX_PERIODS)
    om = _grid(args.omega_min, args.omega_max, args.points)
    _prepare_out(args.out)
    prog = Progress(args.quiet, "sweep")
    pts = sweep(params, om, args.direction, max_periods=args.max_periods,
                progress=lambda k, n, p: prog(f"{k}/{n} omega = {p.omega:.4f} ({p.direction})"))
    prog.done()
    keys = ("omega", "direction", "mean", "rms", "rms_total", "min_x", "max_x", "period", "periods")
    doc = {"params": params.to_dict(), "points": [{k: getattr(p, k) for k in keys} | {"poincare": p.poincare}
                                                  for p in pts], "version": __version__}
    write_text(os.path.join(args.out, "sweep.json"), json.dumps(doc, indent=1))
    lines = [",".join(keys)] + [",".join(_csv_value(getattr(p, k)) for k in keys) for p in pts]
    write_text(os.path.join(args.out, "sweep.csv"), "\n".join(lines) + "\n")
    if args.plot:
        from .plotting import save, sweep_figure
        br = None
        if args.omega_min < args.omega_max:   # the HBM period-one branch under the sweep points
            from .frf import frequency_response
            prog = Progress(args.quiet, "sweep")
            br = frequency_response(params, args.omega_min, args.omega_max, progress=_branch_progress(prog))
            prog.done()
        save(sweep_figure(pts, br, title=f"{params_label(args)}: time-integration sweep ({args.direction})"
                          + (" over the HBM period-one branch" if br is not None else "")),
             os.path.join(args.out, "sweep.png"))
    _say(args, f"{len(pts)} points; wrote {args.out}/sweep.json, sweep.csv" + (", sweep.png" if args.plot else ""))
    return 0


# -- build-fmu ----------------------------------------------------------------------------------
def _fmu_build():
    try:
        from fmu_src.build import BuildError, build
    except ImportError as exc:
        raise ParameterError("build-fmu", str(exc), "needs the FMU extra: pip install 'hbm-core[fmu]'") from None

    def build_here(*a, **kw):
        try:
            return build(*a, **kw)
        except BuildError as exc:  # no C compiler, no shared libpython, not Linux: one line, exit 2
            raise UserError(f"hbm-core: error: the FMU cannot be built here: {str(exc).splitlines()[0]}") from None
    return build_here


class _BackgroundBuild:
    """`build_fmu.py --out DIR` in a second process: the build (1.4 s: pythonfmu, the C compiler, zip,
    fmpy's validation) overlaps the frequency response on a second core. ``result()`` is (path, problems)
    as fmu_src.build.build returns them, or the build's one-line error (exit 2)."""

    def __init__(self, out):
        import subprocess
        import hbm_core
        here = os.path.dirname(os.path.dirname(os.path.abspath(hbm_core.__file__)))  # this hbm_core and fmu_src
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p))
        code = "import sys; from fmu_src.build import main; sys.exit(main(sys.argv[1:]))"
        self.out = out
        self.proc = subprocess.Popen([sys.executable, "-c", code, "--out", out], env=env, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result(self):
        stdout, stderr = self.proc.communicate()
        _raise_if_signalled()
        problems = [l.strip() for l in stdout.splitlines() if l.startswith("  ")]
        if self.proc.returncode not in (0, 1) or "fmpy validate:" not in stdout:
            lines = [l for l in stderr.strip().splitlines() if l.strip()]
            why = lines[-1] if lines else f"exit code {self.proc.returncode}"
            raise UserError(f"hbm-core: error: building the FMU failed: {why.removeprefix('build_fmu.py: error: ')}")
        return os.path.join(self.out, "HypoidGearPair.fmu"), problems

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def cmd_build_fmu(args):
    path, problems = _fmu_build()(args.out, validate=True, quiet=args.quiet, ssp=args.ssp)
    return 1 if problems else 0


# -- simulate -----------------------------------------------------------------------------------
def cmd_simulate(args):
    try:
        import fmpy  # noqa: F401
    except ImportError:
        raise ParameterError("simulate", "fmpy", "needs the FMU extra: pip install 'hbm-core[fmu]'") from None
    from . import fmurun
    stop, step = fmurun.check_times(args.stop_time, args.step)
    md = fmurun.model_description(args.fmu)
    start = fmurun.start_values(md, args.start)
    inp = fmurun.read_input(args.input, md) if args.input else None
    _prepare_out(args.out)
    physical = fmurun.item_name(md, "units", start) == "physical"   # the time axis is then in s
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    integers = {v.name for v in md.modelVariables if v.type in ("Integer", "Boolean", "Enumeration")}
    prog = Progress(args.quiet, "simulate")
    res, failure = fmurun.simulate(args.fmu, start, stop, step, outputs, inp,
                                   progress=(lambda t: prog(f"t = {t:.4g} of {stop:g}")) if prog.on else None)
    prog.done()
    _raise_if_signalled()  # an FMU reports a Ctrl-C that landed inside it as a failed call
    from .atomic import write_text
    if res is not None and len(res):
        write_text(os.path.join(args.out, "simulation.csv"), _records_csv(res, integers))
    if failure and (res is None or not len(res)):
        # the FMU refused what it was given (a start value, the combination) before its first step: bad input
        raise UserError(f"hbm-core: error: the FMU did not start with these start values: {failure}")
    if failure:
        n = 0 if res is None else len(res)
        _fail(f"simulation failed: {failure}" + (f" ({n} samples up to the failure written to "
                                                 f"{args.out}/simulation.csv)" if n else ""))
        return 1
    if not args.no_plot:
        from .plotting import save, simulation_figure
        starts = ", ".join(f"{k} = {fmurun.item_name(md, k, start) or v}" for k, v in start.items())  # init = hbm
        save(simulation_figure(res, physical=physical,
                               title=f"{os.path.basename(args.fmu)}" + (f": {starts}" if starts else "")),
             os.path.join(args.out, "simulation.png"))
    _say(args, f"{len(res)} samples; wrote {args.out}/simulation.csv" + ("" if args.no_plot else ", simulation.png"))
    return 0


def _records_csv(res, integers=()) -> str:
    """A structured array of FMU results as CSV: integer variables as integers, reals as plain numbers."""
    cols = res.dtype.names
    rows = [",".join(cols)]
    for r in res:
        rows.append(",".join(str(int(r[c])) if c in integers else repr(float(r[c])) for c in cols))
    return "\n".join(rows) + "\n"


# -- run: the main job --------------------------------------------------------------------------
def cmd_run(args):
    import numpy as np
    from .atomic import write_text
    from .frf import frequency_response, solutions_at
    from .plotting import EVENT_STYLE, fmu_runs_figure, frf_figure, save
    from . import checks, fmurun
    params = params_from_args(args)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo < hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min < omega-max")
    checks.real("--omega", args.omega, lo, hi)  # the FMU runs are compared with the curve there
    checks.integer("--periods", args.periods, 1, checks.MAX_OUTPUT_SAMPLES // 100)
    if args.omega_n is not None:
        checks.real("--omega-n", args.omega_n, 0.0, lo_open=True)
    _prepare_out(args.out)
    t0 = time.perf_counter()
    _say(args, "1/4 building the FMU (in a second process, while the frequency response is computed)")
    builder = _BackgroundBuild(args.out)
    try:
        _say(args, f"2/4 frequency response {args.omega_min}-{args.omega_max} with stability")
        prog = Progress(args.quiet, "frf")
        c0 = _compiled()
        br = frequency_response(params, args.omega_min, args.omega_max, progress=_branch_progress(prog))
        prog.done()
        compiled = _compile_note(c0)
        br.to_json(os.path.join(args.out, "branch.json"))
        br.to_csv(os.path.join(args.out, "branch.csv"))
        _say(args, f"    {len(br.points)} points, {_n(len(br.events), 'landmark')} in {br.stats['time_total_s']:.2f} s"
                   f"{compiled}")
        fmu, problems = builder.result()
    finally:
        builder.stop()
    _say(args, f"    the FMU: {fmu} (fmpy validate: {'no problems' if not problems else problems})")
    _say(args, f"3/4 FMU runs at omega = {args.omega}: from the HBM initialiser and from rest")
    T = 2 * np.pi / args.omega
    stop = args.periods * T
    pset = {k: v for k, v in params.to_dict().items() if not isinstance(v, list) and k != "Tp"}
    what = {"hbm": "the HBM initialiser", "rest": "rest"}
    runs, failed = {}, {}
    unwritten = []
    for name, init in (("hbm", "hbm"), ("rest", "rest")):
        sv = dict(pset, init=init, omega=args.omega, Tp=params.Tp)
        prog = Progress(args.quiet, f"FMU from {what[name]}")
        r, failure = fmurun.simulate(str(fmu), sv, stop, T / 100,
                                     ["x", "v", "dte", "mesh_force", "contact", "impacts"],
                                     progress=(lambda t, prog=prog: prog(f"{t / T:.0f} of {args.periods} mesh "
                                                                         "periods")) if prog.on else None)
        prog.done()
        _raise_if_signalled()  # an FMU reports a Ctrl-C that landed inside it as a failed call
        if failure:
            failed[name] = failure
            _fail(f"the FMU run from {what[name]} failed: {failure}")
        if r is None or not len(r):
            # no samples: an earlier run's file of this name would pass for this run's
            stale = os.path.join(args.out, f"fmu_{name}.csv")
            if os.path.isfile(stale):
                os.remove(stale)
            unwritten.append(f"fmu_{name}.csv")
            continue
        runs[name] = r
        write_text(os.path.join(args.out, f"fmu_{name}.csv"), _records_csv(r, ("contact", "impacts")))
    sols = solutions_at(br, args.omega)
    _say(args, "4/4 plot and summary")
    last = slice(-101, -1)   # the last mesh period (100 samples)
    marks = [(args.omega, float(np.std(runs[n]["x"][last])), float(np.mean(runs[n]["x"][last])), n,
              f"FMU from {what[n]}, last period") for n in ("hbm", "rest") if n in runs and n not in failed]
    fig = frf_figure(br, title=_frf_title(params_label(args), br, " and the FMU"), markers=marks, omega_n=args.omega_n)
    save(fig, os.path.join(args.out, "frf.png"))
    save(fmu_runs_figure(runs, args.omega, title=f"{params_label(args)}: the FMU at omega = {args.omega:g}, "
                         f"{args.periods} mesh periods", failed=failed), os.path.join(args.out, "fmu_runs.png"))
    # summary: landmarks by frequency, fixed precision
    rows = ["| landmark | omega | RMS | mean |", "|---|---|---|---|"]
    rows += [f"| {EVENT_STYLE[e.type][2]} | {e.omega:.6f} | {e.rms:.5f} | {e.mean:.5f} |"
             for e in sorted(br.events, key=lambda e: e.omega)]
    sol_rows = ["| solution | RMS | mean | stable | max abs(mu) |", "|---|---|---|---|---|"]
    sol_rows += [f"| {i} | {s.rms:.5f} | {s.mean:.5f} | {'yes' if s.stable else 'no'} | "
                 f"{np.max(np.abs(s.multipliers)):.4f} |" for i, s in enumerate(sols)]
    if not sols:
        sol_rows.append("| none found | | | | |")
    fmu_rows = ["| FMU start | RMS, last period | mean, last period | closest stable HBM RMS |", "|---|---|---|---|"]
    for name in ("hbm", "rest"):
        if name in failed:
            fmu_rows.append(f"| {name} | failed: {failed[name].replace('|', '/')} | | |")
            continue
        x = runs[name]["x"][last]
        st = [s.rms for s in sols if s.stable]
        near = f"{min(st, key=lambda v: abs(v - np.std(x))):.5f}" if st else "none stable"
        fmu_rows.append(f"| {name} | {np.std(x):.5f} | {np.mean(x):.5f} | {near} |")
    unit = "" if not args.omega_n else f" (mesh frequency {args.omega_n * args.omega / (2 * np.pi):.4g} Hz)"
    files = ["HypoidGearPair.fmu", "branch.json", "branch.csv", "frf.png", "fmu_runs.png",
             *(f"fmu_{n}.csv" for n in ("hbm", "rest") if f"fmu_{n}.csv" not in unwritten), "summary.md"]
    text = "\n".join([f"# hbm-core run: {params_label(args)}", "",
                       f"Frequency response {args.omega_min}-{args.omega_max}: {len(br.points)} points, "
                       f"{br.stats['time_total_s']:.2f} s{compiled}; {_plain(br.message)}.", "",
                       "Landmarks, by frequency (RMS of x - mean, and mean, of the solution there):", "",
                       *rows, "",
                       f"## Period-one solutions at omega = {args.omega}{unit}", "", *sol_rows, "",
                       "Stable: every Floquet multiplier mu inside the unit circle.", "",
                       f"## FMU ({args.periods} mesh periods, step T/100; RMS from 100 samples)", "", *fmu_rows, "",
                       f"Total {time.perf_counter() - t0:.1f} s. Files: {', '.join(files)}"
                       + (f" (not written: {', '.join(unwritten)}: no samples)" if unwritten else "")
                       + ". branch.json holds every parameter.", ""])
    write_text(os.path.join(args.out, "summary.md"), text)
    _say(args, text)
    if not br.success:
        _fail(f"the frequency response did not complete: {br.message}")
    return 0 if br.success and not problems and not failed else 1


# -- bifurcation ----------------------------------------------------------------------------------
def cmd_bifurcation(args):
    import numpy as np
    from .atomic import write_text
    from .bifurcation import diagram
    from .frf import frequency_response
    from . import checks
    params = params_from_args(args)
    checks.integer("--points", args.points, 2, 100_000)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo < hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min < omega-max")
    checks.integer("--depth", args.depth, 0, 4)
    checks.integer("--samples", args.samples, 1, 100_000)
    checks.integer("--max-periods", args.max_periods, 1, checks.MAX_PERIODS)
    _prepare_out(args.out)
    om = _grid(args.omega_min, args.omega_max, args.points)
    prog = Progress(args.quiet, "bifurcation")
    br = frequency_response(params, args.omega_min, args.omega_max, period_doubling_depth=args.depth,
                            progress=_branch_progress(prog))
    pts = diagram(params, om, samples=args.samples, max_periods=args.max_periods,
                  progress=lambda k, n, p: prog(f"time integration {k}/{n}: omega = {p.omega:.4f} ({p.direction} "
                                                f"sweep), {p.classification}"))
    prog.done()
    doc = {"params": params.to_dict(), "version": __version__, "points": [p.to_dict() for p in pts],
           "branches": {"period_doubling_depth": args.depth, "branch": br.to_dict(coefficients=False)}}
    write_text(os.path.join(args.out, "bifurcation.json"), json.dumps(doc, indent=1))
    rows = ["omega,direction,period,classification,lyapunov,poincare_x"]
    rows += [",".join([_csv_value(p.omega), p.direction, str(int(p.period)), p.classification,
                       _csv_value(p.lyapunov), _csv_value(v)]) for p in pts for v in p.poincare]
    write_text(os.path.join(args.out, "bifurcation.csv"), "\n".join(rows) + "\n")
    from .plotting import bifurcation_figure, save
    periods = [str(q) for q in sorted({b.period for b in br.all_branches()})]   # each period once
    periods = " and ".join([", ".join(periods[:-1]), periods[-1]] if len(periods) > 1 else periods)
    save(bifurcation_figure([p.to_dict() for p in pts], br,
                            title=f"{params_label(args)}: Poincare samples of time-integration sweeps over the HBM "
                                  f"period {periods} branch{'es' if len(br.all_branches()) > 1 else ''}"),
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
    from . import checks
    names = list(studies.STUDIES) if args.name == "all" else [args.name]
    if args.harmonics is not None:
        checks.integer("--harmonics", args.harmonics, 1, checks.MAX_HARMONICS)
    if args.dask_scheduler and args.workers > 1:
        raise ParameterError("--workers", args.workers, "is for local processes: with --dask-scheduler the "
                                                        "cluster's workers compute (leave --workers out)")
    _prepare_out(args.out)
    ex, close = studies.make_executor(args.workers, args.dask_scheduler)
    prog = Progress(args.quiet, f"study {args.name}")
    prog("computing the curves" + (f" on {args.workers} processes" if args.workers > 1 else ""))
    t0 = time.perf_counter()

    def progress(k, n, label):
        prog(f"{k}/{n} curves done (last: {label})")
        prog.say(args, f"  {k}/{n} {label} ({time.perf_counter() - t0:.1f} s)")
    try:
        results = studies.run_many(names, args.out, ex, harmonics=args.harmonics, resume=not args.no_resume,
                                   progress=progress, subdirs=args.name == "all")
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
    _say(args, f"{sum(len(r.curves) for r in results)} curves in {time.perf_counter() - t0:.1f} s")
    return 0 if not failed else 1


# -- parser -------------------------------------------------------------------------------------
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
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    f.add_argument("--plot", action="store_true", help="also write DIR/frf.png")
    _omega_n_option(f, needs=" (with --plot)")
    _common(f)
    f.set_defaults(func=cmd_frf, compiles=True)

    s = sub.add_parser("sweep", help="time-integration frequency sweep (steady state, period detection)",
                       description="Up/down sweeps by event-located time integration, carrying the state "
                       "from one frequency to the next.")
    _param_options(s)
    _range_options(s, required=True)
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
    _omega_n_option(r)
    _common(r)
    r.set_defaults(func=cmd_run, compiles=True)

    b = sub.add_parser("build-fmu", help="build and validate the HypoidGearPair FMU",
                       description="Builds DIR/HypoidGearPair.fmu (pythonfmu, hbm_core bundled), adds units, "
                       "validates it with fmpy.")
    b.add_argument("--out", default="dist", metavar="DIR", help="output folder (created if needed)")
    b.add_argument("--ssp", action="store_true", help="also write DIR/HypoidGearPair.ssp (SSP 1.0: the FMU and a "
                   "parameter set that starts it on the HBM orbit, in physical units)")
    _common(b)
    b.set_defaults(func=cmd_build_fmu)

    m = sub.add_parser("simulate", help="run an FMU through fmpy and write CSV (and a plot)",
                       description="Simulates an FMU with fmpy: start values, an input CSV, stop time and step.")
    m.add_argument("fmu", metavar="FMU.fmu", help="the FMU file, e.g. out/HypoidGearPair.fmu")
    m.add_argument("--start", metavar="NAME=VALUE", action="append", default=[],
                   help="start value of an FMU variable, e.g. --start init=hbm --start omega=0.6 (repeatable)")
    m.add_argument("--input", metavar="CSV", help="input signals: a 'time' column and FMU input columns")
    m.add_argument("--stop-time", type=float, default=100.0, metavar="T",
                   help="end of the simulation, in the FMU's time unit (dimensionless unless units = physical)")
    m.add_argument("--step", type=float, default=0.05, metavar="H",
                   help="communication step (and output interval), same unit")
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
    y.add_argument("--no-resume", action="store_true", help="recompute curves already in DIR/curves")
    _common(y)
    y.set_defaults(func=cmd_study, compiles=True)
    return p


def _run_command(args):
    """The command, with the notice of a first-run compilation; no progress line outlives it."""
    global _WATCH
    notice = _compile_notice(args.quiet) if getattr(args, "compiles", False) else contextlib.nullcontext()
    try:
        with notice as _WATCH:
            return args.func(args)
    finally:
        _WATCH = None
        Progress.stop_all()


_WATCH = None   # the CompileWatch of the running command (None outside one)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every interrupt path (no partial file, finished curves kept)
    applies; reported as "terminated", exit 143."""


_signalled = []  # the signals received during this command


def _on_signal(signum, frame):
    _signalled.append(signum)
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _install_signals() -> dict:
    """Ctrl-C and SIGTERM raise in the main thread and are remembered: an interrupt that surfaces as
    another error (an FMU that returns Fatal when it lands inside it, numba's SystemError) is still
    reported as the interruption it was. Returns the previous handlers. An ignored SIGINT (a
    background job) stays ignored."""
    old = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            prev = signal.getsignal(sig)
            if prev in (signal.default_int_handler, signal.SIG_DFL):
                old[sig] = prev
                signal.signal(sig, _on_signal)
    except ValueError:  # not the main thread (main() called from a worker)
        pass
    return old


def _raise_if_signalled():
    if _signalled:
        raise Terminated() if _signalled[-1] == signal.SIGTERM else KeyboardInterrupt()


def _interrupted(exc) -> int:
    """Exit code 130 (SIGINT) or 143 (SIGTERM) if exc is, or was caused by, an interruption; else 0."""
    if _signalled or is_interrupt(exc):
        term = (_signalled and _signalled[-1] == signal.SIGTERM) or isinstance(exc, Terminated)
        print("hbm-core: terminated (SIGTERM)" if term else "hbm-core: interrupted", file=sys.stderr)
        return 143 if term else 130
    return 0


def main(argv=None):
    parser = build_parser()
    _signalled.clear()
    old_handlers = _install_signals()
    old_hook = sys.unraisablehook

    def quiet_interrupts(u):  # an interrupt raised where Python can only print it (a ctypes callback of
        if not (u.exc_type and issubclass(u.exc_type, KeyboardInterrupt) and _signalled):  # numba's compiler)
            old_hook(u)
    sys.unraisablehook = quiet_interrupts
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        if getattr(args, "harmonics", 0) is None and args.command != "study":
            args.harmonics = DEFAULT_R
        code = _run_command(args)
        # a signal whose exception was swallowed (raised in a ctypes callback of numba's compiler: "Exception
        # ignored on calling ctypes callback function") still ends the command as an interruption
        return _interrupted(None) if _signalled else code
    except UserError as e:
        print(str(e), file=sys.stderr)
        return 2
    except ParameterError as e:
        return _interrupted(e) or _error_line(e)
    except OSError as e:
        code = _interrupted(e)
        if code:
            return code
        where = f"{e.filename}: " if e.filename else ""
        print(f"hbm-core: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except BaseException as e:
        code = _interrupted(e)
        if code:
            return code
        raise
    finally:
        sys.unraisablehook = old_hook
        _unlock_out()
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)


def _error_line(e) -> int:
    print(f"hbm-core: error: {e}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
