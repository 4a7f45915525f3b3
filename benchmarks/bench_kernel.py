"""Cost of one compiled AFT evaluation (residual + Jacobian, ``HBMProblem.residual_u``) against R (
the cliff at R = 48, where OpenBLAS threads contended inside the kernel's products).

    python benchmarks/bench_kernel.py [--R 16 24 32 48 64] [--calls 400] [--rounds 5] [--out results.json]

Run it *without* OPENBLAS_NUM_THREADS set (the cliff is what a user's default environment gives; set it
to 1 to compare). The orbit: the baseline's solution at omega = 0.6 on the upper, impacting part of its
branch (R = 24, Newton from the traced branch), its coefficients padded with zeros to each R and
corrected by Newton there. Process CPU time per call (all threads of the process count) and wall time,
the minimum over interleaved rounds of ``--calls`` calls each.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import report  # noqa: E402

import hbm_core as hc  # noqa: E402
from hbm_core.hbm.problem import HBMProblem, newton  # noqa: E402


def orbit(p, omega=0.6):
    br = hc.frequency_response(p, 0.55, 0.65, search="none", stability=False, events=False)
    sols = [q for q in br.points if abs(q.omega - omega) < 0.02]
    q = max(sols, key=lambda q: q.rms)   # the large, impacting orbit
    r = newton(HBMProblem(p, R=24), q.X, q.omega)
    return r.X, q.omega


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--R", type=int, nargs="+", default=[16, 24, 32, 48, 64])
    ap.add_argument("--calls", type=int, default=400)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    p = hc.baseline()
    X24, w = orbit(p)
    probs, us = {}, {}
    for R in a.R:
        prob = HBMProblem(p, R=R)
        X = np.zeros(2 * R + 1)
        m = min(X.size, X24.size)
        X[:m] = X24[:m]
        r = newton(prob, X, w)
        probs[R], us[R] = prob, np.append(r.X if r.success else X, w)
        prob.residual_u(us[R])   # warm-up (compilation of this R's shapes)
    cpu = {R: [] for R in a.R}
    wall = {R: [] for R in a.R}
    for _ in range(a.rounds):
        for R in a.R:
            f, u = probs[R].residual_u, us[R]
            c0, t0 = time.process_time(), time.perf_counter()
            for _ in range(a.calls):
                f(u)
            cpu[R].append((time.process_time() - c0) / a.calls)
            wall[R].append((time.perf_counter() - t0) / a.calls)
    rows = {str(R): {"cpu_ms_per_call": 1e3 * min(cpu[R]), "wall_ms_per_call": 1e3 * min(wall[R]),
                     "samples": probs[R].n_samples} for R in a.R}
    ref = rows.get("24")
    if ref:
        for r in rows.values():
            r["cpu_ratio_to_R24"] = r["cpu_ms_per_call"] / ref["cpu_ms_per_call"]
    report("aft_kernel_vs_R", {"omega": w, "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                               "rows": rows, "loadavg": os.getloadavg()}, a.out)


if __name__ == "__main__":
    main()
