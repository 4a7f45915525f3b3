"""Physical quantities -> the dimensionless set of Eq. (31) plus the scales, Eqs. (18)-(31).

Dimensional consistency: Eq. (31d) prints T~p = lambda_pd1 T_p / (b omega_n I_p),
which is not dimensionless; the consistent form, used here, follows from
dividing (18a) by b omega_n^2:  T~p = lambda_pd1 T_p / (b omega_n^2 I_p).
Eq. (30) prints e~_(2y+1)/b; all coefficients scale alike: e~_j = e_j / b.
Eq. (31e), T~g = sigma T~p, holds for a gear torque in static balance,
T_g = T_p lambda_gd1 / lambda_pd1.

Scales: x = b x~, t = t~ / omega_n, omega = omega_n omega~ (rad/s), mesh force
W = k_d1 b W~ with W~ = k(x~) f(x~) + 2 zeta (1 + sigma) c(x~) x~', torque
T_p = T~p b omega_n^2 I_p / lambda_pd1. The mesh torques on pinion and gear are
lambda_p(x) W and lambda_g(x) W (Eqs. 1a-b), lambda_p = lambda_pd1 lambda~_p(x~),
lambda_g = lambda_gd1 lambda~_g(x~) (Eqs. 31l-m).

With sigma given (Eq. 31c), m_ed1 = I_p / (lambda_pd1^2 (1 + sigma)) (Eq. 18c), so the
scales follow from I_p, lambda_pd1, k_d1, b and sigma alone (:func:`pinion_scales`).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields

from ..common import checks
from ..common.errors import ParameterError
from .gear_fields import GEAR_PAIR_FIELDS, REQUIRED, SERIES, check_fields, series_amplitude, usual_range_warnings
from .params import Params


@dataclass(frozen=True)
class PhysicalParams:
    """A gear pair in SI units, the input of :func:`dimensionless`.

    Parameters
    ----------
    I_p, I_g : float
        Pinion and gear inertias [kg m^2], > 0.
    lambda_pd1, lambda_pc1, lambda_gd1, lambda_gc1 : float
        Mean drive/coast rotation radii of pinion and gear [m], > 0.
    k_d1, k_c1 : float
        Mean drive/coast mesh stiffness [N/m] (k_d1 > 0, k_c1 >= 0).
    c_d1, c_c1 : float
        Mean drive/coast mesh damping [N s/m], >= 0.
    b : float
        Half backlash [m], > 0.
    T_p : float
        Pinion torque [N m].

    Raises
    ------
    ParameterError
        For a value of the wrong type, NaN or out of range.

    Examples
    --------
    >>> import hbm_core as hc
    >>> ph = hc.PhysicalParams(I_p=1e-3, I_g=5e-3, lambda_pd1=0.03, lambda_pc1=0.03, lambda_gd1=0.1,
    ...                        lambda_gc1=0.1, k_d1=2e8, k_c1=2e8, c_d1=500.0, c_c1=500.0, b=5e-5, T_p=50.0)
    >>> ph.b
    5e-05
    """

    I_p: float
    I_g: float
    lambda_pd1: float
    lambda_pc1: float
    lambda_gd1: float
    lambda_gc1: float
    k_d1: float
    k_c1: float
    c_d1: float
    c_c1: float
    b: float
    T_p: float

    def __post_init__(self):
        for f in fields(self):   # the gear pair's rules (GEAR_PAIR_FIELDS): every scale a normal float
            GEAR_PAIR_FIELDS[f.name].check(getattr(self, f.name))


@dataclass(frozen=True)
class Scales:
    """The scales of Eqs. (18)-(31) between the dimensionless quantities and SI.

    Attributes
    ----------
    m_ed1 : float
        Equivalent mass [kg] (Eq. 18c at the mean radii).
    omega_n : float
        Drive-side natural frequency [rad/s]: omega [rad/s] = omega_n omega~.
    time : float
        Seconds per unit of t~ (1 / omega_n).
    length : float
        Metres per unit of x~ (the half backlash b).
    force : float
        Newtons per unit of the mesh force W~ (k_d1 b).
    torque : float
        Newton metres per unit of T~p (b omega_n^2 I_p / lambda_pd1).
    lambda_pd1, lambda_gd1 : float
        Mean drive-side rotation radii [m] (mesh torques on pinion and gear).

    Examples
    --------
    >>> import hbm_core as hc
    >>> ph = hc.PhysicalParams(I_p=1e-3, I_g=5e-3, lambda_pd1=0.03, lambda_pc1=0.03, lambda_gd1=0.1,
    ...                        lambda_gc1=0.1, k_d1=2e8, k_c1=2e8, c_d1=500.0, c_c1=500.0, b=5e-5, T_p=50.0)
    >>> p, sc = hc.dimensionless(ph)
    >>> sc.length == ph.b, abs(sc.time * sc.omega_n - 1) < 1e-15
    (True, True)
    """
    m_ed1: float          # kg, Eq. (18c) at the mean radii
    omega_n: float        # rad/s, sqrt(k_d1 / m_ed1)
    time: float           # s per unit of t~ (1/omega_n)
    length: float         # m per unit of x~ (b)
    force: float          # N per unit of mesh force W~ (k_d1 b)
    torque: float         # N m per unit of T~p (b omega_n^2 I_p / lambda_pd1)
    lambda_pd1: float = math.nan   # m, mean pinion drive-side rotation radius (mesh torque on the pinion)
    lambda_gd1: float = math.nan   # m, mean gear drive-side rotation radius (mesh torque on the gear)

    def hz(self, omega_dimless):
        """Mesh frequency in Hz for a dimensionless frequency.

        Parameters
        ----------
        omega_dimless : float or ndarray
            Dimensionless mesh frequency omega~.

        Returns
        -------
        float or ndarray
            omega~ omega_n / (2 pi), in Hz.

        Examples
        --------
        >>> import math, hbm_core as hc
        >>> sc = hc.Scales(1.0, 2 * math.pi * 1000.0, 1.0, 1.0, 1.0, 1.0)
        >>> round(sc.hz(0.5), 9)
        500.0
        """
        return omega_dimless * self.omega_n / (2 * math.pi)

    def to_dict(self):
        return asdict(self)


def dimensionless(phys: PhysicalParams, **series) -> tuple[Params, Scales]:
    """The dimensionless parameters of Eq. (31) and the scales, from SI quantities (Eqs. 18-31).

    Eq. (31d) as printed is not dimensionless; the consistent form T~p = lambda_pd1 T_p /
    (b omega_n^2 I_p) is used.

    Parameters
    ----------
    phys : PhysicalParams
        The gear pair in SI units.
    **series
        Optional Fourier coefficients after the mean of Eqs. (22)-(29), as ratios (``k_d``, ``k_c``,
        ``c_d``, ``c_c``, ``lambda_pd``, ...), and ``e_m``: the transmission-error coefficients in metres
        (divided by b, Eq. 30).

    Returns
    -------
    params : Params
    scales : Scales

    Raises
    ------
    ParameterError
        If ``phys`` is not a PhysicalParams, or for an invalid series.

    Examples
    --------
    >>> import hbm_core as hc
    >>> ph = hc.PhysicalParams(I_p=1e-3, I_g=5e-3, lambda_pd1=0.03, lambda_pc1=0.03, lambda_gd1=0.1,
    ...                        lambda_gc1=0.1, k_d1=2e8, k_c1=1e8, c_d1=500.0, c_c1=500.0, b=5e-5, T_p=50.0)
    >>> p, sc = hc.dimensionless(ph, e_m=[0.0, -2.5e-5])
    >>> p.r_k, p.e
    (0.5, (0.0, -0.5))
    >>> round(sc.hz(1.0))   # omega_n / 2 pi: m_ed1 = 1 / (0.9 + 2) kg, sqrt(2e8 / m_ed1) = 24083 rad/s
    3833
    """
    if not isinstance(phys, PhysicalParams):
        raise ParameterError("phys", type(phys).__name__, "must be a hbm_core.PhysicalParams")
    p = phys
    return _convert(p, lambda sigma, omega_n: p.lambda_pd1**2 * p.c_d1 / (2.0 * p.I_p * omega_n),   # (31b)
                    p.lambda_pc1, p.lambda_gc1, p.k_c1, p.c_d1, p.c_c1, series)


def _convert(p, zeta_of, lambda_pc1, lambda_gc1, k_c1, c_d1, c_c1, series):
    """Eqs. (18)-(31) for the means of ``p`` (I_p, I_g, lambda_pd1, lambda_gd1, k_d1, b, T_p) and the
    coast sides given; ``zeta_of(sigma, omega_n)`` gives zeta (Eq. 31b) from the damping as it was given."""
    m_ed1 = 1.0 / (p.lambda_pd1**2 / p.I_p + p.lambda_gd1**2 / p.I_g)            # (18c)
    omega_n = math.sqrt(p.k_d1 / m_ed1)
    sigma = p.lambda_gd1**2 * p.I_p / (p.lambda_pd1**2 * p.I_g)                   # (31c)
    zeta = zeta_of(sigma, omega_n)
    Tp = p.lambda_pd1 * p.T_p / (p.b * omega_n**2 * p.I_p)                        # (31d), consistent form
    kw = dict(Tp=Tp, zeta=zeta, sigma=sigma, r_k=k_c1 / p.k_d1,
              r_da=(c_c1 / c_d1) if c_d1 > 0 else 1.0,
              r_p=lambda_pc1 / p.lambda_pd1, r_g=lambda_gc1 / p.lambda_gd1)
    e_m = series.pop("e_m", None)
    if e_m is not None:
        kw["e"] = [c / p.b for c in e_m]
    kw.update(series)
    params = Params().replace(**kw) if kw else Params()
    scales = Scales(m_ed1, omega_n, 1.0 / omega_n, p.b, p.k_d1 * p.b, p.b * omega_n**2 * p.I_p / p.lambda_pd1,
                    p.lambda_pd1, p.lambda_gd1)
    return params, scales


def scales_from(omega_n: float, b: float, k_d1: float | None = None, torque: float | None = None) -> Scales:
    """Scales from omega_n [rad/s] and b [m] only (force and torque scales if given)."""
    for name, v in (("omega_n", omega_n), ("b", b)):
        checks.real(name, v, 0.0, lo_open=True)
    nan = float("nan")
    return Scales(nan, float(omega_n), 1.0 / omega_n, float(b),
                  (k_d1 * b) if k_d1 else nan, torque if torque else nan)


def pinion_scales(sigma: float, b: float, k_d1: float, I_p: float, lambda_pd1: float,
                  lambda_gd1: float = math.nan) -> Scales:
    """Scales from the pinion side and sigma: m_ed1 = I_p / (lambda_pd1^2 (1 + sigma)) (Eqs. 18c, 31c),
    omega_n = sqrt(k_d1 / m_ed1) (Eqs. 20-21), force k_d1 b, torque b omega_n^2 I_p / lambda_pd1.
    ParameterError names a value that is not > 0."""
    checks.real("sigma", sigma, 0.0, lo_open=True)
    for name, v in (("b", b), ("k_d1", k_d1), ("I_p", I_p), ("lambda_pd1", lambda_pd1)):
        checks.physical(name, v)
    if not math.isnan(lambda_gd1):
        checks.physical("lambda_gd1", lambda_gd1)
    m_ed1 = I_p / (lambda_pd1**2 * (1.0 + sigma))
    omega_n = math.sqrt(k_d1 / m_ed1)
    torque = b * omega_n**2 * I_p / lambda_pd1
    # the SI inputs are within PHYS_MIN ... PHYS_MAX, so only an extreme sigma can push a scale out of range
    for name, v in (("m_ed1", m_ed1), ("omega_n", omega_n), ("torque scale", torque)):
        if not checks.normal_positive(v):
            raise ParameterError("sigma", sigma, f"gives {name} = {v:.3g} with b = {b:g}, k_d1 = {k_d1:g}, "
                                 f"I_p = {I_p:g}, lambda_pd1 = {lambda_pd1:g} (Eqs. 18c, 20, 31c), beyond a "
                                 f"float's range (sigma of a gear pair is of order 0.1 ... 10)")
    return Scales(m_ed1, omega_n, 1.0 / omega_n, float(b), k_d1 * b, torque, float(lambda_pd1), float(lambda_gd1))


#: Table 2 / Section 4.1 of the paper (the quantities it quotes; damping and coast side not given).
PAPER_SECTION_41 = dict(I_p=0.03, I_g=0.08, lambda_pd1=0.026, lambda_gd1=0.1119, k_d1=1.2e8, b=20e-6, T_p=0.5)


# ------------------------------------------------------------------------------------------------
# One SI description of a gear pair: every excitation term explicit, nothing inherited.
# ------------------------------------------------------------------------------------------------

class PhysicalWarning(UserWarning):
    """A physical value outside the range usual for automotive / industrial gear pairs."""


@dataclass(frozen=True)
class GearPair:
    """A gear pair in SI units (fields, units and rules: ``GEAR_PAIR_FIELDS`` of ``hbm_core.model.gear_fields``).

    Nothing is inherited from the paper's dimensionless Table 1: an excitation term (stiffness harmonics,
    rotation-radius variation, transmission error) not given is zero, and :meth:`dimensionless` reports
    which were zero. Damping is a mesh damping ratio or c_d1 [N s/m], not both. Each value is checked
    at construction against its whole range (a quantity that sets a scale: 1e-30 ... 1e30, so that every
    scale stays a normal float). Implausible values give a
    ``PhysicalWarning`` (a UserWarning) naming the usual range. Series are Fourier coefficients after the
    mean, in the order cos 1, sin 1, cos 2, sin 2, ... of the mesh phase (Eqs. 22-30), in the field's unit.

    Parameters
    ----------
    z_p, z_g : int
        Pinion and gear tooth counts, 1 ... 10000 (mesh frequency [Hz] = z_p x pinion speed [rpm] / 60).
    I_p, I_g : float
        Pinion and gear inertias [kg m^2], 1e-30 ... 1e30.
    lambda_pd1, lambda_gd1 : float
        Mean drive-side rotation radii of pinion and gear [m], 1e-30 ... 1e30 (Eqs. 26, 28).
    k_d1 : float
        Mean drive-side mesh stiffness [N/m], 1e-30 ... 1e30 (Eq. 22).
    b : float
        Half backlash [m], 1e-30 ... 1e30.
    T_p : float
        Pinion torque [N m], finite (the gear torque balances it, Eq. 31e).
    damping_ratio : float, optional
        Mesh damping ratio c_d1 / (2 sqrt(k_d1 m_ed1)) = zeta (1 + sigma) [1], >= 0; give it or ``c_d1``,
        exactly one.
    c_d1, c_c1 : float, optional
        Mean drive/coast mesh damping [N s/m], 0 or 1e-30 ... 1e30 (``c_c1`` only with ``c_d1``; default:
        ``c_d1``).
    lambda_pc1, lambda_gc1 : float, optional
        Mean coast-side rotation radii [m], 1e-30 ... 1e30 (default: the drive side's).
    k_c1 : float, optional
        Mean coast-side mesh stiffness [N/m], 0 or 1e-30 ... 1e30 (default: ``k_d1``).
    k_d, k_c : sequence of float, optional
        Drive/coast mesh stiffness harmonics [N/m] (default: none).
    lambda_pd, lambda_pc, lambda_gd, lambda_gc : sequence of float, optional
        Rotation-radius variation by mesh harmonic [m] (default: none).
    te : sequence of float, optional
        Kinematic transmission error by mesh harmonic, zero mean [m] (Eq. 30; default: none).
    mesh : MeshByTorque, optional
        The mesh at several torques (:meth:`from_mesh_data` with a table per torque): te, k_d1, k_d, k_c1,
        k_c (those it gives) are then its data interpolated at ``T_p`` (leave them out: None / empty), and
        :meth:`at_torque` moves the pair to another torque. Not an SI field: ``to_dict`` gives the fields at
        T_p.

    Raises
    ------
    ParameterError
        For a value of the wrong type, NaN or out of range, a series that is not a list of finite
        numbers, or both (or neither) of ``damping_ratio`` and ``c_d1``; with ``mesh``, a ``T_p`` outside
        its torques or a field it gives set to another value.

    See Also
    --------
    gear_pair_preset : the gear pairs defined in the package.
    load_gear_pair : a gear pair from a TOML file.

    Examples
    --------
    >>> import hbm_core as hc
    >>> gp = hc.GearPair(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, k_d1=1e8,
    ...                  b=50e-6, T_p=20.0, damping_ratio=0.05, k_d=[8e6, 0.0], te=[0.0, 5e-6])
    >>> round(gp.m_ed1, 4)                   # 1 / (0.03^2 / 2e-3 + 0.12^2 / 0.25) [kg], Eq. (18c)
    1.9701
    >>> round(gp.omega_n)                    # sqrt(k_d1 / m_ed1) [rad/s]
    7125
    >>> conv = gp.dimensionless()
    >>> round(conv.params.Tp, 4)             # lambda_pd1 T_p / (b omega_n^2 I_p), Eq. (31d)
    0.1182
    >>> conv.params.e, conv.zero[:2]         # te / b (Eq. 30); terms not given are zero
    ((0.0, 0.1), ('k_c', 'lambda_pd'))
    >>> round(conv.rpm_from_omega(1.0))      # omega_n 60 / (2 pi z_p): pinion rpm at omega~ = 1
    7559
    """

    z_p: int
    z_g: int
    I_p: float
    I_g: float
    lambda_pd1: float
    lambda_gd1: float
    k_d1: float
    b: float
    T_p: float
    damping_ratio: float | None = None
    c_d1: float | None = None
    c_c1: float | None = None
    lambda_pc1: float | None = None
    lambda_gc1: float | None = None
    k_c1: float | None = None
    k_d: tuple = ()
    k_c: tuple = ()
    lambda_pd: tuple = ()
    lambda_pc: tuple = ()
    lambda_gd: tuple = ()
    lambda_gc: tuple = ()
    te: tuple = ()
    mesh: object = None   # MeshByTorque: the mesh at several torques, interpolated at T_p (not an SI field)

    def __post_init__(self):
        if self.mesh is not None:
            self._mesh_at_T_p()
        checked = check_fields({k: getattr(self, k) for k in GEAR_PAIR_FIELDS})   # the table's rules
        for k, v in checked.items():
            object.__setattr__(self, k, v)
        self._warn()

    def _mesh_at_T_p(self):
        """te, k_d1, k_d, k_c1, k_c (those the mesh gives) := the mesh data interpolated at T_p."""
        from ..common.errors import ParameterError
        from .meshdata import MeshByTorque
        if not isinstance(self.mesh, MeshByTorque):
            raise ParameterError("mesh", type(self.mesh).__name__, "must be a hbm_core.MeshByTorque (the mesh "
                                 "at several torques) or None")
        at = self.mesh.at(GEAR_PAIR_FIELDS["T_p"].check(self.T_p))
        for k, v in at.items():
            given = getattr(self, k)
            if given is not None and not (isinstance(given, (tuple, list)) and not given) and not _same(given, v):
                raise ParameterError(k, given, f"is given by the mesh data at T_p = {self.T_p:g} N m "
                                     f"({v if not isinstance(v, tuple) else list(v)}): leave it out (to move the "
                                     "pair to another torque: gear_pair.at_torque(T_p))")
            object.__setattr__(self, k, v)

    def at_torque(self, T_p) -> "GearPair":
        """The gear pair at the pinion torque ``T_p`` [N m], its mesh interpolated there.

        With mesh data at several torques (``mesh``), te, k_d1, k_d, k_c1, k_c are the tables' fits
        interpolated linearly in each SI coefficient between the neighbouring torques (at a table's torque:
        that table's fit exactly), the TE interpolated being the unloaded TE of Eq. (30) (each loaded table
        converted at its own torque and stiffness; the deflection at T_p is Eq. 31a's own, from T_p and the
        interpolated stiffness): :class:`MeshByTorque` and docs/units.md, "Mesh data at several torques", say
        why. A pair with one table or none keeps its mesh: only T_p is set.

        Parameters
        ----------
        T_p : float
            Pinion torque [N m], within the mesh data's torques (nothing is extrapolated).

        Returns
        -------
        GearPair
            A new pair (this one is not changed); ``mesh`` kept.

        Raises
        ------
        ParameterError
            For a T_p that is not finite, or outside the mesh data's torques (naming the range).

        Examples
        --------
        >>> import hbm_core as hc
        >>> ex = hc.mesh_data_example(torques=True)                    # tables at 10, 20 and 40 N m
        >>> gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], z_p=9, z_g=41, I_p=2e-3, I_g=0.25,
        ...                                 lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)
        >>> gp.T_p, round(gp.k_d1 / 1e6, 3)                            # the lowest torque unless T_p is given
        (10.0, 85.0)
        >>> round(gp.at_torque(15.0).k_d1 / 1e6, 3)                    # half way from 85 to 100 N/µm
        92.5
        """
        from dataclasses import replace
        T = GEAR_PAIR_FIELDS["T_p"].check(T_p)
        if self.mesh is None:
            return replace(self, T_p=T)
        return replace(self, T_p=T, **{k: (() if GEAR_PAIR_FIELDS[k].kind == "series" else None)
                                       for k in self.mesh.names})

    # -- derived quantities ------------------------------------------------------------------
    @property
    def m_ed1(self) -> float:
        """Equivalent mass [kg] at the mean drive-side radii (Eq. 18c)."""
        return 1.0 / (self.lambda_pd1**2 / self.I_p + self.lambda_gd1**2 / self.I_g)

    @property
    def omega_n(self) -> float:
        """Natural frequency sqrt(k_d1 / m_ed1) [rad/s] (Eqs. 20-21)."""
        return math.sqrt(self.k_d1 / self.m_ed1)

    @property
    def c_d1_value(self) -> float:
        """Mean drive-side mesh damping [N s/m] (from the damping ratio if that was given)."""
        if self.c_d1 is not None:
            return self.c_d1
        return 2.0 * self.damping_ratio * math.sqrt(self.k_d1 * self.m_ed1)

    @property
    def damping_ratio_value(self) -> float:
        """Mesh damping ratio c_d1 / (2 sqrt(k_d1 m_ed1)) = zeta (1 + sigma) of Eq. (31a)."""
        if self.damping_ratio is not None:
            return self.damping_ratio
        return self.c_d1 / (2.0 * math.sqrt(self.k_d1 * self.m_ed1))

    def _warn(self):
        import warnings
        def w(text):
            warnings.warn(text, PhysicalWarning, stacklevel=4)
        for text in usual_range_warnings(dict(vars(self), damping_ratio=self.damping_ratio_value)):
            w(text)
        te = series_amplitude(self.te)
        if te > self.b:
            w(f"te: transmission error amplitude up to {te:.4g} m exceeds the half backlash b = {self.b:.4g} m "
              "(TE is usually a few µm, a fraction of the backlash)")
        for k, mean in (("k_d", self.k_d1), ("k_c", self.k_c1 if self.k_c1 is not None else self.k_d1)):
            a = series_amplitude(getattr(self, k))
            if mean > 0 and a > 0.5 * mean:
                w(f"{k}: stiffness variation up to {a:.4g} N/m exceeds 50 % of the mean {mean:.4g} N/m "
                  "(usually 5 ... 30 %; above 100 % the stiffness turns negative)")
        for k, mean in (("lambda_pd", self.lambda_pd1), ("lambda_gd", self.lambda_gd1),
                        ("lambda_pc", self.lambda_pc1 or self.lambda_pd1),
                        ("lambda_gc", self.lambda_gc1 or self.lambda_gd1)):
            a = series_amplitude(getattr(self, k))
            if a > 0.25 * mean:
                w(f"{k}: rotation-radius variation up to {a:.4g} m exceeds 25 % of the mean {mean:.4g} m "
                  "(usually below 5 %)")
        for k, coast, drive in (("k_c1", self.k_c1, self.k_d1), ("lambda_pc1", self.lambda_pc1, self.lambda_pd1),
                                ("lambda_gc1", self.lambda_gc1, self.lambda_gd1)):
            if coast is not None and not 0.2 <= coast / drive <= 5.0:
                w(f"{k} = {coast:.4g} is {coast / drive:.3g} x the drive side (usually 0.2 ... 5)")

    # -- conversion ------------------------------------------------------------------------------
    def physical_params(self) -> PhysicalParams:
        """The mean quantities as :class:`PhysicalParams` (coast sides defaulting to the drive side)."""
        c_d1 = self.c_d1_value
        l_pc1, l_gc1, k_c1 = self.coast_sides()
        return PhysicalParams(I_p=self.I_p, I_g=self.I_g, lambda_pd1=self.lambda_pd1, lambda_pc1=l_pc1,
                              lambda_gd1=self.lambda_gd1, lambda_gc1=l_gc1, k_d1=self.k_d1, k_c1=k_c1,
                              c_d1=c_d1, c_c1=self.c_c1 if self.c_c1 is not None else c_d1,
                              b=self.b, T_p=self.T_p)

    def coast_sides(self) -> tuple:
        """(lambda_pc1, lambda_gc1, k_c1) in use: each given, else the field it defaults from."""
        given = lambda k: getattr(self, k) if getattr(self, k) is not None else None   # noqa: E731
        return tuple(getattr(self, GEAR_PAIR_FIELDS[k].default_from) if given(k) is None else given(k)
                     for k in ("lambda_pc1", "lambda_gc1", "k_c1"))

    def dimensionless(self) -> "Conversion":
        """(Params, Scales) of Eqs. (18)-(31), with every series given (so nothing comes from Table 1) and
        the list of excitation terms that are zero. Damping converts once: zeta = damping_ratio / (1 +
        sigma), or zeta = lambda_pd1^2 c_d1 / (2 I_p omega_n) (Eq. 31b), as it was given."""
        l_pc1, l_gc1, k_c1 = self.coast_sides()
        series = {"k_d": [c / self.k_d1 for c in self.k_d],
                  "k_c": [c / k_c1 for c in self.k_c] if k_c1 > 0 else [],
                  "c_d": [], "c_c": [],
                  "lambda_pd": [c / self.lambda_pd1 for c in self.lambda_pd],
                  "lambda_pc": [c / l_pc1 for c in self.lambda_pc],
                  "lambda_gd": [c / self.lambda_gd1 for c in self.lambda_gd],
                  "lambda_gc": [c / l_gc1 for c in self.lambda_gc],
                  "e_m": list(self.te)}
        if self.damping_ratio is not None:
            zeta_of, c_d1 = (lambda sigma, omega_n: self.damping_ratio / (1.0 + sigma)), 0.0   # r_da = 1
        else:
            zeta_of = lambda sigma, omega_n: self.lambda_pd1**2 * self.c_d1 / (2.0 * self.I_p * omega_n)
            c_d1 = self.c_d1
        c_c1 = self.c_c1 if self.c_c1 is not None else c_d1
        params, scales = _convert(self, zeta_of, l_pc1, l_gc1, k_c1, c_d1, c_c1, series)
        zero = [f.name for f in fields(self) if f.name in SERIES and not any(getattr(self, f.name))]   # k_d first
        return Conversion(self, params, scales, tuple(zero))

    @classmethod
    def from_dimensionless(cls, params: Params, *, b: float, k_d1: float, I_p: float, lambda_pd1: float,
                           lambda_gd1: float, z_p: int, z_g: int, T_p: float | None = None) -> "GearPair":
        """The gear pair whose :meth:`dimensionless` form is ``params``, given the scale quantities: the
        inverse of Eqs. (18)-(31). I_g = I_p lambda_gd1^2 / (sigma lambda_pd1^2) (31c); mesh damping ratio
        zeta (1 + sigma) (31b); coast means r_k k_d1, r_p lambda_pd1, r_g lambda_gd1 (31i, n, o); series
        times their means, TE times b (Eq. 30). Damping is the ratio when r_da = 1, else c_d1 and c_c1 =
        r_da c_d1. T_p: as given, else from T~p (Eq. 31d, consistent form): T_p = T~p b omega_n^2 I_p /
        lambda_pd1 = T~p b k_d1 lambda_pd1 (1 + sigma), so that the pair's :meth:`dimensionless` gives
        ``params.Tp`` back.

        Raises
        ------
        ParameterError
            If ``params`` has damping variation (c_d, c_c), which the SI description does not hold, or a
            value gives an SI quantity out of range.
        """
        from ..common.errors import ParameterError
        p = params
        if any(p.c_d) or any(p.c_c):
            raise ParameterError("c_d/c_c", (p.c_d, p.c_c), "damping variation has no field in the SI "
                                 "description (GearPair): it must be zero")
        I_g = I_p * lambda_gd1**2 / (p.sigma * lambda_pd1**2)
        k_c1, l_pc1, l_gc1 = p.r_k * k_d1, p.r_p * lambda_pd1, p.r_g * lambda_gd1
        ratio = p.zeta * (1.0 + p.sigma)
        damping = dict(damping_ratio=ratio)
        if p.r_da != 1.0:
            c_d1 = 2.0 * ratio * math.sqrt(k_d1 * I_p / (lambda_pd1**2 * (1.0 + p.sigma)))
            damping = dict(c_d1=c_d1, c_c1=p.r_da * c_d1)
        scaled = lambda key, mean: tuple(c * mean for c in getattr(p, key))
        if T_p is None:
            T_p = p.Tp * b * k_d1 * lambda_pd1 * (1.0 + p.sigma)
        return cls(z_p=z_p, z_g=z_g, I_p=I_p, I_g=I_g, lambda_pd1=lambda_pd1, lambda_gd1=lambda_gd1, k_d1=k_d1,
                   b=b, T_p=T_p, lambda_pc1=l_pc1, lambda_gc1=l_gc1, k_c1=k_c1, **damping,
                   k_d=scaled("k_d", k_d1), k_c=scaled("k_c", k_c1), lambda_pd=scaled("lambda_pd", lambda_pd1),
                   lambda_pc=scaled("lambda_pc", l_pc1), lambda_gd=scaled("lambda_gd", lambda_gd1),
                   lambda_gc=scaled("lambda_gc", l_gc1), te=scaled("e", b))

    @classmethod
    def from_mesh_data(cls, drive, coast=None, *, copy_drive_to_coast: bool = False, harmonics=None,
                       tol: float = 1e-3, **fields) -> "GearPair":
        """The gear pair whose mesh comes from mesh tables (LTCA, a rig): te, k_d1, k_d, k_c1, k_c fitted by
        least squares (``hbm_core.model.meshdata``, conventions and format: docs/units.md "Mesh data").

        A loaded TE is converted to the unloaded TE of Eq. (30) by subtracting the static deflection W / k
        (Eq. 31a at rest). The fit's warnings (content that is not mesh-periodic, a coast flank left without
        data) are PhysicalWarnings; :func:`hbm_core.fit_mesh_data` gives the fit itself (harmonics kept, fit
        residuals).

        Parameters
        ----------
        drive : MeshTable or str or os.PathLike, or a list of them
            The drive flank's table or CSV file; a list: one per torque (each saying its torque), and the
            pair's mesh is their fits interpolated at ``T_p`` (``mesh``, :meth:`at_torque`).
        coast : MeshTable or str or os.PathLike, or a list of them, optional
            The coast flank's table or CSV file (with several drive tables: one per drive table, or one for
            every torque).
        copy_drive_to_coast : bool
            Copy the drive flank's k_d1, k_d to k_c1, k_c (not with ``coast``).
        harmonics : int, optional
            Mesh harmonics kept in each series; default: by significance.
        tol : float
            Smallest harmonic kept, as a fraction of the largest (with ``harmonics`` None).
        **fields
            The other fields of the gear pair (z_p, z_g, I_p, I_g, lambda_pd1, lambda_gd1, b, damping, ...);
            ``T_p`` defaults to the drive table's torque (several: the lowest).

        Returns
        -------
        GearPair

        Raises
        ------
        ParameterError
            For a bad table (naming the file and the row or column), a field the tables also give, or any
            field the gear pair refuses.

        Examples
        --------
        >>> import hbm_core as hc
        >>> ex = hc.mesh_data_example()
        >>> gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], z_p=9, z_g=41, I_p=2e-3, I_g=0.25,
        ...                                 lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)
        >>> [round(c * 1e6, 3) + 0.0 for c in gp.te], [round(c / gp.k_d1, 4) + 0.0 for c in gp.k_d], gp.T_p
        ([0.0, 5.0], [0.08, 0.0], 20.0)
        """
        import warnings
        from .meshdata import fit_mesh_data
        fit = fit_mesh_data(drive, coast, copy_drive_to_coast=copy_drive_to_coast, harmonics=harmonics,
                            tol=tol, **fields)
        for text in fit.warnings:
            warnings.warn(text, PhysicalWarning, stacklevel=2)
        return cls(**(_mesh_placeholders(fit.fields.get("mesh")) | fields | fit.fields))

    # -- I/O ----------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The fields that are set (None left out; series as lists)."""
        d = {}
        for f in fields(self):
            if f.name == "mesh":   # not an SI field: the fields at T_p are its data there
                continue
            v = getattr(self, f.name)
            if v is None or (isinstance(v, tuple) and not v):
                continue
            d[f.name] = list(v) if isinstance(v, tuple) else v
        return d

    def describe(self) -> list:
        """One line per field: name = value unit (description); absent excitation terms as 0."""
        out = []
        for k, f in GEAR_PAIR_FIELDS.items():
            v = getattr(self, k)
            if v is None:
                continue
            shown = (", ".join(f"{c:.6g}" for c in v) or "0") if isinstance(v, tuple) else f"{v:.6g}"
            out.append(f"{k} = {shown} {f.unit}  ({f.description})")
        if self.mesh is not None:
            out.append(self.mesh.line() + f"; here at T_p = {self.T_p:g} N m")
        return out


def _same(a, b) -> bool:
    """A given field value equal to the mesh's (1e-12 relative; series compared after trailing zeros)."""
    if isinstance(b, tuple):
        a = list(a) if isinstance(a, (list, tuple)) else [a]
        n = max(len(a), len(b))
        a, b = a + [0.0] * (n - len(a)), list(b) + [0.0] * (n - len(b))
        scale = max([abs(float(x)) for x in b] + [1e-300])
        try:
            return all(abs(float(x) - y) <= 1e-12 * scale for x, y in zip(a, b))
        except (TypeError, ValueError):
            return False
    try:
        return abs(float(a) - b) <= 1e-12 * abs(b)
    except (TypeError, ValueError):
        return False


def _mesh_placeholders(mesh) -> dict:
    """The fields a MeshByTorque gives, left out (None / ()), for a constructor call beside ``mesh``."""
    if mesh is None:
        return {}
    return {k: (() if GEAR_PAIR_FIELDS[k].kind == "series" else None) for k in mesh.names}


def _dimensionless_word_in_gear_pair(key, d) -> str:
    """Why a parameter of Eq. (31) is not a field of the SI description, with the SI field to give instead
    (for zeta the number, when the table gives sigma's quantities: damping_ratio = zeta (1 + sigma))."""
    text = "is a parameter of the dimensionless set of Eq. (31), not a field of the SI description: give "
    if key == "zeta":
        try:
            sigma = d["lambda_gd1"] ** 2 * d["I_p"] / (d["lambda_pd1"] ** 2 * d["I_g"])   # (31c)
            number = f" = {float(d['zeta']):g} x (1 + {sigma:.6g}) = {float(d['zeta']) * (1 + sigma):.6g} for this pair"
        except (KeyError, TypeError, ValueError, ArithmeticError):
            number = ""
        return text + f"damping_ratio = zeta (1 + sigma){number} (Eq. 31b), or c_d1 [N s/m]"
    return text + {"Tp": "T_p [N m] = Tp b omega_n^2 I_p / lambda_pd1 (Eq. 31d)", "e": "te [m] = e b (Eq. 30)",
                   "sigma": "I_g [kg m^2] = I_p lambda_gd1^2 / (sigma lambda_pd1^2) (Eq. 31c)"}[key]


def gear_pair_from_dict(d, name: str = "gear_pair", mesh=None) -> GearPair:
    """A :class:`GearPair` from a table (TOML names = field names); unknown or missing keys are errors.
    ``mesh``: a MeshByTorque giving te, k_d1, ... (at the table's T_p)."""
    from ..common.errors import ParameterError
    if not isinstance(d, dict):
        raise ParameterError(name, d, "must be a table of key = value")
    unknown = [k for k in d if k not in GEAR_PAIR_FIELDS]
    if unknown and unknown[0] in ("zeta", "Tp", "e", "sigma"):   # a dimensionless word: its number differs here
        raise ParameterError(f"{name}.{unknown[0]}", d[unknown[0]], _dimensionless_word_in_gear_pair(unknown[0], d))
    if unknown:
        raise ParameterError(f"{name}.{unknown[0]}", d[unknown[0]],
                             f"unknown field; valid: {', '.join(GEAR_PAIR_FIELDS)}")
    missing = [k for k in REQUIRED if k not in d and not (mesh is not None and k in mesh.names)]
    if missing:
        f = GEAR_PAIR_FIELDS[missing[0]]
        raise ParameterError(f"{name}.{f.name}", None, f"is required ({f.unit}: {f.description}); required: "
                             f"{', '.join(REQUIRED)}")
    if mesh is not None:
        return GearPair(**(_mesh_placeholders(mesh) | d), mesh=mesh)
    return GearPair(**d)


def gear_pair_with(base: dict, changes: dict, mesh=None) -> GearPair:
    """The :class:`GearPair` of the fields ``base`` with ``changes`` on top (each a dict field -> value).

    A damping given in ``changes`` (``damping_ratio`` or ``c_d1``, the fields of a ``one_of`` pair in
    GEAR_PAIR_FIELDS) replaces the base's damping with the fields that go with it (``c_c1``); any other
    field replaces the base's value. The pair then obeys the same rules as any GearPair: ``c_c1`` set
    beside a damping ratio is refused as ``GearPair(..., damping_ratio=..., c_c1=...)`` is. ``mesh``: a
    MeshByTorque giving te, k_d1, ... at the pair's T_p (those fields then left out of ``base`` and
    ``changes``).

    Examples
    --------
    >>> import hbm_core as hc
    >>> from hbm_core.model.physical import gear_pair_with
    >>> base = hc.gear_pair_preset("truck-axle").to_dict()
    >>> gear_pair_with(base, {"c_d1": 300.0}).damping_ratio is None     # c_d1 replaces the ratio
    True
    """
    d = dict(base)
    for k, f in GEAR_PAIR_FIELDS.items():
        if f.one_of is not None and (k in changes or f.one_of in changes):
            group = {k, f.one_of}
            group |= {g for g, gf in GEAR_PAIR_FIELDS.items() if gf.requires in group}
            for g in group:
                d.pop(g, None)
    d.update(changes)
    if mesh is not None:
        return GearPair(**(d | _mesh_placeholders(mesh)), mesh=mesh)
    return GearPair(**d)


def load_gear_pair(path) -> GearPair:
    """Read a gear pair from a TOML file holding one ``[gear_pair]`` table (and optionally a ``[mesh_data]`` table).

    The keys are the fields of :class:`GearPair`, in SI units (m, N/m, N s/m, kg m^2, N m); the file is
    read through the size-limited reader of ``hbm_core.load_toml`` (a regular UTF-8 file of at most 1 MiB).
    A ``[mesh_data]`` table names mesh tables (CSV, paths relative to the TOML file): ``drive``, ``coast``,
    ``copy_drive_to_coast``, ``harmonics``; they are fitted as :meth:`GearPair.from_mesh_data` does and fill
    te, k_d1, k_d, k_c1, k_c (and T_p, from the drive table's torque, if the table has none). ``drive = [...]``
    (and ``coast = [...]``): tables at several torques, interpolated at T_p (:meth:`GearPair.at_torque`;
    T_p, if not given: the lowest torque).

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.

    Returns
    -------
    GearPair
        The gear pair the table describes.

    Raises
    ------
    ParameterError
        If ``path`` is not a path, the file is unreadable, too large or malformed, has no ``[gear_pair]``
        table or other tables beside it (but ``[mesh_data]``), a field is unknown, missing or invalid, or a
        mesh table is bad (naming its file and row or column).

    Examples
    --------
    >>> import os, tempfile, hbm_core as hc
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "pair.toml")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("[gear_pair]\\nz_p = 9\\nz_g = 41\\nI_p = 2e-3\\nI_g = 0.25\\nlambda_pd1 = 0.03\\n"
    ...                      "lambda_gd1 = 0.12\\nk_d1 = 1e8\\nb = 50e-6\\nT_p = 20.0\\ndamping_ratio = 0.05\\n")
    ...     gp = hc.load_gear_pair(path)
    >>> gp.z_p, gp.b, gp.te                  # b in m; an excitation term not given is zero
    (9, 5e-05, ())
    """
    return read_gear_pair_file(path)[0]


#: the keys of a gear-pair file's [mesh_data] table -> what they are (fit_mesh_data's arguments)
MESH_DATA_KEYS = {"drive": "the drive flank's mesh table (CSV; a path relative to the TOML file), or a list of "
                           "them, one per torque",
                  "coast": "the coast flank's mesh table (CSV), or a list, one per drive table",
                  "copy_drive_to_coast": "true: the coast flank gets the drive flank's stiffness",
                  "harmonics": "mesh harmonics kept in each series (default: by significance)"}


def read_gear_pair_file(path) -> tuple:
    """(GearPair, MeshFit or None) of a TOML file: its [gear_pair] table and, if it has one, its [mesh_data]
    table (mesh tables fitted into te, k_d1, k_d, k_c1, k_c, T_p; :meth:`GearPair.from_mesh_data`)."""
    import warnings
    from ..common.errors import ParameterError
    from .params import read_toml
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise ParameterError("path", path, "must be a file path (str or os.PathLike) of a TOML file")
    data = read_toml(path, name="gear pair file")
    if "gear_pair" not in data:
        raise ParameterError("gear pair file", str(path), "needs a [gear_pair] table (fields: "
                             f"{', '.join(GEAR_PAIR_FIELDS)})")
    extra = [k for k in data if k not in ("gear_pair", "mesh_data")]
    if extra:
        raise ParameterError(f"gear pair file {path}", extra[0], "holds only the [gear_pair] table (and a "
                             "[mesh_data] table); the dimensionless keys belong in a --config file")
    mesh = data.get("mesh_data")
    if mesh is None:
        return gear_pair_from_dict(data["gear_pair"]), None
    from .meshdata import fit_mesh_data
    if not isinstance(mesh, dict):
        raise ParameterError("mesh_data", mesh, "must be a table: [mesh_data]")
    unknown = [k for k in mesh if k not in MESH_DATA_KEYS]
    if unknown:
        raise ParameterError(f"mesh_data.{unknown[0]}", mesh[unknown[0]], "unknown key; valid: "
                             + "; ".join(f"{k} ({v})" for k, v in MESH_DATA_KEYS.items()))
    if "drive" not in mesh:
        raise ParameterError("mesh_data.drive", None, "is required: " + MESH_DATA_KEYS["drive"])
    here = os.path.dirname(os.path.abspath(os.fspath(path)))
    tables = {}
    for k in ("drive", "coast"):
        if k in mesh:
            many = isinstance(mesh[k], list)
            paths = mesh[k] if many else [mesh[k]]
            if not paths or not all(isinstance(v, str) for v in paths):
                raise ParameterError(f"mesh_data.{k}", mesh[k], "must be the path of a CSV file (a string), or a "
                                     "list of them (one per torque)")
            paths = [os.path.join(here, os.path.expanduser(v)) for v in paths]
            tables[k] = paths if many else paths[0]
    gp_table = data["gear_pair"]
    if not isinstance(gp_table, dict):
        raise ParameterError("gear_pair", gp_table, "must be a table of key = value")
    unknown = [k for k in gp_table if k not in GEAR_PAIR_FIELDS]
    if unknown:   # the same refusal as without mesh data
        gear_pair_from_dict(gp_table)
    fit = fit_mesh_data(tables["drive"], tables.get("coast"),
                        copy_drive_to_coast=mesh.get("copy_drive_to_coast", False),
                        harmonics=mesh.get("harmonics"), **gp_table)
    for text in fit.warnings:
        warnings.warn(text, PhysicalWarning, stacklevel=3)
    fitted = dict(fit.fields)
    mesh = fitted.pop("mesh", None)   # tables at several torques: interpolated at T_p
    return gear_pair_from_dict(gp_table | fitted, mesh=mesh), fit


def dumps_gear_pair(gp: GearPair) -> str:
    lines = ["# hbm-core gear pair in SI units; series: coefficients after the mean, cos 1, sin 1, cos 2, ...",
             "[gear_pair]"]
    for k, v in gp.to_dict().items():
        val = "[" + ", ".join(repr(float(c)) for c in v) + "]" if isinstance(v, list) else \
            (str(v) if isinstance(v, int) else repr(float(v)))
        lines.append(f"{k} = {val}   # {GEAR_PAIR_FIELDS[k].unit}")
    return "\n".join(lines) + "\n"



@dataclass(frozen=True)
class Conversion:
    """A gear pair in the dimensionless form of Eq. (31), with its scales and speed axes.

    Made by :meth:`hbm_core.GearPair.dimensionless` (not by hand). The speeds convert linearly: mesh
    frequency omega~ (units of omega_n) = z_p (2 pi rpm / 60) / omega_n; lengths x = b x~, forces
    W = k_d1 b W~.

    Attributes
    ----------
    gear_pair : GearPair
        The SI description it was made from.
    params : Params
        The dimensionless parameters of Eq. (31) (what ``frequency_response`` and ``run_up`` take).
    scales : Scales
        The scales of Eqs. (18)-(31): ``omega_n`` [rad/s], ``m_ed1`` [kg], length b [m], force k_d1 b [N].
    zero : tuple of str
        The excitation terms that were not given (zero): nothing is inherited from Table 1.

    Examples
    --------
    >>> import hbm_core as hc
    >>> conv = hc.gear_pair_preset("light-load").dimensionless()
    >>> round(conv.rpm_from_omega(1.0), 2), round(conv.mesh_hz_from_omega(1.0), 2)   # omega~ = 1: f_n
    (7559.44, 1133.92)
    >>> round(conv.omega_from_rpm(7559.44), 6), conv.static_force    # T_p / lambda_pd1 [N]
    (1.0, 666.6666666666667)
    """

    gear_pair: GearPair
    params: Params
    scales: Scales
    zero: tuple

    @property
    def z_p(self) -> int:
        return self.gear_pair.z_p

    def omega_from_rpm(self, rpm):
        """omega~ = z_p * (2 pi rpm / 60) / omega_n for a pinion speed in rpm."""
        return self.z_p * (2.0 * math.pi / 60.0) * rpm / self.scales.omega_n

    def rpm_from_omega(self, omega):
        """Pinion speed [rpm] for a dimensionless mesh frequency omega~."""
        return omega * self.scales.omega_n * 60.0 / (2.0 * math.pi * self.z_p)

    def omega_from_mesh_hz(self, hz):
        """omega~ = 2 pi f_mesh / omega_n for a mesh frequency in Hz."""
        return 2.0 * math.pi * hz / self.scales.omega_n

    def mesh_hz_from_omega(self, omega):
        """Mesh frequency [Hz] for omega~."""
        return omega * self.scales.omega_n / (2.0 * math.pi)

    @property
    def static_force(self) -> float:
        """Static mesh force T_p / lambda_pd1 [N] (the force that balances the pinion torque)."""
        return self.gear_pair.T_p / self.gear_pair.lambda_pd1

    def summary(self) -> list:
        """Lines for a run's summary: the conversion and the terms that were zero."""
        sc, p = self.scales, self.params
        lines = [f"omega_n = {sc.omega_n:.6g} rad/s ({sc.omega_n / (2 * math.pi):.6g} Hz), m_ed1 = {sc.m_ed1:.6g} kg, "
                 f"sigma = {p.sigma:.6g}, zeta (Eq. 31b) = {p.zeta:.6g} (mesh damping ratio "
                 f"{self.gear_pair.damping_ratio_value:.6g}), T~p = {p.Tp:.6g}",
                 f"speed: omega~ 1 = {self.rpm_from_omega(1.0):.6g} pinion rpm = {self.mesh_hz_from_omega(1.0):.6g} "
                 "mesh Hz"]
        lines.append("zero (not given): " + (", ".join(self.zero) if self.zero else "none"))
        return lines


def paper_section_41() -> GearPair:
    """The paper's Section 4.1 / Table 2 gear pair in SI, each value stated.

    From the paper: tooth counts 10/43 (Table 2), I_p = 0.03 kg m^2, I_g = 0.08 kg m^2, lambda_pd1 =
    0.026 m, lambda_gd1 = 0.1119 m, k_d1 = 1.2e8 N/m, b = 20 µm, T_p = 0.5 N m (Section 4.1). The
    excitation of Table 1 in SI: stiffness harmonics (-0.0405, 0.0294) x k_d1, rotation-radius variation
    0.01 x the mean radius (cos 1), TE e~3 = -0.5 -> -0.5 b = -10 µm (sin 1); coast side = drive side
    (r_k = r_p = r_g = r_da = 1). Not given by the paper: the damping, taken as a mesh damping ratio
    of 0.05 (Table 1's zeta = 0.03 with this pair's sigma = 6.95 would be a ratio of 0.24).
    """
    k, lp, lg, b = 1.2e8, 0.026, 0.1119, 20e-6
    return GearPair(z_p=10, z_g=43, I_p=0.03, I_g=0.08, lambda_pd1=lp, lambda_gd1=lg, k_d1=k, b=b, T_p=0.5,
                    damping_ratio=0.05, k_d=(-0.0405 * k, 0.0294 * k), k_c=(-0.0405 * k, 0.0294 * k),
                    lambda_pd=(0.01 * lp, 0.0), lambda_pc=(0.01 * lp, 0.0), lambda_gd=(0.01 * lg, 0.0),
                    lambda_gc=(0.01 * lg, 0.0), te=(0.0, -0.5 * b))


def truck_axle() -> GearPair:
    """A second, realistic gear pair (defined here, not from the paper): a truck rear-axle hypoid,
    11/41 teeth, pinion 0.012 kg m^2, gear 0.9 kg m^2, radii 0.035 / 0.13 m, mesh stiffness 3e8 N/m with
    8 % / 3 % first and second mesh harmonics, coast side 0.85 x, half backlash 75 µm, TE 2 µm (order 1)
    and 0.6 µm (order 2), mesh damping ratio 0.06, pinion torque 600 N m."""
    k = 3e8
    return GearPair(z_p=11, z_g=41, I_p=0.012, I_g=0.9, lambda_pd1=0.035, lambda_gd1=0.13, k_d1=k, b=75e-6,
                    T_p=600.0, damping_ratio=0.06, k_c1=0.85 * k, k_d=(-0.08 * k, 0.0, 0.03 * k, 0.0),
                    k_c=(-0.08 * 0.85 * k, 0.0), te=(2e-6, 0.0, 0.0, 0.6e-6))


def light_load() -> GearPair:
    """A passenger-car final drive at light load (defined here, the README's worked example): 9/41 teeth,
    pinion 2e-3 kg m^2, gear 0.25 kg m^2, radii 0.03 / 0.12 m, mesh stiffness 1e8 N/m with an 8 % first
    harmonic (both flanks), half backlash 50 µm, TE 5 µm (sine, order 1), mesh damping ratio 0.05, pinion
    torque 20 N m. Its response loses contact near resonance and folds: run-ups jump at about 5840 rpm,
    run-downs at about 4780 rpm."""
    return GearPair(z_p=9, z_g=41, I_p=2.0e-3, I_g=0.25, lambda_pd1=0.030, lambda_gd1=0.120, k_d1=1.0e8,
                    k_d=(8e6, 0.0), k_c=(8e6, 0.0), damping_ratio=0.05, b=50e-6, te=(0.0, 5e-6), T_p=20.0)


GEAR_PAIR_PRESETS = {"paper-4.1": paper_section_41, "truck-axle": truck_axle, "light-load": light_load}


def gear_pair_preset(name: str) -> GearPair:
    """A gear pair defined in the package, in SI units.

    ``"paper-4.1"``: the paper's Section 4.1 / Table 2 pair (10/43 teeth, b = 20 µm, T_p = 0.5 N m, mesh
    damping ratio 0.05, which the paper does not give); ``"truck-axle"``: a truck rear-axle hypoid (11/41,
    b = 75 µm, T_p = 600 N m); ``"light-load"``: a passenger-car final drive at light load (9/41, b = 50 µm,
    T_p = 20 N m), whose response loses contact and folds near resonance.

    Parameters
    ----------
    name : {"paper-4.1", "truck-axle", "light-load"}
        The preset.

    Returns
    -------
    GearPair
        A new gear pair (each call builds one).

    Raises
    ------
    ParameterError
        If ``name`` is not one of the presets.

    Examples
    --------
    >>> import hbm_core as hc
    >>> gp = hc.gear_pair_preset("paper-4.1")
    >>> gp.z_p, gp.z_g, gp.b, gp.T_p         # b [m], T_p [N m]
    (10, 43, 2e-05, 0.5)
    >>> gp.te                                # TE e~3 = -0.5: -0.5 b = -10 µm, sin 1 [m]
    (0.0, -1e-05)
    """
    from ..common.errors import ParameterError
    if not isinstance(name, str) or name not in GEAR_PAIR_PRESETS:
        raise ParameterError("gear pair preset", name, f"must be one of {', '.join(GEAR_PAIR_PRESETS)}")
    return GEAR_PAIR_PRESETS[name]()
