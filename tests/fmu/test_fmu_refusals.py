"""The FMU refuses what the library refuses, at the call that sets it, naming the variable: deep config
files, physical quantities out of range, huge parameters (without numpy warnings on stderr), tolerances
and steps beyond their declared ranges, mistyped start values."""

from __future__ import annotations

import pytest

from fmu_helpers import Runner


def test_a_deeply_nested_config_file_of_the_fmu_is_an_error_naming_it(tmp_path, unzipdir):
    from fmu_helpers import Runner
    f = tmp_path / "deep.toml"
    f.write_text("k_d = " + "[" * 5000 + "]" * 5000 + "\n")   # an array 5000 deep
    r = Runner(unzipdir, start={"config_file": str(f)}, init=False)
    try:
        assert r.initialize() == "error"
        errs = r.errors()
        assert any("too deeply" in m and "config_file" in m for m in errs), errs
        assert not any("internal error" in m or "Traceback" in m for m in errs), errs
    finally:
        r.free()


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


def test_a_mistyped_fmu_start_value_suggests_the_variable(unzipdir):
    import hbm_core as hc
    from fmpy import read_model_description
    from hbm_core.cli.fmurun import start_values
    md = read_model_description(unzipdir)
    with pytest.raises(hc.ParameterError, match=r"omgea' is invalid: is not a variable of the FMU \(did you mean omega\?\)"):
        start_values(md, ["omgea=0.6"])


def test_fmu_more_bad_inputs_are_errors_or_discards_not_fatal(unzipdir):
    run = Runner(unzipdir, dict(init="rest", omega=0.5))
    run.set(omega=float("inf"))
    assert run.step(0.1) == "discard"
    run.set(omega=0.5, Tp=float("nan"))
    assert run.step(0.1) == "discard"
    run.set(Tp=0.1)
    assert run.step(0.1) == "ok"
    assert run.status(run.fmu.setReal, [987654], [1.0]) == "error"   # unknown value reference on set
    assert run.step(0.1) == "error"                                  # error state until reset
    run.free()
    for start in (dict(init="hbm", omega=0.0), dict(hbm_branch="index", hbm_index=7, init="hbm", omega=0.3),
                  dict(units="physical", init="hbm", pinion_speed=0.0)):
        run = Runner(unzipdir, start, init=False)
        assert run.initialize() == "error", start                    # at the call that failed
        assert run.errors(), start
        assert run.step(0.1) == "error"                              # stays failed until reset
        run.free()
    for start in (dict(init=7), dict(units=3), dict(hbm_branch=0), dict(z_p=0)):
        run = Runner(unzipdir, init=False)
        assert run.set(**start) == "error", start                    # refused when set
        assert run.errors(), start
        run.free()
