"""hbm-core: nonlinear dynamics of right-angle (hypoid, spiral bevel) gear pairs.

Eq. (31a) of Yang & Lim (2011, Nonlinear Dynamics): backlash, time-varying
and asymmetric drive/coast mesh stiffness, damping and rotation radii; solved
by multi-term harmonic balance with AFT, pseudo-arclength continuation and
Floquet stability, checked against event-located time integration.

The names below are imported on first use (PEP 562), so ``import hbm_core``
and ``hbm-core --help`` do not load numpy, scipy and numba
(benchmarks/bench_startup.py).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING

__version__ = "0.1.0"

from .errors import ParameterError  # noqa: E402 - no third-party imports

# public name -> module that defines it
_LAZY = {
    "Params": "params", "baseline": "params", "load_toml": "params", "save_toml": "params", "preset": "params",
    "Model": "model",
    "HBMProblem": "hbm", "newton": "hbm",
    "ContinuationSettings": "continuation", "continuation": "continuation",
    "frequency_response": "frf",
    "Branch": "branch",
    "Integrator": "timedomain", "Profile": "timedomain", "integrate": "timedomain",
}

__all__ = ["ParameterError", *_LAZY, "__version__"]


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'hbm_core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value   # later look-ups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


class _Package(types.ModuleType):
    def __setattr__(self, name, value):
        # importing the submodule hbm_core.continuation binds it here; the package's name
        # ``continuation`` is the function (as it was with eager imports)
        if name == "continuation" and isinstance(value, types.ModuleType):
            value = getattr(value, "continuation")
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from .branch import Branch
    from .continuation import ContinuationSettings, continuation
    from .frf import frequency_response
    from .hbm import HBMProblem, newton
    from .model import Model
    from .params import Params, baseline, load_toml, preset, save_toml
    from .timedomain import Integrator, Profile, integrate
