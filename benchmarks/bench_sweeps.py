"""Time-integration sweeps: the bifurcation diagram of docs/validation.md (up and down sweeps with
period detection, hbm_core.timedomain.bifurcation.diagram) over N baseline frequencies, wall time and
seconds per sweep point, with a fingerprint of the result (every point's RMS and Poincare
samples) so that a before/after pair shows the numbers did not change.

    python benchmarks/bench_sweeps.py [--points 40] [--repeat 3] [--out results.json]
"""

import argparse
import hashlib
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import best_of, report  # noqa: E402

import hbm_core as hc  # noqa: E402
from hbm_core.timedomain.bifurcation import diagram  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=40, help="frequencies from 0.2 to 2.5 (docs/validation.md: 116)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    p = hc.baseline()
    om = np.round(np.linspace(0.2, 2.5, a.points), 4)
    diagram(p, om[:2])   # compile / load the kernels
    best, median, pts = best_of(lambda: diagram(p, om), a.repeat)
    text = json.dumps([[q.omega, q.direction, q.period, repr(q.rms), repr(q.lyapunov), [repr(v) for v in q.poincare]]
                       for q in pts])
    row = {"points": a.points, "sweep_points": len(pts), "best_s": best, "median_s": median,
           "s_per_sweep_point": best / len(pts),
           "fingerprint": hashlib.sha256(text.encode()).hexdigest()[:16]}
    report("bifurcation diagram (time-integration sweeps)", {"rows": [row]}, a.out)


if __name__ == "__main__":
    main()
