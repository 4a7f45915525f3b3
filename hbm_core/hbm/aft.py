"""The AFT evaluation of the harmonic-balance residual and its analytic Jacobian, in one compiled call.

This is the inner loop of the continuation: ``HBMProblem.residual`` hands the coefficient vector
and the fixed data of its sampling rule (``fourier.SamplingRule``) to :func:`evaluate`, which

1. locates the crossings of the switching levels by x(phi) (``fourier.crossing_kernel``),
2. splits the cells that hold a crossing there and puts Gauss nodes on the pieces
   (the fixed nodes of those cells get zero weight),
3. evaluates the forces of Eq. (31a) at every node (``model.forces``: the one definition),
4. projects N, N_x, N_v onto the basis up to harmonic 2R (Eqs. 42-45, by quadrature),
5. assembles S (Eq. 46, errata as in hbm.py), dS/dX (Toeplitz-Hankel products plus the Leibniz
   terms of the moving crossing phases where N jumps) and dS/domega.

Written for numba's nopython mode (see _jit.py). The products with the basis are element loops when
compiled (``np.dot`` in the plain-Python fallback): numba's ``np.dot`` calls the BLAS, whose threads
(OpenBLAS starts them above ~2^16 multiply-adds) contended with each other and with other processes on
a loaded machine: from R = 48 (768 nodes) the evaluation cost 5-7 ms instead of ~1 ms (the
loops run on the calling thread only, benchmarks/bench_kernel.py). Small copies and the rank-one Leibniz updates are element loops rather than slice
assignments and ``np.outer``: numba compiles a formatted shape-mismatch error for every array slice
assignment and its own ``outer``, ~4 s of the first run's compilation (docs/performance.md), for
bit-identical results. Compiled, the forces and the Jacobian assembly run element by element (no array
temporaries); without numba the same function runs as Python and takes the whole-array branch of
those two steps, so the fallback stays usable. Compiling the whole evaluation removed ~40 numpy
calls of per-call overhead per residual (docs/performance.md).
"""

from __future__ import annotations

import numpy as np

from ..common.jit import HAVE_NUMBA, jit
from .fourier import _basis_into, _crossings, _split
from ..model.equation import forces_jit as _forces
from ..model.equation import region_flags_jit as _flags
from ..model.equation import series_into_jit

def matvec_kernel(E, X):
    """E @ X (E of shape (m, n)): a loop on the calling thread when compiled (no BLAS threads, see the
    module doc), np.dot in plain Python."""
    if not HAVE_NUMBA:
        return np.dot(E, X)
    m, n = E.shape
    out = np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += E[i, j] * X[j]
        out[i] = acc
    return out


def tmatmul_kernel(E, V):
    """E.T @ V (E (m, k), V (m, c), c small): a loop on the calling thread when compiled (accumulated as
    (c, k), the inner loop over a row of E vectorises), np.dot in plain Python."""
    if not HAVE_NUMBA:
        return np.dot(E.T, V)
    m, k = E.shape
    c = V.shape[1]
    Wt = np.zeros((c, k))
    for j in range(m):
        for l in range(c):
            v = V[j, l]
            for i in range(k):
                Wt[l, i] += E[j, i] * v
    return Wt.T.copy()


# the row sums of matvec may be reordered (vectorised): round-off only, as BLAS does
_matvec = jit(matvec_kernel, fastmath={"reassoc"})
_tmatmul = jit(tmatmul_kernel)

# derivative orders as numpy scalars: an int literal from compiled code compiles a specialization per value
_D0, _D1 = np.int64(0), np.int64(1)


def jumps_kernel(cphi, clev, cdir, X, R, wf, period, mean, A, B, P, Tp, xsw, xswg):
    """Jump N(before) - N(after), in phase order, of the forces at each crossing, and x' there.

    Above a level c the flags are model.region_flags(c); below it, those of the largest float < c:
    x >= 1 there iff c > 1, etc.
    """
    nc = cphi.shape[0]
    n = 2 * R + 1
    E = np.empty((nc, n))
    _basis_into(E, cphi, R, _D1)
    xp = _matvec(E, X)
    s = np.empty((mean.shape[0], nc))
    series_into_jit(s, mean, A, B, period * cphi)
    jump = np.empty(nc)
    for k in range(nc):
        c = clev[k]
        v = wf * xp[k]
        sk = s[:, k]
        nb = _forces(sk, c, v, 1.0 * (c > 1.0), 1.0 * (c <= -1.0), 1.0 * (c > xsw), 1.0 * (c > xswg), P, Tp)[0]
        hi, lo, up, gp = _flags(c, xsw, xswg)
        na = _forces(sk, c, v, hi, lo, up, gp, P, Tp)[0]
        # increasing x goes from below the level to above it
        jump[k] = nb - na if cdir[k] > 0 else na - nb
    return jump, xp


_jumps = jit(jumps_kernel)


def block_kernel(E, E1, s, w, X, wf, xsw, xswg, P, Tp, V):
    """Forces at one block of nodes, weighted into V (nodes, 4) = w [N_x, N_v, N_v x', N]."""
    x = _matvec(E, X)
    xp = _matvec(E1, X)
    if HAVE_NUMBA:   # compiled: node by node on scalars, no array temporaries
        for j in range(x.shape[0]):
            hi, lo, up, gp = _flags(x[j], xsw, xswg)
            N, Nx, Nv = _forces(s[:, j], x[j], wf * xp[j], hi, lo, up, gp, P, Tp)
            V[j, 0] = w[j] * Nx
            V[j, 1] = w[j] * Nv
            V[j, 2] = w[j] * Nv * xp[j]
            V[j, 3] = w[j] * N
    else:            # plain Python (HBM_CORE_NO_JIT): the same call on whole arrays
        hi, lo, up, gp = _flags(x, xsw, xswg)
        N, Nx, Nv = _forces(s, x, wf * xp, hi, lo, up, gp, P, Tp)
        V[:, 0] = w * Nx
        V[:, 1] = w * Nv
        V[:, 2] = w * Nv * xp
        V[:, 3] = w * N
    return V


_block = jit(block_kernel)


def evaluate_kernel(X, omega, period, R, exact, jac, has_jumps,
                    a_ph, h, E_edge, E1_edge, levels, gx, gw,
                    Ef, E2f, E1f, s_f, w_f, buf_phi, buf_lev, buf_dir, buf_ext,
                    mean, A, B, P, Tp, xsw, xswg,
                    scale, d2, ecc, i1, i2, c1, c2):
    """S (n,) and J = [dS/dX | dS/domega] (n, n + 1) for the coefficients X at omega (see the module doc).

    ``exact``: crossing-located pieces (else the fixed nodes only: the uniform DFT rule).
    ``jac``: False leaves J empty.
    """
    n = 2 * R + 1
    nc2 = 4 * R + 1
    wf = omega / period
    M = a_ph.shape[0]
    nc = 0
    cphi = np.empty(0)
    clev = np.empty(0)
    cdir = np.empty(0)
    w_fix = w_f
    nd = 0
    if exact:
        xe = _matvec(E_edge, X)
        dxe = _matvec(E1_edge, X)
        nc, ne = _crossings(X, R, a_ph, h, xe, dxe, levels, buf_phi, buf_lev, buf_dir, buf_ext)
        if nc:
            cphi = buf_phi[:nc].copy()
            clev = buf_lev[:nc].copy()
            cdir = buf_dir[:nc].copy()
            for k in range(1, nc):   # insertion sort by phase (a handful of crossings)
                j = k
                while j > 0 and cphi[j - 1] > cphi[j]:
                    cphi[j - 1], cphi[j] = cphi[j], cphi[j - 1]
                    clev[j - 1], clev[j] = clev[j], clev[j - 1]
                    cdir[j - 1], cdir[j] = cdir[j], cdir[j - 1]
                    j -= 1
            split, phi_d, w_d = _split(cphi, M, h, a_ph, gx, gw)
            q = gx.shape[0]
            w_fix = w_f.copy()
            for i in range(M):
                if split[i]:
                    w_fix[i * q:(i + 1) * q] = 0.0
            nd = phi_d.shape[0]
    V = _block(Ef, E1f, s_f, w_fix, X, wf, xsw, xswg, P, Tp, np.empty((E2f.shape[0], 4)))
    W = _tmatmul(E2f, V)
    if nd:
        E2d = np.empty((nd, nc2))
        _basis_into(E2d, phi_d, 2 * R, _D0)
        E1d = np.empty((nd, n))
        if HAVE_NUMBA:   # element loops, not slice assignments (see the module doc)
            for j in range(nd):
                E1d[j, 0] = 0.0
                for r in range(1, R + 1):
                    E1d[j, 2 * r - 1] = -r * E2d[j, 2 * r]
                    E1d[j, 2 * r] = r * E2d[j, 2 * r - 1]
        else:
            E1d[:, 0] = 0.0
            for r in range(1, R + 1):
                E1d[:, 2 * r - 1] = -r * E2d[:, 2 * r]
                E1d[:, 2 * r] = r * E2d[:, 2 * r - 1]
        s_d = np.empty((mean.shape[0], nd))
        series_into_jit(s_d, mean, A, B, period * phi_d)
        Vd = _block(np.ascontiguousarray(E2d[:, :n]), E1d, s_d, w_d, X, wf, xsw, xswg, P, Tp, np.empty((nd, 4)))
        W = W + _tmatmul(E2d, Vd)
    S = wf * wf * d2 * X + omega * omega * ecc + scale * W[:n, 3]
    if not jac:
        return S, np.empty((0, 0))
    # Toeplitz-Hankel products (fourier.ProductAssembler): gamma = [alpha_0..alpha_2R, beta_0..beta_2R]
    # of N_x and of N_v; the N_v product acts on x' = d/dphi x: cos r -> -r sin r, sin r -> r cos r
    m2 = 2 * R + 1
    g0 = np.zeros(2 * m2)
    g1 = np.zeros(2 * m2)
    g0[0] = W[0, 0]                  # rows of W: mean, cos 1, sin 1, ..., cos 2R, sin 2R
    g1[0] = W[0, 1]
    if HAVE_NUMBA:
        for k in range(1, m2):
            g0[k] = W[2 * k - 1, 0]
            g0[m2 + k] = W[2 * k, 0]
            g1[k] = W[2 * k - 1, 1]
            g1[m2 + k] = W[2 * k, 1]
    else:
        g0[1:m2] = W[1:2 * m2 - 1:2, 0]
        g0[m2 + 1:] = W[2:2 * m2 - 1:2, 0]
        g1[1:m2] = W[1:2 * m2 - 1:2, 1]
        g1[m2 + 1:] = W[2:2 * m2 - 1:2, 1]
    g0 /= np.pi
    g1 /= np.pi
    J = np.empty((n, n + 1))   # [dS/dX | dS/domega]
    if HAVE_NUMBA:   # compiled: element by element, no temporaries
        for i in range(n):
            b = i * n
            J[i, 0] = c1[b] * g0[i1[b]] + c2[b] * g0[i2[b]]
            for r in range(1, R + 1):
                c, sn = b + 2 * r - 1, b + 2 * r
                J[i, 2 * r - 1] = (c1[c] * g0[i1[c]] + c2[c] * g0[i2[c]]
                                   - wf * r * (c1[sn] * g1[i1[sn]] + c2[sn] * g1[i2[sn]]))
                J[i, 2 * r] = (c1[sn] * g0[i1[sn]] + c2[sn] * g0[i2[sn]]
                               + wf * r * (c1[c] * g1[i1[c]] + c2[c] * g1[i2[c]]))
    else:            # plain Python: the same on whole arrays
        A1 = (c1 * g1[i1] + c2 * g1[i2]).reshape(n, n)
        J[:, :n] = (c1 * g0[i1] + c2 * g0[i2]).reshape(n, n)
        r = np.arange(1, R + 1) * wf
        J[:, 1:n:2] -= r * A1[:, 2:n:2]
        J[:, 2:n:2] += r * A1[:, 1:n:2]
    for i in range(n):
        J[i, i] += wf * wf * d2[i]
    if HAVE_NUMBA:
        for i in range(n):
            J[i, n] = (2.0 * wf * d2[i] * X[i] + scale[i] * W[i, 2]) / period + 2.0 * omega * ecc[i]
    else:
        J[:, n] = (2.0 * wf * d2 * X + scale * W[:n, 2]) / period + 2.0 * omega * ecc
    if has_jumps and nc:
        # Leibniz terms: d/dX int N basis = sum jump * basis(phi*) dphi*/dX, dphi*/dX = -E(phi*)/x'(phi*)
        jump, xpc = _jumps(cphi, clev, cdir, X, R, wf, period, mean, A, B, P, Tp, xsw, xswg)
        Ek = np.empty((nc, n))
        _basis_into(Ek, cphi, R, _D0)
        for k in range(nc):
            if jump[k] == 0.0:
                continue
            if HAVE_NUMBA:   # J[:, :n] += outer(...), element by element
                for i in range(n):
                    a = scale[i] * Ek[k, i] * (-jump[k] / xpc[k])
                    for j in range(n):
                        J[i, j] += a * Ek[k, j]
            else:
                J[:, :n] += np.outer(scale * Ek[k] * (-jump[k] / xpc[k]), Ek[k])
    return S, J


_evaluate = jit(evaluate_kernel)


def evaluate(problem, X, omega, jac=True):
    """S and [dS/dX | dS/domega] of ``problem`` (an HBMProblem) at (X, omega)."""
    rule = problem.rule
    m = problem.model
    d = rule.kernel_data
    return _evaluate(np.ascontiguousarray(X, dtype=np.float64), float(omega), float(problem.period), problem.R,
                     rule.kind == "exact", jac, problem.has_jumps, *d,
                     m.mean, m.A, m.B, m.P, float(m.Tp), float(m.params.x_switch), float(m.params.x_switch_g),
                     *problem.kernel_data)


def residual_u_kernel(u, d, jac):
    """(S, J) at u = [X, omega] for the fixed data ``d`` of a problem (:func:`kernel_args`): the compiled
    counterpart of HBMProblem.residual_u, for compiled callers (analysis.hbm_step); ``jac`` False: J empty."""
    n = u.shape[0] - 1
    return _evaluate(u[:n].copy(), u[n], d[0], d[1], d[2], jac, d[3], d[4], d[5], d[6], d[7], d[8], d[9], d[10],
                     d[11], d[12], d[13], d[14], d[15], d[16], d[17], d[18], d[19], d[20], d[21], d[22], d[23],
                     d[24], d[25], d[26], d[27], d[28], d[29], d[30], d[31], d[32], d[33])


residual_u_compiled = jit(residual_u_kernel)   # called from analysis.hbm_step


def kernel_args(problem) -> tuple:
    """The fixed arguments of :func:`evaluate` for ``problem``, as one tuple (the residual's data for
    :func:`residual_u_kernel`), in the order evaluate passes them."""
    rule, m = problem.rule, problem.model
    return (float(problem.period), problem.R, rule.kind == "exact", problem.has_jumps, *rule.kernel_data,
            m.mean, m.A, m.B, m.P, float(m.Tp), float(m.params.x_switch), float(m.params.x_switch_g),
            *problem.kernel_data)
