"""The public surface: what ``hbm_core`` exports, and ParameterError for bad input to every public function.

Each public function is called with a wrong type, a wrong shape, NaN and a value out of range, and must
raise :class:`hbm_core.ParameterError` (never a raw TypeError, numpy's "truth value is ambiguous", ...).
"""

from __future__ import annotations

import functools
import math
import subprocess
import sys

import numpy as np
import pytest

import hbm_core as hc

NAN = float("nan")


def test_dir_lists_only_public_names():
    names = dir(hc)
    assert names == sorted(hc.__all__)
    for private in ("annotations", "importlib", "TYPE_CHECKING", "sys", "types", "frf", "model"):
        assert private not in names, private


def test_the_names_the_tutorial_uses_are_exported():
    for name in ("frequency_response", "solutions_at", "problem_for", "sweep", "integrate", "Profile",
                 "Branch", "AdvanceResult", "dimensionless", "PhysicalParams", "Scales", "ParameterError"):
        assert name in hc.__all__ and getattr(hc, name) is not None, name


def test_import_stays_lazy():
    code = "import sys, hbm_core; dir(hbm_core); print('numpy' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "False", r.stderr


def test_time_domain_results_have_scipy_oriented_accessors():
    r = hc.integrate(hc.baseline(), 1.1, 0.0, (0.0, 10.0), omega=0.6, t_eval=np.linspace(0, 10, 11))
    assert r.t.shape == (11,) and r.y.shape == (5, 11)
    assert np.array_equal(r.y[0], r.x) and np.array_equal(r.y[1], r.v)
    assert r.t_final == 10.0 and r.x[0] == 1.1


P = hc.baseline()


#: the session's baseline branch (conftest.baseline_branch), set by the test below: the cases that only need
#: a branch or a point of one share it instead of tracing a new one each
_SHARED = {}


def _branch():
    return _SHARED["branch"]


def _point(**change):
    """A point of the baseline branch, with fields changed (e.g. its coefficients)."""
    import dataclasses
    return dataclasses.replace(_branch().points[0], **change)


GP = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, k_d1=1e8, b=50e-6, T_p=20.0,
          damping_ratio=0.05)
#: the example's tables at 10, 20, 40 N m and the rest of the pair (GearPair.from_mesh_data's arguments)
_MULTI = dict(drive=hc.mesh_data_example(torques=True)["drive"], coast=hc.mesh_data_example(torques=True)["coast"],
              **{k: v for k, v in GP.items() if k not in ("k_d1", "T_p")})


@functools.lru_cache(maxsize=None)
def _conv():
    return hc.GearPair(**GP).dimensionless()


@functools.lru_cache(maxsize=None)
def _si_branch():
    """A short branch of the gear pair GP (branch_columns' cases need the branch of that conversion)."""
    return hc.frequency_response(_conv().params, 0.3, 0.31, stability=False)


# (function, bad calls): each lambda must raise ParameterError
CASES = {
    "integrate": [
        lambda: hc.integrate(P, 1.1, 0, 100),                     # t_span a number
        lambda: hc.integrate(P, [1.1, 0], 0, (0, 10)),            # x0 a list
        lambda: hc.integrate(P, NAN, 0, (0, 10)),                 # NaN
        lambda: hc.integrate(P, 1.1, 0, (10, 0)),                 # t1 < t0
        lambda: hc.integrate(P, 1.1, 0, (0, 10), omega="fast"),   # wrong type
        lambda: hc.integrate(P, 1.1, 0, (0, 10), omega=-1.0),     # out of range
        lambda: hc.integrate(P, 1.1, 0, (0, 10), t_eval=[[1, 2]]),  # wrong shape
        lambda: hc.integrate(P, 1.1, 0, (0, 10), rtol=NAN),
        lambda: hc.integrate({"zeta": 0.1}, 1.1, 0, (0, 10)),     # a dict for params
    ],
    "frequency_response": [
        lambda: hc.frequency_response(P, "0.2", 2.5),
        lambda: hc.frequency_response(P, [0.2, 0.3], 2.5),
        lambda: hc.frequency_response(P, NAN, 2.5),
        lambda: hc.frequency_response(P, 2.5, 0.2),
        lambda: hc.frequency_response(P, 0.2, 2.5, harmonics=0),
        lambda: hc.frequency_response(P, 0.2, 2.5, aft=["exact"]),
        lambda: hc.frequency_response(P, 0.2, 2.5, direction=np.array(["up", "down"])),
        lambda: hc.frequency_response(P, 0.2, 2.5, settings={"ds": 0.1}),
        lambda: hc.frequency_response(None, 0.2, 2.5),
        lambda: hc.frequency_response(P, 0.2, 2.5, state_tol=0.0),
        lambda: hc.frequency_response(P, 0.2, 2.5, state_tol="tight"),
        lambda: hc.frequency_response(P, 0.2, 2.5, state_tol=NAN),
    ],
    "solutions_at": [
        lambda: hc.solutions_at(None, 0.6),
        lambda: hc.solutions_at(_branch(), [0.31, 0.32]),
        lambda: hc.solutions_at(_branch(), NAN),
        lambda: hc.solutions_at(_branch(), 2.7),                  # outside the window 0.2-2.5
    ],
    "problem_for": [lambda: hc.problem_for("branch.json"), lambda: hc.problem_for(None)],
    "sweep": [
        lambda: hc.sweep(P, "0.5"),
        lambda: hc.sweep(P, [[0.5, 0.6]]),
        lambda: hc.sweep(P, [0.5, NAN]),
        lambda: hc.sweep(P, [0.0]),
        lambda: hc.sweep(P, [0.5], direction=["up"]),
        lambda: hc.sweep(P, [0.5], x0=NAN),
        lambda: hc.sweep(P, [0.5], max_periods=0),
        lambda: hc.sweep(P, [0.5], max_periodz=10),
    ],
    "newton": [
        lambda: hc.newton("problem", np.zeros(3), 0.5),
        lambda: hc.newton(hc.HBMProblem(P, R=2), np.zeros(3), 0.5),      # wrong shape (2R + 1 = 5)
        lambda: hc.newton(hc.HBMProblem(P, R=2), np.full(5, NAN), 0.5),
        lambda: hc.newton(hc.HBMProblem(P, R=2), np.zeros(5), -1.0),
        lambda: hc.newton(hc.HBMProblem(P, R=2), np.zeros(5), 0.5, maxiter=0),
    ],
    "continuation": [
        lambda: hc.continuation(None, [0.0, 0.0], 0, 1),
        lambda: hc.continuation(lambda u, jac=True: u, [[0.0, 0.0]], 0, 1),
        lambda: hc.continuation(lambda u, jac=True: u, [NAN, 0.0], 0, 1),
        lambda: hc.continuation(lambda u, jac=True: u, [0.0, 0.0], 1, 0),
        lambda: hc.continuation(lambda u, jac=True: u, [0.0, 0.0], 0, 1, direction=2),
    ],
    "Params": [lambda: hc.Params(zeta="0.1"), lambda: hc.Params(k_d=1.0), lambda: hc.Params(zeta=NAN),
               lambda: hc.Params(sigma=-1.0)],
    "baseline().replace": [lambda: hc.baseline().replace(zetta=0.1)],
    "preset": [lambda: hc.preset(["baseline"]), lambda: hc.preset("nope")],
    "load_toml": [lambda: hc.load_toml("/nonexistent/p.toml"), lambda: hc.load_toml(__file__, base={"a": 1})],
    "save_toml": [lambda: hc.save_toml({"zeta": 0.1}, "p.toml")],
    "dimensionless": [lambda: hc.dimensionless({"I_p": 1.0})],
    "PhysicalParams": [lambda: hc.PhysicalParams(*([1.0] * 10), NAN, 1.0),
                       lambda: hc.PhysicalParams(*(["1"] * 12)),
                       lambda: hc.PhysicalParams(*([1.0] * 10), -1.0, 1.0)],
    "HBMProblem": [lambda: hc.HBMProblem(P, R="8"), lambda: hc.HBMProblem(P, R=0),
                   lambda: hc.HBMProblem(P, aft=np.array(["exact", "uniform"])),
                   lambda: hc.HBMProblem(P, n_samples=NAN)],
    "Model": [lambda: hc.Model({"zeta": 0.1})],
    "ContinuationSettings": [lambda: hc.ContinuationSettings(ds=NAN), lambda: hc.ContinuationSettings(ds="1"),
                             lambda: hc.ContinuationSettings(max_steps=0),
                             lambda: hc.ContinuationSettings(ds=True)],
    "Integrator": [lambda: hc.Integrator(P, rtol=-1), lambda: hc.Integrator(P, max_step=NAN),
                   lambda: hc.Integrator(P, max_steps="many"), lambda: hc.Integrator(None)],
    "Integrator.reset": [lambda: hc.Integrator(P).reset(x=NAN), lambda: hc.Integrator(P).reset(x=[1.0])],
    "Integrator.advance": [lambda: hc.Integrator(P).advance(NAN), lambda: hc.Integrator(P).advance([1.0]),
                           lambda: hc.Integrator(P).advance(-1.0),
                           lambda: hc.Integrator(P).advance(1.0, omega=[0.5, 0.6]),
                           lambda: hc.Integrator(P).advance(1.0, t_eval=[2.0])],
    "Integrator.set_state": [lambda: hc.Integrator(P).set_state({"t": 0}),
                             lambda: hc.Integrator(P).set_state({"t": 0, "y": [0.0], "h": 0, "region": 0,
                                                                  "counters": [0, 0, 0]})],
    "Profile": [lambda: hc.Profile((0, 1), (1,)), lambda: hc.Profile((1, 0), (1, 2)),
                lambda: hc.Profile((0, NAN), (1, 2)), lambda: hc.Profile.ramp(0, 1, 0, 2),
                lambda: hc.Profile.from_function(math.sin, 0, 1, n=1),
                lambda: hc.Profile.from_function("sin", 0, 1)],
    "GearPair": [
        lambda: hc.GearPair(**(GP | {"z_p": "9"})),              # wrong type
        lambda: hc.GearPair(**(GP | {"b": NAN})),
        lambda: hc.GearPair(**(GP | {"k_d1": -1.0})),            # out of range
        lambda: hc.GearPair(**(GP | {"z_p": 0})),
        lambda: hc.GearPair(**(GP | {"te": 5e-6})),              # a number for a series
        lambda: hc.GearPair(**(GP | {"te": [[1e-6, 0.0]]})),     # wrong shape
        lambda: hc.GearPair(**(GP | {"k_d": [NAN]})),
        lambda: hc.GearPair(**(GP | {"c_d1": 100.0})),           # both damping_ratio and c_d1
    ],
    "load_gear_pair": [lambda: hc.load_gear_pair(None), lambda: hc.load_gear_pair(5),
                       lambda: hc.load_gear_pair(["a.toml"]), lambda: hc.load_gear_pair("/nonexistent/g.toml"),
                       lambda: hc.load_gear_pair(__file__)],     # not TOML
    "gear_pair_preset": [lambda: hc.gear_pair_preset("nope"), lambda: hc.gear_pair_preset(["light-load"]),
                         lambda: hc.gear_pair_preset(None)],
    "GearPair.from_mesh_data": [
        lambda: hc.GearPair.from_mesh_data(None, **GP),                               # not a table
        lambda: hc.GearPair.from_mesh_data(hc.mesh_data_example()["coast"], **GP),    # a coast table as drive
        lambda: hc.GearPair.from_mesh_data(hc.mesh_data_example()["drive"], harmonics=-1, **GP),
        lambda: hc.GearPair.from_mesh_data(hc.mesh_data_example()["drive"], copy_drive_to_coast="yes", **GP),
    ],
    "GearPair.at_torque": [
        lambda: hc.gear_pair_preset("light-load").at_torque(NAN),
        lambda: hc.gear_pair_preset("light-load").at_torque("20"),
        lambda: hc.GearPair.from_mesh_data(**_MULTI).at_torque(5.0),               # below the tables' torques
    ],
    "MeshByTorque": [lambda: hc.MeshByTorque([10.0, 10.0], [{"k_d1": 1e8}] * 2),    # not increasing
                     lambda: hc.MeshByTorque([10.0], [{"k_d1": 1e8}] * 2),          # one set per torque
                     lambda: hc.MeshByTorque([10.0], [{"zeta": 0.1}]),              # not a mesh field
                     lambda: hc.MeshByTorque([10.0], [{"k_d1": 1e8}]).at(11.0)],    # outside
    "mesh_data_example": [lambda: hc.mesh_data_example(torques="yes")],
    "MeshTable": [lambda: hc.MeshTable([0.0, 1.0, 0.5], k=[1e8] * 3),               # not increasing
                  lambda: hc.MeshTable([0.0, 0.1, 0.2], te=[0.0, NAN, 0.0], te_kind="unloaded"),
                  lambda: hc.MeshTable([0.0, 0.1, 0.2], te=[0.0, 1e-6, 0.0]),          # loaded or unloaded?
                  lambda: hc.MeshTable([0.0, 0.1, 0.2], k=[[1e8] * 3]),               # wrong shape
                  lambda: hc.MeshTable([0.0, 0.1, 0.2], k=[1e8] * 3, flank="left")],
    "read_mesh_table": [lambda: hc.read_mesh_table(None), lambda: hc.read_mesh_table("/nonexistent/t.csv"),
                        lambda: hc.read_mesh_table(__file__)],                       # not a mesh table
    "fit_mesh_data": [lambda: hc.fit_mesh_data(hc.mesh_data_example()["drive"]),     # no z_p
                      lambda: hc.fit_mesh_data(hc.mesh_data_example()["drive"], z_p=0),
                      lambda: hc.fit_mesh_data(hc.mesh_data_example()["drive"], z_p=9, tol=NAN),
                      lambda: hc.fit_mesh_data(5, z_p=9),
                      lambda: hc.fit_mesh_data(hc.mesh_data_example()["drive"], z_p=9, lambda_pd=0.03),  # a field
                      lambda: hc.fit_mesh_data(hc.mesh_data_example()["drive"], z_p=9, zeta=0.05)],     # not one
    "time_history": [
        lambda: hc.time_history(None, P),
        lambda: hc.time_history(_point(), {"zeta": 0.1}),
        lambda: hc.time_history(_point(), P, conversion="SI"),
        lambda: hc.time_history(_point(), P, n_per_mesh=0),
        lambda: hc.time_history(_point(), P, n_per_mesh=NAN),
        lambda: hc.time_history(_point(), P, n_per_mesh="64"),
        lambda: hc.time_history(_point(X=np.full_like(_point().X, NAN)), P),
        lambda: hc.time_history(_point(X=np.zeros(0)), P),          # written without coefficients
        lambda: hc.time_history(_point(X=np.zeros((3, 3))), P),     # wrong shape
    ],
    "order_amplitudes": [
        lambda: hc.order_amplitudes("abc", 1),
        lambda: hc.order_amplitudes(1.0, 1),                     # 0-d
        lambda: hc.order_amplitudes([[1.0, 2.0], [3.0]], 1),     # ragged
        lambda: hc.order_amplitudes([1.0, NAN, 0.0], 1),
        lambda: hc.order_amplitudes(np.zeros(8), 0),
        lambda: hc.order_amplitudes(np.zeros(8), 1.5),
        lambda: hc.order_amplitudes(np.zeros(8), "1"),
        lambda: hc.order_amplitudes(np.zeros(8), 1, orders=0),
    ],
    "branch_columns": [
        lambda: hc.branch_columns(None, _conv()),
        lambda: hc.branch_columns("branch.json", _conv()),
        lambda: hc.branch_columns(_si_branch(), None),
        lambda: hc.branch_columns(_si_branch(),
                                  _conv().scales),               # Scales lack the speeds and static force
        lambda: hc.branch_columns(_si_branch(), _conv(),
                                  n_per_mesh=NAN),
        lambda: hc.branch_columns(_si_branch(), _conv(),
                                  n_per_mesh=1),
    ],
    "run_up": [
        lambda: hc.run_up(None, 0.5, 0.6, 1e-3),
        lambda: hc.run_up({"zeta": 0.1}, 0.5, 0.6, 1e-3),
        lambda: hc.run_up(P, "0.5", 0.6, 1e-3),
        lambda: hc.run_up(P, [0.5], 0.6, 1e-3),
        lambda: hc.run_up(P, NAN, 0.6, 1e-3),
        lambda: hc.run_up(P, 0.0, 0.6, 1e-3),
        lambda: hc.run_up(P, 0.5, 0.5, 1e-3),                    # neither up nor down
        lambda: hc.run_up(P, 0.5, 0.6, 0.0),
        lambda: hc.run_up(P, 0.5, 0.6, 1e-12),                   # 8.8e9 mesh periods
        lambda: hc.run_up(P, 0.5, 0.6, 1e-3, settle_periods=-1),
        lambda: hc.run_up(P, 0.5, 0.6, 1e-3, window=0),
        lambda: hc.run_up(P, 0.5, 0.6, 1e-3, orders=20),         # >= n_per_mesh / 2
        lambda: hc.run_up(P, 0.5, 0.6, 1e-3, block=0),
        lambda: hc.run_up(P, 0.5, 0.6, 1e-3, rtol=NAN),
    ],
    "rpm_torque_map": [
        lambda: hc.rpm_torque_map(GP, (3000.0, 4000.0), (10.0, 20.0), 2),               # a dict, not a GearPair
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (4000.0, 3000.0), (10.0, 20.0), 2),  # MIN > MAX
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (NAN, 4000.0), (10.0, 20.0), 2),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), 3000.0, (10.0, 20.0), 2),           # not a pair
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (1e-3, 4000.0), (10.0, 20.0), 2),   # below omega~ 1e-3
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (20.0, 10.0), 2),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 1),   # 1 torque, MIN != MAX
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, NAN), 2),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 0),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 2.5),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 2, harmonics=0),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 2, out=5),
        lambda: hc.rpm_torque_map(hc.GearPair(**GP), (3000.0, 4000.0), (10.0, 20.0), 2, executor="dask"),
    ],
    "Branch.array": [lambda: _branch().array("nope")],
    "Branch.events_of": [lambda: _branch().events_of("folds")],
}


@pytest.mark.parametrize("name,k", [(n, k) for n, calls in CASES.items() for k in range(len(calls))],
                         ids=[f"{n}-{k}" for n, calls in CASES.items() for k in range(len(calls))])
def test_bad_input_is_a_parameter_error(name, k, baseline_branch):
    _SHARED["branch"] = baseline_branch
    with pytest.raises(hc.ParameterError) as exc:
        CASES[name][k]()
    assert "\n" not in str(exc.value) and exc.value.name


def test_every_public_function_has_bad_input_cases():
    funcs = [n for n in hc.__all__ if callable(getattr(hc, n)) and not n[0].isupper()]
    covered = {n.split(".")[0] for n in CASES} | {"baseline"}   # it takes no argument
    assert set(funcs) <= covered, sorted(set(funcs) - covered)


def test_no_public_name_is_shadowed_by_a_module():
    """``hbm_core.<name>`` is one thing: no submodule of that name (import hbm_core.continuation once bound
    the function's name to a module)."""
    import importlib.util
    for name in hc.__all__:
        assert importlib.util.find_spec(f"hbm_core.{name}") is None, name
