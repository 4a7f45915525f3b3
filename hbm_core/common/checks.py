"""Input checks, and the limits that keep every computation bounded in time and memory.

Every check raises :class:`hbm_core.ParameterError` naming the input and its valid range. Numbers
are accepted as any real type (Python, numpy, fractions), never as bool or str; an integer too
large for a float is "not finite", not an OverflowError.
"""

from __future__ import annotations

import math
import numbers

from .errors import ParameterError

#: lowest dimensionless mesh frequency for HBM, Floquet and sweeps. One period is 2 pi / omega time
#: units, and Floquet and sweeps integrate whole periods: the cost grows as 1 / omega (measured:
#: 5 ms per branch point at 1e-3, 3.4 s at 1e-5, and a frf over 1e-9..1e-8 ran for 300 s without
#: end). Below 1e-3 the response is quasi-static (0.1 % of the natural frequency).
OMEGA_MIN = 1e-3
#: largest number of harmonics R and of force samples per period of an HBM problem: the Jacobian
#: is (2R+1)^2 and the AFT holds samples x (2R+1) values (R = 256, N = 65536: 270 MB)
MAX_HARMONICS = 256
MAX_SAMPLES = 1 << 16
#: most coefficients of a parameter's Fourier series (cos 1, sin 1, ..., cos R, sin R): a harmonic above
#: MAX_HARMONICS is beyond every HBM this program solves, and the cost of every force evaluation grows
#: with the length (measured: 1000 coefficients 32 s for a frf, 5000 past 100 s)
MAX_SERIES = 2 * MAX_HARMONICS
#: range of a physical (SI) quantity that sets a scale: inertias, mean radii and stiffness, half backlash,
#: [physical] table entries. Inside it every scale of Eqs. (18c), (20), (31) (m_ed1 = I_p / (lambda_pd1^2
#: (1 + sigma)), omega_n, its square, force k_d1 b, torque b omega_n^2 I_p / lambda_pd1) is a normal float
#: (within 1e-210 ... 1e210); a gear pair is nowhere near either end. Outside it 5e-324 underflowed to 0
#: and the start divided by zero.
PHYS_MIN, PHYS_MAX = 1e-30, 1e30
#: largest configuration (TOML) file read
MAX_CONFIG_BYTES = 1 << 20
#: largest number of periods a sweep or a bifurcation point integrates per frequency
MAX_PERIODS = 1_000_000
#: largest number of samples an FMU simulation keeps in memory (stop time / step)
MAX_OUTPUT_SAMPLES = 2_000_000


def _float(name, value, valid):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, value, f"must be a real number ({valid})")
    try:
        return float(value)
    except OverflowError:  # an int beyond 1.8e308
        raise ParameterError(name, value, f"must be finite ({valid})") from None


def real(name, value, lo=None, hi=None, *, lo_open=False, hi_open=False, finite=True) -> float:
    """``value`` as a float in the interval [lo, hi] (open ends as asked; None: unbounded)."""
    if type(value) is float and math.isfinite(value) \
            and (lo is None or value > lo or (value == lo and not lo_open)) \
            and (hi is None or value < hi or (value == hi and not hi_open)):
        return value   # the common case, without building the message (the integrator checks ~1000 a curve)
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    valid = " and ".join(parts) if parts else "finite"
    v = _float(name, value, valid)
    if (finite and not math.isfinite(v)) or math.isnan(v):
        raise ParameterError(name, value, f"must be finite ({valid})" if parts else "must be finite")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ParameterError(name, value, f"must be {valid}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ParameterError(name, value, f"must be {valid}")
    return v


def integer(name, value, lo=None, hi=None) -> int:
    """``value`` as an int in [lo, hi]; a float with an integer value (2.0) is accepted."""
    rng = (f"an integer {lo} ... {hi}" if lo is not None and hi is not None else
           f"an integer >= {lo}" if lo is not None else f"an integer <= {hi}" if hi is not None else "an integer")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, value, f"must be {rng}")
    if not isinstance(value, numbers.Integral):
        if not (math.isfinite(value) and float(value).is_integer()):
            raise ParameterError(name, value, f"must be {rng}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ParameterError(name, v, f"must be {rng}")
    return v


def frequency(name, value) -> float:
    """A dimensionless mesh frequency for HBM, Floquet or a sweep: finite and >= OMEGA_MIN."""
    v = real(name, value, 0.0, lo_open=True)
    if v < OMEGA_MIN:
        raise ParameterError(name, value, f"must be >= {OMEGA_MIN:g} (below it the response is quasi-static, "
                             f"and the periods that Floquet and sweeps integrate grow as 1/omega)")
    return v


def physical(name, value, zero_ok: bool = False) -> float:
    """A physical (SI) quantity that sets a scale: PHYS_MIN <= value <= PHYS_MAX (or 0 if ``zero_ok``)."""
    if zero_ok and isinstance(value, numbers.Real) and not isinstance(value, bool) and value == 0:
        return 0.0
    return real(name, value, PHYS_MIN, PHYS_MAX)


def normal_positive(value) -> bool:
    """True for a derived scale that is usable: finite, > 0, a normal float, its reciprocal finite."""
    return math.isfinite(value) and value >= 2.2250738585072014e-308 and math.isfinite(1.0 / value)


def did_you_mean(name, candidates, aliases=None, cutoff: float = 0.6) -> str:
    """' (did you mean X?)' for a mistyped or everyday name, else ''. ``aliases`` maps words users write
    (lower case, '_' for spaces) to the key; otherwise the closest candidate by difflib."""
    import difflib
    key = str(name).strip().lower().replace(" ", "_").replace("-", "_")
    hit = (aliases or {}).get(key)
    if hit is None:
        close = difflib.get_close_matches(str(name), list(candidates), n=1, cutoff=cutoff)
        if not close:  # case-insensitive second try (Tp vs tp)
            low = {c.lower(): c for c in candidates}
            close = [low[m] for m in difflib.get_close_matches(key, list(low), n=1, cutoff=cutoff)]
        hit = close[0] if close else None
    return f" (did you mean {hit}?)" if hit is not None and hit != name else ""
