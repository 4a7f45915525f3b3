"""Results files hold every branch and plain numbers, and a CSV's sidecar rebuilds it."""

import csv
import json

import pytest

from hbm_core.cli import main


@pytest.mark.slow
def test_branch_csv_has_the_subbranch_rows_with_their_period_and_plain_numbers(tmp_path):
    out = tmp_path / "o"
    assert main(["frf", "--omega-min", "0.45", "--omega-max", "0.7", "--period-doubling-depth", "1",
                 "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "branch.json").read_text())
    assert doc["subbranches"]
    rows = list(csv.DictReader(open(out / "branch.csv")))
    assert len(rows) == len(doc["points"]) + sum(len(s["points"]) for s in doc["subbranches"])
    for k, b in enumerate([doc] + doc["subbranches"]):
        mine = [r for r in rows if r["branch"] == str(k)]
        assert len(mine) == len(b["points"])
        assert {r["period"] for r in mine} == {str(b["period"])}
        assert [float(r["omega"]) for r in mine] == [p["omega"] for p in b["points"]]
    numeric = [c for c in rows[0] if c not in ("contact",)]
    for r in rows:
        for c in numeric:
            float(r[c])                     # numpy 2 wrote np.float64(...) in the multiplier columns
    assert {r["period"] for r in rows} >= {"1", "2"}
    # the sidecar holds the parameter set and every setting: from it alone, the same CSV (sub-branch rows too)
    from hbm_core.frf.rerun import rerun
    side = json.loads((out / "branch.csv.provenance.json").read_text())
    assert side["inputs"] == {"params": doc["params"]} and "record" not in side["provenance"]["settings"]
    rerun(out / "branch.csv.provenance.json", tmp_path / "again")
    assert (tmp_path / "again" / "branch.csv").read_bytes() == (out / "branch.csv").read_bytes()
