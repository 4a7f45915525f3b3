"""Co-simulation stepping of Eq. (31a): what the FMU does, without FMI.

Time, frequency and torque are dimensionless unless physical ``scales`` are
given; then the co-simulation time is in s, the frequency input in rad/s (the
mesh frequency, or a shaft speed times ``speed_ratio``, e.g. the pinion speed
times its tooth count), the torque in N m (``physical_io=False`` keeps them
dimensionless), and the physical outputs are set: x and DTE in m, v in m/s,
mesh force in N, and the mesh torques on pinion and gear in N m (the mesh force
times the rotation radii lambda_pd1 lambda~_p(x), lambda_gd1 lambda~_g(x) of
Eqs. 1a-b and 31l-m, from model.py).
Inputs are held constant over a communication step (FMI 2 co-simulation
semantics); the mesh phase is integrated, so frequency ramps are exact in phase.

One communication step is :func:`step_core`, compiled (numba) with the
integrator kernel: it checks the step, integrates, counts impacts and rolls
back on failure, on a flat state vector. :meth:`GearPairCoSim.step` calls it
from Python; :func:`native_functions` compiles the same function (and the
output evaluation :func:`output_core`) as C entry points that the FMU's binary
calls without Python on every step (``fmu_src/binding.c``).
"""

from __future__ import annotations

import math

import numpy as np

from hbm_core.timedomain import kernel
from hbm_core.common import checks
from hbm_core.common.jit import HAVE_NUMBA, jit
from hbm_core.common.errors import ParameterError
from hbm_core.frf.initial import NoStableSolution, nearest_stable_start, start_state
from hbm_core.model.equation import E, E_PHI, Model, series_into_jit, mesh_force, rotation_radii
from hbm_core.model.physical import Scales
from hbm_core.timedomain.integrator import Integrator, MESSAGES

if HAVE_NUMBA:
    from numba import carray

#: the longest communication step, in dimensionless time (a few seconds of integration: ~1.6e5 mesh
#: periods at omega = 1); a longer one is refused instead of blocking the host for hours
MAX_STEP_SPAN = 1.0e6
#: integrator steps per communication step (all of its event-buffer refills together)
MAX_STEPS_PER_STEP = 2_000_000

# ---- slots of the state vector ``st`` (float64) -----------------------------------------------------
(T, H, REGION, T0, TSCALE, IW, IT, WDIV, TDIV, IMPACTS, RTOL, ATOL, MAXSTEP, MAXSTEPS, LEV_PLUS, LEV_MINUS,
 STARTED, EVENTS, MAXSPAN, KSTATUS, KT, PHYSICAL, LENGTH, FORCE, OMEGA_N, LAMP, LAMG,
 # coupling = flanges (FlangeCoSim): the rigid body's mesh frequency omega~ and unwrapped mesh phase (now and at
 # the start), kappa of d omega~ / dt~ = kappa (T~p - T~gp), the torque scale and n times it, the gear torque's
 # input slot and the slot of Model.P that set_torque_unbalance writes
 FL_OMEGA, FL_PHI, FL_PHI0, FL_KAPPA, FL_TQ, FL_NTQ, IT2, FL_DTG,
 # and for the shafts' angles and speeds (TwoFlanges.shafts): eps / (1 + sigma), omega_n / z_p, z_p, n, sigma
 FL_Q, FL_WZ, FL_ZP, FL_N, FL_SIGMA) = range(40)
N_ST = 40

# ---- step codes: 0 done; > 0 done with events (bits, each reported once); < 0 not done, state unchanged
#: EV_LONG_STEP: a step longer than one mesh period 2 pi / omega~ (the outputs are sampled below the mesh
#: frequency); reported with physical I/O only
EV_FIRST_IMPACT, EV_COAST_CONTACT, EV_LONG_STEP = 1, 2, 4
NOT_STARTED, BAD_STEP, BAD_TIME, TOO_LONG, BAD_INPUT, NEG_FREQ, FAILED = -1, -2, -3, -4, -5, -6, -7
#: shortest communication step, relative to max(1, |t|) in dimensionless time: the integrator cannot resolve
#: less (its own step must stay above the floating-point resolution of t: h = 1e-15 at t = 1 and
#: h = 5e-324 at t = 0 failed as "required step size fell below the floating-point resolution")
MIN_STEP_SPAN = 1e-12

# ---- output kinds (output_core): dimensionless, then physical (0 without scales)
X, V, PHASE, TIME, DTE, FORCE_OUT, DTE_M, FORCE_N, X_M, V_MS, TORQUE_P, TORQUE_G = range(12)
PHYSICAL_KINDS = (DTE_M, FORCE_N, X_M, V_MS, TORQUE_P, TORQUE_G)
INT_CONTACT, INT_IMPACTS = 50, 51
INPUT_BASE = 100   # kind INPUT_BASE + i: the input slot i

_TWO_PI = 2.0 * math.pi
_mesh_force = jit(mesh_force)


@jit
def step_core(st, inp, y, cross, counters, work, knots, pw, pT, no_eval, no_out, no_ext, no_pc, mean, A, B, P,
              levels, rflags, t, h):
    """Advance from FMU time t to t + h with the inputs inp[st[IW]], inp[st[IT]] held (FMU units).

    Returns 0, or event bits (> 0) reported once each, or a negative code with the state unchanged
    (the reason is read from the code and st[KSTATUS], st[KT]). work (>= ny + 3 floats, the rollback
    copy), the one-knot profile arrays knots, pw, pT and the empty output buffers are the caller's, so
    that a step allocates nothing here.
    """
    if st[STARTED] == 0.0:
        return NOT_STARTED
    if not (h > 0.0 and h < np.inf):
        return BAD_STEP
    t_now = st[T]
    if h * st[TSCALE] < MIN_STEP_SPAN * max(1.0, abs(t_now)):
        return BAD_STEP
    t_req = (t - st[T0]) * st[TSCALE]
    if not abs(t_req - t_now) <= 1e-9 * max(1.0, abs(t_now)) * 10:  # "not <=": a NaN time is refused too
        return BAD_TIME
    if h * st[TSCALE] > st[MAXSPAN]:
        return TOO_LONG
    w = inp[int(st[IW])] / st[WDIV]
    Tq = inp[int(st[IT])] / st[TDIV]
    if not (np.isfinite(w) and np.isfinite(Tq)):
        return BAD_INPUT
    if w < 0.0:
        return NEG_FREQ
    t1 = (t + h - st[T0]) * st[TSCALE]
    ny = y.shape[0]
    for i in range(ny):
        work[i] = y[i]
    for i in range(3):
        work[ny + i] = counters[i]
    h_save, reg_save = st[H], st[REGION]
    knots[0] = 0.0
    pw[0] = w
    pT[0] = Tq
    if not 0.0 <= y[2] < _TWO_PI:  # the phase is kept in [0, 2 pi), as Integrator.advance does
        y[2] = y[2] % _TWO_PI
    y[3] = 0.0
    y[4] = 0.0
    ip, im = st[LEV_PLUS], st[LEV_MINUS]
    n_imp = 0
    steps_left = int(st[MAXSTEPS])
    tk = t_now
    while True:
        done0 = counters[1] + counters[2]
        status, tk, hk, reg, n_out, n_c, n_e, n_p = kernel.integrate_kernel(
            mean, A, B, P, levels, rflags, knots, pw, pT, y, tk, t1, st[H], int(st[REGION]), st[RTOL],
            st[ATOL], st[MAXSTEP], steps_left, no_eval, no_out, cross, no_ext, no_pc, 0.0, counters)
        st[H] = hk
        st[REGION] = reg
        for k in range(n_c):  # impacts: entries into contact on either flank
            if (cross[k, 1] == ip and cross[k, 2] > 0.0) or (cross[k, 1] == im and cross[k, 2] < 0.0):
                n_imp += 1
        steps_left -= counters[1] + counters[2] - done0
        if status != kernel.BUFFER_FULL or steps_left <= 0:
            break
    if status == kernel.BUFFER_FULL:
        status = kernel.MAX_STEPS
    if status != kernel.OK:
        for i in range(ny):
            y[i] = work[i]
        for i in range(3):
            counters[i] = np.int64(work[ny + i])
        st[H] = h_save
        st[REGION] = reg_save
        st[KSTATUS] = status
        st[KT] = tk
        return FAILED
    st[T] = tk
    st[IMPACTS] += n_imp
    ev = int(st[EVENTS])
    new = 0
    if n_imp > 0 and not (ev & EV_FIRST_IMPACT):
        new |= EV_FIRST_IMPACT
    if y[0] <= -1.0 and not (ev & EV_COAST_CONTACT):
        new |= EV_COAST_CONTACT
    if w * h * st[TSCALE] > _TWO_PI and not (ev & EV_LONG_STEP):   # (set at start in dimensionless I/O)
        new |= EV_LONG_STEP
    st[EVENTS] = ev | new
    return new


@jit
def output_core(kind, st, inp, y, mean, A, B, P, rflags):
    """The output ``kind`` at the current state (see the kind constants)."""
    if kind == X:
        return y[0]
    if kind == V:
        return y[1]
    if kind == PHASE:
        return np.mod(y[2], _TWO_PI)
    if kind == TIME:
        return st[T]
    if kind >= INPUT_BASE:
        return inp[kind - INPUT_BASE]
    if kind >= DTE_M and st[PHYSICAL] == 0.0:
        return 0.0
    if kind == X_M:
        return y[0] * st[LENGTH]
    if kind == V_MS:
        return y[1] * st[LENGTH] * st[OMEGA_N]
    phi = np.empty(1)
    phi[0] = y[2]
    s = series_into_jit(np.empty((mean.shape[0], 1)), mean, A, B, phi)
    if kind == DTE or kind == DTE_M:
        d = y[0] + s[E, 0]
        return d * st[LENGTH] if kind == DTE_M else d
    r = int(st[REGION])
    f = _mesh_force(s[:, 0], y[0], y[1], rflags[r, 0], rflags[r, 1], rflags[r, 2], P)
    if kind == FORCE_OUT:
        return f
    if kind == FORCE_N:
        return f * st[FORCE]
    lam_p, lam_g = rotation_radii(s[:, 0], rflags[r, 2], P)   # Eqs. (31l-m): torques lambda W (Eqs. 1a-b)
    return f * st[FORCE] * (st[LAMP] * lam_p if kind == TORQUE_P else st[LAMG] * lam_g)


#: the integrator tolerances the co-simulation accepts: RTOL_MIN <= rtol <= RTOL_MAX, ATOL_MIN <= atol <= ATOL_MAX.
#: ATOL_MIN: a state component at 0 (v at rest) is held to atol alone; measured, atol = 1e-200 and below
#: fails at t = 0 ("required step size fell below the floating-point resolution"), 1e-150 works; 1e-100
#: keeps a wide margin (rest and HBM starts, rtol 1e-14 ... 1e-8).
RTOL_MIN, RTOL_MAX, ATOL_MIN, ATOL_MAX = 1e-14, 0.1, 1e-100, 0.1


#: what init = "hbm" does where no stable period-one orbit exists (GearPairCoSim.start)
FALLBACKS = ("error", "rest", "nearest")


def validate_tolerances(rtol, atol):
    """The integrator tolerances the co-simulation accepts (ParameterError otherwise): an rtol below
    1e-14 cannot be met in double precision, one above 0.1 is no longer an integration."""
    checks.real("rtol", rtol, RTOL_MIN, RTOL_MAX)
    checks.real("atol", atol, ATOL_MIN, ATOL_MAX)


class GearPairCoSim:
    def __init__(self, params, scales: Scales | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                 max_step: float = math.inf, max_steps_per_step: int = MAX_STEPS_PER_STEP, inputs=None,
                 input_slots=(0, 1), physical_io: bool | None = None, speed_ratio: float = 1.0,
                 frequency_name: str = "mesh frequency", mesh=None):
        """inputs: float64 array holding the frequency and torque inputs at ``input_slots`` (FMU units);
        the FMU's slave passes its own, so the native entry points read what the host set.
        ``physical_io`` (default: scales given): time in s, frequency input in rad/s, torque in N m;
        with scales but physical_io False, time and inputs stay dimensionless and the physical outputs
        are still set. The frequency input times ``speed_ratio`` is the mesh frequency (1 for the mesh
        frequency itself, the tooth count for a shaft speed); ``frequency_name`` names it in messages.
        ``mesh``: a hbm_core.model.meshfollow.MeshFollower (mesh data at several torques; physical I/O): the
        mesh follows the torque input, held over a step like the input, clamped to the end table outside
        the data's torques (``mesh_outside``: the first (time, torque, side) there); ``params`` must be
        its ``params()``. Such a simulation steps in Python (no native entry points)."""
        validate_tolerances(rtol, atol)
        self.model = Model(params)
        self.params = params
        self.scales = scales
        self.physical_io = bool(scales is not None if physical_io is None else physical_io)
        if self.physical_io and scales is None:
            raise ParameterError("scales", None, "are needed for physical inputs and time")
        if scales is not None:
            for name in ("omega_n", "length"):
                v = getattr(scales, name)
                if not (math.isfinite(v) and v > 0):
                    raise ParameterError(name if name != "length" else "b", v, "must be > 0 for physical units")
        checks.real("speed_ratio", speed_ratio, 0.0, lo_open=True)
        self.frequency_name = frequency_name
        self._integ = Integrator(self.model, rtol=rtol, atol=atol, max_step=max_step, max_steps=max_steps_per_step)
        m, it = self.model, self._integ
        self._consts = (m.mean, m.A, m.B, m.P, m.levels, m.region_flags)
        # the step's rollback copy, one-knot input profiles and empty output buffers, allocated once
        self._bufs = (np.zeros(it.ny + 3), np.zeros(1), np.zeros(1), np.zeros(1), it._no_eval, it._no_out,
                      it._no_ext, it._no_pc)
        lv = list(m.levels)
        self.inputs = np.zeros(2) if inputs is None else inputs
        st = np.zeros(N_ST)
        st[TSCALE] = scales.omega_n if self.physical_io else 1.0
        st[IW], st[IT] = input_slots
        st[WDIV] = scales.omega_n / speed_ratio if self.physical_io else 1.0
        st[TDIV] = 1.0
        st[RTOL], st[ATOL], st[MAXSTEP], st[MAXSTEPS] = self._integ.rtol, self._integ.atol, self._integ.max_step, \
            self._integ.max_steps
        st[LEV_PLUS], st[LEV_MINUS] = lv.index(1.0), lv.index(-1.0)
        st[MAXSPAN] = MAX_STEP_SPAN
        if scales:
            st[PHYSICAL], st[LENGTH], st[FORCE], st[OMEGA_N] = 1.0, scales.length, scales.force, scales.omega_n
            st[LAMP], st[LAMG] = scales.lambda_pd1, scales.lambda_gd1
        self.st = st
        self.start_info = None
        self.last_code = 0
        self.mesh = mesh
        self.mesh_outside = None
        if mesh is not None and not self.physical_io:
            raise ParameterError("mesh", "several torques", "needs physical I/O (the torque input in N m)")

    def follow_torque(self, T, t=None):
        """The mesh at the torque input T [N m] (mesh data at several torques), if T changed: the library's
        rule (MeshFollower.apply, GearPair.at_torque's interpolation); outside the data's torques the end
        table's mesh, and the first such torque is kept in ``mesh_outside``."""
        m = self.mesh
        if m is None or T == m.T or not math.isfinite(T):
            return
        side = m.apply(self.model, T)
        if side and self.mesh_outside is None:
            self.mesh_outside = (self.fmu_time() if t is None else float(t), float(T), side)

    # -- units --------------------------------------------------------------------------------
    def dimless_time(self, t):
        return (t - self.t0) * float(self.st[TSCALE])

    def dimless_omega(self, w):
        """The dimensionless mesh frequency for a value of the frequency input."""
        return w / float(self.st[WDIV])

    def dimless_torque(self, T):
        if not self.physical_io:
            return T
        if not (math.isfinite(self.scales.torque) and self.scales.torque > 0):
            raise ParameterError("torque scale", self.scales.torque,
                                 "physical torque input needs I_p and lambda_pd1 (or a [physical] table)")
        return T / self.scales.torque

    @property
    def t0(self):
        return float(self.st[T0])

    @property
    def started(self):
        return bool(self.st[STARTED])

    @property
    def impacts(self):
        return int(self.st[IMPACTS])

    @property
    def t(self):
        """Dimensionless time since the start."""
        return float(self.st[T])

    @property
    def integ(self):
        """The integrator, with its time, step and region as the steps left them."""
        it = self._integ
        it.t, it.h, it.region = float(self.st[T]), float(self.st[H]), int(self.st[REGION])
        return it

    # -- lifecycle ----------------------------------------------------------------------------
    def start(self, t0, omega, Tp, init="rest", x0=None, v0=0.0, phi0=0.0, rule="stable-max",
              harmonics=24, omega_range=(0.2, 2.5), fallback="error") -> str:
        """Set the initial state at FMU time t0. Returns a description for the log.

        init: "rest" (static deflection at the mesh phase phi0), "state" (x0, v0), "hbm" (an HBM steady state, see hbm_core.frf.initial).
        fallback: what init = "hbm" does where a stable rule finds no stable period-one orbit at the
        frequency: "error" (NoStableSolution), "rest" (the start from rest), "nearest" (on the stable orbit
        of the branch nearest in frequency, initial.nearest_stable_start); the description says which.
        Raises ParameterError or initial.NoSolution.
        """
        if fallback not in FALLBACKS:
            raise ParameterError("hbm_fallback", fallback, f"must be one of {', '.join(FALLBACKS)}")
        st = self.st
        st[STARTED] = 0.0
        st[T0] = float(t0)
        self.start_info = None
        self.fallback = None            # the fallback taken by init = hbm ("rest", "nearest"), or None
        self.fallback_solutions = []   # the (unstable) solutions at the frequency, hbm_fallback = rest
        w = self.dimless_omega(omega)
        T_ = self.dimless_torque(Tp)
        wname = self.frequency_name if self.physical_io else "omega"
        for name, v in ((wname, omega), ("torque" if self.physical_io else "Tp", Tp), ("phi0", phi0)):
            if not math.isfinite(v):
                raise ParameterError(name, v, "must be finite")
        if w < 0:
            raise ParameterError(wname, omega, "must be >= 0")
        integ = self._integ
        fell_back = None
        if self.mesh is not None:   # the start's model is the mesh at the start torque (params: that pair's)
            self.mesh.T = math.nan
            self.mesh_outside = None
            self.follow_torque(float(Tp), t0)
        if init == "hbm":
            if w <= 0:
                raise ParameterError(wname, omega, "must be > 0 for init = hbm")
            p = self.params if T_ == self.params.Tp else self.params.replace(Tp=T_)
            try:
                s0 = start_state(p, w, phi0, rule, harmonics, omega_range)
            except NoStableSolution as exc:
                if fallback == "error":
                    raise
                self.fallback = fallback
                fell_back = (f"init = hbm: no stable period-one orbit at omega = {w:.6g} ({exc}); hbm_fallback = "
                             f"{fallback}: ")
                if fallback == "nearest":
                    s0 = nearest_stable_start(p, w, phi0, rule, harmonics, omega_range)
                else:
                    init, s0 = "rest", None
                    self.fallback_solutions = exc.solutions
            if s0 is not None:
                integ.reset(0.0, s0.x, s0.v, s0.phase, w)
                self.start_info = s0
                msg = s0.describe()
                if fell_back:
                    msg = (fell_back + msg + f"; it is not periodic at omega = {w:.6g}, a transient follows")
        if init == "rest":
            m = self.model if T_ == self.model.Tp else Model(self.params.replace(Tp=T_))
            x = m.static_deflection(phi0)   # the balance at the start phase: no free vibration at standstill
            integ.reset(0.0, x, 0.0, phi0, w)
            msg = (fell_back or "") + f"start at rest: static deflection x = {x:.8g} at the mesh phase {phi0:g}"
        elif init == "state":
            if x0 is None or not math.isfinite(x0) or not math.isfinite(v0):
                raise ParameterError("x0, v0", (x0, v0), "must be finite for init = state")
            integ.reset(0.0, x0, v0, phi0, w)
            msg = f"start at the given state x = {x0:.8g}, v = {v0:.8g}"
        elif init != "hbm":
            raise ParameterError("init", init, 'must be "rest", "state" or "hbm"')
        st[T], st[H], st[REGION] = integ.t, integ.h, integ.region
        st[TDIV] = self.scales.torque if self.physical_io else 1.0
        st[IMPACTS] = 0.0
        st[EVENTS] = 0.0 if self.physical_io else EV_LONG_STEP   # the long-step notice is for time in s
        st[STARTED] = 1.0
        return msg

    def step(self, t, h, omega=None, Tp=None):
        """Advance from FMU time t to t + h with the inputs held (given here, or as set in ``inputs``).

        Returns (ok, message, n_impacts_in_step); on failure the state is unchanged. ``last_code`` keeps
        the step code (negative: the reason; positive: events seen for the first time).
        """
        iw, it = int(self.st[IW]), int(self.st[IT])
        if omega is not None:
            self.inputs[iw] = omega
        if Tp is not None:
            self.inputs[it] = Tp
        n0 = self.st[IMPACTS]
        if self.mesh is not None:
            T_before = self.mesh.T
            self.follow_torque(float(self.inputs[it]), t)
        code = step_core(self.st, self.inputs, self._integ.y, self._integ._cross_buf, self._integ.counters,
                         *self._bufs, *self._consts, float(t), float(h))
        self.last_code = int(code)
        if code < 0:
            if self.mesh is not None and math.isfinite(T_before):   # rolled back: the mesh of the state too
                self.follow_torque(T_before)
            return False, self.message(code, t, h), 0
        return True, "", int(self.st[IMPACTS] - n0)

    def message(self, code, t, h):
        """Why a step with this (negative) code was not done."""
        omega, Tp = self.inputs[int(self.st[IW])], self.inputs[int(self.st[IT])]
        if code == NOT_STARTED:
            return "doStep before initialisation"
        if code == BAD_STEP:
            unit = " s" if self.physical_io else ""
            return (f"communication step size {h!r} must be a finite number > 0, and at least "
                    f"{MIN_STEP_SPAN:g} x max(1, |t|) dimensionless time units"
                    f"{f' = {self._min_step():.3g}{unit}' if math.isfinite(h) and h > 0 else ''} here "
                    f"(the integrator resolves no less)")
        if code == BAD_TIME:
            return (f"doStep from t = {t!r}, but the FMU is at t = {self.fmu_time():.12g} "
                    f"(steps must continue from the last communication point)")
        if code == TOO_LONG:
            unit = f" = {MAX_STEP_SPAN / self.scales.omega_n:.6g} s" if self.physical_io else ""
            return (f"communication step size {h!r} exceeds the limit of {MAX_STEP_SPAN:g} dimensionless time units"
                    f"{unit} per step (about {MAX_STEP_SPAN / _TWO_PI:.3g} mesh periods at omega = 1): "
                    f"use shorter communication steps")
        if code == BAD_INPUT:
            return f"non-finite input: {self.frequency_name} {float(omega)!r}, torque {float(Tp)!r}"
        if code == NEG_FREQ:
            return f"{self.frequency_name} {float(omega)!r} must be >= 0 (the mesh frequency cannot be negative)"
        if code == FAILED:
            return (f"time integration failed at t = {self.fmu_time(self.st[KT]):.12g}: "
                    f"{MESSAGES[int(self.st[KSTATUS])]}")
        return f"step code {code}"

    def _min_step(self):
        return MIN_STEP_SPAN * max(1.0, abs(float(self.st[T]))) / float(self.st[TSCALE])

    def fmu_time(self, t_dimless=None):
        t = self.st[T] if t_dimless is None else t_dimless
        return float(self.st[T0] + t / self.st[TSCALE])

    def mesh_period(self):
        """One mesh period 2 pi / omega~ at the frequency input now, in FMU time (s in units = physical)."""
        w = float(self.inputs[int(self.st[IW])] / self.st[WDIV])
        return _TWO_PI / (w * float(self.st[TSCALE])) if w > 0.0 else math.inf

    # -- outputs ------------------------------------------------------------------------------
    def output(self, kind):
        if kind in FLANGE_KINDS:   # the two-flange ports do nothing in coupling = speed: 0 (docs/driveline.md)
            return 0.0
        m = self.model
        return float(output_core(kind, self.st, self.inputs, self._integ.y, m.mean, m.A, m.B, m.P, m.region_flags))

    @property
    def x(self):
        return float(self._integ.y[0])

    @property
    def v(self):
        return float(self._integ.y[1])

    @property
    def phase(self):
        return self.output(PHASE)

    @property
    def contact(self) -> int:
        x = self._integ.y[0]
        return 1 if x >= 1.0 else (-1 if x <= -1.0 else 0)

    @property
    def dte(self) -> float:
        return self.output(DTE)

    @property
    def mesh_force(self) -> float:
        return self.output(FORCE_OUT)

    @property
    def dte_m(self) -> float:
        return self.output(DTE_M)

    @property
    def mesh_force_N(self) -> float:
        return self.output(FORCE_N)

    @property
    def mesh_torques(self) -> tuple:
        """(on the pinion, on the gear) in N m: lambda_p(x) W, lambda_g(x) W (Eqs. 1a-b); 0 without scales."""
        return self.output(TORQUE_P), self.output(TORQUE_G)

    # -- state ----------------------------------------------------------------------------------
    def get_state(self) -> dict:
        st, it = self.st, self._integ
        return {"integ": {"t": float(st[T]), "y": it.y.tolist(), "h": float(st[H]), "region": int(st[REGION]),
                          "counters": it.counters.tolist()},
                "t0": float(st[T0]), "impacts": int(st[IMPACTS]), "started": bool(st[STARTED]),
                "events": int(st[EVENTS]),
                **({"mesh_T": self.mesh.T, "mesh_outside": self.mesh_outside} if self.mesh is not None else {})}

    def set_state(self, state: dict):
        """Restore get_state()'s dict; a malformed one is a ParameterError and changes nothing."""
        try:
            ig = state["integ"]
            y = np.array(ig["y"], dtype=float)
            t, h, region = float(ig["t"]), float(ig["h"]), int(ig["region"])
            counters = np.array(ig["counters"], dtype=np.int64)
            t0, impacts, started = float(state["t0"]), int(state["impacts"]), bool(state["started"])
            events = int(state.get("events", 0))
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise ParameterError("FMU state", "...", f"is not a state of this simulation ({exc!r})") from None
        ok = (y.shape == self._integ.y.shape and np.all(np.isfinite(y)) and counters.shape == (3,)
              and all(math.isfinite(v) for v in (t, h, t0)) and h >= 0 and 0 <= region <= len(self.model.levels)
              and impacts >= 0 and 0 <= events <= EV_FIRST_IMPACT | EV_COAST_CONTACT | EV_LONG_STEP)
        if not ok:
            raise ParameterError("FMU state", "...", "is not a state of this simulation (sizes or values out of range)")
        it, st = self._integ, self.st
        it.y[:] = y
        it.counters[:] = counters
        st[T], st[H], st[REGION], st[T0] = t, h, region, t0
        st[IMPACTS], st[STARTED], st[EVENTS] = impacts, float(started), events
        st[TDIV] = self.scales.torque if (self.physical_io and started) else 1.0
        if self.mesh is not None:   # the mesh of the saved torque
            self.mesh.T = math.nan
            T_m = state.get("mesh_T")
            if isinstance(T_m, (int, float)) and math.isfinite(T_m):
                self.follow_torque(float(T_m))
            out = state.get("mesh_outside")
            self.mesh_outside = tuple(out) if out else None

    # -- native entry points --------------------------------------------------------------------
    def native_context(self, vr_kind):
        """(table, keep): the pointer table the native entry points take as ctx, and the objects that must
        stay alive while it is used. vr_kind[vr] is the output or input kind of value reference vr (-1:
        not handled natively)."""
        if self.mesh is not None:
            raise NotImplementedError("a mesh at several torques steps in Python")
        m, it = self.model, self._integ
        vr_kind = np.ascontiguousarray(vr_kind, dtype=np.int64)
        arrays = (self.st, self.inputs, it.y, it._cross_buf, it.counters, m.mean, m.A, m.B, m.P, m.levels,
                  m.region_flags, vr_kind, *self._bufs)
        for a in arrays:
            assert a.flags["C_CONTIGUOUS"] and a.dtype in (np.float64, np.int64)
        dims = np.array([self.st.size, self.inputs.size, it.y.size, it._cross_buf.shape[0], m.mean.size,
                         m.A.shape[1], m.P.size, m.levels.size, m.region_flags.shape[0], vr_kind.size], dtype=np.int64)
        table = np.array([dims.ctypes.data] + [a.ctypes.data for a in arrays], dtype=np.intp)
        return table, (table, dims, arrays)


# ---- native entry points (numba cfuncs of the functions above) ---------------------------------
def _native_step(tab, t, h):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    inp = carray(tab[2], (d[1],), np.float64)
    y = carray(tab[3], (d[2],), np.float64)
    cross = carray(tab[4], (d[3], 5), np.float64)
    counters = carray(tab[5], (3,), np.int64)
    mean = carray(tab[6], (d[4],), np.float64)
    A = carray(tab[7], (d[4], d[5]), np.float64)
    B = carray(tab[8], (d[4], d[5]), np.float64)
    P = carray(tab[9], (d[6],), np.float64)
    levels = carray(tab[10], (d[7],), np.float64)
    rflags = carray(tab[11], (d[8], 4), np.float64)
    work = carray(tab[13], (d[2] + 3,), np.float64)
    knots = carray(tab[14], (1,), np.float64)
    pw = carray(tab[15], (1,), np.float64)
    pT = carray(tab[16], (1,), np.float64)
    no_eval = carray(tab[17], (0,), np.float64)
    no_out = carray(tab[18], (0, d[2]), np.float64)
    no_ext = carray(tab[19], (0, 2), np.float64)
    no_pc = carray(tab[20], (0, 1 + d[2]), np.float64)
    return step_core(st, inp, y, cross, counters, work, knots, pw, pT, no_eval, no_out, no_ext, no_pc, mean, A, B,
                     P, levels, rflags, t, h)


def _native_get_real(tab, vr, n, out):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    if st[STARTED] == 0.0:
        return -1
    kinds = carray(tab[12], (d[9],), np.int64)
    for i in range(n):
        if vr[i] >= d[9]:
            return -1
        k = kinds[vr[i]]
        if k < 0 or (k >= INT_CONTACT and k < INPUT_BASE):
            return -1
    inp = carray(tab[2], (d[1],), np.float64)
    y = carray(tab[3], (d[2],), np.float64)
    mean = carray(tab[6], (d[4],), np.float64)
    A = carray(tab[7], (d[4], d[5]), np.float64)
    B = carray(tab[8], (d[4], d[5]), np.float64)
    P = carray(tab[9], (d[6],), np.float64)
    rflags = carray(tab[11], (d[8], 4), np.float64)
    for i in range(n):
        out[i] = output_core(kinds[vr[i]], st, inp, y, mean, A, B, P, rflags)
    return 0


def _native_set_real(tab, vr, n, values):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    if st[STARTED] == 0.0:
        return -1
    kinds = carray(tab[12], (d[9],), np.int64)
    for i in range(n):
        if vr[i] >= d[9] or kinds[vr[i]] < INPUT_BASE:
            return -1
    inp = carray(tab[2], (d[1],), np.float64)
    for i in range(n):
        inp[kinds[vr[i]] - INPUT_BASE] = values[i]
    return 0


def _native_get_int(tab, vr, n, out):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    if st[STARTED] == 0.0:
        return -1
    kinds = carray(tab[12], (d[9],), np.int64)
    for i in range(n):
        if vr[i] >= d[9] or not (kinds[vr[i]] == INT_CONTACT or kinds[vr[i]] == INT_IMPACTS):
            return -1
    y = carray(tab[3], (d[2],), np.float64)
    for i in range(n):
        if kinds[vr[i]] == INT_IMPACTS:
            out[i] = np.int32(min(st[IMPACTS], 2147483647.0))
        else:
            out[i] = np.int32(1 if y[0] >= 1.0 else (-1 if y[0] <= -1.0 else 0))
    return 0


_NATIVE = None


def native_functions():
    """Addresses (step, get_real, set_real, get_integer) of the C entry points, or None without numba.

    Signatures (ctx = the table of :meth:`GearPairCoSim.native_context`):
    ``int step(void **ctx, double t, double h)``, ``int get_real(void **ctx, const unsigned *vr,
    int64 n, double *value)``, ``int set_real(..., const double *value)``, ``int get_integer(...,
    int *value)``; each returns < 0 for what it does not handle.
    """
    global _NATIVE
    if _NATIVE is None and HAVE_NUMBA:
        import numba
        from numba import types
        ctx = types.CPointer(types.voidptr)
        vrs = types.CPointer(types.uint32)
        sigs = ((_native_step, types.int32(ctx, types.float64, types.float64)),
                (_native_get_real, types.int32(ctx, vrs, types.int64, types.CPointer(types.float64))),
                (_native_set_real, types.int32(ctx, vrs, types.int64, types.CPointer(types.float64))),
                (_native_get_int, types.int32(ctx, vrs, types.int64, types.CPointer(types.int32))))
        _NATIVE = tuple(numba.cfunc(sig, cache=True)(fn) for fn, sig in sigs)
    return None if _NATIVE is None else tuple(f.address for f in _NATIVE)


def warm_up(everything=True):
    """Compile (or load from numba's cache) the kernels the FMU uses: a start from rest, steps with impacts,
    the outputs and the native entry points (every run needs them), and, with ``everything``, an HBM start.
    The runtime passes ``everything=False`` when the kernels must be compiled on this machine (none shipped
    for its numba, Python and CPU): then only what every run needs is compiled at fmi2Instantiate, and the
    HBM start's kernels (about half the compile time, measured in docs/performance.md) compile at the first
    init = hbm start, in the run that needs them. Returns False when there is nothing to compile (no numba)."""
    if not HAVE_NUMBA:
        return False
    from hbm_core.model.params import baseline
    p = baseline()
    sim = GearPairCoSim(p)
    sim.start(0.0, 0.6, p.Tp, "rest")
    t = 0.0
    for _ in range(20):
        sim.step(t, 1.0, 0.6, p.Tp)
        t += 1.0
    for k in range(12):
        sim.output(k)
    native_functions()
    native_flange_functions()
    if everything:
        start_state(p, 0.6)
    return True


# ---- coupling = flanges ------------------------------------------------------------------------------
@jit
def flange_step_core(st, inp, y, cross, counters, work, knots, pw, pT, no_eval, no_out, no_ext, no_pc, mean, A, B,
                     P, levels, rflags, t, h):
    """One communication step of coupling = flanges, compiled: FlangeCoSim._step (the checks, the rollback,
    impacts and events) around hbm_core.timedomain.flanges.TwoFlanges.advance (the rigid body's frequency ramp
    under the held torques, exact, and the relative motion by the kernel with that two-knot ramp), operation for
    operation, on the state vector (the rigid body in st[FL_OMEGA], st[FL_PHI]); knots, pw, pT hold two knots.
    Returns as step_core."""
    if st[STARTED] == 0.0:
        return NOT_STARTED
    if not (h > 0.0 and h < np.inf) or h * st[TSCALE] < MIN_STEP_SPAN * max(1.0, abs(st[T])):
        return BAD_STEP
    if not abs((t - st[T0]) * st[TSCALE] - st[T]) <= 1e-9 * max(1.0, abs(st[T])) * 10:
        return BAD_TIME
    if h * st[TSCALE] > st[MAXSPAN]:
        return TOO_LONG
    Tp_in, Tg_in = inp[int(st[IT])], inp[int(st[IT2])]
    if not (np.isfinite(Tp_in) and np.isfinite(Tg_in)):
        return BAD_INPUT
    ny = y.shape[0]
    for i in range(ny):
        work[i] = y[i]
    for i in range(3):
        work[ny + i] = counters[i]
    t1 = (t + h - st[T0]) * st[TSCALE]
    # TwoFlanges.advance(t1, T~p, T~gp)
    Tp, Tgp = Tp_in / st[FL_TQ], Tg_in / st[FL_NTQ]
    t0 = st[T]
    a = st[FL_KAPPA] * (Tp - Tgp)
    w0, dt = st[FL_OMEGA], t1 - t0
    w1 = w0 + a * dt
    if not (w1 >= 0.0) or not dt > 0.0:
        return NEG_FREQ
    P[int(st[FL_DTG])] = Tgp - Tp
    knots[0], knots[1], pw[0], pw[1], pT[0], pT[1] = t0, t1, w0, w1, Tp, Tp
    if not 0.0 <= y[2] < _TWO_PI:
        y[2] = y[2] % _TWO_PI
    y[3] = 0.0
    y[4] = 0.0
    ip, im = st[LEV_PLUS], st[LEV_MINUS]
    n_imp = 0
    tk, hk, reg = t0, st[H], int(st[REGION])
    while True:
        status, tk, hk, reg, n_out, n_c, n_e, n_p = kernel.integrate_kernel(
            mean, A, B, P, levels, rflags, knots, pw, pT, y, tk, t1, hk, reg, st[RTOL], st[ATOL], st[MAXSTEP],
            int(st[MAXSTEPS]), no_eval, no_out, cross, no_ext, no_pc, 0.0, counters)
        for k in range(n_c):  # impacts: entries into contact on either flank
            if (cross[k, 1] == ip and cross[k, 2] > 0.0) or (cross[k, 1] == im and cross[k, 2] < 0.0):
                n_imp += 1
        if status != kernel.BUFFER_FULL:
            break
    if status != kernel.OK:
        st[KSTATUS], st[KT] = status, tk
        for i in range(ny):
            y[i] = work[i]
        for i in range(3):
            counters[i] = np.int64(work[ny + i])
        return FAILED      # st keeps the time, step and region of the last good step
    st[FL_OMEGA] = w1
    st[FL_PHI] += (w0 + 0.5 * a * dt) * dt   # the exact phase of the linear ramp
    st[T], st[H], st[REGION] = tk, hk, reg
    st[IMPACTS] += n_imp
    ev, new = int(st[EVENTS]), 0
    if n_imp > 0 and not ev & EV_FIRST_IMPACT:
        new |= EV_FIRST_IMPACT
    if y[0] <= -1.0 and not ev & EV_COAST_CONTACT:
        new |= EV_COAST_CONTACT
    if w1 * h * st[TSCALE] > _TWO_PI and not ev & EV_LONG_STEP:
        new |= EV_LONG_STEP
    st[EVENTS] = ev | new
    return new


@jit
def flange_output_core(kind, st, inp, y, mean, A, B, P, rflags):
    """output_core of coupling = flanges: also the shafts' angles [rad] and speeds [rad/s] (FLANGE_KINDS), as
    hbm_core.timedomain.flanges.TwoFlanges.shafts computes them, from the state vector."""
    if kind < PINION_ANGLE or kind > GEAR_SPEED:
        return output_core(kind, st, inp, y, mean, A, B, P, rflags)
    phi = np.empty(1)
    phi[0] = y[2]
    s = series_into_jit(np.empty((mean.shape[0], 1)), mean, A, B, phi)
    w = st[FL_OMEGA]
    d, dd = y[0] + s[E, 0], y[1] + s[E_PHI, 0] * w    # TwoFlanges.delta: delta~ and its rate
    q, sigma, zp, n = st[FL_Q], st[FL_SIGMA], st[FL_ZP], st[FL_N]
    Pr = st[FL_PHI] - st[FL_PHI0]
    if kind == PINION_ANGLE:
        return (Pr + q * d) / zp
    if kind == PINION_SPEED:
        return (w + q * dd) * st[FL_WZ]
    if kind == GEAR_ANGLE:
        return (Pr - sigma * q * d) / (n * zp)
    return (w - sigma * q * dd) * st[FL_WZ] / n


def _native_flange_get_real(tab, vr, n, out):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    if st[STARTED] == 0.0:
        return -1
    kinds = carray(tab[12], (d[9],), np.int64)
    for i in range(n):
        if vr[i] >= d[9]:
            return -1
        k = kinds[vr[i]]
        if k < 0 or (k >= INT_CONTACT and k < INPUT_BASE):
            return -1
    inp = carray(tab[2], (d[1],), np.float64)
    y = carray(tab[3], (d[2],), np.float64)
    mean = carray(tab[6], (d[4],), np.float64)
    A = carray(tab[7], (d[4], d[5]), np.float64)
    B = carray(tab[8], (d[4], d[5]), np.float64)
    P = carray(tab[9], (d[6],), np.float64)
    rflags = carray(tab[11], (d[8], 4), np.float64)
    for i in range(n):
        out[i] = flange_output_core(kinds[vr[i]], st, inp, y, mean, A, B, P, rflags)
    return 0


def _native_flange_step(tab, t, h):
    d = carray(tab[0], (10,), np.int64)
    st = carray(tab[1], (d[0],), np.float64)
    inp = carray(tab[2], (d[1],), np.float64)
    y = carray(tab[3], (d[2],), np.float64)
    cross = carray(tab[4], (d[3], 5), np.float64)
    counters = carray(tab[5], (3,), np.int64)
    mean = carray(tab[6], (d[4],), np.float64)
    A = carray(tab[7], (d[4], d[5]), np.float64)
    B = carray(tab[8], (d[4], d[5]), np.float64)
    P = carray(tab[9], (d[6],), np.float64)
    levels = carray(tab[10], (d[7],), np.float64)
    rflags = carray(tab[11], (d[8], 4), np.float64)
    work = carray(tab[13], (d[2] + 3,), np.float64)
    knots = carray(tab[14], (2,), np.float64)
    pw = carray(tab[15], (2,), np.float64)
    pT = carray(tab[16], (2,), np.float64)
    no_eval = carray(tab[17], (0,), np.float64)
    no_out = carray(tab[18], (0, d[2]), np.float64)
    no_ext = carray(tab[19], (0, 2), np.float64)
    no_pc = carray(tab[20], (0, 1 + d[2]), np.float64)
    return flange_step_core(st, inp, y, cross, counters, work, knots, pw, pT, no_eval, no_out, no_ext, no_pc, mean,
                            A, B, P, levels, rflags, t, h)


_NATIVE_FLANGE = None


def native_flange_functions():
    """As :func:`native_functions` for coupling = flanges: the step is :func:`flange_step_core`'s, get_real
    :func:`flange_output_core`'s (the flange outputs too: the slave maps their value references to
    FLANGE_KINDS for a FlangeCoSim); set_real and get_integer are speed mode's."""
    global _NATIVE_FLANGE
    fns = native_functions()
    if fns is None:
        return None
    if _NATIVE_FLANGE is None:
        import numba
        from numba import types
        ctx = types.CPointer(types.voidptr)
        _NATIVE_FLANGE = (
            numba.cfunc(types.int32(ctx, types.float64, types.float64), cache=True)(_native_flange_step),
            numba.cfunc(types.int32(ctx, types.CPointer(types.uint32), types.int64, types.CPointer(types.float64)),
                        cache=True)(_native_flange_get_real))
    return (_NATIVE_FLANGE[0].address, _NATIVE_FLANGE[1].address, *fns[2:])


#: output kinds of the two-flange ports (flange_output_core; in speed mode they are 0, read in Python)
PINION_ANGLE, PINION_SPEED, GEAR_ANGLE, GEAR_SPEED = 20, 21, 22, 23
FLANGE_KINDS = (PINION_ANGLE, PINION_SPEED, GEAR_ANGLE, GEAR_SPEED)


class FlangeCoSim(GearPairCoSim):
    """coupling = flanges: the gear pair between two flanges (hbm_core.timedomain.flanges.TwoFlanges), in SI:
    the pinion torque T_p (drive) at ``inputs[torque_slots[0]]`` and the gear torque T_g (the load, which
    the gear drives) at ``inputs[torque_slots[1]]`` [N m], held over a step; the shafts' angles [rad] and
    speeds [rad/s] out (output kinds FLANGE_KINDS), with the mesh outputs of speed mode. The start speed (the
    pinion's, rad/s) is the ``omega`` of :meth:`start`. :meth:`step` runs the flange model's step in Python; the
    FMU's binary calls the compiled :func:`flange_step_core` instead (:func:`native_flange_functions`)."""

    def __init__(self, params, scales: Scales, fs, rtol: float = 1e-8, atol: float = 1e-10, inputs=None,
                 torque_slots=(3, 5), max_steps_per_step: int = MAX_STEPS_PER_STEP, mesh=None):
        from hbm_core.timedomain.flanges import TwoFlanges
        super().__init__(params, scales, rtol=rtol, atol=atol, max_steps_per_step=max_steps_per_step,
                         inputs=inputs, input_slots=(torque_slots[0], torque_slots[0]), physical_io=True,
                         speed_ratio=fs.z_p, frequency_name="pinion_speed_start", mesh=mesh)
        fl = self.flanges = TwoFlanges(params, fs, rtol=rtol, atol=atol, max_steps=max_steps_per_step)
        self.fs = fs
        self.torque_slots = torque_slots
        # the relative motion lives in the flange model's integrator and Model (its torque unbalance)
        self._integ, self.model = fl.integ, fl.model
        # the native step's view: its constants in st, the two-knot profile arrays the flange model advances with
        st, P = self.st, fl.model.P
        before = P.copy()
        fl.model.set_torque_unbalance(1.0)
        dtg = int(np.flatnonzero(P != before)[0])   # the slot of the unbalance (a private index of the model)
        P[:] = before
        st[FL_KAPPA], st[FL_TQ], st[FL_NTQ], st[IT2], st[FL_DTG] = fl.kappa, scales.torque, fs.n * scales.torque, \
            torque_slots[1], dtg
        sigma = fl.model.params.sigma
        st[FL_Q], st[FL_WZ], st[FL_ZP], st[FL_N], st[FL_SIGMA] = fs.eps / (1.0 + sigma), fs.omega_n / fs.z_p, \
            fs.z_p, fs.n, sigma
        self._bufs = (self._bufs[0], fl._knots, fl._pw, fl._pT, *self._bufs[4:])
        self._push()

    # the rigid body's state is st[FL_OMEGA, FL_PHI, FL_PHI0] (the native step advances it there); the flange
    # model (the Python step, the shaft outputs) gets it before and gives it back after each use
    def _pull(self):
        fl, st = self.flanges, self.st
        fl.omega, fl.Phi, fl.Phi0 = float(st[FL_OMEGA]), float(st[FL_PHI]), float(st[FL_PHI0])
        return fl

    def _push(self):
        fl, st = self.flanges, self.st
        st[FL_OMEGA], st[FL_PHI], st[FL_PHI0] = fl.omega, fl.Phi, fl.Phi0

    def start(self, t0, omega, Tp, *args, **kw) -> str:
        """As GearPairCoSim.start, ``omega`` the pinion's start speed [rad/s]: the rigid body turns at it,
        the relative motion starts as ``init`` says (init = hbm: on the orbit of the torque Tp at that speed)."""
        msg = super().start(t0, omega, Tp, *args, **kw)
        it = self._integ
        self.flanges.omega = self.dimless_omega(omega)
        self.flanges.Phi = self.flanges.Phi0 = float(it.y[2])   # the angles count from the start
        self._push()
        return msg

    def step(self, t, h, omega=None, Tp=None):
        """Advance from FMU time t to t + h with the torque inputs held; as GearPairCoSim.step."""
        code = self._step(float(t), float(h))
        self.last_code = int(code)
        if code < 0:
            return False, self.message(code, t, h), 0
        return True, "", 0

    def _step(self, t, h):
        st, fl = self.st, self._pull()
        if st[STARTED] == 0.0:
            return NOT_STARTED
        if not (h > 0.0 and h < np.inf) or h * st[TSCALE] < MIN_STEP_SPAN * max(1.0, abs(st[T])):
            return BAD_STEP
        if not abs((t - st[T0]) * st[TSCALE] - st[T]) <= 1e-9 * max(1.0, abs(st[T])) * 10:
            return BAD_TIME
        if h * st[TSCALE] > st[MAXSPAN]:
            return TOO_LONG
        Tp_in, Tg_in = (float(self.inputs[i]) for i in self.torque_slots)
        if not (math.isfinite(Tp_in) and math.isfinite(Tg_in)):
            return BAD_INPUT
        it = self.integ   # synchronised with st
        T_before = self.mesh.T if self.mesh is not None else math.nan
        self.follow_torque(Tp_in, t)   # the mesh at the pinion torque (mesh data at several torques)
        work = self._bufs[0]   # the rollback copy, as step_core keeps it
        ny = it.y.shape[0]
        work[:ny] = it.y
        work[ny:] = it.counters
        t1 = (t + h - st[T0]) * st[TSCALE]
        try:
            r = fl.advance(t1, Tp_in / self.scales.torque, Tg_in / (self.fs.n * self.scales.torque))
        except ParameterError:
            if math.isfinite(T_before):
                self.follow_torque(T_before)
            return NEG_FREQ    # refused before anything changed
        if not r.success:
            st[KSTATUS], st[KT] = r.status, r.t_final
            it.y[:] = work[:ny]
            it.counters[:] = work[ny:]
            if math.isfinite(T_before):
                self.follow_torque(T_before)
            return FAILED      # st keeps the time, step and region of the last good step
        lv = r.crossings
        n_imp = 0
        if lv.shape[0]:   # impacts: entries into contact on either flank
            n_imp = int(np.sum(((lv[:, 1] == st[LEV_PLUS]) & (lv[:, 2] > 0))
                               | ((lv[:, 1] == st[LEV_MINUS]) & (lv[:, 2] < 0))))
        st[T], st[H], st[REGION] = it.t, it.h, it.region
        st[IMPACTS] += n_imp
        ev, new = int(st[EVENTS]), 0
        if n_imp > 0 and not ev & EV_FIRST_IMPACT:
            new |= EV_FIRST_IMPACT
        if it.y[0] <= -1.0 and not ev & EV_COAST_CONTACT:
            new |= EV_COAST_CONTACT
        if fl.omega * h * st[TSCALE] > _TWO_PI and not ev & EV_LONG_STEP:
            new |= EV_LONG_STEP
        st[EVENTS] = ev | new
        self._push()
        return new

    def message(self, code, t, h):
        if code == NEG_FREQ:
            return (f"the torques pinion_torque {float(self.inputs[self.torque_slots[0]])!r} N.m, gear_torque "
                    f"{float(self.inputs[self.torque_slots[1]])!r} N.m would turn the pinion backwards within the "
                    f"step from t = {t!r} (speed now {self.output(PINION_SPEED):.6g} rad/s): the mesh runs one way")
        if code == BAD_INPUT:
            return (f"non-finite input: pinion_torque {float(self.inputs[self.torque_slots[0]])!r}, gear_torque "
                    f"{float(self.inputs[self.torque_slots[1]])!r}")
        return super().message(code, t, h)

    def mesh_period(self):
        w = float(self.st[FL_OMEGA])
        return _TWO_PI / (w * float(self.st[TSCALE])) if w > 0.0 else math.inf

    def output(self, kind):
        if kind in FLANGE_KINDS:   # TwoFlanges.shafts, compiled: what the native getter gives
            m = self.model
            return float(flange_output_core(kind, self.st, self.inputs, self._integ.y, m.mean, m.A, m.B, m.P,
                                            m.region_flags))
        return super().output(kind)

    def get_state(self) -> dict:
        fl = self._pull()
        return {**super().get_state(), "flanges": {"omega": fl.omega, "Phi": fl.Phi, "Phi0": fl.Phi0}}

    def set_state(self, state: dict):
        try:
            fd = state["flanges"]
            omega, Phi, Phi0 = float(fd["omega"]), float(fd["Phi"]), float(fd["Phi0"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError("FMU state", "...", f"is not a state of this simulation ({exc!r})") from None
        if not (math.isfinite(omega) and omega >= 0.0 and math.isfinite(Phi) and math.isfinite(Phi0)):
            raise ParameterError("FMU state", "...", "is not a state of this simulation (rigid-body values)")
        super().set_state(state)
        self.flanges.omega, self.flanges.Phi, self.flanges.Phi0 = omega, Phi, Phi0
        self._push()
