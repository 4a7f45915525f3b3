"""The baseline's default call, frequency_response(baseline(), 0.2, 2.5) (stability, landmarks, the default
search, the default state tolerance), and the same with state_tol off (fixed R = 24), in this checkout and in
another one (``--before``, e.g. a ``git worktree add`` of the commit before a change), side by side.

    python benchmarks/bench_baseline_ab.py --before DIR [--rounds 3] [--repeat 3] [--out OUT.json]

Fresh processes (the library of each checkout first on PYTHONPATH), interleaved rounds (before, after,
after, before, ...), process CPU time, OPENBLAS_NUM_THREADS=1; each process warms the kernels first (from
numba's cache) and reports the best of ``--repeat`` calls per mode. The minimum over the rounds is reported,
and the ratio before / after.
"""

import argparse
import json
import os
import subprocess
import sys

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
ROOT = os.path.dirname(HERE)

CHILD = r"""
import json, sys, time
import hbm_core as hc
repeat = int(sys.argv[1])
modes = {"default": {}, "state_tol off": {"state_tol": None}}
for kw in modes.values():
    hc.frequency_response(hc.baseline(), 0.2, 2.5, **kw)        # warm-up: kernels from the cache
out = {"file": hc.__file__}
for name, kw in modes.items():
    best = None
    for _ in range(repeat):
        c0 = time.process_time()
        br = hc.frequency_response(hc.baseline(), 0.2, 2.5, **kw)
        t = time.process_time() - c0
        best = t if best is None else min(best, t)
    out[name] = {"cpu": best, "points": len(br.points), "success": br.success}
print(json.dumps(out))
"""


def run(root, repeat):
    env = dict(os.environ, PYTHONPATH=root)
    r = subprocess.run([sys.executable, "-c", CHILD, str(repeat)], capture_output=True, text=True, check=True,
                       cwd=root, env=env)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(os.path.abspath(root)), (out["file"], root)   # that checkout's library
    return out


def main(argv=None):
    from common import report
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the other checkout (its root folder)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    roots = {"before": os.path.abspath(a.before), "after": ROOT}
    runs = {"before": [], "after": []}
    load0 = os.getloadavg()
    for rnd in range(a.rounds):
        for which in (("before", "after") if rnd % 2 == 0 else ("after", "before")):
            runs[which].append(run(roots[which], a.repeat))
    rows = {}
    for mode in ("default", "state_tol off"):
        t = {w: min(r[mode]["cpu"] for r in runs[w]) for w in runs}
        rows[mode] = {"before_cpu_s": t["before"], "after_cpu_s": t["after"], "ratio_before_over_after":
                      t["before"] / t["after"], "points": {w: runs[w][-1][mode]["points"] for w in runs},
                      "success": {w: runs[w][-1][mode]["success"] for w in runs}}
    out = report("baseline_ab", {"roots": roots, "rounds": a.rounds, "repeat": a.repeat, "rows": rows, "runs": runs,
                                 "loadavg_before": load0, "loadavg_after": os.getloadavg()}, a.out)
    print(f"\n{'baseline 0.2-2.5':22} {'before CPU s':>13} {'after CPU s':>12} {'before/after':>13}")
    for mode, row in out["rows"].items():
        print(f"{mode:22} {row['before_cpu_s']:13.3f} {row['after_cpu_s']:12.3f} {row['ratio_before_over_after']:12.2f}x")


if __name__ == "__main__":
    main()
