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
from typing import TYPE_CHECKING

__version__ = "0.1.0"

from .common.errors import ParameterError  # noqa: E402 - no third-party imports

# public name -> module that defines it (the layers: see each subpackage's docstring, CONTRIBUTING.md)
_LAZY = {
    "Params": "model.params", "baseline": "model.params", "load_toml": "model.params",
    "save_toml": "model.params", "preset": "model.params",
    "PhysicalParams": "model.physical", "Scales": "model.physical", "dimensionless": "model.physical",
    "Model": "model.equation",
    "HBMProblem": "hbm.problem", "newton": "hbm.problem", "NewtonResult": "hbm.problem",
    "ContinuationSettings": "analysis.continuation", "continuation": "analysis.continuation",
    "frequency_response": "frf.response", "solutions_at": "frf.response", "problem_for": "frf.response",
    "Branch": "results.branch", "BranchPoint": "results.branch", "Event": "results.branch",
    "Integrator": "timedomain.integrator", "Profile": "timedomain.integrator", "integrate": "timedomain.integrator",
    "AdvanceResult": "timedomain.integrator",
    "sweep": "timedomain.sweeps", "SweepPoint": "timedomain.sweeps",
    "GearPair": "model.physical", "load_gear_pair": "model.physical", "gear_pair_preset": "model.physical",
    "time_history": "frf.nvh", "order_amplitudes": "frf.nvh", "branch_columns": "frf.nvh",
    "run_up": "timedomain.runup",
    "MeshTable": "model.meshdata", "MeshFit": "model.meshdata", "read_mesh_table": "model.meshdata",
    "fit_mesh_data": "model.meshdata", "mesh_data_example": "model.meshdata", "MeshByTorque": "model.meshdata",
    "rpm_torque_map": "studies.maps", "TorqueMap": "studies.maps",
}

__all__ = ["ParameterError", *_LAZY, "__version__"]
_PUBLIC = frozenset(__all__)


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'hbm_core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value   # later look-ups skip __getattr__
    return value


def __dir__():
    # only the public names: not the helpers of this module (annotations, importlib, ...) nor the
    # subpackages that importing a name binds here (they stay importable as hbm_core.frf, ...)
    return sorted(_PUBLIC)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from .results.branch import Branch, BranchPoint, Event
    from .analysis.continuation import ContinuationSettings, continuation
    from .frf.response import frequency_response, problem_for, solutions_at
    from .hbm.problem import HBMProblem, NewtonResult, newton
    from .model.physical import PhysicalParams, Scales, dimensionless
    from .model.equation import Model
    from .model.params import Params, baseline, load_toml, preset, save_toml
    from .timedomain.integrator import AdvanceResult, Integrator, Profile, integrate
    from .timedomain.sweeps import SweepPoint, sweep
    from .frf.nvh import branch_columns, order_amplitudes, time_history
    from .model.physical import GearPair, gear_pair_preset, load_gear_pair
    from .timedomain.runup import run_up
    from .model.meshdata import MeshByTorque, MeshFit, MeshTable, fit_mesh_data, mesh_data_example, read_mesh_table
    from .studies.maps import TorqueMap, rpm_torque_map
