"""Landmark markers on a frequency-response plot: folds closer than 0.009 are one marker with their count."""

from __future__ import annotations


def test_fold_markers_within_0_009_are_drawn_as_one_with_their_count():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from hbm_core.plotting.figures import draw_events
    from hbm_core.results.branch import Event
    fig, (a1, a2) = plt.subplots(2)
    a1.plot([0.5, 1.5], [0.0, 3.0])
    a2.plot([0.5, 1.5], [0.0, 1.0])
    evs = [Event("fold", 1.0 + 0.003 * k, k, 0.5, 2.0 + 1e-3 * k, 0.5, None, True) for k in range(4)]
    evs.append(Event("fold", 0.7, 9, 0.5, 1.0, 0.5, None, True))
    draw_events(a1, a2, evs, "C0")
    for ax in (a1, a2):
        markers = [ln for ln in ax.lines if ln.get_marker() == "v"]
        assert len(markers) == 2
        assert [t.get_text() for t in ax.texts] == ["4x"]
    plt.close(fig)
