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

from dataclasses import dataclass

import numpy as np


def harmonic_numbers(R: int) -> np.ndarray:
    """Harmonic number of each coefficient: [0, 1, 1, 2, 2, ..., R, R]."""
    return np.concatenate(([0], np.repeat(np.arange(1, R + 1), 2)))


def basis(phi, R: int, deriv: int = 0) -> np.ndarray:
    """Basis functions (or their ``deriv``-th phase derivative) at ``phi``: (len(phi), 2R+1)."""
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    r = np.arange(1, R + 1, dtype=float)
    arg = np.outer(phi, r)
    c, s = np.cos(arg), np.sin(arg)
    out = np.empty((phi.size, 2 * R + 1))
    if deriv == 0:
        out[:, 0] = 1.0
        out[:, 1::2], out[:, 2::2] = c, s
    elif deriv == 1:
        out[:, 0] = 0.0
        out[:, 1::2], out[:, 2::2] = -r * s, r * c
    elif deriv == 2:
        out[:, 0] = 0.0
        out[:, 1::2], out[:, 2::2] = -r**2 * c, -r**2 * s
    else:  # pragma: no cover
        raise ValueError("deriv must be 0, 1 or 2")
    return out


def projection_scale(R: int) -> np.ndarray:
    """Factors turning integrals over one period into coefficients: 1/(2 pi), then 1/pi."""
    sc = np.full(2 * R + 1, 1.0 / np.pi)
    sc[0] = 0.5 / np.pi
    return sc


def derivative_matrix(R: int) -> np.ndarray:
    """d/dphi in coefficient space (2R+1, 2R+1)."""
    D = np.zeros((2 * R + 1, 2 * R + 1))
    for r in range(1, R + 1):
        c, s = 2 * r - 1, 2 * r
        D[s, c] = -r   # d/dphi cos = -r sin
        D[c, s] = r    # d/dphi sin =  r cos
    return D


class ProductAssembler:
    """Jacobians of Galerkin projections of products, from 2R harmonics of one weight.

    For a weight ``a(phi)`` with coefficients of harmonics 0..2R, the matrix
    ``M[r, m] = coefficient r of (a * basis_m)`` is Toeplitz-plus-Hankel in the
    harmonic numbers. Assembling it costs O(R^2) instead of the O(n R^2) of
    projecting every column.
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

    def assemble(self, gamma: np.ndarray) -> np.ndarray:
        """gamma: (2 (2R+1),) or (2 (2R+1), k) -> matrix (2R+1, 2R+1) (or stacked on last axis)."""
        if gamma.ndim == 1:
            return self.c1 * gamma[self.i1] + self.c2 * gamma[self.i2]
        return self.c1[..., None] * gamma[self.i1] + self.c2[..., None] * gamma[self.i2]


@dataclass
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

    def project(self, vals, ncols):
        """sum_nodes E2[:, :ncols]^T vals (vals: (nodes,) or (nodes, k))."""
        nf = self.E2_f.shape[0]
        out = self.E2_f[:, :ncols].T @ vals[:nf]
        if self.E2_d.shape[0]:
            out = out + self.E2_d[:, :ncols].T @ vals[nf:]
        return out


class SamplingRule:
    """Builds :class:`Samples` for coefficient vectors of ``R`` harmonics of a model."""

    def __init__(self, model, R: int, n_samples: int, kind: str = "exact", q: int = 6):
        self.model, self.R, self.kind = model, R, kind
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
        self.phi_f, self.w_f = phi, w
        self.E2_f = basis(phi, 2 * R)
        self.E1_f = basis(phi, R, 1)
        self.s_f = model.series(phi)
        self._empty2 = np.zeros((0, 4 * R + 1))
        self._empty1 = np.zeros((0, 2 * R + 1))
        self._pieces_f = np.arange(phi.size).reshape(self.M, self.q)
        self._edges_f = 2 * np.pi * np.arange(self.M + 1) / self.M
        self._levels = model.levels

    def samples(self, X: np.ndarray) -> Samples:
        if self.kind == "uniform":
            e = np.zeros(0)
            return Samples(self.phi_f, self.w_f, self.s_f, self.E2_f, self.E1_f, self._empty2,
                           self._empty1, self._pieces_f, self._edges_f, e, e, e, e)
        return self._exact(np.asarray(X, dtype=float))

    def _exact(self, X):
        R, M, q = self.R, self.M, self.q
        h = 2 * np.pi / M
        xe = self.E_edge @ X
        dxe = self.E1_edge @ X
        xe_n, dxe_n = np.roll(xe, -1), np.roll(dxe, -1)
        # 1) extrema of x: sign changes of x' inside cells (x is then monotone between breakpoints)
        ce = np.nonzero(dxe * dxe_n < 0.0)[0]
        ext_phi = _bracketed_root(lambda p: trig_poly(p, X, R)[1:], self.cell_edges[ce],
                                  self.cell_edges[ce + 1], dxe[ce], tol=1e-12)
        ext_x = basis(ext_phi, R) @ X if ext_phi.size else np.zeros(0)
        # 2) monotone segments: cell edges and extrema, sorted
        seg_phi = np.concatenate((self.cell_edges[:-1], ext_phi))
        seg_x = np.concatenate((xe, ext_x))
        order = np.argsort(seg_phi, kind="stable")
        seg_phi, seg_x = seg_phi[order], seg_x[order]
        seg_phi_n = np.append(seg_phi[1:], 2 * np.pi)
        seg_x_n = np.append(seg_x[1:], seg_x[0])
        # 3) crossings of every level on every monotone segment
        lv = self._levels
        da = seg_x[:, None] - lv[None, :]
        db = seg_x_n[:, None] - lv[None, :]
        hit = (da * db < 0.0) | ((da == 0.0) & (db != 0.0))
        si, li = np.nonzero(hit)
        e = np.zeros(0)
        if si.size == 0:
            return Samples(self.phi_f, self.w_f, self.s_f, self.E2_f, self.E1_f, self._empty2,
                           self._empty1, self._pieces_f, self._edges_f, e, e, e, ext_phi)
        level = lv[li]
        cphi = _bracketed_root(lambda p: _shift(trig_poly(p, X, R)[:2], level),
                               seg_phi[si], seg_phi_n[si], da[si, li])
        cdir = np.sign(seg_x_n[si] - seg_x[si])
        o = np.argsort(cphi)
        cphi, level, cdir = cphi[o], level[o], cdir[o]
        # 4) pieces: the fixed cells, with the cells that hold a crossing split at it
        split = np.unique(np.minimum((cphi // h).astype(int), M - 1))
        edges = np.unique(np.concatenate((self._edges_f, cphi)))
        a, b = edges[:-1], edges[1:]
        cell = np.minimum(((0.5 * (a + b)) // h).astype(int), M - 1)
        dyn = np.isin(cell, split)
        ad, bd = a[dyn], b[dyn]
        half = 0.5 * (bd - ad)
        phi_d = ((ad + half)[:, None] + half[:, None] * self.gx[None, :]).ravel()
        w_d = (half[:, None] * self.gw[None, :]).ravel()
        nf = self.phi_f.size
        w_f = self.w_f.copy()
        w_f.reshape(M, q)[split] = 0.0
        pieces = np.empty((a.size, q), dtype=int)
        pieces[~dyn] = self._pieces_f[cell[~dyn]]
        pieces[dyn] = nf + np.arange(phi_d.size).reshape(-1, q)
        return Samples(np.concatenate((self.phi_f, phi_d)), np.concatenate((w_f, w_d)),
                       np.concatenate((self.s_f, self.model.series(phi_d)), axis=1),
                       self.E2_f, self.E1_f, basis(phi_d, 2 * R), basis(phi_d, R, 1),
                       pieces, edges, cphi, level, cdir, ext_phi)


def trig_poly(phi, X, R: int):
    """x, dx/dphi, d2x/dphi2 of the coefficient vector X at phi (one trig evaluation)."""
    r = np.arange(1, R + 1, dtype=float)
    arg = np.outer(phi, r)
    C, S = np.cos(arg), np.sin(arg)
    a, b = X[1::2], X[2::2]
    x = X[0] + C @ a + S @ b
    xp = C @ (r * b) - S @ (r * a)
    xpp = -(C @ (r * r * a) + S @ (r * r * b))
    return x, xp, xpp


def _shift(fd, level):
    return fd[0] - level, fd[1]


def _bracketed_root(fdf, a, b, fa, iters: int = 50, tol: float = 1e-14):
    """Vectorised safeguarded Newton for f(phi) = 0 on [a, b] where f(a), f(b) differ in sign.

    ``fdf(phi) -> (f, f')``; ``fa = f(a)``. Newton steps that leave the current
    bracket are replaced by bisection.
    """
    a = np.array(a, dtype=float)
    b = np.array(b, dtype=float)
    if a.size == 0:
        return a
    fa = np.array(fa, dtype=float)
    p = 0.5 * (a + b)
    for _ in range(iters):
        fp, dfp = fdf(p)
        left = np.sign(fp) == np.sign(fa)
        a = np.where(left, p, a)
        fa = np.where(left, fp, fa)
        b = np.where(left, b, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            pn = p - fp / dfp
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        slack = tol * (1.0 + np.abs(p))
        bad = ~np.isfinite(pn) | (pn < lo - slack) | (pn > hi + slack)
        pn = np.where(bad, 0.5 * (a + b), np.clip(pn, lo, hi))
        pn = np.where(fp == 0.0, p, pn)
        conv = np.abs(pn - p) <= slack
        p = pn
        if np.all(conv):
            break
    return p
