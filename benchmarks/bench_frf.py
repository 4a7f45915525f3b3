"""Full baseline frequency response 0.2-2.5 with stability (hbm-core) vs a plain scipy solve_ivp sweep
over 40 frequencies (DOP853, rtol 1e-8, events at the switching surfaces), measured in one run.
``--si``: the SI columns (hbm_core.frf.nvh.attach: DTE, mesh force, orders) for the paper's Section
4.1 and the truck-axle gear pairs: frf alone and frf + SI columns, best-of and median of ``--repeat``.
``--windows``: frequency-response windows (every solution inside, traced from the linear end) next to the
full curve, best-of and median of ``--repeat``, with the load average before and after.
``--search``: the full curve with the detached-branch search none / default / thorough on the
baseline and on a random set with an isola, wall and CPU time, best-of ``--repeat``.

    python benchmarks/bench_frf.py [--out results.json] [--quick] [--windows] [--search] [--si]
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
    ap.add_argument("--windows", action="store_true", help="time windows against the full curve instead")
    ap.add_argument("--search", action="store_true", help="time the detached-branch search modes instead")
    ap.add_argument("--si", action="store_true", help="time the SI columns (DTE, force, orders) against the frf")
    a = ap.parse_args(argv)
    if a.si:
        return si(a)
    p = hc.baseline()
    hc.frequency_response(p, 0.2, 2.5)  # warm-up: numba compilation / caches
    if a.windows:
        return windows(p, a)
    if a.search:
        return searches(p, a)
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


WINDOWS = ((0.2, 2.5), (0.55, 1.0), (0.45, 0.7), (0.5, 0.7), (0.3, 0.45), (0.8, 2.0), (0.6, 0.61), (1.5, 2.5))


def windows(p, a):
    load0 = os.getloadavg()
    rows = {}
    for w0, w1 in WINDOWS:
        t_min, t_med, br = best_of(lambda: hc.frequency_response(p, w0, w1), a.repeat)
        s = br.stats
        rows[f"{w0:g}-{w1:g}"] = {"seconds_min": t_min, "seconds_median": t_med, "success": br.success,
                                  "points": len(br.points), "points_traced": s["points_traced"],
                                  "segments": len(s["segments"]), "events": len(br.events),
                                  "continuation_s": s["time_continuation_s"], "stability_s": s["time_stability_s"],
                                  "events_s": s["time_events_s"]}
    full = rows["0.2-2.5"]["seconds_min"]
    for r in rows.values():
        r["ratio_to_full_curve"] = r["seconds_min"] / full
    return report("frf_windows", {"windows": rows, "loadavg_before": load0, "loadavg_after": os.getloadavg()},
                  a.out)


#: a random set around Table 1 with an isola over omega 0.412-0.855
REPRO = dict(Tp=0.07390453452806227, zeta=0.031304237136294884, sigma=0.4043548507129156, r_k=1.452152830620001,
             k_d=(-0.025900236191580574, 0.018801652939073304), k_c=(-0.04656265825076843, 0.03380104080426152),
             lambda_pd=(0.010692061189417823, 0.0), lambda_pc=(0.010692061189417823, 0.0),
             lambda_gd=(0.01969013894987583, 0.0), lambda_gc=(0.01969013894987583, 0.0), e=(0.0, -0.3326070469303098))


def searches(p, a):
    import time
    load0 = os.getloadavg()
    rows = {}
    for name, q in (("baseline", p), ("isola_set", hc.Params(**REPRO))):
        for mode in ("none", "default", "thorough"):
            cpu = []

            def run():
                c0 = time.process_time()
                br = hc.frequency_response(q, 0.2, 2.5, search=mode)
                cpu.append(time.process_time() - c0)
                return br
            t_min, t_med, br = best_of(run, a.repeat if mode != "thorough" else max(1, a.repeat // 2))
            rows[f"{name}/{mode}"] = {"seconds_min": t_min, "seconds_median": t_med, "cpu_seconds_min": min(cpu),
                                      "detached": len(br.detached), "seeds": br.search["seeds"],
                                      "search_s": br.search.get("time_s", 0.0),
                                      "detached_total_s": br.search.get("time_total_s", 0.0)}
        base = rows[f"{name}/none"]["cpu_seconds_min"]
        for mode in ("none", "default", "thorough"):
            rows[f"{name}/{mode}"]["cpu_ratio_to_none"] = rows[f"{name}/{mode}"]["cpu_seconds_min"] / base
    return report("frf_search", {"rows": rows, "loadavg_before": load0, "loadavg_after": os.getloadavg()}, a.out)
def si(a):
    """frf with and without the SI columns, two gear pairs, 0.2-2.5: the columns alone (one vectorised pass over
    the branch) and their share of the frf."""
    from hbm_core.frf.nvh import attach
    from hbm_core.model import physical
    rows = {}
    for name in ("paper-4.1", "truck-axle"):
        c = physical.gear_pair_preset(name).dimensionless()
        hc.frequency_response(c.params, 0.2, 2.5)   # warm-up
        t_frf, t_frf_med, br = best_of(lambda: hc.frequency_response(c.params, 0.2, 2.5), a.repeat)
        t_both, t_both_med, _ = best_of(lambda: attach(hc.frequency_response(c.params, 0.2, 2.5), c), a.repeat)
        t_cols, t_cols_med, _ = best_of(lambda: attach(br, c), a.repeat)
        rows[name] = {"points": len(br.points), "frf_s_min": t_frf, "frf_s_median": t_frf_med,
                      "frf_plus_si_s_min": t_both, "frf_plus_si_s_median": t_both_med,
                      "si_columns_s_min": t_cols, "si_columns_s_median": t_cols_med,
                      "si_share_of_frf": t_cols / t_frf}
    return report("frf_si_columns", {"pairs": rows, "loadavg": os.getloadavg()}, a.out)


if __name__ == "__main__":
    main()
