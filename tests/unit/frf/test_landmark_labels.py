"""Landmark labels follow the branch: which way min x crosses its level as omega rises."""

from __future__ import annotations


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
