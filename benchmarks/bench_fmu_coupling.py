"""C-host step cost of the FMU by coupling mode: coupling = speed (the compiled entry points; the default
FMU as every earlier version ran it) and coupling = flanges (the two-flange pair; it steps through the
Python slave), at omega~ = 0.6 and a communication step of T/50, one fmi2DoStep and one fmi2GetReal per step
(tests/fmi2_master.c's ``bench``: a monotonic clock around the steps only, so the host's start is not in it).

    python benchmarks/bench_fmu_coupling.py [--fmu NAME=UNZIPDIR ...] [--rounds 3] [--steps 10000] [--read x]

Without --fmu it builds this checkout's FMU. With several (e.g. ``before=/tmp/base_unzip after=...``) the
rounds interleave them (before, after, before, after, ...), so a change of the machine's load hits both; an
FMU without ``coupling`` (an earlier version) is run in speed mode only. ``--read NAME``: the variable flanges
mode reads each step (default x; e.g. pinion_speed_out, a flange port); speed mode reads x.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

W = 0.6


def c_host(master, unzip, mode, n, repeat, read="x"):
    """Seconds per step of ``repeat`` runs of n steps (after one warm-up run) in one C-host process."""
    from fmpy import read_model_description
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if mode == "speed":   # dimensionless, omega input: as benchmarks/bench_fmu.py
        h = 2 * 3.141592653589793 / W / 50
        head = ["setr", vr["omega"], W]
    else:                 # SI: the pinion at the speed of omega~ = 0.6, balanced torques (the start values)
        wn = 2175.3160689885963                               # omega_n at the start values [rad/s]
        h = 2 * 3.141592653589793 / (W * wn) / 50
        head = ["seti", vr["coupling_int"], 2, "seti", vr["units_int"], 2,
                "setr", vr["pinion_speed_start"], W * wn / 10]
    cmd = [master, unzip, md.coSimulation.modelIdentifier, md.guid, "inst", "g", *head, "setup", 0, "enter",
           "exit"] + ["bench", n, h, vr[read if mode == "flanges" else "x"]] * (repeat + 1) + ["free"]
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                       env={"PATH": os.environ.get("PATH", "")}, timeout=3600)
    assert r.returncode == 0, r.stderr[-2000:]
    ts = [float(ln.split()[2]) / n for ln in r.stdout.splitlines() if ln.startswith("bench ok")]
    assert len(ts) == repeat + 1, r.stdout[-2000:]
    return ts[1:]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", action="append", default=[], help="NAME=UNZIPDIR (repeatable)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--read", default="x", help="the variable flanges mode reads each step")
    a = ap.parse_args(argv)
    from fmpy import extract, read_model_description
    from fmu_helpers import c_master
    tmp = tempfile.mkdtemp(prefix="bench_coupling_")
    fmus = dict(f.split("=", 1) for f in a.fmu)
    if not fmus:
        from fmu_src.build import build
        fmus = {"this": extract(str(build(tmp, validate=False, quiet=True)[0]))}
    master = c_master(tmp)
    runs = {}
    for _ in range(a.rounds):
        for name, unzip in fmus.items():
            names = {v.name for v in read_model_description(unzip).modelVariables}
            for mode in ("speed", "flanges") if "coupling" in names else ("speed",):
                runs.setdefault(f"{name} {mode}", []).extend(c_host(master, unzip, mode, a.steps, a.repeat, a.read))
    print(f"load {os.getloadavg()[0]:.1f}; flanges mode reads {a.read}; us per step (best, median of {a.rounds} x {a.repeat} runs of "
          f"{a.steps} steps):")
    ref = min(next(iter(runs.values())))
    for k, ts in runs.items():
        print(f"  {k:20s} {1e6 * min(ts):9.2f} {1e6 * statistics.median(ts):9.2f}   x {min(ts) / ref:.3f}")


if __name__ == "__main__":
    main()
