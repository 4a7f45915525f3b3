"""Careless input to the command line: each case is exit 2 with one line in the user's terms (or an honest
exit 1 with the reason), before any work is done."""

from __future__ import annotations

import os

import pytest

from hbm_core.studies import runner as studies

from procs import main_err, one_line, run_cli as run


def test_tiny_frequencies_in_the_cli(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # --out X is relative: never into the checkout
    for argv in (["frf", "--omega-min", "1e-9", "--omega-max", "1e-8", "--out", "X"],
                 ["sweep", "--omega-min", "1e-6", "--omega-max", "1e-6", "--points", "1", "--out", "X"]):
        code, err = main_err(argv, capsys)
        assert code == 2 and ">= 0.001" in one_line(err)


@pytest.mark.parametrize("path_kind", ["dev-zero", "fifo", "directory", "oversized"])
def test_config_must_be_a_small_regular_file(tmp_path, path_kind, capsys):
    if path_kind == "dev-zero":
        path = "/dev/zero"
    elif path_kind == "fifo":
        path = tmp_path / "fifo"
        os.mkfifo(path)
    elif path_kind == "directory":
        path = tmp_path
    else:
        path = tmp_path / "big.toml"
        path.write_text("# padding\n" * 200_000)
    code, err = main_err(["frf", "--config", path, "--out", tmp_path / "o"], capsys)
    line = one_line(err)
    assert code == 2 and "config file" in line
    assert ("regular file" in line) if path_kind != "oversized" else ("at most 1048576 bytes" in line)


@pytest.mark.parametrize("argv,needle", [
    (["frf", "-R", "4", "--samples", "100000000", "--out", "X"], "n_samples = 100000000 is invalid: must be an integer 9 ... 65536"),
    (["frf", "-R", "1000000", "--out", "X"], "harmonics = 1000000 is invalid: must be an integer 1 ... 256"),
    (["study", "fig7", "-R", "0", "--out", "X"], "--harmonics = 0"),
    (["study", "fig7", "-R", "100000", "--out", "X"], "--harmonics = 100000"),
    (["bifurcation", "--samples", "0", "--out", "X"], "--samples = 0"),
    (["bifurcation", "--samples", "-3", "--out", "X"], "--samples = -3"),
    (["sweep", "--omega-min", "0.5", "--omega-max", "0.6", "--points", "2", "--max-periods", "0", "--out", "X"],
     "--max-periods = 0"),
    (["sweep", "--omega-min", "0.5", "--omega-max", "0.6", "--points", "2", "--max-periods", "-4", "--out", "X"],
     "--max-periods = -4"),
    (["bifurcation", "--max-periods", "0", "--out", "X"], "--max-periods = 0"),
    (["run", "--omega", "5", "--out", "X"], "--omega = 5.0 is invalid: must be >= 0.2 and <= 2.5"),
    (["run", "--periods", "0", "--out", "X"], "--periods = 0"),
    (["run", "--periods", "-5", "--out", "X"], "--periods = -5"),
    (["frf", "--plot", "--omega-n", "nan", "--out", "X"], "--omega-n = nan"),
    (["study", "fig7", "--dask-scheduler", "not a url", "--out", "X"], "must be a scheduler address"),
    (["study", "fig7", "--workers", "2", "--dask-scheduler", "tcp://127.0.0.1:9", "--out", "X"],
     "--workers = 2 is invalid: is for local processes: with --dask-scheduler"),
    (["frf", "--omega-n", "4635", "--out", "X"], "--omega-n = 4635.0 is invalid: labels the plot's Hz axis only"),
    (["frf", "--set", "r_k=0.5\nzeta=5", "--out", "X"], "one KEY=VALUE on one line"),
    (["frf", "--set", "r_k=" + "1" * 100000, "--out", "X"], "cannot be read as a number"),
    (["frf", "--set", "r_k=1" + "0" * 400, "--out", "X"], "r_k = <an integer of 401 digits> is invalid: must be finite"),
], ids=lambda v: v if isinstance(v, str) and len(v) < 40 else None)
def test_bad_sizes_and_values_exit_2_with_one_line(argv, needle, capsys, tmp_path):
    argv = [str(tmp_path / "out") if a == "X" else a for a in argv]
    code, err = main_err(argv, capsys)
    assert code == 2
    assert needle in one_line(err)
    # refused before any work: no output folder, no lock file (hbm_core.cli.outdir.LOCK_NAME)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("data,needle", [
    ("r_k = 0.5\n".encode("utf-16"), "UTF-16 byte-order mark"),
    (b"\xef\xbb\xbfr_k = 0.5\n", "UTF-8 byte-order mark"),
    ("# caf\xe9\nr_k = 0.5\n".encode("latin-1"), "is not UTF-8 (byte 0xe9 on line 1)"),
], ids=["utf16-bom", "utf8-bom", "latin1"])
def test_non_utf8_config_says_so(tmp_path, data, needle, capsys):
    f = tmp_path / "p.toml"
    f.write_bytes(data)
    code, err = main_err(["frf", "--config", f, "--out", tmp_path / "o"], capsys)
    assert code == 2 and needle in one_line(err)


def test_unreachable_dask_scheduler_is_one_line(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(studies, "DASK_CONNECT_TIMEOUT", 1)
    code, err = main_err(["study", "fig7", "--out", tmp_path, "--dask-scheduler", "tcp://127.0.0.1:9"], capsys)
    line = one_line(err)
    assert code == 2 and "no Dask scheduler answers there within 1 s" in line and ": None" not in line


def test_quiet_still_says_why_a_run_failed(monkeypatch, capsys, tmp_path):
    import hbm_core.frf.response as frf
    real = frf.frequency_response

    def stalled(*a, **kw):
        br = real(*a, **kw)
        br.success, br.message = False, "step size below ds_min = 1e-07 at p = 0.31 (corrector did not converge)"
        return br
    monkeypatch.setattr(frf, "frequency_response", stalled)
    code, err = main_err(["frf", "--omega-min", "0.3", "--omega-max", "0.35", "--out", tmp_path, "-q"], capsys)
    assert code == 1
    assert "did not complete: step size below ds_min" in one_line(err)


@pytest.mark.slow
def test_zero_damping_prints_no_numpy_warnings(tmp_path):
    r = run("frf", "--set", "zeta=0", "--omega-min", "0.2", "--omega-max", "0.25", "--out", tmp_path, "-q")
    assert "Warning" not in r.stderr, r.stderr


def test_bad_out_is_refused_before_the_work(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "sub"):
        code, err = main_err(["frf", "--out", out], capsys)
        assert code == 2 and "--out" in one_line(err)
        assert "points" not in capsys.readouterr().out


@pytest.mark.parametrize("lo,hi,points", [(0.5, 0.7, 1), (0.5, 0.5, 3)])
def test_sweep_refuses_a_degenerate_grid(tmp_path, lo, hi, points, capsys):
    """--points 1 over a range swept only omega-min (omega-max ignored); a zero range repeated one frequency."""
    code, err = main_err(["sweep", "--omega-min", lo, "--omega-max", hi, "--points", points,
                          "--out", tmp_path / "o"], capsys)
    assert code == 2 and "--points" in one_line(err) and "must be >= 2 for a range" in one_line(err)


def test_a_physical_table_in_a_cli_config_points_to_gear_pair(tmp_path, capsys):
    """A [physical] table (SI means, dimensionless series) is read nowhere: the one SI format is the
    [gear_pair] table, which the refusal names (before, 'unknown parameter')."""
    f = tmp_path / "p.toml"
    f.write_text("[physical]\nI_p = 0.03\n")
    code, err = main_err(["frf", "--config", f, "--out", tmp_path / "o"], capsys)
    assert code == 2 and "no such table is read" in one_line(err) and "[gear_pair]" in one_line(err)
