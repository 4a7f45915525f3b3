"""The written contracts hold: HBMProblem implements the periodic-problem contract of the frequency-response
driver member by member, the continuation needs nothing but a residual function (F, J), a record hook
adds columns to every point as part of the run, the result objects take no undeclared attribute, and each
landmark kind is one named record."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.analysis.continuation import ResidualFunction, continuation
from hbm_core.hbm.contract import PeriodicProblem
from hbm_core.results.branch import EVENT_TYPES, LANDMARK_KINDS, Branch, BranchPoint, Event, PointRecord

ROOT = Path(__file__).resolve().parents[3]


def _protocol_methods(proto):
    return [n for n, v in vars(proto).items() if inspect.isfunction(v) and not n.startswith("_")]


def test_hbm_problem_implements_the_periodic_problem_contract_member_by_member():
    prob = hc.HBMProblem(hc.baseline(), R=6)
    assert isinstance(prob, PeriodicProblem) and PeriodicProblem in hc.HBMProblem.__mro__   # declared
    methods = _protocol_methods(PeriodicProblem)
    assert {"residual_u", "residual", "extrema", "orbit", "initial_guess", "state"} <= set(methods)
    for name in methods:
        own = vars(hc.HBMProblem).get(name)
        assert own is not None, f"HBMProblem inherits the stub of {name} instead of implementing it"
        want = inspect.signature(getattr(PeriodicProblem, name))
        got = inspect.signature(own)
        assert [(p.name, p.default) for p in got.parameters.values()] == \
               [(p.name, p.default) for p in want.parameters.values()], name
        assert getattr(PeriodicProblem, name).__doc__, f"{name}: the contract does not say what it returns"
    for name in PeriodicProblem.__annotations__:        # the data members, with the values they promise
        assert hasattr(prob, name), name
    assert prob.n == 2 * prob.R + 1 and prob.period == 1 and isinstance(prob.has_jumps, bool)
    # the shapes the contract states
    X = hc.newton(prob, prob.initial_guess(0.3), 0.3).X
    S, J = prob.residual_u(np.append(X, 0.3))
    assert S.shape == (prob.n,) and J.shape == (prob.n, prob.n + 1)
    assert prob.initial_guess(0.3).shape == (prob.n,) and prob.state(X, 0.3).shape == (2,)
    lo, hi = prob.extrema(X)
    x = prob.orbit(X, np.linspace(0, 2 * np.pi, 400))
    assert lo <= x.min() + 1e-12 and hi >= x.max() - 1e-12
    assert isinstance(prob.residual_u, ResidualFunction)


class Cubic:
    """F(y, p) = y^3 - y - p: an S-shaped curve with folds at p = +-2 / (3 sqrt 3), y = -+1 / sqrt 3.
    It knows nothing of harmonics: only the (F, J) contract of the continuation."""

    def __call__(self, u, jac=True):
        y, p = u
        F = np.array([y ** 3 - y - p])
        return (F, np.array([[3 * y ** 2 - 1.0, -1.0]])) if jac else F


def test_continuation_traces_a_problem_that_only_has_the_residual_contract_through_its_folds():
    fun = Cubic()
    assert isinstance(fun, ResidualFunction) and not isinstance(fun, PeriodicProblem)
    res = continuation(fun, [-1.2, -1.2 ** 3 + 1.2], -1.0, 1.0, settings=hc.ContinuationSettings(dp_max=0.01))
    assert res.success and res.exit == 1
    u = np.array(res.u)
    assert np.max(np.abs(u[:, 0] ** 3 - u[:, 0] - u[:, 1])) < 1e-9     # every point on the curve
    p_fold = 2.0 / (3.0 * np.sqrt(3.0))
    # through both folds: p rises to the upper fold, falls to the lower one, rises to the end
    assert u[:, 1].max() == pytest.approx(1.0) and u[:, 0].max() > 1.0
    dp = np.sign(np.diff(u[:, 1]))
    turns = u[1:-1][dp[1:] != dp[:-1], 1]
    assert len(turns) == 2
    # the sampled turns lie on the curve next to the folds (p is quadratic in arclength there)
    assert p_fold - 5e-3 < turns[0] <= p_fold + 1e-12 and -p_fold - 1e-12 <= turns[1] < -p_fold + 5e-3


class Span:
    """A record hook: the peak-to-peak of x at every point (x in half backlashes)."""

    def columns(self, branch):
        return {"x_pp": np.array([p.max_x - p.min_x for p in branch.points])}

    def settings(self):
        return {"kind": "x_pp"}

    def physical(self):
        return None


def test_a_record_hook_adds_its_columns_to_every_point_as_part_of_the_run(tmp_path):
    rec = Span()
    assert isinstance(rec, PointRecord)
    br = hc.frequency_response(hc.baseline(), 0.3, 0.35, harmonics=8, record=rec)
    assert list(br.columns) == ["x_pp"] and br.columns["x_pp"].shape == (len(br.points),)
    assert np.array_equal(br.columns["x_pp"], br.array("max_x") - br.array("min_x"))
    assert br.provenance["settings"]["record"] == {"kind": "x_pp"} and br.physical is None
    rows = br.to_csv(tmp_path / "b.csv").splitlines()
    assert rows[0].endswith(",branch,x_pp") and len(rows) == len(br.points) + 1
    with pytest.raises(hc.ParameterError, match="record"):
        hc.frequency_response(hc.baseline(), 0.3, 0.35, harmonics=8, record=lambda b: {})


def _dataclass_decorators():
    for path in sorted((ROOT / "hbm_core").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                for d in node.decorator_list:
                    name = d.func if isinstance(d, ast.Call) else d
                    if getattr(name, "id", None) == "dataclass":
                        kw = {k.arg for k in d.keywords if isinstance(k.value, ast.Constant) and k.value.value} \
                            if isinstance(d, ast.Call) else set()
                        yield f"{path.relative_to(ROOT)}:{node.name}", kw


def test_every_result_dataclass_refuses_undeclared_attributes():
    """A dataclass with slots (or frozen) raises on an attribute it does not declare, so a result object
    cannot grow a field that its docstring, JSON and CSV writers do not know of."""
    found = list(_dataclass_decorators())
    assert len(found) > 20
    loose = [where for where, kw in found if not kw & {"slots", "frozen"}]
    assert not loose, f"dataclasses without slots=True or frozen=True: {loose}"
    br = hc.Branch(hc.baseline(), {})
    for obj in (br, Event("fold", 1.0, 0), BranchPoint(1.0, np.zeros(1), 0, 0, 0, 0, 0, np.zeros(2), True, "none")):
        with pytest.raises(AttributeError):
            obj.infos = []
    from hbm_core.frf.driver import Context, PointInfo
    assert "__dict__" not in dir(PointInfo) and "__dict__" not in dir(Context)


def test_each_landmark_kind_is_one_named_record_beside_the_event_types():
    assert EVENT_TYPES == ("fold", "period_doubling", "neimark_sacker", "contact_loss", "double_sided_impact")
    for name, k in LANDMARK_KINDS.items():
        assert k.name == name and k.type in EVENT_TYPES and k.label and k.table
    markers = [k.marker for k in LANDMARK_KINDS.values()]
    assert len(set(markers)) == len(markers)            # every kind tells itself apart on a plot
    # every kind an event can report has its record (the refined kinds by their detail)
    details = {"fold": "non-smooth: at the corner of a grazing point",
               "contact_loss": "contact regained as omega rises (min x rises back through 1)",
               "double_sided_impact": "coast flank left as omega rises (min x rises back through -1)"}
    kinds = {Event(t, 1.0, 0).kind for t in EVENT_TYPES} | {Event(t, 1.0, 0, detail=d).kind for t, d in details.items()}
    assert kinds == set(LANDMARK_KINDS)
    assert all(LANDMARK_KINDS[Event(t, 1.0, 0, detail=d).kind].type == t for t, d in details.items())
