"""The FMU over a long life: 1000 instantiate / initialise / step / free cycles in one process, and 10^5
communication steps that stay on the HBM orbit."""

from __future__ import annotations

import gc
import os
import sys

import numpy as np

from fmu_helpers import Runner


def test_fmu_1000_lifecycles_in_one_process(unzipdir):
    """Instantiate, initialise, step, free 1000 times: our instances are released (counted) and the
    process does not grow from cycle to cycle (measured 0.3 KB per cycle with the project's binary; 63 KB while the whole
    slave lived in the script pythonfmu 0.7's binary re-executed per instance, see docs/reliability.md).
    RSS is read after glibc's malloc_trim, so that the allocator's high-water mark (a one-off ~6 MB in
    the first cycles, returned by the trim) is not counted as growth."""
    import ctypes
    trim = getattr(ctypes.CDLL(None), "malloc_trim", None)

    def rss():
        gc.collect()
        if trim is not None:
            trim(0)
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024
    for _ in range(50):
        r = Runner(unzipdir, dict(init="rest", omega=0.7))
        r.step(0.1)
        r.free()
    gc.collect()
    marks = [rss()]
    for half in range(2):
        for k in range(500):
            r = Runner(unzipdir, dict(init="rest", omega=0.7))
            for _ in range(3):
                assert r.step(0.1) == "ok"
            r.free()
        marks.append(rss())
    # growth per cycle over the second 500 (a one-off allocation in the first ones, e.g. an allocator
    # arena or a lazily filled cache of the host process, is not growth; measured alone: ~1.6 MB once,
    # then flat to 3000 cycles), and the one-off bounded
    per_cycle = (marks[2] - marks[1]) / 500
    assert marks[1] - marks[0] < 50_000, marks
    from fmu_src.cosim import GearPairCoSim
    alive = sum(type(o) is GearPairCoSim for o in gc.get_objects())  # isinstance trips on dead weak proxies
    assert alive <= 5, alive
    assert per_cycle < 10, per_cycle
    assert sys.path.count(sys.path[0]) == 1  # no sys.path entry per instance


def test_fmu_long_run_stays_on_its_hbm_orbit(unzipdir, baseline_branch):
    """10^5 communication steps (2000 mesh periods at T/50) from the HBM start at omega = 2.2."""
    from test_fmu import hbm_orbit
    w = 2.2
    prob, X, s = hbm_orbit(baseline_branch, w, "stable-max")
    run = Runner(unzipdir, dict(init="hbm", omega=w))
    h = 2 * np.pi / w / 50
    dev = 0.0
    for k in range(1, 100_001):
        assert run.step(h) == "ok"
        if k % 1000 == 0:
            dev = max(dev, abs(run.get("x") - prob.orbit(X, w * run.t)[0]))
    run.free()
    assert dev < 1e-5, dev
