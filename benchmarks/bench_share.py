"""The cost of a default frequency response and the detached-branch search's share of it (issue 31).

    python benchmarks/bench_share.py [--rounds 5]

On the baseline (0.2-2.5, the library's defaults) and on the peers' problem (bench_peers.py, 0.3-2.0,
H10 and H20): process CPU of a default call (stability, landmarks, search "default") and of the same with
search "none", in interleaved rounds after a warm-up, one BLAS thread. The share is (default - none) /
default of the minimum over the rounds. To compare two trees, run it alternately from each (e.g.
``PYTHONPATH=OTHER_TREE python benchmarks/bench_share.py``: PYTHONPATH is searched before the editable
install).
"""

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"   # before numpy is imported

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_peers import WMAX, WMIN, peers_params  # noqa: E402

import hbm_core as hc  # noqa: E402

CASES = {"baseline": (hc.baseline(), 0.2, 2.5, {}),
         "peers H10": (peers_params(), WMIN, WMAX, {"harmonics": 10}),
         "peers H20": (peers_params(), WMIN, WMAX, {"harmonics": 20})}


def cpu(fn):
    t = time.process_time()
    fn()
    return time.process_time() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    print(f"hbm_core from {os.path.dirname(hc.__file__)}")
    runs = {(c, s): [] for c in CASES for s in ("default", "none")}
    for c, (p, lo, hi, kw) in CASES.items():   # warm-up (compilation, caches)
        hc.frequency_response(p, lo, hi, **kw)
    for _ in range(a.rounds):
        for c, (p, lo, hi, kw) in CASES.items():
            for s in ("default", "none"):
                runs[c, s].append(cpu(lambda: hc.frequency_response(p, lo, hi, search=s, **kw)))
    for c in CASES:
        d, n = min(runs[c, "default"]), min(runs[c, "none"])
        print(f"{c:10s} default {d:.4f} s  search none {n:.4f} s  search share {100 * (d - n) / d:.1f} %  "
              f"(default median {sorted(runs[c, 'default'])[len(runs[c, 'default']) // 2]:.4f} s)")


if __name__ == "__main__":
    main()
