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
from ..common import checks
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
    """A quantity piecewise linear in time through knots; constant outside them.

    Used for the mesh frequency ``omega`` and the torque ``Tp`` of :func:`hbm_core.integrate` and
    :meth:`hbm_core.Integrator.advance`: a run-up is a Profile of omega, and the mesh phase is integrated from
    it (phi' = omega), so its phase is exact.

    Parameters
    ----------
    t : sequence of float
        Knot times (dimensionless time, units of 1/omega_n), strictly increasing, at least one.
    values : sequence of float
        The quantity at the knots (same length as ``t``), finite.

    Raises
    ------
    ParameterError
        If the knots are not 1-D, not of equal length, not finite or not increasing.

    Examples
    --------
    >>> from hbm_core import Profile
    >>> run_up = Profile((0.0, 100.0), (0.4, 0.9))
    >>> float(run_up(50.0)), float(run_up(200.0))
    (0.65, 0.9)
    """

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
        object.__setattr__(self, "t", tuple(t.tolist()))
        object.__setattr__(self, "values", tuple(v.tolist()))

    @classmethod
    def ramp(cls, t0, v0, t1, v1):
        """A linear ramp from ``v0`` at time ``t0`` to ``v1`` at ``t1`` (constant before and after).

        Parameters
        ----------
        t0, t1 : float
            Start and end of the ramp (dimensionless time), ``t0 < t1``.
        v0, v1 : float
            The values there (e.g. the dimensionless mesh frequency omega).

        Returns
        -------
        Profile

        Raises
        ------
        ParameterError
            If ``t0 >= t1`` or a value is not finite.

        Examples
        --------
        >>> from hbm_core import Profile
        >>> r = Profile.ramp(0, 0.4, 500, 0.9)
        >>> r.t, r.values
        ((0.0, 500.0), (0.4, 0.9))
        """
        return cls((t0, t1), (v0, v1))

    @classmethod
    def from_function(cls, fun: Callable, t0: float, t1: float, n: int = 2001):
        """Tabulate ``fun`` on ``n`` equidistant points of [t0, t1] (linear in between).

        Parameters
        ----------
        fun : callable
            ``fun(t) -> float``.
        t0, t1 : float
            The interval (dimensionless time), ``t0 < t1``.
        n : int, optional
            Number of knots, >= 2.

        Returns
        -------
        Profile

        Raises
        ------
        ParameterError
            If the interval or ``n`` is invalid, or ``fun`` gives a non-finite value.

        Examples
        --------
        >>> import math
        >>> from hbm_core import Profile
        >>> pr = Profile.from_function(lambda t: 0.6 + 0.1 * math.sin(t), 0.0, 10.0, n=101)
        >>> len(pr.t)
        101
        """
        t0, t1 = checks.real("t0", t0), checks.real("t1", t1)
        n = checks.integer("n", n, 2, 10_000_000)
        if not t0 < t1:
            raise ParameterError("t1", t1, f"must be > t0 = {t0:g}")
        if not callable(fun):
            raise ParameterError("fun", type(fun).__name__, "must be a function of time")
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


@dataclass(slots=True)
class AdvanceResult:
    """The result of :func:`integrate` or of one :meth:`hbm_core.Integrator.advance` call.

    As scipy's ``solve_ivp`` result: ``t`` holds the output times and ``y`` the states in scipy's
    orientation, one row per state variable (``y[0]`` is x at the times ``t``). Everything is
    dimensionless: x in half backlashes b, time in 1/omega_n, phi in radians.

    Attributes
    ----------
    success : bool
        True if the end time was reached.
    status : int
        0 reached the end; otherwise the reason of the stop (see ``message``).
    message : str
        Why the integration stopped, in words.
    t_final : float
        The time reached (the end of the interval on success).
    t_eval : ndarray, shape (n,)
        The output times asked for (``t_eval`` of the call) that were reached.
    y_eval : ndarray, shape (n, 5)
        The state at ``t_eval``, **one row per time** (the transpose of scipy's ``sol.y``); columns:
        x, x' (dx/dt), the mesh phase phi (rad), and the running integrals of x and x^2 from the start
        of the call. The accessors ``t``, ``x``, ``v`` and ``y`` give them in scipy's orientation.
    crossings : ndarray, shape (k, 5)
        Every located crossing of a switching level of Eq. (31a) (contact loss and impacts at
        x = +-1, the switches at ``x_switch``, ``x_switch_g``): time, level index, direction (+1
        upwards), x' there, jump of the restoring force.
    extrema : ndarray, shape (k, 2)
        Time and x at every x' = 0 (with ``extrema=True``; else empty).
    poincare : ndarray, shape (k, 1 + ny)
        Time and state at every phi = phase_ref + 2 pi k (with ``poincare=True``; else empty).
    mean : float
        Mean of x over the interval, (1/T) int x dt.
    rms_total : float
        RMS of x over the interval.
    rms : float
        RMS of x - mean (the dynamic part).
    nfev, naccept, nreject : int
        Right-hand-side evaluations, accepted and rejected steps.
    integrator : Integrator or None
        From :func:`integrate`: the integrator, at the end state (its ``x``, ``v``, ``y``); None from
        :meth:`hbm_core.Integrator.advance` (the caller holds it).

    Examples
    --------
    >>> import hbm_core as hc
    >>> r = hc.integrate(hc.baseline(), 1.0, 0.0, (0, 20), omega=0.6, t_eval=[5, 10, 15])
    >>> r.success, r.t.shape, r.y.shape, r.y_eval.shape
    (True, (3,), (5, 3), (3, 5))
    >>> bool((r.x == r.y_eval[:, 0]).all())
    True
    """

    success: bool
    status: int
    message: str
    t_final: float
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
    integrator: "Integrator | None" = field(default=None, repr=False, compare=False)

    @property
    def t(self) -> np.ndarray:
        """The output times, shape (n,) (scipy's ``sol.t``); the same array as ``t_eval``."""
        return self.t_eval

    @property
    def y(self) -> np.ndarray:
        """The states at ``t``, shape (5, n), scipy's orientation: rows x, x', phi, int x, int x^2."""
        return self.y_eval.T

    @property
    def x(self) -> np.ndarray:
        """The displacement x at ``t`` (half backlashes), shape (n,)."""
        return self.y_eval[:, 0]

    @property
    def v(self) -> np.ndarray:
        """The velocity x' at ``t`` (b omega_n), shape (n,)."""
        return self.y_eval[:, 1]


class Integrator:
    """Event-located DOP853 for Eq. (31a) with persistent state.

    The integrator keeps time, state, contact region and step size between calls, so that a
    co-simulation step or a sweep continues where the last call stopped.

    Parameters
    ----------
    params : Params or Model
        The gear pair.
    rtol, atol : float, optional
        Relative and absolute tolerances on x and x' (and the variational matrix), > 0.
    max_step : float, optional
        Largest step (dimensionless time), > 0.
    variational : bool, optional
        Also integrate the 2x2 variational matrix (Eqs. 49-50, with saltation at the switching levels):
        :attr:`hbm_core.Integrator.monodromy` after one period.
    max_steps : int, optional
        Largest number of steps per :meth:`hbm_core.Integrator.advance` call.

    Raises
    ------
    ParameterError
        If a parameter or tolerance is invalid.

    Examples
    --------
    >>> import hbm_core as hc
    >>> it = hc.Integrator(hc.baseline())
    >>> it.reset(0.0, x=1.0, v=0.0)
    >>> r = it.advance(10.0, omega=0.6)
    >>> r.success, it.t
    (True, 10.0)
    """

    def __init__(self, params, rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf,
                 variational: bool = False, max_steps: int = 50_000_000):
        self.model = params if isinstance(params, Model) else Model(params)
        if isinstance(max_steps, float) and max_steps == float("inf"):
            max_steps = 2**62
        max_steps = checks.integer("max_steps", max_steps, 1)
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
        """Start at (x, x', phi) at time t.

        Parameters
        ----------
        t : float, optional
            Start time (dimensionless).
        x : float, optional
            Displacement (half backlashes); default: the static deflection under the mean torque.
        v : float, optional
            Velocity x'.
        phi : float, optional
            Mesh phase (rad).
        omega : float, optional
            The mesh frequency at the start (decides the contact region when x lies on a switching level).

        Raises
        ------
        ParameterError
            If a value is not a finite real number.

        Examples
        --------
        >>> import hbm_core as hc
        >>> it = hc.Integrator(hc.baseline())
        >>> it.reset(x=1.2, v=0.0)
        >>> it.x, it.v, it.phi
        (1.2, 0.0, 0.0)
        """
        x = self.model.static_deflection() if x is None else x
        t, x, v = checks.real("t", t), checks.real("x", x), checks.real("v", v)
        phi, omega = checks.real("phi", phi), checks.real("omega", omega)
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
        """Everything needed to continue bit-identically (the FMU's get/set state).

        Returns
        -------
        dict
            ``t``, ``y`` (the state vector), ``h`` (the next step size), ``region`` (contact region),
            ``counters``; plain Python values (JSON-serialisable).

        Examples
        --------
        >>> import hbm_core as hc
        >>> it = hc.Integrator(hc.baseline())
        >>> it.reset(x=1.0)
        >>> sorted(it.get_state())
        ['counters', 'h', 'region', 't', 'y']
        """
        return {"t": self.t, "y": self.y.tolist(), "h": self.h, "region": self.region,
                "counters": self.counters.tolist()}

    def set_state(self, st: dict):
        """Restore a state saved by :meth:`get_state`; the integration then continues bit-identically.

        Parameters
        ----------
        st : dict
            As returned by :meth:`get_state` (of an integrator with the same ``variational`` setting).

        Raises
        ------
        ParameterError
            If ``st`` lacks a key or its state vector has the wrong length.

        Examples
        --------
        >>> import hbm_core as hc
        >>> it = hc.Integrator(hc.baseline())
        >>> it.reset(x=1.0)
        >>> saved = it.get_state()
        >>> a = it.advance(5.0, omega=0.6).t_final, it.x
        >>> it.set_state(saved)
        >>> b = it.advance(5.0, omega=0.6).t_final, it.x
        >>> a == b
        True
        """
        if not isinstance(st, dict) or not {"t", "y", "h", "region", "counters"} <= set(st):
            raise ParameterError("state", type(st).__name__, "must be a dict from Integrator.get_state()")
        if len(st["y"]) != self.ny:
            raise ParameterError("state['y']", len(st["y"]), f"must have {self.ny} entries (variational="
                                 f"{self.variational})")
        self.t = float(st["t"])
        self.y = np.array(st["y"], dtype=float)
        self.h = float(st["h"])
        self.region = int(st["region"])
        self.counters = np.array(st["counters"], dtype=np.int64)

    @property
    def x(self) -> float:
        """The current displacement x (half backlashes)."""
        return float(self.y[0])

    @property
    def v(self) -> float:
        """The current velocity x' (b omega_n)."""
        return float(self.y[1])

    @property
    def phi(self) -> float:
        """The current mesh phase phi (rad; wrapped into [0, 2 pi) at the start of each call)."""
        return float(self.y[2])

    @property
    def monodromy(self) -> np.ndarray:
        """The 2x2 variational matrix d(x, x')/d(x0, x0') since :meth:`reset` (``variational=True``):
        after one period, the monodromy matrix, whose eigenvalues are the Floquet multipliers."""
        return self.y[5:9].reshape(2, 2).copy()

    # -- integration ------------------------------------------------------------------------
    def advance(self, t1: float, omega=1.0, Tp=None, t_eval=None, extrema: bool = False,
                poincare: bool = False, phase_ref: float = 0.0, wrap_phase: bool = True) -> AdvanceResult:
        """Integrate from the current time to ``t1``.

        Parameters
        ----------
        t1 : float
            End time (dimensionless), >= the current time.
        omega : float or Profile, optional
            Dimensionless mesh frequency (units of omega_n), >= 0.
        Tp : float or Profile, optional
            Dimensionless pinion torque; default the parameter set's.
        t_eval : array_like, optional
            Sorted times in [t, t1] at which to report the state.
        extrema : bool, optional
            Log x at every x' = 0 (``AdvanceResult.extrema``).
        poincare : bool, optional
            Log the state at every phi = phase_ref (mod 2 pi) (``AdvanceResult.poincare``).
        phase_ref : float, optional
            The Poincare section's phase (rad).
        wrap_phase : bool, optional
            Wrap phi into [0, 2 pi) before integrating.

        Returns
        -------
        AdvanceResult

        Raises
        ------
        ParameterError
            If ``t1`` is before the current time, ``omega`` or ``Tp`` invalid, or ``t_eval`` outside
            [t, t1] or unsorted.

        Examples
        --------
        >>> import hbm_core as hc
        >>> it = hc.Integrator(hc.baseline())
        >>> it.reset(x=1.0)
        >>> r = it.advance(30.0, omega=0.6, t_eval=[10.0, 20.0, 30.0], extrema=True)
        >>> r.x.shape, r.extrema.shape[1]
        ((3,), 2)
        """
        t1 = checks.real("t1", t1)
        if t1 < self.t:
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
        te = self._no_eval if t_eval is None else _times("t_eval", t_eval)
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


def _times(name, value) -> np.ndarray:
    """A 1-D array of finite times (a ParameterError naming ``name`` otherwise)."""
    try:
        te = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, value, "must be a sequence of finite times") from None
    if te.ndim != 1 or not np.all(np.isfinite(te)):
        raise ParameterError(name, value, "must be a 1-D sequence of finite times")
    return te


def _span(t_span):
    if isinstance(t_span, (str, bytes)) or not hasattr(t_span, "__len__") or len(t_span) != 2:
        raise ParameterError("t_span", t_span, "must be a pair (t0, t1) of finite times with t0 <= t1")
    t0, t1 = checks.real("t_span[0]", t_span[0]), checks.real("t_span[1]", t_span[1])
    if t1 < t0:
        raise ParameterError("t_span", t_span, "must be a pair (t0, t1) of finite times with t0 <= t1")
    return t0, t1


def integrate(params, x0, v0, t_span, omega=1.0, Tp=None, phi0: float = 0.0, t_eval=None,
              rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf,
              extrema: bool = False, poincare: bool = False, variational: bool = False) -> AdvanceResult:
    """Integrate Eq. (31a) from (x0, v0, phi0) over ``t_span``, with event location.

    The one-call form of :class:`Integrator`: an embedded Runge-Kutta 8(5,3) (DOP853) whose steps end
    exactly on the contact/separation surfaces of Eq. (31a) (the events are located, not stepped over),
    so the solution is accurate to the tolerance across impacts. Everything is dimensionless
    (displacement in half backlashes b, time in 1/omega_n, frequency in omega_n).

    Parameters
    ----------
    params : Params or Model
        The gear pair.
    x0 : float
        Initial displacement x~ (half backlashes; the static deflection of the baseline is about 1.18).
    v0 : float
        Initial velocity x~'.
    t_span : tuple of float
        ``(t0, t1)``, the interval, ``t0 <= t1``.
    omega : float or Profile, optional
        Dimensionless mesh frequency, >= 0; a :class:`Profile` for a run-up (the phase is integrated).
    Tp : float or Profile, optional
        Dimensionless pinion torque T~p; default the parameter set's.
    phi0 : float, optional
        Initial mesh phase (rad); also the phase of the Poincare section.
    t_eval : array_like, optional
        Sorted times in ``t_span`` at which to store the state (``AdvanceResult.t``, ``.x``, ...).
    rtol, atol : float, optional
        Relative and absolute tolerances, > 0.
    max_step : float, optional
        Largest step, > 0.
    extrema : bool, optional
        Log x at every x' = 0.
    poincare : bool, optional
        Log the state once per mesh period (phi = phi0 mod 2 pi).
    variational : bool, optional
        Also integrate the variational matrix (the integrator is kept in the result's ``integrator``).

    Returns
    -------
    AdvanceResult
        ``success``, ``message``, the output ``t``, ``x``, ``v`` (and ``y_eval``, one row per time),
        the located crossings, extrema and Poincare samples, mean and RMS over the interval, and the work.

    Raises
    ------
    ParameterError
        For a parameter of the wrong type or shape, NaN or out of range (``x0``, ``v0``, ``t_span``,
        ``omega``, ``Tp``, ``t_eval``, tolerances).

    See Also
    --------
    Integrator : the same with persistent state (continue, co-simulate).
    sweep : steady states over a list of frequencies.

    Examples
    --------
    A run-up through the primary resonance, the state stored at three times:

    >>> import hbm_core as hc
    >>> p = hc.baseline()
    >>> r = hc.integrate(p, x0=1.175, v0=0.0, t_span=(0, 500), omega=hc.Profile.ramp(0, 0.4, 500, 0.9),
    ...                  t_eval=[100, 200, 300])
    >>> r.success, r.t.tolist(), r.x.shape
    (True, [100.0, 200.0, 300.0], (3,))

    Bad input is a :class:`ParameterError` naming the parameter:

    >>> hc.integrate(p, 1.1, 0, 100)
    Traceback (most recent call last):
    ...
    hbm_core.ParameterError: t_span = 100 is invalid: must be a pair (t0, t1) of finite times with t0 <= t1
    """
    integ = Integrator(params, rtol=rtol, atol=atol, max_step=max_step, variational=variational)
    x0, v0, phi0 = checks.real("x0", x0), checks.real("v0", v0), checks.real("phi0", phi0)
    t0, t1 = _span(t_span)
    for name, flag in (("extrema", extrema), ("poincare", poincare), ("variational", variational)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ParameterError(name, flag, "must be True or False")
    _profile_arrays(omega, "omega", lo=0.0)
    if Tp is not None:
        _profile_arrays(Tp, "Tp")
    if t_eval is not None:
        _times("t_eval", t_eval)
    w0 = omega if not isinstance(omega, Profile) else omega(t0)
    integ.reset(t0, x0, v0, phi0, float(w0))
    res = integ.advance(t1, omega, Tp, t_eval=t_eval, extrema=extrema, poincare=poincare, phase_ref=phi0,
                        wrap_phase=False)
    res.integrator = integ
    return res
