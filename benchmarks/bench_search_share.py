"""The detached-branch search's share of a default frequency_response call (issue 31: <= 20 %).

    python benchmarks/bench_search_share.py [--rounds 5] [--tree NAME=DIR ...] [--out results.json]

Share = (CPU of the default call - CPU of the same call with ``search="none"``) / CPU of the default call,
each the minimum over the rounds, on process CPU time (``time.process_time``), one BLAS thread
(OPENBLAS_NUM_THREADS=1 etc., set before numpy loads); also the search's own CPU (``hbm_core.frf.detached.search``
timed inside the default call, minimum over the rounds) and its ratio to the none call, less noisy on a loaded
machine than the difference. The problems: the built-in baseline (Table 1) over
0.2-2.5 at R = 24 with stability and landmarks, and the peers' 1-DOF clearance problem of bench_peers.py
over 0.3-2.0 at H10 and H20. Each call is warmed up once (numba compilation, caches).

``--tree NAME=DIR`` (repeatable): each checkout DIR runs in a worker process of its own (``PYTHONPATH=DIR``,
this interpreter), and the rounds interleave the trees (round r: every tree's none, default calls of every
problem, the trees in turn), so that before and after see the same load. Without ``--tree`` this checkout
runs in this process. The load average is recorded before and after: the machine is shared, compare the
shares and ratios, not the seconds.
"""

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"   # before numpy is imported; the workers inherit it

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.abspath(os.path.dirname(__file__))

PROBLEMS = ("baseline", "peers H10", "peers H20")


def _problem(name):
    import hbm_core as hc
    if name == "baseline":
        return hc.baseline(), 0.2, 2.5, {}
    sys.path.insert(0, HERE)
    from bench_peers import WMAX, WMIN, peers_params
    return peers_params(), WMIN, WMAX, {"harmonics": int(name.split("H")[1])}


_SEARCH_CPU = [0.0]


def _timed_search():
    """Wrap hbm_core.frf.detached.search (the search proper, without tracing the primary branch) with a
    process-CPU clock: its own cost, beside the difference of the two calls."""
    from hbm_core.frf import detached
    inner = detached.search

    def search(*a, **k):
        c = time.process_time()
        try:
            return inner(*a, **k)
        finally:
            _SEARCH_CPU[0] += time.process_time() - c
    detached.search = search


def run(name, search):
    """CPU seconds of one call and of the search inside it; the search's seeds and the message's search part."""
    import hbm_core as hc
    p, lo, hi, kw = _problem(name)
    _SEARCH_CPU[0] = 0.0
    c = time.process_time()
    br = hc.frequency_response(p, lo, hi, search=search, **kw)
    cpu = time.process_time() - c
    said = [s for s in br.message.split("; ") if s.startswith("detached-branch search")]
    return {"cpu": cpu, "search_cpu": _SEARCH_CPU[0], "seeds": br.search.get("seeds"), "branches": len(br.detached),
            "said": said[0] if said else ""}


def worker():
    """Line protocol: 'problem|search' -> one JSON line; an empty line ends."""
    _timed_search()
    for line in sys.stdin:
        line = line.strip()
        if not line:
            break
        name, search = line.split("|")
        print(json.dumps(run(name, search)), flush=True)


class Tree:
    def __init__(self, name, path):
        self.name, self.path = name, os.path.abspath(path)
        env = dict(os.environ, PYTHONPATH=self.path)
        self.p = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--worker"], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env=env, cwd=self.path)
        commit = subprocess.run(["git", "-C", self.path, "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", self.path, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        self.commit = commit + (" (modified)" if dirty else "")

    def run(self, name, search):
        self.p.stdin.write(f"{name}|{search}\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"the worker of {self.name} died")
        return json.loads(line)

    def close(self):
        self.p.stdin.write("\n")
        self.p.stdin.close()
        self.p.wait(timeout=60)


class Here:
    name, commit = "this checkout", ""

    def __init__(self):
        _timed_search()

    def run(self, name, search):
        return run(name, search)

    def close(self):
        pass


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--tree", action="append", default=[], help="NAME=DIR: a checkout run in a worker of its own")
    ap.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=PROBLEMS)
    ap.add_argument("--out")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return worker()
    trees = [Tree(*t.split("=", 1)) for t in a.tree] or [Here()]
    cpu = {(t.name, pr, s): [] for t in trees for pr in a.problems for s in ("none", "default")}
    search_cpu = {(t.name, pr): [] for t in trees for pr in a.problems}
    said = {}
    load0 = os.getloadavg()
    try:
        for t in trees:              # warm-up
            for pr in a.problems:
                for s in ("none", "default"):
                    t.run(pr, s)
        for _ in range(a.rounds):
            for pr in a.problems:
                for t in trees:
                    for s in ("none", "default"):
                        r = t.run(pr, s)
                        cpu[(t.name, pr, s)].append(r["cpu"])
                        if s == "default":
                            said[(t.name, pr)] = r["said"]
                            search_cpu[(t.name, pr)].append(r["search_cpu"])
    finally:
        for t in trees:
            t.close()
    load1 = os.getloadavg()
    rows = {}
    for t in trees:
        for pr in a.problems:
            n, d = min(cpu[(t.name, pr, "none")]), min(cpu[(t.name, pr, "default")])
            sc = min(search_cpu[(t.name, pr)])
            rows[f"{t.name}/{pr}"] = {"tree": t.name, "commit": t.commit, "problem": pr, "cpu_none_s": n,
                                      "cpu_default_s": d, "search_share": (d - n) / d, "search_cpu_s": sc,
                                      "search_cpu_over_none": sc / n, "search_cpu_all": search_cpu[(t.name, pr)],
                                      "cpu_none_all": cpu[(t.name, pr, "none")],
                                      "cpu_default_all": cpu[(t.name, pr, "default")], "message": said[(t.name, pr)]}
    sys.path.insert(0, HERE)
    from common import report
    out = report("search_share", {"rounds": a.rounds, "rows": rows, "loadavg_before": load0, "loadavg_after": load1},
                 a.out)
    print(f"\n{'tree':14} {'problem':10} {'none CPU s':>10} {'default CPU s':>13} {'search share':>12} "
          f"{'search CPU s':>12} {'/ none':>7}")
    for r in out["rows"].values():
        print(f"{r['tree']:14} {r['problem']:10} {r['cpu_none_s']:10.3f} {r['cpu_default_s']:13.3f} "
              f"{100 * r['search_share']:11.1f} % {r['search_cpu_s']:12.4f} {100 * r['search_cpu_over_none']:6.1f} %")
    print(f"load average {load0[0]:.1f} before, {load1[0]:.1f} after")


if __name__ == "__main__":
    main()
