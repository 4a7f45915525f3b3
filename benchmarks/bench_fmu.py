"""FMU step cost: runs at a communication step of T/50 (--steps-per-period) through the FMU's binary in a
C host (tests/fmi2_master.c, one fmi2DoStep and one fmi2GetReal per step) and in fmpy, against one
continuous hbm_core integration of the same span at the same tolerance with output at the same points;
each with the binary's compiled entry points (the default) and through the Python slave
(HBM_CORE_FMU_NATIVE=0). Also the library's co-simulation layer stepped from Python and the HBM start.

    python benchmarks/bench_fmu.py [--out results.json] [--periods 200] [--omega 0.6] [--repeat 5]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))
from common import best_of, report  # noqa: E402

import hbm_core as hc  # noqa: E402
from fmu_src.cosim import GearPairCoSim  # noqa: E402
from hbm_core.frf.initial import start_state  # noqa: E402
from hbm_core.timedomain.integrator import integrate  # noqa: E402


def c_host(master, unzip, md, vr, w, h, n, repeat, native=True):
    """Seconds per step of `repeat` runs of n steps (after one warm-up run) in one C-host process."""
    cmd = [master, unzip, md.coSimulation.modelIdentifier, md.guid, "inst", "g", "setr", vr["omega"], w,
           "setup", 0, "enter", "exit"] + ["bench", n, h, vr["x"]] * (repeat + 1) + ["free"]
    env = {"PATH": os.environ.get("PATH", "")}
    if not native:
        env["HBM_CORE_FMU_NATIVE"] = "0"
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env, timeout=3600)
    assert r.returncode == 0, r.stderr[-2000:]
    ts = [float(ln.split()[2]) / n for ln in r.stdout.splitlines() if ln.startswith("bench ok")]
    assert len(ts) == repeat + 1, r.stdout[-2000:]
    return ts[1:]


def fmpy_loop(unzip, md, vr, w, h, n):
    """A bare fmpy loop (doStep + getReal per step): fmpy's ctypes wrappers plus the binary."""
    from fmpy.fmi2 import FMU2Slave
    import time
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setReal([vr["omega"]], [w])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t, x = 0.0, [vr["x"]]
    t0 = time.perf_counter()
    for _ in range(n):
        fmu.doStep(t, h)
        t += h
        fmu.getReal(x)
    dt = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return dt / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--periods", type=int, default=200)
    ap.add_argument("--omega", type=float, default=0.6)
    ap.add_argument("--steps-per-period", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    from fmpy import extract, read_model_description, simulate_fmu
    from fmu_src.build import build
    from fmu_helpers import c_master
    tmp = tempfile.mkdtemp(prefix="bench_fmu_")
    fmu, _ = build(tmp, validate=False, quiet=True)
    unzip = extract(str(fmu))
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    master = c_master(tmp)
    p = hc.baseline()
    w = a.omega
    T = 2 * np.pi / w
    span = a.periods * T
    h = T / a.steps_per_period
    n = int(round(span / h))
    x0 = hc.Model(p).static_deflection(0.0)   # the FMU's init = rest: the balance at phase phi0 = 0
    tt = np.arange(1, n + 1) * h
    # the baseline: one continuous integration with output at the communication points
    integrate(p, x0, 0.0, (0, 10.0), omega=w)
    t_lib, t_lib_med, res = best_of(lambda: integrate(p, x0, 0.0, (tt[0] * 0, tt[-1]), omega=w, t_eval=tt,
                                                      rtol=1e-8, atol=1e-10), a.repeat)
    lib_step = t_lib / n
    # the co-simulation layer from Python (what the slave's do_step calls)
    def cosim():
        s = GearPairCoSim(p)
        s.start(0.0, w, p.Tp, "rest")
        t = 0.0
        for _ in range(n):
            s.step(t, h, w, p.Tp)
            t += h
        return s.x
    t_cs, t_cs_med, _ = best_of(cosim, 3)
    # C host
    c_nat = c_host(master, unzip, md, vr, w, h, n, a.repeat)
    c_py = c_host(master, unzip, md, vr, w, h, n, 3, native=False)
    # fmpy: simulate_fmu (what users run) and a bare loop
    kw = dict(start_values={"init": 1, "omega": w}, stop_time=tt[-1], step_size=h, output_interval=h,
              output=["x"])
    simulate_fmu(unzip, **kw)
    t_sim, t_sim_med, r = best_of(lambda: simulate_fmu(unzip, **kw), 3)
    f_loop = [fmpy_loop(unzip, md, vr, w, h, n) for _ in range(3)]
    os.environ["HBM_CORE_FMU_NATIVE"] = "0"
    t_sim_py, t_sim_py_med, _ = best_of(lambda: simulate_fmu(unzip, **kw), 3)
    f_loop_py = [fmpy_loop(unzip, md, vr, w, h, n) for _ in range(3)]
    del os.environ["HBM_CORE_FMU_NATIVE"]
    # HBM initialisation (what fmi2ExitInitializationMode does for init = "hbm")
    start_state(p, w)
    t_init, t_init_med, _ = best_of(lambda: start_state(p, w), 5)
    m = min(len(r) - 1, res.y_eval.shape[0])
    dev = float(np.max(np.abs(np.asarray(r["x"][1:m + 1]) - res.y_eval[:m, 0])))
    us = 1e6
    c_best, c_med = min(c_nat), statistics.median(c_nat)
    return report("fmu", {
        "omega": w, "periods": a.periods, "communication_step": f"T/{a.steps_per_period}", "steps": n,
        "load_before": os.getloadavg()[0],
        "continuous_hbm_core_s": t_lib, "continuous_median_s": t_lib_med, "continuous_us_per_step": lib_step * us,
        "c_host_native_us_per_step": c_best * us, "c_host_native_median_us": c_med * us,
        "c_host_native_binding_us_per_step": (c_best - lib_step) * us,
        "c_host_native_ratio_to_continuous": c_best / lib_step,
        "c_host_python_path_us_per_step": min(c_py) * us,
        "fmpy_simulate_s": t_sim, "fmpy_simulate_median_s": t_sim_med,
        "fmpy_simulate_ratio_to_continuous": t_sim / t_lib,
        "fmpy_loop_us_per_step": min(f_loop) * us, "fmpy_loop_beyond_integration_us": (min(f_loop) - lib_step) * us,
        "fmpy_simulate_python_path_s": t_sim_py, "fmpy_loop_python_path_us_per_step": min(f_loop_py) * us,
        "cosim_layer_from_python_s": t_cs, "cosim_layer_us_per_step": t_cs / n * us,
        "max_deviation_fmu_vs_continuous": dev,
        "hbm_init_s": t_init, "hbm_init_median_s": t_init_med,
        "load_after": os.getloadavg()[0],
    }, a.out)


if __name__ == "__main__":
    main()
