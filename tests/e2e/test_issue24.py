"""Issue 24 (reliability, round three): each test failed before its fix (docs/reliability.md,
"Round three (issue 24)")."""

from __future__ import annotations

import errno
import json
import math
import os
import select
import signal
import subprocess
import sys
import time

import pytest


def _read_until(stream, pred, timeout):
    """Read a child's pipe until pred(text so far) or timeout; never blocks past the deadline."""
    buf = ""
    deadline = time.monotonic() + timeout
    fd = stream.fileno()
    while time.monotonic() < deadline and not pred(buf):
        if select.select([fd], [], [], 0.5)[0]:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            buf += chunk.decode(errors="replace")
    return buf


def _group_members(pgid) -> list:
    """The pids of a process group (from /proc: no pgrep needed)."""
    pids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                pids.append(int(d))
    return pids


def _group_alive(pgid) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


# -- item 2: Ctrl-C during study --workers 2 -------------------------------------------------------
def test_ctrl_c_to_the_process_group_of_a_study_with_two_workers_exits_130_promptly(tmp_path):
    """A terminal sends SIGINT to the whole process group: the main process and its workers."""
    out = tmp_path / "st"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    pr = subprocess.Popen([sys.executable, "-m", "hbm_core.cli", "study", "fig5", "--workers", "2",
                           "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          start_new_session=True, env=env,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    pgid = pr.pid
    try:
        # wait for the workers to be computing: two of them in the group besides the main process
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(_group_members(pgid)) < 3 and pr.poll() is None:
            time.sleep(0.2)
        assert len(_group_members(pgid)) >= 3, _read_until(pr.stderr, lambda t: False, 2)
        time.sleep(2.0)
        err = ""
        os.killpg(pgid, signal.SIGINT)
        try:
            pr.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail("study --workers 2 still runs 60 s after Ctrl-C")
        err += _read_until(pr.stderr, lambda t: False, 5)
        assert pr.returncode == 130, (pr.returncode, err[-2000:])
        assert "interrupted" in err and "Traceback" not in err, err[-2000:]
        deadline = time.monotonic() + 15  # no worker left behind
        while _group_alive(pgid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group_alive(pgid)
        for f in (out / "curves").glob("*.json"):  # finished curves are complete
            json.loads(f.read_text())
        assert not list(out.rglob("*.tmp"))
    finally:
        if _group_alive(pgid):
            os.killpg(pgid, signal.SIGKILL)
        pr.wait(timeout=10)
        pr.stdout.close()
        pr.stderr.close()


# -- item 15: init = hbm at 0.001 <= omega < 0.002 -----------------------------------------------------
@pytest.mark.parametrize("omega", [0.001, 0.0015])
def test_hbm_start_at_the_lowest_valid_frequencies_is_the_quasi_static_orbit(omega):
    """The window is widened to 0.5 omega, but never below checks.OMEGA_MIN (it asked for 0.0005, a
    value the user never gave). Far below resonance the orbit is quasi-static: x(0) is the static
    balance at the start phase (Eq. 31a without inertia and damping)."""
    import hbm_core as hc
    from hbm_core.frf import initial
    p = hc.baseline()
    s = initial.start_state(p, omega)
    assert s.point.stable
    assert abs(s.x - hc.Model(p).static_deflection(0.0)) < 1e-4


# -- item 4: a parameter series has a length limit ------------------------------------------------------
def test_a_series_longer_than_the_highest_harmonic_is_one_error(tmp_path):
    import hbm_core as hc
    from hbm_core.common import checks
    assert checks.MAX_SERIES == 2 * checks.MAX_HARMONICS
    hc.baseline().replace(k_d=[0.0] * checks.MAX_SERIES)  # the limit itself is accepted
    with pytest.raises(hc.ParameterError) as ei:
        hc.baseline().replace(k_d=[0.0] * 5000)
    msg = str(ei.value)
    assert msg.startswith("k_d = <a list of 5000 coefficients> is invalid") and "512" in msg and "\n" not in msg
    cfg = tmp_path / "long.toml"
    cfg.write_text("k_d = [" + ", ".join(["0.0"] * 5000) + "]\n")
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--config", str(cfg), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "at most 512 coefficients" in r.stderr


# -- item 10: a TOML file nested thousands deep --------------------------------------------------------
_DEEP = {"array": lambda n: "k_d = " + "[" * n + "]" * n + "\n",
         "inline-table": lambda n: "zeta = " + "{a = " * n + "1" + "}" * n + "\n",
         "dotted-key": lambda n: "zeta" + ".a" * n + " = 1\n"}


@pytest.mark.parametrize("kind", sorted(_DEEP))
def test_a_toml_file_nested_thousands_deep_is_one_parameter_error(tmp_path, kind):
    import hbm_core as hc
    from hbm_core.model import params
    for n in (3000, 5000):
        f = tmp_path / f"deep{n}.toml"
        f.write_text(_DEEP[kind](n))
        with pytest.raises(hc.ParameterError) as ei:
            params.load_toml(f)
        assert "\n" not in str(ei.value) and len(str(ei.value)) < 600


def test_a_deeply_nested_toml_is_exit_2_with_one_line(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text(_DEEP["array"](5000))
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--config", str(f), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "too deeply" in r.stderr


def test_a_deeply_nested_config_file_of_the_fmu_is_an_error_naming_it(tmp_path, unzipdir):
    from fmu_helpers import Runner
    f = tmp_path / "deep.toml"
    f.write_text(_DEEP["array"](5000))
    r = Runner(unzipdir, start={"config_file": str(f)}, init=False)
    try:
        assert r.initialize() == "error"
        errs = r.errors()
        assert any("too deeply" in m and "config_file" in m for m in errs), errs
        assert not any("internal error" in m or "Traceback" in m for m in errs), errs
    finally:
        r.free()


# -- item 6: a window the continuation never reaches ---------------------------------------------------
def test_a_window_the_continuation_never_reaches_claims_no_coverage():
    """frf 1e5..1e6: the continuation from the linear end at 0.2 stops (max_steps) near omega = 97,
    below the window: the message must not claim the window is covered "from 0.2 up to there"."""
    import hbm_core as hc
    br = hc.frequency_response(hc.baseline(), 1e5, 1e6, events=False, stability=False)
    assert not br.success and not br.points
    assert "covered along the branch" not in br.message
    assert "below omega 100000-1e+06" in br.message and "no part of the window is covered" in br.message


# -- item 12: tiny positive physical parameters -------------------------------------------------------
@pytest.mark.parametrize("name,value", [("k_d1", 5e-324), ("I_p", 5e-324), ("lambda_pd1", 1e-300), ("b", 1e40)])
def test_a_physical_quantity_that_would_break_a_scale_is_refused_naming_it(name, value):
    import hbm_core as hc
    from hbm_core.common import checks
    from hbm_core.model.physical import PAPER_SECTION_41, PhysicalParams, pinion_scales
    d = dict(b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026)
    sc = pinion_scales(0.75, **d)  # the documented range holds the paper's gear pair
    assert all(checks.normal_positive(v) for v in (sc.m_ed1, sc.omega_n, sc.torque, sc.force))
    d[name] = value
    with pytest.raises(hc.ParameterError, match=rf"^{name} = .* must be >= 1e-30 and <= 1e\+30"):
        pinion_scales(0.75, **d)
    tab = dict(PAPER_SECTION_41, lambda_pc1=0.026, lambda_gc1=0.1119, k_c1=1.2e8, c_d1=100.0, c_c1=100.0)
    tab[name] = value
    with pytest.raises(hc.ParameterError, match=rf"^{name} = "):
        PhysicalParams(**tab)


def test_an_extreme_sigma_names_sigma_not_omega_n():
    import hbm_core as hc
    from hbm_core.model.physical import pinion_scales
    with pytest.raises(hc.ParameterError, match=r"^sigma = 1e\+308 is invalid: gives"):
        pinion_scales(1e308, 20e-6, 1.2e8, 0.03, 0.026)


def test_tiny_physical_parameters_are_refused_by_fmi2SetReal_naming_them(unzipdir):
    from fmpy import read_model_description
    from fmu_helpers import Runner
    md = {v.name: v for v in read_model_description(unzipdir).modelVariables}
    for name, value in (("k_d1", 5e-324), ("I_p", 5e-324), ("lambda_pd1", 1e-300)):
        assert float(md[name].min) == 1e-30 and float(md[name].max) == 1e30  # declared as checked
        r = Runner(unzipdir, init=False)
        try:
            assert r.set(units="physical") == "ok"
            assert r.set(**{name: value}) == "error"
            assert any(name in m and "1e-30" in m for m in r.errors()), r.errors()
            assert not any("internal error" in m for m in r.errors())
        finally:
            r.free()


# -- item 13: huge values inside the documented ranges -------------------------------------------------
@pytest.mark.parametrize("changes,named", [({"zeta": 1e308}, "zeta"), ({"lambda_pd": (1e308, 0.0)}, "lambda_pd"),
                                           ({"k_d": (-1.0, 0.0)}, "k_d")])
def test_a_parameter_without_a_static_balance_is_named(changes, named, recwarn):
    """Eq. (31a) at rest: the balance x = -N(0) / (dN/dx) is not finite (an overflow, or a stiffness
    1 + k_d2 cos(phi) that reaches 0): the error names the parameter, not "x = nan"."""
    import hbm_core as hc
    with pytest.raises(hc.ParameterError, match=rf"^{named} = .* gives no static balance of Eq. \(31a\)"):
        hc.Model(hc.baseline().replace(**changes)).static_deflection(0.0)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("start,named", [({"zeta": 1e308}, "zeta = 1e+308"), ({"lambda_pd2": 1e308}, "lambda_pd"),
                                         ({"k_d2": -1.0}, "k_d"), ({"sigma": 1e308}, "sigma = 1e+308")])
def test_the_fmu_names_a_huge_parameter_and_keeps_numpy_warnings_off_stderr(unzipdir, capfd, start, named):
    from fmu_helpers import Runner
    r = Runner(unzipdir, start=start, init=False)
    try:
        assert r.initialize() == "error"
        errs = r.errors()
        assert any(named in m for m in errs), errs
        assert not any(f"{q} is invalid" in m for q in ("x = nan", "x = inf", "omega_n = inf") for m in errs), errs
    finally:
        r.free()
    assert "RuntimeWarning" not in capfd.readouterr().err


# -- item 14: tolerance and step ranges that can work ----------------------------------------------------
def test_the_declared_tolerance_and_step_ranges_work_at_their_ends(unzipdir):
    """atol down to ATOL_MIN (with rtol at RTOL_MIN) and a communication step of MIN_STEP_SPAN integrate;
    below them the FMU refuses (status rows set-atol-tiny, step-tiny), where before every step was
    discarded with "required step size fell below the floating-point resolution"."""
    import hbm_core as hc
    from fmpy import read_model_description
    from fmu_src import cosim
    md = {v.name: v for v in read_model_description(unzipdir).modelVariables}
    assert float(md["atol"].min) == cosim.ATOL_MIN and float(md["atol"].max) == cosim.ATOL_MAX
    for init in ("rest", "hbm"):
        sim = cosim.GearPairCoSim(hc.baseline(), rtol=cosim.RTOL_MIN, atol=cosim.ATOL_MIN)
        sim.start(0.0, 0.6, 0.1, init, 0, 0, 0, "stable-max", 7, (0.2, 2.5))
        t = 0.0
        for h in (cosim.MIN_STEP_SPAN, 1.0, 1.0):
            ok, msg, _ = sim.step(t, h)
            assert ok, (init, h, msg)
            t += h
    sim = cosim.GearPairCoSim(hc.baseline())
    sim.start(0.0, 0.6, 0.1, "rest", 0, 0, 0, "stable-max", 7, (0.2, 2.5))
    ok, msg, _ = sim.step(0.0, 0.5 * cosim.MIN_STEP_SPAN)
    assert not ok and "at least 1e-12" in msg
    with pytest.raises(hc.ParameterError, match="atol = 1e-200 is invalid"):
        cosim.validate_tolerances(1e-8, 1e-200)


# -- item 17: "did you mean", study names, file-name-friendly CSVs ----------------------------------------
@pytest.mark.parametrize("argv,line", [
    (["frf", "--set", "damping=0.05"], "damping = 0.05 is invalid: unknown parameter (did you mean zeta?)"),
    (["frf", "--set", "stiffness ratio=2"], "(did you mean r_k?)"),
    (["frf", "--set", "zetta=0.05"], "(did you mean zeta?)"),
    (["study", "fig8"], "hbm-core study: study = 'fig8' is invalid: must be one of fig3, fig4, fig5, fig6, fig7, all"),
    (["study", "Fig5"], "(did you mean fig5?)"),
    (["frf", "--aft", "exakt"], "--aft = 'exakt' is invalid: must be one of exact, uniform (did you mean exact?)"),
])
def test_mistyped_names_get_one_line_with_the_likely_one(tmp_path, capsys, argv, line):
    from hbm_core.cli import main
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert line in err and len(err.strip().splitlines()) == 1, err
    assert "invalid choice" not in err
    if argv[-1] == "fig8":
        assert "did you mean" not in err  # fig3 is no likelier than any other


def test_a_mistyped_fmu_start_value_suggests_the_variable(unzipdir):
    import hbm_core as hc
    from fmpy import read_model_description
    from hbm_core.cli.fmurun import start_values
    md = read_model_description(unzipdir)
    with pytest.raises(hc.ParameterError, match=r"omgea' is invalid: is not a variable of the FMU \(did you mean omega\?\)"):
        start_values(md, ["omgea=0.6"])


def test_study_files_have_file_name_friendly_names_and_old_names_are_reused(tmp_path):
    """fig5's curves were r_p=r_g=0.85.json and fig5_r_p=r_g=0.85.csv: now r_p_r_g_0.85; a folder of an
    earlier version resumes (its curve files are taken over under the new name, not recomputed)."""
    from concurrent.futures import Executor
    from hbm_core.studies import runner
    from hbm_core.studies.runner import SerialExecutor

    class Counting(Executor):
        n = 0

        def submit(self, fn, *a, **k):
            Counting.n += 1
            return SerialExecutor().submit(fn, *a, **k)
    first = tmp_path / "a"
    runner.run("fig5", str(first), Counting(), plot=False)
    names = sorted(p.name for p in first.iterdir() if p.is_file())
    assert "fig5_r_p_r_g_0.85.csv" in names and not any(set(n) & set("=,()") for n in names), names
    # an earlier version's folder: curves under the old names
    old = tmp_path / "b"
    (old / "curves").mkdir(parents=True)
    for p in (first / "curves").glob("*.json"):
        label = json.loads(p.read_text())["label"]
        (old / "curves" / (runner._old_slug(label) + ".json")).write_bytes(p.read_bytes())
    (old / "fig5_r_p=r_g=0.85.csv").write_text("stale\n")
    Counting.n = 0
    runner.run("fig5", str(old), Counting(), plot=False)
    assert Counting.n == 0  # all five reused
    assert not list(old.rglob("*=*"))  # no file of the old names left beside the new ones
    assert (old / "fig5_r_p_r_g_0.85.csv").read_text() == (first / "fig5_r_p_r_g_0.85.csv").read_text()


# -- item 11: a full disk ---------------------------------------------------------------------------------
def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_study_on_a_full_disk_is_one_line_without_callback_tracebacks(tmp_path, monkeypatch, capsys, caplog):
    from hbm_core.cli import main
    from hbm_core.studies import runner
    monkeypatch.setattr(runner, "write_text", _enospc)  # every result file write fails, as on a full disk
    assert main(["study", "fig5", "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "exception calling callback" not in err + caplog.text and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and "No space left on device" in err, err


@pytest.mark.parametrize("how", ["cli", "script"])
def test_building_the_fmu_on_a_full_disk_names_it_and_leaves_no_part_file(tmp_path, monkeypatch, capsys, how):
    import zipfile
    real = zipfile.ZipFile.writestr

    def writestr(self, *a, **k):  # the destination folder is full (the build's temporary folder is not)
        if str(self.filename).endswith(".part"):
            real(self, *a, **k)  # something is written, then the disk is full
            _enospc()
        return real(self, *a, **k)
    monkeypatch.setattr(zipfile.ZipFile, "writestr", writestr)
    out = tmp_path / "dist"
    if how == "cli":
        from hbm_core.cli import main
        assert main(["build-fmu", "--out", str(out), "-q"]) == 2
    else:
        from fmu_src.build import main
        assert main(["--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "HypoidGearPair.fmu: No space left on device" in err, err
    assert not [p.name for p in out.iterdir()] if out.exists() else True


# -- item 3: frf --period-doubling-depth 4 never finished ------------------------------------------------
def test_a_period_doubling_depth_beyond_the_harmonics_limit_is_refused_at_once(tmp_path):
    """Each doubling doubles R (the period-2^K branch is an HBM of R 2^K harmonics): at R = 24, depth 4
    needs 384 > MAX_HARMONICS = 256 (it ran past 600 s and 6.2 GB); it is refused before any work."""
    import hbm_core as hc
    from hbm_core.frf.response import check_depth
    assert check_depth(3, 24) == 3 and check_depth(4, 16) == 4
    t0 = time.perf_counter()
    with pytest.raises(hc.ParameterError, match=r"period_doubling_depth = 4 is invalid: needs R x 2\^4 = 384"):
        hc.frequency_response(hc.baseline(), 0.2, 2.5, period_doubling_depth=4)
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--period-doubling-depth", "4", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "at R = 24 the depth must be <= 3" in r.stderr


# -- item 8: the README's validation figure is the report's -----------------------------------------------
def test_the_readmes_largest_hbm_vs_time_integration_difference_is_the_reports():
    import re
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    # the README's validation section is the user guide's now (docs/guide.md, linked from the README)
    readme = open(os.path.join(root, "docs", "guide.md"), encoding="utf-8").read()
    report = open(os.path.join(root, "docs", "validation.md"), encoding="utf-8").read()
    claimed = float(re.search(r"HBM against\s+time integration at every stable point of every study \(median "
                              r"difference ~[\d.e+-]+, largest ([\d.e+-]+)", readme).group(1))
    rows = [ln.split("|") for ln in report.splitlines() if re.match(r"\| fig\d \| \d+ \|", ln)]
    assert len(rows) == 5
    largest = max(max(float(r[5]), float(r[7])) for r in rows)  # max rel. diff. of the mean and the RMS
    assert math.isclose(claimed, largest, rel_tol=0.05), (claimed, largest)


# -- item 7: landmark labels that say which -------------------------------------------------------------
def test_contact_events_say_which_way_min_x_crosses(baseline_branch):
    """The label follows the branch's own points: contact lost where min x falls through 1 as omega
    rises, regained where it rises back (double-sided: coast flank reached / left at min x = -1)."""
    br = baseline_branch
    seen = 0
    for e in br.events:
        if e.type not in ("contact_loss", "double_sided_impact"):
            continue
        a, b = br.points[e.index], br.points[e.index + 1]
        level = 1.0 if e.type == "contact_loss" else -1.0
        assert (a.min_x - level) * (b.min_x - level) <= 0  # the crossing is between them
        falls = (b.min_x - a.min_x) * (b.omega - a.omega) < 0
        expect = {("contact_loss", True): "contact_loss", ("contact_loss", False): "contact_regained",
                  ("double_sided_impact", True): "double_sided_impact",
                  ("double_sided_impact", False): "coast_contact_left"}[(e.type, falls)]
        assert e.kind == expect, (e.omega, e.detail)
        seen += 1
    assert seen >= 2


def test_non_smooth_turning_points_and_regained_contact_are_labelled_so():
    import numpy as np
    from hbm_core.cli.frf import _landmark_lines
    from hbm_core.plotting.figures import EVENT_STYLE, _style_handles
    from hbm_core.results.branch import Event, Branch
    evs = [Event("fold", 1.0, 0, 0.2, 1.0, 0.5, np.array([0.23 + 0.39j, 0.23 - 0.39j]), True,
                 "non-smooth: at the corner of a grazing point"),
           Event("fold", 0.8, 0, 0.2, 2.0, 0.5, np.array([1.0, 0.3]), True),
           Event("contact_loss", 1.2988, 0, 1.1, 0.1, 1.0, None, True,
                 "contact regained as omega rises (min x rises back through 1)")]
    for e in evs:  # the kind survives the JSON round trip
        assert Event.from_dict(e.to_dict()).kind == e.kind

    class B:
        events = evs
    lines = _landmark_lines(B)
    assert "non-smooth turning point (grazing corner)" in lines[1] and lines[0].strip().startswith("fold ")
    assert "contact regained (min x = 1)" in lines[2]
    labels = [h.get_label() for h in _style_handles({e.kind for e in evs})]
    assert "non-smooth turning point (grazing corner)" in labels and "contact regained (min x = 1)" in labels
    assert len({EVENT_STYLE[k][0] for k in ("fold", "fold_nonsmooth", "contact_loss", "contact_regained")}) == 4


def test_fold_markers_within_0_009_are_drawn_as_one_with_their_count():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from hbm_core.plotting.figures import draw_events
    from hbm_core.results.branch import Event
    fig, (a1, a2) = plt.subplots(2)
    a1.plot([0.5, 1.5], [0.0, 3.0])
    a2.plot([0.5, 1.5], [0.0, 1.0])
    evs = [Event("fold", 1.0 + 0.003 * k, k, 0.5, 2.0 + 1e-3 * k, 0.5, None, True) for k in range(4)]
    evs.append(Event("fold", 0.7, 9, 0.5, 1.0, 0.5, None, True))
    draw_events(a1, a2, evs, "C0")
    for ax in (a1, a2):
        markers = [ln for ln in ax.lines if ln.get_marker() == "v"]
        assert len(markers) == 2
        assert [t.get_text() for t in ax.texts] == ["4x"]
    plt.close(fig)


# -- item 18: the host's sys.path after an FMU run in fmpy -------------------------------------------------
def test_an_fmu_run_in_fmpy_leaves_the_hosts_sys_path_as_it_was(fmu_path, tmp_path):
    """A fresh interpreter without the repo's hbm_core: the FMU used to put its cache folder (the bundled
    packages) and fmpy's extraction folder (deleted after the run) on sys.path. Now the bundle is found by
    a meta-path finder under its digest name (issue 19): sys.path is the same before, after and at the end,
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


# -- item 9: resources path, URI and HOME that the runtime could not describe ------------------------------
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
