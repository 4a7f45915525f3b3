"""Co-simulation stepping of Eq. (31a): what the FMU does, without FMI.

Time, frequency and torque are dimensionless unless physical ``scales`` are
given; then the co-simulation time is in s, the mesh frequency in rad/s, the
torque in N m, and the physical outputs (DTE in m, mesh force in N) are set.
Inputs are held constant over a communication step (FMI 2 co-simulation
semantics); the mesh phase is integrated, so frequency ramps are exact in phase.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError
from .initial import NoSolution, start_state
from .model import E, Model, mesh_force
from .physical import Scales
from .timedomain import Integrator


class GearPairCoSim:
    def __init__(self, params, scales: Scales | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                 max_step: float = math.inf, max_steps_per_step: int = 2_000_000):
        self.model = Model(params)
        self.params = params
        self.scales = scales
        if scales is not None:
            for name in ("omega_n", "length"):
                v = getattr(scales, name)
                if not (math.isfinite(v) and v > 0):
                    raise ParameterError(name if name != "length" else "b", v, "must be > 0 for physical units")
        self.integ = Integrator(self.model, rtol=rtol, atol=atol, max_step=max_step, max_steps=max_steps_per_step)
        lv = list(self.model.levels)
        self._i_plus, self._i_minus = lv.index(1.0), lv.index(-1.0)
        self.t0 = 0.0
        self.impacts = 0
        self.started = False
        self.start_info = None
        self._out = None

    # -- units --------------------------------------------------------------------------------
    def dimless_time(self, t):
        return (t - self.t0) * (self.scales.omega_n if self.scales else 1.0)

    def dimless_omega(self, w):
        return w / self.scales.omega_n if self.scales else w

    def dimless_torque(self, T):
        if self.scales is None:
            return T
        if not (math.isfinite(self.scales.torque) and self.scales.torque > 0):
            raise ParameterError("torque scale", self.scales.torque,
                                 "physical torque input needs I_p and lambda_pd1 (or a [physical] table)")
        return T / self.scales.torque

    # -- lifecycle ----------------------------------------------------------------------------
    def start(self, t0, omega, Tp, init="rest", x0=None, v0=0.0, phi0=0.0, rule="stable-max",
              harmonics=24, omega_range=(0.2, 2.5)) -> str:
        """Set the initial state at FMU time t0. Returns a description for the log.

        init: "rest" (static deflection), "state" (x0, v0), "hbm" (an HBM steady state, see hbm_core.initial).
        Raises ParameterError or initial.NoSolution.
        """
        self.t0 = float(t0)
        w = self.dimless_omega(omega)
        T = self.dimless_torque(Tp)
        for name, v in (("omega", w), ("Tp", T), ("phi0", phi0)):
            if not math.isfinite(v):
                raise ParameterError(name, v, "must be finite")
        if w < 0:
            raise ParameterError("omega", w, "must be >= 0")
        self.impacts = 0
        if init == "rest":
            x = self.model.static_deflection() if T == self.model.Tp else Model(self.params.replace(Tp=T)).static_deflection()
            self.integ.reset(0.0, x, 0.0, phi0, w)
            self._out = None
            msg = f"start at rest: static deflection x = {x:.8g}"
        elif init == "state":
            if x0 is None or not math.isfinite(x0) or not math.isfinite(v0):
                raise ParameterError("x0, v0", (x0, v0), "must be finite for init = state")
            self.integ.reset(0.0, x0, v0, phi0, w)
            self._out = None
            msg = f"start at the given state x = {x0:.8g}, v = {v0:.8g}"
        elif init == "hbm":
            if w <= 0:
                raise ParameterError("omega", w, "must be > 0 for init = hbm")
            p = self.params if T == self.params.Tp else self.params.replace(Tp=T)
            st = start_state(p, w, phi0, rule, harmonics, omega_range)
            self.integ.reset(0.0, st.x, st.v, st.phase, w)
            self._out = None
            self.start_info = st
            msg = st.describe()
        else:
            raise ParameterError("init", init, 'must be "rest", "state" or "hbm"')
        self.started = True
        return msg

    def step(self, t, h, omega, Tp):
        """Advance from FMU time t to t + h with inputs held. Returns (ok, message, n_impacts_in_step).

        On failure the state is rolled back to t.
        """
        if not self.started:
            return False, "doStep before initialisation", 0
        if not (math.isfinite(h) and h > 0):
            return False, f"communication step size {h!r} must be > 0", 0
        t_now = self.integ.t
        t_req = self.dimless_time(t)
        if abs(t_req - t_now) > 1e-9 * max(1.0, abs(t_now)) * 10:
            return False, (f"doStep from t = {t!r}, but the FMU is at t = {self.fmu_time():.12g} "
                           f"(steps must continue from the last communication point)"), 0
        w = float(self.dimless_omega(omega))
        T = float(self.dimless_torque(Tp))
        if not (math.isfinite(w) and math.isfinite(T)):
            return False, f"non-finite input: mesh frequency {omega!r}, torque {Tp!r}", 0
        if w < 0:
            return False, f"mesh frequency {omega!r} must be >= 0", 0
        t1 = self.dimless_time(t + h)
        saved = (self.integ.t, self.integ.y.copy(), self.integ.h, self.integ.region)
        self._out = None
        res = self.integ.advance(t1, w, T)
        if not res.success:
            self.integ.t, self.integ.y, self.integ.h, self.integ.region = saved
            return False, f"time integration failed at t = {self.fmu_time(res.t):.12g}: {res.message}", 0
        n_imp = 0
        if res.crossings.size:
            lev = res.crossings[:, 1].astype(int)
            d = res.crossings[:, 2]
            n_imp = int(np.sum((lev == self._i_plus) & (d > 0)) + np.sum((lev == self._i_minus) & (d < 0)))
            self.impacts += n_imp
        return True, "", n_imp

    def fmu_time(self, t_dimless=None):
        t = self.integ.t if t_dimless is None else t_dimless
        return self.t0 + t / (self.scales.omega_n if self.scales else 1.0)

    # -- outputs ------------------------------------------------------------------------------
    @property
    def x(self):
        return self.integ.x

    @property
    def v(self):
        return self.integ.v

    @property
    def phase(self):
        return float(np.mod(self.integ.phi, 2 * np.pi))

    @property
    def contact(self) -> int:
        x = self.integ.x
        return 1 if x >= 1.0 else (-1 if x <= -1.0 else 0)

    def _derived(self):
        """(DTE, mesh force) at the current state, computed once per step on demand."""
        if self._out is None:
            m = self.model
            s = m.series(np.array([self.integ.phi]))
            hi, lo, up, _ = m.region_flags[self.integ.region]
            self._out = (float(self.integ.x + s[E, 0]),
                         float(mesh_force(s[:, 0], self.integ.x, self.integ.v, hi, lo, up, m.P)))
        return self._out

    @property
    def dte(self) -> float:
        return self._derived()[0]

    @property
    def mesh_force(self) -> float:
        return self._derived()[1]

    @property
    def dte_m(self) -> float:
        return self.dte * self.scales.length if self.scales else 0.0

    @property
    def mesh_force_N(self) -> float:
        if self.scales is None or not math.isfinite(self.scales.force):
            return 0.0
        return self.mesh_force * self.scales.force

    # -- state ----------------------------------------------------------------------------------
    def get_state(self) -> dict:
        return {"integ": self.integ.get_state(), "t0": self.t0, "impacts": self.impacts, "started": self.started}

    def set_state(self, st: dict):
        self._out = None
        self.integ.set_state(st["integ"])
        self.t0 = float(st["t0"])
        self.impacts = int(st["impacts"])
        self.started = bool(st["started"])
