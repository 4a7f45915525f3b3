"""``hbm-core sweep``: a time-integration frequency sweep with period detection."""

from __future__ import annotations

import json
import os

from .. import __version__
from ..common.errors import ParameterError
from .console import _say
from .csvout import _csv_value
from .options import params_from_args, params_label
from .outdir import _prepare_out
from .progress import Progress, _branch_progress


def _grid(lo, hi, n):
    """n equally spaced frequencies, rounded to 12 digits: the nominal values (0.65, not 0.6499999999999999)
    in the files, so that a user can pick a frequency by its value."""
    import numpy as np
    return np.round(np.linspace(lo, hi, n), 12)


def cmd_sweep(args):
    import numpy as np
    from ..common.atomic import write_text
    from ..timedomain.sweeps import sweep
    from ..common import checks
    params = params_from_args(args)
    checks.integer("--points", args.points, 1, 100_000)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo <= hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min <= omega-max")
    if (lo < hi) != (args.points > 1):
        raise ParameterError("--points", args.points, "must be >= 2 for a range (omega-min < omega-max) and 1 for "
                                                      "a single frequency (omega-min = omega-max)")
    checks.integer("--max-periods", args.max_periods, 1, checks.MAX_PERIODS)
    om = _grid(args.omega_min, args.omega_max, args.points)
    _prepare_out(args.out)
    prog = Progress(args.quiet, "sweep")
    from ..results import provenance
    from ..timedomain.sweeps import steady_state
    call = provenance.call_of("sweep", {"params": params, "omegas": om, "direction": args.direction,
                                        "max_periods": args.max_periods})
    pts = sweep(params, om, args.direction, max_periods=args.max_periods,
                progress=lambda k, n, p: prog(f"{k}/{n} omega = {p.omega:.4f} ({p.direction})"))
    prog.done()
    keys = ("omega", "direction", "mean", "rms", "rms_total", "min_x", "max_x", "period", "periods")
    doc = {"params": params.to_dict(), "points": [{k: getattr(p, k) for k in keys} | {"poincare": p.poincare}
                                                  for p in pts], "version": __version__}
    doc["provenance"] = provenance.collect(call, provenance.cli_settings(
        args, omegas=om, **{**provenance.defaults_of(sweep), **provenance.defaults_of(steady_state),
                            "max_periods": args.max_periods}))
    write_text(os.path.join(args.out, "sweep.json"), json.dumps(doc, indent=1))
    lines = [",".join(keys)] + [",".join(_csv_value(getattr(p, k)) for k in keys) for p in pts]
    write_text(os.path.join(args.out, "sweep.csv"), "\n".join(lines) + "\n")
    provenance.write_sidecar(os.path.join(args.out, "sweep.csv"), doc["provenance"])
    if args.plot:
        from ..plotting.figures import save, sweep_figure
        br = None
        if args.omega_min < args.omega_max:   # the HBM period-one branch under the sweep points
            from ..frf.response import frequency_response
            prog = Progress(args.quiet, "sweep")
            br = frequency_response(params, args.omega_min, args.omega_max, progress=_branch_progress(prog))
            prog.done()
        save(sweep_figure(pts, br, title=f"{params_label(args)}: time-integration sweep ({args.direction})"
                          + (" over the HBM period-one branch" if br is not None else "")),
             os.path.join(args.out, "sweep.png"))
    _say(args, f"{len(pts)} points; wrote {args.out}/sweep.json, sweep.csv" + (", sweep.png" if args.plot else ""))
    return 0
