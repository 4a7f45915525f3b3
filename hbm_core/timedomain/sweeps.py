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


@dataclass
class SweepPoint:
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
    scale = 1.0 + np.max(np.abs(ys[-1]))
    d = lambda lag, back=0: np.max(np.abs(ys[-1 - back] - ys[-1 - back - lag]))
    for n in range(1, max_period + 1):
        if d(n) < tol * scale and d(n, 1) < tol * scale:
            if n == 1:
                return 1
            if len(ys) < 4 * n + n:
                return 0
            for m in range(1, n):
                v = np.array([d(m, b * n) for b in range(4)])
                if v.min() < 100 * tol * scale or v.max() - v.min() > 0.01 * v.max():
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
        ys.append(integ.y[:2].copy())
        q1.append(r.mean * T)
        q2.append(r.rms_total ** 2 * T)
        ex = r.extrema[:, 1]
        xe = np.concatenate((ex, [integ.y[0]]))
        mins.append(xe.min())
        maxs.append(xe.max())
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
    """Up, down or both ("both" = up then down) sweeps over the frequencies ``omegas``.

    The state is carried from one frequency to the next. Extra keywords go to
    :func:`steady_state`. Returns a list of SweepPoint in sweep order.
    """
    om = frequencies(omegas)
    if direction not in ("up", "down", "both"):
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
