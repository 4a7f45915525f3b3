"""The dimensionless parameter set of Eq. (31), the Table 1 preset, and TOML I/O.

Fourier series are stored *after their mean*, in the paper's indexing:
``k_d = (k_d2, k_d3, k_d4, k_d5, ...)`` means
``k~_d(phi) = 1 + k_d2 cos(phi) + k_d3 sin(phi) + k_d4 cos(2 phi) + ...``
(Eqs. 22-29; phi = omega~ t~ is the mesh phase). The transmission error ``e``
has zero mean (Eq. 30, read consistently as e~_j = e_j / b for every j).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import stat
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..common import checks
from ..common.errors import ParameterError
from .gear_fields import GEAR_PAIR_FIELDS

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    try:
        import tomli as _toml
    except ModuleNotFoundError:  # Python 3.10 without tomli (the FMU in a venv of numpy and scipy only):
        _toml = None             # everything but TOML input works


def _need_toml(name, value):
    if _toml is None:
        raise ParameterError(name, value, "cannot be read: reading TOML needs Python >= 3.11 or the package "
                             "tomli (pip install tomli)")

#: Scalar keys, with the valid range and a one-line description.
SCALARS: dict[str, tuple[str, str]] = {
    "Tp": ("finite", "dimensionless pinion torque T~p (Eq. 31d); T~g = sigma T~p (31e)"),
    "zeta": (">= 0", "zeta (Eq. 31b), the pinion-referred damping; the mesh damping ratio is zeta (1 + sigma)"),
    "sigma": ("> 0", "inertia/radius ratio sigma (Eq. 31c)"),
    "r_k": (">= 0", "coast/drive mean mesh stiffness ratio r_k (Eq. 31i)"),
    "r_da": (">= 0", "coast/drive mean mesh damping ratio r_da (Eq. 31g)"),
    "r_p": ("> 0", "coast/drive mean pinion rotation radius ratio r_p (Eq. 31n)"),
    "r_g": ("> 0", "coast/drive mean gear rotation radius ratio r_g (Eq. 31o)"),
    "x_switch": ("finite", "x~ at which c, k, lambda_p, lambda_g switch drive/coast "
                 "(Eqs. 31f, h, l, m print 1)"),
    "x_switch_g": ("finite", "x~ at which g switches drive/coast (Eq. 31k prints 0)"),
}

#: Fourier-series keys (coefficients after the mean, paper index 2, 3, ...).
SERIES: dict[str, str] = {
    "k_d": "drive-side mesh stiffness k~_d (Eq. 22)",
    "k_c": "coast-side mesh stiffness k~_c (Eq. 23)",
    "c_d": "drive-side mesh damping c~_d (Eq. 24)",
    "c_c": "coast-side mesh damping c~_c (Eq. 25)",
    "lambda_pd": "pinion drive-side rotation radius lambda~_pd (Eq. 26)",
    "lambda_pc": "pinion coast-side rotation radius lambda~_pc (Eq. 27)",
    "lambda_gd": "gear drive-side rotation radius lambda~_gd (Eq. 28)",
    "lambda_gc": "gear coast-side rotation radius lambda~_gc (Eq. 29)",
    "e": "kinematic transmission error e~ / b, zero mean (Eq. 30)",
}

KEYS = tuple(SCALARS) + tuple(SERIES)

#: SI words that are not GearPair fields -> the field they are (the FMU's input pinion_torque is T_p, N m)
SI_WORDS = {"pinion_torque": "T_p"}


def si_field_in_dimensionless_set(name, value, sigma) -> str:
    """Why SI field ``name`` is not a key of the dimensionless set, with its counterpart of Eq. (31) (for
    damping_ratio the number: zeta = damping_ratio / (1 + sigma) for this set's sigma)."""
    f = GEAR_PAIR_FIELDS[name]
    unit = f"{f.unit}; " if f.unit != "1" else ""
    text = (f"is a field of the SI description of a gear pair ({unit}a [gear_pair] table, --gear-pair); the "
            f"parameters of Eq. (31) are dimensionless")
    if name == "damping_ratio":
        try:
            zeta = float(value) / (1.0 + float(sigma))
        except (TypeError, ValueError):
            return text + ": zeta = damping_ratio / (1 + sigma) (Eq. 31b)"
        return (text + f": zeta = damping_ratio / (1 + sigma) = {float(value):g} / (1 + {float(sigma):g}) = "
                f"{zeta:.6g} for this set (Eq. 31b)")
    counterpart = f.dimensionless if f.kind != "series" else f"{f.dimensionless} = {name} / {f.scale}"
    return text + (f": here it is {counterpart}" if counterpart else "")


#: everyday names of the keys, for "did you mean" (lower case, '_' for spaces)
ALIASES: dict[str, str] = {
    "damping": "zeta", "torque": "Tp", "tp": "Tp",
    "load": "Tp", "inertia_ratio": "sigma", "mass_ratio": "sigma", "stiffness_ratio": "r_k",
    "stiffness_asymmetry": "r_k", "damping_asymmetry": "r_da", "coast_damping_ratio": "r_da",
    "stiffness": "k_d", "mesh_stiffness": "k_d", "transmission_error": "e", "te": "e",
}


#: rule of SCALARS -> (lower bound or None, whether it is open)
RULE_BOUNDS: dict[str, tuple[float | None, bool]] = {"finite": (None, False), ">= 0": (0.0, False),
                                                     "> 0": (0.0, True)}


def _check_scalar(name: str, value: Any) -> float:
    lo, lo_open = RULE_BOUNDS[SCALARS[name][0]]
    return checks.real(name, value, lo, lo_open=lo_open)


class _Shown(str):
    """A value shown in a message as it is (no quotes)."""

    def __repr__(self):
        return str(self)


def _check_series(name: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
        raise ParameterError(name, value, "must be a list of finite real numbers "
                             "(Fourier coefficients after the mean: cos 1, sin 1, cos 2, ...)")
    values = list(itertools.islice(value, checks.MAX_SERIES + 1))  # an endless iterator stops here too
    if len(values) > checks.MAX_SERIES:
        n = len(value) if hasattr(value, "__len__") else f"more than {checks.MAX_SERIES}"
        raise ParameterError(name, _Shown(f"<a list of {n} coefficients>"),
                             f"must have at most {checks.MAX_SERIES} coefficients ({checks.MAX_HARMONICS} "
                             f"harmonics, the highest any HBM here resolves)")
    return tuple(checks.real(f"{name}[{i}]", c) for i, c in enumerate(values))


@dataclass(frozen=True)
class Params:
    """Validated, immutable dimensionless parameters of Eq. (31a).

    Construct with keywords (missing keys take the Table 1 value), or with :func:`hbm_core.baseline`,
    :meth:`hbm_core.Params.replace`, :func:`hbm_core.load_toml`. Every value is checked; bad input raises
    :class:`ParameterError`. Series are Fourier coefficients *after the mean*, in the paper's indexing
    (index 2, 3, 4, 5, ... = cos phi, sin phi, cos 2 phi, sin 2 phi, ...; Eqs. 22-30).

    Parameters
    ----------
    Tp : float
        Dimensionless pinion torque T~p (Eq. 31d); T~g = sigma T~p (31e).
    zeta : float
        Damping ratio (Eq. 31b), >= 0.
    sigma : float
        Inertia/radius ratio (Eq. 31c), > 0.
    r_k, r_da : float
        Coast/drive ratios of the mean mesh stiffness and damping (Eqs. 31i, g), >= 0.
    r_p, r_g : float
        Coast/drive ratios of the mean pinion and gear rotation radii (Eqs. 31n, o), > 0.
    x_switch, x_switch_g : float
        x~ at which c, k, lambda_p, lambda_g switch drive/coast, and at which g does (Eqs. 31f-m).
    k_d, k_c, c_d, c_c : tuple of float
        Drive/coast mesh stiffness and damping series (each 1 + series; Eqs. 22-25).
    lambda_pd, lambda_pc, lambda_gd, lambda_gc : tuple of float
        Rotation radius series (each 1 + series; Eqs. 26-29).
    e : tuple of float
        Kinematic transmission error / half backlash b, zero mean (Eq. 30).

    Raises
    ------
    ParameterError
        For a value of the wrong type, NaN, or out of its range.

    Examples
    --------
    >>> import hbm_core as hc
    >>> p = hc.Params(zeta=0.05)
    >>> p.zeta, p.r_k, p.k_d
    (0.05, 1.0, (-0.0405, 0.0294))
    >>> p.replace(r_k=0.5).r_k
    0.5
    """

    Tp: float = 0.1
    zeta: float = 0.03
    sigma: float = 0.75
    r_k: float = 1.0
    r_da: float = 1.0
    r_p: float = 1.0
    r_g: float = 1.0
    x_switch: float = 1.0
    x_switch_g: float = 0.0
    k_d: tuple = (-0.0405, 0.0294)
    k_c: tuple = (-0.0405, 0.0294)
    c_d: tuple = ()
    c_c: tuple = ()
    lambda_pd: tuple = (0.01, 0.0)
    lambda_pc: tuple = (0.01, 0.0)
    lambda_gd: tuple = (0.01, 0.0)
    lambda_gc: tuple = (0.01, 0.0)
    e: tuple = (0.0, -0.5)

    def __post_init__(self):
        for k in SCALARS:
            object.__setattr__(self, k, _check_scalar(k, getattr(self, k)))
        for k in SERIES:
            object.__setattr__(self, k, _check_series(k, getattr(self, k)))

    def replace(self, **changes) -> "Params":
        """A copy with some keys changed (the others kept), validated.

        Parameters
        ----------
        **changes
            Keys of Eq. (31) (see the class) and their new values.

        Returns
        -------
        Params

        Raises
        ------
        ParameterError
            For an unknown key or an invalid value.

        Examples
        --------
        >>> import hbm_core as hc
        >>> hc.baseline().replace(r_k=0.5, k_c=[0.0]).k_c
        (0.0,)
        """
        unknown = [k for k in changes if k not in KEYS]
        if unknown and unknown[0] == "physical":
            raise ParameterError("physical", changes["physical"],
                                 "no such table is read (nor by the FMU's config_file): a gear pair in SI is a "
                                 "[gear_pair] table, given with --gear-pair FILE; the --config keys are the "
                                 "dimensionless parameters of Eq. (31)")
        if unknown and unknown[0] == "gear_pair":
            raise ParameterError("gear_pair", "{...}", "is the SI description of a gear pair: give the file "
                                 "with --gear-pair FILE (hbm_core.model.physical.load_gear_pair reads it)")
        if unknown and (unknown[0] in GEAR_PAIR_FIELDS or unknown[0] in SI_WORDS):   # an SI word: its number differs
            k = unknown[0]
            raise ParameterError(k, changes[k], si_field_in_dimensionless_set(SI_WORDS.get(k, k), changes[k],
                                                                             changes.get("sigma", self.sigma)))
        if unknown:
            hint = checks.did_you_mean(unknown[0], KEYS, ALIASES)
            raise ParameterError(unknown[0], changes[unknown[0]],
                                 f"unknown parameter{hint}; valid keys: {', '.join(KEYS)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """All keys (TOML names) and values; series as lists.

        Examples
        --------
        >>> import hbm_core as hc
        >>> hc.baseline().to_dict()["e"]
        [0.0, -0.5]
        """
        d = {}
        for k in KEYS:
            v = getattr(self, k)
            d[k] = list(v) if isinstance(v, tuple) else v
        return d

    @property
    def harmonics(self) -> int:
        """Highest harmonic present in any series.

        Examples
        --------
        >>> import hbm_core as hc
        >>> hc.baseline().harmonics
        1
        """
        return max((len(getattr(self, k)) + 1) // 2 for k in SERIES)


def as_params(obj) -> Params:
    """``obj`` if it is a Params; a clear error otherwise (a dict is not silently taken as one)."""
    if isinstance(obj, Params):
        return obj
    hint = (" (for a dict use hbm_core.model.params.from_dict(d), which starts from Table 1)"
            if isinstance(obj, Mapping) else "")
    raise ParameterError("params", type(obj).__name__, f"must be a hbm_core.Params{hint}")


def baseline() -> Params:
    """Table 1 of the paper: the light-load hypoid baseline.

    Returns
    -------
    Params

    Examples
    --------
    >>> import hbm_core as hc
    >>> p = hc.baseline()
    >>> p.Tp, p.zeta, p.sigma
    (0.1, 0.03, 0.75)
    """
    return Params()


PRESETS = {"baseline": baseline}


def preset(name: str) -> Params:
    """A named parameter set (the CLI's ``--preset``).

    Parameters
    ----------
    name : str
        ``"baseline"`` (Table 1).

    Returns
    -------
    Params

    Raises
    ------
    ParameterError
        For an unknown name.

    Examples
    --------
    >>> import hbm_core as hc
    >>> hc.preset("baseline") == hc.baseline()
    True
    """
    if not isinstance(name, str):
        raise ParameterError("preset", name, f"must be one of {', '.join(PRESETS)}")
    try:
        return PRESETS[name]()
    except KeyError:
        raise ParameterError("preset", name, f"must be one of {', '.join(PRESETS)}") from None


def from_dict(d: Mapping[str, Any], base: Params | None = None) -> Params:
    """Override ``base`` (default: baseline) with the keys of ``d``; unknown keys are errors."""
    base = baseline() if base is None else base
    if not isinstance(d, Mapping):
        raise ParameterError("parameters", d, "must be a table of key = value")
    return base.replace(**dict(d))


_BOMS = ((b"\xef\xbb\xbf", "UTF-8"), (b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
         (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16"))


def read_toml(path: str | os.PathLike, name: str = "config file") -> dict:
    """The tables of a TOML file; an unreadable or malformed file is a ParameterError naming ``name``.

    Only a regular file of at most ``checks.MAX_CONFIG_BYTES``, in UTF-8 without a byte-order mark,
    is read (a device such as /dev/zero, or a FIFO, would never end or never start).
    """
    limit = checks.MAX_CONFIG_BYTES
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(name, str(path), "must be a regular file (not a directory, device or pipe)")
        if st.st_size > limit:
            raise ParameterError(name, str(path), f"is {st.st_size} bytes; a parameter file must be at most "
                                 f"{limit} bytes")
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise ParameterError(name, str(path), f"must be a readable file ({exc.strerror})") from None
    if len(raw) > limit:
        raise ParameterError(name, str(path), f"must be at most {limit} bytes")
    for bom, enc in _BOMS:
        if raw.startswith(bom):
            raise ParameterError(name, str(path), f"starts with a {enc} byte-order mark; TOML files must be "
                                 "UTF-8 without one (re-save it as UTF-8)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ParameterError(name, str(path), f"is not UTF-8 (byte 0x{raw[exc.start]:02x} on line {line}); "
                             "TOML files must be UTF-8 (re-save it as UTF-8)") from None
    _need_toml(name, str(path))
    try:
        return _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        raise ParameterError(name, str(path), f"is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested arrays and tables by recursion
        raise ParameterError(name, str(path), "nests arrays, inline tables or dotted keys too deeply to be "
                             "read (a parameter file needs at most two levels)") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ParameterError(name, str(path), f"holds a number that cannot be read ({_why(exc)})") from None


def _why(exc: ValueError) -> str:
    if "digits" in str(exc):  # Python's limit on int <-> str conversion
        return "an integer of more than 4300 digits; a parameter must be a finite float"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def load_toml(path: str | os.PathLike, base: Params | None = None) -> Params:
    """Read a TOML parameter file; its keys override ``base`` (default: the baseline).

    A ``[params]`` table is accepted as well as top-level keys.

    Parameters
    ----------
    path : str or path-like
        The file (at most 1 MiB).
    base : Params, optional
        The values of the keys the file does not set.

    Returns
    -------
    Params

    Raises
    ------
    ParameterError
        For an unreadable or malformed file (naming the line), an unknown key or an invalid value.

    Examples
    --------
    >>> import os, tempfile, hbm_core as hc
    >>> f = os.path.join(tempfile.mkdtemp(), "p.toml")
    >>> with open(f, "w") as fh:
    ...     _ = fh.write("r_k = 0.25\\nk_d = [-0.0405, 0.0294, 0.01, 0.0]\\n")
    >>> p = hc.load_toml(f)
    >>> p.r_k, p.zeta
    (0.25, 0.03)
    """
    if base is not None and not isinstance(base, Params):
        as_params(base)
    data = read_toml(path)
    if set(data) == {"params"} and isinstance(data["params"], dict):
        data = data["params"]
    return from_dict(data, base)


def _toml_value(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(c) for c in v) + "]"
    return repr(float(v))


def dumps_toml(p: Params) -> str:
    lines = ["# hbm-core dimensionless parameters (Eq. 31); series: coefficients after the mean,",
             "# paper index 2, 3, 4, 5, ... = cos 1, sin 1, cos 2, sin 2, ..."]
    lines += [f"{k} = {_toml_value(v)}" for k, v in p.to_dict().items()]
    return "\n".join(lines) + "\n"


def save_toml(p: Params, path: str | os.PathLike) -> None:
    """Write every key of ``p`` as a TOML parameter file (atomically), readable by :func:`load_toml`.

    Parameters
    ----------
    p : Params
    path : str or path-like

    Returns
    -------
    None

    Raises
    ------
    ParameterError
        If ``p`` is not a Params.

    Examples
    --------
    >>> import os, tempfile, hbm_core as hc
    >>> f = os.path.join(tempfile.mkdtemp(), "p.toml")
    >>> hc.save_toml(hc.baseline().replace(zeta=0.05), f)
    >>> hc.load_toml(f).zeta
    0.05
    """
    as_params(p)
    from ..common.atomic import write_text
    write_text(path, dumps_toml(p))


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse ``KEY=VALUE`` (``VALUE`` a TOML value, e.g. ``k_d=[-0.0405,0.0294]``): exactly one assignment."""
    if "=" not in text:
        raise ParameterError("--set", text, "must be KEY=VALUE")
    key, _, val = text.partition("=")
    key = key.strip()
    if any(c in text for c in "\n\r\x00"):
        raise ParameterError("--set", text, "must be one KEY=VALUE on one line (use one --set per parameter)")
    _need_toml(key, val)
    try:
        doc = _toml.loads(f"v = {val.strip()}")
    except _toml.TOMLDecodeError:
        raise ParameterError(key, val, "must be a number or a list of numbers such as [0.1, 0]") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ParameterError(key, f"<{len(val)} characters>", f"cannot be read as a number ({_why(exc)})") from None
    if set(doc) != {"v"}:
        raise ParameterError("--set", text, "must be one KEY=VALUE (use one --set per parameter)")
    return key, doc["v"]
