"""What an rpm x torque map costs against the frequency responses it is made of (issue 30, item 3).

The light-load pair (9/41, b = 50 µm) at 10 torques evenly spaced over 10-100 N m, 500-10000 pinion rpm (folds,
contact loss and a period doubling at the light end), R = 24:

* ``frf x 10``: the 10 frequency responses one after the other, in this process (``compute_torque``, the map's
  own task: frequency_response with the SI columns);
* ``map, 1 worker``: ``rpm_torque_map`` with the serial executor (what ``hbm-core map --workers 1`` runs);
* ``map, 2 workers``: ``rpm_torque_map`` on a fresh ``ProcessPoolExecutor(2)``, started inside the timing (what
  ``--workers 2`` pays: the workers' imports and numba cache loads too). Its CPU time is this process's plus the
  workers' (``RUSAGE_CHILDREN`` after the pool is joined).

Process CPU time and wall time, in interleaved rounds (A, B, C, A, B, C, ...), medians; numba's kernels are
loaded (warm-up) before the first round; ``OPENBLAS_NUM_THREADS=1`` unless set.

    python benchmarks/bench_map.py [--rounds 5] [--out results.json]
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import report  # noqa: E402

import numpy as np  # noqa: E402

import hbm_core as hc  # noqa: E402
from hbm_core.studies import maps  # noqa: E402

RPM = (500.0, 10000.0)
TORQUE = (10.0, 100.0)
N = 10


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def frf_each(gp):
    for T in np.linspace(*TORQUE, N):
        maps.compute_torque(gp, float(T), *RPM, 24)


def map_serial(gp):
    m = hc.rpm_torque_map(gp, RPM, TORQUE, N)
    assert m.success, m.message


def map_two(gp):
    with ProcessPoolExecutor(2) as ex:
        m = hc.rpm_torque_map(gp, RPM, TORQUE, N, executor=ex)
    assert m.success, m.message


def timed(fn, gp):
    c0, k0, w0 = time.process_time(), _children_cpu(), time.perf_counter()
    fn(gp)
    return time.process_time() - c0 + _children_cpu() - k0, time.perf_counter() - w0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    gp = hc.gear_pair_preset("light-load")
    maps.compute_torque(gp, 10.0, *RPM, 24)   # warm-up: the numba kernels loaded
    cases = {"frf x 10": frf_each, "map, 1 worker": map_serial, "map, 2 workers": map_two}
    got = {k: [] for k in cases}
    for _ in range(a.rounds):
        for k, fn in cases.items():
            got[k].append(timed(fn, gp))
    res = {"torques": N, "rpm": list(RPM), "torque_Nm": list(TORQUE), "rounds": a.rounds,
           "load_1min_before_after": None}
    ref_cpu = statistics.median(c for c, _ in got["frf x 10"])
    ref_wall = statistics.median(w for _, w in got["frf x 10"])
    for k, v in got.items():
        cpu, wall = statistics.median(c for c, _ in v), statistics.median(w for _, w in v)
        res[k] = {"cpu_s": cpu, "wall_s": wall, "cpu_ratio": cpu / ref_cpu, "wall_ratio": wall / ref_wall,
                  "wall_per_frf_s": wall / N, "all": v}
    res["load_1min_before_after"] = os.getloadavg()[0]
    return report("map", res, a.out)


if __name__ == "__main__":
    main()
