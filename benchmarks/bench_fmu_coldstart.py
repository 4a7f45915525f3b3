"""FMU cold start: in fresh processes that have not imported hbm_core (so the FMU runs its bundled copy,
with numba on the host), the time from fmi2Instantiate to the end of the first fmi2DoStep of an
init = hbm run at omega = 0.6, in the C host (tests/fmi2_master.c, environment: PATH only) and in fmpy.
Every run extracts the FMU to a new temporary folder, as fmpy's simulate_fmu does.

    python benchmarks/bench_fmu_coldstart.py [--runs 5] [--fresh] [--fresh-home] [--python PY ...] [--fmu F]
                                             [--out results.json]

--fresh uses a new cache folder (HBM_CORE_FMU_CACHE): the first run copies the bundle there and loads the
kernels shipped in the FMU (or compiles them, on another numba, Python or CPU); that run's time and its
log lines are reported separately. --fresh-home gives every C run a new, empty HOME (and no cache
folder): each is a first use on this machine (the target: <= 5 s to the first init = hbm step).
--python runs the C host on that Python (HBM_CORE_PYTHON), e.g. a venv of another CPython; given several
times (with --fresh-home), the Pythons take turns in each round. --fmu times that FMU (e.g. one built with
`hbm-core build-fmu --python PY ...`, which ships kernels for each) instead of building one.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))
from common import report  # noqa: E402

FMPY_RUN = textwrap.dedent("""
    import json, os, sys, time
    sys.path = [p for p in sys.path if os.path.abspath(p or '.') != {root!r}]
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks
    d = extract({fmu!r})
    md = read_model_description(d)
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: log.append(m.decode()))
    cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName='g')
    t0 = time.perf_counter()
    fmu.instantiate(callbacks=cb, loggingOn=True)
    fmu.setInteger([vr['init']], [3])  # init = hbm (an Enumeration)
    fmu.setReal([vr['omega']], [0.6])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.05)
    t1 = time.perf_counter()
    fmu.terminate()
    fmu.freeInstance()
    print(json.dumps({{'seconds': t1 - t0, 'log': [m for m in log if 'compiled' in m or 'using' in m]}}))
""")


def c_run(master, fmu, env):
    from fmpy import extract, read_model_description
    d = extract(fmu)
    try:
        md = read_model_description(d)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        cmd = [master, d, md.coSimulation.modelIdentifier, md.guid, "time", "a", "inst", "g", "seti", vr["init"],
               3, "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit", "step", 0.05, "time", "b", "free"]
        r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env, timeout=900)
        assert r.returncode == 0 and "step ok" in r.stdout, r.stderr[-2000:]
        t = {ln.split()[1]: float(ln.split()[2]) for ln in r.stdout.splitlines() if ln.startswith("time ")}
        log = [ln for ln in r.stderr.splitlines() if "compiled" in ln or "using the" in ln or "Python 3" in ln]
        return t["b"] - t["a"], log
    finally:
        shutil.rmtree(d, ignore_errors=True)


def fmpy_run(fmu, env):
    r = subprocess.run([sys.executable, "-c", FMPY_RUN.format(root=ROOT, fmu=fmu)], capture_output=True, text=True,
                       env=env, timeout=900, cwd=tempfile.gettempdir())
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    return res["seconds"], res["log"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--fresh", action="store_true", help="start from an empty kernel cache (the first run compiles)")
    ap.add_argument("--fresh-home", action="store_true", help="every C run with a new empty HOME (first use)")
    ap.add_argument("--python", action="append", default=[],
                    help="the C host's Python (HBM_CORE_PYTHON); repeatable, the Pythons take turns")
    ap.add_argument("--fmu", help="time this FMU instead of building one")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    from fmu_src.build import build
    from fmu_helpers import c_master
    tmp = tempfile.mkdtemp(prefix="bench_cold_")
    fmu = a.fmu or build(tmp, validate=False, quiet=True)[0]
    master = c_master(tmp)
    env = {"PATH": os.environ.get("PATH", "")}
    if a.fresh:
        env["HBM_CORE_FMU_CACHE"] = os.path.join(tmp, "cache")
    if len(a.python) == 1:
        env["HBM_CORE_PYTHON"] = a.python[0]
    if a.fresh_home:
        pythons = a.python or [None]
        runs = {py: [] for py in pythons}
        load_before = os.getloadavg()[0]
        for _ in range(a.runs):                       # rounds: each Python once per round
            for py in pythons:
                e = dict(env, HOME=tempfile.mkdtemp(prefix="home_", dir=tmp))
                if py:
                    e["HBM_CORE_PYTHON"] = py
                runs[py].append(c_run(master, str(fmu), e))
        out = {"load_before": load_before, "fresh_home": True, "fmu": a.fmu, "per_python": {
            str(py): {"c_host_fresh_home_runs_s": [r[0] for r in rs], "log_first": rs[0][1],
                      "c_host_fresh_home_median_s": statistics.median(r[0] for r in rs),
                      "c_host_fresh_home_max_s": max(r[0] for r in rs)} for py, rs in runs.items()},
               "load_after": os.getloadavg()[0]}
        return report("fmu_coldstart", out, a.out)
    if len(a.python) > 1:
        ap.error("several --python only with --fresh-home")
    fenv = dict(os.environ, **{k: v for k, v in env.items() if k != "PATH"})
    fenv.pop("HBM_CORE_NO_JIT", None)
    out = {"load_before": os.getloadavg()[0], "fresh_cache": a.fresh}
    first_c = c_run(master, str(fmu), env)      # may compile (once per machine and FMU version)
    c = [c_run(master, str(fmu), env)[0] for _ in range(a.runs)]
    f = [fmpy_run(str(fmu), fenv) for _ in range(a.runs)]
    out.update({
        "c_host_first_run_s": first_c[0], "c_host_first_run_log": first_c[1],
        "c_host_later_runs_s": c, "c_host_later_best_s": min(c), "c_host_later_median_s": statistics.median(c),
        "c_host_later_max_s": max(c),
        "fmpy_runs_s": [x[0] for x in f], "fmpy_median_s": statistics.median(x[0] for x in f),
        "fmpy_max_s": max(x[0] for x in f), "fmpy_log_first": f[0][1],
        "load_after": os.getloadavg()[0],
    })
    return report("fmu_coldstart", out, a.out)


if __name__ == "__main__":
    main()
