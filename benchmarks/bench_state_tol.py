"""What the default state tolerance (adaptive harmonics, frequency_response(..., state_tol=1e-4)) costs
against fixed R = 24 (state_tol=None), on the baseline and on the census sets.

    python benchmarks/bench_state_tol.py [--rounds 2] [--repeat 3] [--census 0 40] [--out OUT.json]

Fresh processes, interleaved rounds (off, default, then default, off, ...), process CPU time,
OPENBLAS_NUM_THREADS=1; each process warms the kernels first. The baseline: the full curve 0.2-2.5 with the
default search, best of ``--repeat``. The census: the sets of benchmarks/census_detached.py (the distribution
of tests/unit/frf/test_detached_branches.py's random check, seeds ``range(*census)``), the full curve with
stability, landmarks and the default search, once each; their CPU time summed. Also recorded: the points by
R, the points flagged (tolerance not met at R = 96), the largest state error, success (coverage) and
state_tol_met, per set.
"""

import argparse
import json
import os
import subprocess
import sys

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CHILD = r"""
import json, sys, time
import numpy as np
import hbm_core as hc
sys.path.insert(0, sys.argv[4])
from test_detached_branches import random_params
mode, repeat, seeds = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
kw = {} if mode == "default" else {"state_tol": None}
hc.frequency_response(hc.baseline(), 0.2, 2.5, **kw)        # warm-up: kernels from the cache

def one(p, n):
    best = None
    for _ in range(n):
        c0 = time.process_time()
        br = hc.frequency_response(p, 0.2, 2.5, **kw)
        t = time.process_time() - c0
        best = t if best is None else min(best, t)
    pts = [q for b in br.period_one_branches() for q in b.points]
    by = {}
    for q in pts:
        by[str(q.harmonics)] = by.get(str(q.harmonics), 0) + 1
    err = [q.state_error for q in pts if np.isfinite(q.state_error)]
    return {"cpu": best, "points": len(pts), "by_R": by, "flagged": sum(q.state_tol_met is False for q in pts),
            "max_state_error": max(err) if err else None, "success": br.success, "state_tol_met": br.state_tol_met}

out = {"baseline": one(hc.baseline(), repeat), "census": []}
for s in seeds:
    out["census"].append(dict(seed=s, **one(random_params(np.random.default_rng(s)), 1)))
print(json.dumps(out))
"""


def run(mode, repeat, seeds):
    r = subprocess.run([sys.executable, "-c", CHILD, mode, str(repeat), json.dumps(seeds),
                        os.path.join(ROOT, "tests", "unit", "frf")],
                       capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3, help="baseline: best of this many per process")
    ap.add_argument("--census", type=int, nargs=2, default=(0, 40), metavar=("FIRST", "END"))
    ap.add_argument("--out", help="write every round's results here (JSON)")
    a = ap.parse_args()
    seeds = list(range(*a.census))
    rounds = []
    for k in range(a.rounds):
        order = ("off", "default") if k % 2 == 0 else ("default", "off")
        res = {m: run(m, a.repeat, seeds) for m in order}
        rounds.append(res)
        b = {m: res[m]["baseline"]["cpu"] for m in res}
        c = {m: sum(x["cpu"] for x in res[m]["census"]) for m in res}
        print(f"round {k + 1} ({order[0]} first): baseline off {b['off']:.3f} s, default {b['default']:.3f} s "
              f"(x{b['default'] / b['off']:.2f}); census ({len(seeds)} sets) off {c['off']:.2f} s, default "
              f"{c['default']:.2f} s (x{c['default'] / c['off']:.2f})", flush=True)
    d = rounds[-1]["default"]
    cen = d["census"]
    by = {}
    for x in cen:
        for R, n in x["by_R"].items():
            by[R] = by.get(R, 0) + n
    print(f"default, last round: baseline points by R {d['baseline']['by_R']}, flagged {d['baseline']['flagged']}; "
          f"census points by R {dict(sorted(by.items(), key=lambda kv: int(kv[0])))}, sets with flagged points "
          f"{sum(1 for x in cen if x['flagged'])} ({sum(x['flagged'] for x in cen)} points), success "
          f"{sum(x['success'] for x in cen)}/{len(cen)} (off: {sum(x['success'] for x in rounds[-1]['off']['census'])}), "
          f"state_tol_met {sum(x['state_tol_met'] is True for x in cen)}/{len(cen)}")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(rounds, fh, indent=1)


if __name__ == "__main__":
    main()
