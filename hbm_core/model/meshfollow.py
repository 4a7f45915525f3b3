"""The mesh of Eq. (31a) following a torque that varies in time: a gear pair with mesh data at several torques
(:class:`~hbm_core.model.meshdata.MeshByTorque`) integrated on the fixed scales of one reference torque.

A time integration keeps its scales (time 1 / omega_n, length b, force k_d1 b, torque b omega_n^2 I_p /
lambda_pd1) from the pair at a reference torque T_ref, while the mesh at the torque T has its own k_d1(T),
so omega_n(T) = r omega_n(T_ref), r^2 = k_d1(T) / k_d1(T_ref). Eq. (31a) of the pair at T, written in the
reference time t~_ref = r t~_T (d/dt~_T = d/dt~_ref / r) and multiplied by r^2, is

    x'' + 2 (r zeta_T) c g x' + g (r^2 k~_T) f / (1 + sigma) = (r^2 T~p_T) (lambda~_p + sigma lambda~_g) - e''

where r^2 T~p_T is the torque on the reference scale (the input divided by the reference torque scale, as
without a mesh), r^2 k~_T = k(phi; T) / k_d1(T_ref) (the stiffness rows on the reference scale) and r zeta_T
= zeta_ref sqrt(k_d1(T) / k_d1(T_ref)) for a damping ratio (c_d1 grows as sqrt(k_d1)), = zeta_ref for a
damping c_d1 [N s/m] (the same c). e / b, sigma, the radii and the switching levels do not change.

Each table's packed rows (the ``Model`` of ``GearPair.at_torque(T_i).dimensionless()``, rescaled so) are
linear in that table's SI coefficients, so blending them with the rule of ``GearPair.at_torque``
(:func:`~hbm_core.model.meshdata.torque_weights`, :func:`~hbm_core.model.meshdata.blend_rows`) is the packed
mesh of ``at_torque(T)``; only r zeta_T is not linear in T and is made from the blended k_d1.

Imports: numpy and the model layer (meshdata, equation, physical).
"""

from __future__ import annotations

import math

import numpy as np

from .equation import E, E_PHI, E_PHIPHI, KC, KD, Model, _RK, _ZETA
from .meshdata import blend_rows, torque_weights

#: the rows of Model.mean / A / B the mesh data change (stiffness on both flanks, TE and its derivatives)
ROWS = (KD, KC, E, E_PHI, E_PHIPHI)


class MeshFollower:
    """The packed mesh (Model.mean, A, B, P) of ``gear_pair`` at a torque, on the scales of ``gear_pair``
    itself (its T_p is the reference torque).

    :meth:`params` gives the reference Params with the series padded to the harmonics every table needs (so
    that the arrays keep their shape); :meth:`apply` writes the mesh at a torque into a Model's arrays in
    place (the integrator holds them) and returns the side: -1 below the tables' torques, +1 above (the end
    table's mesh is used: clamped), 0 within.
    """

    def __init__(self, gear_pair, x_switch=None, x_switch_g=None):
        mesh = gear_pair.mesh
        if mesh is None:
            raise ValueError("MeshFollower needs a gear pair with mesh data at several torques")
        self.torques = np.array(mesh.torques, dtype=float)
        self._switch = {k: v for k, v in (("x_switch", x_switch), ("x_switch_g", x_switch_g)) if v is not None}
        ref = gear_pair.dimensionless()
        self.k_ref = gear_pair.k_d1
        self.zeta_ref = float(ref.params.zeta)
        self.ratio = gear_pair.damping_ratio is not None
        at = [gear_pair.at_torque(float(T)) for T in mesh.torques]
        models = [Model(g.dimensionless().params.replace(**self._switch)) for g in at]
        self.K = max(m.A.shape[1] for m in models + [Model(ref.params)])
        self._ref_params = self._padded(ref.params.replace(**self._switch))
        rows = []
        for g, m in zip(at, models):
            r2 = g.k_d1 / self.k_ref
            mean, A, B = m.mean.copy(), self._pad(m.A), self._pad(m.B)
            for r, f in ((KD, r2), (KC, r2 * m.P[_RK])):   # k(phi; T) / k_d1(T_ref), P[_RK] folded in
                mean[r] *= f
                A[r] *= f
                B[r] *= f
            rows.append(np.concatenate([mean[list(ROWS)], A[list(ROWS)].ravel(), B[list(ROWS)].ravel()]))
        self.rows = np.array(rows)
        self._buf = np.empty(self.rows.shape[1])
        n, K = len(ROWS), self.K
        self._idx = np.array(ROWS)
        self._views = (self._buf[:n], self._buf[n: n + n * K].reshape(n, K), self._buf[n + n * K:].reshape(n, K))
        self.T = math.nan   # the torque last applied

    def _pad(self, a):
        out = np.zeros((a.shape[0], self.K))
        out[:, : a.shape[1]] = a
        return out

    def _padded(self, p):
        n = 2 * self.K
        return p.replace(**{k: tuple(getattr(p, k)) + (0.0,) * (n - len(getattr(p, k))) for k in ("k_d", "k_c", "e")})

    def params(self):
        """The reference Params (the pair at its T_p), its series padded to the harmonics of every table."""
        return self._ref_params

    def apply(self, model, T) -> int:
        """Write the mesh at the torque T [N m] into ``model`` (mean, A, B rows and P[_RK], P[_ZETA]) in
        place; returns the side (-1, 0, +1: below, within, above the tables' torques; outside, the end
        table's mesh)."""
        i, w, side = torque_weights(self.torques, float(T))
        blend_rows(self._buf, self.rows, i, w)
        mean, A, B = self._views
        model.mean[self._idx] = mean
        model.A[self._idx] = A
        model.B[self._idx] = B
        model.P[_RK] = 1.0                                     # folded into the coast rows
        model.P[_ZETA] = self.zeta_ref * (math.sqrt(model.mean[KD]) if self.ratio else 1.0)   # r zeta_T
        self.T = float(T)
        return side
