"""Optional numba acceleration of the time-domain kernel.

The kernel is plain Python written for numba's nopython mode. With numba
installed (extra ``fast``) it is compiled once (and cached on disk); without it,
or with ``HBM_CORE_NO_JIT=1``, the same source runs as Python: identical
results, slower. The equation of motion itself (``model.forces``) is compiled
from the one definition in model.py, not rewritten.
"""

from __future__ import annotations

import os

try:
    if os.environ.get("HBM_CORE_NO_JIT", "") not in ("", "0"):
        raise ImportError
    import numba as _numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised with HBM_CORE_NO_JIT=1
    _numba = None
    HAVE_NUMBA = False


def jit(fn):
    """numba.njit(cache=True) when numba is available, else the function itself."""
    if not HAVE_NUMBA:
        return fn
    try:
        return _numba.njit(cache=True)(fn)
    except Exception:  # pragma: no cover - unusual numba installs (read-only cache dir etc.)
        return _numba.njit(cache=False)(fn)
