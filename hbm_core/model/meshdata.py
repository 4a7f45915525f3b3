"""Mesh data as LTCA or a rig gives it -> the mesh-harmonic series of a gear pair (Eqs. 22, 23, 30).

A *mesh table* holds, against the pinion roll angle theta over one or more mesh cycles, a transmission
error TE(theta) and/or a mesh stiffness k(theta) of one flank at one torque (CSV, units in the header:
docs/units.md "Mesh data"). The conventions, drawn in docs/img/mesh_conventions.png:

* mesh phase phi = z_p theta: the series of Eqs. (22)-(30) are cos(y phi), sin(y phi) with phi = omega t,
  so the roll angle 0 of the table is mesh phase 0 (t = 0 of every run), not its first row;
* TE is positive with the pinion ahead of the gear, as delta = lambda_p theta_p - lambda_g theta_g (Eq. 16);
* the drive and coast flanks are separate tables (k_d and k_c, Eqs. 22-23); nothing is copied from one
  to the other unless asked (``copy_drive_to_coast``).

Loaded and unloaded TE. Eq. (31a) at rest (x~'' = x~' = 0, the quasi-static mesh of LTCA) on the drive
flank (x~ >= 1) gives f(x~) = x~ - 1 = (1 + sigma) T~p (lambda~_pd + sigma lambda~_gd) / (g_d k~_d) (Eqs.
31a, c, e, k), and with b (1 + sigma) T~p = T_p / (lambda_pd1 k_d1) (Eqs. 18c, 20, 31d) that is, in SI, the
deflection of the mesh under its static force:

    x - b = W_s(phi) / k_d(phi),   W_s = (T_p / lambda_pd1) (lambda~_pd + sigma lambda~_gd)
                                          / (lambda~_pd^2 + sigma lambda~_gd^2)        (= T_p / lambda_pd1
                                                                                        for constant radii)

and with x = delta - e (Eq. 18a) the loaded TE delta is the unloaded (kinematic) TE e of Eq. (30) plus
that deflection, up to a constant (the backlash b and the mean, which Eq. 30 leaves out):

    TE_loaded(phi) = e(phi) + W_s(phi) / k_d(phi) + const                       (drive flank)
    TE_loaded(phi) = e(phi) - W_c(phi) / k_c(phi) + const                       (coast flank, x~ <= -1)

with W_c = (|T| / lambda_pd1) (r_p lambda~_pc + sigma r_g lambda~_gc) / (r_p^2 lambda~_pc^2 +
sigma r_g^2 lambda~_gc^2) (Eqs. 31h, k, l, m; = |T| / lambda_pc1 for constant radii). The importer
subtracts the deflection sample by sample, with k the table's own fitted stiffness (or the pair's k_d1,
k_d), and fits e.

Imports: numpy, ``hbm_core.common`` and ``gear_fields`` (the SI units of the fields it fills).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from .gear_fields import GEAR_PAIR_FIELDS

#: largest mesh-data file read (a table of 100 000 rows is about 4 MB)
MAX_TABLE_BYTES = 16 << 20
#: most harmonics fitted when ``harmonics`` is not given (then truncated by significance)
AUTO_HARMONICS = 48
#: a harmonic is kept when its amplitude exceeds this many standard errors of a coefficient ...
SIGNIFICANT = 4.0
#: ... and ``tol`` x the largest harmonic (default tol)
TOL = 1e-3
#: content that is not mesh-periodic is reported when above this many standard errors and this fraction of
#: the largest mesh harmonic
NON_MESH_SIGNIFICANT, NON_MESH_FRACTION = 5.0, 0.01

# units a column may be given in -> factor to the SI unit of the field it fills (GEAR_PAIR_FIELDS: te and
# k_d1); "um" is accepted as typed on a keyboard, output says µm
_ANGLE = {"deg": math.pi / 180.0, "°": math.pi / 180.0, "rad": 1.0, "mrad": 1e-3}
_LENGTH = {"m": 1.0, "mm": 1e-3, "µm": 1e-6, "μm": 1e-6, "um": 1e-6, "nm": 1e-9}
_STIFFNESS = {"N/m": 1.0, "N/mm": 1e3, "N/µm": 1e6, "N/μm": 1e6, "N/um": 1e6, "kN/mm": 1e6}
_TORQUE = {"N m": 1.0, "Nm": 1.0, "N.m": 1.0, "N·m": 1.0, "kN m": 1e3}
#: the columns of a table: name -> (unit table, what it is)
COLUMNS = {"roll_angle": (_ANGLE, "pinion roll angle theta (mesh phase z_p theta; 0 = mesh phase 0)"),
           "te": (_LENGTH, "transmission error, positive with the pinion ahead (Eq. 16)"),
           "k": (_STIFFNESS, "mesh stiffness of the table's flank")}
#: the keys of a table's '# key = value' lines
KEYS = {"flank": "drive or coast (default drive)",
        "te": "loaded (under the table's torque, as LTCA and rigs give it) or unloaded (kinematic, Eq. 30)",
        "torque": "the load on the flank [N m], > 0 (needed for a loaded TE)",
        "te_sign": "pinion_ahead (default) or gear_ahead (the column is then negated)"}
FLANKS = ("drive", "coast")


def _si(name):
    return GEAR_PAIR_FIELDS[name].unit


@dataclass(frozen=True, eq=False)
class MeshTable:
    """One flank's mesh data at one torque, in SI: TE and/or mesh stiffness against the pinion roll angle.

    Parameters
    ----------
    roll_angle : array_like
        Pinion roll angle theta [rad], increasing, over at least one mesh cycle (2 pi / z_p); theta = 0
        is mesh phase 0.
    te : array_like, optional
        Transmission error [m] at each angle, positive with the pinion ahead of the gear (Eq. 16).
    k : array_like, optional
        Mesh stiffness [N/m] of the flank at each angle, > 0.
    te_kind : {"loaded", "unloaded"}, optional
        Whether ``te`` is under the load ``torque`` (LTCA, rig) or kinematic (Eq. 30); required with ``te``.
    torque : float, optional
        The load on the flank [N m], > 0; required for a loaded TE.
    flank : {"drive", "coast"}
        The flank the data are of (default "drive").
    source : str
        Where the data come from, for messages (a file name).

    Raises
    ------
    ParameterError
        For arrays of different lengths, not finite, angles not increasing or spanning less than a mesh
        cycle (checked when fitted, as it needs z_p), a stiffness <= 0, neither ``te`` nor ``k``, or a
        missing or invalid ``te_kind``, ``torque`` or ``flank``.

    Examples
    --------
    >>> import numpy as np, hbm_core as hc
    >>> theta = np.radians(np.arange(0.0, 40.0, 0.5))            # one mesh cycle of a 9-tooth pinion
    >>> t = hc.MeshTable(theta, te=2e-6 * np.sin(9 * theta), te_kind="unloaded")
    >>> t.flank, len(t.roll_angle)
    ('drive', 80)
    """

    roll_angle: np.ndarray
    te: np.ndarray | None = None
    k: np.ndarray | None = None
    te_kind: str | None = None
    torque: float | None = None
    flank: str = "drive"
    source: str = "mesh table"

    def __post_init__(self):
        src = self.source if isinstance(self.source, str) else "mesh table"
        object.__setattr__(self, "source", src)
        if self.flank not in FLANKS:
            raise ParameterError(f"{src}: flank", self.flank, "must be drive or coast")
        theta = _array(f"{src}: roll_angle", self.roll_angle)
        if theta.size < 3:
            raise ParameterError(f"{src}: roll_angle", f"{theta.size} values", "needs at least 3 rows")
        step = np.diff(theta)
        if not np.all(step > 0):
            i = int(np.argmax(~(step > 0))) + 1
            raise ParameterError(f"{src}: roll_angle row {i + 1}", float(theta[i]),
                                 f"must increase from row to row (row {i} has {float(theta[i - 1]):g} rad)")
        object.__setattr__(self, "roll_angle", theta)
        if self.te is None and self.k is None:
            raise ParameterError(f"{src}", "no te and no k", "a mesh table holds te, k or both")
        for name in ("te", "k"):
            v = getattr(self, name)
            if v is None:
                continue
            a = _array(f"{src}: {name}", v)
            if a.shape != theta.shape:
                raise ParameterError(f"{src}: {name}", f"{a.size} values", f"must have one value per roll angle "
                                     f"({theta.size})")
            if name == "k" and not np.all(a > 0):
                i = int(np.argmax(~(a > 0)))
                raise ParameterError(f"{src}: k row {i + 1}", float(a[i]), "must be > 0 N/m")
            object.__setattr__(self, name, a)
        if self.te is not None:
            if self.te_kind not in ("loaded", "unloaded"):
                raise ParameterError(f"{src}: te_kind", self.te_kind, "must be loaded (under the torque, as LTCA "
                                     "and rigs give it) or unloaded (kinematic, Eq. 30): say which")
            if self.te_kind == "loaded" and self.torque is None:
                raise ParameterError(f"{src}: torque", None, "a loaded TE needs the torque it was taken at [N m]")
        if self.torque is not None:
            object.__setattr__(self, "torque", checks.real(f"{src}: torque", self.torque, 0.0, lo_open=True))


def _array(name, v):
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, v, "must be a 1-D array of finite numbers") from None
    if a.ndim != 1:
        raise ParameterError(name, f"shape {a.shape}", "must be a 1-D array of finite numbers")
    if not np.all(np.isfinite(a)):
        i = int(np.argmax(~np.isfinite(a)))
        raise ParameterError(f"{name} row {i + 1}", float(a[i]), "must be finite")
    return a.copy()


# ------------------------------------------------------------------------------------------------ CSV
_HEADER = re.compile(r"^\s*([A-Za-z_]\w*)\s*\[\s*([^\]]*?)\s*\]\s*$")
_META = re.compile(r"^#\s*([A-Za-z_]\w*)\s*=\s*(.*?)\s*$")


def read_mesh_table(path) -> MeshTable:
    """Read one flank's mesh data at one torque from a CSV file (format: docs/units.md, "Mesh data").

    ``# key = value`` lines before the header give ``flank`` (drive/coast), ``te`` (loaded/unloaded),
    ``torque`` (e.g. ``250 N m``) and ``te_sign``; the header names the columns with their units in
    brackets: ``roll_angle [deg]`` (or rad, mrad), ``te [µm]`` (or um, nm, mm, m), ``k [N/m]`` (or N/mm,
    N/µm, kN/mm). Values are converted to SI.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (UTF-8, comma, semicolon or tab separated; at most 16 MiB).

    Returns
    -------
    MeshTable

    Raises
    ------
    ParameterError
        Naming the file and the line, the row or the column: an unreadable file, an unknown key, column
        or unit, a value that is not a number, a row of the wrong length, angles not increasing.

    Examples
    --------
    >>> import hbm_core as hc
    >>> t = hc.read_mesh_table(hc.mesh_data_example()["drive"])
    >>> t.flank, t.te_kind, t.torque, len(t.roll_angle)
    ('drive', 'loaded', 20.0, 160)
    """
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise ParameterError("mesh table", path, "must be a file path (str or os.PathLike) of a CSV file")
    src = os.path.basename(os.fspath(path)) or os.fspath(path)
    try:
        if not os.path.isfile(path):
            raise ParameterError("mesh table", os.fspath(path), "must be a readable regular file")
        if os.path.getsize(path) > MAX_TABLE_BYTES:
            raise ParameterError("mesh table", os.fspath(path), f"must be at most {MAX_TABLE_BYTES} bytes")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_TABLE_BYTES + 1)
    except OSError as exc:
        raise ParameterError("mesh table", os.fspath(path), f"must be a readable file ({exc.strerror})") from None
    if raw.startswith(b"\xef\xbb\xbf"):   # spreadsheets write UTF-8 with a byte-order mark
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ParameterError(f"{src} line {line}", f"byte 0x{raw[exc.start]:02x}", "is not UTF-8 (save the "
                             "table as UTF-8 CSV)") from None
    return _parse(text, src)


def _parse(text, src):
    meta, header, rows = {}, None, []
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _META.match(s)
            if m and header is None:
                key, value = m.group(1), m.group(2)
                if key not in KEYS:
                    raise ParameterError(f"{src} line {n}: {key}", value, "unknown key; valid: "
                                         + "; ".join(f"{k} ({v})" for k, v in KEYS.items())
                                         + checks.did_you_mean(key, KEYS))
                if key in meta:
                    raise ParameterError(f"{src} line {n}: {key}", value, "is given twice")
                meta[key] = (value, n)
            continue
        if header is None:
            header = (_columns(s, src, n), n)
            continue
        rows.append((n, s))
    if header is None:
        raise ParameterError(src, "no header", "needs a header row naming the columns with their units, e.g. "
                             "roll_angle [deg],te [µm],k [N/m]")
    (names, sep, factors), _ = header
    data = {k: [] for k in names}
    for n, s in rows:
        parts = [p.strip() for p in s.split(sep)]
        if len(parts) != len(names):
            raise ParameterError(f"{src} line {n}", s[:60], f"has {len(parts)} values; the header names "
                                 f"{len(names)} columns ({', '.join(names)})")
        for name, p, (unit, f) in zip(names, parts, factors):
            try:
                v = float(p)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise ParameterError(f"{src} line {n} (row {len(data[name]) + 1}), column {name} [{unit}]", p,
                                     "must be a finite number (a decimal point, not a comma)")
            data[name].append(v * f)
    if not rows:
        raise ParameterError(src, "no rows", "holds no data below its header")
    kw = {}
    flank = meta.get("flank", ("drive", 0))
    if flank[0] not in FLANKS:
        raise ParameterError(f"{src} line {flank[1]}: flank", flank[0], "must be drive or coast")
    kw["flank"] = flank[0]
    if "te" in meta:
        if meta["te"][0] not in ("loaded", "unloaded"):
            raise ParameterError(f"{src} line {meta['te'][1]}: te", meta["te"][0], "must be loaded or unloaded")
        kw["te_kind"] = meta["te"][0]
    elif "te" in data:
        raise ParameterError(f"{src}: te", "not said", "a table with a te column says '# te = loaded' (under "
                             "the torque, as LTCA and rigs give it) or '# te = unloaded' (kinematic, Eq. 30)")
    if "torque" in meta:
        kw["torque"] = _torque(src, *meta["torque"])
    sign = meta.get("te_sign", ("pinion_ahead", 0))
    if sign[0] not in ("pinion_ahead", "gear_ahead"):
        raise ParameterError(f"{src} line {sign[1]}: te_sign", sign[0], "must be pinion_ahead or gear_ahead")
    if "roll_angle" not in data:
        raise ParameterError(f"{src}: roll_angle", "missing", "the table needs a roll_angle column "
                             "(e.g. roll_angle [deg])")
    te = data.get("te")
    if te is not None and sign[0] == "gear_ahead":
        te = [-v for v in te]
    return MeshTable(np.array(data["roll_angle"]), te=None if te is None else np.array(te),
                     k=np.array(data["k"]) if "k" in data else None, source=src, **kw)


def _columns(line, src, n):
    sep = max((",", ";", "\t"), key=line.count)
    names, factors = [], []
    for cell in line.split(sep):
        m = _HEADER.match(cell)
        if not m:
            raise ParameterError(f"{src} line {n}: column", cell.strip(), "must be 'name [unit]' (e.g. "
                                 "roll_angle [deg], te [µm], k [N/m]): the units are part of the header")
        name, unit = m.group(1), m.group(2)
        if name not in COLUMNS:
            raise ParameterError(f"{src} line {n}: column", name, f"unknown; valid: {', '.join(COLUMNS)}"
                                 + checks.did_you_mean(name, COLUMNS))
        if name in names:
            raise ParameterError(f"{src} line {n}: column", name, "is given twice")
        units = COLUMNS[name][0]
        if unit not in units:
            raise ParameterError(f"{src} line {n}: column {name} [{unit}]", unit,
                                 f"unknown unit; valid: {', '.join(u for u in units if u != 'μm' and 'μ' not in u)}")
        names.append(name)
        factors.append((unit, units[unit]))
    return names, sep, factors


def _torque(src, text, n):
    m = re.match(r"^([-+0-9.eE]+)\s*(.*)$", text)
    try:
        v = float(m.group(1)) if m else math.nan
    except ValueError:
        v = math.nan
    unit = m.group(2).strip() if m else ""
    if unit not in _TORQUE or not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{src} line {n}: torque", text, "must be the load on the flank, a number > 0 "
                             "with its unit (e.g. 250 N m)")
    return v * _TORQUE[unit]


#: the torques [N m] of the example at several torques (``mesh_data_example(torques=True)``)
EXAMPLE_TORQUES = (10, 20, 40)


def mesh_data_example(torques: bool = False) -> dict:
    """The paths of the example mesh tables shipped in the package (its data: in the wheel).

    ``"drive"``: a loaded TE and the mesh stiffness of the drive flank at 20 N m over two mesh cycles;
    ``"coast"``: the coast flank's stiffness. They are the ``light-load`` preset's mesh as LTCA would give
    it (written by docs/generate_mesh_data.py): fitted, they give the preset's te, k_d and k_c back.
    With ``torques``: the same pair's mesh at 10, 20 and 40 N m (one cycle each; the 20 N m mesh is the
    preset's, the stiffness grows with the load and its variation and the TE change), a list per flank.

    Parameters
    ----------
    torques : bool
        False: the tables at one torque (20 N m); True: the tables at several torques.

    Returns
    -------
    dict
        {"drive": path, "coast": path} (str), or with ``torques`` {"drive": [paths], "coast": [paths]} in
        increasing torque.

    Raises
    ------
    ParameterError
        If ``torques`` is not a bool.

    Examples
    --------
    >>> import os, hbm_core as hc
    >>> sorted(os.path.basename(p) for p in hc.mesh_data_example().values())
    ['light_load_coast.csv', 'light_load_drive.csv']
    >>> [os.path.basename(p) for p in hc.mesh_data_example(torques=True)["drive"]]
    ['light_load_drive_10Nm.csv', 'light_load_drive_20Nm.csv', 'light_load_drive_40Nm.csv']
    """
    if not isinstance(torques, bool):
        raise ParameterError("torques", torques, "must be True (the tables at several torques) or False")
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
    if torques:
        return {f: [os.path.join(here, f"light_load_{f}_{t}Nm.csv") for t in EXAMPLE_TORQUES] for f in FLANKS}
    return {f: os.path.join(here, f"light_load_{f}.csv") for f in FLANKS}


# ------------------------------------------------------------------------------------------------ fitting
@dataclass(frozen=True)
class SeriesFit:
    """The least-squares mesh-harmonic series of one column (SI units of the field it fills).

    ``mean`` and ``coeffs`` (cos 1, sin 1, ... of the mesh phase, ``harmonics`` kept of ``fitted``);
    ``residual_rms``: RMS of the data minus the kept series; ``data_rms``: RMS of the data about its mean;
    ``non_mesh``: the largest amplitude at an order that is not a mesh harmonic (``non_mesh_order``, in
    mesh orders; 0.0 for a drift over the record), ``warning``: its text when it is significant.
    """

    name: str
    unit: str
    mean: float
    coeffs: tuple
    harmonics: int
    fitted: int
    residual_rms: float
    data_rms: float
    cycles: float
    non_mesh: float
    non_mesh_order: float
    warning: str | None

    def line(self) -> str:
        show = _show(self.unit)
        return (f"{self.name}: {self.harmonics} mesh harmonics kept of {self.fitted} fitted over "
                f"{self.cycles:.3g} mesh cycles, mean {show(self.mean)}, fit residual {show(self.residual_rms)} RMS "
                f"({100 * self.residual_rms / self.data_rms if self.data_rms > 0 else 0.0:.3g} % of the data's "
                f"{show(self.data_rms)} RMS about the mean)")


def _show(unit):
    if unit == "m":
        return lambda v: f"{v * 1e6:.4g} µm"
    return lambda v: f"{v:.4g} {unit}"


def _basis(phi, orders):
    cols = [np.ones_like(phi)]
    for o in orders:
        cols += [np.cos(o * phi), np.sin(o * phi)]
    return np.column_stack(cols)


def _cycles(phi):
    """Mesh cycles the samples cover: the phase range plus one median step (the row after the last)."""
    step = float(np.median(np.diff(phi)))
    return (float(phi[-1] - phi[0]) + step) / (2 * math.pi), step


def fit_mesh_series(roll_angle, values, z_p, *, harmonics=None, tol=TOL, name="te", unit="m",
                    source="mesh table") -> SeriesFit:
    """Least-squares fit of mean + sum_y (c_y cos(y phi) + s_y sin(y phi)), phi = z_p theta (Eqs. 22, 30).

    ``harmonics``: the number kept (int >= 0); None: fit up to ``AUTO_HARMONICS`` and keep harmonics 1 ... h
    where h is the highest whose amplitude exceeds both ``SIGNIFICANT`` standard errors of a coefficient
    (the residual's noise) and ``tol`` x the largest amplitude. Then the content that is not mesh-periodic
    is estimated by a joint fit of the mesh harmonics, a drift and, over n >= 2 whole cycles, the orders
    j / n between them (the period of the HBM is one mesh cycle: that content cannot enter the model).
    """
    theta = _array(f"{source}: roll_angle", roll_angle)
    y = _array(f"{source}: {name}", values)
    phi = z_p * theta
    cycles, step = _cycles(phi)
    if cycles < 1.0 - 1e-9:
        raise ParameterError(f"{source}: roll_angle", f"{math.degrees(theta[-1] - theta[0]):.4g} deg",
                             f"must span at least one mesh cycle: 360 / z_p = {360.0 / z_p:.4g} deg of pinion roll "
                             f"for z_p = {z_p} (the last row one step before the cycle's end)")
    per_cycle = 2 * math.pi / step
    h_max = max(0, min(checks.MAX_HARMONICS, (y.size - 1) // 2, int(math.ceil(per_cycle / 2)) - 1))
    if harmonics is not None:
        harmonics = checks.integer("harmonics", harmonics, 0, h_max)
    H = harmonics if harmonics is not None else min(h_max, AUTO_HARMONICS)
    A = _basis(phi, range(1, H + 1))
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    r = y - A @ c
    dof = max(1, y.size - A.shape[1])
    se = math.sqrt(float(r @ r) / dof) * math.sqrt(2.0 / y.size)   # standard error of one coefficient
    amp = np.hypot(c[1::2], c[2::2])
    if harmonics is None:
        big = float(amp.max()) if amp.size else 0.0
        keep = np.nonzero((amp > SIGNIFICANT * se) & (amp > tol * big))[0]
        h = int(keep[-1]) + 1 if keep.size else 0
    else:
        h = harmonics
    Ah = A[:, : 1 + 2 * h]
    ch, *_ = np.linalg.lstsq(Ah, y, rcond=None)
    res = y - Ah @ ch
    mean = float(np.mean(y))
    non, order = _non_mesh(phi, y, H, cycles)
    fit = SeriesFit(name, unit, float(ch[0]), tuple(float(v) for v in ch[1:]), h, H,
                    float(np.sqrt(np.mean(res**2))), float(np.sqrt(np.mean((y - mean) ** 2))), cycles,
                    non[0], order, None)
    big = float(np.hypot(ch[1::2], ch[2::2]).max()) if h else 0.0
    if non[0] > NON_MESH_SIGNIFICANT * non[1] and non[0] > NON_MESH_FRACTION * big and non[0] > 0:
        show = _show(unit)
        where = (f"a drift of {show(2 * non[0])} over the record" if order == 0.0 else
                 f"{show(non[0])} at order {order:.4g} of the mesh")
        text = (f"{source}: {name}: the data hold content that is not mesh-periodic: {where} (largest; "
                f"{100 * non[0] / big if big else math.inf:.3g} % of the largest mesh harmonic); the fit keeps "
                "the mesh harmonics only (the model's excitation repeats every mesh cycle)")
        fit = dataclasses.replace(fit, warning=text)
    return fit


def _non_mesh(phi, y, H, cycles):
    """((largest amplitude, its standard error), order) of what is not mesh-periodic: a joint fit of the H
    mesh harmonics with a linear drift (its half range as the amplitude, order 0) and, over n >= 2 whole
    cycles, the orders j / n that are not integers (below H + 1, as many as the samples allow). The largest
    is the one most standard errors above zero (from the fit's covariance: the drift is nearly a sum of the
    record's orders, so its error is large when they are in the fit too)."""
    n = int(math.floor(cycles + 1e-9))
    extra = [j / n for j in range(1, n * (H + 1)) if j % n] if n >= 2 else []
    room = max(0, (y.size - 2 * H - 3) // 4)     # keep the joint fit well over-determined
    extra = extra[: room]
    t = (phi - phi.mean()) / max(float(np.ptp(phi)), 1e-300)    # -1/2 ... 1/2 over the record
    A = np.column_stack([_basis(phi, list(range(1, H + 1)) + extra), t])
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    r = y - A @ c
    s2 = float(r @ r) / max(1, y.size - A.shape[1])
    var = s2 * np.diag(np.linalg.pinv(A.T @ A))
    k0 = 1 + 2 * H
    cands = [(abs(float(c[-1])) / 2.0, math.sqrt(var[-1]) / 2.0, 0.0)]    # half the change over the record
    for i, o in enumerate(extra):
        a, b = k0 + 2 * i, k0 + 2 * i + 1
        cands.append((float(math.hypot(c[a], c[b])), math.sqrt(0.5 * (var[a] + var[b])), float(o)))
    amp, se, order = max(cands, key=lambda v: v[0] / max(v[1], 1e-300 * max(v[0], 1e-300)))
    return (amp, se), order


@dataclass(frozen=True)
class MeshFit:
    """What :func:`fit_mesh_data` made of mesh tables.

    Attributes
    ----------
    fields : dict
        The gear-pair fields it fills, SI: ``te`` [m] (unloaded, Eq. 30), ``k_d1``, ``k_c1`` [N/m], ``k_d``,
        ``k_c`` [N/m] (cos 1, sin 1, ... of the mesh phase) and ``T_p`` [N m] (the drive table's torque),
        as far as the tables give them; with tables at several torques ``mesh`` (a :class:`MeshByTorque`:
        those fields at each torque) and ``T_p`` (the lowest torque, when not given) instead.
    fits : dict
        Series name -> its least-squares fit (mean, coefficients, harmonics kept of fitted, fit residual
        RMS, the largest content that is not mesh-periodic), SI.
    notes : tuple of str
        What was done (a loaded TE converted, a flank copied).
    warnings : tuple of str
        The texts :meth:`GearPair.from_mesh_data` gives as PhysicalWarnings (content that is not
        mesh-periodic, a coast flank left without data, a torque other than the tables').

    Examples
    --------
    >>> import hbm_core as hc
    >>> ex = hc.mesh_data_example()
    >>> fit = hc.fit_mesh_data(ex["drive"], ex["coast"], z_p=9, I_p=2e-3, I_g=0.25, lambda_pd1=0.03,
    ...                        lambda_gd1=0.12)
    >>> fit.fits["te"].harmonics, round(fit.fits["te"].residual_rms * 1e6, 4), fit.warnings
    (1, 0.0, ())
    >>> print(fit.summary()[2][:63])
    te: 1 mesh harmonics kept of 39 fitted over 2 mesh cycles, mean
    """

    fields: dict
    fits: dict
    notes: tuple
    warnings: tuple = field(default=())

    def summary(self) -> list:
        """Lines for a run's summary: each series' harmonics kept and fit residual, then the notes."""
        return [f.line() for f in self.fits.values()] + list(self.notes)


def _deflection(phi, k, torque, flank, pair):
    """Static deflection of the flank's mesh at each phase [m] (the module's docstring: Eq. 31a at rest):
    +W_s / k_d on the drive flank, -W_c / k_c on the coast flank, for the load ``torque`` > 0."""
    need = [n for n in ("I_p", "I_g", "lambda_pd1", "lambda_gd1") if pair.get(n) is None]
    if need:
        raise ParameterError(need[0], None, "is needed to convert a loaded TE (the static mesh force W_s, Eq. "
                             "31a at rest: sigma and lambda_pd1)")
    lp1, lg1 = float(pair["lambda_pd1"]), float(pair["lambda_gd1"])
    sigma = lg1**2 * pair["I_p"] / (lp1**2 * pair["I_g"])                          # (31c)
    side = "d" if flank == "drive" else "c"
    lpc1 = float(pair.get("lambda_pc1") or lp1)
    lgc1 = float(pair.get("lambda_gc1") or lg1)
    r_p, r_g = (1.0, 1.0) if side == "d" else (lpc1 / lp1, lgc1 / lg1)             # (31n, o)
    mean_p, mean_g = (lp1, lg1) if side == "d" else (lpc1, lgc1)
    lam_p = 1.0 + _series(phi, pair.get(f"lambda_p{side}", ())) / mean_p            # (26, 27)
    lam_g = 1.0 + _series(phi, pair.get(f"lambda_g{side}", ())) / mean_g            # (28, 29)
    W = (torque / lp1) * (r_p * lam_p + sigma * r_g * lam_g) / (r_p**2 * lam_p**2 + sigma * r_g**2 * lam_g**2)
    return (W if side == "d" else -W) / k


def _series(phi, coeffs):
    out = np.zeros_like(phi)
    for i, c in enumerate(coeffs):
        y = i // 2 + 1
        out += c * (np.cos(y * phi) if i % 2 == 0 else np.sin(y * phi))
    return out


def _table(t, role):
    if isinstance(t, MeshTable):
        return t
    if isinstance(t, (str, os.PathLike)) and not isinstance(t, bool):
        return read_mesh_table(t)
    raise ParameterError(role, t, "must be a MeshTable or the path of a mesh table (CSV)")


def fit_mesh_data(drive, coast=None, *, copy_drive_to_coast=False, harmonics=None, tol=TOL, **pair) -> MeshFit:
    """Fit mesh tables to the mesh-harmonic series of a gear pair: te (Eq. 30), k_d1, k_d (Eq. 22), k_c1,
    k_c (Eq. 23), converting a loaded TE to the unloaded TE of Eq. (30).

    The drive table gives k_d1 and k_d (its k column) and te (its TE, loaded: minus the static deflection
    W_s / k_d, see the module's docstring); the coast table gives k_c1 and k_c. Eq. (30) holds one kinematic
    TE for both flanks: it is taken from the drive table (from the coast table only when the drive table has
    none). Without a coast table the coast flank keeps no stiffness variation, unless ``copy_drive_to_coast``
    copies the drive's k_d1 and k_d to it.

    Parameters
    ----------
    drive : MeshTable or str or os.PathLike, or a list of them
        The drive flank's table (or its CSV file); a list: one table per torque (each saying its torque),
        fitted one by one into a :class:`MeshByTorque` (``fields["mesh"]``;
        ``hbm_core.model.meshdata.fit_mesh_by_torque``).
    coast : MeshTable or str or os.PathLike, or a list of them, optional
        The coast flank's table (with several drive tables: one per drive table, in the same order, or one
        for every torque).
    copy_drive_to_coast : bool
        Copy the drive flank's stiffness (k_d1, k_d) to the coast flank (k_c1, k_c); not with ``coast``.
    harmonics : int, optional
        Mesh harmonics kept in every series (0 ... the sampling's limit); default: chosen by significance.
    tol : float
        With ``harmonics`` None: harmonics below ``tol`` x the largest are dropped (default 1e-3).
    **pair
        The gear pair's other fields (``GearPair``'s, SI): ``z_p`` (required: the mesh phase is z_p theta);
        for a loaded TE I_p, I_g, lambda_pd1, lambda_gd1 (and the coast radii and radius series if given:
        the static mesh force); k_d1, k_d (k_c1, k_c) where a table has no k column.

    Returns
    -------
    MeshFit
        ``fields``: te, k_d1, k_d, k_c1, k_c and T_p (the drive table's torque when ``T_p`` is not given)
        as far as the tables give them; ``summary()``: harmonics kept and fit residuals.

    Raises
    ------
    ParameterError
        For a bad table (naming the file, the row or the column), a field given twice (by a table and in
        ``pair``), a table of the wrong flank, ``coast`` with ``copy_drive_to_coast``, a loaded TE without a
        stiffness, or too few samples for ``harmonics``.

    Examples
    --------
    >>> import hbm_core as hc
    >>> ex = hc.mesh_data_example()
    >>> fit = hc.fit_mesh_data(ex["drive"], ex["coast"], z_p=9, I_p=2e-3, I_g=0.25, lambda_pd1=0.03,
    ...                        lambda_gd1=0.12)
    >>> [round(c * 1e6, 3) for c in fit.fields["te"]]         # unloaded TE [µm]: 5 µm sin 1 (light-load)
    [0.0, 5.0]
    >>> round(fit.fields["k_d1"]), fit.fields["T_p"]
    (100000000, 20.0)
    """
    if isinstance(drive, (list, tuple)):   # tables at several torques (one: as a single table)
        if len(drive) != 1 or isinstance(coast, (list, tuple)) and len(coast) != 1:
            return fit_mesh_by_torque(drive, coast, copy_drive_to_coast=copy_drive_to_coast, harmonics=harmonics,
                                      tol=tol, **pair)
        drive, coast = drive[0], (coast[0] if isinstance(coast, (list, tuple)) else coast)
    for k, v in pair.items():   # the pair's fields by the table's rules, before they are used here
        if k not in GEAR_PAIR_FIELDS:
            raise ParameterError(k, v, f"is not a field of a gear pair; valid: {', '.join(GEAR_PAIR_FIELDS)}"
                                 + checks.did_you_mean(k, GEAR_PAIR_FIELDS))
        if v is not None:
            pair[k] = GEAR_PAIR_FIELDS[k].check(v)
    z_p = pair.get("z_p")
    if z_p is None:
        raise ParameterError("z_p", None, "is required: the mesh phase of a table is z_p x the pinion roll angle")
    z_p = GEAR_PAIR_FIELDS["z_p"].check(z_p)
    if not isinstance(copy_drive_to_coast, bool):
        raise ParameterError("copy_drive_to_coast", copy_drive_to_coast, "must be True or False")
    tol = checks.real("tol", tol, 0.0, 1.0)
    d = _table(drive, "drive")
    if d.flank != "drive":
        raise ParameterError(f"drive ({d.source})", d.flank, "must be a drive-flank table (# flank = drive)")
    c = None if coast is None else _table(coast, "coast")
    if c is not None and c.flank != "coast":
        raise ParameterError(f"coast ({c.source})", c.flank, "must be a coast-flank table (# flank = coast)")
    if c is not None and copy_drive_to_coast:
        raise ParameterError("copy_drive_to_coast", True, "copies the drive flank to the coast flank: give it or "
                             "a coast table, not both")
    out, fits, notes, warns = {}, {}, [], []

    def given(name, by):
        if pair.get(name) not in (None, (), []):
            raise ParameterError(name, pair[name], f"is given twice: by {by} and as a field (leave the field out)")

    def fit(t, col, name, unit, values=None):
        f = fit_mesh_series(t.roll_angle, getattr(t, col) if values is None else values, z_p,
                            harmonics=harmonics, tol=tol, name=name, unit=unit, source=t.source)
        fits[name] = f
        if f.warning:
            warns.append(f.warning)
        return f

    def stiffness(t, side):
        mean_name, series_name = f"k_{side}1", f"k_{side}"
        if t.k is not None:
            given(mean_name, f"{t.source}'s k column")
            given(series_name, f"{t.source}'s k column")
            f = fit(t, "k", series_name, _si("k_d1"))
            out[mean_name], out[series_name] = f.mean, f.coeffs
            return f.mean, f.coeffs
        mean = pair.get(mean_name)
        if mean is None and side == "c":
            mean = out.get("k_d1", pair.get("k_d1"))
        return mean, tuple(pair.get(series_name) or ())

    def unloaded(t, k_mean, k_series, side):
        phi = z_p * t.roll_angle
        if t.te_kind == "unloaded":
            return t.te
        if k_mean is None:
            raise ParameterError(f"{t.source}: k", None, f"a loaded TE needs the mesh stiffness: a k column or "
                                 f"k_{side}1 [N/m] (the deflection W / k is subtracted)")
        k = k_mean + _series(phi, k_series)
        if not np.all(k > 0):
            raise ParameterError(f"k_{side}", k_series, "gives a mesh stiffness <= 0 within the mesh cycle")
        defl = _deflection(phi, k, t.torque, t.flank, pair)
        notes.append(f"{t.source}: loaded TE at {t.torque:g} N m converted to the unloaded TE of Eq. (30): "
                     f"minus the static deflection W/k ({np.mean(np.abs(defl)) * 1e6:.4g} µm mean, "
                     f"{np.ptp(defl) * 1e6:.4g} µm peak to peak)")
        return t.te - defl

    kd1, kd = stiffness(d, "d")
    if c is not None:
        kc1, kc = stiffness(c, "c")
    elif copy_drive_to_coast:
        given("k_c1", "copy_drive_to_coast")
        given("k_c", "copy_drive_to_coast")
        if kd1 is not None:
            out["k_c1"], out["k_c"] = kd1, tuple(kd)
        notes.append("coast flank: the drive flank's stiffness copied (copy_drive_to_coast)")
    elif any(kd) and not pair.get("k_c"):
        warns.append(f"{d.source}: the coast flank has no mesh data: its stiffness stays constant (k_c1, no "
                     "harmonics) while the drive's varies; give a coast table or copy_drive_to_coast=True")
    te_from = d if d.te is not None else (c if c is not None and c.te is not None else None)
    if te_from is not None:
        given("te", f"{te_from.source}'s te column")
        if te_from is d:
            e = unloaded(d, kd1, kd, "d")
        else:
            e = unloaded(c, kc1, kc, "c")
            notes.append(f"te from the coast table {c.source} (the drive table has no te column)")
        f = fit(te_from, "te", "te", _si("te"), values=e)
        out["te"] = f.coeffs   # Eq. (30): zero mean
        if te_from is d and c is not None and c.te is not None:
            ec = unloaded(c, kc1, kc, "c")
            fc = fit_mesh_series(c.roll_angle, ec, z_p, harmonics=f.harmonics, tol=tol, name="te (coast)",
                                 source=c.source)
            phi = z_p * c.roll_angle
            diff = float(np.sqrt(np.mean((_series(phi, fc.coeffs) - _series(phi, f.coeffs)) ** 2)))
            warns.append(f"{c.source}: Eq. (30) holds one kinematic TE for both flanks: the coast table's te is "
                         f"not used (its unloaded TE differs from the drive's by {diff * 1e6:.4g} µm RMS)")
    torque = d.torque if d.torque is not None else None
    if pair.get("T_p") is None and torque is not None:
        out["T_p"] = torque
    elif torque is not None and abs(float(pair["T_p"]) - torque) > 1e-9 * torque:
        warns.append(f"T_p = {pair['T_p']:g} N m, but the mesh data are for {torque:g} N m (the mesh is that "
                     "of the tables' load)")
    return MeshFit(out, fits, tuple(notes), tuple(warns))


# ------------------------------------------------------------------------------------------------ several torques
#: the fields a load-dependent mesh gives at each torque (interpolated at the pair's T_p)
MESH_FIELDS = ("te", "k_d1", "k_d", "k_c1", "k_c")


def torque_weights(torques, T):
    """(i, w, side) of the interpolation rule: T between torques[i] and torques[i + 1] with weight w on
    torques[i + 1] (the value is (1 - w) row i + w row i + 1); ``side`` is -1 below the first torque, +1 above
    the last, 0 within (then at a table's torque w = 0 on that table: its data exactly). Outside, the end
    table's data (w = 0 or 1): the caller refuses (``GearPair.at_torque``) or clamps and says so (the FMU).

    Plain array arithmetic on a 1-D float array of increasing torques, so that numba compiles the same
    source for the FMU's native step (one rule for the library and the FMU)."""
    n = torques.shape[0]
    if n == 1:
        return 0, 0.0, (-1 if T < torques[0] else (1 if T > torques[0] else 0))
    if T < torques[0]:
        return 0, 0.0, -1
    if T > torques[n - 1]:
        return n - 2, 1.0, 1
    if T == torques[n - 1]:
        return n - 2, 1.0, 0
    i = 0
    while T >= torques[i + 1]:
        i += 1
    return i, (T - torques[i]) / (torques[i + 1] - torques[i]), 0


def blend_rows(out, rows, i, w):
    """out = (1 - w) rows[i] + w rows[i + 1] (w = 0: row i exactly); array arithmetic, numba-compilable."""
    if w == 0.0:
        out[:] = rows[i]
        return out
    out[:] = (1.0 - w) * rows[i] + w * rows[i + 1]
    return out


@dataclass(frozen=True)
class MeshByTorque:
    """A gear pair's mesh at several torques: the fitted fields te, k_d1, k_d, k_c1, k_c of each table,
    interpolated at the pair's T_p.

    **The interpolation rule** (docs/units.md, "Mesh data at several torques"): between neighbouring
    torques T_i <= T <= T_i+1, every SI coefficient is linear in T: c(T) = (1 - w) c_i + w c_i+1,
    w = (T - T_i) / (T_i+1 - T_i); at a table's torque, that table's fit exactly. The Fourier series is
    linear in its coefficients, so this is the curves k(phi) and e(phi) interpolated linearly point by point
    in mesh phase, whatever the harmonics kept (a series shorter than another has zeros beyond its end), and
    a stiffness between two positive curves stays positive. The quantities interpolated are the SI
    coefficients, not the dimensionless ratios k_d / k_d1 or e / b, which would not be linear point by
    point. The TE interpolated is the *unloaded* TE of Eq. (30): each loaded table is converted at its own
    torque and stiffness (minus W_s / k, Eq. 31a at rest), and the deflection at T is not interpolated but
    made by Eq. (31a) itself from T_p and the interpolated k. Outside the tables' torques nothing is
    extrapolated: :meth:`at` refuses (``clamp=True``: the end table's data).

    Parameters
    ----------
    torques : sequence of float
        The tables' torques [N m], increasing, finite (at least one).
    fields : sequence of dict
        One per torque: the fields {name: value} (SI, names of MESH_FIELDS: the same names at every torque).

    Raises
    ------
    ParameterError
        For torques not increasing or not finite, a count of field sets other than of torques, names other
        than MESH_FIELDS or not the same at every torque, or a value the field table refuses.

    Examples
    --------
    >>> import hbm_core as hc
    >>> m = hc.MeshByTorque([10.0, 40.0], [dict(k_d1=0.8e8, te=[0.0, 5e-6]), dict(k_d1=1.1e8, te=[0.0, 4e-6])])
    >>> at = m.at(20.0)                      # a third of the way: linear in each coefficient
    >>> round(at["k_d1"] / 1e8, 12), [round(c * 1e6, 12) + 0.0 for c in at["te"]]
    (0.9, [0.0, 4.666666666667])
    """

    torques: tuple
    fields: tuple

    def __post_init__(self):
        try:
            T = [float(v) for v in self.torques]
        except (TypeError, ValueError):
            raise ParameterError("torques", self.torques, "must be a sequence of torques [N m]") from None
        if not T or not all(math.isfinite(v) for v in T):
            raise ParameterError("torques", self.torques, "must be one or more finite torques [N m]")
        for a, b in zip(T, T[1:]):
            if not b > a:
                raise ParameterError("torques", self.torques, f"must increase ({b:g} N m after {a:g} N m: one table "
                                     "per torque)")
        sets = list(self.fields) if not isinstance(self.fields, dict) else [self.fields]
        if len(sets) != len(T):
            raise ParameterError("fields", f"{len(sets)} sets", f"must be one set of fields per torque ({len(T)})")
        sets = [dict(s) if not isinstance(s, dict) else s for s in sets]
        names = [k for k in MESH_FIELDS if k in sets[0]]
        for t, s in zip(T, sets):
            bad = [k for k in s if k not in MESH_FIELDS]
            if bad:
                raise ParameterError(f"fields at {t:g} N m: {bad[0]}", s[bad[0]], "is not a field of the mesh; valid: "
                                     + ", ".join(MESH_FIELDS))
            if [k for k in MESH_FIELDS if k in s] != names:
                raise ParameterError(f"fields at {t:g} N m", ", ".join(s), "must give the same fields at every torque "
                                     f"({', '.join(names)} at {T[0]:g} N m)")
        checked = []
        for k in names:
            vals = [GEAR_PAIR_FIELDS[k].check(s[k]) for s in sets]
            if GEAR_PAIR_FIELDS[k].kind == "series":   # zeros beyond a shorter series' end
                n = max(len(v) for v in vals)
                n += n % 2
                vals = [tuple(v) + (0.0,) * (n - len(v)) for v in vals]
            checked.append((k, tuple(vals)))
        object.__setattr__(self, "torques", tuple(T))
        object.__setattr__(self, "fields", tuple(checked))

    @property
    def names(self) -> tuple:
        """The fields the mesh gives (of MESH_FIELDS)."""
        return tuple(k for k, _ in self.fields)

    @property
    def range(self) -> tuple:
        """(lowest, highest) torque of the tables [N m]."""
        return self.torques[0], self.torques[-1]

    def rows(self):
        """(torques, rows, layout): the torques as an array, each torque's fields as one row of floats (the
        series' coefficients after their mean), and [(name, start, length, is_series)]: the form the rule
        is applied to (:func:`torque_weights`, :func:`blend_rows`)."""
        layout, cols, start = [], [], 0
        for k, vals in self.fields:
            series = GEAR_PAIR_FIELDS[k].kind == "series"
            n = len(vals[0]) if series else 1
            layout.append((k, start, n, series))
            cols.append(np.array([list(v) if series else [v] for v in vals], dtype=float).reshape(len(vals), n))
            start += n
        return np.array(self.torques), np.hstack(cols) if cols else np.zeros((len(self.torques), 0)), layout

    def at(self, T, clamp: bool = False) -> dict:
        """The fields at the torque ``T`` [N m] by the rule above (series with trailing zero harmonics
        dropped). Outside the tables' torques: ParameterError naming T_p and the range, or with ``clamp``
        the end table's fields."""
        T = checks.real("T_p", T)
        torques, rows, layout = self.rows()
        i, w, side = torque_weights(torques, T)
        if side != 0 and not clamp:
            lo, hi = self.range
            raise ParameterError("T_p", T, f"is outside the torques of the mesh data, {lo:g} ... {hi:g} N m (nothing "
                                 "is extrapolated: add a table at that torque)" if lo < hi else
                                 f"must be the mesh data's torque {lo:g} N m")
        v = blend_rows(np.empty(rows.shape[1]), rows, i, w)
        out = {}
        for k, start, n, series in layout:
            if series:
                c = [float(x) for x in v[start:start + n]]
                while len(c) >= 2 and c[-1] == 0.0 and c[-2] == 0.0:
                    del c[-2:]
                out[k] = tuple(c)
            else:
                out[k] = float(v[start])
        return out

    def line(self) -> str:
        """One line for a run's summary."""
        return (f"mesh data at {len(self.torques)} torques, " + ", ".join(f"{t:g}" for t in self.torques)
                + f" N m: {', '.join(self.names)} linear in T_p between them (outside: refused)")


def _table_list(t, role):
    """A sequence of tables (or paths), or None: a list; one table: None (not several torques)."""
    if isinstance(t, (list, tuple)):
        return [_table(x, f"{role}[{i}]") for i, x in enumerate(t)]
    return None


def fit_mesh_by_torque(drive, coast=None, *, copy_drive_to_coast=False, harmonics=None, tol=TOL,
                       **pair) -> MeshFit:
    """:func:`fit_mesh_data` for tables at several torques: each drive table (with the coast table of the
    same position, or the one coast table for all) fitted as one torque; ``fields`` holds ``mesh`` (a
    :class:`MeshByTorque`) and ``T_p`` (the lowest torque when not given)."""
    ds = _table_list(drive, "drive")
    if not ds:
        raise ParameterError("drive", drive, "must be one or more mesh tables (one per torque)")
    cs = _table_list(coast, "coast")
    if cs is None:
        cs = [None if coast is None else _table(coast, "coast")] * len(ds)
    elif len(cs) != len(ds):
        raise ParameterError("coast", f"{len(cs)} tables", f"must be one coast table per drive table ({len(ds)}), "
                             "in the same order, or a single one for every torque")
    for d in ds:
        if d.torque is None:
            raise ParameterError(f"{d.source}: torque", None, "each table of mesh data at several torques says its "
                                 "torque ('# torque = 250 N m' in the file, torque= in a MeshTable)")
    for d, c in zip(ds, cs):
        if c is not None and c.torque is not None and len(set(id(x) for x in cs)) > 1 \
                and abs(c.torque - d.torque) > 1e-9 * d.torque:
            raise ParameterError(f"{c.source}: torque", c.torque, f"must be the torque of the drive table beside it, "
                                 f"{d.source} ({d.torque:g} N m)")
    order = sorted(range(len(ds)), key=lambda i: ds[i].torque)
    T_p = pair.pop("T_p", None)
    fits, notes, warns, sets, torques = {}, [], [], [], []
    for i in order:
        f = fit_mesh_data(ds[i], cs[i], copy_drive_to_coast=copy_drive_to_coast, harmonics=harmonics, tol=tol,
                          **pair)
        t = ds[i].torque
        if torques and t == torques[-1]:
            raise ParameterError(f"{ds[i].source}: torque", t, "is the torque of another drive table: one table per "
                                 "torque")
        torques.append(t)
        sets.append({k: v for k, v in f.fields.items() if k != "T_p"})
        for name, s in f.fits.items():
            fits[f"{name} at {t:g} N m"] = dataclasses.replace(s, name=f"{name} at {t:g} N m")
        notes += f.notes
        warns += f.warnings
    mesh = MeshByTorque(torques, sets)
    out = {"mesh": mesh}
    if T_p is None:
        out["T_p"] = torques[0]
        notes.append(f"T_p = {torques[0]:g} N m, the lowest torque of the mesh data (give T_p for another)")
    return MeshFit(out, fits, tuple([mesh.line()] + notes), tuple(warns))
