"""Multi-term harmonic balance with AFT, Eqs. (32)-(47): residual, analytic Jacobian, Newton.

The residual of the period-one solution ``x(phi) = E(phi) X`` (Eq. 32, phi = omega t) is

    S(X, omega) = omega^2 D2 X + F[N(phi, x, omega x_phi)] + omega^2 F[e_phiphi]     (46)

For a period-n solution (``period = n``) the same machinery runs in the subharmonic phase
psi = phi / n: the harmonics are those of omega / n, the mesh series are evaluated at phi = n psi,
the velocity is (omega / n) x_psi, and the excitation's harmonic r becomes harmonic n r.

where F[.] are the Fourier coefficients (42)-(45) and N the forces of
:func:`hbm_core.model.equation.forces`. Errata applied: the mean balance is
S1 = Fda1 + Fk1 - Fp1 - Fg1 (the paper prints +Fq1 in 46a), and the excitation
enters as +e'' on the left, i.e. -(r omega)^2 e_r, following -e~'' on the right
of (31a) (the paper prints +(r omega)^2 e in 46b,c).

The Jacobian is analytic through the AFT: the products N_x * basis and
N_v * basis' are assembled from 2R harmonics of N_x and N_v (Toeplitz-Hankel),
plus, with the ``exact`` sampling rule, the boundary terms of the moving
crossing phases where the forces jump.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import aft
from ..common import checks
from . import fourier
from .contract import PeriodicProblem
from ..common.errors import ParameterError
from ..model.equation import E_PHIPHI, Model, forces
from ..model.params import Params

DEFAULT_R = 24


def default_samples(R: int, aft: str = "exact", q: int = 8) -> int:
    """Default samples per period. Exact rule: q = 8 Gauss nodes in each of max(16, 2R) cells, which
    integrates the projections to ~1e-15 (residual) and ~1e-10 (Jacobian) at R = 24; uniform: 8R
    rounded up to a power of 2."""
    if aft == "uniform":
        return int(2 ** np.ceil(np.log2(max(16, 8 * R))))
    return q * int(max(16, 2 * R))


@dataclass(slots=True)
class NewtonResult:
    """Outcome of :func:`newton` (``success`` and ``message`` as in scipy's OptimizeResult).

    Attributes
    ----------
    X : ndarray, shape (2R + 1,)
        The Fourier coefficients of x (mean, cos/sin of harmonics 1..R) at the last iterate.
    omega : float
        The (fixed) dimensionless mesh frequency.
    success : bool
        The residual fell below the tolerance.
    message : str
        Why it stopped.
    nit, nfev : int
        Iterations and residual evaluations.
    residual : float
        max abs(S(X, omega)) at the end.

    Examples
    --------
    >>> import hbm_core as hc
    >>> prob = hc.HBMProblem(hc.baseline(), R=8)
    >>> r = hc.newton(prob, prob.initial_guess(0.3), 0.3)
    >>> r.success, r.X.shape, r.residual < 1e-10
    (True, (17,), True)
    """

    X: np.ndarray
    omega: float
    success: bool
    message: str
    nit: int
    nfev: int
    residual: float


class HBMProblem(PeriodicProblem):
    """Harmonic balance of Eq. (31a) for R harmonics: residual S(X, omega) and its Jacobian (Eq. 47).

    It implements ``hbm_core.hbm.contract.PeriodicProblem``, the contract of the frequency-response driver
    (each member's returns, shapes and cost are written there); its ``residual_u`` is the
    ``hbm_core.analysis.continuation.ResidualFunction`` that the continuation traces.

    x(phi) = X[0] + sum_r X[2r-1] cos(r phi / period) + X[2r] sin(r phi / period), phi = omega t the mesh
    phase; the nonlinear forces are evaluated in time and transformed back (alternating frequency-time).

    Parameters
    ----------
    params : Params or Model
        The gear pair.
    R : int, optional
        Harmonics of the solution, 1 ... 256 (times ``period``).
    n_samples : int, optional
        Force samples per period (default from R), > 2R.
    aft : {"exact", "uniform"}, optional
        ``exact``: Gauss pieces split at the located crossings (default); ``uniform``: the paper's DFT.
    q : int, optional
        Gauss nodes per piece (``exact``), 1 ... 64.
    period : int, optional
        Mesh periods per solution period (2, 4, ... for period-n branches).

    Raises
    ------
    ParameterError
        For a parameter of the wrong type or out of range.

    Examples
    --------
    >>> import numpy as np, hbm_core as hc
    >>> prob = hc.HBMProblem(hc.baseline(), R=8)
    >>> X = hc.newton(prob, prob.initial_guess(0.3), 0.3).X
    >>> x = prob.orbit(X, np.linspace(0, 2 * np.pi, 5))     # x at five mesh phases
    >>> x.shape, bool((x > 1).all())                        # in drive-side contact at 0.3
    ((5,), True)
    """

    def __init__(self, params, R: int = DEFAULT_R, n_samples: int | None = None,
                 aft: str = "exact", q: int = 8, period: int = 1):
        model = params if isinstance(params, Model) else Model(params)
        period = checks.integer("period", period, 1)  # mesh periods per solution period
        R = checks.integer("R (harmonics)", R, 1, checks.MAX_HARMONICS * period)
        if not isinstance(aft, str) or aft not in ("exact", "uniform"):
            raise ParameterError("aft", aft, 'must be "exact" or "uniform"')
        q = checks.integer("q (Gauss nodes per piece)", q, 1, 64)
        if n_samples is None:
            n_samples = default_samples(int(R), aft, q)
        n_samples = checks.integer("n_samples", n_samples, 2 * R + 1, checks.MAX_SAMPLES * period)
        if aft == "exact" and n_samples % q:
            raise ParameterError("n_samples", n_samples, f"must be a multiple of q = {q} for aft='exact'")
        self.period = int(period)
        self.model = model
        self.params = model.params
        self.R = int(R)
        self.n = 2 * self.R + 1
        self.aft = aft
        self.n_samples = int(n_samples)
        self.rule = fourier.SamplingRule(model, self.R, self.n_samples, aft, q, self.period)
        self.scale = fourier.projection_scale(self.R)
        self.r = fourier.harmonic_numbers(self.R).astype(float)
        self.d2 = -self.r**2
        self.assembler = fourier.product_assembler(self.R)
        self._diag = np.diag_indices(self.n)
        K = model.A.shape[1]
        ecc = np.zeros(self.n)   # coefficients of d2e/dphi2 in the harmonics of omega / period
        for r in range(1, K + 1):
            k = r * self.period
            if k <= self.R:
                ecc[2 * k - 1], ecc[2 * k] = model.A[E_PHIPHI, r - 1], model.B[E_PHIPHI, r - 1]
        self.ecc = ecc
        a = self.assembler   # the problem's fixed data of aft.evaluate
        self.kernel_data = (self.scale, self.d2, ecc, a.i1.ravel(), a.i2.ravel(), a.c1.ravel(),
                            a.c2.ravel())
        self.nfev = 0
        self.njev = 0
        self._exact_rule = None
        self._kernel_args = None
        self._basis0 = None
        self._cache = {}
        from ..model.equation import jump_levels
        self.has_jumps = jump_levels(model).size > 0   # else the Leibniz terms vanish

    # ------------------------------------------------------------------ residual
    def residual(self, X, omega, jac: bool = True):
        """S(X, omega) and, if ``jac``, dS/dX (n, n) and dS/domega (n,): one compiled call (aft.py)."""
        if not jac:
            return self.residual_u(np.append(X, omega), False)
        S, J = self.residual_u(np.append(X, omega))
        return S, J[:, :-1], J[:, -1]

    def crossing_jumps(self, X, omega, smp):
        """Jump N(before) - N(after), in phase order, of the forces at each located crossing of the
        samples ``smp``, and x' = dx/dphi there (the saltation matrices of floquet.py; the AFT's
        Leibniz terms use the same kernel)."""
        m = self.model
        return aft._jumps(smp.cross_phi, smp.cross_level, smp.cross_dir, np.ascontiguousarray(X, dtype=float),
                          self.R, omega / self.period, float(self.period), m.mean, m.A, m.B, m.P, float(m.Tp),
                          float(m.params.x_switch), float(m.params.x_switch_g))

    def samples(self, X):
        """Samples of the AFT rule for X (the last one is cached)."""
        return self._cached("samples", X, self.rule.samples)

    def exact_samples(self, X):
        """Samples of the crossing-located rule (used by Floquet whatever the AFT rule)."""
        if self.aft == "exact":
            return self.samples(X)
        return self._cached("exact samples", X, self._exact_rule_get().samples)

    def _exact_rule_get(self):
        if self._exact_rule is None:
            self._exact_rule = fourier.SamplingRule(self.model, self.R, default_samples(self.R), "exact",
                                                    period=self.period)
        return self._exact_rule

    def _cached(self, key, X, compute):
        """compute(X), remembered for the last X under ``key`` (results are shared: do not modify)."""
        hit = self._cache.get(key)
        if hit is not None and np.array_equal(hit[0], X):
            return hit[1]
        val = compute(X)
        self._cache[key] = (np.array(X, dtype=float, copy=True), val)
        return val

    def residual_u(self, u, jac: bool = True):
        """Continuation form: u = [X, omega] -> (S, [dS/dX | dS/domega]) (NLvib-style (R, dR));
        ``jac=False``: S. One compiled AFT evaluation (PeriodicProblem.residual_u)."""
        self.nfev += 1
        self.njev += bool(jac)
        S, J = aft.evaluate(self, u[:-1], u[-1], jac)
        return (S, J) if jac else S

    def kernel_args(self) -> tuple:
        """The fixed arguments of the compiled residual (aft.kernel_args, made once): the data of
        aft.residual_u_kernel, for compiled callers (analysis.hbm_step)."""
        if self._kernel_args is None:
            self._kernel_args = aft.kernel_args(self)
        return self._kernel_args

    # ------------------------------------------------------------------ orbit
    def orbit(self, X, phi, deriv: int = 0):
        """x (or its ``deriv``-th derivative with respect to the phase) of the coefficients ``X`` at the
        phases ``phi`` (array; rad of the basis' period: for a period-one problem the mesh phase omega t).
        ``X`` may hold another number of harmonics than the problem (2R' + 1 coefficients: a solution
        solved again with more harmonics, frf.adaptive): its own are evaluated."""
        X = np.asarray(X)
        return fourier.basis(phi, (X.shape[0] - 1) // 2, deriv) @ X

    def state(self, X, omega, phi: float = 0.0) -> np.ndarray:
        """(x, dx/dt) of the HBM orbit at mesh phase phi (dt = dphi / omega; X in harmonics of omega/period)."""
        psi = phi / self.period
        X = np.asarray(X)
        # every branch point's Floquet start: the basis at phase 0 made once (for this problem's R; an X of
        # another R, a point solved again with more harmonics by frf.adaptive, is evaluated with its own)
        if psi == 0.0 and X.shape[0] == 2 * self.R + 1:
            if self._basis0 is None:
                self._basis0 = (fourier.basis(0.0, self.R), fourier.basis(0.0, self.R, 1))
            return np.array([(self._basis0[0] @ X)[0], omega / self.period * (self._basis0[1] @ X)[0]])
        return np.array([self.orbit(X, psi)[0], omega / self.period * self.orbit(X, psi, 1)[0]])

    def extremum_phases(self, X):
        """Phases of the local extrema of x (roots of x', located to round-off; the last X is cached:
        a branch point asks for its extrema and for its distance to grazing)."""
        rule = self.rule if self.aft == "exact" else self._exact_rule_get()
        return self._cached("extrema", X, rule.extrema)

    def extrema(self, X):
        """(min x, max x) over the period: x at the located roots of x' and at the cell edges."""
        rule = self.rule if self.aft == "exact" else self._exact_rule_get()
        return rule.extrema_range(X)   # one compiled call (every traced point asks)

    def initial_guess(self, omega: float) -> np.ndarray:
        """Static deflection plus the linear response to e'' on the contact side."""
        X = np.zeros(self.n)
        X[0] = self.model.static_deflection()
        # linear single-side response: x'' + 2 zeta (1+sigma) x' + x = omega^2 r^2 e_r
        zeta, sigma = self.params.zeta, self.params.sigma
        for r in range(1, self.R + 1):
            c, s = 2 * r - 1, 2 * r
            f = -omega**2 * np.array([self.ecc[c], self.ecc[s]])
            if not f.any():
                continue  # unexcited harmonic (0/0 at an undamped resonance r omega = 1 with zeta = 0)
            w = r * omega
            a, b = 1.0 - w**2, 2 * zeta * (1 + sigma) * w
            det = a * a + b * b
            if det == 0.0:
                continue  # excited harmonic exactly at an undamped resonance: no linear guess
            X[c] = (a * f[0] - b * f[1]) / det
            X[s] = (b * f[0] + a * f[1]) / det
        return X


def newton(problem: HBMProblem, X0, omega: float, tol: float = 1e-10, maxiter: int = 30) -> NewtonResult:
    """Newton-Raphson on the harmonic-balance residual S(X, omega) = 0 at fixed omega (Eq. 47).

    Parameters
    ----------
    problem : HBMProblem
    X0 : array_like, shape (2R + 1,)
        Starting coefficients (e.g. ``problem.initial_guess(omega)`` or a branch point's ``X``).
    omega : float
        Dimensionless mesh frequency, >= 1e-3.
    tol : float, optional
        Tolerance on max abs(S), > 0.
    maxiter : int, optional
        Largest number of iterations, >= 1.

    Returns
    -------
    NewtonResult

    Raises
    ------
    ParameterError
        For a wrong ``problem`` type, ``X0`` of the wrong shape or not finite, or ``omega``, ``tol``,
        ``maxiter`` out of range.

    Examples
    --------
    >>> import hbm_core as hc
    >>> prob = hc.HBMProblem(hc.baseline(), R=8)
    >>> r = hc.newton(prob, prob.initial_guess(0.3), 0.3)
    >>> r.success, r.message
    (True, 'converged')
    """
    if not isinstance(problem, HBMProblem):
        raise ParameterError("problem", type(problem).__name__, "must be a hbm_core.HBMProblem")
    omega = checks.frequency("omega", omega)
    tol = checks.real("tol", tol, 0.0, lo_open=True)
    maxiter = checks.integer("maxiter", maxiter, 1, 10_000)
    try:
        X = np.array(X0, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError("X0", X0, f"must be {problem.n} finite coefficients") from None
    if X.shape != (problem.n,) or not np.all(np.isfinite(X)):
        raise ParameterError("X0", f"shape {X.shape}", f"must be {problem.n} finite coefficients (2R + 1)")
    nf0 = problem.nfev
    res = np.inf
    for it in range(1, maxiter + 1):
        S, JX, _ = problem.residual(X, omega)
        res = float(np.max(np.abs(S)))
        if not np.isfinite(res):
            return NewtonResult(X, omega, False, "residual is not finite", it, problem.nfev - nf0, res)
        try:
            dX = np.linalg.solve(JX, -S)
        except np.linalg.LinAlgError:
            return NewtonResult(X, omega, False, "singular Jacobian", it, problem.nfev - nf0, res)
        X = X + dX
        if res < tol and np.max(np.abs(dX)) < 1e3 * tol * (1 + np.max(np.abs(X))):
            res = float(np.max(np.abs(problem.residual(X, omega, jac=False))))
            if res < tol:
                return NewtonResult(X, omega, True, "converged", it, problem.nfev - nf0, res)
    return NewtonResult(X, omega, False, f"no convergence in {maxiter} iterations (|S| = {res:.2e})",
                        maxiter, problem.nfev - nf0, res)
