"""Start-up and first-run times of whole processes, as a user meets them.

Each row runs a command in a fresh process and times it from the outside (wall clock), next to
`python -c pass` and to the floor that any numerical command pays (numpy + numba + one cached kernel).
"warm" rows use the numba cache as it is (run once first to fill it); "cold" rows give every run an
empty cache (NUMBA_CACHE_DIR=<new temporary folder>), which is what the first run after an install
sees. Each cold row then runs the same command again with the cache it filled, to check that the
cache is reused (the second run must not print the compile notice and must be fast). The load
average is recorded next to every row: the machine is shared.

    python benchmarks/bench_startup.py [--repeat 7] [--cold-repeat 2] [--suite] [--baseline PYTHON] [--out F]

``--baseline`` runs every row also with another install's python (e.g. a venv of an earlier commit),
alternating with this one, for before/after figures taken under the same load.

``--suite`` also times the test suite (``python -m pytest -q``, warm cache), the README's statement.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import report  # noqa: E402

PY = sys.executable
HBM = os.path.join(os.path.dirname(PY), "hbm-core")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTICE = "compiling the numerical kernels"

FLOOR = """
import numba
@numba.njit(cache=True)
def f(x):
    return x + 1.0
f(1.0)
"""


def _run(cmd, env=None, cwd=None):
    # a neutral folder: `python -c` puts the working directory first on sys.path
    cwd = cwd or tempfile.gettempdir()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr[-2000:]}")
    return dt, r


def _row(name, argv, n, builds, fresh_cache=False, cwd=None):
    """Run argv (its first word "python" or "hbm-core") n times for every build, alternating between the
    builds so that the machine's load drifts over all of them alike."""
    load = os.getloadavg()[0]
    res = {b: {"all_s": [], "compile_notice": [], "second_run_same_cache": []} for b in builds}
    for _ in range(n):
        for b, (py, hbm) in builds.items():
            cmd = [{"python": py, "hbm-core": hbm}.get(argv[0], argv[0])] + argv[1:]
            e = dict(os.environ)
            if fresh_cache:
                e["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="hbm_bench_numba_")
            dt, r = _run(cmd, e, cwd)
            res[b]["all_s"].append(dt)
            res[b]["compile_notice"].append(NOTICE in r.stderr)
            if fresh_cache:   # the same command again on the cache it just filled
                dt2, r2 = _run(cmd, e, cwd)
                res[b]["second_run_same_cache"].append({"seconds": dt2, "compile_notice": NOTICE in r2.stderr})
    row = {"row": name, "command": " ".join(argv), "cache": "empty (fresh NUMBA_CACHE_DIR)" if fresh_cache
           else "warm", "runs": n, "load_1min_before": load, "load_1min_after": os.getloadavg()[0]}
    text = f"{name:44s}"
    for b, d in res.items():
        d["best_s"], d["median_s"] = min(d["all_s"]), statistics.median(d["all_s"])
        if not fresh_cache:
            del d["second_run_same_cache"]
        row[b] = d
        text += f" | {b}: best {d['best_s']:6.3f} median {d['median_s']:6.3f}"
        if fresh_cache:
            again = d["second_run_same_cache"]
            text += f" (again: {min(x['seconds'] for x in again):.2f} s, notice {any(x['compile_notice'] for x in again)})"
    print(text + f"  [load {load:.2f}]", file=sys.stderr, flush=True)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7, help="runs of each warm row (best and median)")
    ap.add_argument("--cold-repeat", type=int, default=2, help="runs of each cold row, each in an empty cache")
    ap.add_argument("--suite", action="store_true", help="also time the test suite (minutes)")
    ap.add_argument("--baseline", metavar="PYTHON",
                    help="the python of another install (e.g. an earlier commit's venv): every row runs for both, "
                         "alternately")
    ap.add_argument("--out", help="write the results as JSON")
    a = ap.parse_args(argv)
    builds = {"this": (PY, HBM)}
    if a.baseline:
        builds = {"baseline": (a.baseline, os.path.join(os.path.dirname(a.baseline), "hbm-core")), **builds}
    work = tempfile.mkdtemp(prefix="hbm_bench_startup_")
    out = lambda name: os.path.join(work, name)  # noqa: E731
    for py, hbm in builds.values():   # fill the numba caches for the warm rows, and the FMU build's kernel
        _run([hbm, "frf", "--out", out("warmup"), "-q"])   # cache for `run` (its FMU's kernels compile at
        _run([hbm, "run", "--out", out("warmup_run"), "-q"])   # build once per source digest)
    floor = out("floor_kernel.py")   # numba caches only functions defined in a file
    with open(floor, "w") as fh:
        fh.write(FLOOR)
    for py, _ in builds.values():
        _run([py, floor])
    n = a.repeat
    rows = [
        _row("python -c pass", ["python", "-c", "pass"], n, builds),
        _row("python -c 'import numpy'", ["python", "-c", "import numpy"], n, builds),
        _row("floor: numba + one cached kernel", ["python", floor], n, builds),
        _row("hbm-core --help", ["hbm-core", "--help"], n, builds),
        _row("python -c 'import hbm_core'", ["python", "-c", "import hbm_core"], n, builds),
        _row("hbm-core frf (baseline)", ["hbm-core", "frf", "--out", out("frf"), "-q"], n, builds),
        _row("hbm-core frf --plot", ["hbm-core", "frf", "--out", out("frfp"), "--plot", "-q"], max(3, n // 2),
             builds),
        _row("hbm-core run", ["hbm-core", "run", "--out", out("run"), "-q"], max(2, n // 3), builds),
        _row("first hbm-core frf (empty numba cache)", ["hbm-core", "frf", "--out", out("frf_cold")],
             a.cold_repeat, builds, fresh_cache=True),
        _row("first hbm-core run (empty numba cache)", ["hbm-core", "run", "--out", out("run_cold")],
             a.cold_repeat, builds, fresh_cache=True),
    ]
    if a.suite:
        rows.append(_row("test suite: python -m pytest -q", ["python", "-m", "pytest", "-q", "-p",
                                                               "no:cacheprovider"], 1, {"this": builds["this"]},
                         cwd=ROOT))
    return report("startup", {"rows": rows}, a.out)


if __name__ == "__main__":
    main()
