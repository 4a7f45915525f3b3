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

The same period maps give an a-posteriori estimate of the HBM's own error, ``state_error``: the distance
(max norm over (x, x'), dimensionless) of the HBM state at phase 0 to the fixed point of the period map,
estimated as the polished state plus one more Newton step from it, y + (M - I)^-1 (y - phi_T(y)), minus
the HBM state. It costs a 2x2 solve: the period maps are those of the polish. Where the polish converged
it is the shooting's own answer (to the period map's accuracy, ~1e-9); where it did not (near a fold,
M - I nearly singular) it is the first-order estimate from the HBM state, and ``polished`` says so.

``floquet.monodromy`` (collocation along the HBM series) is the
paper-faithful alternative and an independent check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .floquet import multipliers
from ..timedomain.integrator import Integrator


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
        y_hbm = np.array(y0, dtype=float)
        y = y_hbm.copy() if guess is None else np.array(guess, dtype=float)
        nfev = 0
        yT, M, nf = self.period_map(y, omega, periods)
        nfev += nf
        if yT is None:
            nan = np.full(2, np.nan + 0j)
            return Stability(nan, np.full((2, 2), np.nan), False, y, False, np.inf, nfev, float("nan"))
        r = yT - y
        res = float(np.abs(r).max())
        M_use, y_use = M, y.copy()
        floor = 10.0 * self.integ.rtol * (1.0 + float(np.abs(y).max()))
        for _ in range(self.max_polish):
            if res < floor:
                break  # at the accuracy of the period map
            try:
                dy = np.linalg.solve(M - np.eye(2), -r)
            except np.linalg.LinAlgError:
                break
            if not np.isfinite(dy).all() or np.max(np.abs(y + dy - y_hbm)) > self.max_correction:
                break  # near a fold (M - I singular) or no nearby periodic orbit
            yT2, M2, nf = self.period_map(y + dy, omega, periods)
            nfev += nf
            if yT2 is None:
                break
            r2 = yT2 - (y + dy)
            res2 = float(np.abs(r2).max())
            if res2 >= res:
                break  # no progress: the noise floor of the integration
            y, r, res, M = y + dy, r2, res2, M2
            M_use, y_use = M2, y.copy()
        polished = res < self.polish_tol * (1.0 + float(np.abs(y).max()))
        res_use = res
        mu = multipliers(M_use)
        err = newton_distance(M, r, y, y_hbm)
        return Stability(mu, M_use, bool(np.abs(mu).max() < 1.0), y_use, polished, res_use, nfev, err)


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
