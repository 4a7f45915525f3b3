"""All five studies (fig3..fig7: 21 branches with stability and landmarks, plus Fig. 3's two time-integration
sweeps) serially and with 2 local worker processes, wall time and speed-up.

    python benchmarks/bench_studies.py [--out results.json] [--no-sweeps]
"""

import argparse
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import report  # noqa: E402

from hbm_core.studies import runner as studies  # noqa: E402


def timed(names, executor):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = studies.run_many(names, tmp, executor, resume=False, plot=False)
        return time.perf_counter() - t0, sum(len(r.curves) for r in res), sum(len(r.failed) for r in res)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--no-sweeps", action="store_true", help="leave out fig3's time-integration sweeps")
    a = ap.parse_args(argv)
    names = ["fig3", "fig4", "fig5", "fig6", "fig7"]
    if a.no_sweeps:
        studies.STUDIES["fig3"] = studies.Study(**{**studies.STUDIES["fig3"].__dict__, "sweeps": False})
    timed(["fig7"], studies.SerialExecutor())  # warm-up (numba caches)
    t1, n, f1 = timed(names, studies.SerialExecutor())
    with ProcessPoolExecutor(2) as ex:
        ex.submit(int, 0).result()  # start the workers
        t2, _, f2 = timed(names, ex)
    return report("studies", {"curves": n, "sweeps": not a.no_sweeps, "serial_s": t1, "two_workers_s": t2,
                              "speedup": t1 / t2, "failed": f1 + f2}, a.out)


if __name__ == "__main__":
    main()
