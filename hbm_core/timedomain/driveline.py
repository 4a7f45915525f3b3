"""A driveline around the two-flange gear pair, integrated in one piece: the monolithic reference of a
co-simulation of the same pieces.

    engine inertia --propshaft (spring-damper)-- pinion flange | gear pair | gear flange --axle shaft-- vehicle inertia

* each inertia (:class:`Inertia`): J w' = T_drive(t) + T_in - T_out - (c0 + c1 w + c2 w^2), T_drive ramping
  linearly from T_drive0 at t = 0 to T_drive1 at t_ramp (the engine: T_out = the propshaft torque; the
  vehicle: T_in = the axle torque);
* each shaft (:class:`Shaft`): massless, T = k (phi_a - phi_b - twist0) + d (w_a - w_b) between its flanges a
  and b (the propshaft from the engine to the pinion flange, the axle from the gear flange to the vehicle);
* the gear pair between its flanges: :mod:`hbm_core.timedomain.flanges`' model, the rigid-body equation
  J theta_r'' = T_p - T_g / n and the relative motion, Eq. (18a) with both torques = Eq. (31a) with the torque
  unbalance (``hbm_core.model.equation``, called here as everywhere), at the mesh phase
  phi = Phi0 + z_p theta_r; the flange angles and speeds are the rigid body's plus each shaft's share of the
  mesh deflection (``TwoFlanges.shafts``).

Here, unlike in a co-simulation step, the shaft torques change continuously: T_p and T_g are evaluated
inside the right-hand side, and d omega~ / dt~ = z_p theta_r'' / omega_n^2 enters e~'' (Eq. 31a's
omega~' e~_phi). One DOP853 (scipy) over the whole state, stopped and restarted at each switching level of
x~ (the regions of Eq. 31a; its right-hand side is smooth inside each), dense output at the sample times.

Energy (all in J, quadratures along the solution): the works of the drive and load torques, the shafts'
dissipation d (w_a - w_b)^2, and what the gear pair's relative (mesh) motion takes, E_mesh = the integral
of delta' (F_T - m_ed1 delta'') with F_T = (T_p + sigma T_g / n) / (lambda_pd1 (1 + sigma)) the torques'
force on the mesh coordinate: in dimensionless form (force k_d1 b, speed b omega_n) delta~' (T~p +
sigma T~gp + N), since delta~'' = x~'' + e~'' = -N of Eq. (31a) (its mesh force, damping, and the torques'
share at the varying radii). Its dissipated part D_mesh is the integral of the damping term,
2 zeta c g x~' x~'. With the gear pair's kinetic energy (I_p w_p^2 + I_g w_g^2) / 2 = (J w_r^2 + m_ed1
delta'^2) / 2 the balance

    W_drive - W_load = dKE + dV_shafts + D_shafts + E_mesh

holds as an identity of these equations (where lambda~_p = lambda~_g, as flanges' rigid-body equation
assumes); its residual measures the integration.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from ..model.equation import E, E_PHI, Model, excitation
from .flanges import FlangeScales


@dataclass(frozen=True, slots=True)
class Inertia:
    """A rotating inertia with a drive torque ramp and a speed-dependent load (the names are the
    parameters of fmu_src/driveline's Inertia.fmu): J [kg m^2]; T_drive0, T_drive1 [N m] at t = 0 and from
    t_ramp [s] on (linear between); load c0 + c1 w + c2 w^2 [N m, N m s/rad, N m s^2/rad^2]."""

    J: float
    T_drive0: float = 0.0
    T_drive1: float = 0.0
    t_ramp: float = 0.0
    c0: float = 0.0
    c1: float = 0.0
    c2: float = 0.0

    def __post_init__(self):
        checks.real("J", self.J, 0.0, lo_open=True)
        for f in fields(self)[1:]:
            checks.real(f.name, getattr(self, f.name))

    def drive(self, t):
        """T_drive(t) [N m]."""
        if not self.t_ramp > 0:
            return self.T_drive1 + 0.0 * t
        return np.where(t >= self.t_ramp, self.T_drive1,
                        self.T_drive0 + (self.T_drive1 - self.T_drive0) * np.asarray(t) / self.t_ramp)

    def load(self, w):
        """c0 + c1 w + c2 w^2 [N m]."""
        return self.c0 + (self.c1 + self.c2 * w) * w


@dataclass(frozen=True, slots=True)
class Shaft:
    """A massless torsional spring-damper: k [N m/rad], d [N m s/rad], twist0 [rad] the twist at zero torque
    (the parameters of fmu_src/driveline's Shaft.fmu)."""

    k: float
    d: float = 0.0
    twist0: float = 0.0

    def __post_init__(self):
        checks.real("k", self.k, 0.0)
        checks.real("d", self.d, 0.0)
        checks.real("twist0", self.twist0)

    def torque(self, phi_a, w_a, phi_b, w_b):
        return self.k * (phi_a - phi_b - self.twist0) + self.d * (w_a - w_b)


@dataclass(frozen=True, slots=True)
class Driveline:
    """engine --propshaft-- gear pair --axle-- vehicle (module docstring)."""

    engine: Inertia
    propshaft: Shaft
    axle: Shaft
    vehicle: Inertia


@dataclass(frozen=True, slots=True)
class DrivelineStart:
    """The start: engine and vehicle angle [rad] and speed [rad/s]; the gear pair's rigid body (angle
    theta_r [rad], pinion-referred speed omega_r [rad/s]) and relative motion (x~, x~' dimensionless, mesh
    phase phi [rad])."""

    theta_e: float
    omega_e: float
    theta_r: float
    omega_r: float
    x: float
    v: float
    phi: float
    theta_v: float
    omega_v: float


@dataclass(frozen=True, slots=True)
class DrivelineRun:
    """:func:`integrate_driveline`'s samples (arrays over ``t`` [s]): angles [rad], speeds [rad/s] of the engine
    (``theta_e, omega_e``), the pinion and gear flanges (``theta_p, omega_p, theta_g, omega_g``), the vehicle
    (``theta_v, omega_v``); the rigid body's ``omega_r``; x~, x~' (``x, v``), the mesh phase ``phi``
    (unwrapped); the shaft torques ``T_prop, T_axle`` [N m]; and ``energy``: {name: array [J]} with
    ``W_drive, W_load`` (all inertias), ``KE`` (all bodies), ``V_shafts``, ``D_shafts``, ``E_mesh``, ``D_mesh``
    and ``residual`` = W_drive - W_load - (KE - KE[0]) - (V_shafts - V_shafts[0]) - D_shafts - E_mesh.
    ``events``: the number of switching-level crossings; ``rhs_calls``."""

    t: np.ndarray
    theta_e: np.ndarray
    omega_e: np.ndarray
    theta_p: np.ndarray
    omega_p: np.ndarray
    theta_g: np.ndarray
    omega_g: np.ndarray
    theta_v: np.ndarray
    omega_v: np.ndarray
    omega_r: np.ndarray
    x: np.ndarray
    v: np.ndarray
    phi: np.ndarray
    T_prop: np.ndarray
    T_axle: np.ndarray
    energy: dict
    events: int
    rhs_calls: int


# state: 0 theta_e, 1 omega_e, 2 theta_r, 3 omega_r, 4 x~, 5 x~', 6 theta_v, 7 omega_v; quadratures:
# 8 W_drive, 9 W_load, 10 D_shafts, 11 E_mesh, 12 D_mesh
_NY = 13


class _Assembly:
    """The assembled right-hand side (SI time) and the flange kinematics, for one parameter set."""

    def __init__(self, params, fs: FlangeScales, dl: Driveline, phi0: float):
        self.model = Model(params)
        self.fs, self.dl, self.phi0 = fs, dl, float(phi0)
        self.sigma = self.model.params.sigma
        self.J = fs.inertia
        self.share = fs.eps / (1.0 + self.sigma) / fs.z_p      # rad of pinion angle per unit of delta~
        self.power_scale = _power_scale(fs, self.sigma)
        self.region = 0
        self.calls = 0

    def kinematics(self, y, s):
        """(theta_p, omega_p, theta_g, omega_g, omega~, delta~') from the state and the series at its phase."""
        fs, sg = self.fs, self.sigma
        w = fs.z_p * y[3] / fs.omega_n
        d = y[4] + s[E]
        dd = y[5] + s[E_PHI] * w
        a, b = self.share * d, self.share * dd * fs.omega_n
        return (y[2] + a, y[3] + b, (y[2] - sg * a) / fs.n, (y[3] - sg * b) / fs.n, w, dd)

    def rhs(self, t, y):
        self.calls += 1
        fs, dl, m = self.fs, self.dl, self.model
        s = m.series(self.phi0 + fs.z_p * y[2])[:, 0]
        thp, wp, thg, wg, w, dd = self.kinematics(y, s)
        Tp = dl.propshaft.torque(y[0], y[1], thp, wp)
        Tg = dl.axle.torque(thg, wg, y[6], y[7])
        e, v_ = dl.engine, dl.vehicle
        f = np.empty(_NY)
        de, dv = float(e.drive(t)), float(v_.drive(t))
        le, lv = e.load(y[1]), v_.load(y[7])
        f[0], f[1] = y[1], (de - Tp - le) / e.J
        f[2], f[3] = y[3], (Tp - Tg / fs.n) / self.J
        f[6], f[7] = y[7], (dv + Tg - lv) / v_.J
        # the relative motion: Eq. (31a) with the unbalance, at the rigid body's phase and frequency ramp
        tp, tgp = Tp / fs.torque, Tg / (fs.n * fs.torque)
        m.set_torque_unbalance(tgp - tp)
        flags = m.region_flags[self.region]
        N, _, damp = m.forces(s, y[4], y[5], flags=flags, Tp=tp)
        dw = fs.z_p * f[3] / fs.omega_n ** 2          # d omega~ / dt~
        xdd = -N + excitation(s, w, dw)
        f[4], f[5] = fs.omega_n * y[5], fs.omega_n * xdd
        f[8] = de * y[1] + dv * y[7]
        f[9] = le * y[1] + lv * y[7]
        f[10] = dl.propshaft.d * (y[1] - wp) ** 2 + dl.axle.d * (wg - y[7]) ** 2
        p = self.power_scale
        f[11] = p * dd * (tp + self.sigma * tgp + N)
        f[12] = p * damp * y[5] ** 2
        return f


def _power_scale(fs: FlangeScales, sigma: float) -> float:
    """W per unit of (dimensionless force) x (dimensionless speed): k_d1 b * b omega_n = (m_ed1 b omega_n^2) b
    omega_n, with m_ed1 = I_p / (lambda_pd1^2 (1 + sigma)) and b / lambda_pd1 = eps / z_p."""
    b_over_l = fs.eps / fs.z_p
    m_b2 = fs.I_p * b_over_l ** 2 / (1.0 + sigma)        # m_ed1 b^2 [kg m^2]
    return m_b2 * fs.omega_n ** 3


def integrate_driveline(params, fs: FlangeScales, dl: Driveline, start: DrivelineStart, t_end: float,
                        t_samples=None, rtol: float = 1e-10, atol: float = 1e-10,
                        max_events: int = 1_000_000) -> DrivelineRun:
    """Integrate the whole driveline (module docstring) monolithically from ``start`` to ``t_end`` [s].

    Parameters
    ----------
    params : Params
        The gear pair's Eq. (31a) set (its ``Tp`` is not used: the propshaft's torque drives).
    fs : FlangeScales
        The two-flange scales (omega_n, the torque scale, I_p, I_g, eps, n, z_p), as the FMU's.
    dl : Driveline
        The engine, shafts and vehicle.
    start : DrivelineStart
    t_end : float
        End time [s], > 0.
    t_samples : array_like, optional
        Sample times in [0, t_end] (default: 0 and t_end).
    rtol, atol : float
        DOP853's tolerances (atol on every state, angles in rad, x~ dimensionless, energies in J).

    Returns
    -------
    DrivelineRun

    Raises
    ------
    ParameterError
        For ``t_end`` not > 0 or samples outside [0, t_end].
    RuntimeError
        If the integrator fails.
    """
    from scipy.integrate import solve_ivp
    t_end = checks.real("t_end", t_end, 0.0, lo_open=True)
    ts = np.array([0.0, t_end]) if t_samples is None else np.asarray(t_samples, dtype=float)
    if ts.ndim != 1 or ts.size == 0 or ts[0] < 0 or ts[-1] > t_end or np.any(np.diff(ts) < 0):
        raise ParameterError("t_samples", ts.size, f"must be increasing times in [0, {t_end}]")
    a = _Assembly(params, fs, dl, start.phi - fs.z_p * start.theta_r)
    m = a.model
    levels = m.levels
    y = np.zeros(_NY)
    y[:8] = (start.theta_e, start.omega_e, start.theta_r, start.omega_r, start.x, start.v, start.theta_v,
             start.omega_v)
    a.region = int(m.region(start.x))

    def level_event(i, direction):
        def ev(t, yy):
            return yy[4] - levels[i]
        ev.terminal, ev.direction = True, direction
        return ev

    out = np.empty((ts.size, _NY))
    t0, k, n_ev = 0.0, 0, 0
    while True:
        r = a.region   # levels below the region are crossed downwards, those above upwards
        events = [level_event(i, -1.0 if i < r else 1.0) for i in range(levels.size)]
        sol = solve_ivp(a.rhs, (t0, t_end), y, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                        events=events)
        if sol.status < 0:
            raise RuntimeError(f"integrate_driveline: {sol.message} at t = {sol.t[-1]}")
        t1 = sol.t[-1]
        j = k + int(np.searchsorted(ts[k:], t1, side="right")) if sol.status == 1 else ts.size
        if j > k:
            out[k:j] = sol.sol(ts[k:j]).T
        k = j
        if sol.status == 0:
            break
        hit = next(i for i, te in enumerate(sol.t_events) if te.size)
        a.region = hit if hit < r else hit + 1
        n_ev += 1
        if n_ev > max_events:
            raise RuntimeError(f"integrate_driveline: more than {max_events} switching events by t = {t1}")
        t0, y = t1, sol.y[:, -1].copy()
        # on the level, one ulp inside the new region: an event function that starts at exactly 0 would
        # fire again at once (scipy counts 0 -> 0 as a crossing) and the restart would not advance
        y[4] = np.nextafter(levels[hit], np.inf if a.region > hit else -np.inf)
    return _run(a, ts, out, n_ev)


def _run(a: _Assembly, ts, out, n_ev) -> DrivelineRun:
    fs, dl, m = a.fs, a.dl, a.model
    phi = a.phi0 + fs.z_p * out[:, 2]
    s = m.series(phi)
    thp, wp, thg, wg, _, dd = a.kinematics(out.T, s)
    Tp = dl.propshaft.torque(out[:, 0], out[:, 1], thp, wp)
    Tg = dl.axle.torque(thg, wg, out[:, 6], out[:, 7])
    KE = 0.5 * (dl.engine.J * out[:, 1] ** 2 + fs.I_p * wp ** 2 + fs.I_g * wg ** 2 + dl.vehicle.J * out[:, 7] ** 2)
    V = 0.5 * (dl.propshaft.k * (out[:, 0] - thp - dl.propshaft.twist0) ** 2
               + dl.axle.k * (thg - out[:, 6] - dl.axle.twist0) ** 2)
    en = {"W_drive": out[:, 8], "W_load": out[:, 9], "KE": KE, "V_shafts": V, "D_shafts": out[:, 10],
          "E_mesh": out[:, 11], "D_mesh": out[:, 12]}
    en["residual"] = (en["W_drive"] - en["W_load"] - (KE - KE[0]) - (V - V[0]) - en["D_shafts"] - en["E_mesh"])
    return DrivelineRun(ts, out[:, 0], out[:, 1], thp, wp, thg, wg, out[:, 6], out[:, 7], out[:, 3], out[:, 4],
                        out[:, 5], phi, Tp, Tg, en, n_ev, a.calls)
