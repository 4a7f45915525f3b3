"""Harmonic basis and the sampling rules of the AFT, shared by hbm and floquet.

Coefficient layout (Eq. 32): ``X = [x1, x2, x3, ...] = [mean, cos 1, sin 1, cos 2, sin 2, ...]``.

Two sampling rules turn time samples of the forces into Fourier coefficients:

* ``uniform`` - the paper's DFT (Eqs. 42-45): n equally spaced samples.
  Exact for band-limited forces, but the backlash makes the forces kinked
  (and, with asymmetric mesh parameters, discontinuous), so the coefficients
  carry an O(1/n^2) (or O(1/n)) sampling error and, with jumps, the residual is
  piecewise constant in X: Newton can stall at grazing.
* ``exact`` (default) - the period is cut into cells; cells that contain a
  crossing of a switching level are split at the located crossing phase
  (extrema of x are located too, so no pair of crossings is missed), and each
  piece is integrated with Gauss-Legendre nodes. The forces are smooth on
  every piece, so the coefficients are exact to round-off, the residual is
  continuous in X, and the jumps enter the analytic Jacobian as boundary
  terms (Leibniz rule). The same pieces give the Floquet integration.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..common.jit import jit


# derivative orders as numpy scalars: an int literal passed from compiled code compiles a specialization
# per value (numba); these compile one
_D0, _D1 = np.int64(0), np.int64(1)


def harmonic_numbers(R: int) -> np.ndarray:
    """Harmonic number of each coefficient: [0, 1, 1, 2, 2, ..., R, R]."""
    return np.concatenate(([0], np.repeat(np.arange(1, R + 1), 2)))


def basis_into(out, phi, R, deriv):
    """out[j] = the basis (deriv 0), or its phase derivative (1, 2), at phi[j]; angle-addition recurrence."""
    for j in range(phi.shape[0]):
        c1 = np.cos(phi[j])
        s1 = np.sin(phi[j])
        ck, sk = 1.0, 0.0
        out[j, 0] = 1.0 if deriv == 0 else 0.0
        for r in range(1, R + 1):
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
            if deriv == 0:
                out[j, 2 * r - 1] = ck
                out[j, 2 * r] = sk
            elif deriv == 1:
                out[j, 2 * r - 1] = -r * sk
                out[j, 2 * r] = r * ck
            else:
                out[j, 2 * r - 1] = -r * r * ck
                out[j, 2 * r] = -r * r * sk
    return out


_basis_into = jit(basis_into)


def basis(phi, R: int, deriv: int = 0) -> np.ndarray:
    """Basis functions (or their ``deriv``-th phase derivative, 0-2) at ``phi``: (len(phi), 2R+1)."""
    phi = np.ascontiguousarray(np.atleast_1d(np.asarray(phi, dtype=float)))
    return _basis_into(np.empty((phi.size, 2 * R + 1)), phi, int(R), int(deriv))


def basis_pair(phi, R: int):
    """(basis up to harmonic 2R, phase derivative of the basis up to R) at phi, from one trig evaluation."""
    E2 = basis(phi, 2 * R)
    r = np.arange(1, R + 1, dtype=float)
    E1 = np.empty((E2.shape[0], 2 * R + 1))
    E1[:, 0] = 0.0
    E1[:, 1::2] = -r * E2[:, 2:2 * R + 1:2]
    E1[:, 2::2] = r * E2[:, 1:2 * R + 1:2]
    return E2, E1


def projection_scale(R: int) -> np.ndarray:
    """Factors turning integrals over one period into coefficients: 1/(2 pi), then 1/pi."""
    sc = np.full(2 * R + 1, 1.0 / np.pi)
    sc[0] = 0.5 / np.pi
    return sc


class ProductAssembler:
    """Jacobians of Galerkin projections of products, from 2R harmonics of one weight.

    For a weight ``a(phi)`` with coefficients of harmonics 0..2R, the matrix
    ``M[r, m] = coefficient r of (a * basis_m)`` is Toeplitz-plus-Hankel in the
    harmonic numbers. Assembling it costs O(R^2) instead of the O(n R^2) of
    projecting every column: ``M = c1 * gamma[i1] + c2 * gamma[i2]`` with
    ``gamma = [alpha_0..alpha_2R, beta_0..beta_2R]`` (applied in aft.evaluate_kernel).
    """

    def __init__(self, R: int):
        n = 2 * R + 1
        self.R = R
        # gamma = [alpha_0..alpha_2R, beta_0..beta_2R]: alpha_k = (1/pi) int a cos k, beta_k = (1/pi) int a sin k
        i1 = np.zeros((n, n), dtype=int)
        i2 = np.zeros((n, n), dtype=int)
        c1 = np.zeros((n, n))
        c2 = np.zeros((n, n))
        kind = lambda j: (0, 0) if j == 0 else ((j + 1) // 2, 0 if j % 2 else 1)  # (harmonic, 0=cos 1=sin)
        A = lambda k: k                    # index of alpha_k
        Bi = lambda k: 2 * R + 1 + k       # index of beta_k
        for row in range(n):
            r, tr = kind(row)
            for col in range(n):
                m, tm = kind(col)
                # product of cos/sin(r) and cos/sin(m) as 0.5 * [f(r-m) +- f(r+m)]
                if tr == 0 and tm == 0:      # cos r cos m = (cos(r-m) + cos(r+m))/2
                    terms = [(A(abs(r - m)), 0.5), (A(r + m), 0.5)]
                elif tr == 1 and tm == 1:    # sin r sin m = (cos(r-m) - cos(r+m))/2
                    terms = [(A(abs(r - m)), 0.5), (A(r + m), -0.5)]
                elif tr == 0 and tm == 1:    # cos r sin m = (sin(m+r) + sin(m-r))/2
                    terms = [(Bi(r + m), 0.5), (Bi(abs(m - r)), 0.5 * np.sign(m - r))]
                else:                        # sin r cos m = (sin(r+m) + sin(r-m))/2
                    terms = [(Bi(r + m), 0.5), (Bi(abs(r - m)), 0.5 * np.sign(r - m))]
                (i1[row, col], c1[row, col]), (i2[row, col], c2[row, col]) = terms
        # row 0 (mean) carries 1/(2 pi) instead of 1/pi
        c1[0] *= 0.5
        c2[0] *= 0.5
        self.i1, self.i2, self.c1, self.c2 = i1, i2, c1, c2


@functools.lru_cache(maxsize=16)
def product_assembler(R: int) -> ProductAssembler:
    """The ProductAssembler of R harmonics, built once per R (its Python double loop costs ~4 ms)."""
    a = ProductAssembler(R)
    for arr in (a.i1, a.i2, a.c1, a.c2):
        arr.flags.writeable = False
    return a


@dataclass(slots=True)
class Samples:
    """Sampling points of one period for one coefficient vector.

    Nodes are a fixed block (the precomputed cells; cells split by a crossing
    get zero weight there) followed by a small dynamic block (the Gauss nodes
    of the split pieces). ``phi, w, s``: all nodes, weights (sum 2 pi), model
    series rows; ``E2_*``: basis up to harmonic 2R (its first 2R+1 columns are
    the solution basis), ``E1_*``: phase derivative of the solution basis.
    ``pieces``: (P, q) node indices of every piece in phase order, ``edges``:
    (P+1,) piece boundaries. ``cross_*``: located crossings of the switching
    levels (phase, level, direction of x). ``extrema_phi``: located extrema of x.
    """

    phi: np.ndarray
    w: np.ndarray
    s: np.ndarray
    E2_f: np.ndarray
    E1_f: np.ndarray
    E2_d: np.ndarray
    E1_d: np.ndarray
    pieces: np.ndarray
    edges: np.ndarray
    cross_phi: np.ndarray
    cross_level: np.ndarray
    cross_dir: np.ndarray
    extrema_phi: np.ndarray
    uniform: bool = False

    def values(self, X, n):
        """x and dx/dphi at all nodes."""
        nf = self.E2_f.shape[0]
        x = np.empty(self.phi.size)
        xp = np.empty(self.phi.size)
        x[:nf] = self.E2_f[:, :n] @ X
        xp[:nf] = self.E1_f @ X
        if self.E2_d.shape[0]:
            x[nf:] = self.E2_d[:, :n] @ X
            xp[nf:] = self.E1_d @ X
        return x, xp


class SamplingRule:
    """Builds :class:`Samples` for coefficient vectors of ``R`` harmonics of a model."""

    def __init__(self, model, R: int, n_samples: int, kind: str = "exact", q: int = 8, period: int = 1):
        """``period``: the solution's period in mesh periods; nodes are in psi = phi / period and the
        model's series are evaluated at phi = period * psi."""
        self.model, self.R, self.kind = model, R, kind
        self.period = period
        self.q = 1 if kind == "uniform" else q
        self.n_samples = n_samples
        if kind == "uniform":
            self.M = n_samples
            phi = 2 * np.pi * np.arange(n_samples) / n_samples
            w = np.full(n_samples, 2 * np.pi / n_samples)
        else:
            self.M = n_samples // q
            gx, gw = np.polynomial.legendre.leggauss(q)
            self.gx, self.gw = gx, gw
            self.cell_edges = 2 * np.pi * np.arange(self.M + 1) / self.M
            h = 2 * np.pi / self.M
            phi = (self.cell_edges[:-1, None] + 0.5 * h * (1.0 + gx[None, :])).ravel()
            w = np.tile(0.5 * h * gw, self.M)
            self.E_edge = basis(self.cell_edges[:-1], R)
            self.E1_edge = basis(self.cell_edges[:-1], R, 1)
            self._a_ph = np.ascontiguousarray(self.cell_edges[:-1])
            cap = 4 * self.M * len(model.levels) + 8
            self._buf_phi, self._buf_lev, self._buf_dir = np.zeros(cap), np.zeros(cap), np.zeros(cap)
            self._buf_ext = np.zeros(self.M + 1)
        self.phi_f, self.w_f = phi, w
        self.E2_f = basis(phi, 2 * R)
        self.E1_f = basis(phi, R, 1)
        self.s_f = model.series(period * phi)
        self._empty2 = np.zeros((0, 4 * R + 1))
        self._empty1 = np.zeros((0, 2 * R + 1))
        self._pieces_f = np.arange(phi.size).reshape(self.M, self.q)
        self._edges_f = 2 * np.pi * np.arange(self.M + 1) / self.M
        self._levels = model.levels
        # the fixed data of aft.evaluate (contiguous float64, as numba types them)
        if kind == "uniform":
            z1, z2 = np.zeros(0), np.zeros((0, 2 * R + 1))
            edge = (z1, 1.0, z2, z2, self._levels, z1, z1)
            bufs = (z1, z1, z1, z1)
        else:
            edge = (self._a_ph, h, self.E_edge, self.E1_edge, self._levels, gx, gw)
            bufs = (self._buf_phi, self._buf_lev, self._buf_dir, self._buf_ext)
        self.kernel_data = edge + (np.ascontiguousarray(self.E2_f[:, :2 * R + 1]), self.E2_f, self.E1_f,
                                   self.s_f, self.w_f) + bufs

    def samples(self, X: np.ndarray) -> Samples:
        if self.kind == "uniform":
            e = np.zeros(0)
            return Samples(self.phi_f, self.w_f, self.s_f, self.E2_f, self.E1_f, self._empty2,
                           self._empty1, self._pieces_f, self._edges_f, e, e, e, e, True)
        return self._exact(np.asarray(X, dtype=float))

    def _exact(self, X):
        R, M, q = self.R, self.M, self.q
        h = 2 * np.pi / M
        xe = self.E_edge @ X
        dxe = self.E1_edge @ X
        nc, ne = _crossings(X, R, self._a_ph, h, xe, dxe, self._levels, self._buf_phi, self._buf_lev,
                            self._buf_dir, self._buf_ext)
        ext_phi = self._buf_ext[:ne].copy()
        e = np.zeros(0)
        if nc == 0:
            return Samples(self.phi_f, self.w_f, self.s_f, self.E2_f, self.E1_f, self._empty2,
                           self._empty1, self._pieces_f, self._edges_f, e, e, e, ext_phi)
        o = np.argsort(self._buf_phi[:nc])
        cphi, levels, dirs = self._buf_phi[:nc][o], self._buf_lev[:nc][o], self._buf_dir[:nc][o]
        # 3) pieces: the fixed cells, with the cells that hold a crossing split at it
        split, phi_d, w_d = _split(cphi, M, h, self._a_ph, self.gx, self.gw)
        edges = np.sort(np.concatenate((self._edges_f, cphi)))
        edges = edges[np.concatenate(([True], np.diff(edges) > 0.0))]
        a, b = edges[:-1], edges[1:]
        cell = np.minimum(((0.5 * (a + b)) // h).astype(int), M - 1)
        dyn = split[cell]
        nf = self.phi_f.size
        w_f = self.w_f.copy()
        w_f.reshape(M, q)[split] = 0.0
        pieces = np.empty((a.size, q), dtype=int)
        pieces[~dyn] = self._pieces_f[cell[~dyn]]
        pieces[dyn] = nf + np.arange(phi_d.size).reshape(-1, q)
        return Samples(np.concatenate((self.phi_f, phi_d)), np.concatenate((w_f, w_d)),
                       np.concatenate((self.s_f, self.model.series(self.period * phi_d)), axis=1),
                       self.E2_f, self.E1_f, *basis_pair(phi_d, R),
                       pieces, edges, cphi, levels, dirs, ext_phi)

    def extrema(self, X):
        """Phases of all local extrema of x (roots of x', located to round-off)."""
        X = np.ascontiguousarray(X, dtype=float)
        if self.kind == "uniform":
            a_ph = np.linspace(0, 2 * np.pi, 4 * (2 * self.R + 1), endpoint=False)
            dxe = trig_poly(a_ph, X, self.R)[1]
        else:
            a_ph, dxe = self._a_ph, self.E1_edge @ X
        out = np.zeros(a_ph.size + 1)
        n = _extrema(X, self.R, a_ph, a_ph[1] - a_ph[0], dxe, out)
        return out[:n]

    def extrema_range(self, X):
        """(min x, max x) over the period (a crossing-located rule): x at the cell edges and at the roots of
        x' (:meth:`extrema`), in one compiled call."""
        X = np.ascontiguousarray(X, dtype=float)
        if X.shape[0] != 2 * self.R + 1:   # an X of another R (frf.adaptive) has the rule of its own R
            raise ValueError(f"extrema_range of the rule of R = {self.R} harmonics was given {X.shape[0]} coefficients")
        a_ph = self._a_ph
        lo, hi = _extrema_range(X, self.R, a_ph, a_ph[1] - a_ph[0], self.E1_edge @ X, np.zeros(a_ph.size + 1),
                                self.cell_edges)
        return float(lo), float(hi)


def _trig_eval(X, R, phi, deriv):
    """(d^deriv x / dphi^deriv, d^(deriv+1) x / dphi^(deriv+1)) at one phase (angle-addition recurrence)."""
    c1 = np.cos(phi)
    s1 = np.sin(phi)
    ck, sk = 1.0, 0.0
    f = X[0] if deriv == 0 else 0.0
    df = 0.0
    for r in range(1, R + 1):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        a, b = X[2 * r - 1], X[2 * r]
        v0 = a * ck + b * sk              # x_r
        v1 = r * (b * ck - a * sk)        # x_r'
        v2 = -r * r * v0                  # x_r''
        if deriv == 0:
            f += v0
            df += v1
        else:
            f += v1
            df += v2
    return f, df


def _refine(X, R, deriv, level, lo, hi, p, flo):
    """Safeguarded Newton: phase in [lo, hi] where d^deriv x/dphi^deriv = level (sign change; f(lo) = flo)."""
    for _ in range(60):
        f, df = _trig_eval(X, R, p, deriv)
        f -= level
        if f == 0.0:
            return p
        if (f > 0.0) == (flo > 0.0):
            lo, flo = p, f
        else:
            hi = p
        a, b = min(lo, hi), max(lo, hi)
        pn = p - f / df if df != 0.0 else 0.5 * (a + b)
        if not (pn >= a and pn <= b):
            pn = 0.5 * (a + b)
        if abs(pn - p) <= 1e-15 * (1.0 + abs(p)) or b - a <= 1e-15:
            return pn
        p = pn
    return p


def _hermite1(p0, p1, m0, m1, t):
    t2 = t * t
    t3 = t2 * t
    return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * m1


def _guess(p0, p1, m0, m1):
    """t in [0, 1] where the cell's Hermite cubic crosses 0 (p0, p1 of opposite sign)."""
    t = p0 / (p0 - p1) if p1 != p0 else 0.5
    for _ in range(3):
        t2 = t * t
        f = _hermite1(p0, p1, m0, m1, t)
        df = (6 * t2 - 6 * t) * p0 + (3 * t2 - 4 * t + 1) * m0 + (-6 * t2 + 6 * t) * p1 + (3 * t2 - 2 * t) * m1
        if df != 0.0:
            t = min(1.0, max(0.0, t - f / df))
    return t


def crossing_kernel(X, R, a_ph, h, xe, dxe, levels, out_phi, out_lev, out_dir, out_ext):
    """All crossings of the levels by x(phi) on the cells [a_ph[i], a_ph[i] + h] (ends xe, slopes dxe).

    A cell whose slope changes sign and whose extremum comes near a level is split at the located
    extremum, so an exit-and-return inside one cell is found too. Returns (n crossings, n extrema).
    """
    M = xe.shape[0]
    n = 0
    ne = 0
    for i in range(M):
        j = i + 1 if i + 1 < M else 0
        a = a_ph[i]
        b = a + h
        x0, x1 = xe[i], xe[j]
        m0, m1 = dxe[i] * h, dxe[j] * h
        # segment ends: [a, b] or [a, e, b] with e the extremum
        split = False
        pe = 0.0
        xe_ = 0.0
        if m0 * m1 < 0.0:
            # slope roots of the cubic: the extremum estimate
            A = 6 * x0 + 3 * m0 - 6 * x1 + 3 * m1
            B = -6 * x0 - 4 * m0 + 6 * x1 - 2 * m1
            if A != 0.0:
                d = B * B - 4 * A * m0
                d = np.sqrt(d) if d > 0.0 else 0.0
                t = (-B + d) / (2 * A)
                if not (t > 0.0 and t < 1.0):
                    t = (-B - d) / (2 * A)
            else:
                t = -m0 / B if B != 0.0 else 0.5
            if not (t > 0.0 and t < 1.0):
                t = 0.5
            x_est = _hermite1(x0, x1, m0, m1, t)
            reach = 0.5 * max(abs(m0), abs(m1)) + 1e-12
            for c in levels:
                if abs(x_est - c) < reach:
                    split = True
            if split:
                pe = _refine(X, R, _D1, 0.0, a, b, a + t * h, dxe[i])
                xe_ = _trig_eval(X, R, pe, _D0)[0]
                out_ext[ne] = pe
                ne += 1
        for c in levels:
            if split:
                segs = ((a, pe, x0, xe_, m0), (pe, b, xe_, x1, 0.0))
            else:
                segs = ((a, b, x0, x1, m0), (b, b, x1, x1, 0.0))
            for k in range(2):
                lo, hi, f0, f1, mm = segs[k]
                if hi <= lo:
                    continue
                g0, g1 = f0 - c, f1 - c
                if g0 * g1 < 0.0 or (g0 == 0.0 and g1 != 0.0):
                    if split:
                        guess = 0.5 * (lo + hi)
                    else:
                        guess = lo + _guess(g0, g1, m0, m1) * h
                    out_phi[n] = _refine(X, R, _D0, c, lo, hi, guess, g0)
                    out_lev[n] = c
                    out_dir[n] = 1.0 if g1 > g0 else -1.0
                    n += 1
    return n, ne


def extrema_kernel(X, R, a_ph, h, dxe, out):
    """Phases of all sign changes of x' on the cells: the local extrema of x. Returns the count."""
    M = dxe.shape[0]
    n = 0
    for i in range(M):
        j = i + 1 if i + 1 < M else 0
        if dxe[i] * dxe[j] < 0.0:
            p0 = a_ph[i] + h * dxe[i] / (dxe[i] - dxe[j])
            out[n] = _refine(X, R, _D1, 0.0, a_ph[i], a_ph[i] + h, p0, dxe[i])
            n += 1
    return n


def extrema_range_kernel(X, R, a_ph, h, dxe, out, edges):
    """(min x, max x) over the period: x at the cell edges ``edges`` and at the local extrema located by
    extrema_kernel (HBMProblem.extrema in one call: the same values, the same min and max)."""
    n = _extrema(X, R, a_ph, h, dxe, out)
    ne = edges.shape[0]
    lo = np.inf
    hi = -np.inf
    for k in range(ne + n):
        v = _trig_eval(X, R, edges[k] if k < ne else out[k - ne], _D0)[0]
        if v != v:
            return v, v   # NaN, as numpy's min and max give it
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    return lo, hi


_trig_eval = jit(_trig_eval)
_refine = jit(_refine)
_hermite1 = jit(_hermite1)
_guess = jit(_guess)
_crossings = jit(crossing_kernel)
_extrema = jit(extrema_kernel)
_extrema_range = jit(extrema_range_kernel)


def split_kernel(cphi, M, h, a_ph, gx, gw):
    """Pieces of the cells that hold a (sorted) crossing phase: Gauss nodes and weights of each piece.

    Returns (split (M,) bool, phi_d, w_d) with q nodes per piece in phase order.
    """
    q = gx.shape[0]
    nc = cphi.shape[0]
    split = np.zeros(M, dtype=np.bool_)
    cell = np.empty(nc, dtype=np.int64)
    for k in range(nc):
        c = int(cphi[k] // h)
        cell[k] = c if c < M - 1 else M - 1
        split[cell[k]] = True
    # at most (crossings + split cells) pieces
    phi_d = np.empty((nc + M) * q)
    w_d = np.empty((nc + M) * q)
    m = 0
    k = 0
    for i in range(M):
        if not split[i]:
            continue
        lo = a_ph[i]
        end = a_ph[i] + h
        while True:
            hi = end
            if k < nc and cell[k] == i:
                hi = cphi[k]
                k += 1
            if hi > lo:
                half = 0.5 * (hi - lo)
                for j in range(q):
                    phi_d[m] = lo + half + half * gx[j]
                    w_d[m] = half * gw[j]
                    m += 1
                lo = hi
            if hi == end:
                break
    return split, phi_d[:m], w_d[:m]


_split = jit(split_kernel)


def trig_poly_into(out, phi, X, R):
    for j in range(phi.shape[0]):
        out[0, j], out[1, j] = _trig_eval(X, R, phi[j], _D0)
        out[2, j] = _trig_eval(X, R, phi[j], _D1)[1]
    return out


_trig_poly_into = jit(trig_poly_into)


def trig_poly(phi, X, R: int):
    """x, dx/dphi, d2x/dphi2 of the coefficient vector X at the phases phi."""
    phi = np.ascontiguousarray(np.atleast_1d(np.asarray(phi, dtype=float)))
    out = _trig_poly_into(np.empty((3, phi.size)), phi, np.ascontiguousarray(X, dtype=float), int(R))
    return out[0], out[1], out[2]
