"""Reliability: random valid parameters, bad input, long runs and lifecycle, interruption.

Property-based tests draw parameter sets from the documented ranges (docs/reliability.md):
Tp in [0.05, 0.3], zeta in [0.01, 0.08], sigma in [0.3, 3], r_k in [0.25, 4], r_da in [0.5, 2],
r_p and r_g in [0.85, 1.15], k_d2 = k_c2 and k_d3 = k_c3 in [-0.1, 0.1], lambda_*2 in [0, 0.2],
e3 in [-0.8, -0.1].
"""

import gc
import json
import math
import os
import signal
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import hbm_core as hc
from hbm_core.analysis.continuation import ContinuationSettings
from hbm_core.hbm.problem import HBMProblem

import procs
from fmu_helpers import Runner
from procs import Child

PARAMS = st.fixed_dictionaries({
    "Tp": st.floats(0.05, 0.3), "zeta": st.floats(0.01, 0.08), "sigma": st.floats(0.3, 3.0),
    "r_k": st.floats(0.25, 4.0), "r_da": st.floats(0.5, 2.0), "r_p": st.floats(0.85, 1.15),
    "r_g": st.floats(0.85, 1.15), "k2": st.floats(-0.1, 0.1), "k3": st.floats(-0.1, 0.1),
    "lam": st.floats(0.0, 0.2), "e3": st.floats(-0.8, -0.1),
})


def make(d):
    lam = (d["lam"], 0.0)
    return hc.baseline().replace(Tp=d["Tp"], zeta=d["zeta"], sigma=d["sigma"], r_k=d["r_k"], r_da=d["r_da"],
                                 r_p=d["r_p"], r_g=d["r_g"], k_d=(d["k2"], d["k3"]), k_c=(d["k2"], d["k3"]),
                                 lambda_pd=lam, lambda_pc=lam, lambda_gd=lam, lambda_gc=lam, e=(0.0, d["e3"]))


SLOW = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


@SLOW
@given(PARAMS)
def test_continuation_terminates_and_every_point_solves_the_hbm(d):
    p = make(d)
    cs = ContinuationSettings(max_steps=300, dp_max=0.05)
    br = hc.frequency_response(p, 0.35, 1.0, settings=cs)
    assert br.stats["steps"] + br.stats["rejected"] <= cs.max_steps * 3  # bounded (restarts after passages)
    assert br.success or br.message  # a result, or a clear reason
    prob = HBMProblem(p)
    for q in br.points:
        assert np.max(np.abs(prob.residual(q.X, q.omega, jac=False))) < 1e-9
        vals = [q.omega, q.mean, q.rms, q.rms_total, q.min_x, q.max_x]
        assert all(math.isfinite(v) for v in vals)
        assert np.all(np.isfinite(q.multipliers))
    for e in br.events:
        assert math.isfinite(e.omega)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(PARAMS, st.floats(0.2, 2.5), st.floats(-2.0, 3.0), st.floats(-1.0, 1.0))
def test_time_integration_is_deterministic_and_finite(d, w, x0, v0):
    p = make(d)
    tt = np.linspace(0, 60, 31)
    a = hc.integrate(p, x0, v0, (0, 60.0), omega=w, t_eval=tt)
    b = hc.integrate(p, x0, v0, (0, 60.0), omega=w, t_eval=tt)
    assert np.array_equal(a.y_eval, b.y_eval) and np.array_equal(a.crossings, b.crossings)
    if a.success:
        assert np.all(np.isfinite(a.y_eval)) and math.isfinite(a.mean) and math.isfinite(a.rms)
    else:
        assert a.message


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.sampled_from(["Tp", "zeta", "sigma", "r_k", "r_da", "r_p", "r_g", "x_switch"]),
       st.one_of(st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")), st.text(max_size=3),
                 st.none(), st.lists(st.floats(), max_size=2)))
def test_any_bad_scalar_is_one_error_naming_it(key, value):
    with pytest.raises(hc.ParameterError) as ei:
        hc.baseline().replace(**{key: value})
    assert ei.value.name == key and ei.value.valid


# ------------------------------------------------------------------------------------------ FMU
def test_fmu_more_bad_inputs_are_errors_or_discards_not_fatal(unzipdir):
    run = Runner(unzipdir, dict(init="rest", omega=0.5))
    run.set(omega=float("inf"))
    assert run.step(0.1) == "discard"
    run.set(omega=0.5, Tp=float("nan"))
    assert run.step(0.1) == "discard"
    run.set(Tp=0.1)
    assert run.step(0.1) == "ok"
    assert run.status(run.fmu.setReal, [987654], [1.0]) == "error"   # unknown value reference on set
    assert run.step(0.1) == "error"                                  # error state until reset
    run.free()
    for start in (dict(init="hbm", omega=0.0), dict(hbm_branch="index", hbm_index=7, init="hbm", omega=0.3),
                  dict(units="physical", init="hbm", pinion_speed=0.0)):
        run = Runner(unzipdir, start, init=False)
        assert run.initialize() == "error", start                    # at the call that failed
        assert run.errors(), start
        assert run.step(0.1) == "error"                              # stays failed until reset
        run.free()
    for start in (dict(init=7), dict(units=3), dict(hbm_branch=0), dict(z_p=0)):
        run = Runner(unzipdir, init=False)
        assert run.set(**start) == "error", start                    # refused when set
        assert run.errors(), start
        run.free()


def test_fmu_1000_lifecycles_in_one_process(unzipdir):
    """Instantiate, initialise, step, free 1000 times: our instances are released (counted) and the
    process does not grow from cycle to cycle (measured 0.3 KB per cycle with the project's binary; 63 KB while the whole
    slave lived in the script pythonfmu 0.7's binary re-executed per instance, see docs/reliability.md).
    RSS is read after glibc's malloc_trim, so that the allocator's high-water mark (a one-off ~6 MB in
    the first cycles, returned by the trim) is not counted as growth."""
    import ctypes
    trim = getattr(ctypes.CDLL(None), "malloc_trim", None)

    def rss():
        gc.collect()
        if trim is not None:
            trim(0)
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024
    for _ in range(50):
        r = Runner(unzipdir, dict(init="rest", omega=0.7))
        r.step(0.1)
        r.free()
    gc.collect()
    marks = [rss()]
    for half in range(2):
        for k in range(500):
            r = Runner(unzipdir, dict(init="rest", omega=0.7))
            for _ in range(3):
                assert r.step(0.1) == "ok"
            r.free()
        marks.append(rss())
    # growth per cycle over the second 500 (a one-off allocation in the first ones, e.g. an allocator
    # arena or a lazily filled cache of the host process, is not growth; measured alone: ~1.6 MB once,
    # then flat to 3000 cycles), and the one-off bounded
    per_cycle = (marks[2] - marks[1]) / 500
    assert marks[1] - marks[0] < 50_000, marks
    from fmu_src.cosim import GearPairCoSim
    alive = sum(type(o) is GearPairCoSim for o in gc.get_objects())  # isinstance trips on dead weak proxies
    assert alive <= 5, alive
    assert per_cycle < 10, per_cycle
    assert sys.path.count(sys.path[0]) == 1  # no sys.path entry per instance


def test_fmu_long_run_stays_on_its_hbm_orbit(unzipdir, baseline_branch):
    """10^5 communication steps (2000 mesh periods at T/50) from the HBM start at omega = 2.2."""
    from test_fmu import hbm_orbit
    w = 2.2
    prob, X, s = hbm_orbit(baseline_branch, w, "stable-max")
    run = Runner(unzipdir, dict(init="hbm", omega=w))
    h = 2 * np.pi / w / 50
    dev = 0.0
    for k in range(1, 100_001):
        assert run.step(h) == "ok"
        if k % 1000 == 0:
            dev = max(dev, abs(run.get("x") - prob.orbit(X, w * run.t)[0]))
    run.free()
    assert dev < 1e-5, dev


# ------------------------------------------------------------------------------------------ interruption
def _wait_for(pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def _no_temp_files(folder):
    bad = []
    for root, _, files in os.walk(folder):
        bad += [f for f in files if f.endswith(".tmp")]
    return bad


def test_interrupted_study_leaves_no_partial_file_and_resumes(tmp_path):
    out = tmp_path / "st"
    cmd = [sys.executable, "-m", "hbm_core.cli", "study", "fig5", "--out", str(out), "-q"]
    cdir = out / "curves"
    with Child(cmd, sigint_default=True) as pr:
        assert _wait_for(lambda: cdir.exists() and len(list(cdir.glob("*.json"))) >= 2 or pr.proc.poll() is not None,
                         900), "no two curves within 900 s"
        pr.send_signal(signal.SIGINT)
        rc, _, err = pr.finish(timeout=120)
    assert rc == 130 and "interrupted" in err, (rc, err)
    assert _no_temp_files(out) == []
    done = {f.name: f.stat().st_mtime_ns for f in cdir.glob("*.json")}
    assert 2 <= len(done) < 5
    for f in cdir.glob("*.json"):
        json.loads(f.read_text())  # every file is complete
    assert not (out / "fig5.json").exists()
    r = procs.run(cmd, timeout=600)
    assert r.returncode == 0, r.stderr
    for name, mtime in done.items():  # the finished curves were reused, not recomputed
        assert (cdir / name).stat().st_mtime_ns == mtime
    doc = json.loads((out / "fig5.json").read_text())
    assert len(doc["curves"]) == 5 and not doc["failed"]


def test_interrupted_frf_leaves_no_partial_file(tmp_path):
    """Ctrl-C during the continuation (stderr is a terminal, so the progress line tells when it runs)."""
    out = tmp_path / "o"
    with Child([sys.executable, "-m", "hbm_core.cli", "frf", "--out", out, "--dp-max", "0.002"],
               stderr_pty=True, sigint_default=True) as pr:
        pr.wait_for(lambda err: "points" in err, key="err", timeout=900, what="the continuation's progress")
        pr.send_signal(signal.SIGINT)
        rc, _, err = pr.finish(timeout=120)
    assert rc == 130, err
    assert "interrupted" in err and "Traceback" not in err
    if out.exists():
        assert _no_temp_files(out) == []
        for f in out.glob("*.json"):
            json.loads(f.read_text())


def test_ctrl_c_reported_by_numba_as_system_error_is_an_interruption(monkeypatch, capsys):
    """A Ctrl-C that lands in numba's boxing of a returned array surfaces as SystemError caused by
    KeyboardInterrupt (seen in the test above): the CLI still exits 130, other SystemErrors propagate."""
    from hbm_core.cli import app as cli

    def numba_style(*_):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from e

    monkeypatch.setattr(cli, "cmd_frf", numba_style)
    assert cli.main(["frf", "--out", "unused"]) == 130
    assert capsys.readouterr().err.strip() == "hbm-core: interrupted"

    def other(*_):
        raise SystemError("something else")

    monkeypatch.setattr(cli, "cmd_frf", other)
    with pytest.raises(SystemError):
        cli.main(["frf", "--out", "unused"])


def test_integrator_failure_in_a_step_is_reported_and_rolled_back():
    from fmu_src.cosim import GearPairCoSim
    sim = GearPairCoSim(hc.baseline(), max_steps_per_step=3)
    # a state off balance (at the balance x'' = 0, and the integrator's first step guess is tiny)
    sim.start(0.0, 0.7, 0.1, "state", x0=1.175, v0=0.0)
    assert sim.step(0.0, 0.01, 0.7, 0.1)[0]
    before = (sim.integ.t, sim.integ.y.copy())
    ok, msg, _ = sim.step(0.01, 50.0, 0.7, 0.1)       # needs far more than 3 RK steps
    assert not ok and "maximum number of steps" in msg
    assert sim.integ.t == before[0] and np.array_equal(sim.integ.y, before[1])
    assert sim.step(0.01, 0.01, 0.7, 0.1)[0]          # still usable
