"""Numerical fingerprint of the library and the FMU, for refactors that must not change a number.

    python benchmarks/fingerprint.py OUT.json            # write the fingerprint
    python benchmarks/fingerprint.py OUT.json --compare BEFORE.json [--tol 1e-10]
    python benchmarks/fingerprint.py OUT.json --compare BEFORE.json --tol 1e-10 --only-compare

Records, at full float precision (repr): the landmarks (type, omega, rms, mean) and every 10th point's
RMS of the baseline and of three other parameter sets; the SI columns of ``hbm-core frf --gear-pair
truck-axle``'s branch.csv (its rows, without the provenance sidecar); and the FMU's x(t) over 40
communication steps in both unit modes (fmpy, from rest and from the HBM start). ``--compare`` prints
the first difference of each part and exits 1 if any part differs (``--tol``: numbers by more than that,
absolute; the stability flags, event types and other strings must be identical).
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

import hbm_core as hc

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

SETS = {
    "baseline": {},
    "soft_coast": {"r_k": 0.5},
    "light_damping": {"zeta": 0.02, "Tp": 0.08},
    "asymmetric": {"r_k": 0.7, "r_da": 1.5, "r_p": 0.9, "e": [0.0, -0.3]},
}


def branch_part(params):
    br = hc.frequency_response(params, 0.2, 2.5)
    return {"success": br.success,
            "events": [[e.type, repr(e.omega), repr(e.rms), repr(e.mean)] for e in br.events],
            "rms_every_10th": [repr(pt.rms) for pt in br.points[::10]],
            "stable": "".join("s" if pt.stable else "u" for pt in br.points)}


def cli_part(tmp):
    out = os.path.join(tmp, "frf_si")
    subprocess.run([os.path.join(os.path.dirname(sys.executable), "hbm-core"), "frf", "--gear-pair", "truck-axle",
                    "--rpm", "1000", "8000", "--out", out, "--quiet"], check=True)
    with open(os.path.join(out, "branch.csv"), newline="") as fh:
        return [row for row in csv.reader(fh)]


def fmu_part(tmp):
    import numpy as np
    from fmpy import simulate_fmu
    from fmu_src.build import build
    path, problems = build(os.path.join(tmp, "dist"), validate=False, quiet=True)
    out = {}
    cases = {
        "dimensionless_rest": {"omega": 0.6},
        "dimensionless_hbm": {"omega": 0.6, "init": 3},
        "physical_rest": {"units": 2},
        "physical_hbm": {"units": 2, "init": 3, "damping_ratio": 0.3},
    }
    for name, start in cases.items():
        stop = 40 * (0.05 if start.get("units") != 2 else 1e-4)
        res = simulate_fmu(path, start_values=start, stop_time=stop,
                           step_size=stop / 40, output_interval=stop / 40, output=["x", "x_m"])
        out[name] = [repr(float(v)) for v in np.asarray(res["x"])]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--compare", default=None, help="a fingerprint written before (default: none)")
    ap.add_argument("--tol", type=float, default=0.0,
                    help="numbers may differ by this much (absolute; default 0: identical); "
                         "strings and flags must be identical")
    ap.add_argument("--only-compare", action="store_true", help="compare OUT.json with BEFORE.json, compute nothing")
    a = ap.parse_args()
    if a.only_compare:
        with open(a.out) as fh:
            fp = json.load(fh)
        sys.exit(compare(fp, a.compare, a.tol))
    fp = {}
    base = hc.baseline()
    for name, change in SETS.items():
        fp[f"branch:{name}"] = branch_part(base.replace(**change) if change else base)
    with tempfile.TemporaryDirectory() as tmp:
        fp["cli:frf_truck_axle"] = cli_part(tmp)
        fp.update({f"fmu:{k}": v for k, v in fmu_part(tmp).items()})
    with open(a.out, "w") as fh:
        json.dump(fp, fh, indent=1)
    if a.compare:
        sys.exit(compare(fp, a.compare, a.tol))


def _diff(x, y):
    """Largest absolute difference of the numbers in x and y (same structure), inf if they differ otherwise."""
    if isinstance(x, dict) and isinstance(y, dict):
        return max([_diff(x[k], y[k]) for k in x] or [0.0]) if set(x) == set(y) else float("inf")
    if isinstance(x, list) and isinstance(y, list):
        return max([_diff(u, v) for u, v in zip(x, y)] or [0.0]) if len(x) == len(y) else float("inf")
    if x == y:
        return 0.0
    try:
        return abs(float(x) - float(y))
    except (TypeError, ValueError):
        return float("inf")


def compare(fp, before_path, tol=0.0) -> int:
    """Print, part by part, whether fp equals the fingerprint in before_path (numbers to ``tol``); 1 if not."""
    with open(before_path) as fh:
        before = json.load(fh)
    bad = 0
    for k in sorted(set(before) | set(fp)):
        b, n = before.get(k), fp.get(k)
        if b == n:
            print(f"identical: {k}")
            continue
        d = _diff(b, n)
        if d <= tol:
            print(f"equal to {tol:g}: {k} (largest difference {d:.3g})")
            continue
        bad += 1
        print(f"DIFFERS: {k} (largest difference {d:.3g})")
        if isinstance(b, list) and isinstance(n, list):
            for i, (x, y) in enumerate(zip(b, n)):
                if _diff(x, y) > tol:
                    print(f"  first at [{i}]: {x} -> {y}")
                    break
        elif isinstance(b, dict) and isinstance(n, dict):
            for key in b:
                if _diff(b.get(key), n.get(key)) > tol:
                    print(f"  in {key!r}: {str(b.get(key))[:200]} -> {str(n.get(key))[:200]}")
    return 1 if bad else 0


if __name__ == "__main__":
    main()
