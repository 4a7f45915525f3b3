"""Run-up and run-down as on a test rig: time integration of Eq. (31a) through a speed ramp, with order
tracking of the mesh orders and a waterfall.

The mesh frequency follows a :class:`~hbm_core.timedomain.integrator.Profile` ramp (the integrator integrates
the mesh phase, phi' = omega~, so the orders stay exact in phase through the ramp). Order tracking is
computed in the phase domain: the DTE (b (x~ + e~), Eq. 16) is resampled at equal phase steps, and each
window of ``window`` mesh periods gives the Fourier coefficients of orders 1..n over that window (zero
to peak amplitudes), placed at the speed of the window's centre. The waterfall is a short-time Fourier
transform (Blackman-Harris window, each block's DC and drift removed: :func:`waterfall`) of the DTE in time.

Rates are dimensionless here (d omega~ / d t~); :func:`rate_from_rpm_per_s` converts a rate in pinion rpm/s
with a gear pair's scales: d omega~/d t~ = z_p (2 pi / 60) rate / omega_n^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from ..model.equation import Model
from ..model.params import Params
from .integrator import Integrator, Profile


@dataclass(slots=True)
class RunUp:
    """A run-up (``direction`` "up") or run-down ("down"), dimensionless; in rpm and µm: :meth:`in_si`.

    Attributes
    ----------
    direction : str
        "up" or "down".
    rate : float
        abs(d omega~ / d t~) of the ramp.
    omega : ndarray
        Dimensionless mesh frequency at the centre of each tracking window.
    orders : ndarray
        (n_windows, n_orders) zero-to-peak DTE amplitudes of mesh orders 1 ... n, in x~ units (times b: m).
    spectrum_t, spectrum_omega_t : ndarray
        The waterfall's block centres (t~) and the mesh frequency omega~ there.
    spectrum_freq : ndarray
        The waterfall's angular frequencies, in units of omega_n.
    spectrum : ndarray
        (n_blocks, n_freq) DTE amplitude spectrum (x~ units) of each block.
    success, message : bool, str
        Whether the integration reached the end.
    periods : float
        Mesh periods of the ramp.
    half_orders : ndarray
        (n_windows, n_orders) amplitudes of the half orders 0.5, 1.5, ..., n_orders - 0.5 over the same
        windows (x~ units): a period-2 motion's own orders; NaN for an odd ``window`` (a window then holds
        no whole period of them).
    """

    direction: str
    rate: float
    omega: np.ndarray
    orders: np.ndarray
    spectrum_t: np.ndarray
    spectrum_omega_t: np.ndarray
    spectrum_freq: np.ndarray
    spectrum: np.ndarray
    success: bool
    message: str
    periods: float
    half_orders: np.ndarray | None = None

    def in_si(self, conversion, rate_rpm_s: float | None = None) -> "RunUpSI":
        """The run in an engineer's units: pinion rpm, DTE order amplitudes [µm], waterfall against rpm
        and frequency [Hz] (``conversion``: a hbm_core.model.physical.Conversion)."""
        b = conversion.gear_pair.b
        hz = conversion.scales.omega_n / (2 * math.pi)
        half = None if self.half_orders is None else self.half_orders * b * 1e6
        return RunUpSI(self.direction, rate_rpm_s if rate_rpm_s is not None else math.nan,
                       conversion.rpm_from_omega(self.omega), self.orders * b * 1e6,
                       conversion.rpm_from_omega(self.spectrum_omega_t), self.spectrum_freq * hz,
                       self.spectrum * b * 1e6, float(conversion.mesh_hz_from_omega(1.0) / conversion.rpm_from_omega(1.0)),
                       self.success, self.message, half, float(hz), float(conversion.rpm_from_omega(1.0)))


@dataclass(slots=True)
class RunUpSI:
    """A run in SI (:meth:`RunUp.in_si`).

    Attributes
    ----------
    direction : str
        "up" or "down".
    rate_rpm_s : float
        The ramp's rate [rpm/s] (NaN if not given to ``in_si``).
    rpm : ndarray
        Pinion speed [rpm] at each tracking window's centre.
    orders : ndarray
        (n_windows, n_orders) DTE amplitudes of mesh orders 1 ... n [µm].
    spectrum_rpm, spectrum_hz, spectrum : ndarray
        The waterfall: block speeds [rpm], frequencies [Hz], (n_blocks, n_freq) amplitudes [µm].
    hz_per_rpm : float
        Mesh Hz per pinion rpm, z_p / 60.
    success, message : bool, str
        Whether the integration reached the end.
    half_orders : ndarray
        (n_windows, n_orders) DTE amplitudes of the half orders 0.5, 1.5, ... [µm].
    f_n_hz : float
        The mesh mode's natural frequency omega_n / (2 pi) [Hz] (Eq. 18c).
    rpm_at_fn : float
        The pinion speed whose mesh frequency is f_n [rpm]: order q crosses f_n at rpm_at_fn / q.
    """

    direction: str
    rate_rpm_s: float
    rpm: np.ndarray
    orders: np.ndarray
    spectrum_rpm: np.ndarray
    spectrum_hz: np.ndarray
    spectrum: np.ndarray
    hz_per_rpm: float
    success: bool
    message: str
    half_orders: np.ndarray | None = None
    f_n_hz: float = math.nan
    rpm_at_fn: float = math.nan


def rate_from_rpm_per_s(rate_rpm_s: float, conversion) -> float:
    """d omega~ / d t~ for a pinion run-up rate in rpm/s: z_p (2 pi / 60) rate / omega_n^2."""
    wn = conversion.scales.omega_n
    return conversion.z_p * (2 * math.pi / 60.0) * rate_rpm_s / wn**2


def track_orders(phi, y, window: int = 8, orders: int = 3, denominator: int = 1):
    """Order tracking in the phase domain: for each window of ``window`` whole mesh periods of the phase
    ``phi`` (increasing), the zero-to-peak amplitude of orders 1/n, 2/n, ..., orders/n of ``y`` (n =
    ``denominator``; 1: the whole orders 1..orders); returns (the window centres' phases, (n_windows, orders)
    amplitudes). A window holds whole periods of the order k/n only if ``window`` is a multiple of n (an
    order 0.5 needs an even window): otherwise ParameterError. The integrals over phase are trapezoidal on
    the samples (exact for the sampled trig polynomial to O(h^2))."""
    if window % denominator:
        raise ParameterError("window", window, f"must be a multiple of {denominator} to track orders k/{denominator} "
                             "(whole periods of each order in a window)")
    phi = np.asarray(phi, dtype=float)
    y = np.asarray(y, dtype=float)
    span = 2 * np.pi * window
    k0 = math.ceil(phi[0] / span)
    k1 = math.floor(phi[-1] / span)
    centres, amps = [], []
    m = np.arange(1, orders + 1)[:, None] / denominator
    for k in range(k0, k1):
        a, bnd = k * span, (k + 1) * span
        i0, i1 = np.searchsorted(phi, [a, bnd])
        ph = np.concatenate(([a], phi[i0:i1], [bnd]))
        yy = np.concatenate(([np.interp(a, phi, y)], y[i0:i1], [np.interp(bnd, phi, y)]))
        c = np.trapezoid(yy * np.cos(m * ph), ph, axis=1) / (np.pi * window)
        s = np.trapezoid(yy * np.sin(m * ph), ph, axis=1) / (np.pi * window)
        centres.append(0.5 * (a + bnd))
        amps.append(np.hypot(c, s))
    return np.array(centres), np.array(amps).reshape(-1, orders)


def blackman_harris(n: int) -> np.ndarray:
    """The 4-term Blackman-Harris window of n samples (symmetric): side lobes 92 dB below the main lobe."""
    x = 2 * np.pi * np.arange(n) / max(n - 1, 1)
    return 0.35875 - 0.48829 * np.cos(x) + 0.14128 * np.cos(2 * x) - 0.01168 * np.cos(3 * x)


def waterfall(t, y, block: int = 1024, hop: int | None = None):
    """Short-time amplitude spectra of y sampled at the uniform times t: blocks of ``block`` samples (hop
    default block / 2) under a Blackman-Harris window, amplitude-corrected (a sine of amplitude A shows as A,
    within its scalloping loss of at most 0.8 dB). Returns (block centre times, frequencies [1 / time unit,
    cycles], (n_blocks, n_freq) amplitudes).

    Each block loses its DC and its drift before the window: the window-weighted least-squares line through
    it, so the windowed block sums to zero and the 0 Hz bin is exactly 0. (The plain mean left the weighted
    mean's difference from it, up to A / (2 pi n) for a sine of n periods in the block: a band at 0 Hz.) The
    window's side lobes are 92 dB down: with a Hann window (31 dB, falling 18 dB per octave) the leakage of
    the mesh orders filled the spectrum between them at a level that changes by ~20 dB as an order moves
    from a bin's centre to its edge, which a run-up does regularly: the vertical stripes of the waterfall."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    hop = hop or block // 2
    if y.size < block:
        block = max(8, y.size)
        hop = block
    w = blackman_harris(block)
    u = np.linspace(-1.0, 1.0, block)      # symmetric, as w: the weighted fit of a + b u decouples
    sw, swu2 = w.sum(), (w * u * u).sum()
    dt = t[1] - t[0]
    starts = range(0, y.size - block + 1, hop)

    def detrended(seg):
        return seg - (w @ seg) / sw - u * ((w * u) @ seg) / swu2

    spec = np.array([2.0 * np.abs(np.fft.rfft(detrended(y[i:i + block]) * w)) / sw for i in starts])
    centres = np.array([t[i + block // 2] for i in starts])
    return centres, np.fft.rfftfreq(block, dt), spec


def run_up(params, omega_start: float, omega_end: float, rate: float, *, settle_periods: int = 300,
           n_per_mesh: int = 32, window: int = 8, orders: int = 3, block: int = 1024, rtol: float = 1e-8,
           atol: float = 1e-10) -> RunUp:
    """A run-up or run-down as on a test rig: Eq. (31a) integrated through a speed ramp, with order tracking.

    The mesh frequency ramps linearly omega~ = omega_start -> omega_end at the rate ``rate`` =
    abs(d omega~/d t~) (a run-up if omega_end > omega_start, else a run-down), after ``settle_periods`` mesh periods at
    omega_start from the static deflection (the rig's steady start). Order tracking of the mesh orders
    1 ... ``orders`` of the DTE (x~ + e~, Eq. 16) over windows of ``window`` mesh periods, in the phase
    domain; a waterfall (short-time spectra, Blackman-Harris window, DC removed) of ``block``-sample blocks. A rate in pinion
    rpm/s converts as d omega~/d t~ = z_p (2 pi / 60) rate / omega_n^2 (``rate_from_rpm_per_s`` of
    ``hbm_core.timedomain.runup``); the result in rpm and µm: ``RunUp.in_si(conversion)``.

    Parameters
    ----------
    params : Params or Model
        The gear pair (dimensionless, Eq. 31); for a :class:`GearPair`, ``gear_pair.dimensionless().params``.
    omega_start, omega_end : float
        Dimensionless mesh frequencies at the ramp's start and end (units of omega_n), >= 1e-3, different.
    rate : float
        abs(d omega~ / d t~) of the ramp, > 0; the ramp plus the settling is at most 1e6 mesh periods.
    settle_periods : int, optional
        Mesh periods at omega_start before the ramp, 0 ... 1e6.
    n_per_mesh : int, optional
        DTE samples per mesh period at the highest speed, 8 ... 4096.
    window : int, optional
        Mesh periods per order-tracking window, 1 ... 10000, at most the ramp's mesh periods.
    orders : int, optional
        Number of tracked mesh orders, 1 ... 64, < n_per_mesh / 2.
    block : int, optional
        Samples per waterfall block, 8 ... 2^20 (fewer if the ramp has fewer samples).
    rtol, atol : float, optional
        Tolerances of the integration, > 0.

    Returns
    -------
    RunUp
        ``omega`` (the speed at each tracking window's centre), ``orders`` ((n_windows, orders) zero-to-peak
        DTE amplitudes, in units of b), ``half_orders`` (the orders 0.5, 1.5, ... over the same windows; NaN
        for an odd ``window``), the waterfall (``spectrum_t``, ``spectrum_omega_t``,
        ``spectrum_freq`` in units of omega_n, ``spectrum``), ``periods`` (mesh periods of the ramp),
        ``direction``, ``rate``, ``success`` and ``message`` (whether the integration reached the end).

    Raises
    ------
    ParameterError
        For a parameter of the wrong type, NaN or out of range (``params``, the frequencies, ``rate``, the
        integers, the tolerances), equal start and end, a ramp longer than 1e6 mesh periods or shorter than
        one tracking window.

    See Also
    --------
    integrate : one time integration with a frequency profile.

    Examples
    --------
    A short run-up of the baseline through 0.5 -> 0.6 (about 90 mesh periods), orders over windows of 8
    mesh periods:

    >>> import hbm_core as hc
    >>> ru = hc.run_up(hc.baseline(), 0.5, 0.6, rate=1e-4, settle_periods=50, block=256)
    >>> ru.success, ru.direction, ru.orders.shape[1]
    (True, 'up', 3)
    >>> bool(0.5 < ru.omega[0] < ru.omega[-1] < 0.6)          # the windows' speeds rise through the ramp
    True
    """
    if not isinstance(params, (Params, Model)):
        raise ParameterError("params", params, "must be a hbm_core.Params or a hbm_core.Model")
    w0 = checks.frequency("omega_start", omega_start)
    w1 = checks.frequency("omega_end", omega_end)
    rate = checks.real("rate", rate, 0.0, lo_open=True)
    if w0 == w1:
        raise ParameterError("omega_start/omega_end", (w0, w1), "must differ (a run-up or run-down)")
    settle_periods = checks.integer("settle_periods", settle_periods, 0, checks.MAX_PERIODS)
    n_per_mesh = checks.integer("n_per_mesh", n_per_mesh, 8, 4096)
    window = checks.integer("window", window, 1, 10_000)
    orders = checks.integer("orders", orders, 1, 64)
    block = checks.integer("block", block, 8, 1 << 20)
    rtol = checks.real("rtol", rtol, 0.0, lo_open=True)
    atol = checks.real("atol", atol, 0.0, lo_open=True)
    if 2 * orders >= n_per_mesh:
        raise ParameterError("orders", orders, f"must be < n_per_mesh / 2 = {n_per_mesh // 2}")
    T = abs(w1 - w0) / rate
    periods = 0.5 * (w0 + w1) * T / (2 * np.pi)
    if periods + settle_periods > checks.MAX_PERIODS:
        raise ParameterError("rate", rate, f"gives {periods:.3g} mesh periods; at most {checks.MAX_PERIODS} "
                             "(a faster rate or a shorter range)")
    if periods < window:   # no whole tracking window: the result would hold no order at all
        raise ParameterError("rate", rate, f"gives a ramp of {periods:.3g} mesh periods, shorter than one "
                             f"tracking window of {window}: a slower rate, a wider range or a shorter window")
    model = params if isinstance(params, Model) else Model(params)
    integ = Integrator(model, rtol=rtol, atol=atol)
    integ.reset(0.0, model.static_deflection(), 0.0, 0.0, w0)
    t_settle = settle_periods * 2 * np.pi / w0
    if settle_periods:
        r = integ.advance(t_settle, w0, wrap_phase=False)
        if not r.success:
            return RunUp("up" if w1 > w0 else "down", rate, np.zeros(0), np.zeros((0, orders)), np.zeros(0),
                         np.zeros(0), np.zeros(0), np.zeros((0, 0)), False, r.message, 0.0)
    phi_start = integ.y[2]
    dt = 2 * np.pi / max(w0, w1) / n_per_mesh
    te = t_settle + np.arange(0.0, T, dt)
    prof = Profile.ramp(t_settle, w0, t_settle + T, w1)
    r = integ.advance(t_settle + T, prof, t_eval=te, wrap_phase=False)
    y = r.y_eval
    te = r.t_eval
    phi = y[:, 2]
    dte = model.transmission_error(phi, y[:, 0])
    c_phi, amps = track_orders(phi - phi_start, dte, window, orders)
    if window % 2 == 0:   # orders 0.5, 1, 1.5, ...: the odd ones are the half orders
        half = track_orders(phi - phi_start, dte, window, 2 * orders, 2)[1][:, 0::2]
    else:
        half = np.full_like(amps, np.nan)
    # omega at each window centre: the phase is the integral of the ramp, phi(t) - phi_start = w0 s + (w1 - w0) s^2 / (2T)
    s = np.interp(c_phi, phi - phi_start, te - t_settle)
    om = w0 + (w1 - w0) * s / T
    st, sf, spec = waterfall(te, dte, block)
    om_t = w0 + (w1 - w0) * (st - t_settle) / T
    return RunUp("up" if w1 > w0 else "down", rate, om, amps, st, om_t, sf * 2 * np.pi, spec, r.success,
                 r.message, float(periods), half)


@dataclass(frozen=True, slots=True)
class Jump:
    """Where a run jumps (the largest step of its tracked order-1 amplitude) and the fold it jumps after.

    speed : the speed where the amplitude crosses halfway across the step (the levels ``k`` windows before
        and after it), in the units of the speeds given (omega~ or rpm)
    step : the speed halfway between the two windows of the largest step
    resolution : the speed covered by one tracking window there
    fold : the fold the run passed last before the jump (None if it passed none)
    delay : (speed - fold) in the run's direction: > 0 after the fold (None without a fold)
    """

    speed: float
    step: float
    resolution: float
    fold: float | None
    delay: float | None


def jump_after_fold(speeds, amplitude, folds, direction: str, k: int = 3) -> Jump | None:
    """The jump of a run (``speeds`` of its windows in run order, ``amplitude`` its order-1 amplitude) and the
    fold of the HBM it follows (``folds``: fold speeds in the same units): the last fold passed before the
    jump, up to one window after it (the window's averaging). A run jumps after the fold, not at it: the
    motion needs time to leave the vanished orbit, over which the ramp moves the speed on, so the delay
    grows with the rate (measured: docs/performance.md, "Run-up jumps"). None for fewer than 2
    windows."""
    v = np.asarray(speeds, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    if v.size < 2:
        return None
    i = int(np.argmax(np.abs(np.diff(a))))
    lo, hi = max(i - k, 0), min(i + 1 + k, a.size - 1)
    mid = 0.5 * (a[lo] + a[hi])
    speed = 0.5 * (v[i] + v[i + 1])
    for j in range(lo, hi):
        if (a[j] - mid) * (a[j + 1] - mid) <= 0.0 and a[j] != a[j + 1]:
            speed = float(v[j] + (mid - a[j]) / (a[j + 1] - a[j]) * (v[j + 1] - v[j]))
            break
    res = float(abs(v[i + 1] - v[i]))
    sgn = 1.0 if direction == "up" else -1.0
    passed = [float(f) for f in folds if sgn * (speed - f) >= -res]
    fold = min(passed, key=lambda f: sgn * (speed - f)) if passed else None
    return Jump(float(speed), float(0.5 * (v[i] + v[i + 1])), res, fold,
                None if fold is None else float(sgn * (speed - fold)))
