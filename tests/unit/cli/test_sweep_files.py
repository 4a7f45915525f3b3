"""Sweep files carry the nominal frequencies a user asked for (0.65, not linspace's 0.6499999999999999)."""

from __future__ import annotations

from procs import run_cli as run


def test_sweep_files_hold_the_nominal_frequencies(tmp_path):
    """np.linspace(0.5, 0.7, 5) holds 0.6499999999999999: the files carry 0.65, the value a user filters on."""
    r = run("sweep", "--omega-min", "0.5", "--omega-max", "0.7", "--points", "5", "--max-periods", "50",
            "--out", tmp_path, "-q")
    assert r.returncode == 0, r.stderr
    col = [ln.split(",")[0] for ln in (tmp_path / "sweep.csv").read_text().splitlines()[1:]]
    assert sorted(set(col)) == ["0.5", "0.55", "0.6", "0.65", "0.7"]
