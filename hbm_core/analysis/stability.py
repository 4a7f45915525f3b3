"""Floquet stability of period-one orbits, Eqs. (49)-(50).

Erratum: the stiffness term of (49)/(50) is g/(1+sigma) k f'(x), f' the derivative of the
backlash function (31j), not f(x); it is dN/dx of model.forces.

The multipliers of an HBM orbit along the *truncated* Fourier series converge
only like R^-3 near grazing (the time spent in contact is sensitive to the
crossing phases). So the HBM orbit is polished first: one or two shooting
Newton steps on the period map, (M - I) dy = -(phi_T(y) - y), using the
event-located integrator with the variational matrix (piecewise between the
switching levels, saltation matrices where the forces jump). The monodromy of
that integration gives the multipliers, accurate to ~1e-9 whatever R is. Near a
fold (M - I singular) or if the polish does not converge, the monodromy of
one period from the HBM state itself is used and ``polished`` is False.

The polish runs only where the HBM multipliers are unreliable: where the HBM state misses the period map by
more than the map's own accuracy (10 rtol). On smooth orbits (no impact) the HBM state is a fixed point to
that accuracy and one period map is all a point costs; near grazing and on impacting orbits it is not, and
there the polish moves the multipliers by up to 4e-4 (baseline) to 9e-4 (the peers' problem, H10): skipping
it there would move the period-doubling landmarks far beyond their 1e-10 (measured with a polish census,
issue 31). So the test is the residual itself, not a guess at where grazing is.

The same period maps give an a-posteriori estimate of the HBM's own error, ``state_error``: the distance
(max norm over (x, x'), dimensionless) of the HBM state at phase 0 to the fixed point of the period map,
estimated as the polished state plus one more Newton step from it, y + (M - I)^-1 (y - phi_T(y)), minus
the HBM state. It costs a 2x2 solve: the period maps are those of the polish. Where the polish converged
it is the shooting's own answer (to the period map's accuracy, ~1e-9); where it did not (near a fold,
M - I nearly singular) it is the first-order estimate from the HBM state, and ``polished`` says so.

The period maps, the polish, the multipliers and the state error of many points are one compiled call
(:func:`shoot_kernel`, :meth:`StabilityAnalyzer.analyze_many`): a branch's accepted points are analysed
together, without the integrator's Python wrapper around each period map (reset, checks, the result
object: it cost more than the compiled integration itself, issue 31).

``floquet.monodromy`` (collocation along the HBM series) is the
paper-faithful alternative and an independent check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .floquet import multipliers
from ..common import checks
from ..common.jit import jit
from ..model.equation import forces as _forces_py
from ..model.equation import series_into_jit
from ..timedomain import kernel as _kernel
from ..timedomain.integrator import Integrator

_forces = jit(_forces_py)


@dataclass(slots=True)
class Stability:
    multipliers: np.ndarray     # complex (2,), by decreasing modulus
    monodromy: np.ndarray       # (2, 2)
    stable: bool
    y0: np.ndarray              # (x, x') at phase 0 on the periodic orbit used
    polished: bool              # shooting converged
    shooting_residual: float    # |phi_T(y0) - y0| before the last correction
    nfev: int
    #: distance (max norm, dimensionless) of the HBM state y0_hbm to the periodic orbit's state at phase 0
    state_error: float = float("nan")


@jit
def _max2(a, b):
    """max(|a|, |b|) as np.abs(r).max() gives it (NaN propagates)."""
    a, b = abs(a), abs(b)
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@jit
def _start_region(levels, rflags, mean, A, B, P, Tp, x, v, sbuf, phibuf):
    """Integrator._start_region at phase 0: the contact region of (x, x'), on a level by the sign of x''."""
    r = np.searchsorted(levels, x, side="right")
    if r > 0 and x == levels[r - 1]:
        if v < 0.0:
            r -= 1
        elif v == 0.0:
            phibuf[0] = 0.0
            s = series_into_jit(sbuf, mean, A, B, phibuf)[:, 0]
            a = -_forces(s, x, 0.0, rflags[r, 0], rflags[r, 1], rflags[r, 2], rflags[r, 3], P, Tp)[0]
            if a < 0.0:
                r -= 1
    return r



@jit
def _period_map(mean, A, B, P, levels, rflags, Tp, rtol, atol, max_step, max_steps, omega, periods,
                x, v, yv, bufs, counters):
    """phi_T(x, x') over ``periods`` mesh periods from phase 0, as Integrator.reset + advance(wrap_phase=False)
    do it (the same kernel, the same arguments: the same numbers). yv holds the end state (x, x', phi, int x,
    int x^2, M row-major). Returns (ok, nfev)."""
    knots, pw, pT, te, out, cross, ext, pc, sbuf, phibuf = bufs
    for i in range(yv.shape[0]):
        yv[i] = 0.0
    yv[0] = x
    yv[1] = v
    yv[5] = 1.0
    yv[8] = 1.0
    reg = _start_region(levels, rflags, mean, A, B, P, Tp, x, v, sbuf, phibuf)
    pw[0] = omega
    pT[0] = Tp
    t1 = periods * 2 * np.pi / omega
    t = 0.0
    h = 0.0
    n0 = counters[0]
    while True:
        st, t, h, reg, n_out, n_c, n_e, n_p = _kernel.integrate_kernel(
            mean, A, B, P, levels, rflags, knots, pw, pT, yv, t, t1, h, reg, rtol, atol, max_step, max_steps,
            te, out, cross, ext, pc, 0.0, counters)
        if st != _kernel.BUFFER_FULL:
            break
    return st == _kernel.OK, counters[0] - n0



@jit
def _newton_distance(a, b, c, d, r0, r1, y0, y1, z0, z1):
    a, d = a - 1.0, d - 1.0
    det = a * d - b * c
    if det == 0.0 or not np.isfinite(det):
        return np.inf
    e = abs(y0 - (d * r0 - b * r1) / det - z0)
    e2 = abs(y1 - (a * r1 - c * r0) / det - z1)
    if e2 > e:
        e = e2
    return e if np.isfinite(e) else np.inf


def shoot_kernel(mean, A, B, P, levels, rflags, Tp, rtol, atol, max_step, max_steps, max_polish, polish_tol,
                 max_correction, periods, omegas, y_hbm, y_start, mu, M_out, y_out, flags, res_out, err_out,
                 nfev_out):
    """StabilityAnalyzer.analyze for each row k: the orbit through y_hbm[k] at omegas[k], the polish from
    y_start[k]. Writes the multipliers mu (k, 2) complex, the monodromy used M_out (k, 2, 2), its state
    y_out (k, 2), flags (k, 3) int: [first period map succeeded, polished, stable], the shooting residual,
    the state error and the right-hand-side evaluations."""
    ny = _kernel.NY_BASE + 4
    yv = np.zeros(ny)
    counters = np.zeros(3, dtype=np.int64)
    cap = 4096
    bufs = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(0), np.zeros((0, ny)), np.zeros((cap, 5)),
            np.zeros((0, 2)), np.zeros((0, 1 + ny)), np.empty((mean.shape[0], 1)), np.empty(1))
    Mi = np.empty((2, 2))
    rhs = np.empty(2)
    for k in range(omegas.shape[0]):
        omega = omegas[k]
        zh0, zh1 = y_hbm[k, 0], y_hbm[k, 1]
        y0, y1 = y_start[k, 0], y_start[k, 1]
        ok, nfev = _period_map(mean, A, B, P, levels, rflags, Tp, rtol, atol, max_step, max_steps, omega,
                                   periods, y0, y1, yv, bufs, counters)
        if not ok:
            flags[k, 0] = 0
            flags[k, 1] = 0
            flags[k, 2] = 0
            y_out[k, 0], y_out[k, 1] = y0, y1
            res_out[k] = np.inf
            err_out[k] = np.nan
            nfev_out[k] = nfev
            continue
        r0, r1 = yv[0] - y0, yv[1] - y1
        m00, m01, m10, m11 = yv[5], yv[6], yv[7], yv[8]
        res = _max2(r0, r1)
        u00, u01, u10, u11 = m00, m01, m10, m11      # the monodromy used, and its state
        yu0, yu1 = y0, y1
        floor = 10.0 * rtol * (1.0 + _max2(y0, y1))
        for _ in range(max_polish):
            if res < floor:
                break  # at the accuracy of the period map: the HBM multipliers are reliable, no polish
            Mi[0, 0], Mi[0, 1], Mi[1, 0], Mi[1, 1] = m00 - 1.0, m01, m10, m11 - 1.0
            rhs[0], rhs[1] = -r0, -r1
            try:
                dy = np.linalg.solve(Mi, rhs)
            except Exception:   # singular M - I (numpy's LinAlgError) or non-finite
                break
            d0, d1 = dy[0], dy[1]
            if not (np.isfinite(d0) and np.isfinite(d1)):
                break
            if _max2(y0 + d0 - zh0, y1 + d1 - zh1) > max_correction:
                break  # near a fold (M - I singular) or no nearby periodic orbit
            n0, n1 = y0 + d0, y1 + d1
            ok2, nf = _period_map(mean, A, B, P, levels, rflags, Tp, rtol, atol, max_step, max_steps, omega,
                                      periods, n0, n1, yv, bufs, counters)
            nfev += nf
            if not ok2:
                break
            s0, s1 = yv[0] - n0, yv[1] - n1
            res2 = _max2(s0, s1)
            if res2 >= res:
                break  # no progress: the noise floor of the integration
            y0, y1, r0, r1, res = n0, n1, s0, s1, res2
            m00, m01, m10, m11 = yv[5], yv[6], yv[7], yv[8]
            u00, u01, u10, u11 = m00, m01, m10, m11
            yu0, yu1 = y0, y1
        flags[k, 0] = 1
        flags[k, 1] = 1 if res < polish_tol * (1.0 + _max2(y0, y1)) else 0
        # multipliers (floquet.multipliers): eigenvalues by decreasing modulus
        tr = u00 + u11
        det = u00 * u11 - u01 * u10
        sq = np.sqrt(complex(0.25 * tr * tr - det))
        a = 0.5 * tr + sq
        b = 0.5 * tr - sq
        if abs(b) > abs(a):
            a, b = b, a
        mu[k, 0], mu[k, 1] = a, b
        flags[k, 2] = 1 if max(abs(a), abs(b)) < 1.0 else 0
        M_out[k, 0, 0], M_out[k, 0, 1], M_out[k, 1, 0], M_out[k, 1, 1] = u00, u01, u10, u11
        y_out[k, 0], y_out[k, 1] = yu0, yu1
        res_out[k] = res
        err_out[k] = _newton_distance(m00, m01, m10, m11, r0, r1, y0, y1, zh0, zh1)
        nfev_out[k] = nfev


_shoot = jit(shoot_kernel)


class StabilityAnalyzer:
    """Monodromy of period-one orbits of one model (keeps one variational integrator)."""

    def __init__(self, model, rtol: float = 1e-10, atol: float = 1e-12, max_polish: int = 3,
                 polish_tol: float | None = None, max_correction: float = 1e-2):
        self.model = model
        self.integ = Integrator(model, rtol=rtol, atol=atol, variational=True)
        self.max_polish = max_polish
        # the period map is accurate to a few hundred rtol: the polish cannot go below that
        self.polish_tol = 300.0 * rtol if polish_tol is None else polish_tol
        self.max_correction = max_correction

    def period_map(self, y0, omega, periods: int = 1):
        """(phi_T(y0), M) over ``periods`` mesh periods from phase 0."""
        it = self.integ
        it.reset(0.0, float(y0[0]), float(y0[1]), 0.0, omega)
        res = it.advance(periods * 2 * np.pi / omega, omega, wrap_phase=False)
        if not res.success:
            return None, None, res.nfev
        return it.y[:2].copy(), it.monodromy, res.nfev

    def analyze(self, y0, omega, guess=None, periods: int = 1) -> Stability:
        """Polish the orbit through y0 (the HBM state at phase 0) and return its multipliers.

        ``guess``: a better start for the polish (e.g. y0 plus the previous point's correction,
        which varies smoothly along a branch); the correction is still bounded relative to y0.
        ``periods``: the orbit's period in mesh periods (period-n solutions).
        """
        y_hbm = np.array(y0, dtype=float).reshape(1, 2)
        y = y_hbm if guess is None else np.array(guess, dtype=float).reshape(1, 2)
        return self.analyze_many(y_hbm, [omega], periods, y)[0]

    def analyze_many(self, y0s, omegas, periods: int = 1, guesses=None) -> list:
        """:meth:`analyze` for each row of ``y0s`` (k, 2) at ``omegas`` (k,): one compiled call for all."""
        y_hbm = np.ascontiguousarray(y0s, dtype=float).reshape(-1, 2)
        y_start = y_hbm if guesses is None else np.ascontiguousarray(guesses, dtype=float).reshape(-1, 2)
        w = np.ascontiguousarray(omegas, dtype=float).reshape(-1)
        for name, arr in (("x", y_start[:, 0]), ("v", y_start[:, 1]), ("omega", w)):
            if not np.isfinite(arr).all():   # the integrator's own refusal (Integrator.reset)
                checks.real(name, float(arr[~np.isfinite(arr)][0]))
        k = w.size
        mu = np.full((k, 2), np.nan + 0j)
        M = np.full((k, 2, 2), np.nan)
        y_use = np.empty((k, 2))
        flags = np.zeros((k, 3), dtype=np.int64)
        res, err, nfev = np.empty(k), np.empty(k), np.zeros(k, dtype=np.int64)
        m, it = self.model, self.integ
        _shoot(m.mean, m.A, m.B, m.P, m.levels, m.region_flags, float(m.Tp), it.rtol, it.atol, it.max_step,
               it.max_steps, int(self.max_polish), float(self.polish_tol), float(self.max_correction),
               int(periods), w, y_hbm, y_start, mu, M, y_use, flags, res, err, nfev)
        return [Stability(mu[i], M[i], bool(flags[i, 2]), y_use[i], bool(flags[i, 1]), float(res[i]),
                          int(nfev[i]), float(err[i])) for i in range(k)]


def newton_distance(M, r, y, y_ref) -> float:
    """max |y + dy - y_ref| with the Newton step dy = -(M - I)^-1 r of the period map at y (r = phi_T(y) - y,
    M its monodromy): the distance of y_ref to the fixed point, to first order in |r| (inf if M - I is
    singular). The 2x2 solve in closed form on Python floats (np.linalg.solve costs ~10 us a call)."""
    (a, b), (c, d) = M.tolist()   # Python floats: numpy scalar arithmetic costs ~1 us an operation
    a, d = a - 1.0, d - 1.0
    r0, r1 = r.tolist()
    (y0, y1), (z0, z1) = np.asarray(y).tolist(), np.asarray(y_ref).tolist()
    det = a * d - b * c
    if det == 0.0 or not math.isfinite(det):
        return float("inf")
    e = max(abs(y0 - (d * r0 - b * r1) / det - z0), abs(y1 - (a * r1 - c * r0) / det - z1))
    return float(e) if math.isfinite(e) else float("inf")
