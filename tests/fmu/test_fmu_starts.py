"""build-fmu --start: an FMU whose start values are the user's (here: the gear pair between two flanges),
so that a master that sets nothing (FMUChecker, a tool that only reads the model description) runs it as
configured. The start values are in the model description, the documentation and the slave's own defaults;
a bad one, or a combination that cannot start, is refused at the build in one line (exit 2)."""

import json
import os
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description

from fmu_helpers import run_c
from fmu_src.si import PHYSICAL_DEFAULTS

D = PHYSICAL_DEFAULTS
N = D["lambda_gd1"] / D["lambda_pd1"]
TP = 60.0                                   # N.m on the pinion, its balance on the gear (Eq. 31e)
STARTS = ["units=physical", "coupling=flanges", f"pinion_torque={TP}", f"gear_torque={TP * N!r}",
          "pinion_speed_start=120"]


@pytest.fixture(scope="module")
def flanges_fmu(tmp_path_factory, build_cache):
    from hbm_core.cli import main
    out = tmp_path_factory.mktemp("starts")
    args = ["build-fmu", "--out", str(out), "--no-discover", "-q"]
    for s in STARTS:
        args += ["--start", s]
    assert main(args) == 0
    return str(out / "HypoidGearPair.fmu")


def _outputs(vr):
    return ",".join(str(vr[n]) for n in ("x", "pinion_angle", "pinion_speed_out", "gear_angle", "gear_speed_out",
                                         "pinion_mesh_torque"))


def test_the_model_description_and_the_documentation_hold_the_start_values(flanges_fmu, fmu_path):
    md = read_model_description(flanges_fmu)
    v = {x.name: x for x in md.modelVariables}
    items = {t.name: [it.name for it in t.items] for t in md.typeDefinitions}
    assert items["Units"][int(v["units"].start) - 1] == "physical"
    assert items["Coupling"][int(v["coupling"].start) - 1] == "flanges"
    assert float(v["pinion_torque"].start) == TP and float(v["gear_torque"].start) == TP * N
    assert float(v["pinion_speed_start"].start) == 120.0
    assert v["coupling_int"].start == "0"          # the twin follows the Enumeration
    # the DefaultExperiment in seconds (units = physical): ~170 mesh periods of 2.9 ms, 29 steps each
    ex = md.defaultExperiment
    assert (float(ex.stopTime), float(ex.stepSize)) == (0.5, 1e-4)
    assert md.guid != read_model_description(fmu_path).guid
    with zipfile.ZipFile(flanges_fmu) as z:
        assert json.loads(z.read("resources/hgp_starts.json"))["coupling"] == "flanges"
        doc = z.read("documentation/index.html").decode()
        # the bundled packages are any build's: their digest (and so their compiled kernels) is the session FMU's
        digest = json.loads(z.read("resources/hgp_runtime.json"))["digest"]
    with zipfile.ZipFile(fmu_path) as z:
        assert json.loads(z.read("resources/hgp_runtime.json"))["digest"] == digest
    assert "flanges" in doc


def test_a_master_that_sets_nothing_runs_it_as_one_that_sets_the_same_values(flanges_fmu, unzipdir, vr, master,
                                                                              tmp_path):
    """The built FMU with no set call, and the default FMU with the same values set, in one C process (the two
    share their bundled packages): the same trajectory bit for bit, status OK throughout, and the rigid body
    turning at the start speed (a run that ignored the start values would stay in speed mode, flange ports 0)."""
    d = extract(flanges_fmu, str(tmp_path / "fmu"))
    md = read_model_description(d)
    run = ["setup", 0, "enter", "exit", "runv", 300, 1e-4, _outputs(vr), "free"]
    sets = ["seti", vr["units"], vr["units=physical"], "seti", vr["coupling"], vr["coupling=flanges"],
            "setr", vr["pinion_torque"], TP, "setr", vr["gear_torque"], repr(TP * N),
            "setr", vr["pinion_speed_start"], 120]
    cmds = ["inst", "a", *sets, *run, "fmu", d, md.coSimulation.modelIdentifier, md.guid, "inst", "b", *run]
    rc, out, log, err = run_c(master, unzipdir, cmds, env={"PATH": "/usr/bin:/bin",
                                                           "HBM_CORE_FMU_CACHE": str(tmp_path / "c")})
    assert rc == 0 and out.count("runv ok") == 2, err[-3000:]
    assert not [m for m in log if " warning " in m or " error " in m], log
    k = out.index("fmu ok")
    a = np.array([[float(t) for t in ln.split()[1:]] for ln in out[:k] if ln.startswith("v ")])
    b = np.array([[float(t) for t in ln.split()[1:]] for ln in out[k:] if ln.startswith("v ")])
    assert a.shape == (300, 7) and np.array_equal(a, b)
    t, angle, speed = b[:, 0], b[:, 2], b[:, 3]
    assert speed == pytest.approx(120.0, rel=0.02)
    assert angle[-1] == pytest.approx(120.0 * t[-1], rel=0.02)


@pytest.mark.parametrize("start, words", [
    ("zeta=-1", "zeta = -1.0 is invalid: must be >= 0"),
    ("coupling=rigid", "coupling = 'rigid' is invalid: must be speed or flanges"),
    ("no_such=1", "--start = 'no_such=1' is invalid: must be NAME=VALUE, NAME a parameter or an input"),
    ("x_m=1", "NAME a parameter or an input"),                           # an output
    ("config_file=/home/me/pair.toml", "config_file is a path on the machine that runs the FMU"),
    ("coupling_int=2", "set the Enumeration coupling itself"),
    ("hbm_harmonics=0", "hbm_harmonics = 0 is invalid: must be an integer 1 ..."),
    # a combination: flanges needs units = physical, found by starting the FMU at the build
    ("coupling=flanges", "the FMU does not start at these start values: initialisation failed: coupling = "
                         "'flanges' is invalid: needs units = physical"),
])
def test_a_bad_start_value_is_refused_in_one_line_and_nothing_is_built(start, words, tmp_path, capsys):
    from hbm_core.cli import main
    assert main(["build-fmu", "--out", str(tmp_path / "d"), "--no-discover", "-q", "--start", start]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not os.path.exists(tmp_path / "d" / "HypoidGearPair.fmu")
