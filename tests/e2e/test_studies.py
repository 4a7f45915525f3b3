"""The paper's studies on any executor: outputs, identical results on processes and on a Dask cluster,
failed curves reported with their parameters, resume from finished curves."""

import json
import os
from concurrent.futures import Executor, ProcessPoolExecutor

import pytest

from hbm_core.studies import runner as studies
from hbm_core.studies.runner import Curve, SerialExecutor, Study


def _strip(doc):
    """The study document without wall-clock timings (which differ from run to run)."""
    out = []
    for c in doc["curves"]:
        c = dict(c)
        if c["branch"] is not None:
            c["branch"] = {k: v for k, v in c["branch"].items() if k != "stats"}
        out.append(c)
    return out


@pytest.fixture(scope="module")
def fig7_serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig7_serial")
    res = studies.run("fig7", str(out), SerialExecutor())
    return out, res


def test_study_writes_json_csv_png(fig7_serial):
    out, res = fig7_serial
    assert not res.failed
    doc = json.loads((out / "fig7.json").read_text())
    assert [c["label"] for c in doc["curves"]] == ["r_k=0.25", "r_k=0.5", "r_k=1", "r_k=2", "r_k=4"]
    for c in doc["curves"]:
        br = c["branch"]
        assert {"params", "solver", "points", "events"} <= set(br)
        assert br["params"]["r_k"] == c["changes"]["r_k"]
        assert {"omega", "mean", "rms", "stable", "multipliers", "contact"} <= set(br["points"][0])
        assert (out / f"fig7_{studies._slug(c['label'])}.csv").exists()  # r_k_0.25: no '=' in file names
    assert (out / "fig7.png").stat().st_size > 20000


def test_process_pool_gives_identical_results(fig7_serial, tmp_path):
    out, _ = fig7_serial
    with ProcessPoolExecutor(2) as ex:
        studies.run("fig7", str(tmp_path), ex, plot=False)
    a = json.loads((out / "fig7.json").read_text())
    b = json.loads((tmp_path / "fig7.json").read_text())
    assert _strip(a) == _strip(b)


def test_dask_local_cluster_gives_identical_results(fig7_serial, tmp_path):
    from distributed import Client, LocalCluster
    out, _ = fig7_serial
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        studies.run("fig7", str(tmp_path), client.get_executor(), plot=False)
    a = json.loads((out / "fig7.json").read_text())
    b = json.loads((tmp_path / "fig7.json").read_text())
    assert _strip(a) == _strip(b)


def test_failed_curve_is_reported_and_the_others_complete(tmp_path, monkeypatch):
    st = Study("bad", "with a bad curve", "-", "sigma",
               (Curve("ok", {"r_k": 2.0}), Curve("bad", {"sigma": -1.0}), Curve("ok2", {"r_k": 0.5})),
               omega_min=0.3, omega_max=0.6)
    monkeypatch.setitem(studies.STUDIES, "bad", st)
    with ProcessPoolExecutor(2) as ex:
        res = studies.run("bad", str(tmp_path), ex, plot=False)
    status = {c["label"]: c["status"] for c in res.curves}
    assert status == {"ok": "ok", "bad": "failed", "ok2": "ok"}
    doc = json.loads((tmp_path / "bad.json").read_text())
    (f,) = doc["failed"]
    assert f["label"] == "bad" and f["changes"] == {"sigma": -1.0} and "sigma" in f["error"]


class CountingExecutor(Executor):
    def __init__(self):
        self.inner = SerialExecutor()
        self.n = 0

    def submit(self, fn, *a, **k):
        self.n += 1
        return self.inner.submit(fn, *a, **k)


def test_resume_computes_only_missing_curves(tmp_path):
    ex = CountingExecutor()
    studies.run("fig5", str(tmp_path), ex, plot=False)
    assert ex.n == 5
    first = json.loads((tmp_path / "fig5.json").read_text())
    os.remove(tmp_path / "curves" / "r_p_r_g_0.95.json")
    ex2 = CountingExecutor()
    studies.run("fig5", str(tmp_path), ex2, plot=False)
    assert ex2.n == 1
    again = json.loads((tmp_path / "fig5.json").read_text())
    assert _strip(first) == _strip(again)


def test_cli_study_with_workers(tmp_path):
    from hbm_core.cli import main
    assert main(["study", "fig6", "--out", str(tmp_path), "--workers", "2", "-q"]) == 0
    doc = json.loads((tmp_path / "fig6.json").read_text())
    assert len(doc["curves"]) == 5 and not doc["failed"]
    assert main(["study", "nosuch", "--out", str(tmp_path)]) == 2
