"""The landmark lines of the CLI and the plots' legend say what a landmark is: a non-smooth turning point, a
regained contact."""

from __future__ import annotations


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
    assert len({EVENT_STYLE[k].marker for k in ("fold", "fold_nonsmooth", "contact_loss", "contact_regained")}) == 4
