"""Time integration speed: hbm-core's event-located DOP853 vs plain scipy solve_ivp (DOP853, events at
the switching surfaces), both at rtol 1e-8, mesh periods per second of wall time, side by side.

    python benchmarks/bench_timedomain.py [--out results.json]
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import best_of, report  # noqa: E402
import plain_scipy  # noqa: E402

import hbm_core as hc  # noqa: E402
from hbm_core.model.equation import Model  # noqa: E402
from hbm_core.timedomain.integrator import integrate  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--periods", type=int, default=2000, help="periods per hbm-core run")
    ap.add_argument("--scipy-periods", type=int, default=50)
    a = ap.parse_args(argv)
    p = hc.baseline()
    m = Model(p)
    x0 = m.static_deflection()
    integrate(p, x0, 0.0, (0, 10.0), omega=1.0)  # compile
    rows = []
    for w in (0.6, 1.2, 2.2):
        T = 2 * np.pi / w
        t_ours, _, r = best_of(lambda: integrate(p, x0, 0.0, (0, a.periods * T), omega=w, rtol=1e-8, atol=1e-10), 3)
        t_sc, _, sol = best_of(lambda: plain_scipy.integrate_periods(m, [x0, 0.0], w, a.scipy_periods), 1)
        ours = a.periods / t_ours
        theirs = a.scipy_periods / t_sc
        rows.append({"omega": w, "hbm_core_periods_per_s": ours, "hbm_core_nfev_per_period": r.nfev / a.periods,
                     "solve_ivp_periods_per_s": theirs, "solve_ivp_nfev_per_period": sol.nfev / a.scipy_periods,
                     "ratio": ours / theirs})
    return report("timedomain", {"rtol": 1e-8, "atol": 1e-10, "runs": rows,
                                 "min_hbm_core_periods_per_s": min(r["hbm_core_periods_per_s"] for r in rows),
                                 "min_ratio": min(r["ratio"] for r in rows)}, a.out)


if __name__ == "__main__":
    main()
