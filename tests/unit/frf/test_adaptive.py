"""Adaptive harmonics (frequency_response(..., state_tol=...), issue 32 item 2): R doubled where a point's state
error exceeds the tolerance, every point with its R, one coefficient length per branch, solutions_at and
problem_for on a branch of mixed R, and a tolerance not met flagged. The shooting check of the default
tolerance is in test_state_error.py (its independent shooting)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.adaptive import DEFAULT_STATE_TOL, pad
from hbm_core.frf.response import problem_for
from hbm_core.hbm.problem import HBMProblem, newton


def test_points_carry_their_R_within_the_tolerance_and_one_length(baseline_branch):
    br = baseline_branch
    R = br.array("harmonics")
    top = br.solver["harmonics_max"]
    assert br.solver["harmonics"] == 24 and br.solver["state_tol"] == DEFAULT_STATE_TOL
    assert set(R) >= {24, 48} and R.max() == top
    assert all(p.harmonics == 24 for p in br.points if p.contact == "none")   # smooth: exact at R = 24
    assert all(p.state_tol_met and p.state_error <= DEFAULT_STATE_TOL for p in br.points)
    for p in br.points:      # one length, zeros above the point's own R
        assert p.X.size == 2 * top + 1 and not np.any(p.X[2 * p.harmonics + 1:])
    prob = problem_for(br)
    assert prob.R == top
    q = next(p for p in br.points if p.harmonics == 48)
    assert prob.extrema(q.X) == pytest.approx((q.min_x, q.max_x), abs=1e-12)
    assert f"state_tol = {DEFAULT_STATE_TOL:.2g}: R raised from 24" in br.message


def test_a_raised_point_solves_its_R_and_2R_moves_it_by_its_state_error(baseline_branch):
    """R against 2R: a point raised to 48 is the HBM solution at 48 (Newton there does not move it), and the
    solution at 96 is its state error away (the estimate is the distance to the true orbit, which the finer HBM
    approaches ~10 times closer)."""
    br = baseline_branch
    q = max((p for p in br.points if p.harmonics == 48 and p.floquet_converged), key=lambda p: p.state_error)
    assert q.state_error > 1e-6
    p48 = HBMProblem(br.params, R=48)
    r = newton(p48, pad(q.X, 48), q.omega)
    assert r.success and np.max(np.abs(r.X - pad(q.X, 48))) < 1e-9
    p96 = HBMProblem(br.params, R=96)
    r96 = newton(p96, pad(q.X, 96), q.omega)
    d = np.max(np.abs(p96.state(r96.X, q.omega) - p48.state(r.X, q.omega)))
    assert q.state_error / 3 <= d <= 3 * q.state_error


def test_solutions_at_between_points_of_different_R_and_after_a_file(baseline_branch):
    br = baseline_branch
    i = next(k for k in range(len(br.points) - 1)
             if br.points[k].harmonics != br.points[k + 1].harmonics and br.points[k].contact != "none"
             and br.points[k + 1].omega > br.points[k].omega)
    w = 0.5 * (br.points[i].omega + br.points[i + 1].omega)
    sols = hc.solutions_at(br, w)
    assert sols and all(s.state_tol_met and s.state_error <= DEFAULT_STATE_TOL for s in sols)
    prob = problem_for(br)
    for s in sols:   # each the HBM solution at its own R; problem_for evaluates it
        ps = HBMProblem(br.params, R=s.harmonics)
        assert np.max(np.abs(ps.residual(pad(s.X, s.harmonics), w, jac=False)[0])) < 1e-8
        assert prob.extrema(s.X) == pytest.approx((s.min_x, s.max_x), abs=1e-12)
    again = hc.Branch.from_dict(json.loads(br.to_json()))
    assert list(again.array("harmonics")) == list(br.array("harmonics"))
    assert list(again.array("state_tol_met")) == list(br.array("state_tol_met"))
    assert [s.rms for s in hc.solutions_at(again, w)] == pytest.approx([s.rms for s in sols], rel=1e-12)
    rows = [r for r in csv.DictReader(io.StringIO(br.to_csv())) if r["branch"] == "0"]
    assert [int(r["harmonics"]) for r in rows] == list(br.array("harmonics"))
    assert br.state_tol_met is True and br.stats["state_tol"]["met"] is True
    assert {r["state_tol_met"] for r in rows} == {"1"}


def test_off_is_the_fixed_R_branch_and_a_tolerance_not_met_is_flagged():
    """state_tol=None: every point at R = 24 (today's branch); a tolerance the bound R = 96 cannot meet (1e-8 on
    double-impact orbits): those points are flagged, the branch's state_tol_met is False and the message says
    where, while success (the window covered, nothing missed) stays True."""
    p = hc.baseline()
    off = hc.frequency_response(p, 0.8, 0.82, search="none", events=False, state_tol=None)
    assert off.success and set(off.array("harmonics")) == {24} and off.solver["harmonics_max"] == 24
    assert all(q.state_tol_met is None for q in off.points) and "state_tol" not in off.message
    assert off.state_tol_met is None and "state_tol" not in off.stats
    assert max(off.array("state_error")) > 1e-4          # at R = 24 these orbits are off by more than that
    off = hc.frequency_response(p, 0.95, 1.0, search="none", events=False, state_tol="off")
    assert off.solver["harmonics_max"] == 24 and off.solver["state_tol"] is None
    tight = hc.frequency_response(p, 0.95, 1.0, search="none", events=False, state_tol="1e-8")
    assert list(tight.omega) == list(off.omega)           # the same points, each solved again at its omega
    bad = [q for q in tight.points if q.state_tol_met is False]
    assert bad and all(q.harmonics == 96 and q.state_error > 1e-8 for q in bad)
    assert tight.success and tight.state_tol_met is False and tight.stats["state_tol"]["met"] is False
    assert f"NOT met at {len(bad)} point" in tight.message
    assert f"{bad[0].omega:.6g}" in tight.message         # where (and by how much)
    assert hc.Branch.from_dict(json.loads(tight.to_json())).state_tol_met is False
    assert np.max(np.abs(tight.rms - off.rms)) < 1e-5     # RMS converges faster than the state
    # without stability there is no state error: the points stay at R = 24 and the message says so; solutions_at
    # (stability always) applies the tolerance to its solutions, as on the branch with stability
    nostab = hc.frequency_response(p, 0.95, 1.0, search="none", events=False, stability=False)
    assert nostab.success and "state_tol = 0.0001 not applied to the points" in nostab.message
    assert set(nostab.array("harmonics")) == {24}
    sols = hc.solutions_at(nostab, 0.97)
    assert sols and all(s.state_tol_met for s in sols)


def test_the_cli_refuses_a_bad_tolerance_in_one_line(tmp_path, capsys):
    from hbm_core.cli import main
    assert main(["frf", "--state-tol", "0", "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--state-tol" in err and "\n" not in err
    assert main(["frf", "--state-tol", "loose", "--out", str(tmp_path / "o2"), "-q"]) == 2


def test_the_cli_exits_0_where_the_window_is_covered_and_names_the_points_above_the_tolerance(tmp_path, capsys):
    """success is coverage: a tolerance R = 96 cannot meet on impacting orbits (1e-8) leaves the response
    complete (exit 0), every point flagged in branch.csv where its state error exceeds it, and a line naming
    them; --state-tol off checks nothing (nan)."""
    from hbm_core.cli import main
    out = tmp_path / "o"
    assert main(["frf", "--omega-min", "0.96", "--omega-max", "0.99", "--search", "none", "--state-tol", "1e-8",
                 "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "state tolerance 1e-08 NOT met at" in said
    doc = json.loads((out / "branch.json").read_text())
    assert doc["success"] and doc["stats"]["state_tol"]["met"] is False
    rows = list(csv.DictReader(open(out / "branch.csv")))
    assert rows and {r["state_tol_met"] for r in rows} <= {"0", "1"}
    for r in rows:
        above = float(r["state_error"]) > 1e-8
        assert r["state_tol_met"] == ("0" if above else "1")
        assert not above or int(r["harmonics"]) == 96      # flagged only with R at its bound
    assert f"{float(rows[0]['omega']):.6g}" in said
    assert main(["frf", "--omega-min", "0.96", "--omega-max", "0.97", "--search", "none", "--state-tol", "off",
                 "--out", str(tmp_path / "off"), "-q"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "off" / "branch.csv")))
    assert {r["state_tol_met"] for r in rows} == {"nan"} and {r["harmonics"] for r in rows} == {"24"}
