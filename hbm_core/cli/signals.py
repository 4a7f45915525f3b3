"""Ctrl-C and SIGTERM: raised in the main thread, remembered, reported as exit 130 / 143."""

from __future__ import annotations

import os
import signal
import sys
import threading

from ..common.errors import is_interrupt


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


#: set by the console entry (hbm_core.cli.console), never by main() called inside another program: only the
#: command's own process may be ended by exit_promptly
CONSOLE = []
#: seconds a command may still take to exit after it stopped its worker pool on an interrupt or error
EXIT_GRACE_S = 15.0


def exit_promptly(exc):
    """After a worker pool was stopped on ``exc`` (an interrupt, or an error): the command's process ends within
    EXIT_GRACE_S s even if the pool's threads hang at interpreter exit (concurrent.futures joins its manager
    thread there, with no timeout, and a killed worker can leave it waiting). A daemon timer; it does nothing in
    a normal exit, which comes first, nor where main() runs inside another program."""
    if not CONSOLE:
        return
    code = 143 if isinstance(exc, Terminated) else 130 if is_interrupt(exc) or _signalled else 1

    def _end():
        for f in (sys.stdout, sys.stderr):
            try:
                f.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    t = threading.Timer(EXIT_GRACE_S, _end)
    t.daemon = True
    t.start()
