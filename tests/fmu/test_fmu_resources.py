"""Where the FMU runs from: a non-ASCII resources path, a missing resources folder, a non-file URI, a
non-ASCII HOME, and the host's sys.path after a run in fmpy."""

from __future__ import annotations

import json
import os
import subprocess
import sys


def test_an_fmu_run_in_fmpy_leaves_the_hosts_sys_path_as_it_was(fmu_path, tmp_path):
    """A fresh interpreter without the repo's hbm_core: the FMU used to put its cache folder (the bundled
    packages) and fmpy's extraction folder (deleted after the run) on sys.path. Now the bundle is found by
    a meta-path finder under its digest name (two builds never share code): sys.path is the same before, after and at the end,
    the host gets no plain ``hbm_core``, and what the bundled copy imports later (a PEP 562 lazy name, a
    submodule) and a second run still work."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    script = f"""
import importlib, importlib.util, json, os, sys
sys.path = [p for p in sys.path if os.path.abspath(p or '.') != {root!r}]
sys.meta_path = [f for f in sys.meta_path if 'editable' not in type(f).__module__.lower()
                 and 'editable' not in getattr(f, '__name__', '').lower()]
for k in list(sys.path_importer_cache):
    if k.startswith({root!r}):
        del sys.path_importer_cache[k]
assert importlib.util.find_spec('hbm_core') is None
from fmpy import simulate_fmu
before = list(sys.path)
r1 = simulate_fmu({fmu_path!r}, start_values={{'omega': 0.7}}, stop_time=2.0, output_interval=0.1, output=['x'])
after = list(sys.path)
name = [m for m in sys.modules if m.startswith('hbm_core_') and '.' not in m][0]
bundled = sys.modules[name]
lazy = bundled.frequency_response.__name__
importlib.import_module(name + '.timedomain.sweeps')
r2 = simulate_fmu({fmu_path!r}, start_values={{'omega': 0.7}}, stop_time=2.0, output_interval=0.1, output=['x'])
print(json.dumps({{'before': before, 'after': after, 'end': list(sys.path), 'file': bundled.__file__,
                  'plain': 'hbm_core' in sys.modules,
                  'same': float(r1['x'][-1]) == float(r2['x'][-1]), 'lazy': lazy}}))
"""
    env = dict(os.environ, HBM_CORE_NO_JIT="1", PYTHONPATH="", HBM_CORE_FMU_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env,
                         timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["file"].startswith(str(tmp_path / "cache"))  # the bundled copy ran
    assert res["after"] == res["before"] and res["end"] == res["before"], (res["before"], res["after"])
    assert not res["plain"]
    assert res["same"] and res["lazy"] == "frequency_response"


def test_a_non_ascii_resources_path_works_in_a_c_host(unzipdir, master, tmp_path):
    """The binary's isolated interpreter has an ASCII filesystem encoding: 't_unié' failed as an
    undescribed UnicodeEncodeError. The URI is decoded to the bytes on disk (os.fsdecode)."""
    import shutil
    from fmu_helpers import run_c
    d = tmp_path / "t_unié" / "fmu"
    shutil.copytree(unzipdir, d)
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HBM_CORE_FMU_CACHE": str(tmp_path / "cache")}
    rc, out, logs, err = run_c(master, str(d), ["inst", "g", "setup", 0, "enter", "exit", "step", 0.1, "free"],
                               env=env)
    assert rc == 0 and "inst 0 ok" in out and "step ok" in out, (out, err[-2000:])


def test_a_missing_resources_folder_is_described(unzipdir, master, tmp_path):
    import shutil
    from fmu_helpers import run_c
    d = tmp_path / "fmu"
    shutil.copytree(os.path.join(unzipdir, "binaries"), d / "binaries")
    shutil.copy(os.path.join(unzipdir, "modelDescription.xml"), d)
    rc, out, logs, err = run_c(master, str(d), ["inst", "g"])
    assert "inst 0 null" in out, out
    assert any("is fmuResourceLocation the FMU's resources folder?" in m and str(d) in m for m in logs), logs
    assert not any("could not be described" in m for m in logs), logs


def test_an_http_resource_location_is_described(unzipdir, master):
    from fmu_helpers import run_c
    uri = "http://example.org/fmu/resources"
    rc, out, logs, err = run_c(master, str(unzipdir), ["uri", uri, "inst", "g"])
    assert "inst 0 null" in out, out
    assert any(f"fmuResourceLocation {uri} is not a local file: URI" in m for m in logs), logs


def test_a_non_ascii_home_is_printable_in_the_log():
    from fmu_src import runtime
    garbled = os.fsdecode("/home/jos\u00e9".encode("utf-8")) if sys.getfilesystemencoding() == "ascii" else \
        "/home/jos" + "\udcc3\udca9"  # what an ASCII interpreter makes of the UTF-8 bytes of 'josé'
    msg = runtime._Msg(1, "logInit", f"cached in {garbled}/.cache")
    assert msg.msg == "cached in /home/josé/.cache"
    msg.msg.encode("utf-8")
