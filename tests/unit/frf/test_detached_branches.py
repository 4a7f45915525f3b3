"""Detached period-one branches: the search of frequency_response finds the isola of a random
set that had one, checked against time integration, keeps what a window cuts out of it, records what
it searched, and changes nothing of the primary branch."""

import json

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.adaptive import pad
from hbm_core.common.errors import ParameterError
from hbm_core.frf.response import frequency_response, solutions_at
from hbm_core.hbm.fourier import basis
from hbm_core.hbm.problem import HBMProblem, newton
from hbm_core.timedomain.integrator import Integrator

# a set of the random check (x[0.5, 2] around Table 1) whose frequency response
# missed a whole stable double-sided-impact branch
REPRO = dict(Tp=0.07390453452806227, zeta=0.031304237136294884, sigma=0.4043548507129156, r_k=1.452152830620001,
             k_d=(-0.025900236191580574, 0.018801652939073304), k_c=(-0.04656265825076843, 0.03380104080426152),
             lambda_pd=(0.010692061189417823, 0.0), lambda_pc=(0.010692061189417823, 0.0),
             lambda_gd=(0.01969013894987583, 0.0), lambda_gc=(0.01969013894987583, 0.0), e=(0.0, -0.3326070469303098))
TABLE = (0.425, 0.482, 0.664, 0.706, 0.845)
# min x of the missed orbits as the issue lists them (its independent DOP853 shooting)
ISSUE_MIN_X = {0.482: -1.28, 0.664: -1.86, 0.706: -2.04, 0.845: -2.89}
STARTS = ((3.0, 0.0), (-3.0, 0.0), (-2.0, 2.0), (2.0, -2.0), (4.0, 0.0), (0.0, 5.0))


@pytest.fixture(scope="module")
def repro():
    return hc.Params(**REPRO)


@pytest.fixture(scope="module")
def repro_branch(repro):
    br = frequency_response(repro, 0.2, 2.5)
    assert br.success, br.message
    return br


def attractors(params, omega, starts=STARTS, periods=1500, rtol=1e-10):
    """Period-one attractors reached by time integration from ``starts``: (rms, min x, max x, y0) over one
    period after ``periods`` (the Poincare state repeating to 1e-8), each once."""
    it = Integrator(params, rtol=rtol, atol=rtol * 1e-2)
    T = 2 * np.pi / omega
    out = []
    for x0, v0 in starts:
        it.reset(0.0, x0, v0, 0.0, omega)
        assert it.advance(periods * T, omega, wrap_phase=False).success
        y0 = it.y[:2].copy()
        r = it.advance(it.t + T, omega, extrema=True, wrap_phase=False)
        if np.max(np.abs(it.y[:2] - y0)) > 1e-8 or not len(r.extrema):
            continue
        a = (r.rms, float(r.extrema[:, 1].min()), float(r.extrema[:, 1].max()), y0)
        if not any(abs(a[0] - b[0]) < 1e-6 and abs(a[1] - b[1]) < 1e-6 for b in out):
            out.append(a)
    return out


@pytest.mark.slow
def test_reproducer_isola_found_at_every_frequency_of_the_table(repro, repro_branch):
    """At each frequency of the issue's table, every period-one attractor that time integration reaches
    from high-energy starts is a solution of the frequency response (RMS to 1e-4, stable); one of them is a
    double-sided-impact orbit not on the primary branch (search "none") but on a detached branch.
    (RMS from the integration: 0.96372, 1.05026, 1.44808, 1.58544, 2.23338; the issue's table prints
    1.0500, 1.4470, 2.2353 for three of them, ~1e-3 off; its min x agree.)"""
    primary = frequency_response(repro, 0.2, 2.5, search="none")
    assert primary.detached == []
    for w in TABLE:
        sols = solutions_at(repro_branch, w)
        prim = solutions_at(primary, w)
        att = attractors(repro, w)
        assert att, w
        missed_by_primary = 0
        for rms, lo, hi, _ in att:
            match = [s for s in sols if abs(s.rms - rms) < 1e-4 and abs(s.min_x - lo) < 1e-3]
            assert match, (w, rms, [s.rms for s in sols])
            assert match[0].stable, (w, rms)
            if not any(abs(s.rms - rms) < 1e-4 for s in prim):
                missed_by_primary += 1
                assert lo < -1.0 and hi > 1.0        # double-sided impact
                if w in ISSUE_MIN_X:
                    assert lo == pytest.approx(ISSUE_MIN_X[w], abs=0.006)
                on = [d for d in repro_branch.detached
                      if any(abs(s.rms - rms) < 1e-4 for s in solutions_at_one(d, w))]
                assert on, w
        assert missed_by_primary == 1, w


def solutions_at_one(branch, omega):
    """The solutions of one branch alone (no detached branches of its own) at omega."""
    b = hc.Branch(branch.params, branch.solver, branch.points, branch.events)
    return solutions_at(b, omega)


def test_reproducer_isola_extent_its_folds_checked_by_time_integration(repro, repro_branch):
    """The detached branch is one isola with two located folds; 0.004 inside each fold time integration
    reaches its stable orbit, 0.005 outside it does not (no double-sided-impact period-one attractor
    above RMS 0.9 off the primary branch)."""
    assert len(repro_branch.detached) == 1
    d = repro_branch.detached[0]
    assert d.origin["type"] == "detached" and d.origin["closed"]
    assert np.array_equal(d.points[0].X, d.points[-1].X)            # the loop ends on its first point
    steps = np.diff(np.array([np.append(q.X, q.omega) for q in d.points]), axis=0)
    assert np.all(np.einsum("ij,ij->i", steps[1:], steps[:-1]) > 0)  # and goes on one way round (no step back)
    folds = sorted(e.omega for e in d.events_of("fold"))
    assert len(folds) == 2 and all(e.located for e in d.events_of("fold"))
    assert 0 <= d.omega.min() - folds[0] < 1e-3 and 0 <= folds[1] - d.omega.max() < 1e-3   # beyond the points
    assert 0.40 < folds[0] < 0.425 and 0.845 < folds[1] < 0.87
    primary = frequency_response(repro, 0.2, 2.5, search="none")
    starts = ((2.0, -2.0), (4.0, 0.0), (0.0, 5.0))
    for w, inside in ((folds[0] + 0.004, True), (folds[0] - 0.005, False), (folds[1] - 0.004, True),
                      (folds[1] + 0.005, False)):
        prim = solutions_at(primary, w)
        off = [a for a in attractors(repro, w, starts, periods=1200)
               if not any(abs(s.rms - a[0]) < 1e-4 for s in prim)]
        assert bool(off) == inside, (w, off)
        if inside:
            assert any(abs(s.rms - off[0][0]) < 1e-4 and s.stable for s in solutions_at_one(d, w))


def test_search_record_and_summary(repro_branch):
    s = repro_branch.search
    assert s["mode"] == "default" and s["branches_found"] == 1 and s["seeds"] > 0
    assert len(s["frequencies"]) == s["budget"]["frequencies"] == len(s["per_frequency"])
    assert len(s["integration_starts"]) == s["budget"]["integration_starts"]
    assert len(s["shapes"]) == s["budget"]["shape_seeds"]
    assert sum(r["seeds"] for r in s["per_frequency"]) == s["seeds"]
    assert sum(r["new"] for r in s["per_frequency"]) == s["new_solutions"] == 1
    # every seed of the budget at the seeded frequencies is accounted for: tried (a seed), or a run whose
    # integration failed, or a shape not tried because the first converged onto a known solution
    b = s["budget"]
    seeded = [r for r in s["per_frequency"] if "skipped" not in r]
    assert sum(s["runs"].values()) == len(seeded) * b["integration_starts"]
    assert s["seeds"] + s["runs"]["failed"] + s["shapes_skipped"] == len(seeded) * (b["integration_starts"]
                                                                                    + b["shape_seeds"])
    assert sum(r.get("shapes_skipped", 0) for r in seeded) == s["shapes_skipped"]
    assert s["runs"]["settled"] >= 1 and s["newton"]["converged"] >= 1   # the isola's seed
    assert "time integration" in s["method"] and "deflated Newton" in s["method"]
    m = repro_branch.message
    assert m.startswith("primary branch complete over [0.2, 2.5]")
    assert (f"detached-branch search (default): {s['seeds']} seeds at {len(s['frequencies'])} frequencies, "
            "1 branch found") in m


def test_branch_json_and_csv_keep_the_detached_branch(repro_branch, tmp_path):
    p = tmp_path / "branch.json"
    repro_branch.to_json(p)
    back = hc.Branch.from_json(p)
    assert len(back.detached) == 1 and back.search == json.loads(p.read_text())["search"]
    d0, d1 = repro_branch.detached[0], back.detached[0]
    assert np.allclose(d0.rms, d1.rms, rtol=0, atol=1e-15) and d1.origin["closed"]
    assert [e.omega for e in d0.events] == [e.omega for e in d1.events]
    # solutions_at on the file's branch: the detached orbit at 0.706 is there
    assert any(abs(s.rms - 1.58544) < 1e-4 and s.stable for s in solutions_at(back, 0.706))
    rows = repro_branch.to_csv().splitlines()[1:]
    assert sum(1 for r in rows if r.endswith(",1")) == len(d0.points)


@pytest.mark.slow
def test_window_keeps_the_part_of_the_isola_inside(repro, repro_branch):
    """[0.6, 0.75] cuts the isola twice at each end: two segments with their ends on the window's ends, and
    the same solutions there as the whole curve."""
    br = frequency_response(repro, 0.6, 0.75)
    assert br.success, br.message
    assert len(br.detached) == 1
    d = br.detached[0]
    assert d.omega.min() == pytest.approx(0.6, abs=1e-12) and d.omega.max() == pytest.approx(0.75, abs=1e-12)
    assert len(d.stats["segments"]) == 2
    ends = np.sort(d.omega[[i for seg in d.stats["segments"] for i in seg]])
    assert np.allclose(ends, [0.6, 0.6, 0.75, 0.75], atol=1e-12)
    for w in (0.6, 0.664, 0.706, 0.75):
        a = sorted(s.rms for s in solutions_at(br, w))
        b = sorted(s.rms for s in solutions_at(repro_branch, w))
        assert np.allclose(a, b, atol=1e-9), (w, a, b)
    # the validation's HBM-vs-time-integration check covers the detached branch's stable points too
    from hbm_core.studies.validation import hbm_vs_time_integration
    v = hbm_vs_time_integration(br.to_dict())
    iso = [r for r in v["rows"] if r[3] > 1.2]
    assert len(iso) >= len([q for q in d.points if q.stable]) - 2 and all(r[5] == 1 for r in iso)
    assert max(abs(r[4] - r[3]) / r[3] for r in iso) < 1e-3
    # a window beside the isola has none of it, and says so
    low = frequency_response(repro, 0.25, 0.35)
    assert low.detached == [] and "1 branch found (0 inside the window)" in low.message


def test_baseline_loses_nothing(baseline_params, baseline_branch):
    """The search on (default) or off: the same primary points and landmarks to 1e-10; on Table 1 it finds
    no detached branch."""
    off = frequency_response(baseline_params, 0.2, 2.5, search="none")
    on = baseline_branch
    assert on.success and off.success
    assert on.detached == [] and on.search["branches_found"] == 0
    assert len(on.points) == len(off.points)
    assert np.allclose(on.omega, off.omega, rtol=0, atol=1e-10) and np.allclose(on.rms, off.rms, rtol=0, atol=1e-10)
    assert [e.type for e in on.events] == [e.type for e in off.events]
    assert np.allclose([e.omega for e in on.events], [e.omega for e in off.events], rtol=0, atol=1e-10)


def test_a_run_on_a_period_two_orbit_is_no_period_one_seed(baseline_params):
    """Table 1 at omega = 0.946 from the search's first start: time integration settles on a period-2 orbit
    (its phase-0 state repeats every second period, not every period). Its 10-period step vanishes, but the
    search must not fit it as a period-one orbit (a Newton solve from such a fit runs to maxiter)."""
    from hbm_core.frf.detached import UNSETTLED, integration_seed
    w, T = 0.946, 2 * np.pi / 0.946
    it = Integrator(baseline_params, rtol=1e-6, atol=1e-8)
    it.reset(0.0, -2.0, 2.0, 0.0, w)
    y = []
    for k in (200, 201, 202):
        assert it.advance(k * T, w, wrap_phase=False).success
        y.append(it.y[:2].copy())
    assert np.abs(y[2] - y[0]).max() < 1e-5 and np.abs(y[1] - y[0]).max() > 1.0   # period 2
    X, periods = integration_seed(it, HBMProblem(baseline_params), w, -2.0, 2.0, 100, settle=True,
                                  unsettled=UNSETTLED)
    assert X is UNSETTLED and periods == 100


def test_bad_search_mode_is_a_parameter_error(baseline_params):
    with pytest.raises(ParameterError, match="search"):
        frequency_response(baseline_params, 0.2, 2.5, search="everything")


# -- property: random parameter sets -------------------------------------------------------------------
B = hc.baseline()


def random_params(rng):
    """The distribution of the random check: every parameter x[0.5, 2] (log-uniform) around Table 1, r_k
    0.25-4, the coast-side rotation radii of 30 % of the sets independent of the drive side's."""
    f = lambda: float(np.exp(rng.uniform(np.log(0.5), np.log(2.0))))  # noqa: E731
    lp, lg = B.lambda_pd[0] * f(), B.lambda_gd[0] * f()
    asym = rng.random() < 0.3
    return B.replace(Tp=B.Tp * f(), zeta=B.zeta * f(), sigma=B.sigma * f(),
                     r_k=float(np.exp(rng.uniform(np.log(0.25), np.log(4.0)))),
                     k_d=tuple(c * f() for c in B.k_d), k_c=tuple(c * f() for c in B.k_c),
                     lambda_pd=(lp, 0.0), lambda_pc=(lp * f() if asym else lp, 0.0),
                     lambda_gd=(lg, 0.0), lambda_gc=(lg * f() if asym else lg, 0.0), e=(0.0, B.e[1] * f()))


@pytest.mark.parametrize("seed", [23, 230, 2300, 26, 72])
@pytest.mark.slow
def test_random_sets_time_integration_finds_no_period_one_attractor_the_response_lacks(seed):
    """Random sets (26 and 72 have an isola each: also checked at its middle frequency)."""
    rng = np.random.default_rng(seed)
    p = random_params(rng)
    br = frequency_response(p, 0.2, 2.5, events=False, stability=False)
    assert br.success, br.message
    assert len(br.detached) == (1 if seed in (26, 72) else 0)
    prob = HBMProblem(p)
    n = 4 * prob.n
    E = basis(np.arange(n) * 2 * np.pi / n, prob.R)
    for w in list(np.sort(rng.uniform(0.3, 2.4, 3))) + [0.5 * (d.omega.min() + d.omega.max()) for d in br.detached]:
        sols = solutions_at(br, w)
        # starts other than the search's own (detached.integration_starts begins with (-2, 2), (2, -2))
        for rms, lo, hi, y0 in attractors(p, w, ((3.0, 0.0), (-3.0, 0.0), (1.0, 4.0), (-1.0, -4.0)), periods=600,
                                          rtol=1e-9):
            # the orbit's HBM coefficients (its period sampled, Newton-polished), compared with the response's
            it = Integrator(p, rtol=1e-10, atol=1e-12)
            it.reset(0.0, y0[0], y0[1], 0.0, w)
            T = 2 * np.pi / w
            r = it.advance(T, w, t_eval=np.arange(n) * T / n, wrap_phase=False)
            X = (2.0 / n) * (E.T @ r.y_eval[:, 0])
            X[0] *= 0.5
            nr = newton(prob, X, w)
            assert nr.success, (seed, w, rms)
            # each solution at its own R (solutions_at raises R to the state tolerance): Newton there from the
            # attractor's coefficients
            near = []
            for s in sols:
                ps = prob if s.harmonics in (0, prob.R) else HBMProblem(p, R=s.harmonics)
                ns = nr if ps is prob else newton(ps, pad(nr.X, ps.R), w)
                near.append(ns.success and np.max(np.abs(ns.X - pad(s.X, ps.R))) < 1e-6)
            assert any(near), (seed, w, rms, [s.rms for s in sols])


# -- the FMU's HBM start chooses among all branches ----------------------------------------------------
def test_fmu_hbm_stable_max_starts_on_the_isola_and_stays(unzipdir, repro, tmp_path):
    """At omega 0.706 of the reproducer the primary branch's only solution is unstable; stable-max starts on
    the isola's stable double-sided-impact orbit (its RMS from time integration) and stays on it: the state
    repeats each mesh period to 1e-6 over 50 periods."""
    from fmu_helpers import Runner
    from hbm_core.model.params import save_toml
    w = 0.706
    (rms, lo, _, y0), = [a for a in attractors(repro, w) if a[1] < -1.0]
    cfg = tmp_path / "repro.toml"
    save_toml(repro, cfg)
    # Tp is an input of the FMU (its start value 0.1 is not the config file's)
    run = Runner(unzipdir, dict(init="hbm", omega=w, Tp=repro.Tp, hbm_branch="stable-max", config_file=str(cfg)))
    assert run.get("init_rms") == pytest.approx(rms, abs=1e-4)
    x0, v0 = run.get("x", "v")
    assert abs(x0 - y0[0]) < 1e-6 and abs(v0 - y0[1]) < 1e-6
    T = 2 * np.pi / w
    drift = 0.0
    for _ in range(50):
        for _ in range(20):
            assert run.step(T / 20) == "ok"
        x, v = run.get("x", "v")
        drift = max(drift, abs(x - x0), abs(v - v0))
    run.free()
    assert drift <= 1e-6, drift


# -- the command line ----------------------------------------------------------------------------------
def test_cli_frf_search_option(repro, tmp_path, capsys):
    from hbm_core.cli import main
    from hbm_core.model.params import save_toml
    cfg = tmp_path / "repro.toml"
    save_toml(repro, cfg)
    out = tmp_path / "o"
    assert main(["frf", "--config", str(cfg), "--omega-min", "0.6", "--omega-max", "0.75", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    from hbm_core.frf.detached import BUDGETS
    b = BUDGETS["default"]
    doc = json.loads((out / "branch.json").read_text())
    # the seeds tried (the default skips the frequencies where every known solution keeps contact)
    n_seeds = sum(r["seeds"] for r in doc["search"]["per_frequency"])
    assert 0 < n_seeds <= b["frequencies"] * (b["integration_starts"] + b["shape_seeds"])
    assert f"detached-branch search (default): {n_seeds} seeds at {b['frequencies']} frequencies, 1 branch found" in said
    assert "detached period-one branch: " in said and "an isola over omega 0.412" in said
    assert len(doc["detached"]) == 1 and doc["search"]["mode"] == "default"
    assert doc["detached"][0]["origin"]["type"] == "detached"
    out2 = tmp_path / "o2"
    assert main(["frf", "--config", str(cfg), "--omega-min", "0.6", "--omega-max", "0.75", "--search", "none",
                 "--out", str(out2), "-q"]) == 0
    doc = json.loads((out2 / "branch.json").read_text())
    assert "detached" not in doc and doc["search"]["mode"] == "none"
    assert "detached-branch search: none" in doc["message"]
    capsys.readouterr()
    assert main(["frf", "--search", "all", "--out", str(tmp_path / "o3")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--search" in err[0] and "thorough" in err[0]


def test_frf_figure_draws_the_isola(repro_branch):
    """The isola's stable and unstable points are on lines of the RMS panel (the primary's style)."""
    from hbm_core.plotting.figures import frf_figure
    fig = frf_figure(repro_branch)
    pts = {(x, y) for line in fig.axes[0].get_lines() for x, y in zip(line.get_xdata(), line.get_ydata())}
    d = repro_branch.detached[0]
    assert all((q.omega, q.rms) in pts for q in d.points)
