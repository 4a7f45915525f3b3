"""Time-integration frequency sweeps: steady state, period detection, mean and RMS.

At each frequency the state is carried over from the previous one (as a
slowly swept experiment would), the equation is integrated period by period,
and the Poincare samples (x, x' at phase 0 mod 2 pi) are compared with those
1..max_period periods earlier. The smallest n with two consecutive matches
within ``tol`` is the period (1 = period-one, n = period-n); if none is found
within ``max_periods`` the motion is reported non-periodic (period 0). Mean and
RMS come from the integrals of x and x^2 over the last n periods (exact to
the integrator tolerance), min and max from the located extrema.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from ..model.equation import Model
from .integrator import Integrator


@dataclass(slots=True)
class SweepPoint:
    """The steady state at one frequency of a time-integration :func:`sweep` (dimensionless).

    Attributes
    ----------
    omega : float
        Mesh frequency (units of omega_n).
    direction : str
        ``"up"`` or ``"down"``: the sweep it belongs to.
    mean : float
        Mean of x (half backlashes) over the last n periods.
    rms : float
        RMS of x - mean.
    rms_total : float
        RMS of x.
    min_x, max_x : float
        Extrema of x (located at x' = 0).
    period : int
        1 period-one, n period-n, 0 not periodic within ``max_periods``.
    periods : int
        Mesh periods integrated at this frequency.
    poincare : list of float
        The last Poincare samples of x (at phase 0 mod 2 pi; period-n: n values).
    x0, v0 : float
        The state at the end (the start of the next frequency).

    Examples
    --------
    >>> import hbm_core as hc
    >>> pt = hc.sweep(hc.baseline(), [0.3])[0]
    >>> pt.period, pt.direction, len(pt.poincare)
    (1, 'up', 1)
    """

    omega: float
    direction: str
    mean: float
    rms: float            # RMS of x - mean
    rms_total: float
    min_x: float
    max_x: float
    period: int           # 1 period-one, n period-n, 0 not periodic within max_periods
    periods: int          # mesh periods integrated at this frequency
    poincare: list        # the last Poincare samples of x (period-n: n values)
    x0: float = 0.0       # state at the end (start of the next frequency)
    v0: float = 0.0

    def to_dict(self):
        return asdict(self)


def _detect_period(ys, tol, max_period):
    """Smallest n with two consecutive Poincare matches y_k = y_{k-n} whose shorter lags m < n are
    those of a real period-n orbit: |y_k - y_{k-m}| the same (to 1 %) at k, k-n, k-2n, k-3n and well above
    tol. A transient spiralling into a shorter period (multipliers rotating by ~2 pi/n per period) matches
    lag n early, but its shorter-lag distances keep changing."""
    # ys: (x, x') pairs as Python floats; plain float arithmetic (this runs once per mesh period of every
    # sweep point: numpy's per-call overhead on two-element arrays was 40 % of a bifurcation diagram's time)
    x1, v1 = ys[-1]
    scale = 1.0 + max(abs(x1), abs(v1))

    def d(lag, back=0):
        a, b = ys[-1 - back], ys[-1 - back - lag]
        return max(abs(a[0] - b[0]), abs(a[1] - b[1]))

    for n in range(1, max_period + 1):
        if d(n) < tol * scale and d(n, 1) < tol * scale:
            if n == 1:
                return 1
            if len(ys) < 4 * n + n:
                return 0
            for m in range(1, n):
                v = [d(m, b * n) for b in range(4)]
                if min(v) < 100 * tol * scale or max(v) - min(v) > 0.01 * max(v):
                    return 0
            return n
    return 0


def steady_state(integ: Integrator, omega: float, direction: str = "", min_periods: int = 20,
                 max_periods: int = 4000, tol: float = 1e-8, max_period: int = 8,
                 stats_periods: int = 64) -> SweepPoint:
    """Integrate at constant omega from the integrator's current state until periodic."""
    omega = checks.frequency("omega", omega)
    max_periods = checks.integer("max_periods", max_periods, 1, checks.MAX_PERIODS)
    min_periods = checks.integer("min_periods", min_periods, 1)
    max_period = checks.integer("max_period", max_period, 1, 64)
    stats_periods = checks.integer("stats_periods", stats_periods, 1)
    T = 2.0 * np.pi / omega
    ys, q1, q2, mins, maxs = [], [], [], [], []
    period = 0
    k_end = max_periods
    # restart the phase clock at a multiple of 2 pi so Poincare samples are at phase 0
    integ.y[2] = np.mod(integ.y[2], 2 * np.pi)
    ph0 = integ.y[2]
    if ph0 > 1e-12 and 2 * np.pi - ph0 > 1e-12:
        r = integ.advance(integ.t + (2 * np.pi - ph0) / omega, omega, wrap_phase=False)
        if not r.success:
            raise RuntimeError(r.message)
    integ.y[2] = 0.0
    for k in range(max_periods):
        r = integ.advance(integ.t + T, omega, extrema=True, wrap_phase=True)
        if not r.success:
            raise RuntimeError(f"time integration failed at omega = {omega}: {r.message}")
        integ.y[2] = 0.0  # exactly one period: phase back to 0 (removes round-off drift)
        ys.append((float(integ.y[0]), float(integ.y[1])))
        q1.append(r.mean * T)
        q2.append(r.rms_total ** 2 * T)
        ex = r.extrema[:, 1]
        y0 = ys[-1][0]
        mins.append(min(y0, float(ex.min())) if ex.size else y0)
        maxs.append(max(y0, float(ex.max())) if ex.size else y0)
        if k + 1 >= max(min_periods, 5 * max_period + 2):
            n = _detect_period(ys, tol, max_period)
            if n:
                period = n
                k_end = k + 1
                break
    n_avg = period if period else min(stats_periods, len(ys))
    S1 = float(np.sum(q1[-n_avg:]))
    S2 = float(np.sum(q2[-n_avg:]))
    Tn = n_avg * T
    mean = S1 / Tn
    ms = S2 / Tn
    rms = math.sqrt(max(ms - mean * mean, 0.0))
    pc = [float(y[0]) for y in ys[-(period if period else min(stats_periods, len(ys))):]]
    return SweepPoint(float(omega), direction, mean, rms, math.sqrt(max(ms, 0.0)),
                      float(np.min(mins[-n_avg:])), float(np.max(maxs[-n_avg:])), period,
                      k_end, pc, float(integ.y[0]), float(integ.y[1]))


def frequencies(omegas) -> np.ndarray:
    """A non-empty 1-D array of frequencies, each finite and >= checks.OMEGA_MIN."""
    try:
        om = np.asarray(omegas, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError("omegas", omegas, "must be a list of numbers") from None
    if om.ndim != 1 or om.size == 0:
        raise ParameterError("omegas", omegas, "must be a non-empty list of frequencies")
    for w in om:
        checks.frequency("omega", w)
    return om


def sweep(params, omegas, direction: str = "up", x0: float | None = None, v0: float = 0.0,
          rtol: float = 1e-10, atol: float = 1e-12, progress=None, **kw) -> list:
    """Time-integration frequency sweep: steady state, period and RMS at each frequency.

    The state is carried from one frequency to the next (as in a slowly swept experiment), so an up and
    a down sweep land on different branches where the response is multivalued. At each frequency the
    equation is integrated period by period until the Poincare samples repeat (period detection).

    Parameters
    ----------
    params : Params or Model
        The gear pair.
    omegas : array_like of float
        Dimensionless mesh frequencies (any order; each sweep sorts them), each >= 1e-3.
    direction : {"up", "down", "both"}, optional
        ``both``: up, then down.
    x0 : float, optional
        Start displacement (default the static deflection).
    v0 : float, optional
        Start velocity.
    rtol, atol : float, optional
        Integrator tolerances, > 0.
    progress : callable, optional
        ``progress(k, n, point)`` after each frequency.
    **kw
        Passed on to the steady-state search: ``max_periods`` (largest number of periods per frequency,
        default 4000), ``min_periods`` (20), ``tol`` (Poincare match, 1e-8), ``max_period`` (largest
        period detected, 8), ``stats_periods`` (periods averaged when not periodic, 64).

    Returns
    -------
    list of SweepPoint
        In sweep order.

    Raises
    ------
    ParameterError
        For a parameter of the wrong type, shape, NaN or out of range.

    Examples
    --------
    Up and down below the primary resonance, where the mesh keeps contact (Eq. 31a is linear there):
    period-one orbits, the same either way.

    >>> import hbm_core as hc
    >>> pts = hc.sweep(hc.baseline(), [0.3, 0.35], "both")
    >>> [(p.direction, p.omega, p.period) for p in pts]
    [('up', 0.3, 1), ('up', 0.35, 1), ('down', 0.35, 1), ('down', 0.3, 1)]
    >>> abs(pts[0].rms - pts[3].rms) < 1e-6
    True
    """
    om = frequencies(omegas)
    if x0 is not None:
        x0 = checks.real("x0", x0)
    v0 = checks.real("v0", v0)
    if progress is not None and not callable(progress):
        raise ParameterError("progress", type(progress).__name__, "must be a function progress(k, n, point)")
    unknown = set(kw) - {"min_periods", "max_periods", "tol", "max_period", "stats_periods"}
    if unknown:
        raise ParameterError(sorted(unknown)[0], kw[sorted(unknown)[0]], "is not a setting of sweep")
    if not isinstance(direction, str) or direction not in ("up", "down", "both"):
        raise ParameterError("direction", direction, 'must be "up", "down" or "both"')
    model = params if isinstance(params, Model) else Model(params)
    integ = Integrator(model, rtol=rtol, atol=atol)
    runs = {"up": [("up", np.sort(om))], "down": [("down", np.sort(om)[::-1])],
            "both": [("up", np.sort(om)), ("down", np.sort(om)[::-1])]}[direction]
    out = []
    total = sum(len(o) for _, o in runs)
    for d, seq in runs:
        integ.reset(0.0, model.static_deflection() if x0 is None else x0, v0, 0.0, float(seq[0]))
        for w in seq:
            pt = steady_state(integ, float(w), d, **kw)
            out.append(pt)
            if progress:
                progress(len(out), total, pt)
    return out
