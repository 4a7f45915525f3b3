"""Bifurcation diagram from time integration: Poincare samples of x once per mesh period against omega.

Up and down sweeps carry the state from one frequency to the next. At each frequency the motion is
integrated to steady state (sweeps.steady_state: period-n detected from the Poincare samples), then
``samples`` more mesh periods are sampled, and the largest Lyapunov exponent is estimated from the
variational equation along the trajectory (Benettin: one tangent vector, renormalised every mesh
period; saltation matrices at the discontinuities are applied by the integrator). The motion is
classified as "period-n" (detected period n), "chaotic" (not periodic and lambda > lyap_tol), or
"non-periodic" (not periodic within the limits, lambda <= lyap_tol: quasi-periodic or a long period).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from ..model.equation import Model
from .sweeps import frequencies, steady_state
from .integrator import Integrator


@dataclass(slots=True)
class DiagramPoint:
    omega: float
    direction: str
    period: int                 # 1..max_period, 0 not periodic
    classification: str         # "period-n", "chaotic", "non-periodic"
    lyapunov: float             # largest Lyapunov exponent, per unit dimensionless time
    poincare: list = field(default_factory=list)    # x at phase 0 (mod 2 pi)
    mean: float = float("nan")
    rms: float = float("nan")

    def to_dict(self):
        return asdict(self)


def largest_lyapunov(model, x, v, phi, omega, periods: int = 200, rtol: float = 1e-9, atol: float = 1e-11) -> float:
    """Largest Lyapunov exponent of the trajectory through (x, v, phi) at constant omega."""
    it = Integrator(model, rtol=rtol, atol=atol, variational=True)
    it.reset(0.0, x, v, phi, omega)
    T = 2 * np.pi / omega
    d = np.array([1.0, 0.0])
    acc = 0.0
    for k in range(periods):
        it.y[5:9] = (1.0, 0.0, 0.0, 1.0)
        r = it.advance(it.t + T, omega)
        if not r.success:
            return float("nan")
        d = it.monodromy @ d
        nrm = float(np.linalg.norm(d))
        if not np.isfinite(nrm) or nrm == 0.0:
            return float("nan")
        acc += math.log(nrm)
        d /= nrm
    return acc / (periods * T)


def diagram(params, omegas, directions=("up", "down"), samples: int = 64, lyapunov_periods: int = 200,
            max_periods: int = 4000, max_period: int = 8, lyap_tol: float = 1e-3, progress=None) -> list:
    """Diagram points in sweep order (see the module docstring)."""
    om = frequencies(omegas)
    samples = checks.integer("samples", samples, 1, 100_000)
    lyapunov_periods = checks.integer("lyapunov_periods", lyapunov_periods, 1, checks.MAX_PERIODS)
    max_periods = checks.integer("max_periods", max_periods, 1, checks.MAX_PERIODS)
    for d in directions:
        if d not in ("up", "down"):
            raise ParameterError("direction", d, 'must be "up" or "down"')
    model = params if isinstance(params, Model) else Model(params)
    out = []
    total = len(om) * len(directions)
    for d in directions:
        seq = np.sort(om) if d == "up" else np.sort(om)[::-1]
        it = Integrator(model, rtol=1e-10, atol=1e-12)
        it.reset(0.0, None, 0.0, 0.0, float(seq[0]))
        for w in seq:
            w = float(w)
            sp = steady_state(it, w, d, max_periods=max_periods, max_period=max_period)
            T = 2 * np.pi / w
            if sp.period:
                pc = list(sp.poincare)
            else:
                pc = []
                for _ in range(samples):
                    it.advance(it.t + T, w)
                    it.y[2] = 0.0
                    pc.append(float(it.y[0]))
            lam = largest_lyapunov(model, float(it.y[0]), float(it.y[1]), 0.0, w, lyapunov_periods)
            if sp.period:
                cls = f"period-{sp.period}"
            else:
                cls = "chaotic" if (np.isfinite(lam) and lam > lyap_tol) else "non-periodic"
            out.append(DiagramPoint(w, d, sp.period, cls, float(lam), pc, sp.mean, sp.rms))
            if progress:
                progress(len(out), total, out[-1])
    return out


def hbm_poincare(branch) -> list:
    """(omega, [x at phase 0 of each of the n mesh periods], stable) of every point of a period-n branch."""
    from ..hbm.fourier import trig_poly
    n = branch.period
    out = []
    for p in branch.points:
        psi = 2 * np.pi * np.arange(n) / n
        R = (len(p.X) - 1) // 2   # the point's own harmonics (adaptive R: the branch's highest)
        out.append((p.omega, list(map(float, trig_poly(psi, p.X, R)[0])), bool(p.stable)))
    return out
