"""hbm-core against pyHarm-os, the best Python peer, on the same 1-DOF clearance problem.

    python benchmarks/bench_peers.py [--rounds 3] [--nh 10 20] [--venv DIR] [--state-tol off] [--out results.json]

The problem: x'' + 2 zeta x' + f(x) = F0 + A omega^2 cos(omega t), f(x) = x - 1 (x > 1), 0 (|x| <= 1),
x + 1 (x < -1), zeta = 0.05, F0 = 0.1, A = 0.02, omega 0.3-2.0, H = 10 and 20 harmonics. In Eq. (31a),
with all series empty, r_k = r_da = r_p = r_g = 1 and sigma = S (here 1): zeta_p = zeta / (1 + S),
Tp = F0 / (1 + S), e = (A, 0) (then -e'' = A omega^2 cos(omega t)).

pyHarm (``peers_pyharm.py``, its input as the steering measured it: arc-length corrector, tangent
predictor, acceptance step sizer, scipy root, ds_max 0.02, 16 H time samples; no stability) runs in a
worker process of a throwaway venv made here (``pip install pyharm-os``; ``--venv DIR`` keeps and reuses
one). hbm-core runs in this process with its defaults, in three configurations: stability + default
detached-branch search (what a user gets), stability without the search, neither. ``--state-tol off``:
every point at the fixed H, like pyHarm (the default: hbm-core's default tolerance, adaptive harmonics).

Both on process CPU time (``time.process_time`` inside each process), one BLAS thread
(OPENBLAS_NUM_THREADS=1 etc., set before numpy loads, inherited by the worker), each after a warm-up run,
in interleaved rounds (pyHarm, then each hbm-core configuration, per H, per round); the minimum over the
rounds is reported and the ratio is pyHarm / hbm-core. The curves are checked to agree: the distance of
every pyHarm point (omega, RMS) to hbm-core's curve (the polyline through its points, both axes
unscaled), max and root-mean-square.
"""

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"   # before numpy is imported; the pyHarm worker inherits it

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from common import report  # noqa: E402

import hbm_core as hc  # noqa: E402

ZETA, F0, A, S = 0.05, 0.1, 0.02, 1.0
WMIN, WMAX = 0.3, 2.0
CONFIGS = {"stability + default search": dict(stability=True, search="default"),
           "stability, search none": dict(stability=True, search="none"),
           "no stability, search none": dict(stability=False, events=False, search="none")}


def peers_params():
    """The peers' problem in Eq. (31a)'s terms (see the module docstring)."""
    return hc.Params(Tp=F0 / (1.0 + S), zeta=ZETA / (1.0 + S), sigma=S, r_k=1.0, r_da=1.0, r_p=1.0, r_g=1.0,
                     k_d=(), k_c=(), c_d=(), c_c=(), lambda_pd=(), lambda_pc=(), lambda_gd=(), lambda_gc=(),
                     e=(A, 0.0))


def make_venv(path):
    """A venv with pyharm-os at ``path`` (made once; reused if it imports pyHarm)."""
    py = os.path.join(path, "bin", "python")
    if os.path.exists(py):
        with tempfile.TemporaryDirectory() as tmp:   # importing pyHarm writes a .pyHarm folder into the cwd
            if subprocess.run([py, "-c", "import pyHarm"], capture_output=True, cwd=tmp).returncode == 0:
                return py
    print(f"making a venv with pyharm-os in {path} (a few minutes) ...", file=sys.stderr, flush=True)
    subprocess.run([sys.executable, "-m", "venv", path], check=True)
    subprocess.run([py, "-m", "pip", "install", "-q", "pyharm-os"], check=True)
    return py


class PyHarm:
    """The pyHarm worker process (peers_pyharm.py): one run per request."""

    def __init__(self, py, cwd):
        # in a folder of its own: pyHarm writes a .pyHarm folder into its working directory
        self.p = subprocess.Popen([py, os.path.join(HERE, "peers_pyharm.py")], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=cwd)

    def run(self, nh):
        self.p.stdin.write(f"{nh}\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError("the pyHarm worker died")
        return json.loads(line)

    def close(self):
        self.p.stdin.write("\n")
        self.p.stdin.close()
        self.p.wait(timeout=60)


def hbm_run(p, nh, cfg):
    c, t = time.process_time(), time.perf_counter()
    br = hc.frequency_response(p, WMIN, WMAX, harmonics=nh, **cfg)
    return time.process_time() - c, time.perf_counter() - t, br


def curve_distance(w_ref, r_ref, w, r):
    """Distance of each point (w, r) to the polyline through (w_ref, r_ref)."""
    P = np.stack([w, r], axis=1)
    A0 = np.stack([w_ref[:-1], r_ref[:-1]], axis=1)
    D = np.stack([np.diff(w_ref), np.diff(r_ref)], axis=1)
    L2 = np.maximum(np.sum(D ** 2, axis=1), 1e-300)
    s = np.clip(np.einsum("pk,sk->ps", P, D) / L2 - np.sum(A0 * D, axis=1) / L2, 0.0, 1.0)
    Q = A0[None, :, :] + s[:, :, None] * D[None, :, :]
    return np.min(np.linalg.norm(P[:, None, :] - Q, axis=2), axis=1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--nh", type=int, nargs="+", default=[10, 20])
    ap.add_argument("--venv", default=None, help="keep pyHarm's venv here and reuse it (default: a temporary one)")
    ap.add_argument("--state-tol", default=None, help='"off": fixed H, like pyHarm (default: the library default)')
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    configs = {k: dict(v, **({} if a.state_tol is None else {"state_tol": a.state_tol})) for k, v in CONFIGS.items()}
    tmp = None if a.venv else tempfile.mkdtemp(prefix="pyharm_venv_")
    work = tempfile.mkdtemp(prefix="pyharm_run_")
    try:
        peer = PyHarm(make_venv(a.venv or tmp), work)
        pyharm_version = subprocess.run([peer.p.args[0], "-c", "import importlib.metadata as m; "
                                         "print(m.version('pyharm-os'))"], capture_output=True, text=True).stdout.strip()
        p = peers_params()
        cpu = {(nh, k): [] for nh in a.nh for k in ["pyHarm", *CONFIGS]}
        curves = {}
        load0 = os.getloadavg()
        for nh in a.nh:   # warm-up: imports, numba compilation, caches
            peer.run(nh)
            for cfg in configs.values():
                hbm_run(p, nh, cfg)
        for rnd in range(a.rounds):
            for nh in a.nh:
                r = peer.run(nh)
                cpu[(nh, "pyHarm")].append(r["cpu"])
                curves[(nh, "pyHarm")] = r
                for name, cfg in configs.items():
                    c, _, br = hbm_run(p, nh, cfg)
                    cpu[(nh, name)].append(c)
                    curves[(nh, name)] = br
        peer.close()
        rows = {}
        for nh in a.nh:
            ph = curves[(nh, "pyHarm")]
            br = curves[(nh, "stability + default search")]
            d = curve_distance(br.omega, br.rms, np.array(ph["omega"]), np.array(ph["rms"]))
            t_peer = min(cpu[(nh, "pyHarm")])
            row = {"pyHarm": {"cpu_s_min": t_peer, "cpu_s_all": cpu[(nh, "pyHarm")], "points": len(ph["omega"])},
                   "curves_agree": {"max_distance": float(d.max()), "rms_distance": float(np.sqrt(np.mean(d ** 2))),
                                    "max_rms": float(np.max(br.rms)), "hbm_core_points": len(br.points),
                                    "hbm_core_success": br.success, "detached": len(br.detached)}}
            for name in CONFIGS:
                t = min(cpu[(nh, name)])
                row[name] = {"cpu_s_min": t, "cpu_s_all": cpu[(nh, name)], "ratio_pyharm_over_hbm_core": t_peer / t}
            rows[f"H{nh}"] = row
        out = report("peers", {"pyharm_os": pyharm_version, "rounds": a.rounds, "state_tol": a.state_tol,
                               "rows": rows, "loadavg_before": load0, "loadavg_after": os.getloadavg()}, a.out)
        print(f"\n{'':4} {'configuration':28} {'hbm-core CPU s':>15} {'pyHarm CPU s':>13} {'ratio':>7}")
        for key, row in out["rows"].items():
            for name in CONFIGS:
                print(f"{key:4} {name:28} {row[name]['cpu_s_min']:15.3f} {row['pyHarm']['cpu_s_min']:13.3f} "
                      f"{row[name]['ratio_pyharm_over_hbm_core']:6.2f}x")
            c = row["curves_agree"]
            print(f"{key:4} curves: pyHarm's {row['pyHarm']['points']} points lie within {c['max_distance']:.2e} "
                  f"(RMS {c['rms_distance']:.2e}) of hbm-core's curve (peak RMS {c['max_rms']:.4f})")
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
