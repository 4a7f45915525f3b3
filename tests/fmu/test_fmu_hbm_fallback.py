"""init = hbm where no stable period-one orbit exists: hbm_fallback = error | rest | nearest, in the C master
and in fmpy, at omega~ = 1.2 of the baseline (between the period doublings at 0.657 and 1.805 of the primary
branch, above the upper branch's fold at 0.837: its one period-one solution there is unstable)."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.frf.initial import nearest_stable_start
from hbm_core.model.equation import Model
from hbm_core.timedomain.integrator import Integrator
from fmu_helpers import FmpyScript, run_c

W = 1.2


def _script(vr, fallback, n=40, h=0.05):
    """One instance: init = hbm at omega W, hbm_fallback by its Integer twin; the start and n steps of x."""
    return ["inst", f"g_{fallback}", "seti", vr["init_int"], 3, "seti", vr["hbm_fallback_int"],
            {"error": 1, "rest": 2, "nearest": 3}[fallback], "setr", vr["omega"], W, "setup", 0, "enter",
            "getr", vr["x"], "getr", vr["v"], "getr", vr["init_rms"], "geti", vr["init_solutions"], "exit",
            "run", n, h, vr["x"], "free"]


def _fallback_lines(logs, fallback):
    return [ln for ln in logs if f"hbm_fallback = {fallback}:" in ln]


def test_hbm_fallback_in_the_c_master_and_fmpy(master, unzipdir, vr):
    p = hc.baseline()
    near = nearest_stable_start(p, W)
    # the orbit started on is a stable periodic orbit of Eq. (31a) at its own frequency omega' (shooting in
    # the library's integrator), and no period-one orbit at W is stable (else there is nothing to fall back from)
    assert near.omega != W and near.point.stable and near.solutions and not any(s.stable for s in near.solutions)
    it = Integrator(Model(p), rtol=1e-11, atol=1e-13)
    it.reset(0.0, near.x, near.v, 0.0, near.omega)
    it.advance(2 * np.pi / near.omega, near.omega)
    assert abs(it.x - near.x) < 1e-7 and abs(it.v - near.v) < 1e-7
    x_rest = Model(p).static_deflection(0.0)

    script = _script(vr, "error") + _script(vr, "rest") + _script(vr, "nearest")
    rc, out, logs, err = run_c(master, unzipdir, script)
    assert rc == 0, err[-2000:]
    exits = [ln for ln in out if ln.startswith("exit ")]
    assert exits == ["exit error", "exit ok", "exit ok"], out
    runs = [ln for ln in out if ln.startswith("run ")]
    assert runs == ["run error", "run ok", "run ok"], out    # the failed instance stays failed
    assert any("none of the 1 period-one solutions at this frequency is stable" in ln for ln in logs)
    getr = [float(ln.split()[2]) for ln in out if ln.startswith("getr ")]
    geti = [int(ln.split()[2]) for ln in out if ln.startswith("geti ")]
    # rest: the static deflection at phase 0, v = 0; the unstable solution at W is still counted
    assert getr[3] == pytest.approx(x_rest, abs=1e-12) and getr[4] == 0.0 and getr[5] == 0.0 and geti[1] == 1
    # nearest: on the stable orbit at omega', the state the library gives
    assert getr[6:9] == pytest.approx([near.x, near.v, near.point.rms], abs=1e-9) and geti[2] == 1
    # one line each, at status OK, says which fallback was taken (and none for error); no Warning anywhere
    for fb in ("rest", "nearest"):
        lines = _fallback_lines(logs, fb)
        assert len(lines) == 1 and lines[0].split()[2] == "ok" and " logHBM " in lines[0], lines
    assert "omega = 0.837" in _fallback_lines(logs, "nearest")[0]
    assert not _fallback_lines(logs, "error") and not any(ln.split()[2] == "warning" for ln in logs)

    # fmpy: the same calls, the same numbers and the same one line
    fm_out, fm_logs = FmpyScript(unzipdir).run(_script(vr, "nearest"))
    xs = lambda lines: np.array([float(ln.split()[2]) for ln in lines if ln.startswith("x ")])
    c_nearest = out[out.index("inst 2 ok"):]
    assert len(xs(fm_out)) == 40 and np.max(np.abs(xs(fm_out) - xs(c_nearest))) <= 1e-12
    lines = _fallback_lines(fm_logs, "nearest")
    assert len(lines) == 1 and lines[0].split()[2] == "ok", fm_logs
    # and the motion leaves the orbit of omega' at W (it is not periodic there): a transient, not a copy
    it.reset(0.0, near.x, near.v, 0.0, W)
    it.advance(40 * 0.05, W)
    assert xs(fm_out)[-1] == pytest.approx(it.x, abs=1e-6)
