"""Event-located DOP853 for Eq. (31a): the compiled inner loop of hbm_core.timedomain.integrator.

Written for numba's nopython mode (see _jit.py); runs as plain Python too.

State y: [x, x', phi, int x dt, int x^2 dt] (+ the 2x2 variational matrix,
row-major, when ``nvar``). The right-hand side is *region-locked*: inside a
step the flags of the region where the step began are used, so every RK
stage sees the smooth vector field of that region. After each accepted step
the 7th-order dense output locates the first exit from the region (a crossing
of a switching level, including exit-and-return within one step through an
extremum of x); the step is cut there, x is set exactly on the level, the
region switches and, for the variational matrix, the saltation matrix of the
jump in the forces is applied. The phase is integrated (phi' = omega(t)),
with omega and Tp piecewise linear in t; steps never straddle a knot.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from ..common.jit import jit
from ..model.equation import excitation as _excitation_py
from ..model.equation import forces as _forces_py
from ..model.equation import series_into_jit


def _dop853_coefficients():
    """scipy's DOP853 tableau (scipy/integrate/_ivp/dop853_coefficients.py, which needs only numpy),
    loaded from its file: importing it as a module would run scipy.integrate's __init__ (~0.14 s of
    every command's start-up, benchmarks/bench_startup.py)."""
    import os
    try:
        spec = importlib.util.find_spec("scipy")   # finds the package without importing it
        path = os.path.join(list(spec.submodule_search_locations)[0], "integrate", "_ivp",
                            "dop853_coefficients.py")
        fspec = importlib.util.spec_from_file_location("_hbm_core_dop853_coefficients", path)
        mod = importlib.util.module_from_spec(fspec)
        fspec.loader.exec_module(mod)
        return mod
    except Exception:  # pragma: no cover - a differently laid-out scipy: the ordinary import
        pass
    from scipy.integrate._ivp import dop853_coefficients
    return dop853_coefficients


_dc = _dop853_coefficients()
_forces = jit(_forces_py)
_excitation = jit(_excitation_py)

RK_A = np.ascontiguousarray(_dc.A, dtype=np.float64)
RK_C = np.ascontiguousarray(_dc.C, dtype=np.float64)
RK_E3 = np.ascontiguousarray(_dc.E3, dtype=np.float64)
RK_E5 = np.ascontiguousarray(_dc.E5, dtype=np.float64)
RK_D = np.ascontiguousarray(_dc.D, dtype=np.float64)

NY_BASE = 5
# Integer arguments of compiled-to-compiled calls are passed as numpy scalars, not int literals: numba
# compiles one specialization per literal value (measured: _stages 3x, _root 3x, _dense_1 4x, 8 s of a
# first run's compilation in all); LLVM still sees the constants where it inlines.
_IX, _IV, _IPHI = np.int64(0), np.int64(1), np.int64(2)      # state components x, x', phase
_S0, _S1, _S13, _S16 = np.int64(0), np.int64(1), np.int64(13), np.int64(16)  # DOP853 stage ranges
# status codes
OK, BUFFER_FULL, STEP_TOO_SMALL, NOT_FINITE, MAX_STEPS = 0, 1, 2, 3, 4


@jit
def _profile(t, pt, pw, pT):
    """omega, d omega/dt, Tp at t (piecewise linear, constant outside the knots)."""
    n = pt.shape[0]
    if n == 1 or t <= pt[0]:
        return pw[0], 0.0, pT[0]
    if t >= pt[n - 1]:
        return pw[n - 1], 0.0, pT[n - 1]
    k = np.searchsorted(pt, t, side="right") - 1
    dt = pt[k + 1] - pt[k]
    a = (t - pt[k]) / dt
    dw = (pw[k + 1] - pw[k]) / dt
    return pw[k] + a * (pw[k + 1] - pw[k]), dw, pT[k] + a * (pT[k + 1] - pT[k])


@jit
def _next_knot(t, pt):
    n = pt.shape[0]
    if n == 1 or t >= pt[n - 1]:
        return np.inf
    k = np.searchsorted(pt, t, side="right")
    return pt[k]


@jit
def _stages(s0, s1, t, hs, t_new, y, K, y_tmp, reg, mean, A, B, P, rflags, pt, pw, pT, nvar, phibuf, sbuf):
    """K[s] for the DOP853 stages s0 <= s < s1 of the step of size hs from (t, y).

    Stage 0 is the right-hand side at (t, y) itself, stage 12 the new state at t_new (B = A[12, :12],
    so y_tmp holds y_new afterwards), 13-15 the dense-output stages. The right-hand side -- Eq. (31a)
    as a first-order system in the region ``reg``, the phase, the quadratures of x and x^2, and the
    variational matrix of (49)-(50) -- is written once, here, inside the stage loop: a function call
    per stage cost ~170 ns of numba's array reference counting, more than the evaluation itself
    (period map 150 -> 60 us).
    """
    ny = y.shape[0]
    for s in range(s0, s1):
        if s == 0:
            ts = t
            for i in range(ny):
                y_tmp[i] = y[i]
        else:
            ts = t_new if s == 12 else t + RK_C[s] * hs
            for i in range(ny):
                acc = 0.0
                for j in range(s):
                    acc += RK_A[s, j] * K[j, i]
                y_tmp[i] = y[i] + hs * acc
        w, dw, Tp = _profile(ts, pt, pw, pT)
        phibuf[0] = y_tmp[2]
        sv = series_into_jit(sbuf, mean, A, B, phibuf)[:, 0]
        N, Nx, Nv = _forces(sv, y_tmp[0], y_tmp[1], rflags[reg, 0], rflags[reg, 1], rflags[reg, 2],
                            rflags[reg, 3], P, Tp)
        K[s, 0] = y_tmp[1]
        K[s, 1] = -N + _excitation(sv, w, dw)
        K[s, 2] = w
        K[s, 3] = y_tmp[0]
        K[s, 4] = y_tmp[0] * y_tmp[0]
        if nvar:
            for c in range(2):
                K[s, 5 + c] = y_tmp[7 + c]
                K[s, 7 + c] = -Nx * y_tmp[5 + c] - Nv * y_tmp[7 + c]


@jit
def _force_jump(t, y, reg_from, reg_to, mean, A, B, P, rflags, pt, pw, pT, phibuf, sbuf):
    """N(region before) - N(region after) at the state y (on a switching level)."""
    w, dw, Tp = _profile(t, pt, pw, pT)
    phibuf[0] = y[2]
    s = series_into_jit(sbuf, mean, A, B, phibuf)[:, 0]
    Nb = _forces(s, y[0], y[1], rflags[reg_from, 0], rflags[reg_from, 1], rflags[reg_from, 2],
                 rflags[reg_from, 3], P, Tp)[0]
    Na = _forces(s, y[0], y[1], rflags[reg_to, 0], rflags[reg_to, 1], rflags[reg_to, 2],
                 rflags[reg_to, 3], P, Tp)[0]
    return Nb - Na


@jit
def _dense_coeffs(K, F, y_old, y_new, f_old, f_new, h):
    ny = y_old.shape[0]
    for i in range(ny):
        d = y_new[i] - y_old[i]
        F[0, i] = d
        F[1, i] = h * f_old[i] - d
        F[2, i] = 2.0 * d - h * (f_new[i] + f_old[i])
        for r in range(4):
            acc = 0.0
            for s in range(16):
                acc += RK_D[r, s] * K[s, i]
            F[3 + r, i] = h * acc


@jit
def _dense_1(F, y_old, i, xi):
    """Component i of the DOP853 dense output at xi = (t - t_old)/h."""
    r = F[6, i] * xi
    r = (r + F[5, i]) * (1.0 - xi)
    r = (r + F[4, i]) * xi
    r = (r + F[3, i]) * (1.0 - xi)
    r = (r + F[2, i]) * xi
    r = (r + F[1, i]) * (1.0 - xi)
    r = (r + F[0, i]) * xi
    return r + y_old[i]


@jit
def _dense_all(F, y_old, xi, out):
    for i in range(y_old.shape[0]):
        out[i] = _dense_1(F, y_old, i, xi)


@jit
def _root(F, y_old, i, target, a, b):
    """xi in [a, b] where dense component i equals target (sign change assumed); Illinois."""
    fa = _dense_1(F, y_old, i, a) - target
    fb = _dense_1(F, y_old, i, b) - target
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    side = 0
    for _ in range(200):
        c = (a * fb - b * fa) / (fb - fa)
        if not (c > a and c < b):
            c = 0.5 * (a + b)
        fc = _dense_1(F, y_old, i, c) - target
        if fc == 0.0 or (b - a) < 1e-15:
            return c
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
        if abs(b - a) < 4e-16:
            break
    return 0.5 * (a + b)


@jit
def _vroot(F, y_old):
    """xi in (0, 1) of the sign change of x' in the step (x' changes sign at the ends)."""
    return _root(F, y_old, _IV, 0.0, 0.0, 1.0)


@jit
def integrate_kernel(mean, A, B, P, levels, rflags, pt, pw, pT,
                     y, t0, t1, h, reg, rtol, atol, max_step, max_steps,
                     t_eval, out, cross_log, ext_log, phase_log, phase_ref,
                     counters):
    """Integrate in place from t0 to t1. Returns (status, t, h, reg, n_out, n_cross, n_ext, n_phase).

    counters: [nfev, naccept, nreject] (incremented). Output buffers are filled
    from index 0; if one is full the call returns BUFFER_FULL at the current t.
    cross_log rows: t, level index, direction, x', force jump; ext_log rows: t, x;
    phase_log rows: t then the state.
    """
    ny = y.shape[0]
    nvar = ny > NY_BASE
    nlev = levels.shape[0]
    K = np.empty((16, ny))
    F = np.empty((7, ny))
    y_new = np.empty(ny)
    y_tmp = np.empty(ny)
    f_new = np.empty(ny)
    phibuf = np.empty(1)
    sbuf = np.empty((mean.shape[0], 1))
    t = t0
    n_out = 0
    n_cross = 0
    n_ext = 0
    n_phase = 0
    n_eval = t_eval.shape[0]
    while n_out < n_eval and t_eval[n_out] <= t:
        for i in range(ny):
            out[n_out, i] = y[i]
        n_out += 1
    _stages(_S0, _S1, t, 0.0, t, y, K, y_tmp, reg, mean, A, B, P, rflags, pt, pw, pT, nvar, phibuf, sbuf)
    counters[0] += 1
    if h <= 0.0:
        # Hairer's starting step on the controlled components
        d0 = 0.0
        d1 = 0.0
        for i in range(2):
            sc = atol + abs(y[i]) * rtol
            d0 += (y[i] / sc) ** 2
            d1 += (K[0, i] / sc) ** 2
        d0 = np.sqrt(d0 / 2)
        d1 = np.sqrt(d1 / 2)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, max_step)
    nsteps = 0
    while t < t1:
        if nsteps >= max_steps:
            return MAX_STEPS, t, h, reg, n_out, n_cross, n_ext, n_phase
        nsteps += 1
        t_lim = min(t1, _next_knot(t, pt))
        hs = min(h, max_step)
        last = False
        if t + 1.01 * hs >= t_lim:
            hs = t_lim - t
            last = True
        if hs <= 10.0 * abs(np.nextafter(t, np.inf) - t):
            return STEP_TOO_SMALL, t, h, reg, n_out, n_cross, n_ext, n_phase
        # --- one DOP853 step: stages 1-11 and the new state (stage 12)
        t_new = t_lim if last else t + hs
        _stages(_S1, _S13, t, hs, t_new, y, K, y_tmp, reg, mean, A, B, P, rflags, pt, pw, pT, nvar, phibuf, sbuf)
        for i in range(ny):
            y_new[i] = y_tmp[i]
        counters[0] += 12
        # error norm (scipy's DOP853 norm) on x, x' and the variational matrix
        e5 = 0.0
        e3 = 0.0
        nc = 0
        for i in range(ny):
            if i >= 2 and i < NY_BASE:
                continue
            sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            a5 = 0.0
            a3 = 0.0
            for j in range(13):
                a5 += RK_E5[j] * K[j, i]
                a3 += RK_E3[j] * K[j, i]
            e5 += (a5 / sc) ** 2
            e3 += (a3 / sc) ** 2
            nc += 1
        if e5 == 0.0 and e3 == 0.0:
            err = 0.0
        else:
            err = hs * e5 / np.sqrt((e5 + 0.01 * e3) * nc)
        if not np.isfinite(err):
            return NOT_FINITE, t, h, reg, n_out, n_cross, n_ext, n_phase
        if err > 1.0:
            h = hs * max(0.2, 0.9 * err ** (-1.0 / 8.0))
            counters[2] += 1
            continue
        counters[1] += 1
        fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 8.0))
        h_next = hs * fac
        # --- what happened inside the step
        lo_b = levels[reg - 1] if reg > 0 else -np.inf
        hi_b = levels[reg] if reg < nlev else np.inf
        xo, xn = y[0], y_new[0]
        vsign = y[1] * y_new[1] < 0.0
        exits = xn >= hi_b or xn < lo_b
        need_eval = n_out < n_eval and t_eval[n_out] <= t_new
        k_old = np.floor((y[2] - phase_ref) / (2.0 * np.pi))
        k_new = np.floor((y_new[2] - phase_ref) / (2.0 * np.pi))
        need_phase = phase_log.shape[0] > 0 and k_new > k_old
        need_ext = ext_log.shape[0] > 0 and vsign
        if not (vsign or exits or need_eval or need_phase):
            for i in range(ny):
                y[i] = y_new[i]
                K[0, i] = K[12, i]
            t = t_new
            h = h_next
            continue
        # dense output: three extra stages
        _stages(_S13, _S16, t, hs, t_new, y, K, y_tmp, reg, mean, A, B, P, rflags, pt, pw, pT, nvar, phibuf, sbuf)
        counters[0] += 3
        hd = t_new - t
        _dense_coeffs(K, F, y, y_new, K[0], K[12], hd)
        # first exit from the region, through the extremum if x' changes sign
        xi_cut = 2.0
        new_reg = reg
        xi_e = -1.0
        if vsign:
            xi_e = _vroot(F, y)
            xe = _dense_1(F, y, _IX, xi_e)
            if xe >= hi_b and xo < hi_b:
                xi_cut = _root(F, y, _IX, hi_b, 0.0, xi_e)
                new_reg = reg + 1
            elif xe < lo_b and xo >= lo_b:
                xi_cut = _root(F, y, _IX, lo_b, 0.0, xi_e)
                new_reg = reg - 1
            elif xn >= hi_b:
                xi_cut = _root(F, y, _IX, hi_b, xi_e, 1.0)
                new_reg = reg + 1
            elif xn < lo_b:
                xi_cut = _root(F, y, _IX, lo_b, xi_e, 1.0)
                new_reg = reg - 1
        elif xn >= hi_b:
            xi_cut = _root(F, y, _IX, hi_b, 0.0, 1.0)
            new_reg = reg + 1
        elif xn < lo_b:
            xi_cut = _root(F, y, _IX, lo_b, 0.0, 1.0)
            new_reg = reg - 1
        xi_end = min(xi_cut, 1.0)
        t_end = t + xi_end * hd if xi_cut <= 1.0 else t_new
        # outputs, extrema and phase events up to the end of the (possibly cut) step
        while n_out < n_eval and t_eval[n_out] <= t_end:
            if n_out >= out.shape[0]:
                break
            _dense_all(F, y, (t_eval[n_out] - t) / hd, out[n_out])
            n_out += 1
        if need_ext and xi_e >= 0.0 and xi_e <= xi_end:
            if n_ext >= ext_log.shape[0]:
                return BUFFER_FULL, t, h, reg, n_out, n_cross, n_ext, n_phase
            ext_log[n_ext, 0] = t + xi_e * hd
            ext_log[n_ext, 1] = _dense_1(F, y, _IX, xi_e)
            n_ext += 1
        if need_phase:
            kk = k_old + 1.0
            while kk <= k_new:
                target = phase_ref + 2.0 * np.pi * kk
                xi_p = _root(F, y, _IPHI, target, 0.0, 1.0)
                if xi_p > xi_end:
                    break
                if n_phase >= phase_log.shape[0]:
                    return BUFFER_FULL, t, h, reg, n_out, n_cross, n_ext, n_phase
                phase_log[n_phase, 0] = t + xi_p * hd
                for i in range(ny):
                    phase_log[n_phase, 1 + i] = _dense_1(F, y, i, xi_p)
                phase_log[n_phase, 1 + 2] = target
                n_phase += 1
                kk += 1.0
        if xi_cut <= 1.0:
            # cut the step at the crossing and switch region
            _dense_all(F, y, xi_cut, y_tmp)
            lev = hi_b if new_reg > reg else lo_b
            y_tmp[0] = lev
            if n_cross >= cross_log.shape[0]:
                return BUFFER_FULL, t, h, reg, n_out, n_cross, n_ext, n_phase
            jump = _force_jump(t_end, y_tmp, reg, new_reg, mean, A, B, P, rflags, pt, pw, pT, phibuf, sbuf)
            if nvar and jump != 0.0 and y_tmp[1] != 0.0:
                # saltation: Phi <- [[1, 0], [jump / x', 1]] Phi
                g = jump / y_tmp[1]
                for c in range(2):
                    y_tmp[7 + c] += g * y_tmp[5 + c]
            cross_log[n_cross, 0] = t_end
            cross_log[n_cross, 1] = (reg if new_reg > reg else reg - 1)
            cross_log[n_cross, 2] = 1.0 if new_reg > reg else -1.0
            cross_log[n_cross, 3] = y_tmp[1]
            cross_log[n_cross, 4] = jump
            n_cross += 1
            for i in range(ny):
                y[i] = y_tmp[i]
            reg = new_reg
            t = t_end
            _stages(_S0, _S1, t, 0.0, t, y, K, y_tmp, reg, mean, A, B, P, rflags, pt, pw, pT, nvar, phibuf, sbuf)
            counters[0] += 1
            h = h_next
        else:
            for i in range(ny):
                y[i] = y_new[i]
                K[0, i] = K[12, i]
            t = t_new
            h = h_next
        if not np.isfinite(y[0]) or not np.isfinite(y[1]):
            return NOT_FINITE, t, h, reg, n_out, n_cross, n_ext, n_phase
    return OK, t, h, reg, n_out, n_cross, n_ext, n_phase
