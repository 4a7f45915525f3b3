"""Eq. (31a), defined once.

    x'' + 2 zeta c(x) g(x) x' + g(x)/(1+sigma) k(x) f(x)
        = T~p lambda~_p(x) + T~g lambda~_g(x) - e~''          (31a), T~g = sigma T~p (31e)

The gear pair between two flanges (torques T_p in and T_g out applied independently, Eqs. 1a-b
before the rigid-body mode is eliminated) adds one term: the relative motion is Eq. (18a) with both
torques, T~p lambda~_p(x) + sigma T~gp lambda~_g(x), where T~gp is the gear torque referred to the pinion
(T_g lambda_pd1 / lambda_gd1 on the scale of T~p); the packed constant ``P[_DTG]`` holds the unbalance
T~gp - T~p, 0 for Eq. (31a) as printed (balanced torques, 31e), where the term vanishes exactly.
:mod:`hbm_core.timedomain.flanges` integrates it with the rigid-body motion.

Everything is written in terms of the mesh phase ``phi`` (= omega~ t~ for a
constant frequency) and of *region flags*: the right-hand side is smooth
inside each region between the switching levels, so solvers that need the
smooth extension of one region beyond its boundary (event-located
integration, crossing-located AFT, saltation matrices) pass the flags of that
region explicitly instead of deriving them from ``x``.

The kernels :func:`series` and :func:`forces` use only array arithmetic, so
numpy runs them on arrays of samples (HBM, Floquet) and numba compiles the
*same source* for scalars inside the time integrator. Nothing else in the
package evaluates the equation of motion.
"""

from __future__ import annotations

import numpy as np

from ..common.jit import HAVE_NUMBA, jit
from ..common.errors import ParameterError
from .params import Params, as_params

if HAVE_NUMBA:  # helpers that the compiled kernels call (plain functions when run from Python)
    from numba.extending import register_jitable as _inline
else:  # pragma: no cover - exercised with HBM_CORE_NO_JIT=1
    def _inline(fn):
        return fn

# Rows of the series table (see Model.series): the eight mesh series of
# Eqs. (22)-(29), then e~, de~/dphi and d2e~/dphi2 (Eq. 30).
KD, KC, CD, CC, LPD, LPC, LGD, LGC, E, E_PHI, E_PHIPHI = range(11)
N_ROWS = 11
_MESH_KEYS = ("k_d", "k_c", "c_d", "c_c", "lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc")

# Indices of the packed scalar constants P. _DTG: the gear torque's unbalance T~gp - T~p (two flanges).
_ZETA, _SIGMA, _TP, _RK, _RDA, _RP, _RG, _DTG = range(8)


def series_into(out, mean, A, B, phi):
    """out[:, j] = all 11 series at phi[j]: mean + sum_k A[:, k-1] cos(k phi) + B[:, k-1] sin(k phi).

    cos(k phi), sin(k phi) by angle addition. Compiled by numba when available (see _jit.py), so the
    time integrator evaluates one phase without temporaries and the HBM many phases in one call.
    """
    nr, K = A.shape
    for j in range(phi.shape[0]):
        c1 = np.cos(phi[j])
        s1 = np.sin(phi[j])
        ck, sk = c1, s1
        for r in range(nr):
            out[r, j] = mean[r] + A[r, 0] * ck + B[r, 0] * sk
        for k in range(1, K):
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
            for r in range(nr):
                out[r, j] += A[r, k] * ck + B[r, k] * sk
    return out


series_into_jit = jit(series_into)


def series(mean, A, B, phi):
    """Values of all 11 series at the phases ``phi`` (1-D array) -> (11, len(phi))."""
    phi = np.ascontiguousarray(phi, dtype=np.float64)
    return series_into_jit(np.empty((mean.shape[0], phi.shape[0])), mean, A, B, phi)


@_inline
def rotation_radii(s, up, P):
    """Directional rotation radii lambda~_p(x), lambda~_g(x) of Eqs. (31l-m), in units of the mean
    drive-side radii lambda_pd1, lambda_gd1 (``up``: x >= x_switch)."""
    dn = 1.0 - up
    return up * s[LPD] + dn * (P[_RP] * s[LPC]), up * s[LGD] + dn * (P[_RG] * s[LGC])


def forces(s, x, v, hi, lo, up, gp, P, Tp):
    """Forces of Eq. (31a) except x'' and e''; x'' = -N - e''.

    ``s``: series rows at the phase; ``hi, lo``: x >= 1, x < -1 (dead zone of
    f, Eq. 31j); ``up``: x >= x_switch (c, k, lambda_p, lambda_g: 31f, h, l, m);
    ``gp``: x >= x_switch_g (g: 31k); flags are 0.0/1.0 (or bool arrays).
    Returns ``N, dN/dx, dN/dx'`` (derivatives inside the region).
    """
    sigma = P[_SIGMA]
    dn = 1.0 - up
    gn = 1.0 - gp
    c = up * s[CD] + dn * (P[_RDA] * s[CC])                                   # (31f)
    k = up * s[KD] + dn * (P[_RK] * s[KC])                                    # (31h)
    g = (gp * (s[LPD] * s[LPD] + sigma * s[LGD] * s[LGD])                     # (31k)
         + gn * (P[_RP] * P[_RP] * s[LPC] * s[LPC] + sigma * P[_RG] * P[_RG] * s[LGC] * s[LGC]))
    lam_p, lam_g = rotation_radii(s, up, P)                                   # (31l), (31m)
    # (31j); its dimensional form (18e) prints "x + b, x <= b" for the last case: it is x <= -b
    f = hi * (x - 1.0) + lo * (x + 1.0)
    kg = g * k / (1.0 + sigma)
    damp = 2.0 * P[_ZETA] * c * g
    N = damp * v + kg * f - Tp * (lam_p + sigma * lam_g)                      # (34)-(37)
    if P[_DTG] != 0.0:   # two flanges: Eq. (18a) with T_g given, not (31e); a branch off the critical path
        N = N - P[_DTG] * sigma * lam_g
    return N, kg * (hi + lo), damp


def region_flags(x, x_switch, x_switch_g):
    """Region flags (hi, lo, up, gp) of the state x as 0.0/1.0 (scalar or array): x >= 1, x < -1
    (dead zone of f, 31j), x >= x_switch (c, k, lambda: 31f, h, l, m), x >= x_switch_g (g: 31k)."""
    return (x >= 1.0) * 1.0, (x < -1.0) * 1.0, (x >= x_switch) * 1.0, (x >= x_switch_g) * 1.0


def excitation(s, omega, domega):
    """-e~'' for the phase phi(t): e'' = omega^2 e_phiphi + omega' e_phi (Eq. 31a, erratum 46b,c)."""
    return -(omega * omega * s[E_PHIPHI] + domega * s[E_PHI])


def mesh_force(s, x, v, hi, lo, up, P):
    """Dynamic mesh force W/(k_d1 b) = k(x) f(x) + 2 zeta (1+sigma) c(x) x' (restoring + damping).

    From W = c(delta)(delta' - e') + k(delta) f(delta - e) of Eq. (1) and the scalings
    (19)-(31): c_d1 omega_n / k_d1 = 2 zeta (1 + sigma).
    """
    dn = 1.0 - up
    c = up * s[CD] + dn * (P[_RDA] * s[CC])
    k = up * s[KD] + dn * (P[_RK] * s[KC])
    f = hi * (x - 1.0) + lo * (x + 1.0)
    return k * f + 2.0 * P[_ZETA] * (1.0 + P[_SIGMA]) * c * v


forces_jit = jit(forces)   # the same source, compiled for arrays of samples (Floquet) and scalars (AFT)
region_flags_jit = jit(region_flags)


class Model:
    """Eq. (31a) for one parameter set: packed coefficients, switching levels, contact regions.

    The one implementation of the equation of motion; the HBM, the integrator and the FMU all evaluate
    it through this class and its kernels.

    Parameters
    ----------
    params : Params

    Raises
    ------
    ParameterError
        If ``params`` is not a Params.

    Examples
    --------
    >>> import hbm_core as hc
    >>> m = hc.Model(hc.baseline())
    >>> x0 = m.static_deflection()   # 1 + (1 + sigma) Tp at the mean stiffness: drive-side contact
    >>> round(x0, 4)
    1.175
    >>> abs(float(m.acceleration(0.0, x0, 0.0, 0.0)[0])) < 0.01   # nearly balanced at phase 0 (k varies)
    True

    Attributes
    ----------
    mean, A, B : series table (see ``hbm_core.model.equation.series``)
    P : packed constants (zeta, sigma, Tp, r_k, r_da, r_p, r_g, and the gear torque's unbalance of two
        flanges: 0 for Eq. 31a, set by ``set_torque_unbalance``)
    levels : sorted distinct switching levels of x~ (dead zone +-1, x_switch, x_switch_g)
    region_flags : (n_levels + 1, 4) flags (hi, lo, up, gp) of each region, region r
        being ``levels[r-1] <= x < levels[r]``
    """

    def __init__(self, params: Params):
        self.params = p = as_params(params)
        K = max(1, p.harmonics)
        mean = np.zeros(N_ROWS)
        A = np.zeros((N_ROWS, K))
        B = np.zeros((N_ROWS, K))
        for row, key in enumerate(_MESH_KEYS):
            mean[row] = 1.0
            c = getattr(p, key)
            A[row, : (len(c) + 1) // 2] = c[0::2]
            B[row, : len(c) // 2] = c[1::2]
        ec = p.e
        a = np.zeros(K)
        b = np.zeros(K)
        a[: (len(ec) + 1) // 2] = ec[0::2]
        b[: len(ec) // 2] = ec[1::2]
        kk = np.arange(1, K + 1, dtype=float)
        A[E], B[E] = a, b
        A[E_PHI], B[E_PHI] = kk * b, -kk * a
        A[E_PHIPHI], B[E_PHIPHI] = -kk**2 * a, -kk**2 * b
        self.mean, self.A, self.B = mean, A, B
        self.P = np.array([p.zeta, p.sigma, p.Tp, p.r_k, p.r_da, p.r_p, p.r_g, 0.0], dtype=float)
        self.Tp = p.Tp
        self.levels = np.unique(np.array([-1.0, 1.0, p.x_switch, p.x_switch_g]))
        reps = np.concatenate(([self.levels[0] - 1.0],
                               0.5 * (self.levels[1:] + self.levels[:-1]),
                               [self.levels[-1] + 1.0]))
        self.region_flags = np.stack(self.flags(reps), axis=1).astype(float)

    def set_torque_unbalance(self, d):
        """The gear torque referred to the pinion minus the pinion torque, T~gp - T~p (dimensionless, the
        scale of T~p): the relative motion of two flanges loaded independently (Eq. 18a); 0 is Eq. (31a)."""
        self.P[_DTG] = d

    # -- evaluation helpers (all call the kernels above) -----------------------------
    def series(self, phi):
        return series(self.mean, self.A, self.B, np.atleast_1d(np.asarray(phi, dtype=float)))

    def flags(self, x):
        """Region flags (hi, lo, up, gp) as float arrays for the state x (Eqs. 31f-m)."""
        return region_flags(np.asarray(x, dtype=float), self.params.x_switch, self.params.x_switch_g)

    def region(self, x):
        """Region index of x: number of levels <= x."""
        return np.searchsorted(self.levels, x, side="right")

    def forces(self, s, x, v, flags=None, Tp=None):
        """N, dN/dx, dN/dv at series values ``s`` (from :meth:`series`); flags from x by default."""
        hi, lo, up, gp = self.flags(x) if flags is None else flags
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and np.ndim(hi) == 1 and np.ndim(v) == 1 and x.size > 8:
            return forces_jit(s, x, np.asarray(v, dtype=float), hi, lo, up, gp, self.P,
                               float(self.Tp if Tp is None else Tp))
        return forces(s, x, v, hi, lo, up, gp, self.P, self.Tp if Tp is None else Tp)

    def acceleration(self, phi, x, v, omega, domega=0.0, Tp=None):
        """x~'' from Eq. (31a) at phase phi, state (x, v), frequency omega (and d omega / dt)."""
        s = self.series(phi)
        N = self.forces(s, x, v, Tp=Tp)[0]
        return -N + excitation(s, omega, domega)

    def mesh_force(self, phi, x, v):
        """The dimensionless dynamic mesh force W~ = k(x) f(x) + 2 zeta (1 + sigma) c(x) x' at (phi, x, v)."""
        s = self.series(phi)
        hi, lo, up, _ = self.flags(x)
        return mesh_force(s, x, v, hi, lo, up, self.P)

    def transmission_error(self, phi, x):
        """Dynamic transmission error delta~ = x~ + e~ (Eq. 16, x = delta - e)."""
        return np.asarray(x) + self.series(phi)[E]

    def static_deflection(self, phi=None) -> float:
        """Static equilibrium of Eq. (31a) (x'' = 0 at x' = 0, omega = 0): at the mean coefficients, or,
        with ``phi``, at the coefficients of that mesh phase (the balance of a gear pair held at phi:
        an FMU started at rest with the shaft standing still stays there)."""
        s = self.mean.reshape(-1, 1) if phi is None else self.series(float(phi))
        Tp = self.Tp
        if Tp == 0.0:
            return 0.0
        # Solve in the contact region the preload pushes into; forces are affine there.
        x_try = np.array([2.0 if Tp > 0 else -2.0])
        flags = self.flags(x_try)
        with np.errstate(all="ignore"):  # an overflow is named below, not printed as a RuntimeWarning
            n0 = forces(s, x_try * 0.0, 0.0, *flags, self.P, Tp)[0]
            kx = forces(s, x_try, 0.0, *flags, self.P, Tp)[1]
            x = float((-n0 / kx)[0])
        if not np.isfinite(x):
            raise self._no_balance(phi, float(kx[0]), x)
        return x

    def _no_balance(self, phi, kx, x):
        """The ParameterError for a static balance that is not finite, naming the parameter that causes it:
        the first one that differs from Table 1 and, set back to Table 1, gives a finite balance."""
        from .params import KEYS, baseline
        where = "at the mean coefficients" if phi is None else f"at the mesh phase {float(phi):.6g}"
        why = (f"the mesh stiffness there, d(force)/dx = {kx:.3g}, is not > 0" if np.isfinite(kx) and kx <= 0
               else "the forces of Eq. (31a) overflow there")
        base, p = baseline(), self.params
        for k in KEYS:
            if k == "Tp" or getattr(p, k) == getattr(base, k):
                continue
            try:
                trial = Model(p.replace(**{k: getattr(base, k)})).static_deflection(phi)
            except ParameterError:
                continue
            if np.isfinite(trial):
                return ParameterError(k, getattr(p, k), f"gives no static balance of Eq. (31a) {where} (x = {x}: "
                                                        f"{why})")
        return ParameterError("params", "these parameters", f"give no static balance of Eq. (31a) {where} "
                                                            f"(x = {x}: {why})")

    @staticmethod
    def contact_state(x):
        """1: drive-side contact (x >= 1), 0: separated, -1: coast-side contact (x <= -1)."""
        x = np.asarray(x)
        return np.where(x >= 1.0, 1, np.where(x <= -1.0, -1, 0))


def jump_levels(model, n: int = 16) -> np.ndarray:
    """Switching levels across which the forces of the model jump (not just kink)."""
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    s = model.series(phi)
    out = []
    for c in model.levels:
        x = np.full(n, c)
        v = np.linspace(-2.0, 2.0, n)
        above = model.forces(s, x, v, model.flags(x))[0]
        below = model.forces(s, x, v, model.flags(np.nextafter(x, -np.inf)))[0]
        if np.max(np.abs(above - below)) > 1e-14:
            out.append(c)
    return np.array(out)
