"""Frequency-response figures in the paper's style (matplotlib, optional extra ``plot``).

Panel (a): RMS of x - mean; panel (b): mean. Stable HBM solid, unstable
dashed; landmarks marked; time-integration points as circles (filled: up
sweep, open: down sweep; crosses: not period-one). A secondary axis in Hz is
drawn when ``omega_n`` (rad/s) is given.
"""

from __future__ import annotations

import io

import numpy as np

from .atomic import write_bytes
from .errors import ParameterError

EVENT_STYLE = {
    "fold": ("v", "fold"),
    "period_doubling": ("s", "period doubling"),
    "neimark_sacker": ("D", "Neimark-Sacker"),
    "contact_loss": ("^", "contact loss (min x = 1)"),
    "double_sided_impact": ("*", "double-sided impact (min x = -1)"),
}


PERIOD_COLORS = {1: "C0", 2: "C1", 4: "C2", 8: "C4", 16: "C5"}


def _plt():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        raise ParameterError("--plot", True, "needs matplotlib: pip install 'hbm-core[plot]'") from None
    return plt


def _runs(stable):
    """Index runs of equal stability; consecutive runs share their boundary point."""
    runs, start = [], 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            runs.append((start, min(i + 1, len(stable)), bool(stable[start])))
            start = i
    return runs


def draw_branch(ax_rms, ax_mean, branch, color="C0", label=None, events=True, lw=1.4):
    w = branch.omega
    rms, mean, st = branch.rms, branch.mean, branch.stable
    first = True
    for a, b, s in _runs(st):
        kw = dict(color=color, lw=lw, ls="-" if s else "--")
        ax_rms.plot(w[a:b], rms[a:b], label=label if (first and label) else None, **kw)
        ax_mean.plot(w[a:b], mean[a:b], **kw)
        first = False
    if events:
        for e in branch.events:
            m, _ = EVENT_STYLE[e.type]
            for ax, y in ((ax_rms, e.rms), (ax_mean, e.mean)):
                ax.plot(e.omega, y, m, ms=6, mfc="white", mec="k", mew=1.0, zorder=5)


def draw_sweeps(ax_rms, ax_mean, points):
    for d, fill in (("up", True), ("down", False)):
        pts = [p for p in points if p.direction == d]
        if not pts:
            continue
        per = [p for p in pts if p.period == 1]
        oth = [p for p in pts if p.period != 1]
        kw = dict(ls="none", ms=5, mec="k", mew=0.8, zorder=4)
        lab = f"time integration, {d} sweep"
        if per:
            ax_rms.plot([p.omega for p in per], [p.rms for p in per], "o", mfc="k" if fill else "none",
                        label=lab + " (period one)", **kw)
            ax_mean.plot([p.omega for p in per], [p.mean for p in per], "o", mfc="k" if fill else "none", **kw)
        if oth:
            mk = "x" if fill else "+"
            ax_rms.plot([p.omega for p in oth], [p.rms for p in oth], mk, color="0.35",
                        label=lab + " (period-n / non-periodic)", ls="none", ms=6, zorder=4)
            ax_mean.plot([p.omega for p in oth], [p.mean for p in oth], mk, color="0.35", ls="none", ms=6,
                         zorder=4)


def frf_figure(branches, labels=None, sweeps=None, omega_n=None, title=None, xlim=None, zoom=None,
               log_rms=True, markers=()):
    """Figure with panels (a) RMS and (b) mean (or, with ``zoom=(w0, w1)``, (b) the enlarged
    RMS around the primary resonance, as in the paper's Figs. 4-7).

    markers: extra points (omega, rms, mean, matplotlib marker, label), e.g. FMU results.
    """
    plt = _plt()
    if not isinstance(branches, (list, tuple)):
        branches = [branches]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 8.5), constrained_layout=True)
    for i, b in enumerate(branches):
        c = f"C{i % 10}" if len(branches) > 1 else "C0"
        draw_branch(ax1, ax2 if zoom is None else _Null(), b, c, labels[i] if labels else None)
        if zoom is not None:  # panel (b): the RMS again, enlarged
            draw_branch(ax2, _Null(), b, c, None)
        seen = set()
        for sb in getattr(b, "subbranches", []):   # period-n branches from period doubling
            cs = PERIOD_COLORS.get(sb.period, "C7")
            lab = f"period {sb.period} (HBM)" if sb.period not in seen else None
            seen.add(sb.period)
            draw_branch(ax1, ax2 if zoom is None else _Null(), sb, cs, lab, lw=1.1)
    if zoom is not None:
        ax2.set_xlim(*zoom)
        ys = np.concatenate([b.rms[(b.omega >= zoom[0]) & (b.omega <= zoom[1])] for b in branches] or [np.ones(1)])
        if ys.size:
            ax2.set_ylim(0.8 * ys.min(), 1.25 * ys.max())
        ax2.set_ylabel("RMS of x~ - mean")
        ax2.set_title("(b) primary resonance, enlarged", loc="left")
    else:
        ax2.set_ylabel("mean of x~")
        ax2.set_title("(b) mean value", loc="left")
    if sweeps:
        draw_sweeps(ax1, ax2 if zoom is None else _Null(), sweeps)
    for w, r, m, mk, lab in markers:
        ax1.plot([w], [r], mk, ms=8, mfc="none", mec="C3", mew=1.3, label=lab, zorder=6)
        if zoom is None:
            ax2.plot([w], [m], mk, ms=8, mfc="none", mec="C3", mew=1.3, zorder=6)
    ax1.set_ylabel("RMS of x~ - mean")
    ax1.set_title("(a) RMS of the dynamic displacement", loc="left")
    if log_rms:
        ax1.set_yscale("log")
        if zoom is not None:
            ax2.set_yscale("log")
    for ax in (ax1, ax2):
        ax.set_xlabel("dimensionless mesh frequency omega~")
        ax.grid(True, lw=0.3, alpha=0.6)
        if xlim and not (ax is ax2 and zoom is not None):
            ax.set_xlim(*xlim)
        if omega_n:
            sec = ax.secondary_xaxis("top", functions=(lambda w: w * omega_n / (2 * np.pi),
                                                       lambda f: f * 2 * np.pi / omega_n))
            sec.set_xlabel("mesh frequency [Hz]")
    # legend: line styles, events, data
    from matplotlib.lines import Line2D
    handles, labs = ax1.get_legend_handles_labels()
    extra = [Line2D([], [], color="k", ls="-", label="stable (HBM)"),
             Line2D([], [], color="k", ls="--", label="unstable (HBM)")]
    seen = {e.type for b in branches for e in b.events}
    extra += [Line2D([], [], marker=m, ls="none", mfc="white", mec="k", label=l)
              for t, (m, l) in EVENT_STYLE.items() if t in seen]
    ax1.legend(handles=handles + extra, fontsize=7, loc="best", framealpha=0.85)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


class _Null:
    """Axes stand-in that ignores drawing (to reuse draw_branch for one panel)."""

    def plot(self, *a, **k):
        return []


def bifurcation_figure(points, branch=None, title=None):
    """Poincare samples of x (once per mesh period) against omega from time integration, over the HBM
    branches' Poincare points (period one and period n; stable solid, unstable dashed)."""
    plt = _plt()
    from .bifurcation import hbm_poincare
    fig, axs = plt.subplots(2, 1, figsize=(8, 8.5), sharex=True, constrained_layout=True)
    for ax, d in zip(axs, ("up", "down")):
        pts = [p for p in points if p["direction"] == d]
        for cls, color, ms, lab in (("periodic", "k", 2.2, "time integration: periodic"),
                                    ("chaotic", "C3", 0.9, "time integration: chaotic (lambda > 0)"),
                                    ("non-periodic", "C4", 0.9, "time integration: non-periodic")):
            sel = [p for p in pts if (p["classification"].startswith("period") if cls == "periodic"
                                      else p["classification"] == cls)]
            xs = [p["omega"] for p in sel for _ in p["poincare"]]
            ys = [v for p in sel for v in p["poincare"]]
            if xs:
                ax.plot(xs, ys, "o", ms=ms, color=color, ls="none", label=lab, zorder=4)
        if branch is not None:
            seen = set()
            for b in branch.all_branches():
                pc = hbm_poincare(b)
                if not pc:
                    continue
                c = PERIOD_COLORS.get(b.period, "C7")
                w = np.array([q[0] for q in pc])
                y = np.array([q[1] for q in pc])
                st = np.array([q[2] for q in pc])
                for a, e, s_ in _runs(st):
                    for k in range(y.shape[1]):
                        lab = (f"HBM period {b.period}" if (b.period not in seen and k == 0 and s_) else None)
                        if lab:
                            seen.add(b.period)
                        ax.plot(w[a:e], y[a:e, k], color=c, lw=1.0, ls="-" if s_ else "--", label=lab, zorder=3)
        ax.set_ylabel("x~ at phase 0 (Poincare section)")
        ax.set_title(f"({'a' if d == 'up' else 'b'}) {d} sweep", loc="left")
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.legend(fontsize=7, loc="upper right", markerscale=3)
    axs[-1].set_xlabel("dimensionless mesh frequency omega~")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def save(fig, path, dpi=130):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    write_bytes(path, buf.getvalue())
    _plt().close(fig)
