"""The rpm x torque colour map of a gear pair (``hbm-core map``): one quantity over pinion speed and torque,
with the landmarks of each torque's frequency response drawn over it."""

from __future__ import annotations

import numpy as np

from ..results.branch import LANDMARK_KINDS
from .figures import _plt

#: landmark type -> colour of its markers and line
MAP_LINES = {"fold": "white", "contact_loss": "tab:red", "period_doubling": "tab:orange"}
#: where no period-one solution is stable (between period doublings, a torque that failed)
NO_STABLE_COLOUR = "0.82"


def _edges(c):
    """Cell edges around centres ``c`` (midpoints; the ends half a spacing out; one centre: +-5 %, at least 1)."""
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        h = max(abs(c[0]) * 0.05, 1.0)
        return np.array([c[0] - h, c[0] + h])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def map_figure(rpm, torques, values, landmarks, label, title=None, z_p=None):
    """The colour map of ``values`` (shape (len(torques), len(rpm)), NaN: no stable period-one solution, grey)
    over pinion speed [rpm] and torque [N m], with the landmarks (a dict of arrays ``torque_Nm``, ``type``,
    ``kind``, ``rpm``, ``branch``, as ``TorqueMap.landmarks``) drawn as markers (LANDMARK_KINDS) and joined,
    torque to torque, into one line per landmark where neighbouring torques have the same number of that type
    (an unequal count is a landmark that appears or vanishes: its markers stand alone). ``label``: the colour
    bar's; ``z_p``: adds a mesh-frequency axis [Hz] on top."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.0, 5.6), layout="constrained")
    z = np.ma.masked_invalid(np.asarray(values, dtype=float))
    cmap = plt.get_cmap("viridis").with_extremes(bad=NO_STABLE_COLOUR)
    mesh = ax.pcolormesh(_edges(rpm), _edges(torques), z, cmap=cmap, shading="flat")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label(label)
    T = np.asarray(landmarks["torque_Nm"], dtype=float)
    for typ, colour in MAP_LINES.items():
        sel = np.asarray(landmarks["type"]) == typ
        if not sel.any():
            continue
        r, t, kinds = np.asarray(landmarks["rpm"])[sel], T[sel], np.asarray(landmarks["kind"])[sel]
        levels = list(dict.fromkeys(t))
        for a, b in zip(levels, levels[1:]):   # the k-th landmark of one torque joined to the k-th of the next
            ra, rb = np.sort(r[t == a]), np.sort(r[t == b])
            if ra.size == rb.size:
                for x0, x1 in zip(ra, rb):
                    ax.plot([x0, x1], [a, b], "-", color=colour, lw=1.4, zorder=4)
        for kind in dict.fromkeys(kinds):       # the markers carry the legend (the landmark kinds' labels)
            st = LANDMARK_KINDS[kind]
            k = kinds == kind
            ax.plot(r[k], t[k], st.marker, ms=st.size * 0.7, mec="black" if colour == "white" else colour,
                    mfc=colour if st.filled or colour == "white" else "none", ls="none", zorder=5,
                    label=st.label)
    ax.set_xlabel("pinion speed [rpm]")
    ax.set_ylabel("pinion torque T_p [N m]")
    ax.set_xlim(rpm[0], rpm[-1])
    if z_p:
        top = ax.secondary_xaxis("top", functions=(lambda n: n * z_p / 60.0, lambda f: f * 60.0 / z_p))
        top.set_xlabel("mesh frequency [Hz]")
    handles, labels = ax.get_legend_handles_labels()
    if np.ma.is_masked(z) and z.mask.any():
        from matplotlib.patches import Patch
        handles.append(Patch(color=NO_STABLE_COLOUR))
        labels.append("no stable period-one solution")
    if handles:
        ax.legend(handles, labels, loc="upper left", fontsize=8, framealpha=0.85)
    if title:
        ax.set_title(title, fontsize=10)
    return fig
