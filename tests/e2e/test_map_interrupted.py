"""An interrupted ``hbm-core map`` keeps every torque it finished, whole, and the next run reuses them (the
files untouched) and computes only the rest."""

from __future__ import annotations

import json
import os
import signal
import sys
import time

import procs
from procs import Child


def _wait_for(pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_interrupted_map_keeps_its_finished_torques_and_resumes(tmp_path):
    out = tmp_path / "m"
    cmd = [sys.executable, "-m", "hbm_core.cli", "map", "--gear-pair", "light-load", "--rpm", "500", "10000",
           "--torque", "10", "100", "--torques", "10", "--no-plot", "--out", str(out), "-q"]
    tdir = out / "torques"
    with Child(cmd, sigint_default=True) as pr:
        assert _wait_for(lambda: (tdir.exists() and len(list(tdir.glob("*.json"))) >= 2) or pr.proc.poll() is not None,
                         600), "no two torques within 600 s"
        pr.send_signal(signal.SIGINT)
        rc, _, err = pr.finish(timeout=120)
    assert rc == 130 and "interrupted" in err, (rc, err)
    assert not [f for _, _, fs in os.walk(out) for f in fs if f.endswith(".tmp")]
    done = {f.name: f.stat().st_mtime_ns for f in tdir.glob("*.json")}
    assert 2 <= len(done) < 10, sorted(done)
    for f in tdir.glob("*.json"):
        assert json.loads(f.read_text())["status"] == "ok"   # every file is whole
    assert not (out / "map.csv").exists()
    r = procs.run(cmd[:-1], timeout=600)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("(reused)") == len(done)
    for name, mtime in done.items():   # reused, not written again
        assert (tdir / name).stat().st_mtime_ns == mtime
    doc = json.loads((out / "map.json").read_text())
    assert doc["success"] and sum(t["reused"] for t in doc["torques"]) == len(done)
