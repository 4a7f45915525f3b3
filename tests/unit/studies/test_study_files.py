"""The studies' result files: names that every file system accepts, a folder of an earlier version resumed,
and a full disk reported in one line."""

from __future__ import annotations

import errno
import json

import pytest


@pytest.mark.slow   # ~30 s: fig5 computed twice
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


def test_a_curve_missing_only_the_state_tolerance_is_complete_one_not_covered_is_not():
    """r_p = r_g = 0.85 of fig5 covers its range but one point (a grazing at 0.4907) stays at 2.9e-4 at R = 96:
    success (coverage) is True and stats["state_tol"]["met"] False, so the study's curve is complete; a curve
    not covered (success False) is incomplete whatever its tolerance."""
    from concurrent.futures import Future
    from hbm_core.studies import runner
    c = runner.get("fig5").curves[0]
    for success, met, status in ((True, False, "ok"), (False, True, "incomplete"), (False, False, "incomplete")):
        f = Future()
        f.set_result({"success": success, "message": "m", "stats": {"state_tol": {"tol": 1e-4, "met": met}}})
        assert runner._record(c, f, "S")["status"] == status


def test_the_study_command_names_the_curves_that_miss_the_state_tolerance():
    """A complete curve with points above the tolerance (1e-8, which R = 96 cannot meet on these impacting
    orbits) is named in a note with its count of flagged points; a curve that meets it is not."""
    import hbm_core as hc
    from hbm_core.cli.study import _state_tol_note
    from hbm_core.studies import runner
    p = hc.baseline()
    tight = hc.frequency_response(p, 0.96, 0.97, search="none", events=False, state_tol=1e-8)
    fine = hc.frequency_response(p, 0.96, 0.97, search="none", events=False)
    assert tight.success and tight.state_tol_met is False and fine.state_tol_met is True
    res = runner.StudyResult(runner.get("fig5"), curves=[
        {"label": "tight", "status": "ok", "branch": tight.to_dict()},
        {"label": "fine", "status": "ok", "branch": fine.to_dict()}])
    note = _state_tol_note(res)
    assert f"tight ({sum(q.state_tol_met is False for q in tight.points)})" in note and "fine" not in note
    assert _state_tol_note(runner.StudyResult(runner.get("fig5"), curves=res.curves[1:])) == ""
