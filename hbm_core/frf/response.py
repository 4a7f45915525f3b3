"""Frequency response with stability: HBM + continuation + Floquet + landmarks -> Branch.

The period-one response over any window (trace_window, frequency_response) and the solutions at one
frequency (solutions_at), on the tracing driver of ``driver`` that the period-n branches share. The
continuation sees only ``HBMProblem.residual_u``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..analysis.continuation import ContinuationResult, ContinuationSettings, solve_fixed
from ..analysis.stability import StabilityAnalyzer
from ..common import checks
from ..common.errors import ParameterError
from ..hbm.problem import DEFAULT_R, HBMProblem
from ..model.params import Params
from ..results import provenance
from ..results.branch import Branch, PointRecord, record_points
from . import driver
from .perioddoubling import period_doubling_branches
from . import adaptive
from .adaptive import DEFAULT_STATE_TOL, check_state_tol, harmonics_of
from .driver import Context, PointInfo


def _check_range(omega_min, omega_max):
    omega_min, omega_max = checks.frequency("omega_min", omega_min), checks.frequency("omega_max", omega_max)
    if not omega_min < omega_max:
        raise ParameterError("omega range", (omega_min, omega_max), "needs omega_min < omega_max")
    return omega_min, omega_max


# -- windows ------------------------------------------------------------------------------------------
#: The reference range of the dimensionless mesh frequency (units of the drive-side natural frequency):
#: the superharmonic resonances down to 1/4, the primary resonance with its folds and the principal
#: parametric resonance at 2. Every window's branch is traced over this range joined with the window.
REFERENCE_RANGE = (0.2, 2.5)
#: Beyond a window's upper end the branch is followed at least this much further (relative), so that
#: small excursions above omega_max (grazing folds) are followed back in.
UPPER_MARGIN = 0.1


@dataclass(slots=True)
class WindowTrace:
    """The branch through a window: the points inside it (``infos``, branch order from the low-frequency
    end), the ``breaks`` between its segments, what was covered (``success``, ``message``) and the work.
    ``traced``: every point of the trace, inside the window or not (the detached-branch search deflates
    their solutions)."""

    infos: list = field(default_factory=list)
    traced: list = field(default_factory=list)
    breaks: list = field(default_factory=list)
    success: bool = False
    message: str = ""
    start: float = float("nan")          # omega of the linear start
    end: float = float("nan")            # omega where the trace ended
    traced_range: tuple = (float("nan"), float("nan"))
    points_traced: int = 0
    nsteps: int = 0
    nrejected: int = 0
    nfev: int = 0
    npass: int = 0


def _anchor(ctx, omega, floor=1.0 / 32.0):
    """A start on the linear low-frequency end of the branch: the linear response (static deflection
    plus the response to e'', HBMProblem.initial_guess) corrected by Newton at omega, accepted when the
    orbit keeps contact (Eq. 31a linear there, one periodic solution); else at omega / 1.5, ... down to
    floor * omega. Returns (u, None) or (None, reason)."""
    prob, st = ctx.problem, ctx.settings
    w = float(omega)
    last = ""
    while w >= floor * omega:
        u, _, ok, _ = solve_fixed(prob.residual_u, np.append(prob.initial_guess(w), w), st.tol)
        if ok:
            lo, hi = prob.extrema(u[:-1])
            if driver.contact_kept(prob, lo, hi):
                return u, None
            last = f"at omega = {w:.4g} the response loses contact (min x = {lo:.4g}, max x = {hi:.4g})"
        else:
            last = f"at omega = {w:.4g} Newton did not converge from the linear response"
        w /= 1.5
    return None, (f"no contact-keeping (linear) response found at omega {floor * omega:.3g}-{omega:.3g} to "
                  f"start the branch from ({last})")


def _window_dp(settings, omega_min, omega_max):
    """Largest omega step at omega: the settings' dp_max, finer inside a window narrower than 20 dp_max
    and, outside it, at most half the distance to the window (a step, curvature included, does not jump
    into or over it: the window keeps its resolution from its ends on). Longer
    steps outside the window would save ~15 % of the continuation but change the path near grazing
    corners: with 2.5 dp_max outside, one random parameter set stalled below a window [1, 2] whose
    full curve passes."""
    dp_in = min(settings.dp_max, (omega_max - omega_min) / 20.0)
    dp_out = settings.dp_max

    def dp(w):
        d = omega_min - w if w < omega_min else (w - omega_max if w > omega_max else 0.0)
        return dp_in if d <= 0.0 else max(dp_in, min(dp_out, 0.5 * d))
    return dp


def trace_window(ctx, omega_min, omega_max, progress=None) -> WindowTrace:
    """Every period-one solution of the branch inside [omega_min, omega_max], for any window.

    Method: the branch is traced (continuation only: no Floquet, no landmarks) over the reference
    range joined with the window, [min(omega_min, 0.2), max(2.5, 1.1 omega_max)], from its linear
    low-frequency end, and what lies inside the window is kept, with the window's ends placed exactly.
    Why so:

    * The start is robust: at low frequency the forcing omega^2 e'' is small and the mesh keeps
      contact, so the linear response is an excellent guess and, Eq. (31a) being linear there, the
      periodic solution it converges to is the only contact-keeping one. Starting at omega_min
      instead fails when omega_min lies in the impact range (the linear guess does not converge).
    * It is complete: a branch can leave a window and come back (folds outside it), also after
      leaving it into a contact-keeping regime: on the Table 1 baseline the branch leaves [0.3, 0.45]
      at 0.45 with the mesh in contact and comes back at the fold at 0.4419 on the double-sided-impact
      orbit (three solutions at 0.445; time integration confirms the large orbit). No local test at
      the window's ends tells that the branch will not return, so it is followed over the whole
      reference range, where the resonances of Eq. (31a) lie, and a margin above the window.
    * It is cheap: the continuation is about half the cost of a curve; Floquet and landmarks, the other
      half, run only for the points inside the window. Seeding from time integration instead would find
      only stable orbits, one per run and after a transient, at more cost than this whole trace.

    ``success`` is True when the trace left the traced range at its upper end (back at the lower end,
    the continuation has turned round: the solution there is unique) and every crossing of the window's
    ends was solved; otherwise ``message`` names the part of the branch that was not covered.
    """
    prob, st = ctx.problem, ctx.settings
    out = WindowTrace()
    lo = min(omega_min, REFERENCE_RANGE[0])
    hi = max(REFERENCE_RANGE[1], (1.0 + UPPER_MARGIN) * omega_max)
    u0, why = _anchor(ctx, lo)
    if u0 is None:
        out.message = f"not covered: omega {omega_min:g}-{omega_max:g} ({why})"
        out.traced_range = (lo, hi)
        return out
    lo = min(lo, float(u0[-1]))
    out.traced_range, out.start = (lo, hi), float(u0[-1])
    traced, res, npass = driver.trace(ctx, u0, lo, hi, "up", progress=progress,
                                dp_max=_window_dp(st, omega_min, omega_max))
    out.nsteps, out.nrejected, out.nfev, out.npass = res.nsteps, res.nrejected, res.nfev, npass
    out.points_traced = len(traced)
    back = ""
    if res.success and res.exit < 0:
        # Back at the low-frequency end, where the branch started on the only contact-keeping solution: the
        # continuation turned round (at a grazing corner) and traced the branch a second time, backwards.
        # The turn is about half-way along the traced arclength; what follows it is dropped.
        res.success = False
        u = np.array([q.u for q in traced])
        s_len = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(u, axis=0), axis=1))))
        k = int(np.searchsorted(s_len, 0.5 * s_len[-1]))
        same = np.max(np.abs(traced[-1].X - traced[0].X)) < 1e-6 * (1.0 + np.max(np.abs(traced[0].X)))
        back = (f"the continuation turned back near omega = {traced[k].omega:.6g} and retraced the branch to its "
                f"start" if same else f"the branch came back to omega = {lo:.4g} on a second solution there")
        traced = traced[:k + 1] if same else traced
    out.traced = traced
    n_seg, missed = driver.clip(ctx, traced, omega_min, omega_max, out.infos, out.breaks)
    out.end = traced[-1].omega if traced else out.start
    win = f"omega {omega_min:g}-{omega_max:g}"
    segs = f" in {n_seg} segments (the branch leaves the window and comes back)" if n_seg > 1 else ""
    if res.success and not missed:
        out.success = True
        out.message = (f"covered {win}: the branch traced from its linear end at omega = {out.start:.4g} "
                       f"to {out.end:.4g}{segs}")
    elif res.success:
        out.message = (f"not covered: the branch's crossing of the window's end near omega = "
                       f"{', '.join(f'{w:.6g}' for w in missed)} (Newton did not converge there); the rest of "
                       f"{win} is covered{segs}")
    elif n_seg == 0 and out.end < omega_min:  # stopped before it reached the window: nothing covered
        out.message = (f"not covered: the continuation from omega = {out.start:.4g} stopped at omega = "
                       f"{out.end:.6g}, below {win}: {back or res.message}; no part of the window is covered")
    else:
        where = "inside the window" if omega_min <= out.end <= omega_max else "outside the window"
        reach = max(q.omega for q in traced) if traced else out.end
        # the last point is where the continuation stopped; where it had gone further before (it turned back
        # at a fold or a grazing corner), the words say so rather than suggest the branch ends lower
        after = (f" after it had reached omega = {reach:.6g}" if reach > out.end + 1e-9 * max(1.0, abs(reach))
                 else "")
        out.message = (f"not covered: the branch beyond omega = {out.end:.6g} ({where}), where the continuation "
                       f"stopped{after}: {back or res.message}; {win} is covered along the branch from omega = "
                       f"{out.start:.4g} up to there{segs}")
    return out


def check_depth(depth, harmonics, name: str = "period_doubling_depth") -> int:
    """The period-2^K branch is an HBM of R 2^K harmonics (each doubling doubles R, perioddoubling.switch):
    it must stay within checks.MAX_HARMONICS. The work grows fast with it (measured on the baseline at
    R = 24: depth 2 19 s and 317 MB, depth 3 128 s and 1.33 GB, depth 4, R = 384, still running at 600 s
    past 6.2 GB)."""
    depth = checks.integer(name, depth, 0, 4)
    R = checks.integer("harmonics", harmonics, 1, checks.MAX_HARMONICS)
    if R * 2 ** depth > checks.MAX_HARMONICS:
        deepest = max(k for k in range(5) if R * 2 ** k <= checks.MAX_HARMONICS)
        raise ParameterError(name, depth, f"needs R x 2^{depth} = {R * 2 ** depth} harmonics on the period-"
                             f"{2 ** depth} branch, above the limit of {checks.MAX_HARMONICS}: at R = {R} the "
                             f"depth must be <= {deepest} (or R <= {checks.MAX_HARMONICS // 2 ** depth} for "
                             f"depth {depth})")
    return depth


def frequency_response(params: Params, omega_min: float = 0.2, omega_max: float = 2.5, *,
                       harmonics: int = DEFAULT_R, n_samples: int | None = None, aft: str = "exact",
                       direction: str = "up", settings: ContinuationSettings | None = None,
                       events: bool = True, stability: bool = True, period_doubling_depth: int = 0,
                       progress=None, search: str = "default", record=None,
                       state_tol: float | None = DEFAULT_STATE_TOL) -> Branch:
    """Period-one branch inside [omega_min, omega_max] with Floquet stability and located landmarks.

    Multi-term harmonic balance (``harmonics`` harmonics, alternating frequency-time scheme with the
    contact/separation crossings located exactly) and pseudo-arclength continuation through folds and
    grazing corners; Floquet multipliers at every point (polished by shooting); folds, period doublings,
    Neimark-Sacker points, contact loss and double-sided impact located by bisection. Where a point's
    a-posteriori state error exceeds ``state_tol``, that point is solved again with R doubled (up to 4 R,
    ``hbm_core.frf.adaptive``): every point says its R (``BranchPoint.harmonics``) and whether it meets the
    tolerance (``BranchPoint.state_tol_met``).

    Any window gives every solution of the branch inside it, wherever it starts: the branch is traced from
    its linear low-frequency end over 0.2-2.5 joined with the window, and clipped to it. ``success`` is
    True only if the whole window was covered, else ``message`` says what was not; whether every point met
    ``state_tol`` is ``Branch.state_tol_met``, separately. Where the branch leaves
    the window and comes back, the points form segments (``stats["segments"]``, index ranges; no landmark is
    looked for between segments).

    Parameters
    ----------
    params : Params
        The gear pair (dimensionless, Eq. 31).
    omega_min, omega_max : float, optional
        The window of the dimensionless mesh frequency (units of the drive-side natural frequency
        omega_n), ``1e-3 <= omega_min < omega_max``.
    harmonics : int, optional
        Number of harmonics R of the HBM, 1 ... 256.
    n_samples : int, optional
        Force samples per period of the AFT (default: enough for ``harmonics``), <= 65536.
    aft : {"exact", "uniform"}, optional
        ``exact``: Gauss quadrature split at the located crossings (converges spectrally); ``uniform``:
        equidistant samples and FFT.
    direction : {"up", "down"}, optional
        Order of the points: from the omega_min end of the branch, or from the omega_max end (the same
        solutions either way).
    settings : ContinuationSettings, optional
        Step sizes and tolerances of the continuation.
    events : bool, optional
        Locate the landmarks.
    stability : bool, optional
        Compute Floquet multipliers; False skips them (and the events): points carry NaN multipliers.
    period_doubling_depth : int, optional
        K = 0 ... 4: K > 0 switches at every located period doubling onto the period-2 branch, and from
        those on to period 4, ..., 2^K (``Branch.subbranches``).
    progress : callable, optional
        ``progress(omega, n_points)``, called for every traced point (n_points: traced so far).
    search : {"none", "default", "thorough"}, optional
        The budget of the search for detached branches (isolas, high-amplitude branches not connected to
        the low-frequency end; ``hbm_core.frf.detached``): kept in ``Branch.detached``, the search recorded
        in ``Branch.search`` and summarised in ``message``.
    record : PointRecord, optional
        Extra columns of every point, computed as part of the run (``hbm_core.results.branch.PointRecord``,
        e.g. the SI columns of a gear pair, ``hbm_core.frf.nvh.SIColumns(conv)``): into ``Branch.columns``
        of the branch and of its sub- and detached branches, its settings into the provenance.
    state_tol : float or None, optional
        Tolerance on every period-one point's state error (``BranchPoint.state_error``: the distance of the
        HBM state to the true periodic orbit, max norm over x and dx/dt, dimensionless), 1e-12 ... 1;
        default 1e-4. A point above it is solved again at 2R, then 4R (``harmonics`` is the R asked, not
        exceeding ``hbm_core.common.checks.MAX_HARMONICS``); a point still above it at that bound is flagged
        (``state_tol_met`` False) and ``message`` names it (where, and its state error). The tolerance is a
        verdict of its own, ``Branch.state_tol_met`` (also ``stats["state_tol"]["met"]``), apart from
        ``success``, which stays coverage: such a point is reported, not missed (typically a grazing orbit,
        whose HBM converges slowest). Period-2^K sub-branches keep their R; their points are checked
        against the tolerance (``state_tol_met``) and count in ``Branch.state_tol_met``.
        ``None`` (or ``"off"``): every point at ``harmonics`` (today's fixed-R speed; ``state_tol_met`` None).
        Needs ``stability`` (the estimate comes from the Floquet polish): without it the points stay at
        ``harmonics`` (the message says so), and :func:`solutions_at` still applies it to the solutions it
        returns.

    Returns
    -------
    Branch
        The points in branch order with their stability, the events, ``success`` and ``message`` (what
        was covered), the settings in ``solver`` and the ``provenance`` (versions, call, start time).

    Raises
    ------
    ParameterError
        For a parameter of the wrong type, NaN or out of range (the window, ``harmonics``,
        ``n_samples``, ``aft``, ``direction``, ``period_doubling_depth``, ``settings``, ``record``,
        ``state_tol``).

    See Also
    --------
    solutions_at : every solution of the branch at one frequency.
    problem_for : the HBM problem of a branch (time histories from its coefficients).

    Examples
    --------
    >>> import hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 2.5)
    >>> br.success
    True
    >>> sorted({e.type for e in br.events})
    ['contact_loss', 'double_sided_impact', 'fold', 'period_doubling']
    >>> float(br.omega.min()), float(br.omega.max())      # the window's ends, placed exactly
    (0.2, 2.5)

    A window has every solution of the branch inside it, also where the branch leaves it and comes back:

    >>> w = hc.frequency_response(hc.baseline(), 0.55, 0.65)
    >>> w.success, len(hc.solutions_at(w, 0.6))
    (True, 3)
    """
    _call = provenance.call_of("frequency_response", locals())
    from .detached import attach, check_mode
    check_mode(search)
    if not isinstance(params, Params):
        from ..model.params import as_params
        as_params(params)
    omega_min, omega_max = _check_range(omega_min, omega_max)
    if not isinstance(aft, str) or aft not in ("exact", "uniform"):
        raise ParameterError("aft", aft, 'must be "exact" or "uniform"')
    if settings is not None and not isinstance(settings, ContinuationSettings):
        raise ParameterError("settings", type(settings).__name__, "must be a hbm_core.ContinuationSettings")
    if record is not None and not isinstance(record, PointRecord):
        raise ParameterError("record", type(record).__name__, "must be a hbm_core.results.branch.PointRecord "
                                                              "(columns(branch), settings(), physical())")
    if progress is not None and not callable(progress):
        raise ParameterError("progress", type(progress).__name__, "must be a function progress(omega, n_points)")
    if not isinstance(direction, str) or direction not in ("up", "down"):
        raise ParameterError("direction", direction, 'must be "up" or "down"')
    if isinstance(period_doubling_depth, bool) or not isinstance(period_doubling_depth, (int, np.integer)) \
            or not 0 <= period_doubling_depth <= 4:
        raise ParameterError("period_doubling_depth", period_doubling_depth, "must be an integer 0 ... 4")
    check_depth(period_doubling_depth, harmonics)
    state_tol = check_state_tol(state_tol)
    settings = settings or ContinuationSettings()
    t_start = time.perf_counter()
    problem = HBMProblem(params, R=harmonics, n_samples=n_samples, aft=aft)
    analyzer = StabilityAnalyzer(problem.model)
    # make_branch applies the tolerance where there is stability (the state error); without it the points stay
    # at the asked R, but solutions_at, which always computes stability, still applies it (solver["state_tol"])
    ctx = Context(problem, analyzer, settings, state_tol)
    tr = trace_window(ctx, float(omega_min), float(omega_max), progress)
    infos, breaks = tr.infos, tr.breaks
    if direction == "down":
        infos = infos[::-1]
        for info in infos:
            if info.tangent is not None:
                info.tangent = -info.tangent
        breaks = [len(infos) - 2 - b for b in breaks[::-1]]
    segments = driver.segments(breaks, len(infos))
    res = ContinuationResult(success=tr.success, message=tr.message, nsteps=tr.nsteps, nrejected=tr.nrejected,
                             nfev=tr.nfev)
    br = driver.make_branch(ctx, infos, res, tr.npass, params, events, stability, t_start,
                      {"direction": direction, "omega_min": omega_min, "omega_max": omega_max,
                       "traced_range": [float(tr.traced_range[0]), float(tr.traced_range[1])],
                       "start_omega": tr.start},
                      breaks=breaks, stats_extra={"points_traced": tr.points_traced, "segments": segments})
    attach(ctx, br, tr, search, omega_min, omega_max, events, stability)   # the detached branches
    from .gaps import explain_gap
    gap = explain_gap(ctx, br, tr, omega_min, omega_max)
    if gap:
        br.message += "; " + gap
    ones = br.period_one_branches()
    adaptive.common_length(ones)     # one problem_for evaluates every point (X padded to the highest R)
    if br.points:   # the accuracy each point states, over every period-one curve found
        pts = [q for b in ones for q in b.points]
        br.message += "; " + driver.state_error_words(pts)
        if state_tol is not None and not stability:
            br.message += (f"; state_tol = {state_tol:.2g} not applied to the points (stability off, so no state "
                           f"error): every point at R = {problem.R} (solutions_at applies it to its solutions)")
        elif state_tol is not None:
            br.message += "; " + adaptive.words(pts, ctx.state_tol, problem.R, adaptive.bound(problem))
    if period_doubling_depth and stability and events:
        # The period-2n branches inside a window can be born at doublings outside it (the baseline's period-2
        # branch over 0.657-1.805 crosses [0.8, 1.0]): they are switched onto from the period-one branch over
        # the reference range joined with the window, traced over that range, and clipped to the window.
        lo, hi = min(omega_min, REFERENCE_RANGE[0]), max(omega_max, REFERENCE_RANGE[1])
        parent = br if (lo, hi) == (omega_min, omega_max) else frequency_response(
            params, lo, hi, harmonics=harmonics, n_samples=n_samples, aft=aft, settings=settings,
            progress=progress, search="none", state_tol=None)   # its period doublings only: at the asked R
        br.subbranches = period_doubling_branches(ctx, parent, period_doubling_depth, lo, hi, progress,
                                                  window=(omega_min, omega_max))
        if state_tol is not None:   # their R stays 2^K R: each point is checked against the tolerance, not raised
            for sb in br.subbranches:
                adaptive.check_points(sb, state_tol)
            n = sum(p.state_tol_met is False for sb in br.subbranches for p in sb.points)
            if n:
                br.message += (f"; state_tol = {state_tol:.2g} NOT met at {n} point{'s' if n > 1 else ''} of the "
                               "period-doubling sub-branches (their R is not raised; each one's message says where)")
    if state_tol is not None and stability and br.points:
        # success is coverage (nothing missed); the tolerance is a separate verdict (Branch.state_tol_met):
        # a point left above it at the bound is reported (state_tol_met False, named in the message), not missed
        br.stats.setdefault("state_tol", {"tol": state_tol})["met"] = bool(br.state_tol_met)
    from dataclasses import asdict
    br.provenance = provenance.collect(_call, {**br.solver, "continuation": asdict(settings), "events": events,
                                              "stability": stability,
                                              "period_doubling_depth": period_doubling_depth,
                                              "search": search, "state_tol": state_tol})
    if record is not None:
        record_points(br, record)
    return br


def problem_for(branch: Branch) -> HBMProblem:
    """The HBM problem of a branch's points (its highest R, ``solver["harmonics_max"]``, with its samples;
    the branch's AFT and period).

    Its :meth:`~hbm_core.HBMProblem.orbit` gives the time history of a point from its coefficients:
    x(phi) = ``problem_for(br).orbit(point.X, phi)`` at mesh phases phi = omega t. With adaptive harmonics
    (``state_tol``) a point solved with fewer harmonics (``point.harmonics``) has zeros above them, so the
    same problem evaluates every point.

    Parameters
    ----------
    branch : Branch

    Returns
    -------
    HBMProblem

    Raises
    ------
    ParameterError
        If ``branch`` is not a Branch.

    Examples
    --------
    >>> import numpy as np, hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
    >>> prob = hc.problem_for(br)
    >>> x = prob.orbit(br.points[0].X, np.linspace(0, 2 * np.pi, 64))
    >>> bool(abs(x.min() - br.points[0].min_x) < 1e-3)
    True
    """
    if not isinstance(branch, Branch):
        raise ParameterError("branch", type(branch).__name__, "must be a hbm_core.Branch")
    s = branch.solver
    return HBMProblem(branch.params, R=s.get("harmonics_max", s["harmonics"]),
                      n_samples=s.get("samples_max", s["samples"]), aft=s.get("aft", "exact"),
                      period=s.get("period", 1))


def _distance(X, Y) -> float:
    """max |X - Y| of two coefficient vectors, the shorter padded with zeros (adaptive.pad)."""
    R = max(harmonics_of(X), harmonics_of(Y))
    return float(np.max(np.abs(adaptive.pad(X, R) - adaptive.pad(Y, R))))


def solutions_at(branch: Branch, omega: float, problem: HBMProblem | None = None,
                 analyzer: StabilityAnalyzer | None = None, tol: float = 1e-10) -> list:
    """All solutions of the branch (of its period) and of its detached branches at ``omega``, in branch
    order (the primary branch first).

    Each is corrected exactly onto omega (Newton from the coefficients interpolated between the two points
    around it, with the higher R of the two, ``BranchPoint.harmonics``) and given its Floquet stability and
    state error; where the branch was computed with a ``state_tol`` (with or without stability) and the error
    exceeds it, R is doubled as in :func:`frequency_response`. Where the branch folds, there are several. Their ``X`` have the
    branch's length (``problem_for(branch)`` evaluates them).

    Parameters
    ----------
    branch : Branch
        From :func:`frequency_response` (or :meth:`hbm_core.Branch.from_json` of a file written with coefficients).
    omega : float
        Dimensionless mesh frequency inside the branch's window.
    problem : HBMProblem, optional
        The branch's problem (default :func:`problem_for` of it); used for the solutions at its R.
    analyzer : optional
        The stability analyser (default: one for the branch's model).
    tol : float, optional
        Newton tolerance on the residual, > 0.

    Returns
    -------
    list of BranchPoint
        In branch order; empty if the branch does not pass omega.

    Raises
    ------
    ParameterError
        If ``branch`` is not a Branch, ``omega`` is not a finite number or lies outside the branch's
        window (an empty list would read as "no solution there"), or ``tol`` is invalid.

    Examples
    --------
    >>> import numpy as np, hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 2.5)
    >>> sols = hc.solutions_at(br, 0.6)
    >>> [s.stable for s in sols]             # two stable orbits around an unstable one
    [True, False, True]
    >>> bool(np.abs(sols[1].multipliers).max() > 1)
    True
    """
    from ..hbm.problem import newton
    if not isinstance(branch, Branch):
        raise ParameterError("branch", type(branch).__name__, "must be a hbm_core.Branch")
    omega = checks.frequency("omega", omega)
    tol = checks.real("tol", tol, 0.0, lo_open=True)
    lo, hi = branch.solver.get("omega_min"), branch.solver.get("omega_max")
    if lo is not None and hi is not None and not (lo - 1e-12 * abs(lo) <= omega <= hi + 1e-12 * abs(hi)):
        raise ParameterError("omega", omega, f"is outside the branch's window [{lo:g}, {hi:g}] (compute the "
                                             "frequency response over a window that contains it)")
    top = problem_for(branch) if problem is None or problem.R != branch.solver.get("harmonics_max", problem.R) \
        else problem
    problem = problem or top
    analyzer = analyzer or StabilityAnalyzer(problem.model)
    s_tol = branch.solver.get("state_tol")
    base_R = int(branch.solver["harmonics"])
    base = problem if problem.R == base_R else HBMProblem(
        branch.params, R=base_R, n_samples=branch.solver["samples"], aft=problem.aft, period=problem.period)
    settings = ContinuationSettings(tol=min(tol, ContinuationSettings().tol))   # the refinement's Newton
    levels = adaptive.Levels(Context(base, analyzer, settings, s_tol))
    levels.by_R.setdefault(problem.R, Context(problem, analyzer, settings, s_tol))
    out = []
    pairs = [(p, q) for b in branch.period_one_branches()   # detached too
             for p, q in zip(b.points[:-1], b.points[1:])]
    for a, b in pairs:
        if not ((a.omega - omega) * (b.omega - omega) <= 0.0 and a.omega != b.omega):
            continue
        s = (omega - a.omega) / (b.omega - a.omega)
        R = max(a.harmonics or top.R, b.harmonics or top.R)   # 0: a file without it, at the branch's R
        # with a tolerance, each solution's R follows from its own state error, as the branch's points' did
        # (from the asked R up), not from its neighbours': the same solution from two branches (a window and
        # the full curve) has the same R; the pair's R if Newton does not converge at the asked one
        r = None
        for R_try in ((base_R, R) if s_tol is not None and R != base_R else (R,)):
            ctx = levels.get(R_try)
            r = newton(ctx.problem, adaptive.pad(a.X + s * (b.X - a.X), R_try), omega, tol=tol)
            if r.success:
                break
        if not r.success:
            continue
        info = PointInfo(ctx, np.append(r.X, omega), None, None)
        if s_tol is not None:
            while info.stability.state_error > s_tol and info.ctx.problem.R < adaptive.bound(base):
                q = adaptive.resolve(levels, info, 2 * info.ctx.problem.R)
                if q is None:
                    break
                info = q
        # the branch's length (problem_for(branch) evaluates it), longer where it was raised beyond the branch
        pt = info.point(R=top.R if info.ctx.problem.R < top.R else None)
        if any(_distance(pt.X, q.X) < 1e-7 for q in out):
            continue  # the same solution reached from both sides of a point
        if s_tol is not None and np.isfinite(pt.state_error):   # solutions_at always has stability
            pt.state_tol_met = bool(pt.state_error <= s_tol)
        out.append(pt)
    return out
