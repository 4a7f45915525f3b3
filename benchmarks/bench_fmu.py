"""FMU cost: a whole fmpy run at a communication step of T/50 (--steps-per-period) vs one continuous hbm_core integration of
the same span at the same tolerance (output at the same points); and the HBM initialisation time.

    python benchmarks/bench_fmu.py [--out results.json]
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from common import best_of, report  # noqa: E402

import hbm_core as hc  # noqa: E402
from hbm_core.cosim import GearPairCoSim  # noqa: E402
from hbm_core.initial import start_state  # noqa: E402
from hbm_core.timedomain import integrate  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--periods", type=int, default=200)
    ap.add_argument("--omega", type=float, default=0.6)
    ap.add_argument("--steps-per-period", type=int, default=50)
    a = ap.parse_args(argv)
    from fmpy import extract, simulate_fmu
    from fmu_src.build import build
    tmp = tempfile.mkdtemp(prefix="bench_fmu_")
    fmu, _ = build(tmp, validate=False, quiet=True)
    unzip = extract(str(fmu))
    p = hc.baseline()
    w = a.omega
    T = 2 * np.pi / w
    span = a.periods * T
    h = T / a.steps_per_period
    x0 = hc.Model(p).static_deflection()
    kw = dict(start_values={"init": "rest", "omega": w}, stop_time=span, step_size=h, output_interval=h,
              output=["x"])
    simulate_fmu(unzip, **kw)  # warm-up
    t_fmu, t_fmu_med, r = best_of(lambda: simulate_fmu(unzip, **kw), 3)
    tt = np.arange(1, int(round(span / h)) + 1) * h
    tt = tt[tt <= span]
    integrate(p, x0, 0.0, (0, 10.0), omega=w)
    t_lib, _, res = best_of(lambda: integrate(p, x0, 0.0, (0, span), omega=w, t_eval=tt, rtol=1e-8, atol=1e-10), 3)
    # the library's co-simulation layer stepped at T/50 from Python, without FMI/fmpy
    def cosim():
        s = GearPairCoSim(p)
        s.start(0.0, w, p.Tp, "rest")
        t = 0.0
        for _ in range(tt.size):
            s.step(t, h, w, p.Tp)
            t += h
        return s.x
    t_cs, _, _ = best_of(cosim, 3)
    # HBM initialisation (what exit_initialization_mode does for init = "hbm")
    start_state(p, w)
    t_init, t_init_med, st = best_of(lambda: start_state(p, w), 3)
    n = min(len(r) - 1, res.y_eval.shape[0])
    dev = float(np.max(np.abs(np.asarray(r["x"][1:n + 1]) - res.y_eval[:n, 0])))
    print("compared", n, "points; last", r["x"][n], res.y_eval[n - 1, 0], file=sys.stderr)
    return report("fmu", {
        "omega": w, "periods": a.periods, "communication_step": f"T/{a.steps_per_period}", "steps": int(tt.size),
        "fmpy_run_s": t_fmu, "continuous_hbm_core_s": t_lib, "ratio_fmu_to_continuous": t_fmu / t_lib,
        "cosim_layer_stepped_s": t_cs, "ratio_cosim_layer_to_continuous": t_cs / t_lib,
        "per_step_overhead_us": (t_fmu - t_lib) / tt.size * 1e6,
        "max_deviation_fmu_vs_continuous": dev,
        "hbm_init_s": t_init, "hbm_init_median_s": t_init_med,
    }, a.out)


if __name__ == "__main__":
    main()
