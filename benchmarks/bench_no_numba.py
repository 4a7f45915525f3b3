"""What running without numba costs (the FMU's Warning states it): the FMU's co-simulation core from rest
(steps of 0.05 at omega = 0.6) and an HBM start (init = hbm: the branch, its stability and the
detached-branch search), each in a fresh process with numba (kernels loaded from the cache) and with
HBM_CORE_NO_JIT=1 (plain Python). Process CPU time, interleaved rounds.

    python benchmarks/bench_no_numba.py [--steps 2000] [--rounds 2]
"""

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys, time
import hbm_core as hc
from fmu_src.cosim import GearPairCoSim
from hbm_core.frf.initial import start_state
p = hc.baseline()
sim = GearPairCoSim(p)
sim.start(0.0, 0.6, p.Tp, "rest")
sim.step(0.0, 0.05, 0.6, p.Tp)                  # kernels loaded (or, without numba, nothing to load)
t0 = time.process_time()
t = 0.05
for _ in range(int(sys.argv[1])):
    sim.step(t, 0.05, 0.6, p.Tp)
    t += 0.05
t1 = time.process_time()
start_state(p, 0.6)
t2 = time.process_time()
print(json.dumps({"steps": t1 - t0, "hbm_start": t2 - t1}))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="steps from rest (default 2000)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds (default 2)")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    res = {"numba": [], "plain": []}
    for _ in range(a.rounds):
        for mode in res:
            env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=root)
            if mode == "plain":
                env["HBM_CORE_NO_JIT"] = "1"
            r = subprocess.run([sys.executable, "-c", CHILD, str(a.steps)], env=env, capture_output=True, text=True,
                               check=True)
            res[mode].append(json.loads(r.stdout.splitlines()[-1]))
    for what in ("steps", "hbm_start"):
        n = min(r[what] for r in res["numba"])
        p = min(r[what] for r in res["plain"])
        print(f"{what:10s} numba {n:8.3f} s   plain Python {p:8.3f} s   ratio {p / n:6.1f}x")


if __name__ == "__main__":
    main()
