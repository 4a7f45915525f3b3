"""Direct time integration of Eq. (31a) with step control and event location.

:class:`Integrator` keeps the whole integrator state (time, state, region,
step size), so a co-simulation step or a sweep continues where the last one
stopped at no extra cost; :func:`integrate` is the one-call form. Omega and
Tp may be constants or :class:`Profile` (piecewise linear in time); the mesh
phase is integrated (phi' = omega), so run-ups are exact.

The solver contract follows scipy's ``solve_ivp``: results carry ``success``,
``message``, ``status`` and work counters (``nfev``, ``naccept``, ``nreject``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import math

import numpy as np

from . import kernel as _kernel
from ..common.errors import ParameterError
from ..model.equation import Model, forces
from ..model.params import Params

_TWO_PI = 2.0 * math.pi

MESSAGES = {
    _kernel.OK: "reached the end of the interval",
    _kernel.STEP_TOO_SMALL: "required step size fell below the floating-point resolution",
    _kernel.NOT_FINITE: "the state or its error estimate became non-finite",
    _kernel.MAX_STEPS: "maximum number of steps reached",
}


@dataclass(frozen=True)
class Profile:
    """A quantity piecewise linear in time through the knots (t, values); constant outside."""

    t: tuple
    values: tuple

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.shape != v.shape:
            raise ParameterError("Profile", (self.t, self.values), "needs 1-D t and values of equal length >= 1")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ParameterError("Profile", (self.t, self.values), "must be finite")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("Profile.t", self.t, "must be strictly increasing")
        object.__setattr__(self, "t", tuple(t))
        object.__setattr__(self, "values", tuple(v))

    @classmethod
    def ramp(cls, t0, v0, t1, v1):
        return cls((t0, t1), (v0, v1))

    @classmethod
    def from_function(cls, fun: Callable, t0: float, t1: float, n: int = 2001):
        """Tabulate fun on n points (linear interpolation in between)."""
        t = np.linspace(t0, t1, n)
        return cls(tuple(t), tuple(float(fun(ti)) for ti in t))

    def __call__(self, t):
        return np.interp(t, self.t, self.values)


def _profile_arrays(value, name, lo=None):
    if isinstance(value, Profile):
        pt = np.array(value.t)
        pv = np.array(value.values)
    elif callable(value):
        raise ParameterError(name, value, "a function of time must be given as Profile "
                             "(e.g. Profile.from_function(f, t0, t1))")
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ParameterError(name, value, "must be a finite number or a Profile")
        pt = np.array([0.0])
        pv = np.array([float(value)])
    if not np.all(np.isfinite(pv)):
        raise ParameterError(name, value, "must be finite")
    if lo is not None and np.any(pv < lo):
        raise ParameterError(name, value, f"must be >= {lo}")
    return pt, pv


@dataclass
class AdvanceResult:
    """One call of :meth:`Integrator.advance`."""

    success: bool
    status: int
    message: str
    t: float
    t_eval: np.ndarray
    y_eval: np.ndarray          # (len(t_eval), 5): x, x', phi, int x, int x^2
    crossings: np.ndarray       # (k, 5): t, level index, direction, x', force jump
    extrema: np.ndarray         # (k, 2): t, x at x' = 0
    poincare: np.ndarray        # (k, 1 + ny): t, state at phi = phase_ref + 2 pi k
    mean: float                 # (1/T) int x dt over the interval
    rms_total: float
    rms: float                  # RMS of x - mean
    nfev: int = 0
    naccept: int = 0
    nreject: int = 0


class Integrator:
    """Event-located DOP853 for Eq. (31a) with persistent state.

    Parameters
    ----------
    params : Params or Model
    rtol, atol : tolerances on x and x' (and the variational matrix)
    max_step : largest step
    variational : also integrate the 2x2 variational matrix (Eq. 49-50, with saltation)
    """

    def __init__(self, params, rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf,
                 variational: bool = False, max_steps: int = 50_000_000):
        self.model = params if isinstance(params, Model) else Model(params)
        for name, v in (("rtol", rtol), ("atol", atol)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ParameterError(name, v, "must be a finite number > 0")
        if not (isinstance(max_step, (int, float)) and max_step > 0) or np.isnan(max_step):
            raise ParameterError("max_step", max_step, "must be > 0")
        self.rtol, self.atol, self.max_step = float(rtol), float(atol), float(max_step)
        self.max_steps = int(max_steps)
        self.variational = bool(variational)
        self.ny = _kernel.NY_BASE + (4 if variational else 0)
        self.y = np.zeros(self.ny)
        self.t = 0.0
        self.h = 0.0
        self.region = 0
        self.counters = np.zeros(3, dtype=np.int64)
        m = self.model
        self._consts = (m.mean, m.A, m.B, m.P, m.levels, m.region_flags)
        cap = 4096  # event buffers, reused; the kernel returns BUFFER_FULL and is called again
        self._cross_buf = np.zeros((cap, 5))
        self._ext_buf = np.zeros((cap, 2))
        self._pc_buf = np.zeros((cap, 1 + self.ny))
        self._no_eval = np.zeros(0)
        self._no_out = np.zeros((0, self.ny))
        self._no_ext = np.zeros((0, 2))
        self._no_pc = np.zeros((0, 1 + self.ny))
        self._k1, self._pw1, self._pT1 = np.zeros(1), np.zeros(1), np.zeros(1)

    # -- state ----------------------------------------------------------------------------
    def reset(self, t: float = 0.0, x: float | None = None, v: float = 0.0, phi: float = 0.0,
              omega: float = 0.0):
        """Start at (x, x', phi) at time t (x defaults to the static deflection)."""
        x = self.model.static_deflection() if x is None else x
        for name, val in (("t", t), ("x", x), ("v", v), ("phi", phi)):
            if not np.isfinite(val):
                raise ParameterError(name, val, "must be finite")
        self.t = float(t)
        self.y[:] = 0.0
        self.y[0], self.y[1], self.y[2] = x, v, phi
        if self.variational:
            self.y[5], self.y[8] = 1.0, 1.0
        self.h = 0.0
        self.region = self._start_region(float(x), float(v), float(phi), float(omega))

    def _start_region(self, x, v, phi, omega):
        m = self.model
        r = int(np.searchsorted(m.levels, x, side="right"))
        if r > 0 and x == m.levels[r - 1]:
            if v < 0.0:
                r -= 1
            elif v == 0.0:
                s = m.series(phi)
                f = m.region_flags[r]
                a = -forces(s, x, 0.0, *f, m.P, m.Tp)[0][0]
                if a < 0.0:
                    r -= 1
        return r

    def get_state(self) -> dict:
        """Everything needed to continue bit-identically (for FMU get/set state)."""
        return {"t": self.t, "y": self.y.tolist(), "h": self.h, "region": self.region,
                "counters": self.counters.tolist()}

    def set_state(self, st: dict):
        self.t = float(st["t"])
        self.y = np.array(st["y"], dtype=float)
        self.h = float(st["h"])
        self.region = int(st["region"])
        self.counters = np.array(st["counters"], dtype=np.int64)

    @property
    def x(self):
        return float(self.y[0])

    @property
    def v(self):
        return float(self.y[1])

    @property
    def phi(self):
        return float(self.y[2])

    @property
    def monodromy(self) -> np.ndarray:
        return self.y[5:9].reshape(2, 2).copy()

    # -- integration ------------------------------------------------------------------------
    def advance(self, t1: float, omega=1.0, Tp=None, t_eval=None, extrema: bool = False,
                poincare: bool = False, phase_ref: float = 0.0, wrap_phase: bool = True) -> AdvanceResult:
        """Integrate from the current time to t1.

        omega, Tp : constants or Profiles (Tp defaults to the model's).
        t_eval : sorted times in [t, t1] at which to report the state.
        extrema : log x at every x' = 0; poincare : log the state at phi = phase_ref (mod 2 pi).
        """
        if not math.isfinite(t1) or t1 < self.t:
            raise ParameterError("t1", t1, f"must be finite and >= the current time {self.t}")
        Tp = self.model.Tp if Tp is None else Tp
        if type(omega) is float and type(Tp) is float and math.isfinite(omega) and math.isfinite(Tp) \
                and omega >= 0.0:
            # constant inputs (co-simulation steps): no profile arrays to build
            self._pw1[0], self._pT1[0] = omega, Tp
            pt, pw, ptT, pT = self._k1, self._pw1, self._k1, self._pT1
        else:
            pt, pw = _profile_arrays(omega, "omega", lo=0.0)
            ptT, pT = _profile_arrays(Tp, "Tp")
        if pt.size > 1 or ptT.size > 1:  # one knot vector for both profiles
            knots = np.unique(np.concatenate((pt, ptT)))
            pw = np.interp(knots, pt, pw) if pt.size > 1 else np.full(knots.size, pw[0])
            pT = np.interp(knots, ptT, pT) if ptT.size > 1 else np.full(knots.size, pT[0])
        else:
            knots = pt
        te = self._no_eval if t_eval is None else np.asarray(t_eval, dtype=float)
        if te.size and (np.any(np.diff(te) < 0) or te[0] < self.t or te[-1] > t1):
            raise ParameterError("t_eval", "...", "must be sorted and inside [t, t1]")
        if wrap_phase and not 0.0 <= self.y[2] < _TWO_PI:
            self.y[2] = self.y[2] % _TWO_PI
        self.y[3] = self.y[4] = 0.0
        t_start = self.t
        out = np.zeros((te.size, self.ny)) if te.size else self._no_out
        cross, ext, pc = [], [], []
        c0 = self.counters.tolist()
        n_done = 0
        el = self._ext_buf if extrema else self._no_ext
        pl = self._pc_buf if poincare else self._no_pc
        while True:
            st, t, h, reg, n_out, n_c, n_e, n_p = _kernel.integrate_kernel(
                *self._consts, knots, pw, pT, self.y, self.t, float(t1), self.h, self.region,
                self.rtol, self.atol, self.max_step, self.max_steps, te[n_done:], out[n_done:],
                self._cross_buf, el, pl, float(phase_ref), self.counters)
            self.t, self.h, self.region = float(t), float(h), int(reg)
            n_done += n_out
            cross.append(self._cross_buf[:n_c].copy())
            ext.append(el[:n_e].copy())
            pc.append(pl[:n_p].copy())
            if st != _kernel.BUFFER_FULL:
                break
        T = self.t - t_start
        if T > 0:
            mean = float(self.y[3]) / T
            ms = float(self.y[4]) / T
            rms = math.sqrt(max(ms - mean * mean, 0.0))
            rms_total = math.sqrt(max(ms, 0.0))
        else:
            mean = rms = rms_total = float("nan")
        c1 = self.counters.tolist()
        dc = [c1[i] - c0[i] for i in range(3)]
        return AdvanceResult(st == _kernel.OK, int(st), MESSAGES[st], self.t, te[:n_done], out[:n_done, :5],
                             cross[0] if len(cross) == 1 else np.concatenate(cross),
                             np.concatenate(ext) if extrema else self._no_ext,
                             np.concatenate(pc) if poincare else self._no_pc,
                             float(mean), rms_total, rms, int(dc[0]), int(dc[1]), int(dc[2]))


def integrate(params, x0, v0, t_span, omega=1.0, Tp=None, phi0: float = 0.0, t_eval=None,
              rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf,
              extrema: bool = False, poincare: bool = False, variational: bool = False) -> AdvanceResult:
    """Integrate Eq. (31a) from (x0, v0, phi0) over t_span = (t0, t1)."""
    integ = Integrator(params, rtol=rtol, atol=atol, max_step=max_step, variational=variational)
    t0, t1 = t_span
    w0 = omega if not isinstance(omega, Profile) else omega(t0)
    integ.reset(t0, x0, v0, phi0, float(w0))
    res = integ.advance(t1, omega, Tp, t_eval=t_eval, extrema=extrema, poincare=poincare, phase_ref=phi0,
                        wrap_phase=False)
    res.integrator = integ
    return res
