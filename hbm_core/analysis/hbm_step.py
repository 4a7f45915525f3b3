"""Newton solvers compiled for the HBM residual (aft.py). The corrector of
:func:`~hbm_core.analysis.continuation.correct`:
Newton on the bordered system [S(u); (w t).(u - u_pred)] = 0 with its bordered solve and its unit tangent,
one compiled call per corrector instead of ~2-7 Python round trips (a residual, a stacked matrix, a LAPACK
call and a handful of reductions each: ~60 % of a traced point's time was Python around the kernels,
issue 31).

The iteration is continuation.correct's, with the same library calls: the bordered solve is LAPACK's dgesv
and the dot products BLAS's ddot (numba calls them from the LAPACK and BLAS scipy's wrappers use), so the
numbers are the same bit for bit (tests/unit/analysis/test_compiled_corrector.py). continuation.py keeps
the generic (F, J) contract for any problem; the frequency-response driver passes :func:`corrector` where
the problem is an HBMProblem.

The search's deflated Newton (frf.detached.deflated_newton) is not compiled: done the same way it was
bit-identical but saved ~2 % of a default call for 12.5 s more of the one-time compilation (issue 31).
"""

from __future__ import annotations

import numpy as np

from ..common.jit import HAVE_NUMBA, jit
from ..hbm.aft import residual_u_compiled


@jit
def _amax(z):
    """np.abs(z).max(), NaN propagating."""
    m = 0.0
    for v in z:
        a = abs(v)
        if a != a:
            return a
        if a > m:
            m = a
    return m


def correct_kernel(data, u_pred, t, w, tol, max_newton):
    """continuation.correct for the HBM residual with the data ``data`` (HBMProblem.kernel_args). Returns
    (u, J, nit, status, nfev, tangent): status 1 converged, 0 not (S not finite, the bordered matrix
    singular, or no convergence in max_newton); the tangent is meaningful only with status 1."""
    u = u_pred.copy()
    n1 = u.shape[0]
    n = n1 - 1
    tw = t * w
    A = np.empty((n1, n1))
    rhs = np.zeros((n1, 2))
    nfev = 0
    d_prev = -1.0
    J = np.empty((n, n1))
    # jac as a bool variable, not the constant True: numba types a constant argument Literal[bool](True) and
    # compiled the whole AFT residual a second time for it (~9 s of CPU of a fresh install's first run)
    jac = n1 > 0
    for it in range(1, max_newton + 1):
        F, J = residual_u_compiled(u, data, jac)
        nfev += 1
        if not np.isfinite(F).all():
            return u, J, it, 0, nfev, tw
        for i in range(n):
            rhs[i, 0] = -F[i]
            for j in range(n1):
                A[i, j] = J[i, j]
        for j in range(n1):
            A[n, j] = tw[j]
        rhs[n, 0] = -np.dot(tw, u - u_pred)
        rhs[n, 1] = 1.0
        if not np.isfinite(A).all():
            # numba's solve refuses a non-finite matrix (scipy's dgesv returns NaN and the next S fails):
            # a failed corrector either way
            return u, J, it, 0, nfev, tw
        try:
            sol = np.linalg.solve(A, rhs)
        except Exception:   # singular (dgesv info > 0): continuation._solve's LinAlgError
            return u, J, it, 0, nfev, tw
        du = sol[:, 0].copy()
        u = u + du
        fmax, dmax = _amax(F), _amax(du)
        scale = 1.0 + _amax(u)
        if fmax < tol and dmax < 1e3 * tol * scale:
            z = sol[:, 1].copy()
            return u, J, it, 1, nfev, z / np.sqrt(np.dot(z * w, z))
        if d_prev >= 0.0 and fmax < 1e-5 and dmax < 0.1 * d_prev and (dmax / d_prev) * fmax < 0.1 * tol:
            z = sol[:, 1].copy()
            return u, J, it, 1, nfev, z / np.sqrt(np.dot(z * w, z))
        d_prev = dmax
    return u, J, max_newton, 0, nfev, tw


_correct = jit(correct_kernel)


def corrector(problem):
    """The compiled corrector of an HBMProblem for continuation.correct's ``compiled`` (None without numba:
    the Python corrector is as fast as the plain-Python kernels allow). Its residual evaluations are not
    counted in the problem's ``nfev`` (they do not pass through residual_u); the corrector returns them,
    and the continuation's ``nfev`` counts them as before.

    It corrects points of the problem's own R only: a u of another size is refused (ValueError). A branch
    whose points have different R (frf.adaptive) uses one corrector per R, the corrector of each point's
    own problem; numba compiles the kernel once for every R (R and the sampling are arguments)."""
    if not HAVE_NUMBA:
        return None
    data = problem.kernel_args()
    n1 = problem.n + 1

    def compiled(u_pred, t, w, tol, max_newton):
        if u_pred.shape[0] != n1:
            # a point of another R (frf.adaptive raises R point by point) has its own problem and corrector
            raise ValueError(f"the compiled corrector of R = {problem.R} harmonics was given a u of "
                             f"{(u_pred.shape[0] - 2) // 2} harmonics")
        u, J, nit, status, nfev, tan = _correct(data, u_pred, t, w, float(tol), int(max_newton))
        return u, J, nit, status == 1, nfev, (tan if status == 1 else None)

    return compiled

