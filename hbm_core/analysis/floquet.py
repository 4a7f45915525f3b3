"""Floquet stability of HBM orbits, Eqs. (49)-(50).

The variational equation along the orbit x(phi) (erratum: the stiffness term
is g/(1+sigma) k f'(x), the derivative of the backlash function, not f):

    y' = H(t) y,   H = [[0, 1], [-dN/dx, -dN/dx']],  y(0) = I,   M = y(T)

is integrated piecewise on the pieces of the crossing-located sampling rule
(the right-hand side is smooth on each): every piece is one step of q-stage
Gauss-Legendre collocation (order 2q) using the forces at the same nodes as
the AFT. Where the forces jump across a switching level (asymmetric mesh
parameters), the saltation matrix S = [[1, 0], [(N_before - N_after)/x', 1]]
is applied at the crossing. det M = exp(-int N_v dt) (Liouville) is a check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..hbm import fourier


@dataclass(slots=True)
class FloquetResult:
    monodromy: np.ndarray
    multipliers: np.ndarray  # complex (2,)
    stable: bool
    liouville_det: float      # exp(-int N_v dt), to compare with det(monodromy)


def _collocation_matrix(q: int):
    """Gauss-Legendre collocation coefficients on [0, 1]: nodes c, matrix a, weights b."""
    gx, gw = np.polynomial.legendre.leggauss(q)
    c = 0.5 * (gx + 1.0)
    b = 0.5 * gw
    # a_ij = int_0^{c_i} l_j(tau) d tau with Lagrange polynomials l_j on the nodes c
    V = np.vander(c, q, increasing=True)                 # V[i, k] = c_i^k
    coef = np.linalg.inv(V)                               # l_j(tau) = sum_k coef[k, j] tau^k
    powers = np.arange(1, q + 1)
    Ci = c[:, None] ** powers[None, :] / powers[None, :]  # int_0^{c_i} tau^k = c_i^{k+1}/(k+1)
    a = Ci @ coef
    return c, a, b


_COLLOC: dict[int, tuple] = {}


def _colloc(q):
    if q not in _COLLOC:
        _COLLOC[q] = _collocation_matrix(q)
    return _COLLOC[q]


def ordered_product(mats: np.ndarray) -> np.ndarray:
    """mats[-1] @ ... @ mats[0] for (k, 2, 2) stacks, by pairwise (tree) reduction."""
    m = mats
    while m.shape[0] > 1:
        if m.shape[0] % 2:
            m = np.concatenate((m, np.eye(2)[None]), axis=0)
        m = m[1::2] @ m[0::2]
    return m[0]


def piece_propagators(Nx, Nv, h, q):
    """One Gauss collocation step of y' = [[0,1],[-Nx,-Nv]] y per piece.

    Nx, Nv: (P, q) values at the piece's nodes; h: (P,) time steps. Returns (P, 2, 2).
    """
    _, a, b = _colloc(q)
    P = h.size
    A = np.zeros((P, q, 2, 2))
    A[:, :, 0, 1] = 1.0
    A[:, :, 1, 0] = -Nx
    A[:, :, 1, 1] = -Nv
    # L = I - h (a (x) I2) blockdiag(A_j): block (i, j) = delta_ij I - h a_ij A_j
    L = -(h[:, None, None, None, None] * a[None, :, :, None, None]) * A[:, None, :, :, :]
    L = L.transpose(0, 1, 3, 2, 4).reshape(P, 2 * q, 2 * q)
    L[:, np.arange(2 * q), np.arange(2 * q)] += 1.0
    rhs = np.broadcast_to(np.tile(np.eye(2), (q, 1)), (P, 2 * q, 2))
    Y = np.linalg.solve(L, rhs).reshape(P, q, 2, 2)
    return np.eye(2) + h[:, None, None] * np.einsum("j,pjab,pjbc->pac", b, A, Y)


def monodromy(problem, X, omega, samples=None) -> FloquetResult:
    """Monodromy matrix and multipliers of the HBM orbit (X, omega) of ``problem`` (HBMProblem)."""
    X = np.asarray(X, dtype=float)
    smp = samples if samples is not None else problem.exact_samples(X)
    x, xp = smp.values(X, problem.n)
    wf = omega / problem.period
    v = wf * xp
    _, Nx, Nv = problem.model.forces(smp.s, x, v)
    pieces = smp.pieces
    q = pieces.shape[1]
    h = np.diff(smp.edges) / wf
    Phi = piece_propagators(Nx[pieces], Nv[pieces], h, q)
    mats = Phi
    if problem.has_jumps and smp.cross_phi.size:
        jump, xpc = problem.crossing_jumps(X, omega, smp)
        k = np.nonzero(jump != 0.0)[0]
        if k.size:
            S = np.tile(np.eye(2), (k.size, 1, 1))
            S[:, 1, 0] = jump[k] / (wf * xpc[k])
            # crossing at edges[e] lies between piece e-1 and piece e
            e = np.searchsorted(smp.edges, smp.cross_phi[k])
            mats = np.insert(Phi, e, S, axis=0)
    M = ordered_product(mats)
    mu = multipliers(M)
    liou = float(np.exp(-np.sum(smp.w * Nv) / wf))
    return FloquetResult(M, mu, bool(np.max(np.abs(mu)) < 1.0), liou)


def multipliers(M) -> np.ndarray:
    """Eigenvalues of a 2x2 matrix, ordered by decreasing modulus."""
    tr = M[0, 0] + M[1, 1]
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    disc = complex(0.25 * tr * tr - det)
    r = np.sqrt(disc)
    mu = np.array([0.5 * tr + r, 0.5 * tr - r])
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def classify(mu) -> str:
    """Which way a multiplier leaves the unit circle: 'fold' (+1), 'period_doubling' (-1),
    'neimark_sacker' (complex pair), or 'stable'."""
    mu = np.asarray(mu)
    m = mu[np.argmax(np.abs(mu))]
    if abs(m) < 1.0:
        return "stable"
    if abs(m.imag) > 1e-12 * max(1.0, abs(m)):
        return "neimark_sacker"
    return "fold" if m.real > 0 else "period_doubling"
