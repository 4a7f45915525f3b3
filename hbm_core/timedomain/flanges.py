"""The gear pair between two flanges: Eqs. (1a-b) with the pinion torque T_p and the gear torque T_g given
independently, integrated as the rigid-body motion together with the relative (mesh) motion.

Eqs. (1a-b) in the angles theta_p, theta_g split into the two modes of the frozen-radius system (the paper's
lambda' ~ 0, Sect. 2) with the mean radii: the rigid-body mode (1, 1/n), n = lambda_gd1 / lambda_pd1 (the
ratio at which delta = lambda_pd1 theta_p - lambda_gd1 theta_g of Eq. 16 stays 0), and the mesh mode, whose
coordinate is delta itself:

    theta_p = theta_r + delta / (lambda_pd1 (1 + sigma)),    theta_g = theta_r / n - sigma delta / (n lambda_pd1 (1 + sigma))

(so that lambda_pd1 theta_p - lambda_gd1 theta_g = delta and I_p theta_p + (I_g / n) theta_g = J theta_r).
Adding (1a) and (1b) / n eliminates the mesh force W: the rigid-body equation

    J theta_r'' = T_p - T_g / n,    J = I_p + I_g / n^2

(exact where lambda~_p = lambda~_g, as in Table 1; otherwise its mesh-force residue lambda_pd1 (lambda~_p -
lambda~_g) W is dropped with the lambda' terms of Eq. 18a). The relative motion is Eq. (18a) with both
torques: Eq. (31a) with the unbalance T~gp - T~p of the gear torque referred to the pinion (model.equation,
``Model.set_torque_unbalance``), driven at the mesh phase phi = z_p theta_r of the integrated rigid-body
pinion angle. With T_g = n T_p (31e) the rigid body turns at a constant speed and the relative motion is
Eq. (31a) exactly: its HBM orbits are the orbits of the two-flange pair.

In dimensionless time t~ = omega_n t the rigid-body equation is d omega~ / dt~ = kappa (T~p - T~gp) for the
mesh frequency omega~ = z_p theta_r' / omega_n, kappa = eps sigma / (1 + sigma), eps = z_p b / lambda_pd1.
With torques held over an interval (a co-simulation step) omega~ is linear in t~ there, so the rigid body is
integrated exactly and the relative motion by the event-located integrator with that frequency ramp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from ..model.equation import E, E_PHI, Model
from . import kernel as _kernel
from .integrator import MESSAGES, Integrator

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class FlangeStep:
    """The result of :meth:`TwoFlanges.advance`: success, the kernel's status and its message, the time
    reached, and the located crossings of the switching levels (rows t, level index, direction, x', jump)."""

    success: bool
    status: int
    message: str
    t_final: float
    crossings: np.ndarray


@dataclass(frozen=True, slots=True)
class FlangeScales:
    """What the two-flange model needs beyond Eq. (31a): eps = z_p b / lambda_pd1 (the mesh phase per unit of
    x~ of pinion twist), n = lambda_gd1 / lambda_pd1 (the rigid-body ratio), z_p, and for SI values omega_n
    [rad/s], the torque scale [N m per unit of T~p], I_p, I_g [kg m^2]."""

    eps: float
    n: float
    z_p: float
    omega_n: float = 1.0
    torque: float = 1.0
    I_p: float = 1.0
    I_g: float = 1.0

    @classmethod
    def of(cls, gear_pair_si: dict, scales):
        """From the SI fields (b, lambda_pd1, lambda_gd1, z_p, I_p, I_g) and the pair's Scales."""
        g = gear_pair_si
        for k in ("b", "lambda_pd1", "lambda_gd1", "z_p", "I_p", "I_g"):
            v = float(g[k])
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(k, v, "must be a finite number > 0 for two flanges")
        return cls(g["z_p"] * g["b"] / g["lambda_pd1"], g["lambda_gd1"] / g["lambda_pd1"], float(g["z_p"]),
                   scales.omega_n, scales.torque, float(g["I_p"]), float(g["I_g"]))

    @property
    def inertia(self) -> float:
        """J = I_p + I_g / n^2 [kg m^2]: the rigid body's inertia referred to the pinion."""
        return self.I_p + self.I_g / self.n ** 2


class TwoFlanges:
    """The two-flange gear pair (module docstring), in dimensionless time, torques held over each advance.

    State: the relative motion (x~, x~', phi) in ``integ`` (Eq. 31a's integrator over ``model``, a Model of
    its own whose torque unbalance this class sets), the mesh frequency ``omega`` = omega~ of the rigid body
    and its mesh phase ``Phi`` unwrapped (phi = Phi mod 2 pi; ``Phi0`` at the start). Shaft angles and speeds: :meth:`shafts`.
    """

    def __init__(self, params, fs: FlangeScales, rtol: float = 1e-8, atol: float = 1e-10,
                 max_steps: int = 50_000_000):
        self.model = Model(params)
        self.fs = fs
        sigma = self.model.params.sigma
        self.kappa = fs.eps * sigma / (1.0 + sigma)
        self.integ = Integrator(self.model, rtol=rtol, atol=atol, max_steps=max_steps)
        self.omega = 0.0
        self.Phi = self.Phi0 = 0.0      # the rigid body's mesh phase, unwrapped, and at the start
        # the two-knot frequency ramp and torque of an advance, allocated once (a co-simulation step
        # allocates nothing else)
        self._knots, self._pw, self._pT = np.zeros(2), np.zeros(2), np.zeros(2)

    def reset(self, x, v, phi, omega, t=0.0):
        """Start with the relative motion at (x, v, phi) and the rigid body at mesh frequency ``omega``."""
        omega = checks.real("omega", omega)
        self.integ.reset(t, x, v, phi, omega)
        self.omega, self.Phi = float(omega), float(phi)
        self.Phi0 = self.Phi

    def acceleration(self, Tp, Tgp):
        """d omega~ / dt~ of the rigid body for the torques T~p and T~gp (Tgp: the gear torque referred to the
        pinion, = T~p when balanced)."""
        return self.kappa * (Tp - Tgp)

    def advance(self, t1, Tp, Tgp):
        """Integrate to t1 with the torques T~p, T~gp held. Returns a FlangeStep; on failure nothing of the
        rigid body changes (the caller restores the integrator's state: get_state / set_state). A rigid-body speed that
        would turn negative in the interval is a ParameterError (the mesh runs one way)."""
        it = self.integ
        t0 = it.t
        a = self.acceleration(Tp, Tgp)
        w0, dt = self.omega, t1 - t0
        w1 = w0 + a * dt
        if not (w1 >= 0.0):
            raise ParameterError("torques", (Tp, Tgp), f"turn the rigid body backwards within the step (mesh "
                                                       f"frequency {w0:.6g} -> {w1:.6g})")
        if not dt > 0.0:
            raise ParameterError("t1", t1, f"must be > the current time {t0}")
        self.model.set_torque_unbalance(Tgp - Tp)
        # the kernel of Integrator.advance with the ramp omega~(t) from w0 to w1 (e~'' takes its slope)
        k, pw, pT = self._knots, self._pw, self._pT
        k[0], k[1], pw[0], pw[1], pT[0], pT[1] = t0, t1, w0, w1, Tp, Tp
        y = it.y
        if not 0.0 <= y[2] < _TWO_PI:
            y[2] = y[2] % _TWO_PI
        y[3] = y[4] = 0.0
        cross = []
        while True:
            st, t, h, reg, _, n_c, _, _ = _kernel.integrate_kernel(
                *it._consts, k, pw, pT, y, it.t, float(t1), it.h, it.region, it.rtol, it.atol, it.max_step,
                it.max_steps, it._no_eval, it._no_out, it._cross_buf, it._no_ext, it._no_pc, 0.0, it.counters)
            it.t, it.h, it.region = float(t), float(h), int(reg)
            if n_c:
                cross.append(it._cross_buf[:n_c].copy())
            if st != _kernel.BUFFER_FULL:
                break
        ok = st == _kernel.OK
        if ok:
            self.omega = w1
            self.Phi += (w0 + 0.5 * a * dt) * dt   # the exact phase of the linear ramp
        return FlangeStep(ok, int(st), MESSAGES[st], it.t,
                          np.concatenate(cross) if cross else it._cross_buf[:0])

    # -- shafts ---------------------------------------------------------------------------------
    def delta(self):
        """(delta~, delta~') = (x~ + e~, x~' + e~_phi omega~): the dynamic transmission error (Eq. 16) and its rate."""
        s = self.model.series(self.integ.phi)[:, 0]
        return self.integ.x + s[E], self.integ.v + s[E_PHI] * self.omega

    def shafts(self):
        """(pinion angle, pinion speed, gear angle, gear speed) in rad and rad/s (the FlangeScales' omega_n and
        z_p; angles from the start, where the rigid body's is 0)."""
        fs, sigma = self.fs, self.model.params.sigma
        d, dd = self.delta()
        q = fs.eps / (1.0 + sigma)                 # mesh phase per unit of delta~ of the pinion's share
        wz = fs.omega_n / fs.z_p
        P = self.Phi - self.Phi0
        return ((P + q * d) / fs.z_p, (self.omega + q * dd) * wz,
                (P - sigma * q * d) / (fs.n * fs.z_p), (self.omega - sigma * q * dd) * wz / fs.n)

    def momentum(self):
        """I_p theta_p' + (I_g / n) theta_g' = J theta_r' [kg m^2 rad/s]: what the torques change alone."""
        _, wp, _, wg = self.shafts()
        return self.fs.I_p * wp + self.fs.I_g / self.fs.n * wg

    def get_state(self) -> dict:
        return {"integ": self.integ.get_state(), "omega": self.omega, "Phi": self.Phi, "Phi0": self.Phi0}

    def set_state(self, st: dict):
        self.integ.set_state(st["integ"])
        self.omega, self.Phi, self.Phi0 = float(st["omega"]), float(st["Phi"]), float(st["Phi0"])


def integrate_flanges(params, fs: FlangeScales, x0, v0, omega0, t_knots, Tp, Tgp, phi0=0.0, rtol=1e-10,
                      atol=1e-12):
    """Monolithic integration of the two-flange pair with torques piecewise constant: T~p[i], T~gp[i] on
    [t_knots[i], t_knots[i+1]] (dimensionless). Returns an array of rows (t, x, v, omega, pinion angle, pinion
    speed, gear angle, gear speed) at the knots (SI angles and speeds, :meth:`TwoFlanges.shafts`)."""
    t_knots = np.asarray(t_knots, dtype=float)
    if t_knots.ndim != 1 or t_knots.size < 2 or np.any(np.diff(t_knots) <= 0):
        raise ParameterError("t_knots", t_knots.size, "must be at least 2 increasing times")
    m = TwoFlanges(params, fs, rtol=rtol, atol=atol)
    m.reset(x0, v0, phi0, omega0, t=float(t_knots[0]))
    rows = [(m.integ.t, m.integ.x, m.integ.v, m.omega, *m.shafts())]
    for i in range(t_knots.size - 1):
        r = m.advance(float(t_knots[i + 1]), float(Tp[i]), float(Tgp[i]))
        if not r.success:
            raise RuntimeError(f"integration failed at t = {r.t_final}: {r.message}")
        rows.append((m.integ.t, m.integ.x, m.integ.v, m.omega, *m.shafts()))
    return np.array(rows)
