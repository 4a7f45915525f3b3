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
from dataclasses import asdict, dataclass, fields

from ..common import checks
from ..common.errors import ParameterError
from .params import Params


@dataclass(frozen=True)
class PhysicalParams:
    """SI inputs: inertias [kg m^2], mean rotation radii [m], mean mesh stiffness [N/m],
    mean mesh damping [N s/m], half backlash b [m], pinion torque [N m]."""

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
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "T_p":
                checks.real(f.name, v, -checks.PHYS_MAX, checks.PHYS_MAX)
            else:  # within PHYS_MIN ... PHYS_MAX: every scale stays a normal float
                checks.physical(f.name, v, zero_ok=f.name in ("c_c1", "c_d1", "k_c1"))


@dataclass(frozen=True)
class Scales:
    m_ed1: float          # kg, Eq. (18c) at the mean radii
    omega_n: float        # rad/s, sqrt(k_d1 / m_ed1)
    time: float           # s per unit of t~ (1/omega_n)
    length: float         # m per unit of x~ (b)
    force: float          # N per unit of mesh force W~ (k_d1 b)
    torque: float         # N m per unit of T~p (b omega_n^2 I_p / lambda_pd1)
    lambda_pd1: float = math.nan   # m, mean pinion drive-side rotation radius (mesh torque on the pinion)
    lambda_gd1: float = math.nan   # m, mean gear drive-side rotation radius (mesh torque on the gear)

    def hz(self, omega_dimless):
        """Mesh frequency in Hz for a dimensionless frequency."""
        return omega_dimless * self.omega_n / (2 * math.pi)

    def to_dict(self):
        return asdict(self)


def dimensionless(phys: PhysicalParams, **series) -> tuple[Params, Scales]:
    """(Params, Scales) from physical quantities.

    ``series``: optional Fourier coefficients after the mean of Eqs. (22)-(29) as
    ratios (k_d, k_c, c_d, c_c, lambda_pd, ...), and ``e_m``: the transmission error
    coefficients in metres (divided by b, Eq. 30).
    """
    p = phys
    m_ed1 = 1.0 / (p.lambda_pd1**2 / p.I_p + p.lambda_gd1**2 / p.I_g)            # (18c)
    omega_n = math.sqrt(p.k_d1 / m_ed1)
    zeta = p.lambda_pd1**2 * p.c_d1 / (2.0 * p.I_p * omega_n)                     # (31b)
    sigma = p.lambda_gd1**2 * p.I_p / (p.lambda_pd1**2 * p.I_g)                   # (31c)
    Tp = p.lambda_pd1 * p.T_p / (p.b * omega_n**2 * p.I_p)                        # (31d), consistent form
    kw = dict(Tp=Tp, zeta=zeta, sigma=sigma, r_k=p.k_c1 / p.k_d1,
              r_da=(p.c_c1 / p.c_d1) if p.c_d1 > 0 else 1.0,
              r_p=p.lambda_pc1 / p.lambda_pd1, r_g=p.lambda_gc1 / p.lambda_gd1)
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
