"""Optional numba acceleration of the compiled kernels (AFT evaluation, crossing location, integrator).

The kernels are plain Python written for numba's nopython mode. numba is a dependency of
hbm-core: it compiles each kernel on first use and caches the machine code on disk
(``__pycache__`` next to the source, or ``NUMBA_CACHE_DIR``), so only the first run after an
install or an update compiles (about 35 s for a frequency response on the idle 2-core machine; benchmarks/bench_startup.py).
Without numba, or with ``HBM_CORE_NO_JIT=1``, the same source runs as Python: identical results,
slower. The equation of motion itself (``model.forces``) is compiled from the one definition in
model.py, not rewritten.

:class:`CompileWatch` reports compilations as they happen (numba's event API signals only cache
misses), for the command line's "compiling the numerical kernels once" notice.
"""

from __future__ import annotations

import os
import time

try:
    if os.environ.get("HBM_CORE_NO_JIT", "") not in ("", "0"):
        raise ImportError
    import numba as _numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised with HBM_CORE_NO_JIT=1
    _numba = None
    HAVE_NUMBA = False


def jit(fn, fastmath=False):
    """numba.njit(cache=True) when numba is available, else the function itself. ``fastmath``: numba's
    flags (e.g. ``{"reassoc"}``: sums may be reordered, so that a reduction loop vectorises)."""
    if not HAVE_NUMBA:
        return fn
    try:
        return _numba.njit(cache=True, fastmath=fastmath)(fn)
    except Exception:  # pragma: no cover - unusual numba installs (read-only cache dir etc.)
        return _numba.njit(cache=False, fastmath=fastmath)(fn)


class CompileWatch:
    """Context manager that calls ``on_start(name)`` when numba starts compiling a kernel called from
    Python (not the functions compiled inside it) and ``on_end(name, seconds)`` when it is done.
    Loading a kernel from numba's disk cache is not a compilation and is not reported. ``count`` and
    ``seconds`` total the compilations seen. A no-op without numba."""

    def __init__(self, on_start=None, on_end=None):
        self.on_start, self.on_end = on_start, on_end
        self.count, self.seconds = 0, 0.0
        self._depth, self._t0, self._listener = 0, 0.0, None

    def __enter__(self):
        if HAVE_NUMBA:
            from numba.core import event

            watch = self

            class _Listener(event.Listener):
                def on_start(self, ev):
                    watch._depth += 1
                    if watch._depth == 1:
                        watch._t0 = time.perf_counter()
                        if watch.on_start:
                            watch.on_start(_name(ev))

                def on_end(self, ev):
                    watch._depth -= 1
                    if watch._depth == 0:
                        dt = time.perf_counter() - watch._t0
                        watch.count += 1
                        watch.seconds += dt
                        if watch.on_end:
                            watch.on_end(_name(ev), dt)

            self._listener = _Listener()
            event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc):
        if self._listener is not None:
            from numba.core import event
            event.unregister("numba:compile", self._listener)
            self._listener = None
        return False


def _name(ev) -> str:
    try:
        fn = ev.data["dispatcher"].py_func
        return f"{fn.__module__.rpartition('.')[2]}.{fn.__qualname__}"
    except Exception:  # pragma: no cover - a numba with other event data
        return "kernel"
