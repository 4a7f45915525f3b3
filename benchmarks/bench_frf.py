"""Full baseline frequency response 0.2-2.5 with stability (hbm-core) vs a plain scipy solve_ivp sweep
over 40 frequencies (DOP853, rtol 1e-8, events at the switching surfaces), measured in one run.

    python benchmarks/bench_frf.py [--out results.json] [--quick]
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import best_of, report  # noqa: E402
import plain_scipy  # noqa: E402

import hbm_core as hc  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="baseline sweep over 8 frequencies, scaled to 40")
    a = ap.parse_args(argv)
    p = hc.baseline()
    hc.frequency_response(p, 0.2, 2.5)  # warm-up: numba compilation / caches
    t_min, t_med, br = best_of(lambda: hc.frequency_response(p, 0.2, 2.5), a.repeat)
    n = 8 if a.quick else 40
    om = np.linspace(0.2, 2.5, n)
    t_sc, _, (res, nfev) = best_of(lambda: plain_scipy.sweep(p, om), 1)
    t_sc40 = t_sc * 40 / n
    return report("frf_baseline", {
        "hbm_core": {"seconds_min": t_min, "seconds_median": t_med, "points": len(br.points),
                     "events": len(br.events), "harmonics": br.solver["harmonics"], "samples": br.solver["samples"],
                     "stats": br.stats},
        "plain_solve_ivp_sweep": {"frequencies": n, "periods_per_frequency": 201, "seconds": t_sc,
                                  "seconds_for_40": t_sc40, "nfev": nfev, "rtol": 1e-8},
        "speedup_vs_plain_sweep": t_sc40 / t_min,
    }, a.out)


if __name__ == "__main__":
    main()
