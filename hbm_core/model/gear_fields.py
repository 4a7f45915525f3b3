"""The SI fields of a gear pair, declared once: name, unit, description, rule, usual range.

Everything that reads, checks, writes or documents a gear pair in SI units derives from
:data:`GEAR_PAIR_FIELDS`: ``GearPair``'s validation and its PhysicalWarnings, the TOML reader and
writer, the FMU's SI parameters (units, min / max, the set-time check, the read-back), the CLI help,
the FMU's documentation and the field table of docs/units.md (:func:`markdown_table`).

Series are Fourier coefficients after the mean, in the paper's order cos 1, sin 1, cos 2, sin 2, ...
of the mesh phase (Eqs. 22-30), in the unit of the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..common import checks
from ..common.errors import ParameterError

#: SI text of a unit -> its FMI 2.0 unit string (modelDescription.xml)
FMI_UNITS = {"1": "1", "m": "m", "kg m^2": "kg.m2", "N/m": "N/m", "N s/m": "N.s/m", "N m": "N.m"}


@dataclass(frozen=True)
class Field:
    """One SI field of a gear pair.

    ``kind``: "int", "real" or "series" (a list of coefficients after the mean). ``lo`` / ``hi``: the
    closed range a value must lie in at construction (None: unbounded); ``zero_ok``: 0 is allowed
    below ``lo``. ``optional``: may be left out; ``default_from``: the field it then takes its value
    from. ``one_of``: exactly one of this field and that one is given. ``requires``: this field is
    given only beside that one (``why`` says why). ``usual``: the range usual for automotive /
    industrial pairs (outside: a PhysicalWarning). ``dimensionless``: the quantity of Eq. (31) it
    gives, for messages; for a series ``scale`` is the field its ratio is taken to (Eq. 30: TE / b).
    """

    name: str
    unit: str
    description: str
    kind: str = "real"
    lo: float | None = checks.PHYS_MIN
    hi: float | None = checks.PHYS_MAX
    zero_ok: bool = False
    optional: bool = False
    default_from: str | None = None
    one_of: str | None = None
    requires: str | None = None
    why: str = ""
    usual: tuple | None = None
    dimensionless: str = ""
    scale: str | None = None

    @property
    def fmi_unit(self) -> str:
        return FMI_UNITS[self.unit]

    @property
    def unit_text(self) -> str:
        """' unit' after a value ('' for a dimensionless one)."""
        return "" if self.unit == "1" else " " + self.unit

    def check(self, value):
        """The value, checked against the field's rule (ParameterError naming the field and its range)."""
        if self.kind == "int":
            return checks.integer(self.name, value, self.lo, self.hi)
        if self.kind == "series":
            if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
                raise ParameterError(self.name, value, "must be a list of finite numbers (coefficients after the "
                                     "mean: cos 1, sin 1, cos 2, ... of the mesh phase)")
            import itertools   # the length first: 100 000 coefficients are refused at once, not after reading
            values = list(itertools.islice(value, checks.MAX_SERIES + 1))
            if len(values) > checks.MAX_SERIES:
                n = len(value) if hasattr(value, "__len__") else f"more than {checks.MAX_SERIES}"
                raise ParameterError(self.name, f"{n} coefficients", f"must have at most {checks.MAX_SERIES} "
                                     f"coefficients ({checks.MAX_HARMONICS} mesh harmonics, cos and sin)")
            return tuple(checks.real(f"{self.name}[{i}]", c) for i, c in enumerate(values))
        if (self.lo, self.hi) == (checks.PHYS_MIN, checks.PHYS_MAX):
            return checks.physical(self.name, value, zero_ok=self.zero_ok)   # every scale a normal float
        return checks.real(self.name, value, self.lo, self.hi)

    def bounds(self):
        """(min, max) as declared in an FMU's model description: the closed range :meth:`check` enforces
        (0 for a field that may be zero; None: unbounded)."""
        if self.kind == "series":
            return None, None
        return (0.0 if self.zero_ok else self.lo), self.hi

    def range_text(self) -> str:
        """The range :meth:`check` enforces, for help texts ('1e-30 ... 1e+30', '>= 0', ...)."""
        if self.kind == "series":
            return "finite"
        lo, hi = self.bounds()
        fmt = (lambda v: str(int(v))) if self.kind == "int" else (lambda v: f"{v:g}")
        if lo is not None and hi is not None:
            return (f"0 or {fmt(self.lo)} ... {fmt(hi)}" if self.zero_ok else f"{fmt(lo)} ... {fmt(hi)}")
        return f">= {fmt(lo)}" if lo is not None else "finite"

    def harmonic_names(self, harmonics: int) -> list:
        """The names of a series' coefficients as scalar variables: ``name``_cos1, ``name``_sin1, ..."""
        return [f"{self.name}_{'cos' if i % 2 == 0 else 'sin'}{i // 2 + 1}" for i in range(2 * harmonics)]


_F = Field
_R = dict(kind="series", lo=None, hi=None, optional=True)
#: The gear pair's SI fields, in the order of the docs, the help and the written files.
GEAR_PAIR_FIELDS: dict[str, Field] = {f.name: f for f in (
    _F("z_p", "1", "pinion tooth count (mesh frequency = z_p x pinion speed)", kind="int", lo=1, hi=10_000,
       usual=(3, 200)),
    _F("z_g", "1", "gear tooth count (gear ratio = z_g / z_p)", kind="int", lo=1, hi=10_000, usual=(3, 400)),
    _F("I_p", "kg m^2", "pinion inertia", usual=(1e-6, 1e2),
       dimensionless="m_ed1 = I_p / (lambda_pd1^2 (1 + sigma)), Eqs. 18c, 31c"),
    _F("I_g", "kg m^2", "gear inertia", usual=(1e-6, 1e3),
       dimensionless="sigma = I_p lambda_gd1^2 / (I_g lambda_pd1^2), Eq. 31c"),
    _F("lambda_pd1", "m", "mean pinion drive-side rotation radius (Eq. 26)", usual=(1e-3, 1.0),
       dimensionless="torque scale b omega_n^2 I_p / lambda_pd1, Eq. 31d; base radius of the pinion's mesh torque"),
    _F("lambda_gd1", "m", "mean gear drive-side rotation radius (Eq. 28)", usual=(1e-3, 2.0),
       dimensionless="sigma, Eq. 31c; base radius of the gear's mesh torque"),
    _F("lambda_pc1", "m", "mean pinion coast-side rotation radius (Eq. 27; default: lambda_pd1)", optional=True,
       default_from="lambda_pd1", dimensionless="r_p = lambda_pc1 / lambda_pd1, Eq. 31n"),
    _F("lambda_gc1", "m", "mean gear coast-side rotation radius (Eq. 29; default: lambda_gd1)", optional=True,
       default_from="lambda_gd1", dimensionless="r_g = lambda_gc1 / lambda_gd1, Eq. 31o"),
    _F("lambda_pd", "m", "variation of lambda_pd by mesh harmonic (default: none)", **_R,
       dimensionless="lambda_pd", scale="lambda_pd1"),
    _F("lambda_pc", "m", "variation of lambda_pc by mesh harmonic (default: none)", **_R,
       dimensionless="lambda_pc", scale="lambda_pc1"),
    _F("lambda_gd", "m", "variation of lambda_gd by mesh harmonic (default: none)", **_R,
       dimensionless="lambda_gd", scale="lambda_gd1"),
    _F("lambda_gc", "m", "variation of lambda_gc by mesh harmonic (default: none)", **_R,
       dimensionless="lambda_gc", scale="lambda_gc1"),
    _F("k_d1", "N/m", "mean drive-side mesh stiffness (Eq. 22)", usual=(1e7, 1e10),
       dimensionless="force scale k_d1 b; omega_n = sqrt(k_d1 / m_ed1), Eq. 20"),
    _F("k_c1", "N/m", "mean coast-side mesh stiffness (Eq. 23; default: k_d1)", zero_ok=True, optional=True,
       default_from="k_d1", dimensionless="r_k = k_c1 / k_d1, Eq. 31i"),
    _F("k_d", "N/m", "drive-side mesh stiffness harmonics (default: none)", **_R, dimensionless="k_d",
       scale="k_d1"),
    _F("k_c", "N/m", "coast-side mesh stiffness harmonics (default: none)", **_R, dimensionless="k_c",
       scale="k_c1"),
    _F("damping_ratio", "1", "mesh damping ratio c_d1 / (2 sqrt(k_d1 m_ed1)) = zeta (1 + sigma); the coast side "
       "has the same (give it or c_d1, not both)", lo=0.0, hi=None, optional=True, one_of="c_d1",
       usual=(0.005, 0.2), dimensionless="zeta = damping_ratio / (1 + sigma), Eq. 31b"),
    _F("c_d1", "N s/m", "mean drive-side mesh damping (give it or damping_ratio, not both)", zero_ok=True,
       optional=True, dimensionless="zeta = lambda_pd1^2 c_d1 / (2 I_p omega_n), Eq. 31b"),
    _F("c_c1", "N s/m", "mean coast-side mesh damping (with c_d1 only; default: c_d1)", zero_ok=True,
       optional=True, default_from="c_d1", requires="c_d1",
       why="with damping_ratio the coast side has the drive side's damping (give c_d1 and c_c1 instead)",
       dimensionless="r_da = c_c1 / c_d1, Eq. 31g"),
    _F("b", "m", "half backlash", usual=(1e-6, 1e-3), dimensionless="length scale, x = b x~, Eq. 19"),
    _F("te", "m", "kinematic transmission error by mesh harmonic, zero mean (Eq. 30; default: none)", **_R,
       dimensionless="e", scale="b"),
    _F("T_p", "N m", "pinion torque (the gear torque balances it: T_g = T_p lambda_gd1 / lambda_pd1, Eq. 31e)",
       lo=-checks.PHYS_MAX, dimensionless="T~p = lambda_pd1 T_p / (b omega_n^2 I_p), Eq. 31d"),
)}
del _F, _R

#: the series fields (Fourier coefficients after the mean)
SERIES = tuple(k for k, f in GEAR_PAIR_FIELDS.items() if f.kind == "series")
#: the fields a gear pair must give
REQUIRED = tuple(k for k, f in GEAR_PAIR_FIELDS.items() if not f.optional)


def check_fields(values: dict) -> dict:
    """``values`` (field -> value, None for a field left out) checked against the table: each value's own
    rule, then the rules between fields (one_of, requires). Returns the checked values."""
    out = {}
    for k, f in GEAR_PAIR_FIELDS.items():
        v = values.get(k, () if f.kind == "series" else None)
        out[k] = v if v is None and f.optional and f.kind != "series" else f.check(v)
    for k, f in GEAR_PAIR_FIELDS.items():
        if f.one_of is not None and (out[k] is None) == (out[f.one_of] is None):
            other = GEAR_PAIR_FIELDS[f.one_of]
            raise ParameterError(f"{k}/{f.one_of}", (out[k], out[f.one_of]), f"give exactly one: the mesh "
                                 f"damping ratio (e.g. 0.05) or {other.name} [{other.unit}]")
    for k, f in GEAR_PAIR_FIELDS.items():
        if f.requires is not None and out[k] is not None and out[f.requires] is None:
            raise ParameterError(k, out[k], f"goes with {f.requires} [{GEAR_PAIR_FIELDS[f.requires].unit}]; "
                                 + f.why)
    if out.get("c_d1") == 0.0 and out.get("c_c1"):
        # Eq. (31a) damps the coast flank with r_da c_d1 (r_da = c_c1 / c_d1, Eq. 31g): no coast damping
        # without drive-side damping (it was dropped silently: zeta = 0)
        raise ParameterError("c_c1", out["c_c1"], "needs c_d1 > 0: the coast damping is r_da c_d1 (Eq. 31g, r_da = "
                             "c_c1 / c_d1), so with c_d1 = 0 it would be zero")
    return out


def usual_range_warnings(values: dict) -> list:
    """The texts of the PhysicalWarnings for values (field -> value in use) outside the usual range."""
    out = []
    for k, f in GEAR_PAIR_FIELDS.items():
        v = values.get(k)
        if f.usual is None or v is None:
            continue
        lo, hi = f.usual
        if not lo <= v <= hi:
            out.append(f"{k} = {v:.4g}{f.unit_text} is outside the usual range {lo:g} ... {hi:g}"
                       + (" (the mesh damping ratio; c_d1 = 2 ratio sqrt(k_d1 m_ed1))" if k == "damping_ratio" else ""))
    return out


def markdown_table() -> str:
    """The field table of docs/units.md (a test checks the file holds it as generated here)."""
    rows = ["| field | unit | range | usual | description |", "|---|---|---|---|---|"]
    for f in GEAR_PAIR_FIELDS.values():
        usual = f"{f.usual[0]:g} ... {f.usual[1]:g}" if f.usual else ""
        req = "" if f.optional else " (required)"
        rows.append(f"| `{f.name}` | {f.unit} | {f.range_text()} | {usual} | {f.description}{req} |")
    return "\n".join(rows) + "\n"


def series_amplitude(coeffs) -> float:
    """Largest possible |sum of the harmonics| (the sum of the harmonic amplitudes), a bound on the peak."""
    c = list(coeffs) + [0.0] * (len(coeffs) % 2)
    return sum(math.hypot(c[i], c[i + 1]) for i in range(0, len(c), 2))
