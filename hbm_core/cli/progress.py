"""Progress on stderr (a line that keeps its clock running, with the first-run compile notice)."""

from __future__ import annotations

import contextlib
import sys
import threading
import time


class Progress:
    """A one-line progress indicator on stderr, only when stderr is a terminal and not --quiet.

    The line is redrawn every second with the elapsed time even when no new text arrives (a long
    compilation or the stability of a long branch), so the command never looks stalled. Where the
    command knows how much there is to do, it passes ``done`` of ``total`` (sweep points, curves, mesh
    periods) and the line adds an estimate of the time left (:meth:`eta`).
    """

    active = []   # started and not done (the compile notice writes into the newest one)

    def __init__(self, quiet: bool, label: str, tick: float = 1.0, clock=time.perf_counter):
        self.on = (not quiet) and sys.stderr.isatty()
        self.label = label
        self.clock = clock
        self.t0 = clock()
        self.text, self.note = "", ""
        self._count = None   # (t, done) where the count started, (t, done, total) of the latest count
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
            eta = self.eta()
            eta = f", {_duration(eta)} left" if eta is not None else ""
            sys.stderr.write(f"\r[{self.label}] {text} ({self.clock() - self.t0:.1f} s{eta})\x1b[K")
            sys.stderr.flush()
            self._wrote = True

    def __call__(self, text: str, done=None, total=None):
        """New text; with ``done`` of ``total`` units (total known) the count behind the time estimate."""
        self.text = text
        if done is not None and total:
            self.count(done, total)
        self._draw()

    def count(self, done: float, total: float):
        """``done`` of ``total`` units finished. The rate is measured from where the count started: the
        first count (0 when a command announces its total before the work) or, if the first count
        already has work done, the start of the line; a count that goes back or a new total starts it
        again."""
        now = self.clock()
        c = self._count
        if c is None or total != c[1][2] or done < c[1][1]:
            start = (now, float(done)) if done == 0 or c is not None else (self.t0, 0.0)
        else:
            start = c[0]
        self._count = (start, (now, float(done), float(total)))

    def eta(self):
        """Seconds left by the rate so far (the latest count's estimate, counted down since), or None
        while there is no rate: no total, or nothing done since the count started."""
        if self._count is None:
            return None
        (t_s, d_s), (t, d, total) = self._count
        if d <= d_s or t <= t_s:
            return None
        left = (t - t_s) / (d - d_s) * max(total - d, 0.0)
        return max(left - (self.clock() - t), 0.0)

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


def _duration(seconds: float) -> str:
    """A time estimate as a user reads it: '8 s', '2 min 10 s', '1 h 05 min'."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


@contextlib.contextmanager
def _compile_notice(quiet: bool):
    """One line on stderr when the first kernel compiles (a fresh install: numba compiles once and caches
    on disk), and on a terminal the kernel being compiled in the progress line."""
    from ..common.jit import CompileWatch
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
