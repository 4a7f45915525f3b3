"""Census of detached branches on random parameter sets: what the default search finds, set by set, and
what it costs (a cheaper default search must still find every detached branch found before).

    python benchmarks/census_detached.py OUT.json [--seeds 0 108] [--mode default] [--compare BEFORE.json]

The sets: the distribution of the random check of tests/unit/frf/test_detached_branches.py (every
parameter x[0.5, 2] log-uniform around Table 1, r_k 0.25-4, the coast-side rotation radii of 30 % of the
sets independent of the drive side's), seeds ``range(*seeds)``; the curve 0.2-2.5 without stability and
landmarks (the search does not depend on them). Recorded per set: each detached branch found (its omega
range, closed or not, the RMS at its middle point), the search's seeds and its CPU time next to the whole
call's. ``--compare``: every branch of BEFORE must be found again (the same kind and omega range to 0.02, a
continuation step); prints the sets that differ and exits 1 if a branch of BEFORE is missing.
"""

import argparse
import json
import os
import sys
import time

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import numpy as np  # noqa: E402

import hbm_core as hc  # noqa: E402

# the random check's own distribution, not a copy of it: the test module (it imports only pytest and hbm_core)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "unit", "frf"))
from test_detached_branches import random_params  # noqa: E402


def one(seed, mode):
    p = random_params(np.random.default_rng(seed))
    c0 = time.process_time()
    br = hc.frequency_response(p, 0.2, 2.5, events=False, stability=False, search=mode)
    cpu = time.process_time() - c0
    found = []
    for d in br.detached:
        k = len(d.points) // 2
        found.append({"omega_range": [float(v) for v in d.origin["omega_range"]], "closed": bool(d.origin["closed"]),
                      "rms_mid": float(d.points[k].rms), "success": bool(d.success),
                      "found_by": d.origin["seed"]["method"], "found_at": d.origin["seed"]["omega"]})
    s = br.search
    return {"seed": seed, "success": bool(br.success), "found": found, "seeds": s["seeds"],
            "cpu_s": cpu, "search_wall_s": s.get("time_total_s", 0.0),
            "call_wall_s": br.stats.get("time_total_s", 0.0) + s.get("time_total_s", 0.0)}


def same(a, b):
    """The same detached branch: the same kind and omega range to a step of the continuation (the range is
    that of the traced points, which depends on the seed the branch was traced from)."""
    return a["closed"] == b["closed"] and all(abs(x - y) < 0.02 for x, y in zip(a["omega_range"], b["omega_range"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, nargs=2, default=[0, 108])
    ap.add_argument("--mode", default="default")
    ap.add_argument("--compare")
    a = ap.parse_args()
    rows = []
    for seed in range(*a.seeds):
        r = one(seed, a.mode)
        rows.append(r)
        print(f"seed {seed}: {len(r['found'])} found {[(round(f['omega_range'][0], 4), round(f['omega_range'][1], 4)) for f in r['found']]}"
              f" cpu {r['cpu_s']:.3f} s, search {r['search_wall_s']:.3f} of {r['call_wall_s']:.3f} s wall", flush=True)
    with open(a.out, "w") as fh:
        json.dump({"mode": a.mode, "rows": rows, "loadavg": os.getloadavg()}, fh, indent=1)
    n_found = sum(len(r["found"]) for r in rows)
    share = sum(r["search_wall_s"] for r in rows) / max(1e-12, sum(r["call_wall_s"] for r in rows))
    print(f"{len(rows)} sets: {n_found} detached branches, search {share:.1%} of the calls' wall time, "
          f"CPU {sum(r['cpu_s'] for r in rows):.1f} s")
    if a.compare:
        with open(a.compare) as fh:
            before = {r["seed"]: r for r in json.load(fh)["rows"]}
        missing = extra = 0
        for r in rows:
            b = before.get(r["seed"])
            if b is None:
                continue
            lost = [f for f in b["found"] if not any(same(f, g) for g in r["found"])]
            new = [g for g in r["found"] if not any(same(f, g) for f in b["found"])]
            missing += len(lost)
            extra += len(new)
            if lost or new:
                print(f"seed {r['seed']}: lost {lost} new {new}")
        cpu_b = sum(before[r["seed"]]["cpu_s"] for r in rows if r["seed"] in before)
        print(f"compared with {a.compare}: {missing} branches lost, {extra} new; CPU {cpu_b:.1f} s before, "
              f"{sum(r['cpu_s'] for r in rows):.1f} s now")
        sys.exit(1 if missing else 0)


if __name__ == "__main__":
    main()
