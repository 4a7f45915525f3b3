"""What an NVH engineer reads off a periodic solution, in SI where the scales are known (issue 20).

From one period of the orbit (an HBM branch point's coefficients, or a time-integrated steady state):

* the dynamic transmission error DTE = b (x~ + e~) (Eq. 16: x = delta - e) [m, columns in um];
* the dynamic mesh force W = k_d1 b W~, W~ of Eq. (31a) as :func:`hbm_core.model.equation.mesh_force`
  computes it (restoring + damping; the one equation of motion, not a second copy) [N];
* the dynamic factor max W / W_static, W_static = T_p / lambda_pd1 (= k_d1 b T~p (1 + sigma));
* the amplitudes (zero to peak) of the mesh orders 1..5 of DTE and force: the harmonics k = order x
  period of the solution period (a period-n orbit also has sub-orders k/n, not listed).

The orbit is sampled uniformly (``n_per_mesh`` samples per mesh period). For an HBM point x~ is a trig
polynomial of degree R, so its mean, RMS and order amplitudes from these samples are exact (the DFT of
more than 2R samples); extremes and the force (kinked at contact loss) carry the sampling error,
relative (pi / n_per_mesh)^2 / 2 ~ 1e-4 at the default 256.

Column names carry their unit; without scales (a dimensionless run) the SI columns are not produced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hbm import fourier
from ..model.equation import E, Model, mesh_force

ORDERS = 5
N_PER_MESH = 256

#: SI columns of a branch point or sweep point, in this order
SI_COLUMNS = (("rpm", "pinion speed [rpm]"), ("mesh_hz", "mesh frequency [Hz]"),
              ("dte_rms_um", "RMS of DTE - its mean [um]"), ("dte_pp_um", "peak-to-peak DTE [um]"),
              ("mean_deflection_um", "mean of DTE, from the centre of the backlash (+b: drive-flank contact) [um]"),
              ("force_rms_N", "RMS of the dynamic mesh force W - its mean [N]"),
              ("force_max_N", "maximum mesh force [N]"),
              ("dynamic_factor", "max mesh force / static mesh force T_p / lambda_pd1 [1]")) \
    + tuple((f"dte_o{m}_um", f"amplitude of mesh order {m} of DTE [um]") for m in range(1, ORDERS + 1)) \
    + tuple((f"force_o{m}_N", f"amplitude of mesh order {m} of the mesh force [N]") for m in range(1, ORDERS + 1))
COLUMN_NAMES = tuple(c for c, _ in SI_COLUMNS)


@dataclass
class TimeHistory:
    """One period of an orbit. SI (``si`` True): t [s], x [m], v = dx/dt [m/s], dte [m], force [N];
    dimensionless otherwise: t~, x~, x~', DTE~ = x~ + e~, W~ = W / (k_d1 b). ``phi``: mesh phase [rad]."""

    t: np.ndarray
    phi: np.ndarray
    x: np.ndarray
    v: np.ndarray
    dte: np.ndarray
    force: np.ndarray
    omega: float
    period: int
    si: bool


def _model(params):
    return params if isinstance(params, Model) else Model(params)


def _scales_of(conversion):
    return None if conversion is None else getattr(conversion, "scales", conversion)


def _from_samples(model, phi, x, v, omega, period, scales) -> TimeHistory:
    """DTE and mesh force at the samples (Eq. 16, Eq. 31a's mesh force), scaled to SI if ``scales``."""
    s = model.series(phi)                       # once for both (the series dominate the cost)
    dte = x + s[E]                              # Eq. (16): x = delta - e
    hi, lo, up, _ = model.flags(x)
    w = mesh_force(s, x, v, hi, lo, up, model.P)
    t = phi / omega
    if scales is None:
        return TimeHistory(t, phi, x, v, dte, w, omega, period, False)
    b, F, T = scales.length, scales.force, scales.time
    return TimeHistory(t * T, phi, x * b, v * b / T, dte * b, w * F, omega, period, True)


def time_history(point, params, conversion=None, n_per_mesh: int = N_PER_MESH) -> TimeHistory:
    """A BranchPoint's orbit over one solution period (``point.period`` mesh periods), ``n_per_mesh``
    samples per mesh period, end point excluded. ``params``: the branch's Params (or Model);
    ``conversion``: a :class:`hbm_core.model.physical.Conversion` or Scales for SI (None: dimensionless)."""
    model = _model(params)
    X = np.asarray(point.X, dtype=float)
    if X.size < 1:
        raise ValueError("the point has no coefficients (branch.json written without them)")
    R = (X.size - 1) // 2
    P = int(point.period)
    n = max(int(n_per_mesh) * P, 4 * R + 8)
    psi = 2.0 * np.pi * np.arange(n) / n
    x, dx, _ = fourier.trig_poly(psi, X, R)
    return _from_samples(model, P * psi, x, point.omega / P * dx, float(point.omega), P, _scales_of(conversion))


def order_amplitudes(signal, period: int, orders: int = ORDERS) -> np.ndarray:
    """Zero-to-peak amplitudes of mesh orders 1..orders of one solution period of uniform samples (the
    signal's unit; the last axis is time): |harmonic order x period| of the DFT, 0 at and beyond the
    samples' Nyquist limit."""
    y = np.asarray(signal, dtype=float)
    n = y.shape[-1]
    c = np.fft.rfft(y, axis=-1) / n
    out = np.zeros(y.shape[:-1] + (orders,))
    for m in range(1, orders + 1):
        k = m * int(period)
        if 2 * k < n:
            out[..., m - 1] = 2.0 * np.abs(c[..., k])
    return out


def metrics(h: TimeHistory, static_force: float | None = None) -> dict:
    """The columns of :data:`SI_COLUMNS` but the speeds, from one period of an SI time history (arrays
    with time on the last axis give arrays)."""
    d = {}
    um = 1e6
    dte, w = h.dte, h.force
    mean = np.mean(dte, axis=-1)
    d["dte_rms_um"] = np.sqrt(np.mean((dte - mean[..., None]) ** 2, axis=-1)) * um
    d["dte_pp_um"] = np.ptp(dte, axis=-1) * um
    d["mean_deflection_um"] = mean * um
    d["force_rms_N"] = np.std(w, axis=-1)
    fmax = np.max(w, axis=-1)
    d["force_max_N"] = fmax
    d["dynamic_factor"] = fmax / static_force if static_force else np.full_like(fmax, math.nan)
    for m, a in enumerate(np.moveaxis(order_amplitudes(dte, h.period), -1, 0), 1):
        d[f"dte_o{m}_um"] = a * um
    for m, a in enumerate(np.moveaxis(order_amplitudes(w, h.period), -1, 0), 1):
        d[f"force_o{m}_N"] = a
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in d.items()}


def _speeds(conversion, omega):
    return {"rpm": conversion.rpm_from_omega(omega), "mesh_hz": conversion.mesh_hz_from_omega(omega)}


def point_columns(point, params, conversion, n_per_mesh: int = N_PER_MESH) -> dict:
    """The SI columns (:data:`SI_COLUMNS`) of one BranchPoint; ``conversion`` a Conversion."""
    h = time_history(point, params, conversion, n_per_mesh)
    return {k: float(v) for k, v in (_speeds(conversion, point.omega) | metrics(h, conversion.static_force)).items()}


def branch_columns(branch, conversion, n_per_mesh: int = N_PER_MESH) -> dict:
    """The SI columns of every point of ``branch`` as arrays (name with unit -> array): rpm, mesh Hz,
    DTE RMS/peak-to-peak/mean [um], mesh force RMS/max [N], dynamic factor, order amplitudes [um], [N].

    All points of a branch share the period and R, so the orbits are one matrix product (points x
    samples) and the mesh series are evaluated once for the whole branch."""
    pts = branch.points
    if not pts:
        return {c: np.zeros(0) for c in COLUMN_NAMES}
    model = Model(branch.params)
    P = int(pts[0].period)
    Xs = np.array([p.X for p in pts], dtype=float)
    if Xs.ndim != 2 or Xs.shape[1] < 1 or any(int(p.period) != P for p in pts):
        rows = [point_columns(p, model, conversion, n_per_mesh) for p in pts]
        return {c: np.array([r[c] for r in rows], dtype=float) for c in COLUMN_NAMES}
    R = (Xs.shape[1] - 1) // 2
    n = max(int(n_per_mesh) * P, 4 * R + 8)
    psi = 2.0 * np.pi * np.arange(n) / n
    omega = np.array([p.omega for p in pts])
    # einsum, not @: a small product through a threaded BLAS on a loaded machine took 40-70 ms, einsum 1 ms
    x = np.einsum("pj,nj->pn", Xs, fourier.basis(psi, R))
    v = (omega / P)[:, None] * np.einsum("pj,nj->pn", Xs, fourier.basis(psi, R, 1))
    h = _from_samples(model, P * psi, x, v, omega[:, None], P, _scales_of(conversion))
    out = _speeds(conversion, omega) | metrics(h, conversion.static_force)
    return {c: np.asarray(out[c], dtype=float) for c in COLUMN_NAMES}


def attach(branch, conversion, n_per_mesh: int = N_PER_MESH):
    """Fill ``branch.columns`` (and its sub-branches') with the SI columns and ``branch.physical`` with the
    gear pair, its scales and the excitation terms that were zero; returns the branch."""
    for b in branch.all_branches():
        b.columns = branch_columns(b, conversion, n_per_mesh)
    branch.physical = {"gear_pair": conversion.gear_pair.to_dict(), "scales": conversion.scales.to_dict(),
                       "zero": list(conversion.zero), "static_force_N": conversion.static_force}
    return branch


def sweep_time_history(point, params, conversion=None, n_per_mesh: int = N_PER_MESH, rtol: float = 1e-10,
                       atol: float = 1e-12) -> TimeHistory | None:
    """One period of a periodic SweepPoint, integrated again from its final state (phase 0): ``period``
    mesh periods, ``n_per_mesh`` samples each. None for a motion that is not periodic (period 0)."""
    from ..timedomain.integrator import integrate
    P = int(point.period)
    if P < 1:
        return None
    model = _model(params)
    n = int(n_per_mesh) * P
    T = P * 2.0 * np.pi / point.omega
    te = T * np.arange(n) / n
    r = integrate(model, point.x0, point.v0, (0.0, T), omega=float(point.omega), t_eval=te, rtol=rtol, atol=atol)
    if not r.success:
        return None
    y = r.y_eval
    return _from_samples(model, point.omega * te, y[:, 0], y[:, 1], float(point.omega), P, _scales_of(conversion))


def sweep_columns(points, params, conversion, n_per_mesh: int = N_PER_MESH) -> list:
    """The SI columns of each SweepPoint (a dict each; NaN for a motion that is not periodic)."""
    model = _model(params)
    out = []
    for p in points:
        h = sweep_time_history(p, model, conversion, n_per_mesh)
        row = _speeds(conversion, p.omega)
        if h is None:
            row |= {c: math.nan for c in COLUMN_NAMES if c not in row}
        else:
            row |= metrics(h, conversion.static_force)
        out.append({k: float(v) for k, v in row.items()})
    return out
