"""The user guide's validation figure is the validation report's (docs/guide.md against docs/validation.md)."""

from __future__ import annotations

import math
import os


def test_the_readmes_largest_hbm_vs_time_integration_difference_is_the_reports():
    import re
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    # the README's validation section is the user guide's now (docs/guide.md, linked from the README)
    readme = open(os.path.join(root, "docs", "guide.md"), encoding="utf-8").read()
    report = open(os.path.join(root, "docs", "validation.md"), encoding="utf-8").read()
    claimed = float(re.search(r"HBM against\s+time integration at every stable point of every study \(median "
                              r"difference ~[\d.e+-]+, largest ([\d.e+-]+)", readme).group(1))
    rows = [ln.split("|") for ln in report.splitlines() if re.match(r"\| fig\d \| \d+ \|", ln)]
    assert len(rows) == 5
    largest = max(max(float(r[5]), float(r[7])) for r in rows)  # max rel. diff. of the mean and the RMS
    assert math.isclose(claimed, largest, rel_tol=0.05), (claimed, largest)
