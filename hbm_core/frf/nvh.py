"""What an NVH engineer reads off a periodic solution, in SI where the scales are known.

From one period of the orbit (an HBM branch point's coefficients, or a time-integrated steady state):

* the dynamic transmission error DTE = b (x~ + e~) (Eq. 16: x = delta - e) [m, columns in µm];
* the dynamic mesh force W = k_d1 b W~, W~ of Eq. (31a) as :func:`hbm_core.model.equation.mesh_force`
  computes it (restoring + damping; the one equation of motion, not a second copy) [N];
* the dynamic factor max W / W_static, W_static = T_p / lambda_pd1 (= k_d1 b T~p (1 + sigma));
* the amplitudes (zero to peak) of the mesh orders 1..5 of DTE and force: the harmonics k = order x
  period of the solution period;
* the half orders 0.5, 1.5, ..., 4.5 of DTE and force (harmonics k = order x period, k an integer only for
  an even period: a period-2 orbit's own orders; exactly 0 on a period-one or other odd-period orbit, which
  has none). The quarter orders of a period-4 orbit are not columns: :func:`order_amplitudes` with
  ``denominator=4`` gives them.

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

from ..common import checks
from ..common.errors import ParameterError
from ..hbm import fourier
from ..model.equation import E, Model, mesh_force
from ..model.params import Params
from ..model.physical import Conversion, Scales
from ..results.branch import Branch, BranchPoint

ORDERS = 5
N_PER_MESH = 256
#: the half orders of the columns: 0.5, 1.5, ..., ORDERS - 0.5 (k/2 for odd k)
HALF_ORDERS = tuple(k / 2 for k in range(1, 2 * ORDERS, 2))

#: SI columns of a branch point or sweep point, in this order
SI_COLUMNS = (("rpm", "pinion speed [rpm]"), ("mesh_hz", "mesh frequency [Hz]"),
              ("dte_rms_um", "RMS of DTE - its mean [µm]"), ("dte_pp_um", "peak-to-peak DTE [µm]"),
              ("mean_deflection_um", "mean of DTE, from the centre of the backlash (+b: drive-flank contact) [µm]"),
              ("force_rms_N", "RMS of the dynamic mesh force W - its mean [N]"),
              ("force_max_N", "maximum mesh force [N]"),
              ("dynamic_factor", "max mesh force / static mesh force T_p / lambda_pd1 [1]")) \
    + tuple((f"dte_o{m}_um", f"amplitude of mesh order {m} of DTE [µm]") for m in range(1, ORDERS + 1)) \
    + tuple((f"force_o{m}_N", f"amplitude of mesh order {m} of the mesh force [N]") for m in range(1, ORDERS + 1)) \
    + tuple((f"dte_o{h:g}_um", f"amplitude of mesh order {h:g} of DTE [µm] (0 unless the period is even)")
            for h in HALF_ORDERS) \
    + tuple((f"force_o{h:g}_N", f"amplitude of mesh order {h:g} of the mesh force [N] (0 unless the period is even)")
            for h in HALF_ORDERS)
COLUMN_NAMES = tuple(c for c, _ in SI_COLUMNS)


@dataclass(slots=True)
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


# -- input checks of the public entries (ParameterError naming the input and its range) --------------------
def _check_params(params):
    if not isinstance(params, (Params, Model)):
        raise ParameterError("params", params, "must be a hbm_core.Params (the branch's) or a hbm_core.Model")
    return _model(params)


def _check_n_per_mesh(n_per_mesh):
    return checks.integer("n_per_mesh", n_per_mesh, 4, 65536)


def _check_coefficients(name, X):
    if not isinstance(X, np.ndarray) or X.ndim != 1 or X.size < 1 or X.size % 2 != 1:
        raise ParameterError(name, getattr(X, "shape", X), "must hold the 2R + 1 HBM coefficients (a branch "
                             "point computed or read with them)")
    if not np.all(np.isfinite(X)):
        raise ParameterError(name, "NaN/inf", "must be finite")
    return X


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
    """One solution period of a branch point's orbit: displacement, dynamic transmission error and mesh force.

    The HBM coefficients of the point are sampled uniformly over ``point.period`` mesh periods
    (``n_per_mesh`` samples per mesh period, the end point excluded); DTE = b (x~ + e~) (Eq. 16) and the
    mesh force W = k_d1 b W~ with W~ of Eq. (31a) (restoring + damping).

    Parameters
    ----------
    point : BranchPoint
        A point of a branch computed (or read) with its coefficients, e.g. ``branch.points[i]``.
    params : Params or Model
        The branch's parameters (``branch.params``).
    conversion : optional
        A gear pair's conversion (``GearPair.dimensionless()``) or a :class:`Scales` for SI output;
        None (default): dimensionless output.
    n_per_mesh : int, optional
        Samples per mesh period, 4 ... 65536 (at least 4R + 8 per solution period are taken).

    Returns
    -------
    TimeHistory
        Attributes ``t``, ``phi`` (mesh phase [rad]), ``x``, ``v``, ``dte``, ``force`` (arrays over the
        samples), ``omega``, ``period`` and ``si``. In SI (``si`` True): t [s], x [m], v [m/s], dte [m],
        force [N]; dimensionless otherwise: t~, x~, x~', x~ + e~, W~.

    Raises
    ------
    ParameterError
        If ``point`` is not a BranchPoint with finite coefficients, ``params`` not a Params or Model,
        ``conversion`` not a conversion, Scales or None, or ``n_per_mesh`` not an integer 4 ... 65536.

    See Also
    --------
    order_amplitudes : the mesh orders of a sampled period.
    branch_columns : the SI columns (DTE, force, orders) of every point of a branch.

    Examples
    --------
    The baseline's period-one orbit at omega~ = 0.31, sampled 128 times per mesh period:

    >>> import numpy as np, hbm_core as hc
    >>> p = hc.baseline()
    >>> br = hc.frequency_response(p, 0.3, 0.32, stability=False)
    >>> h = hc.time_history(br.points[-1], p, n_per_mesh=128)
    >>> h.x.shape, h.period, h.si
    ((128,), 1, False)
    >>> bool(np.allclose(h.dte - h.x, p.e[0] * np.cos(h.phi) + p.e[1] * np.sin(h.phi)))   # Eq. (16)
    True
    """
    if not isinstance(point, BranchPoint):
        raise ParameterError("point", point, "must be a hbm_core.BranchPoint (a point of a Branch)")
    model = _check_params(params)
    if conversion is not None and not isinstance(conversion, (Conversion, Scales)):
        raise ParameterError("conversion", conversion, "must be a gear pair's conversion "
                             "(GearPair.dimensionless()), a hbm_core.Scales or None")
    n_per_mesh = _check_n_per_mesh(n_per_mesh)
    X = _check_coefficients("point.X", np.asarray(point.X, dtype=float))
    R = (X.size - 1) // 2
    P = int(point.period)
    n = max(int(n_per_mesh) * P, 4 * R + 8)
    psi = 2.0 * np.pi * np.arange(n) / n
    x, dx, _ = fourier.trig_poly(psi, X, R)
    return _from_samples(model, P * psi, x, point.omega / P * dx, float(point.omega), P, _scales_of(conversion))


def order_amplitudes(signal, period: int, orders: int = ORDERS, denominator: int = 1) -> np.ndarray:
    """Zero-to-peak amplitudes of the mesh orders m / ``denominator``, m = 1 ... ``orders``, of one sampled
    solution period.

    Order q is the harmonic q x ``period`` of the DFT over the samples (a period-n orbit spans n mesh
    periods, so its orders are the multiples of 1/n: with ``denominator=2`` a period-2 orbit's orders 0.5,
    1, 1.5, ...). An order whose harmonic q x ``period`` is not an integer is 0 (a period-P orbit has no
    content there), as is an order at or beyond the samples' Nyquist limit.

    Parameters
    ----------
    signal : array_like of float
        Uniform samples of one solution period (end point excluded), time on the last axis, at least 2
        samples; any unit (e.g. DTE in m or µm, force in N).
    period : int
        Mesh periods the samples span (the solution's period), 1 ... 4096.
    orders : int, optional
        Number of orders, 1 ... 64.
    denominator : int, optional
        The orders' denominator n, 1 ... 64: orders 1/n, 2/n, ..., ``orders``/n (default 1: whole orders).

    Returns
    -------
    ndarray
        Shape ``signal.shape[:-1] + (orders,)``: the amplitudes, in the unit of ``signal``.

    Raises
    ------
    ParameterError
        If ``signal`` is not numeric, 0-dimensional, shorter than 2 samples or not finite, or ``period``,
        ``orders`` or ``denominator`` is not an integer in its range.

    Examples
    --------
    Orders 1 and 2 of 2 µm cos + 0.5 µm sin 2 over one mesh period, in µm:

    >>> import numpy as np, hbm_core as hc
    >>> phi = 2 * np.pi * np.arange(64) / 64
    >>> dte = 2.0 * np.cos(phi) + 0.5 * np.sin(2 * phi)
    >>> hc.order_amplitudes(dte, period=1, orders=3).round(12)
    array([2. , 0.5, 0. ])

    Over two mesh periods (a period-2 orbit) with 0.3 µm at order 0.5: orders 0.5, 1, 1.5 and 2:

    >>> phi2 = 4 * np.pi * np.arange(128) / 128
    >>> y = 0.3 * np.cos(phi2 / 2) + 2.0 * np.cos(phi2)
    >>> hc.order_amplitudes(y, period=2, orders=4, denominator=2).round(12)
    array([0.3, 2. , 0. , 0. ])
    """
    try:
        complex_ = np.iscomplexobj(signal)   # float() of it would drop the imaginary part (a ComplexWarning)
    except (TypeError, ValueError):          # not one array (ragged): refused below
        complex_ = False
    if complex_:
        raise ParameterError("signal", "complex", "must be real (samples of one period); give .real or abs() of it")
    try:
        y = np.asarray(signal, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("signal", signal, "must be an array of real numbers (samples of one period)") from None
    if y.ndim < 1 or y.shape[-1] < 2:
        raise ParameterError("signal", getattr(signal, "shape", signal), "must be an array with at least 2 "
                             "samples on its last axis (one solution period)")
    if not np.all(np.isfinite(y)):
        raise ParameterError("signal", "NaN/inf", "must be finite")
    period = checks.integer("period", period, 1, 4096)
    orders = checks.integer("orders", orders, 1, 64)
    denominator = checks.integer("denominator", denominator, 1, 64)
    n = y.shape[-1]
    scale = np.ones(y.shape[:-1])
    if np.max(np.abs(y)) > 1e300:   # samples near the float limit: the DFT of y over its largest magnitude
        scale = np.max(np.abs(y), axis=-1)
        scale = np.where(scale > 0, scale, 1.0)
        y = y / scale[..., None]
    c = np.fft.rfft(y, axis=-1) / n
    out = np.zeros(y.shape[:-1] + (orders,))
    with np.errstate(over="ignore"):
        for m in range(1, orders + 1):
            k, rest = divmod(m * int(period), denominator)
            if rest == 0 and 2 * k < n:
                out[..., m - 1] = 2.0 * np.abs(c[..., k]) * scale
    if not np.all(np.isfinite(out)):
        raise ParameterError("signal", "near the float limit", "has order amplitudes beyond the float range")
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
    half = 2 * len(HALF_ORDERS)   # orders 0.5, 1, 1.5, ...: the odd ones are the half orders
    for q, a in zip(HALF_ORDERS, np.moveaxis(order_amplitudes(dte, h.period, half, 2)[..., 0::2], -1, 0)):
        d[f"dte_o{q:g}_um"] = a * um
    for q, a in zip(HALF_ORDERS, np.moveaxis(order_amplitudes(w, h.period, half, 2)[..., 0::2], -1, 0)):
        d[f"force_o{q:g}_N"] = a
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in d.items()}


def _speeds(conversion, omega):
    return {"rpm": conversion.rpm_from_omega(omega), "mesh_hz": conversion.mesh_hz_from_omega(omega)}


def point_columns(point, params, conversion, n_per_mesh: int = N_PER_MESH) -> dict:
    """The SI columns (:data:`SI_COLUMNS`) of one BranchPoint; ``conversion`` a Conversion."""
    h = time_history(point, params, conversion, n_per_mesh)
    return {k: float(v) for k, v in (_speeds(conversion, point.omega) | metrics(h, conversion.static_force)).items()}


def branch_columns(branch, conversion, n_per_mesh: int = N_PER_MESH) -> dict:
    """The SI columns of every point of a branch: speed, dynamic transmission error, mesh force, orders.

    Per point, from one solution period of its orbit (:func:`time_history`): ``rpm`` (pinion speed [rpm]),
    ``mesh_hz`` [Hz], ``dte_rms_um``, ``dte_pp_um``, ``mean_deflection_um`` (DTE = b (x~ + e~), Eq. 16,
    in µm), ``force_rms_N``, ``force_max_N`` (mesh force W = k_d1 b W~ of Eq. 31a [N]), ``dynamic_factor``
    (max W / (T_p / lambda_pd1) [1]), the amplitudes of mesh orders 1 ... 5, ``dte_o1_um`` ... [µm] and
    ``force_o1_N`` ... [N], and of the half orders 0.5 ... 4.5, ``dte_o0.5_um`` ... and ``force_o0.5_N`` ...
    (non-zero on the period-2 and period-4 branches of ``period_doubling_depth``, 0 on period one). All points of a branch share the period and R, so the orbits are one matrix
    product (points x samples) and the mesh series are evaluated once for the whole branch.

    Parameters
    ----------
    branch : Branch
        A branch computed for the gear pair's dimensionless parameters (``conversion.params``).
    conversion
        The gear pair's conversion, ``GearPair.dimensionless()`` (its scales, speeds and static force).
    n_per_mesh : int, optional
        Samples per mesh period, 4 ... 65536.

    Returns
    -------
    dict of str to ndarray
        Column name (with its unit) -> array over ``branch.points`` (empty arrays for an empty branch).

    Raises
    ------
    ParameterError
        If ``branch`` is not a Branch, ``conversion`` not a gear pair's conversion, ``n_per_mesh`` not an
        integer 4 ... 65536, or a point lacks finite coefficients.

    See Also
    --------
    time_history : one period of one point's orbit.

    Examples
    --------
    The light-load final drive (9/41 teeth) at pinion speeds about 1800-1900 rpm:

    >>> import hbm_core as hc
    >>> conv = hc.gear_pair_preset("light-load").dimensionless()
    >>> w0, w1 = conv.omega_from_rpm(1800.0), conv.omega_from_rpm(1900.0)
    >>> br = hc.frequency_response(conv.params, w0, w1, stability=False)
    >>> cols = hc.branch_columns(br, conv, n_per_mesh=64)
    >>> round(float(cols["rpm"][0]), 6), round(float(cols["rpm"][-1]), 6)
    (1800.0, 1900.0)
    >>> bool(abs(cols["mesh_hz"][0] - 1800.0 * 9 / 60) < 1e-6)   # mesh Hz = z_p rpm / 60
    True
    >>> bool((cols["dte_o1_um"] > 0).all() and (cols["dynamic_factor"] > 1).all())
    True
    """
    if not isinstance(branch, Branch):
        raise ParameterError("branch", branch, "must be a hbm_core.Branch")
    if not isinstance(conversion, Conversion):
        raise ParameterError("conversion", conversion, "must be a gear pair's conversion (GearPair.dimensionless())")
    n_per_mesh = _check_n_per_mesh(n_per_mesh)
    pts = branch.points
    if not pts:
        return {c: np.zeros(0) for c in COLUMN_NAMES}
    model = Model(branch.params)
    P = int(pts[0].period)
    Xs = np.array([p.X for p in pts], dtype=float)
    if Xs.ndim != 2 or Xs.shape[1] < 1 or any(int(p.period) != P for p in pts):
        rows = [point_columns(p, model, conversion, n_per_mesh) for p in pts]
        return {c: np.array([r[c] for r in rows], dtype=float) for c in COLUMN_NAMES}
    _check_coefficients("branch.points[0].X", Xs[0])
    if not np.all(np.isfinite(Xs)):
        raise ParameterError("branch.points[].X", "NaN/inf", "must be finite")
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


@dataclass(frozen=True, slots=True)
class SIColumns:
    """The SI columns of a gear pair as a branch's record hook (a ``results.branch.PointRecord``):
    ``frequency_response(conv.params, ..., record=SIColumns(conv))`` computes them as part of the run, and
    the run's provenance holds what rebuilds them (the gear pair's fields, ``n_per_mesh``).

    ``conversion``: the gear pair's :class:`~hbm_core.model.physical.Conversion`; ``n_per_mesh``: samples
    per mesh period of the orbit (:func:`hbm_core.branch_columns`)."""

    conversion: Conversion
    n_per_mesh: int = N_PER_MESH

    KIND = "si_columns"

    def __post_init__(self):
        if not isinstance(self.conversion, Conversion):
            raise ParameterError("conversion", self.conversion,
                                 "must be a gear pair's conversion (GearPair.dimensionless())")
        _check_n_per_mesh(self.n_per_mesh)

    def __repr__(self):   # the provenance's call shows this: the gear pair itself is in the inputs
        return f"SIColumns(n_per_mesh={self.n_per_mesh})"

    def columns(self, branch) -> dict:
        return branch_columns(branch, self.conversion, self.n_per_mesh)

    def settings(self) -> dict:
        return {"kind": self.KIND, "n_per_mesh": int(self.n_per_mesh), "columns": list(COLUMN_NAMES)}

    def physical(self) -> dict:
        c = self.conversion
        return {"gear_pair": c.gear_pair.to_dict(), "scales": c.scales.to_dict(), "zero": list(c.zero),
                "static_force_N": c.static_force}

    @classmethod
    def from_settings(cls, settings: dict, physical: dict) -> "SIColumns":
        """The record of ``settings()`` for the gear pair of ``physical`` (a branch's), its scales checked
        against the recorded ones (a conversion that changed would give other columns)."""
        from ..model.physical import gear_pair_from_dict
        if settings.get("kind") != cls.KIND:
            raise ParameterError("record.kind", settings.get("kind"), f'must be "{cls.KIND}"')
        rec = cls(gear_pair_from_dict(physical["gear_pair"]).dimensionless(), settings["n_per_mesh"])
        if rec.physical() != physical:
            raise ParameterError("physical", "the recorded gear pair", "converts to other scales with this "
                                 "version of hbm_core than the recorded ones: the columns would differ")
        return rec


def attach(branch, conversion, n_per_mesh: int = N_PER_MESH):
    """The SI columns of a branch computed without them, after the run.

    Fills ``branch.columns`` (and those of its period-n and detached branches) with the columns of
    :func:`hbm_core.branch_columns` (rpm, mesh Hz, DTE [µm], mesh force [N], the dynamic factor, the orders
    and half orders) and ``branch.physical`` with the gear pair, its scales and the excitation terms that
    were zero. The same as ``frequency_response(..., record=SIColumns(conversion, n_per_mesh))``, which
    records them as part of the run (and in its provenance).

    Parameters
    ----------
    branch : Branch
        A frequency response of ``conversion.params``.
    conversion : Conversion
        The gear pair's conversion, ``GearPair.dimensionless()``.
    n_per_mesh : int, optional
        Samples per mesh period of each orbit, 4 ... 65536.

    Returns
    -------
    Branch
        ``branch`` itself, its columns filled.

    Raises
    ------
    ParameterError
        If ``conversion`` is not a gear pair's conversion or ``n_per_mesh`` not an integer 4 ... 65536.

    Examples
    --------
    >>> import hbm_core as hc
    >>> from hbm_core.frf import nvh
    >>> conv = hc.gear_pair_preset("light-load").dimensionless()
    >>> br = hc.frequency_response(conv.params, 0.5, 0.6, stability=False)
    >>> br = nvh.attach(br, conv, n_per_mesh=64)
    >>> round(float(br.columns["rpm"][0]), 3), "dte_o0.5_um" in br.columns, br.physical["gear_pair"]["z_p"]
    (3779.72, True, 9)
    """
    from ..results.branch import record_points
    return record_points(branch, SIColumns(conversion, n_per_mesh))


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
