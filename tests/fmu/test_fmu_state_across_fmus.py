"""An FMU state belongs to the FMU that made it. Two FMUs of the project's binary in one process
(HypoidGearPair and SpeedSource) hold their states as Python objects of the same type; a state handed to
the other FMU's fmi2SetFMUstate must be refused with fmi2Error and a message, leaving the instance as it
was (SpeedSource's slave, pythonfmu's default, would otherwise take any dict and break on its next call).
Checked in the C master (a fresh process) and in fmpy (this process)."""

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

from fmu_helpers import Runner, run_c


@pytest.fixture(scope="module")
def speed_dir(tmp_path_factory):
    from fmu_src.build import build_speed_source
    path, problems = build_speed_source(tmp_path_factory.mktemp("speed"), validate=False)
    return extract(str(path))


def _ids(d):
    md = read_model_description(d)
    return md, md.coSimulation.modelIdentifier, md.guid


@pytest.mark.parametrize("direction", ["gear state into SpeedSource", "SpeedSource state into the gear pair"])
def test_a_state_of_another_fmu_is_refused_in_a_c_host(master, unzipdir, speed_dir, direction):
    gmd, gid, gguid = _ids(unzipdir)
    smd, sid, sguid = _ids(speed_dir)
    gvr = {v.name: v.valueReference for v in gmd.modelVariables}
    svr = {v.name: v.valueReference for v in smd.modelVariables}
    gear = ["inst", "g", "setup", 0, "enter", "exit"]
    speed = ["fmu", speed_dir, sid, sguid, "inst", "s", "setup", 0, "enter", "exit"]
    if direction.startswith("gear"):
        cmds = gear + ["getstate"] + speed + ["getr", svr["speed"], "setstate", "getr", svr["speed"]]
    else:
        cmds = gear + speed + ["getstate", "@0", "getr", gvr["x"], "setstate", "getr", gvr["x"]]
    rc, out, log, err = run_c(master, unzipdir, cmds, timeout=300)
    assert rc == 0, err[-3000:]
    assert "setstate error" in out, out
    said = [m for m in log if " error " in m and ("another FMU" in m or "not one of this FMU" in m
                                                  or "not a state of this FMU" in m)]
    assert said, log
    # nothing was changed: the value reads as before, with no internal error (fmi2Error puts the instance
    # in the Error state, where a master may still read values, then resets or frees it)
    i = out.index("setstate error")
    assert out[i - 1].startswith("getr ok") and out[i + 1] == out[i - 1], out
    assert not [m for m in log if "internal error" in m or "Traceback" in m], log


def test_a_state_of_another_fmu_is_refused_in_fmpy(unzipdir, speed_dir):
    g = Runner(unzipdir)
    s = Runner(speed_dir)
    state = g.fmu.getFMUState()
    with pytest.raises(FMICallException):
        s.fmu.setFMUState(state)
    assert any("another FMU" in m for _, _, m in s.log if m), s.log
    assert s.get("speed") == 100.0 and not [m for _, _, m in s.log if "internal error" in m]
    g.fmu.freeFMUState(state)
    s.free()
    g.free()
