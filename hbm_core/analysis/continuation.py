"""Pseudo-arclength continuation of F(u) = 0, u = (y, p): a generic driver.

It knows nothing of gears or harmonics. The problem is any function
``fun(u) -> (F, J)`` with F of shape (n,) and J = dF/du of shape (n, n+1)
(the NLvib convention, :class:`ResidualFunction`); the continuation parameter is the last component of u.
Settings are a separate object (as in BifurcationKit.jl), and the result
reports ``success``, ``message`` and its work counters (as scipy's solvers do).

Predictor: tangent step u + ds t (the paper's Eq. 48 with its sign convention
absorbed in the orientation of t). Corrector: Newton on [F(u); t.(u - u_pred)] = 0.
Step size adapts to the Newton iteration count and to the turning angle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.linalg import lapack

from ..common.errors import ParameterError


@runtime_checkable
class ResidualFunction(Protocol):
    """The whole contract of a problem for :func:`continuation`, :func:`correct` and :func:`solve_fixed`.

    ``fun(u, jac=True) -> (F, J)``: u of shape (n + 1,), the unknowns y followed by the continuation
    parameter p; F = F(u) of shape (n,); J = dF/du of shape (n, n + 1) (the last column dF/dp). With
    ``jac=False`` F only (no caller here asks for it; the contract keeps it for callers that need only the
    residual). A non-finite F marks a point where the problem is not defined: the corrector rejects the
    step. The cost is the problem's; the continuation adds one dense (n + 1)-square LAPACK solve per
    evaluation (the corrector makes 2-7 evaluations per accepted step, the step size adapts to that count).
    ``HBMProblem.residual_u`` is one (hbm_core.hbm.contract.PeriodicProblem).
    """

    def __call__(self, u: np.ndarray, jac: bool = True):
        ...


@dataclass(frozen=True)
class ContinuationSettings:
    """Settings of the pseudo-arclength continuation (:func:`continuation`, :func:`frequency_response`).

    Parameters
    ----------
    ds : float
        Initial arclength step, > 0.
    ds_min, ds_max : float
        Bounds of the step, 0 < ds_min <= ds_max.
    max_steps : int
        Bound on accepted + rejected steps, >= 1.
    tol : float
        Newton tolerance on max abs(F) and on the update, > 0.
    max_newton : int
        Iterations per corrector, >= 1.
    max_angle : float
        Largest accepted angle between successive tangents (rad), > 0.
    p_weight : float
        Weight of the parameter (omega) in the arclength norm, > 0.
    dp_max : float
        Largest change of the parameter per step (the resolution of narrow peaks), > 0.

    Raises
    ------
    ParameterError
        For a value of the wrong type, NaN or out of range.

    Examples
    --------
    >>> import hbm_core as hc
    >>> st = hc.ContinuationSettings(dp_max=0.01)
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3, settings=st)
    >>> br.solver["dp_max"]
    0.01
    """

    ds: float = 0.02
    ds_min: float = 1e-7
    ds_max: float = 0.15
    max_steps: int = 5000
    tol: float = 1e-10
    max_newton: int = 7
    max_angle: float = 0.3
    p_weight: float = 1.0
    dp_max: float = 0.02

    def __post_init__(self):
        for name in ("ds", "ds_min", "ds_max", "tol", "max_angle", "p_weight", "dp_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ParameterError(name, v, "must be a finite number > 0")
        if self.ds_min > self.ds_max:
            raise ParameterError("ds_min", self.ds_min, f"must be <= ds_max = {self.ds_max}")
        for name in ("max_steps", "max_newton"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ParameterError(name, v, "must be an integer >= 1")


@dataclass(slots=True)
class ContinuationResult:
    """Outcome of :func:`continuation` (``success`` and ``message`` as in scipy's solvers): the accepted
    points ``u`` and their unit ``tangents`` in branch order, the work counters (accepted and rejected
    steps, evaluations of ``fun``) and ``exit``: +1 the curve left by p_max, -1 by p_min, 0 it did not
    leave."""

    u: list = field(default_factory=list)          # accepted points
    tangents: list = field(default_factory=list)   # unit tangents (weighted norm), oriented along the branch
    success: bool = False
    message: str = ""
    nsteps: int = 0
    nrejected: int = 0
    nfev: int = 0
    exit: int = 0                                  # +1: left by p_max, -1: left by p_min, 0: did not leave


def _solve(A, b):
    """A x = b by LAPACK's dgesv (numpy's solve adds ~8 us of checks per call at n ~ 50: ~1500 calls per curve)."""
    x, info = lapack.dgesv(A, b)[2:]
    if info != 0:
        raise np.linalg.LinAlgError(f"singular matrix (dgesv info = {info})")
    return x


def _unit(z, w):
    return z / np.sqrt(np.dot(z * w, z))


def unit_tangent(J, t_prev, w):
    """Unit tangent of the curve F(u) = 0 with orientation t_prev.dot(t) > 0 (weighted)."""
    A = np.vstack((J, (t_prev * w)[None, :]))
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    return _unit(_solve(A, rhs), w)


def correct(fun, u_pred, t, w, tol, max_newton, compiled=None):
    """Newton on [F(u); (w t).(u - u_pred)] = 0. Returns (u, J, nit, ok, nfev, tangent).

    ``compiled``: a compiled corrector of the same problem, ``compiled(u_pred, t, w, tol, max_newton)`` with
    these returns and this iteration (e.g. analysis.hbm_step.corrector for an HBMProblem): it is called
    instead, and ``fun`` is not.

    Converged when |F| < tol with an update of the size of the tolerance, or when the residual after
    the update, estimated from the observed contraction theta = |du_k| / |du_(k-1)| as theta |F_k|
    (conservative for quadratic convergence), is below tol / 10 (J of the last evaluation is returned
    as the point's Jacobian: the update is that small). ``tangent`` is the unit tangent of that J
    oriented along t: the bordered matrix of the last update is the tangent's, so one factorisation
    gives both.
    """
    if compiled is not None:
        return compiled(u_pred, t, w, tol, max_newton)
    u = u_pred.copy()
    nfev = 0
    d_prev = None
    n1 = u.size
    rhs = np.zeros((n1, 2))
    rhs[-1, 1] = 1.0
    tw = (t * w)[None, :]
    for it in range(1, max_newton + 1):
        F, J = fun(u)
        nfev += 1
        if not np.isfinite(F).all():
            return u, J, it, False, nfev, None
        rhs[:-1, 0] = -F
        rhs[-1, 0] = -np.dot(tw[0], u - u_pred)
        try:
            sol = _solve(np.vstack((J, tw)), rhs)
        except np.linalg.LinAlgError:
            return u, J, it, False, nfev, None
        du = sol[:, 0]
        u = u + du
        fmax, dmax = np.abs(F).max(), np.abs(du).max()
        scale = 1.0 + np.abs(u).max()
        if fmax < tol and dmax < 1e3 * tol * scale:
            return u, J, it, True, nfev, _unit(sol[:, 1], w)
        if d_prev is not None and fmax < 1e-5 and dmax < 0.1 * d_prev and (dmax / d_prev) * fmax < 0.1 * tol:
            return u, J, it, True, nfev, _unit(sol[:, 1], w)
        d_prev = dmax
    return u, J, max_newton, False, nfev, None


def solve_fixed(fun, u0, tol=1e-10, max_newton=30):
    """Newton in y at the fixed parameter u0[-1]. Returns (u, J, ok, nfev)."""
    u = np.array(u0, dtype=float)
    nfev = 0
    for _ in range(max_newton):
        F, J = fun(u)
        nfev += 1
        if not np.isfinite(F).all():
            return u, J, False, nfev
        try:
            dy = _solve(J[:, :-1], -F)
        except np.linalg.LinAlgError:
            return u, J, False, nfev
        u[:-1] += dy
        if np.abs(F).max() < tol and np.abs(dy).max() < 1e3 * tol * (1.0 + np.abs(u).max()):
            return u, J, True, nfev
    return u, J, False, nfev


def continuation(fun, u0, p_min, p_max, direction=+1, settings: ContinuationSettings | None = None,
                 on_point=None, orientation=None, stop=None, dp_max=None, compiled=None) -> ContinuationResult:
    """Pseudo-arclength continuation of F(u) = 0, u = (y, p), for any (F, J).

    Follows the solution curve through ``u0`` from p = u0[-1] in ``direction`` until p leaves
    [p_min, p_max], through folds (tangent predictor, corrector orthogonal to it). The last point is placed
    exactly on the bound that was left.

    Parameters
    ----------
    fun : ResidualFunction
        ``fun(u, jac=True) -> (F, J)`` with F of shape (n,) and J of shape (n, n + 1) (``jac=False``: F).
    u0 : array_like, shape (n + 1,)
        A point near the curve (corrected by Newton at fixed p first).
    p_min, p_max : float
        The parameter range, p_min < p_max.
    direction : {1, -1}, optional
        Increasing or decreasing p at the start.
    settings : ContinuationSettings, optional
    on_point : callable, optional
        ``on_point(u, J, t)`` for every accepted point (its return value is ignored).
    orientation : array_like, optional
        A vector the initial tangent should point along (default: increasing p for direction > 0).
    stop : callable, optional
        ``stop(u) -> reason or None`` ends the curve at an accepted point (success, with the reason as
        message).
    dp_max : callable, optional
        ``dp_max(p) -> float``: the largest change of p per step from a point at p (default: the
        settings' constant ``dp_max``).
    compiled : callable, optional
        A compiled corrector of the same problem, called as ``analysis.continuation.correct`` is and with
        its returns (e.g. ``analysis.hbm_step.corrector`` for an HBMProblem): each step's corrector is then
        one compiled call. ``fun`` is still used for the rest (the start, the end on a bound).

    Returns
    -------
    ContinuationResult
        ``u`` (the accepted points), ``success``, ``message``, ``nsteps``, ``nrejected``, ``nfev``.

    Raises
    ------
    ParameterError
        If ``fun`` is not callable, ``u0`` not a finite 1-D array, the range or ``direction`` invalid.

    Examples
    --------
    The unit circle y^2 + p^2 = 1 from (y, p) = (-1, 0), through its fold at p = 1 and back:

    >>> import numpy as np, hbm_core as hc
    >>> def circle(u, jac=True):
    ...     F = np.array([u[0] ** 2 + u[1] ** 2 - 1.0])
    ...     return (F, np.array([[2 * u[0], 2 * u[1]]])) if jac else F
    >>> res = hc.continuation(circle, [-1.0, 0.0], -0.5, 2.0)
    >>> u = np.array(res.u)
    >>> res.success, bool(u[:, 0].max() > 0.5)            # round the fold onto y > 0
    (True, True)
    >>> bool(np.allclose(u[:, 0] ** 2 + u[:, 1] ** 2, 1.0))   # every point on the circle
    True
    """
    if not callable(fun):
        raise ParameterError("fun", type(fun).__name__, "must be a function fun(u, jac=True) -> (F, J)")
    try:
        u0 = np.array(u0, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError("u0", u0, "must be a 1-D array of finite numbers") from None
    if u0.ndim != 1 or u0.size < 2 or not np.isfinite(u0).all():
        raise ParameterError("u0", u0, "must be a 1-D array of at least 2 finite numbers (y, p)")
    from ..common import checks
    p_min, p_max = checks.real("p_min", p_min), checks.real("p_max", p_max)
    if not p_min < p_max:
        raise ParameterError("p_max", p_max, f"must be > p_min = {p_min:g}")
    if isinstance(direction, bool) or direction not in (1, -1):
        raise ParameterError("direction", direction, "must be +1 or -1")
    if settings is not None and not isinstance(settings, ContinuationSettings):
        raise ParameterError("settings", type(settings).__name__, "must be a hbm_core.ContinuationSettings")
    st = settings or ContinuationSettings()
    res = ContinuationResult()
    u, J, ok, nf = solve_fixed(fun, u0, st.tol, 30)
    res.nfev += nf
    if not ok:
        res.message = f"no solution at the start p = {u0[-1]:.6g} (Newton did not converge)"
        return res
    n1 = u.size
    w = np.ones(n1)
    w[-1] = st.p_weight
    if orientation is None:
        e = np.zeros(n1)
        e[-1] = float(np.sign(direction) or 1.0)
    else:
        e = np.asarray(orientation, dtype=float)
    t = unit_tangent(J, e, w)
    res.u.append(u)
    res.tangents.append(t)
    if on_point:
        on_point(u, J, t)
    ds = st.ds
    cos_max = np.cos(st.max_angle)
    kappa = np.zeros(n1)  # curvature estimate d t / d s: second-order predictor
    while res.nsteps + res.nrejected < st.max_steps:
        dp = st.dp_max if dp_max is None else dp_max(u[-1])
        if abs(t[-1]) * ds > dp:
            ds = max(st.ds_min, dp / abs(t[-1]))
        u_new, J_new, nit, ok, nf, t_new = correct(fun, u + ds * t + 0.5 * ds * ds * kappa, t, w, st.tol,
                                                   st.max_newton, compiled)
        res.nfev += nf
        if ok:
            cos_turn = np.dot(t_new * w, t)
            if cos_turn < cos_max and ds > st.ds_min:
                ok = False  # turned too sharply: take a shorter step
        if not ok:
            res.nrejected += 1
            if ds <= st.ds_min:
                res.message = (f"step size below ds_min = {st.ds_min:g} at p = {u[-1]:.8g} "
                               f"(corrector did not converge)")
                return res
            ds = max(0.5 * ds, st.ds_min)
            kappa = 0.0 * kappa
            continue
        res.nsteps += 1
        p_new = u_new[-1]
        if p_new > p_max or p_new < p_min:
            bound = p_max if p_new > p_max else p_min
            # place the last point exactly on the bound
            s = (bound - u[-1]) / (p_new - u[-1])
            guess = u + s * (u_new - u)
            guess[-1] = bound
            ub, Jb, okb, nf = solve_fixed(fun, guess, st.tol)
            res.nfev += nf
            if okb:
                tb = unit_tangent(Jb, t_new, w)
                res.u.append(ub)
                res.tangents.append(tb)
                if on_point:
                    on_point(ub, Jb, tb)
            res.success, res.exit = True, (1 if bound == p_max else -1)
            res.message = f"reached p = {bound:g}"
            return res
        res.u.append(u_new)
        res.tangents.append(t_new)
        if on_point:
            on_point(u_new, J_new, t_new)
        reason = stop(u_new) if stop else None
        if reason:
            res.success, res.message = True, reason
            return res
        step = np.sqrt(np.dot((u_new - u) * w, u_new - u))
        kappa = (t_new - t) / step if step > 0 else 0.0 * kappa
        u, t = u_new, t_new
        factor = 2.0 if nit <= 2 else (1.5 if nit <= 3 else (1.0 if nit <= 5 else 0.6))
        # and keep the turning angle per step near half the limit
        angle = np.arccos(min(1.0, max(-1.0, cos_turn)))
        if angle > 0.5 * st.max_angle:
            factor = min(factor, 0.5 * st.max_angle / angle)
        ds = min(st.ds_max, max(st.ds_min, ds * factor))
    res.message = f"max_steps = {st.max_steps} reached at p = {u[-1]:.8g}"
    return res
