"""``hbm-core sweep``: a time-integration frequency sweep with period detection."""

from __future__ import annotations

import json
import os

from .. import __version__
from ..common.errors import ParameterError
from .console import _say
from .csvout import _csv_value
from .options import gear_pair_from_args, gear_pair_label
from .outdir import _prepare_out
from .progress import Progress, _branch_progress


def _grid(lo, hi, n):
    """n equally spaced frequencies, rounded to 12 digits: the nominal values (0.65, not 0.6499999999999999)
    in the files, so that a user can pick a frequency by its value."""
    import numpy as np
    return np.round(np.linspace(lo, hi, n), 12)


#: the columns of sweep.csv (SweepPoint attributes), before the SI columns of a gear pair
KEYS = ("omega", "direction", "mean", "rms", "rms_total", "min_x", "max_x", "period", "periods")


def sweep_rows(params, conv, om, direction, max_periods, progress=None):
    """(SweepPoints, SI columns of each) of the sweep over ``om``; the SI columns (one period integrated
    again from its end state; NaN if not periodic) with a gear pair's conversion ``conv``, else empty."""
    from ..timedomain.sweeps import sweep
    pts = sweep(params, om, direction, max_periods=max_periods, progress=progress)
    si = [{} for _ in pts]
    if conv is not None:
        from ..frf.nvh import sweep_columns
        si = sweep_columns(pts, params, conv)
    return pts, si


def sweep_csv(pts, si) -> str:
    """sweep.csv: the columns :data:`KEYS`, then the SI columns if any; plain numbers."""
    extra = list(si[0]) if si and si[0] else []
    lines = [",".join(KEYS + tuple(extra))] + [",".join([_csv_value(getattr(p, k)) for k in KEYS]
                                                        + [_csv_value(c[k]) for k in extra]) for p, c in zip(pts, si)]
    return "\n".join(lines) + "\n"


def rerun_sweep(sidecar) -> str:
    """sweep.csv computed again from its sidecar alone (``sweep.csv.provenance.json``: the parameter set,
    the gear pair's fields, the frequencies and settings); returns the CSV text."""
    import json
    from ..model.params import from_dict
    with open(sidecar, encoding="utf-8") as fh:
        doc = json.load(fh)
    rec = doc.get("provenance") or {}
    if not str(rec.get("call", "")).startswith("sweep(") or "inputs" not in doc:
        raise ParameterError("sidecar", os.fspath(sidecar), "is not the sidecar of a sweep with its inputs")
    s, inputs = rec["settings"], doc["inputs"]
    conv = None
    if "physical" in inputs:
        from ..model.physical import gear_pair_from_dict
        conv = gear_pair_from_dict(inputs["physical"]["gear_pair"]).dimensionless()
        if conv.scales.to_dict() != inputs["physical"]["scales"]:
            raise ParameterError("physical", "the recorded gear pair", "converts to other scales than the "
                                 "recorded ones: the SI columns would differ")
    pts, si = sweep_rows(from_dict(inputs["params"]), conv, s["omegas"], s["direction"], s["max_periods"])
    return sweep_csv(pts, si)


def cmd_sweep(args):
    import numpy as np
    from ..common.atomic import write_text
    from ..timedomain.sweeps import sweep
    from ..common import checks
    params, conv = gear_pair_from_args(args)
    if args.omega_min is None or args.omega_max is None:
        raise ParameterError("--omega-min/--omega-max", (args.omega_min, args.omega_max),
                             "are required (or --rpm MIN MAX / --mesh-hz MIN MAX with --gear-pair)")
    checks.integer("--points", args.points, 1, 100_000)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo <= hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min <= omega-max")
    if (lo < hi) != (args.points > 1):
        raise ParameterError("--points", args.points, "must be >= 2 for a range (omega-min < omega-max) and 1 for "
                                                      "a single frequency (omega-min = omega-max)")
    checks.integer("--max-periods", args.max_periods, 1, checks.MAX_PERIODS)
    om = _grid(args.omega_min, args.omega_max, args.points)
    if conv is not None and args.rpm is not None:      # equally spaced in rpm: the nominal rpm in the files
        om = conv.omega_from_rpm(np.round(np.linspace(*args.rpm, args.points), 9))
    elif conv is not None and args.mesh_hz is not None:
        om = conv.omega_from_mesh_hz(np.round(np.linspace(*args.mesh_hz, args.points), 9))
    _prepare_out(args.out)
    prog = Progress(args.quiet, "sweep")
    from ..results import provenance
    from ..timedomain.sweeps import steady_state
    call = provenance.call_of("sweep", {"params": params, "omegas": om, "direction": args.direction,
                                        "max_periods": args.max_periods})
    pts, si = sweep_rows(params, conv, om, args.direction, args.max_periods,
                         progress=lambda k, n, p: prog(f"{k}/{n} omega = {p.omega:.4f} ({p.direction})", k, n))
    prog.done()
    keys = KEYS
    doc = {"params": params.to_dict(), "points": [{k: getattr(p, k) for k in keys} | {"poincare": p.poincare} | c
                                                  for p, c in zip(pts, si)], "version": __version__}
    if conv is not None:
        doc["physical"] = {"gear_pair": conv.gear_pair.to_dict(), "scales": conv.scales.to_dict(),
                           "zero": list(conv.zero)}
    si_settings = {}
    if conv is not None:   # the SI columns' settings: samples per mesh period, the integrator's tolerances
        from ..frf.nvh import sweep_columns, sweep_time_history
        si_settings = {"si_columns": {**provenance.defaults_of(sweep_columns),
                                      **provenance.defaults_of(sweep_time_history)}}
    doc["provenance"] = provenance.collect(call, provenance.cli_settings(
        args, omegas=om, **{**provenance.defaults_of(sweep), **provenance.defaults_of(steady_state),
                            "max_periods": args.max_periods, "direction": args.direction, **si_settings}))
    write_text(os.path.join(args.out, "sweep.json"), json.dumps(doc, indent=1))
    write_text(os.path.join(args.out, "sweep.csv"), sweep_csv(pts, si))
    provenance.write_sidecar(os.path.join(args.out, "sweep.csv"), doc["provenance"],
                             provenance.inputs_of(params, doc.get("physical")))
    if args.plot:
        from ..plotting.figures import save, sweep_figure
        br = None
        if args.omega_min < args.omega_max:   # the HBM period-one branch under the sweep points
            from ..frf.response import frequency_response
            prog = Progress(args.quiet, "sweep")
            br = frequency_response(params, args.omega_min, args.omega_max, progress=_branch_progress(prog))
            prog.done()
        save(sweep_figure(pts, br, title=f"{gear_pair_label(args, conv)}: time-integration sweep ({args.direction})"
                          + (" over the HBM period-one branch" if br is not None else "")),
             os.path.join(args.out, "sweep.png"))
    if conv is not None:
        for line in conv.summary():
            _say(args, "gear pair: " + line)
    _say(args, f"{len(pts)} points; wrote {args.out}/sweep.json, sweep.csv" + (", sweep.png" if args.plot else ""))
    return 0
