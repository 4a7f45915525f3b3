"""The FMU's SI description: start values + set values -> GearPair -> one Conversion, and back.

units = physical: the gear pair is a config_file [gear_pair] table or the SI parameters' start values,
with the SI parameters the importer set on top (:func:`compose`, through the library's
``gear_pair_with``: the same rules, the same messages as ``GearPair``). Every parameter reads back the
value in use (:func:`read_back`); one set without effect in the unit mode is refused (:func:`refuse_unused`).
"""

from __future__ import annotations

import math
import os
import warnings

from hbm_core.common.errors import ParameterError, show_value
from hbm_core.model import params as _params
from hbm_core.model.gear_fields import GEAR_PAIR_FIELDS
from hbm_core.model.physical import GearPair, PhysicalWarning, gear_pair_preset, gear_pair_with, pinion_scales
from .variables import (PHYSICAL_SI, SERIES_HARMONICS, SHARED_SI, SI_SERIES, dimensionless_model_names,
                        series_names, si_names, si_series_names)

#: start values of the SI parameters used in both modes: the quantities the paper's Section 4.1 / Table 2
#: quotes (the preset "paper-4.1")
PHYSICAL_DEFAULTS = {k: getattr(gear_pair_preset("paper-4.1"), k) for k in SHARED_SI}


def read_config(path, resources):
    """(path, table) of a config_file (relative paths also in the FMU's resources). A [physical] table is
    refused: the SI description of a gear pair is the [gear_pair] table."""
    if not os.path.isabs(path) and not os.path.exists(path) and resources:
        cand = os.path.join(resources, path)
        path = cand if os.path.exists(cand) else path
    data = _params.read_toml(path, "config_file")  # regular, small, UTF-8 files only (names why not)
    if not isinstance(data, dict):
        raise ParameterError("config_file", path, "must hold a TOML table")
    if "physical" in data:
        raise ParameterError("config_file [physical]", data["physical"], "no such table is read: a gear pair "
                             "in SI is a [gear_pair] table (its fields: the FMU's documentation, docs/units.md)")
    return path, data


def refuse_mesh_data(data):
    """units = dimensionless reads no mesh tables: a [mesh_data] table is refused, saying what to do."""
    if "mesh_data" in data:
        raise ParameterError("config_file [mesh_data]", data["mesh_data"], "is read in units = physical only (the "
                             "tables give the SI fields te, k_d1, k_d, k_c1, k_c; docs/units.md, Mesh data): set "
                             "units = physical, or give the fitted fields (GearPair.from_mesh_data(...).to_dict()) "
                             "in the [gear_pair] table")


def mesh_parameter_names(mesh):
    """The FMU's SI parameters that a MeshByTorque gives (k_d1, k_c1, k_d_cos1, ..., te_sin...)."""
    out = []
    for k in mesh.names:
        out += si_series_names(k) if k in SI_SERIES else [k]
    return out


def clamped_torque(mesh, T):
    """(T clamped into the mesh data's torques, side: -1 below, 0 within, +1 above)."""
    lo, hi = mesh.range
    if T < lo:
        return lo, -1
    if T > hi:
        return hi, 1
    return T, 0


def padded(names, coeffs):
    """{name: coefficient} of a series over the FMU's coefficient names (those it does not give: 0)."""
    c = list(coeffs) + [0.0] * len(names)
    return {n: float(v) for n, v in zip(names, c)}


def overlay(coeffs, names, touched, value):
    """A series' coefficients with those the importer set (``names`` in ``touched``, ``value(name)``) on
    top, trailing zeros dropped."""
    c = list(coeffs) + [0.0] * max(0, len(names) - len(coeffs))
    for i, n in enumerate(names):
        if n in touched:
            c[i] = value(n)
    while c and c[-1] == 0.0:
        c.pop()
    return c


def si_values(gp):
    """{SI parameter: value in use} of a GearPair (coast sides and damping resolved, series padded)."""
    ph = gp.physical_params()
    out = {"I_g": gp.I_g, "damping_ratio": gp.damping_ratio_value, "c_d1": ph.c_d1, "c_c1": ph.c_c1,
           "k_c1": ph.k_c1, "lambda_pc1": ph.lambda_pc1, "lambda_gc1": ph.lambda_gc1}
    for key in SI_SERIES:
        out.update(padded(si_series_names(key), getattr(gp, key)))
    return {k: float(v) for k, v in out.items()}


def dimensionless_values(p):
    """{parameter of Eq. (31): value} of a Params (series padded to the FMU's coefficients)."""
    out = {k: float(getattr(p, k)) for k in _params.SCALARS if k != "Tp"}
    for key in _params.SERIES:
        out.update(padded(series_names(key), getattr(p, key)))
    return out


def si_starts():
    """Start values of the SI parameters: the dimensionless defaults (Table 1) for PHYSICAL_DEFAULTS, so
    that units = physical at its start values is the same model as units = dimensionless."""
    return si_values(GearPair.from_dimensionless(_params.baseline(), **PHYSICAL_DEFAULTS))


def physical_starts(sigma=None):
    """Start values of the physical inputs: the dimensionless defaults (omega = 0.5, Tp = 0.1) in SI units
    for PHYSICAL_DEFAULTS and sigma (Table 1's unless given)."""
    d = PHYSICAL_DEFAULTS
    sc = pinion_scales(_params.baseline().sigma if sigma is None else sigma, d["b"], d["k_d1"], d["I_p"],
                       d["lambda_pd1"], d["lambda_gd1"])
    return {"mesh_frequency": 0.5 * sc.omega_n, "pinion_speed": 0.5 * sc.omega_n / d["z_p"],
            "pinion_torque": 0.1 * sc.torque,
            # balanced with the pinion's (Eq. 31e): a two-flange pair at its start values turns at a constant speed
            "gear_torque": 0.1 * sc.torque * d["lambda_gd1"] / d["lambda_pd1"]}


def gear_pair_start_values(gp, torque=True):
    """The FMU's start values for a gear pair in ``units = physical``.

    Its SI parameters (the fields it sets; coast sides and damping it leaves out follow the drive side, as
    in ``GearPair``), every SI series coefficient (``k_d_cos1 ... te_sin3``; those it does not give: 0)
    and, with ``torque``, the input ``pinion_torque`` = T_p [N m]. Give them to fmpy's ``simulate_fmu`` as
    ``start_values`` (with ``units`` as its number, 2, and the pinion speed [rad/s]).

    Parameters
    ----------
    gp : GearPair
        The gear pair in SI.
    torque : bool, optional
        Also the input ``pinion_torque`` = ``gp.T_p`` (default True).

    Returns
    -------
    dict of str to float or str
        FMU variable name -> start value; ``"units": "physical"``.

    Raises
    ------
    ParameterError
        For a series longer than the FMU's ``SERIES_HARMONICS`` harmonics (give the pair as a
        ``config_file`` ``[gear_pair]`` table then).

    Examples
    --------
    >>> import hbm_core as hc
    >>> from fmu_src.si import gear_pair_start_values
    >>> sv = gear_pair_start_values(hc.gear_pair_preset("light-load"))
    >>> sv["units"], sv["pinion_torque"], sv["k_d_cos1"], sv["te_sin1"], sv["te_cos2"]
    ('physical', 20.0, 8000000.0, 5e-06, 0.0)
    """
    out = {"units": "physical"}
    for k, v in gp.to_dict().items():
        if k in SI_SERIES:
            if any(v[2 * SERIES_HARMONICS:]):
                raise ParameterError(k, v, f"has more than the FMU's {SERIES_HARMONICS} harmonics: give the gear "
                                     "pair as a config_file [gear_pair] table instead")
        elif k != "T_p":
            out[k] = v
    for key in SI_SERIES:
        out.update(padded(si_series_names(key), getattr(gp, key)))
    if torque:
        out["pinion_torque"] = float(gp.T_p)
    return out


def start_fields(starts):
    """The GearPair fields of the SI parameters' start values (coast sides: the drive side's)."""
    fields = {k: starts[k] for k in (*SHARED_SI, "I_g", "damping_ratio")}
    for key in SI_SERIES:
        fields[key] = [starts[n] for n in si_series_names(key)]
    return fields


def compose(base, touched, value, T_p, mesh=None):
    """start values + set values -> GearPair: the fields ``base`` with the SI parameters the importer set
    (``touched``, ``value(name)``) on top. Returns (GearPair, its PhysicalWarnings' texts). ``mesh``: the
    mesh data at several torques of a config_file (the pair at T_p, clamped into their torques; the
    parameters it gives are not taken from ``touched``)."""
    if mesh is not None:
        touched = set(touched) - set(mesh_parameter_names(mesh)) - set(mesh.names)
        T_p = clamped_torque(mesh, T_p)[0] if math.isfinite(T_p) else mesh.range[0]
        base = {k: v for k, v in base.items() if k not in mesh.names}
    changes = {k: value(k) for k in (*SHARED_SI, *PHYSICAL_SI) if k in touched}
    for key in SI_SERIES:
        names = si_series_names(key)
        if any(n in touched for n in names):
            changes[key] = overlay(base.get(key, ()), names, touched, value)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", PhysicalWarning)
        gp = gear_pair_with(dict(base, T_p=T_p if math.isfinite(T_p) else 0.0), changes, mesh=mesh)
    return gp, [str(w.message) for w in seen if issubclass(w.category, PhysicalWarning)]


def kept_starts(starts, touched):
    """The SI series coefficients that keep a non-zero start value while other SI parameters were set."""
    if not touched & set(si_names() + list(SHARED_SI)):
        return []
    return [n for key in SI_SERIES for n in si_series_names(key) if n not in touched and starts[n] != 0.0]


def read_back(p, starts, gp=None, shared=None):
    """{parameter: value in use} (only those the mode does not take from the importer are then written):
    the dimensionless set ``p``, the SI description ``gp`` (else the one p implies with the scale
    quantities ``shared``; NaN when it is not an SI gear pair)."""
    vals = dict(starts)                              # a previous config_file's values do not stay
    vals.update(dimensionless_values(p))
    if gp is not None:
        vals.update({k: getattr(gp, k) for k in SHARED_SI})
        vals.update(si_values(gp))
        return vals
    try:   # the SI description p implies (damping variation c_d, c_c has no SI field)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", (PhysicalWarning, RuntimeWarning))
            implied = GearPair.from_dimensionless(p.replace(c_d=[], c_c=[]), z_p=int(shared["z_p"]),
                                                  z_g=int(shared["z_g"]),
                                                  **{k: float(shared[k]) for k in SHARED_SI if k[0] != "z"})
        vals.update(si_values(implied))
    except (ParameterError, ArithmeticError):        # not an SI gear pair (an extreme value): not a number
        vals.update(dict.fromkeys(si_names(), math.nan))
    return vals


def unused_names(units):
    """The parameters that have no effect in ``units``."""
    return dimensionless_model_names() if units == "physical" else si_names()


def si_equivalent(name):
    """What to set in the other unit mode instead of parameter ``name`` (for the error message)."""
    for k in PHYSICAL_SI:
        dimless = GEAR_PAIR_FIELDS[k].dimensionless
        if name == k:
            return dimless
        if name == dimless.split(" ")[0]:
            return k if name != "zeta" else "damping_ratio or c_d1"
    for key in SI_SERIES:
        f = GEAR_PAIR_FIELDS[key]
        si_n, dl_n = si_series_names(key), series_names(f.dimensionless)
        if name in si_n:   # TE in units of b (Eq. 30), the others of their mean
            return dl_n[si_n.index(name)] + f" (= {name} / {f.scale})"
        if name in dl_n:
            return si_n[dl_n.index(name)]
    return None


def refuse_unused(units, touched, current, starts, in_use):
    """A parameter set (``touched``, ``current(name)``) to a value other than its start value and than the
    value in use (``in_use``: name -> the value the mode's parameters give it) that has no effect in this
    unit mode is a ParameterError naming it and what to set instead (a master that writes every start
    value, or writes back what it read, is not refused)."""
    same = lambda a, b: b is not None and math.isclose(a, b, rel_tol=1e-12)
    bad = [n for n in unused_names(units) if n in touched
           and current(n) != starts[n] and not same(current(n), in_use.get(n))]
    if not bad:
        return
    hints = "; ".join(f"{n}: {si_equivalent(n)}" for n in bad[:3] if si_equivalent(n))
    if units == "physical":
        why = ("has no effect in units = physical, where the model comes from the SI parameters (I_g, "
               "damping_ratio or c_d1, k_c1, lambda_pc1, lambda_gc1, k_d_cos1 ..., te_cos1 ...) or a config_file "
               "[gear_pair] table: set those instead (" + (hints or "damping variation has no SI parameter")
               + "), or units = dimensionless")
    else:
        why = ("has no effect in units = dimensionless (SI parameters of units = physical): set units = "
               "physical, or the dimensionless counterpart (" + hints + ")")
    if len(bad) == 1:
        raise ParameterError(bad[0], current(bad[0]), why)
    shown = ", ".join(f"{n} = {show_value(current(n))}" for n in bad[:4])
    more = f" and {len(bad) - 4} more" if len(bad) > 4 else ""
    raise ParameterError(f"{len(bad)} parameters", f"set ({shown}{more})", why.replace("has no effect",
                                                                                   "have no effect"))
