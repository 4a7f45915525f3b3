"""FMU step cost with mesh data at several torques (the mesh follows pinion_torque) against the same pair with a
fixed mesh: a bare fmpy loop (doStep, setReal of the torque, getReal of dte_m per step), units = physical, the
light-load example pair at 10 ... 40 N m (hbm_core.mesh_data_example(torques=True)), a torque ramp 15 -> 35 N m
over the run, steps of T/50 at omega~ = 0.6. Rounds interleaved: fixed mesh (compiled entry points), fixed mesh
through the Python slave (HBM_CORE_FMU_NATIVE=0), mesh at several torques (always the Python slave). Process
CPU time per step (time.process_time), best and median of the rounds.

    python benchmarks/bench_fmu_mesh.py [--out results.json] [--steps 20000] [--rounds 5]
"""

import argparse
import math
import os
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
from common import report  # noqa: E402

import hbm_core as hc  # noqa: E402

LIGHT = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)


def configs(d):
    """(fixed-mesh config, several-torques config): the same pair, the fixed one at its 15 N m mesh."""
    ex = hc.mesh_data_example(torques=True)
    gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], T_p=15.0, **LIGHT)
    body = "\n".join(f"{k} = {v!r}" for k, v in LIGHT.items())
    multi = os.path.join(d, "multi.toml")
    with open(multi, "w", encoding="utf-8") as fh:
        fh.write(f"[gear_pair]\n{body}\nT_p = 15.0\n\n[mesh_data]\n"
                 + "".join(f"{f} = [{', '.join(repr(p) for p in ps)}]\n" for f, ps in ex.items()))
    fixed = os.path.join(d, "fixed.toml")
    from hbm_core.model.physical import dumps_gear_pair
    with open(fixed, "w", encoding="utf-8") as fh:
        fh.write(dumps_gear_pair(hc.GearPair(**gp.to_dict())))
    return fixed, multi, gp


def loop(unzip, md, vr, cfg, Omega, n, native=True):
    """CPU seconds per step of n steps of T/50 with the torque ramped 15 -> 35 N m."""
    from fmpy.fmi2 import FMU2Slave
    if not native:
        os.environ["HBM_CORE_FMU_NATIVE"] = "0"
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="bench")
        fmu.instantiate()
        fmu.setInteger([vr["units_int"], vr["frequency_input_int"]], [2, 2])
        fmu.setString([vr["config_file"]], [cfg])
        fmu.setReal([vr["mesh_frequency"], vr["pinion_torque"]], [Omega, 15.0])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        h = 2 * math.pi / Omega / 50
        t, out, tq = 0.0, [vr["dte_m"]], [vr["pinion_torque"]]
        c0 = time.process_time()
        for i in range(n):
            fmu.setReal(tq, [15.0 + 20.0 * i / n])
            fmu.doStep(t, h)
            t += h
            fmu.getReal(out)
        dt = time.process_time() - c0
        fmu.terminate()
        fmu.freeInstance()
    finally:
        os.environ.pop("HBM_CORE_FMU_NATIVE", None)
    return dt / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    from fmpy import extract, read_model_description
    from fmu_src.build import build
    tmp = tempfile.mkdtemp(prefix="bench_fmu_mesh_")
    fmu, _ = build(tmp, validate=False, quiet=True)
    unzip = extract(str(fmu))
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fixed, multi, gp = configs(tmp)
    Omega = 0.6 * gp.omega_n
    runs = {"fixed_native": [], "fixed_python": [], "several_torques": []}
    for k in range(a.rounds + 1):   # the first round warms up (kernel cache, imports)
        for name, cfg, native in (("fixed_native", fixed, True), ("fixed_python", fixed, False),
                                  ("several_torques", multi, True)):
            v = loop(unzip, md, vr, cfg, Omega, a.steps, native)
            if k:
                runs[name].append(v)
    us = 1e6
    res = {"steps": a.steps, "communication_step": "T/50", "omega~": 0.6, "load_before": os.getloadavg()[0]}
    for name, v in runs.items():
        res[f"{name}_us_per_step"] = min(v) * us
        res[f"{name}_median_us"] = statistics.median(v) * us
    res["several_torques_over_fixed_python"] = min(runs["several_torques"]) / min(runs["fixed_python"])
    res["several_torques_over_fixed_native"] = min(runs["several_torques"]) / min(runs["fixed_native"])
    res["load_after"] = os.getloadavg()[0]
    return report("fmu_mesh", res, a.out)


if __name__ == "__main__":
    main()
