"""Python per traced point of a baseline frequency response (issue 31's target: <= 0.2 ms).

    python benchmarks/bench_python_per_point.py [none|default]

The baseline 0.2-2.5 with stability and landmarks (search "none" unless given): process CPU per call (3
calls after a warm-up, one BLAS thread), minus the time spent inside the compiled kernels (their own time
under cProfile on the CPU clock: a compiled call has no Python inside it, so its profiled time is its
time), over the points traced. An estimate, the difference of two measurements (noisy on a loaded
machine); the profiled call minus its kernels, also printed, is an upper bound (the profiler's own
overhead lands on the Python side).
"""

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

import cProfile  # noqa: E402
import pstats  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import hbm_core as hc  # noqa: E402

#: the compiled kernels (numba dispatchers called from Python), by function name
KERNELS = ("evaluate_kernel", "integrate_kernel", "shoot_kernel", "correct_kernel", "deflated_newton_kernel",
           "trig_poly_into", "extrema_kernel", "extrema_range_kernel", "series_into", "basis_into")


def main(search="none"):
    p = hc.baseline()
    hc.frequency_response(p, 0.2, 2.5, search=search)
    t = time.process_time()
    for _ in range(3):
        br = hc.frequency_response(p, 0.2, 2.5, search=search)
    cpu = (time.process_time() - t) / 3
    pr = cProfile.Profile(time.process_time)
    pr.enable()
    for _ in range(3):
        hc.frequency_response(p, 0.2, 2.5, search=search)
    pr.disable()
    ker = {}
    stats = pstats.Stats(pr)
    prof = stats.total_tt / 3
    for (_, _, name), v in stats.stats.items():
        if name in KERNELS:
            ker[name] = ker.get(name, 0.0) + v[2] / 3
    k = sum(ker.values())
    n = br.stats.get("points_traced", len(br.points))
    print(f"hbm_core from {os.path.dirname(hc.__file__)}, search {search}: CPU per call {cpu:.4f} s, in compiled "
          f"kernels {k:.4f} s ({', '.join(f'{a} {b:.4f}' for a, b in sorted(ker.items()))}), {n} points traced: "
          f"Python per traced point {(cpu - k) / n * 1e3:.3f} ms; upper bound (the profiled call minus its kernels, "
          f"the profiler's overhead included) {(prof - k) / n * 1e3:.3f} ms")


if __name__ == "__main__":
    main(*sys.argv[1:])
