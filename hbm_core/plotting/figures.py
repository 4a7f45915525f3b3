"""Figures (matplotlib, optional extra ``plot``): frequency responses in the paper's style, sweeps,
bifurcation diagrams and FMU runs.

Conventions in every figure: HBM solutions stable solid, unstable dashed; a curve's landmarks in the
curve's colour, one marker shape (and size) per landmark type, so that coinciding landmarks stay
readable (an open triangle around a filled star); time-integration points as markers, one shape and
colour per detected period, up sweeps filled inside the open markers of down sweeps; legends outside
the data. ``omega_n`` (rad/s) adds a mesh-frequency axis in Hz.
"""

from __future__ import annotations

import io
import re

import numpy as np

from ..common.atomic import write_bytes
from ..common.errors import ParameterError
from ..results.branch import LANDMARK_KINDS

#: how each landmark kind is drawn and named (marker, size, filled, z-order, label): declared once, beside
#: the event types, in hbm_core.results.branch
EVENT_STYLE = LANDMARK_KINDS

PERIOD_COLORS = {1: "C0", 2: "C1", 4: "C2", 8: "C4", 16: "C5"}

# time-integration points by detected period (0: not periodic within the limit)
SAMPLE_STYLE = {1: ("o", "k"), 2: ("h", "C1"), 3: ("<", "C6"), 4: ("d", "C2"), 0: ("X", "C7")}
SAMPLE_OTHER = ("p", "C8")   # period >= 5

RMS_LABEL = r"$\mathrm{RMS}(\tilde x-\bar x)$"
MEAN_LABEL = r"mean $\bar x$ of $\tilde x$"
OMEGA_LABEL = r"dimensionless mesh frequency $\tilde\omega$"
X_LABEL = r"$\tilde x$ (dynamic displacement / half backlash)"


def _plt():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        raise ParameterError("--plot", True, "needs matplotlib: pip install 'hbm-core[plot]'") from None
    return plt


def _plain_number(x):
    """A tick value as a plain decimal (0.5575, 0.001, 20), at most 6 significant digits."""
    return np.format_float_positional(float(x), precision=6, unique=True, fractional=False, trim="-")


def _plain_log_formatter(fmt):
    """A log axis' formatter with the same choice of labelled ticks (decades; the minor ticks in a window of
    about a decade or less), labelled as plain decimals (0.1, 0.6, 2, 0.5575; not 10^-1, 6x10^-1) from 1e-4
    to 1e6 and in powers of ten beyond."""
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLogFormatter(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            label = super().__call__(x, pos)
            return self.fix_minus(_plain_number(x)) if label and 1e-4 <= abs(x) < 1e6 else label

    return PlainLogFormatter(fmt._base, labelOnlyBase=fmt.labelOnlyBase, minor_thresholds=fmt.minor_thresholds)


def _readable_ticks(fig):
    """Every axis of ``fig`` (secondary axes too) with plain decimal tick labels: linear axes without an
    offset ('1e-5+1.175') or a power of ten, log axes by :func:`_plain_log_formatter`. Fixed labels (the
    contact axis) stay."""
    from matplotlib.ticker import LogFormatter, ScalarFormatter
    for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
        for axis in (ax.xaxis, ax.yaxis):
            for fmt, setter in ((axis.get_major_formatter(), axis.set_major_formatter),
                                (axis.get_minor_formatter(), axis.set_minor_formatter)):
                if isinstance(fmt, ScalarFormatter):
                    fmt.set_useOffset(False)
                    fmt.set_scientific(False)
                elif isinstance(fmt, LogFormatter):
                    setter(_plain_log_formatter(fmt))
    return fig


def _figure(make):
    """Decorator of the figure functions: the figure they return has readable ticks (_readable_ticks)."""
    import functools

    @functools.wraps(make)
    def wrapped(*args, **kwargs):
        return _readable_ticks(make(*args, **kwargs))
    return wrapped


def _runs(stable):
    """Index runs of equal stability; consecutive runs share their boundary point."""
    runs, start = [], 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            runs.append((start, min(i + 1, len(stable)), bool(stable[start])))
            start = i
    return runs


# unstable dash patterns of a figure's curves, one each (in line widths): short gaps, so that a short
# unstable stretch still shows a dash and coinciding curves do not break into stripes of alternating
# colours; long, short, dash-dot, dotted, dash-dot-dot read apart where the curves separate
DASH_PATTERNS = ((5.0, 1.6), (2.0, 1.6), (7.0, 1.6, 1.6, 1.6), (1.0, 1.3), (8.0, 1.6, 1.6, 1.6, 1.6, 1.6),
                 (10.0, 2.5), (3.5, 1.2, 1.0, 1.2))


def _dashes(i, n):
    """Dash pattern of the unstable stretches of curve i of n: its own pattern (DASH_PATTERNS) for n > 1."""
    if n <= 1:
        return "--"
    return (0.0, DASH_PATTERNS[i % len(DASH_PATTERNS)])


def _pieces(branch, stable=None):
    """Index ranges [a, b) of a branch's points to draw as one line each, with their stability: runs of
    equal stability within each segment. A window's branch can leave it and come back: its segments
    (``stats["segments"]``) are drawn apart, not joined by a line. ``stable``: the points' stability, if
    not ``branch.stable``."""
    st = branch.stable if stable is None else np.asarray(stable)
    segments = (getattr(branch, "stats", None) or {}).get("segments") or [[0, len(st) - 1]]
    for s0, s1 in segments:
        for a, b, s in _runs(st[s0:s1 + 1]):
            yield s0 + a, s0 + b, s


def draw_branch(ax_rms, ax_mean, branch, color="C0", label=None, events=True, lw=1.4, dashes="--", zorder=2.0,
                gapcolor=None):
    """One Line2D per run of equal stability within a segment (an unstable stretch is one path, its dash
    pattern continuous along it); stable solid, unstable ``dashes``; ``zorder`` and ``gapcolor`` (the
    colour between its dashes): of the unstable lines (curves that coincide: the one on top shows, in its
    own colour only)."""
    w = branch.omega
    rms, mean = branch.rms, branch.mean
    first = True
    for a, b, s in _pieces(branch):
        kw = dict(color=color, lw=lw, ls="-" if s else dashes, zorder=2.0 if s else zorder)
        if gapcolor is not None and not s:
            kw["gapcolor"] = gapcolor
        ax_rms.plot(w[a:b], rms[a:b], label=label if (first and label) else None, **kw)
        ax_mean.plot(w[a:b], mean[a:b], **kw)
        first = False
    if events:
        draw_events(ax_rms, ax_mean, branch.events, color)


def draw_events(ax_rms, ax_mean, events, color):
    for ax, val in ((ax_rms, "rms"), (ax_mean, "mean")):
        for e, n in _clustered(events, val, ax):
            k = EVENT_STYLE[e.kind]
            y = getattr(e, val)
            ax.plot(e.omega, y, k.marker, ms=k.size, mfc=color if k.filled else "white",
                    mec=color if not k.filled else "k", mew=1.1 if not k.filled else 0.5, zorder=k.zorder)
            # markers that would pile up (four folds within 0.009): one, with their count
            if n > 1 and hasattr(ax, "annotate"):
                ax.annotate(f"{n}x", (e.omega, y), xytext=(4, 3), textcoords="offset points", fontsize=7)


#: events of one kind closer than this in omega (and 2 % of the axis height) are drawn as one marker
CLUSTER_OMEGA = 0.01


def _clustered(events, val, ax):
    """(event, count) per cluster: events of the same kind within CLUSTER_OMEGA in omega and 2 % of the
    plotted height of each other; the first of a cluster stands for it."""
    h = getattr(getattr(ax, "dataLim", None), "height", np.nan)  # (a _Null axis has none)
    dy = 0.02 * (h if np.isfinite(h) and h > 0 else 1.0)
    out = []
    for e in sorted(events, key=lambda e: e.omega):
        for k, (f, n) in enumerate(out):
            if (f.kind == e.kind and abs(e.omega - f.omega) < CLUSTER_OMEGA
                    and abs(getattr(e, val) - getattr(f, val)) < dy):
                out[k] = (f, n + 1)
                break
        else:
            out.append((e, 1))
    return out


def _period_style(period):
    return SAMPLE_STYLE.get(period, SAMPLE_OTHER)


def _period_name(period):
    return "not periodic" if period == 0 else ("period one" if period == 1 else f"period {period}")


_SWEEP_KW = {"down": dict(ms=8, mew=1.0, zorder=4), "up": dict(ms=4, mew=1.0, zorder=6)}


def _sweep_kw(direction, color):
    kw = dict(_SWEEP_KW[direction], ls="none", mec=color)
    kw["mfc"] = color if direction == "up" else "none"
    return kw


def draw_sweeps(ax_rms, ax_mean, points):
    """Time-integration points: one marker and colour per detected period; up sweeps small filled markers
    inside the large open markers of down sweeps (legend entries: :func:`sweep_handles`)."""
    for d in ("down", "up"):
        pts = [p for p in points if p.direction == d]
        for per in sorted({p.period for p in pts}):
            sel = [p for p in pts if p.period == per]
            m, c = _period_style(per)
            ax_rms.plot([p.omega for p in sel], [p.rms for p in sel], m, **_sweep_kw(d, c))
            ax_mean.plot([p.omega for p in sel], [p.mean for p in sel], m, **_sweep_kw(d, c))


def sweep_handles(points):
    """Legend entries of draw_sweeps: one per detected period, the up marker drawn inside the down marker."""
    from matplotlib.lines import Line2D
    out = []
    dirs = {p.direction for p in points}
    for per in sorted({p.period for p in points}, key=lambda q: (q == 0, q)):
        m, c = _period_style(per)
        parts = tuple(Line2D([], [], marker=m, **_sweep_kw(d, c)) for d in ("down", "up") if d in dirs)
        out.append((parts, f"time integration: {_period_name(per)}"))
    if len(dirs) == 2 and out:
        out[0] = (out[0][0], out[0][1] + " (filled: up sweep, open: down sweep)")
    return out


def _hz_axis(ax, omega_n):
    sec = ax.secondary_xaxis("top", functions=(lambda w: w * omega_n / (2 * np.pi),
                                               lambda f: f * 2 * np.pi / omega_n))
    sec.set_xlabel(f"mesh frequency [Hz] (omega_n = {omega_n:g} rad/s)")
    return sec


def _style_handles(events_seen, color="0.3", own_dashes=False):
    from matplotlib.lines import Line2D
    h = [Line2D([], [], color="k", ls="-", label="stable (HBM)"),
         Line2D([], [], color="k", ls="--", label="unstable (HBM)" + ("; each curve its own dashes, as in its "
                                                                       "legend entry" if own_dashes else ""))]
    for t, k in EVENT_STYLE.items():
        if t in events_seen:
            h.append(Line2D([], [], marker=k.marker, ls="none", ms=k.size * 0.8, mfc=color if k.filled else "white",
                            mec=color if not k.filled else "k", mew=1.0, label=k.label))
    return h


def math_name(text: str) -> str:
    """Parameter names of Eq. (31) in mathtext: lambda_pd2 -> $\\lambda_{pd2}$, r_k -> $r_{k}$."""
    def sub(m):
        head = r"\lambda" if m.group(1) == "lambda" else m.group(1)
        return f"${head}_{{{m.group(2)}}}$"
    return re.sub(r"\b(lambda|k|r|c|e)_([a-z]*\d*)\b", sub, text)


class _ScaledEvent:
    """An event seen in SI: omega~ -> pinion rpm, x~ -> µm (:class:`_SIView`)."""

    __slots__ = ("kind", "type", "index", "omega", "rms", "mean")

    def __init__(self, e, k_w, k_x):
        self.kind, self.type, self.index = e.kind, e.type, e.index
        self.omega, self.rms, self.mean = e.omega * k_w, e.rms * k_x, e.mean * k_x


class _SIView:
    """A branch (or sweep point) seen in a gear pair's units for the dimensionless figures: its frequency
    omega~ as pinion rpm (linear: rpm = omega~ omega_n 60 / (2 pi z_p)), x~ as µm (b x~). What frf_figure
    draws from a branch (omega, rms, mean, stability, segments, events, sub- and detached branches), scaled;
    the branch itself is not changed."""

    def __init__(self, b, k_w, k_x):
        self._b, self._k = b, (k_w, k_x)
        self.omega = np.asarray(b.omega) * k_w
        self.rms, self.mean = np.asarray(b.rms) * k_x, np.asarray(b.mean) * k_x
        self.stable, self.stats, self.period = b.stable, getattr(b, "stats", None), b.period
        self.events = [_ScaledEvent(e, k_w, k_x) for e in b.events]
        self.subbranches = [_SIView(q, k_w, k_x) for q in getattr(b, "subbranches", [])]
        self.detached = [_SIView(q, k_w, k_x) for q in getattr(b, "detached", [])]

    def all_branches(self):
        return [self] + [q for sb in self.subbranches for q in sb.all_branches()] + self.detached


class _SIPoint:
    __slots__ = ("omega", "rms", "mean", "direction", "period")

    def __init__(self, p, k_w, k_x):
        self.omega, self.rms, self.mean = p.omega * k_w, p.rms * k_x, p.mean * k_x
        self.direction, self.period = p.direction, p.period


SI_RMS_LABEL = "RMS of x - mean [µm]"   # x = b x~, the dynamic displacement
SI_MEAN_LABEL = "mean of x [µm]"


@_figure
def frf_figure(branches, labels=None, sweeps=None, omega_n=None, title=None, xlim=None, zoom=None,
               log_rms=True, markers=(), legend_title=None, conversion=None):
    """Panels (a) RMS of x - mean and (b) mean over omega; with ``zoom=(w0, w1)`` (the paper's Figs. 4-7)
    (a) RMS, (b) the RMS around the primary resonance, enlarged, and (c) the mean.

    labels: one per branch (legend, under ``legend_title``); a branch's period-n sub-branches are drawn too.
    sweeps: time-integration SweepPoints drawn over the branches.
    markers: extra points (omega, rms, mean, style, label): style "hbm" (large open red diamond) or
    "rest" (small black dot inside it), e.g. the FMU's final state.
    conversion: a gear pair's Conversion (``GearPair.dimensionless()``): the axes in its units, pinion rpm
    (mesh Hz on top) and x in µm (b x~); ``xlim``, ``zoom`` and ``markers`` stay in omega~ and x~.
    """
    plt = _plt()
    if not isinstance(branches, (list, tuple)):
        branches = [branches]
    si = conversion is not None
    if si:   # the same figure in rpm and µm: every drawn quantity scaled once, here
        k_w, k_x = float(conversion.rpm_from_omega(1.0)), 1e6 * float(conversion.gear_pair.b)
        branches = [_SIView(b, k_w, k_x) for b in branches]
        sweeps = [_SIPoint(p, k_w, k_x) for p in sweeps] if sweeps else sweeps
        xlim = None if xlim is None else (xlim[0] * k_w, xlim[1] * k_w)
        zoom = None if zoom is None else (zoom[0] * k_w, zoom[1] * k_w)
        markers = [(w * k_w, r * k_x, m * k_x, st, lab) for w, r, m, st, lab in markers]
        omega_n = None
    n = len(branches)
    if zoom is None:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 9.0), constrained_layout=True)
        axz = None
    else:
        fig, (ax1, axz, ax2) = plt.subplots(3, 1, figsize=(7.5, 12.0), constrained_layout=True,
                                            gridspec_kw={"height_ratios": [1.0, 1.0, 0.8]})
    has_sub = any(getattr(b, "subbranches", None) for b in branches)
    seen_periods = set()
    for i, b in enumerate(branches):
        c = f"C{i % 10}" if n > 1 else PERIOD_COLORS[1]
        lab = labels[i] if labels else ("period one (HBM)" if has_sub else None)
        # several curves: unstable under the stable lines, the first curve's on top of the others', with
        # white gaps (no stripes of the colours of the coinciding curves below it)
        zu, gc = (1.9 - 0.01 * i, "white") if n > 1 else (2.0, None)
        draw_branch(ax1, ax2, b, c, lab, dashes=_dashes(i, n), zorder=zu, gapcolor=gc)
        if axz is not None:
            draw_branch(axz, _Null(), b, c, None, dashes=_dashes(i, n), zorder=zu, gapcolor=gc)
        for db in getattr(b, "detached", []):      # detached period-one branches (isolas): the same style
            draw_branch(ax1, ax2, db, c, None, dashes=_dashes(i, n), zorder=zu, gapcolor=gc)
            if axz is not None:
                draw_branch(axz, _Null(), db, c, None, dashes=_dashes(i, n), zorder=zu, gapcolor=gc)
        for sb in getattr(b, "subbranches", []):   # period-n branches from period doubling
            cs = PERIOD_COLORS.get(sb.period, "C7")
            lab = f"period {sb.period} (HBM)" if sb.period not in seen_periods else None
            seen_periods.add(sb.period)
            draw_branch(ax1, ax2, sb, cs, lab, lw=1.1)
            if axz is not None:
                draw_branch(axz, _Null(), sb, cs, None, lw=1.1)
    if sweeps:
        draw_sweeps(ax1, ax2, sweeps)
        if axz is not None:
            draw_sweeps(axz, _Null(), sweeps)
    for w, r, m, style, lab in markers:
        hbm = style in ("hbm", "D")
        kw = dict(ms=13, mfc="none", mec="C3", mew=1.6, zorder=7) if hbm else \
            dict(ms=4.5, mfc="k", mec="k", zorder=8)
        for ax, y in ((ax1, r), (ax2, m)) + (((axz, r),) if axz is not None else ()):
            ax.plot([w], [y], "D" if hbm else "o", ls="none", label=lab if ax is ax1 else None, **kw)
    ax1.set_ylabel(SI_RMS_LABEL if si else RMS_LABEL)
    ax1.set_title("(a) RMS of the dynamic displacement", loc="left")
    ax2.set_ylabel(SI_MEAN_LABEL if si else MEAN_LABEL)
    ax2.set_title(f"({'b' if axz is None else 'c'}) mean value", loc="left")
    axes = [ax1, ax2]
    if axz is not None:
        lo, hi = _zoom_limits(branches, zoom)
        axz.set_xlim(lo, hi)
        folds = [e.rms for b in branches for bb in b.all_branches() for e in bb.events if e.type == "fold"
                 and lo <= e.omega <= hi]
        ys = np.concatenate([b.rms[(b.omega >= lo) & (b.omega <= hi)] for b in branches] + [np.asarray(folds)])
        ys = ys[np.isfinite(ys) & (ys > 0)] if log_rms else ys[np.isfinite(ys)]
        if ys.size:
            axz.set_ylim(0.8 * ys.min(), 1.25 * ys.max())
        axz.set_ylabel(SI_RMS_LABEL if si else RMS_LABEL)
        axz.set_title(f"(b) primary resonance, enlarged ({lo:{'.5g' if si else '.3g'}}-{hi:{'.5g' if si else '.3g'}}{' rpm' if si else ''}"
                      f"{', widened to its folds' if (lo, hi) != tuple(zoom) else ''})", loc="left")
        axes.insert(1, axz)
    if log_rms:
        ax1.set_yscale("log")
        if axz is not None:
            axz.set_yscale("log")
    for ax in axes:
        ax.set_xlabel("pinion speed [rpm]" if si else OMEGA_LABEL)
        ax.grid(True, lw=0.3, alpha=0.6)
        if xlim and ax is not axz:
            ax.set_xlim(*xlim)
        if omega_n:
            _hz_axis(ax, omega_n)
        if si:
            _mesh_hz_axis(ax, float(conversion.mesh_hz_from_omega(1.0)) / k_w)
    handles, labs = ax1.get_legend_handles_labels()
    if n > 1 and labels:   # each curve: its colour solid (stable) and in its own dashes (unstable)
        from matplotlib.lines import Line2D
        curve = {f"C{i % 10}": i for i in range(n)}
        handles = [(Line2D([], [], color=h.get_color(), lw=1.4, label=h.get_label()),
                    Line2D([], [], color=h.get_color(), lw=1.4, ls=_dashes(curve[h.get_color()], n)))
                   if h.get_label() in labels and h.get_color() in curve else h for h in handles]
    seen = {e.kind for b in branches for bb in b.all_branches() for e in bb.events}
    extra = _style_handles(seen, "C0" if n == 1 else "0.3", n > 1 and bool(labels))
    _figure_legend(fig, handles + extra, sweeps, title=math_name(legend_title) if legend_title else None,
                   handlelength=4.0 if n > 1 and labels else 2.0)   # room for a curve's solid and dashed line
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _zoom_limits(branches, zoom):
    """The enlarged panel's omega window: ``zoom``, widened to every fold of the curves (and their period-n
    branches) that lies in their plotted range, with a margin, so that no fold marker is cut off."""
    lo, hi = map(float, zoom)
    w = [e.omega for b in branches for bb in b.all_branches() for e in bb.events if e.type == "fold"]
    pad = 0.03 * (hi - lo)
    if w and min(w) < lo + pad:
        lo = min(w) - pad
    if w and max(w) > hi - pad:
        hi = max(w) + pad
    return lo, hi


def _figure_legend(fig, handles, sweeps=None, title=None, ncols=None, handlelength=2.0):
    """One legend for the figure, below the panels (never over the data)."""
    from matplotlib.legend_handler import HandlerTuple
    labels = [(h[0] if isinstance(h, tuple) else h).get_label() for h in handles]
    if sweeps:
        for parts, lab in sweep_handles(sweeps):
            handles.append(parts)
            labels.append(lab)
    n = len(handles)
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols or (2 if n < 17 else 3), fontsize=8,
               title=title, title_fontsize=8, frameon=False, handler_map={tuple: HandlerTuple(ndivide=None)},
               handlelength=handlelength)


class _Null:
    """Axes stand-in that ignores drawing (to reuse draw_branch for one panel)."""

    def plot(self, *a, **k):
        return []


@_figure
def sweep_figure(points, branch=None, title=None):
    """Time-integration sweep points (RMS and mean) over the HBM period-one branch of the same range."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 8.5), constrained_layout=True, sharex=True)
    if branch is not None:
        for b in branch.all_branches():
            draw_branch(a1, a2, b, PERIOD_COLORS.get(b.period, "C7"),
                        "HBM period one" if b.period == 1 else f"HBM period {b.period}", lw=1.0)
    draw_sweeps(a1, a2, points)
    a1.set_yscale("log")
    a1.set_ylabel(RMS_LABEL)
    a1.set_title("(a) RMS of the dynamic displacement", loc="left")
    a2.set_ylabel(MEAN_LABEL)
    a2.set_title("(b) mean value", loc="left")
    for a in (a1, a2):
        a.grid(True, lw=0.3, alpha=0.6)
    a2.set_xlabel(OMEGA_LABEL)
    handles, _ = a1.get_legend_handles_labels()
    if branch is not None:
        handles += _style_handles({e.kind for b in branch.all_branches() for e in b.events}, "C0")
    _figure_legend(fig, handles, points)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


# time-integration points of the bifurcation diagram: (marker, colour, size) by detected period, in a
# colour set of their own (none of PERIOD_COLORS, the HBM lines' colours), the rare classes large
BIF_TI_STYLE = {1: ("o", "k", 4.0), 2: ("h", "#e7298a", 5.0), 3: ("<", "#6a3d9a", 5.0), 4: ("d", "#17becf", 5.5)}
BIF_TI_OTHER = ("p", "#808000", 7.5)          # period >= 5
BIF_CHAOTIC = ("o", "#d62728", 2.0)
BIF_NONPERIODIC = ("X", "0.3", 6.5)


def _bif_style(p):
    """(key, marker, colour, size) of a diagram point (a dictionary of DiagramPoint.to_dict)."""
    cls = str(p["classification"])
    if cls.startswith("period"):
        q = int(p["period"])
        return (q,) + BIF_TI_STYLE.get(q, BIF_TI_OTHER)
    return (cls,) + (BIF_CHAOTIC if cls == "chaotic" else BIF_NONPERIODIC)


def _bif_label(key):
    if key == "chaotic":
        return "time integration: chaotic\n(largest Lyapunov exponent > 0, panel c)"
    if key == "non-periodic":
        return ("time integration: not periodic, not chaotic\n(no period found, Lyapunov exponent <= 0:\n"
                "quasi-periodic or a long period)")
    return "time integration: " + ("period one" if key == 1 else f"period {key}")


@_figure
def bifurcation_figure(points, branch=None, title=None, conversion=None):
    """Poincare samples of x (once per mesh period) against omega from time integration, by detected period,
    over the HBM branches' Poincare points (period one and period n; stable solid, unstable dashed), and the
    points' largest Lyapunov exponent against omega (panel c, when the points carry it). With a gear pair's
    ``conversion`` (hbm_core.model.physical.Conversion): x in µm (b x~) and the pinion speed in rpm on top."""
    plt = _plt()
    from matplotlib.lines import Line2D
    from ..timedomain.bifurcation import hbm_poincare
    lyap = [p for p in points if np.isfinite(float(p.get("lyapunov", np.nan)))]
    if lyap:
        fig, axs = plt.subplots(3, 1, figsize=(8, 12.5), sharex=True, constrained_layout=True,
                                gridspec_kw={"height_ratios": [1.0, 1.0, 0.55]})
    else:
        fig, axs = plt.subplots(2, 1, figsize=(8, 9.5), sharex=True, constrained_layout=True)
    handles = {}
    k_y = 1e6 * conversion.gear_pair.b if conversion is not None else 1.0   # x~ -> µm
    order = lambda k: (0, k) if isinstance(k, int) else (1, k != "chaotic")
    for ax, d in zip(axs, ("up", "down")):
        pts = [p for p in points if p["direction"] == d]
        groups = {}
        for p in pts:
            groups.setdefault(_bif_style(p), []).append(p)
        for (key, m, c, ms), sel in sorted(groups.items(), key=lambda kv: order(kv[0][0])):
            xs = [p["omega"] for p in sel for _ in p["poincare"]]
            ys = [k_y * v for p in sel for v in p["poincare"]]
            if not xs:
                continue
            ax.plot(xs, ys, m, ms=ms, color=c, mec=c, ls="none", zorder=4)
            lab = _bif_label(key)
            handles.setdefault((0,) + order(key), Line2D([], [], marker=m, ms=max(ms, 5.0), color=c, ls="none",
                                                         label=lab))
        if branch is not None:
            for b in branch.all_branches():
                pc = hbm_poincare(b)
                if not pc:
                    continue
                c = PERIOD_COLORS.get(b.period, "C7")
                w = np.array([q[0] for q in pc])
                y = k_y * np.array([q[1] for q in pc])
                st = np.array([q[2] for q in pc])
                for a, e, s_ in _pieces(b, st):
                    for k in range(y.shape[1]):
                        ax.plot(w[a:e], y[a:e, k], color=c, lw=1.0, ls="-" if s_ else "--", zorder=3)
                lab = "HBM period one" if b.period == 1 else f"HBM period {b.period}"
                handles.setdefault((1, b.period), Line2D([], [], color=c, lw=1.2, label=lab))
        ax.axhline(k_y, color="0.6", lw=0.6, ls=":", zorder=1)
        ax.axhline(-k_y, color="0.6", lw=0.6, ls=":", zorder=1)
        ax.set_ylabel(r"$\tilde x$ at mesh phase 0 (Poincare section)" if conversion is None else
                      "x [µm] at mesh phase 0 (Poincare section)")
        ax.set_title(f"({'a' if d == 'up' else 'b'}) {d} sweep", loc="left")
        ax.grid(True, lw=0.3, alpha=0.6)
    if lyap:
        ax = axs[2]
        for d, ls in (("up", "-"), ("down", "--")):
            sel = sorted((p for p in lyap if p["direction"] == d), key=lambda p: p["omega"])
            if not sel:
                continue
            ax.plot([p["omega"] for p in sel], [p["lyapunov"] for p in sel], color="0.55", lw=0.8, ls=ls,
                    zorder=2)
            for p in sel:
                _, m, c, ms = _bif_style(p)
                ax.plot([p["omega"]], [p["lyapunov"]], m, ms=min(max(ms, 4.0), 6.0), mec=c,
                        mfc=c if d == "up" else "white", ls="none", zorder=4)
        ax.axhline(0.0, color="k", lw=0.7, zorder=1)
        ax.set_ylabel("largest Lyapunov exponent\n" + r"(per unit time $\tilde t$)")
        ax.set_title("(c) largest Lyapunov exponent (filled, solid: up sweep; open, dashed: down sweep)",
                     loc="left")
        ax.grid(True, lw=0.3, alpha=0.6)
    axs[-1].set_xlabel(OMEGA_LABEL)
    if conversion is not None:   # the pinion speed on top (linear in omega~)
        rpm1 = float(conversion.rpm_from_omega(1.0))
        sec = axs[0].secondary_xaxis("top", functions=(lambda w: w * rpm1, lambda r: r / rpm1))
        sec.set_xlabel("pinion speed [rpm]")
    hs = [h for _, h in sorted(handles.items())]   # time integration by period, then the HBM lines
    if branch is not None:
        hs += [Line2D([], [], color="k", ls="-", label="HBM stable"), Line2D([], [], color="k", ls="--",
                                                                           label="HBM unstable")]
    hs.append(Line2D([], [], color="0.6", ls=":", label=r"$\tilde x=\pm 1$: the flanks" if conversion is None else
                     f"x = ±b = ±{k_y:.4g} µm: the flanks"))
    _figure_legend(fig, hs, ncols=2)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _contact_axis(ax):
    ax.set_yticks([-1, 0, 1], ["coast", "separated", "drive"])
    ax.set_ylim(-1.4, 1.4)
    ax.set_ylabel("contact")
    ax.grid(True, axis="x", lw=0.3, alpha=0.6)


def _backlash_lines(ax):
    for y in (1.0, -1.0):
        ax.axhline(y, color="0.45", lw=0.7, ls=":", zorder=1)


ENVELOPE_PERIODS = 20   # fmu_runs_figure: longer runs are drawn as their envelope per mesh period


def period_envelope(t, x):
    """(mid-period times, min, max) of x over each whole mesh period [k, k + 1) of ``t`` (in mesh periods,
    increasing), periods without a sample left out."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    edges = np.arange(np.floor(t[0] + 1e-9), np.floor(t[-1] + 1e-9) + 1.0)
    idx = np.searchsorted(t, edges - 1e-9)
    keep = idx[:-1] < idx[1:]
    starts, x = idx[:-1][keep], x[:idx[-1]]      # (samples of a last, partial period left out)
    return edges[:-1][keep] + 0.5, np.minimum.reduceat(x, starts), np.maximum.reduceat(x, starts)


@_figure
def fmu_runs_figure(runs, omega, title=None, zoom_periods=5, failed=None):
    """The FMU runs ({name: structured array with time, x, contact, impacts}) against mesh periods: the
    whole run (over ENVELOPE_PERIODS periods as the band of each period's min and max of x) with the impacts
    per mesh period, and the last ``zoom_periods`` periods with the flanks
    x = +-1 and the contact state. ``failed``: {name: reason} of runs that failed (their samples, if
    any, are drawn; the reason is written over them)."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator
    T = 2 * np.pi / omega
    failed = failed or {}
    names = list(runs) + [n for n in failed if n not in runs]
    fig = plt.figure(figsize=(11, 3.6 * len(names) + 0.4), constrained_layout=True)
    gs = fig.add_gridspec(2 * len(names), 2, height_ratios=[3, 1.1] * len(names), width_ratios=[1.5, 1])
    what = {"hbm": "from the HBM initialiser", "rest": "from rest"}
    for k, name in enumerate(names):
        if name not in runs:   # failed before its first sample
            ax = fig.add_subplot(gs[2 * k:2 * k + 2, :])
            ax.set_axis_off()
            ax.text(0.5, 0.5, f"FMU {what.get(name, name)} failed: {failed[name]}", ha="center", va="center",
                    fontsize=9, wrap=True, color="C3", transform=ax.transAxes)
            continue
        r = runs[name]
        t, x, c = r["time"] / T, r["x"], r["contact"]
        imp = np.asarray(r["impacts"], dtype=float)
        t_end = t[-1]
        z = t >= t_end - zoom_periods - 1e-9
        n_imp = int(imp[-1] - imp[z][0]) if imp.size else 0
        ax_full = fig.add_subplot(gs[2 * k, 0])
        ax_zoom = fig.add_subplot(gs[2 * k, 1])
        ax_if = fig.add_subplot(gs[2 * k + 1, 0], sharex=ax_full)
        ax_cz = fig.add_subplot(gs[2 * k + 1, 1], sharex=ax_zoom)
        envelope = t_end > ENVELOPE_PERIODS
        if envelope:   # a line through 100 samples per period over many periods would fill a solid block
            w, lo, hi = period_envelope(t, x)
            ax_full.fill_between(w, lo, hi, color="C0", alpha=0.3, lw=0)
            ax_full.plot(w, hi, lw=0.9, color="C0")
            ax_full.plot(w, lo, lw=0.9, color="C0")
            ks = np.arange(np.ceil(t[0] - 1e-9), np.floor(t_end + 1e-9) + 1.0)   # x once per period (phase 0)
            ax_full.plot(ks, np.interp(ks, t, x), ".", ms=2.5, color="k", zorder=3)
        else:
            ax_full.plot(t, x, lw=0.5, color="C0")
        ax_full.axvspan(t_end - zoom_periods, t_end, color="C1", alpha=0.18, lw=0)
        ax_zoom.plot(t[z], x[z], lw=1.2, color="C0")
        for ax in (ax_full, ax_zoom):
            _backlash_lines(ax)
            ax.set_ylabel(r"$\tilde x$ (dotted: the flanks $\pm 1$)")
            ax.grid(True, lw=0.3, alpha=0.6)
            ax.tick_params(labelbottom=False)
        # impacts (entries into contact) per mesh period: the transient shows where it changes
        edges = np.arange(0, int(np.floor(t_end + 1e-9)) + 1)
        if edges.size > 1 and imp.size:
            counts = np.diff(np.interp(edges, t, imp))
            ax_if.step(edges[:-1], counts, where="post", lw=0.9, color="k")
        ax_if.set_ylabel("impacts\nper period")
        ax_if.set_ylim(bottom=0)
        ax_if.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax_if.grid(True, lw=0.3, alpha=0.6)
        ax_cz.step(t[z], c[z], where="post", lw=1.0, color="k")
        _contact_axis(ax_cz)
        ax_full.set_title(f"({chr(97 + 2 * k)}) FMU {what.get(name, name)}: {int(imp[-1]) if imp.size else 0} "
                          "impacts in all (shaded: enlarged on the right)"
                          + (";\nband: max and min of x per mesh period, dots: x at its start" if envelope else ""),
                          loc="left", fontsize=9)
        ax_zoom.set_title(f"({chr(98 + 2 * k)}) the last {zoom_periods} mesh periods: {n_imp} impacts",
                          loc="left", fontsize=9)
        if name in failed:
            ax_full.text(0.5, 0.5, f"failed: {failed[name]}", transform=ax_full.transAxes, ha="center",
                         va="center", fontsize=8, wrap=True, color="C3")
    for ax in fig.axes:
        if ax.get_ylabel() in ("contact", "impacts\nper period"):
            ax.set_xlabel("mesh periods")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


@_figure
def simulation_figure(res, physical=False, title=None):
    """x and the contact state of a gear-pair FMU simulation (structured array with time, x, contact); with
    ``physical`` and the SI columns, x and the DTE in µm (the flanks at +-b) and the mesh force in N against
    time in s; for another FMU, each of its outputs against time."""
    plt = _plt()
    if "x" not in res.dtype.names:
        names = [n for n in res.dtype.names if n != "time"][:8]
        fig, axs = plt.subplots(max(1, len(names)), 1, figsize=(8, max(4.0, 1.2 + 1.6 * len(names))), sharex=True,
                                constrained_layout=True, squeeze=False)
        for a, n in zip(axs[:, 0], names):
            a.plot(res["time"], res[n], lw=0.8)
            a.set_ylabel(n)
            a.grid(True, lw=0.3, alpha=0.6)
        axs[-1, 0].set_xlabel("time")
        if title:
            fig.suptitle(title, fontsize=10)
        return fig
    has_contact = "contact" in res.dtype.names
    si = physical and {"x_m", "dte_m", "mesh_force_N"} <= set(res.dtype.names)
    rows = [3] + ([2] if si else []) + ([1] if has_contact else [])
    fig, axs = plt.subplots(len(rows), 1, figsize=(8, 2.2 + 1.3 * sum(rows)), sharex=True,
                            constrained_layout=True, squeeze=False, gridspec_kw={"height_ratios": rows})
    a1 = axs[0, 0]
    if si:   # SI columns in physical units: µm and N against s; x_m = b x~, so b = x_m / x~
        x, x_m = np.asarray(res["x"], float), np.asarray(res["x_m"], float)
        big = np.abs(x) > 1e-6
        b_um = 1e6 * float(np.median(x_m[big] / x[big])) if big.any() else None
        a1.plot(res["time"], 1e6 * x_m, lw=0.8, label="x (dynamic deflection)")
        a1.plot(res["time"], 1e6 * np.asarray(res["dte_m"], float), lw=0.6, color="0.45", label="DTE")
        both = np.concatenate((1e6 * x_m, 1e6 * np.asarray(res["dte_m"], float)))
        lo, hi = float(np.min(both)), float(np.max(both))
        pad = 0.08 * (hi - lo) if hi > lo else max(1.0, abs(hi))
        if b_um:   # a flank line where it is near the motion; the axis follows the motion, not both flanks
            for y in (b_um, -b_um):
                if lo - 0.5 * (hi - lo + pad) <= y <= hi + 0.5 * (hi - lo + pad):
                    a1.axhline(y, color="0.5", lw=0.6, ls=":")
                    lo, hi = min(lo, y), max(hi, y)
        a1.set_ylim(lo - pad, hi + pad)
        a1.set_ylabel("x, DTE [µm]" + (f" (dotted: flanks ±{b_um:.4g} µm)" if b_um else ""))
        a1.legend(loc="best", fontsize=8)
        af = axs[1, 0]
        af.plot(res["time"], np.asarray(res["mesh_force_N"], float), lw=0.8, color="C3")
        af.set_ylabel("mesh force [N]")
        af.grid(True, lw=0.3, alpha=0.6)
    else:
        a1.plot(res["time"], res["x"], lw=0.8)
        _backlash_lines(a1)
        a1.set_ylabel(r"$\tilde x$ (dotted: the flanks $\pm 1$)")
    a1.grid(True, lw=0.3, alpha=0.6)
    if has_contact:
        a2 = axs[-1, 0]
        a2.step(res["time"], res["contact"], where="post", lw=0.8, color="k")
        _contact_axis(a2)
    axs[-1, 0].set_xlabel("time [s]" if physical else r"dimensionless time $\tilde t=\omega_n t$")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def find_jump(t, y, chunks: int = 100, drop: float = 0.5):
    """Time of a jump down of a signal's amplitude: ``y`` cut into ``chunks`` equal pieces, the end of the
    last piece whose range (max - min) is at least ``drop`` times the largest piece's: after it the motion
    stays small. None without such a jump (the large pieces not at least two, or not followed by two)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if y.size < 4 * chunks:
        return None
    parts = np.array_split(np.arange(y.size), chunks)
    ptp = np.array([np.ptp(y[p]) for p in parts])
    big = np.nonzero(ptp >= drop * ptp.max())[0]
    k = int(big[-1])
    if k < 2 or k > chunks - 3 or big.size < 2:
        return None
    return float(t[parts[k][-1]])


@_figure
def driveline_figure(t, pinion_speed, pinion_torque, gear_torque, x, fold_speed=None, title=None):
    """A gear pair in a driveline against time, in SI (docs/driveline.md): (a) the pinion speed [rpm] with
    the speed of the HBM branch's upper fold (``fold_speed``, rad/s), (b) the torque of the mesh on the
    pinion and (c) on the gear [N m], each on its own axis (the gear's is lambda_gd1 / lambda_pd1 times
    larger), (d) the displacement x [µm]; the jump down to the small solution (find_jump on the pinion
    torque) marked in every panel and annotated."""
    plt = _plt()
    t = np.asarray(t, float)
    rpm = np.asarray(pinion_speed, float) * 30 / np.pi
    fig, axs = plt.subplots(4, 1, figsize=(8, 9.5), sharex=True, constrained_layout=True,
                            gridspec_kw={"height_ratios": [0.8, 1, 1, 1]})
    a1, a2, a3, a4 = axs
    a1.plot(t, rpm, lw=1.2, color="k", label="pinion speed (the motor's ramp)")
    if fold_speed is not None:
        a1.axhline(fold_speed * 30 / np.pi, color="C3", ls=":", lw=1.0,
                   label=f"upper fold of the HBM branch ({fold_speed * 30 / np.pi:.0f} rpm)")
    a1.set_ylabel("pinion speed [rpm]")
    a1.legend(loc="lower right", fontsize=8)
    a1.set_title("(a) pinion speed", loc="left", fontsize=10)
    a2.plot(t, pinion_torque, lw=0.6, color="C0")
    a2.set_ylabel("torque [N m]")
    a2.set_title("(b) torque of the mesh on the pinion", loc="left", fontsize=10)
    a3.plot(t, gear_torque, lw=0.6, color="C1")
    a3.set_ylabel("torque [N m]")
    a3.set_title("(c) torque of the mesh on the gear", loc="left", fontsize=10)
    a4.plot(t, np.asarray(x, float) * 1e6, lw=0.6, color="C2")
    a4.set_ylabel("x [µm]")
    a4.set_title("(d) dynamic displacement x along the line of action", loc="left", fontsize=10)
    a4.set_xlabel("time [s]")
    for a in axs:
        a.grid(True, lw=0.3, alpha=0.6)
    tj = find_jump(t, pinion_torque)
    if tj is not None:
        for a in axs:
            a.axvline(tj, color="0.35", ls="--", lw=0.9, zorder=1)
        sj = float(np.interp(tj, t, rpm))
        a1.annotate(f"jump to the small solution\nat {tj:.2f} s ({sj:.0f} rpm)", xy=(tj, sj),
                    xytext=(0.45, 0.8), textcoords="axes fraction", ha="right", va="center", fontsize=8,
                    arrowprops=dict(arrowstyle="->", color="0.2", lw=0.8))
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def save(fig, path, dpi=130):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    write_bytes(path, buf.getvalue())
    _plt().close(fig)


# -- SI figures of a gear pair: rpm axis, mesh Hz on top, µm and N on the value axes --------------
#: panel -> (columns drawn, value-axis label, log scale)
SI_PANELS = {
    "dte": (("dte_rms_um",), "DTE RMS [µm]", True),
    "dte-pp": (("dte_pp_um",), "DTE peak-to-peak [µm]", True),
    "force": (("force_rms_N", "force_max_N"), "mesh force [N]: RMS (dynamic), max", True),
    "dynamic-factor": (("dynamic_factor",), "dynamic factor (max / static mesh force)", False),
    "orders": (("dte_o1_um", "dte_o2_um", "dte_o3_um", "dte_o4_um", "dte_o5_um"),
               "DTE mesh-order amplitude [µm]", True),
    "force-orders": (("force_o1_N", "force_o2_N", "force_o3_N", "force_o4_N", "force_o5_N"),
                     "mesh-force order amplitude [N]", True),
    "half-orders": (("dte_o0.5_um", "dte_o1.5_um", "dte_o2.5_um"),
                    "DTE half-order amplitude [µm] (period 2)", True),
}
#: the SI panels of order levels, drawn in dB with ``db=True``: panel -> (reference, its label)
DB_PANELS = {"orders": (1e0, "DTE mesh-order level [dB re 1 µm]"),
             "force-orders": (1e0, "mesh-force order level [dB re 1 N]"),
             "half-orders": (1e0, "DTE half-order level [dB re 1 µm] (period 2)")}
#: the range of an order panel in dB below its largest level
ORDER_RANGE_DB = 100.0
#: the landmarks marked on the SI curves: the jumps (folds), the contact events and the bifurcations
#: that leave period one (period doubling, Neimark-Sacker)
SI_EVENTS = ("fold", "contact_loss", "double_sided_impact", "period_doubling", "neimark_sacker")


def _mesh_hz_axis(ax, hz_per_rpm):
    sec = ax.secondary_xaxis("top", functions=(lambda r: r * hz_per_rpm, lambda f: f / hz_per_rpm))
    sec.set_xlabel("mesh frequency [Hz]")
    return sec


def _hz_per_rpm(branch):
    rpm, hz = branch.columns["rpm"], branch.columns["mesh_hz"]
    return float(hz[0] / rpm[0]) if len(rpm) else 1.0


def db_re(amplitude, ref=1.0):
    """20 log10(amplitude / ref): a level in dB re ``ref`` (the amplitude's unit: µm re 1 µm, N re 1 N);
    -inf where the amplitude is 0 (a half order of period one), drawn as a gap."""
    a = np.asarray(amplitude, dtype=float)
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(a / ref)


def _at_event(branch, e, x, y):
    """(x, y) of an event on a branch's curve (x, y over its points), interpolated between its points."""
    om = np.asarray([p.omega for p in branch.points])
    if len(om) < 2:
        return x[0], y[0]
    k = min(int(e.index), len(om) - 2)
    t = (e.omega - om[k]) / (om[k + 1] - om[k]) if om[k + 1] != om[k] else 0.0
    return x[k] + t * (x[k + 1] - x[k]), y[k] + t * (y[k + 1] - y[k])


@_figure
def si_frf_figure(branch, panels=("dte", "force"), title=None, markers=None, db=False):
    """An SI frequency response (``branch.columns`` from hbm_core.frf.nvh.attach) against pinion rpm.

    The mesh frequency in Hz is on top. One panel per entry of ``panels`` (keys of ``SI_PANELS``),
    stable solid, unstable dashed. The period-n branches of ``period_doubling_depth`` are drawn in their
    period's colour (``PERIOD_COLORS``), thinner. Marked on every curve: the folds (the jumps of a run-up or
    run-down), the impact onsets, and the period doublings and Neimark-Sacker points (where the motion
    leaves period one).

    Parameters
    ----------
    branch : Branch
        A frequency response with SI columns (``record=SIColumns(conversion)`` or ``nvh.attach``).
    panels : sequence of str, optional
        Keys of ``SI_PANELS``: "dte", "dte-pp", "force", "dynamic-factor", "orders",
        "force-orders", "half-orders".
    title : str, optional
        The figure's title.
    markers : list of (float, float, str), optional
        Points (rpm, value, label) drawn on the first panel.
    db : bool, optional
        Order panels ("orders", "force-orders", "half-orders") as levels: dB re 1 µm, dB re 1 N.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If ``branch`` has no SI columns or a panel is not a key of ``SI_PANELS``.

    Examples
    --------
    >>> import hbm_core as hc
    >>> from hbm_core.frf.nvh import SIColumns
    >>> from hbm_core.plotting.figures import si_frf_figure
    >>> conv = hc.gear_pair_preset("light-load").dimensionless()
    >>> br = hc.frequency_response(conv.params, conv.omega_from_rpm(4000), conv.omega_from_rpm(6000),
    ...                            record=SIColumns(conv, n_per_mesh=64))
    >>> fig = si_frf_figure(br, panels=("dte", "orders"), db=True)
    >>> fig.axes[1].get_ylabel()
    'DTE mesh-order level [dB re 1 µm]'
    """
    plt = _plt()
    if not getattr(branch, "columns", None) or "rpm" not in branch.columns:
        raise ParameterError("branch", "without SI columns", "needs a gear pair (hbm_core.frf.nvh.attach)")
    for p in panels:
        if p not in SI_PANELS:
            raise ParameterError("panels", p, f"must be among {', '.join(SI_PANELS)}")
    fig, axs = plt.subplots(len(panels), 1, figsize=(8, 1.0 + 2.8 * len(panels)), sharex=True,
                            constrained_layout=True, squeeze=False)
    seen, periods = set(), set()
    curves = [b for b in branch.all_branches() if getattr(b, "columns", None) and len(b.points)]
    for ax, panel in zip(axs[:, 0], panels):
        cols, label, log = SI_PANELS[panel]
        as_db = db and panel in DB_PANELS
        for b in curves:
            rpm = b.columns["rpm"]
            sub = b.period != 1 or b is not branch
            if b.period != 1:
                periods.add(b.period)
            for j, c in enumerate(cols):
                y = db_re(b.columns[c], DB_PANELS[panel][0]) if as_db else np.asarray(b.columns[c])
                color = PERIOD_COLORS.get(b.period, "C7") if (sub and len(cols) == 1) else f"C{j}"
                name = ("order " + c.split("_o", 1)[1].rsplit("_", 1)[0]) if as_db else \
                    c.replace("_um", " [µm]").replace("_N", " [N]")
                for a, e, s in _pieces(b):
                    ax.plot(rpm[a:e], y[a:e], "-" if s else "--", color=color, lw=0.9 if sub else 1.3,
                            label=name if (a == 0 and len(cols) > 1 and b is branch) else None)
                for ev in b.events:
                    if ev.type not in SI_EVENTS:
                        continue
                    st = EVENT_STYLE[ev.kind]
                    ex, ey = _at_event(b, ev, rpm, y)
                    ax.plot(ex, ey, st.marker, ms=st.size * 0.8, color=color, mfc=color if st.filled else "none",
                            zorder=st.zorder)
                    seen.add(ev.kind)
        if as_db:   # the levels within ORDER_RANGE_DB of the panel's largest (orders far below it: clipped)
            ax.set_ylabel(DB_PANELS[panel][1])
            top = max((float(np.max(db_re(b.columns[c]))) for b in curves for c in cols), default=0.0)
            if np.isfinite(top):
                ax.set_ylim(bottom=max(ax.get_ylim()[0], top - ORDER_RANGE_DB), top=top + 5.0)
        else:
            if log and all(np.all(b.columns[c] > 0) for b in curves for c in cols):
                ax.set_yscale("log")
            ax.set_ylabel(label)
        ax.grid(True, lw=0.3, alpha=0.6)
        if len(cols) > 1:
            ax.legend(fontsize=7, ncols=min(5, len(cols)), loc="best")
    if markers:
        for r, v, lab in markers:
            axs[0, 0].plot(r, v, "o", color="k", mfc="none", ms=7, label=lab)
    axs[-1, 0].set_xlabel("pinion speed [rpm]")
    _mesh_hz_axis(axs[0, 0], _hz_per_rpm(branch))
    from matplotlib.lines import Line2D
    handles = _style_handles(seen) + [Line2D([], [], color=PERIOD_COLORS.get(q, "C7"), lw=0.9,
                                             label=f"period {q} (HBM)") for q in sorted(periods)]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(5, len(handles)), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


#: the waterfall's colour range below its largest level [dB]
WATERFALL_RANGE_DB = 80.0


def _draw_waterfall(fig, ax, r, label_orders=(1, 2, 3), colorbar=True):
    """The waterfall of run ``r`` (a RunUpSI) on ``ax``: DTE spectrum against rpm and Hz in dB re 1 µm over
    WATERFALL_RANGE_DB below its largest level (the 0 Hz row not drawn: the waterfall removes each block's
    DC), the mesh orders ``label_orders`` as white lines (whole orders dashed, half orders dotted). Returns
    the QuadMesh."""
    S = np.asarray(r.spectrum)[:, 1:]
    db = 20 * np.log10(np.maximum(S, 1e-300))
    top = float(np.max(db))
    mesh = ax.pcolormesh(r.spectrum_rpm, r.spectrum_hz[1:], db.T, shading="auto", cmap="magma",
                         vmin=top - WATERFALL_RANGE_DB, vmax=top)
    if colorbar:
        fig.colorbar(mesh, ax=ax, label="DTE amplitude [dB re 1 µm]", location="bottom", shrink=0.6, aspect=40)
    rpm = np.asarray(r.spectrum_rpm)
    for m in label_orders:
        ax.plot(rpm, m * r.hz_per_rpm * rpm, "--" if float(m).is_integer() else ":", lw=0.7, color="w")
        ax.text(rpm[-1], m * r.hz_per_rpm * rpm[-1], f" {m:g}", color="k", fontsize=8, va="center")
    ax.set_ylim(0, min(r.spectrum_hz[-1], (max(label_orders) + 0.6) * r.hz_per_rpm * rpm[-1]))
    ax.set_ylabel("frequency [Hz]")
    return mesh


def _period_two(branch):
    """The period-2 sub-branches of a branch that carry SI columns (with the half orders)."""
    return [b for b in getattr(branch, "subbranches", []) if b.period == 2 and getattr(b, "columns", None)
            and "dte_o0.5_um" in b.columns and len(b.points)]


@_figure
def runup_figure(runs, branch=None, title=None, order=1, db=False):
    """Run-up / run-down order tracking against pinion rpm, and the waterfall of the first run.

    (a) The order-``order`` DTE amplitude [µm] of each run (``runs``: RunUpSI, with rpm, orders [µm],
    half_orders, direction) over the HBM's order-``order`` FRF (stable solid, unstable dashed, folds marked:
    where the runs jump). Where the HBM's period-one branch doubles its period (the branch's period-2
    sub-branches, ``period_doubling_depth`` >= 1), the period-2 branch's order ``order`` and order 0.5 are
    drawn, with the runs' tracked order 0.5: the run leaves period one there. ``db``: levels in dB re 1 µm.
    (b) A waterfall of the first run: DTE spectrum against rpm and frequency, DC removed, in dB re 1 µm with
    a colour bar over WATERFALL_RANGE_DB, the mesh orders 0.5-3 as lines."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8.5), constrained_layout=True,
                                 gridspec_kw={"height_ratios": [1.2, 1]})
    lv = (lambda a: db_re(a)) if db else (lambda a: np.asarray(a, dtype=float))
    p2 = _period_two(branch) if branch is not None else []
    if branch is not None and getattr(branch, "columns", None):
        rpm = branch.columns["rpm"]
        y = lv(branch.columns[f"dte_o{order}_um"])
        for a, b, s in _pieces(branch):
            a1.plot(rpm[a:b], y[a:b], "-" if s else "--", color="0.6" if s else "0.35", lw=3.5 if s else 1.3)
        for e in branch.events:
            if e.type in ("fold", "period_doubling", "neimark_sacker"):
                st = EVENT_STYLE[e.kind]
                a1.plot(*_at_event(branch, e, rpm, y), st.marker, ms=9 if e.type == "fold" else 7,
                        color="0.35", mfc="none", zorder=5)
        c2 = PERIOD_COLORS[2]
        for sb in p2:
            r2 = sb.columns["rpm"]
            for col, lw in ((f"dte_o{order}_um", 2.2), ("dte_o0.5_um", 1.6)):
                y2 = lv(sb.columns[col])
                for a, b, s in _pieces(sb):
                    a1.plot(r2[a:b], y2[a:b], "-" if s else "--", color=c2 if col != "dte_o0.5_um" else "C4",
                            lw=lw if s else 1.0, alpha=0.75)
    colors = {"up": "C3", "down": "C0"}
    for r in runs:
        a1.plot(r.rpm, lv(r.orders[:, order - 1]), "-", lw=0.9, color=colors.get(r.direction, "C2"),
                label=f"run-{r.direction} {r.rate_rpm_s:g} rpm/s, order {order}")
        half = getattr(r, "half_orders", None)
        if p2 and half is not None and np.size(half) and np.all(np.isfinite(half[:, 0])):
            a1.plot(r.rpm, lv(half[:, 0]), ":", lw=1.0, color=colors.get(r.direction, "C2"),
                    label=f"run-{r.direction}, order 0.5")
    if branch is not None:   # the HBM's legend entries only where it is drawn (not with --no-hbm)
        a1.plot([], [], "-", color="0.6", lw=3.5, label=f"HBM order {order}, stable")
        a1.plot([], [], "--", color="0.35", label=f"HBM order {order}, unstable")
        a1.plot([], [], "v", color="0.35", mfc="none", label="HBM fold (jump)")
        if p2:
            a1.plot([], [], "s", color="0.35", mfc="none", label="HBM period doubling (the run leaves period one)")
            a1.plot([], [], "-", color=PERIOD_COLORS[2], lw=2.2, alpha=0.75, label=f"HBM period 2, order {order}")
            a1.plot([], [], "-", color="C4", lw=1.6, alpha=0.75, label="HBM period 2, order 0.5")
    a1.set_ylabel(f"DTE order {order} " + ("level [dB re 1 µm]" if db else "amplitude [µm]"))
    a1.set_xlabel("pinion speed [rpm]")
    a1.grid(True, lw=0.3, alpha=0.6)
    a1.legend(fontsize=8)
    if runs and runs[0].hz_per_rpm:
        _mesh_hz_axis(a1, runs[0].hz_per_rpm)
    if runs and getattr(runs[0], "spectrum", None) is not None and np.size(runs[0].spectrum):
        r = runs[0]
        _draw_waterfall(fig, a2, r, (0.5, 1, 1.5, 2, 2.5, 3))
        a2.set_xlabel(f"pinion speed [rpm] (run-{r.direction})")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


#: the orders of a Campbell diagram: whole and half mesh orders
CAMPBELL_ORDERS = (0.5, 1, 1.5, 2, 2.5, 3)


@_figure
def campbell_figure(run, orders=CAMPBELL_ORDERS, title=None):
    """A Campbell diagram of a run-up (a RunUpSI): the mesh orders as lines of frequency against pinion rpm
    over the run's waterfall (dB re 1 µm, colour bar), the mesh mode's natural frequency f_n
    (``run.f_n_hz``, omega_n / 2 pi, Eq. 18c) as a horizontal line, and, where each order q crosses it, the
    crossing speed rpm_at_fn / q (``run.rpm_at_fn``: the rpm whose mesh frequency is f_n) as a vertical
    line, labelled in rpm: the speeds where order q excites the mesh resonance.

    Parameters
    ----------
    run : RunUpSI
        One run in SI (``run_up(...).in_si(conversion, rate)``).
    orders : sequence of float, optional
        The mesh orders drawn (default 0.5, 1, 1.5, 2, 2.5, 3).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If ``run`` has no waterfall or no natural frequency (a RunUpSI from ``RunUp.in_si``), or an order
        is not positive.
    """
    plt = _plt()
    if getattr(run, "spectrum", None) is None or not np.size(run.spectrum) or \
            not np.isfinite(getattr(run, "f_n_hz", np.nan)):
        raise ParameterError("run", "without a waterfall or f_n", "must be a run in SI with its waterfall "
                             "(RunUp.in_si(conversion))")
    if not orders or any(not (float(q) > 0) for q in orders):
        raise ParameterError("orders", orders, "must be positive mesh orders")
    fig, ax = plt.subplots(1, 1, figsize=(8, 6.0), constrained_layout=True)
    _draw_waterfall(fig, ax, run, tuple(orders))
    rpm = np.asarray(run.spectrum_rpm)
    lo, hi = float(rpm.min()), float(rpm.max())
    ax.axhline(run.f_n_hz, color="C2", lw=1.4, label=f"mesh mode f_n = {run.f_n_hz:.1f} Hz")
    crossings = []
    for q in orders:
        rc = run.rpm_at_fn / float(q)
        if lo <= rc <= hi:
            crossings.append((q, rc))
            ax.axvline(rc, color="C2", lw=0.9, ls="--")
            ax.plot([rc], [run.f_n_hz], "o", ms=6, mfc="none", mec="C2", mew=1.4)
            ax.annotate(f"order {q:g}: {rc:.0f} rpm", (rc, run.f_n_hz), xytext=(3, 6), textcoords="offset points",
                        fontsize=8, color="w", rotation=90, va="bottom")
    if crossings:
        ax.plot([], [], "--", color="C2", lw=0.9, label="crossing speed of an order: rpm(f_n) / order")
    ax.set_xlim(lo, hi)
    ax.set_ylim(0, max(ax.get_ylim()[1], 1.15 * run.f_n_hz))
    ax.set_xlabel(f"pinion speed [rpm] (run-{run.direction})")
    ax.legend(fontsize=8, loc="upper left")
    _mesh_hz_axis(ax, run.hz_per_rpm)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
