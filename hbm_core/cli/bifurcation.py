"""``hbm-core bifurcation``: a bifurcation diagram from time-integration sweeps over the HBM branches."""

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
from .sweep import _grid


def cmd_bifurcation(args):
    import numpy as np
    from ..common.atomic import write_text
    from ..timedomain.bifurcation import diagram
    from ..frf.response import frequency_response
    from ..common import checks
    params = params_from_args(args)
    checks.integer("--points", args.points, 2, 100_000)
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo < hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min < omega-max")
    checks.integer("--depth", args.depth, 0, 4)
    checks.integer("--samples", args.samples, 1, 100_000)
    checks.integer("--max-periods", args.max_periods, 1, checks.MAX_PERIODS)
    _prepare_out(args.out)
    om = _grid(args.omega_min, args.omega_max, args.points)
    prog = Progress(args.quiet, "bifurcation")
    br = frequency_response(params, args.omega_min, args.omega_max, period_doubling_depth=args.depth,
                            progress=_branch_progress(prog))
    prog("time integration", 0, 2 * len(om))   # the count (and its time estimate) starts here
    pts = diagram(params, om, samples=args.samples, max_periods=args.max_periods,
                  progress=lambda k, n, p: prog(f"time integration {k}/{n}: omega = {p.omega:.4f} ({p.direction} "
                                                f"sweep), {p.classification}", k, n))
    prog.done()
    doc = {"params": params.to_dict(), "version": __version__, "points": [p.to_dict() for p in pts],
           "branches": {"period_doubling_depth": args.depth, "branch": br.to_dict(coefficients=False)}}
    write_text(os.path.join(args.out, "bifurcation.json"), json.dumps(doc, indent=1))
    rows = ["omega,direction,period,classification,lyapunov,poincare_x"]
    rows += [",".join([_csv_value(p.omega), p.direction, str(int(p.period)), p.classification,
                       _csv_value(p.lyapunov), _csv_value(v)]) for p in pts for v in p.poincare]
    write_text(os.path.join(args.out, "bifurcation.csv"), "\n".join(rows) + "\n")
    from ..plotting.figures import bifurcation_figure, save
    periods = [str(q) for q in sorted({b.period for b in br.all_branches()})]   # each period once
    periods = " and ".join([", ".join(periods[:-1]), periods[-1]] if len(periods) > 1 else periods)
    save(bifurcation_figure([p.to_dict() for p in pts], br,
                            title=f"{params_label(args)}: Poincare samples of time-integration sweeps over the HBM "
                                  f"period {periods} branch{'es' if len(br.all_branches()) > 1 else ''}"),
         os.path.join(args.out, "bifurcation.png"))
    counts = {}
    for p in pts:
        counts[p.classification] = counts.get(p.classification, 0) + 1
    _say(args, f"{len(pts)} sweep points ({', '.join(f'{k}: {v}' for k, v in sorted(counts.items()))}); "
               f"wrote {args.out}/bifurcation.json, bifurcation.csv, bifurcation.png")
    return 0
