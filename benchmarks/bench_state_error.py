"""What the a-posteriori state error (BranchPoint.state_error) costs per point.

The estimate reuses the period maps of the Floquet polish (hbm_core/analysis/stability.py): its own work is
one closed-form 2x2 Newton step per point (``newton_distance``) and the branch's summary. Measured two ways:

* directly, in this process: ``newton_distance`` per call and ``state_error_summary`` per point;
* the baseline frequency response 0.2-2.5 (and ``solutions_at`` at 0.807) in fresh processes, this checkout
  against ``--before DIR`` (a checkout without the estimate, e.g. ``git worktree add /tmp/before <commit>``),
  interleaved rounds, process CPU time, best of ``--repeat`` per process, OPENBLAS_NUM_THREADS=1.

    python benchmarks/bench_state_error.py [--before DIR] [--rounds 3] [--repeat 5]
"""

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
import hbm_core as hc
p = hc.baseline()
br = hc.frequency_response(p, 0.2, 2.5)            # warm-up: kernels from the cache
ts, tsol = [], []
for _ in range(int(sys.argv[1])):
    t0 = time.process_time()
    br = hc.frequency_response(p, 0.2, 2.5)
    t1 = time.process_time()
    hc.solutions_at(br, 0.807)
    tsol.append(time.process_time() - t1)
    ts.append(t1 - t0)
print(json.dumps({"frf": min(ts), "solutions_at": min(tsol), "points": len(br.points)}))
"""


def direct(n=20000):
    import numpy as np
    import hbm_core as hc
    from hbm_core.analysis.stability import newton_distance
    from hbm_core.frf.driver import state_error_summary
    M = np.array([[0.3, 0.1], [-0.2, 0.5]])
    r, y, y0 = np.array([1e-5, -2e-5]), np.array([1.2, 0.1]), np.array([1.2, 0.1])
    t0 = time.process_time()
    for _ in range(n):
        newton_distance(M, r, y, y0)
    per_call = (time.process_time() - t0) / n
    br = hc.frequency_response(hc.baseline(), 0.2, 2.5, search="none")
    t0 = time.process_time()
    for _ in range(50):
        state_error_summary(br.points)
    per_point = (time.process_time() - t0) / 50 / len(br.points)
    return per_call, per_point


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="a checkout without the estimate (default: only this one)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many runs per process (default 5)")
    a = ap.parse_args()
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    per_call, per_point = direct()
    print(f"newton_distance: {per_call * 1e6:.2f} us per call; state_error_summary: {per_point * 1e6:.2f} us per point")
    trees = {"after": root} if not a.before else {"before": os.path.abspath(a.before), "after": root}
    res = {k: [] for k in trees}
    for _ in range(a.rounds):
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=tree)
            r = subprocess.run([sys.executable, "-c", CHILD, str(a.repeat)], env=env, capture_output=True,
                               text=True, check=True, cwd=tree)
            res[name].append(json.loads(r.stdout.splitlines()[-1]))
            print(name, res[name][-1], flush=True)
    best = {k: {q: min(r[q] for r in v) for q in ("frf", "solutions_at")} for k, v in res.items()}
    n = res["after"][0]["points"]
    for k, b in best.items():
        print(f"{k:6s} frf {b['frf']:.3f} s ({b['frf'] / n * 1e3:.3f} ms per point), solutions_at(0.807) "
              f"{b['solutions_at'] * 1e3:.1f} ms")
    if "before" in best:
        print(f"after / before: frf {best['after']['frf'] / best['before']['frf']:.3f}, solutions_at "
              f"{best['after']['solutions_at'] / best['before']['solutions_at']:.3f}")


if __name__ == "__main__":
    main()
