"""Studies that complete whatever they meet: a study with time-integration sweeps, a damaged curve file
(reported, recomputed; through the CLI one line)."""

from __future__ import annotations

import json

import pytest

from hbm_core.studies import runner as studies

from procs import main_err, one_line


def test_study_with_sweeps_writes_them(tmp_path, monkeypatch):
    """fig3's path (a study with time-integration sweeps) raised NameError: cdir in studies._collect."""
    small = studies.Study("fig3", "fig3, small", "4.1", "baseline", (studies.Curve("baseline", {}),),
                          omega_min=0.3, omega_max=0.5, sweeps=True, sweep_omegas=(0.35, 0.45))
    monkeypatch.setitem(studies.STUDIES, "fig3", small)
    res = studies.run("fig3", str(tmp_path), plot=False)
    assert len(res.sweeps) == 4 and not res.failed
    doc = json.loads((tmp_path / "curves" / "sweep_up.json").read_text())
    assert [p["omega"] for p in doc["points"]] == [0.35, 0.45]


@pytest.fixture(scope="module")
def fig7_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig7")
    studies.run("fig7", str(out), plot=False)
    return out


@pytest.mark.parametrize("content", [b"garbage{", b"", b'{"label": "r_k=1", "status": "ok"', b"[1,2,3]",
                                     b"\xff\xfe\x00\x01", b'{"label": "r_k=1", "status": "ok", "signature": "S", '
                                     b'"branch": {"points": [{"omega": 1}]}}'],
                         ids=["garbage", "empty", "truncated", "list", "non-utf8", "wrong-shape"])
@pytest.mark.slow
def test_damaged_curve_file_is_reported_and_recomputed(fig7_dir, content, tmp_path):
    out = tmp_path / "st"
    import shutil
    shutil.copytree(fig7_dir, out)
    bad = out / "curves" / "r_k_1.json"    # the curve r_k=1 (file names without '=', which some file systems refuse)
    if b'"signature": "S"' in content:
        content = content.replace(b'"S"', json.dumps(studies.signature()).encode())
    bad.write_bytes(content)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "curves").iterdir()}
    notes = []
    res = studies.run("fig7", str(out), plot=False, notify=notes.append)
    assert not res.failed
    assert len(notes) == 1 and "r_k_1.json is damaged" in notes[0] and "computing it again" in notes[0], notes
    rec = json.loads(bad.read_text())
    assert rec["status"] == "ok" and rec["label"] == "r_k=1"
    after = {p.name: p.stat().st_mtime_ns for p in (out / "curves").iterdir()}
    assert [n for n in after if after[n] != before.get(n)] == ["r_k_1.json"]  # only it was recomputed


@pytest.mark.slow
def test_damaged_curve_file_through_the_cli_is_one_line(fig7_dir, tmp_path, capsys):
    import shutil
    out = tmp_path / "st"
    shutil.copytree(fig7_dir, out)
    (out / "curves" / "r_k_2.json").write_text("garbage{")
    code, err = main_err(["study", "fig7", "--out", out, "-q"], capsys)
    assert code == 0
    line = one_line(err)
    assert "r_k_2.json is damaged: not valid JSON" in line
