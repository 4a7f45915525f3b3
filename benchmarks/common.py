"""Shared helpers for the benchmarks: machine description and best-of-n timing."""

import json
import os
import platform
import subprocess
import sys
import time


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numpy, scipy
    try:
        import numba
        nb = numba.__version__
    except ImportError:
        nb = None
    return {"cpu": cpu, "cores": os.cpu_count(), "python": sys.version.split()[0], "numpy": numpy.__version__,
            "scipy": scipy.__version__, "numba": nb, "platform": platform.platform()}


def best_of(fn, n=5):
    ts = []
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return ts[0], ts[len(ts) // 2], out


def report(name, data, out=None):
    data = {"benchmark": name, "machine": machine(), **data}
    text = json.dumps(data, indent=1)
    print(text)
    if out:
        from hbm_core.common.atomic import write_text
        write_text(out, text + "\n")
    return data
