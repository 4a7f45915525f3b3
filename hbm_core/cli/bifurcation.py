"""``hbm-core bifurcation``: a bifurcation diagram from time-integration sweeps over the HBM branches."""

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
from .sweep import _grid


def cmd_bifurcation(args):
    from ..common.atomic import write_text
    from ..timedomain.bifurcation import diagram, largest_lyapunov
    from ..frf.response import frequency_response
    from ..common import checks
    params, conv = gear_pair_from_args(args)   # --gear-pair: its conversion, --rpm / --mesh-hz as omega~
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
    from ..results import provenance
    call = provenance.call_of("diagram", {"params": params, "omegas": om, "samples": args.samples,
                                          "max_periods": args.max_periods})
    from ..frf.nvh import SIColumns
    br = frequency_response(params, args.omega_min, args.omega_max, period_doubling_depth=args.depth,
                            progress=_branch_progress(prog), record=SIColumns(conv) if conv is not None else None)
    prog("time integration", 0, 2 * len(om))   # the count (and its time estimate) starts here
    pts = diagram(params, om, samples=args.samples, max_periods=args.max_periods,
                  progress=lambda k, n, p: prog(f"time integration {k}/{n}: omega = {p.omega:.4f} ({p.direction} "
                                                f"sweep), {p.classification}", k, n))
    prog.done()
    points = [p.to_dict() for p in pts]
    if conv is not None:   # the speed as pinion rpm and mesh Hz, the Poincare samples of x in µm (x = b x~)
        b_um = 1e6 * conv.gear_pair.b
        for q in points:
            q.update(rpm=float(conv.rpm_from_omega(q["omega"])), mesh_hz=float(conv.mesh_hz_from_omega(q["omega"])),
                     poincare_um=[b_um * v for v in q["poincare"]])
    doc = {"params": params.to_dict(), "version": __version__, "points": points,
           "branches": {"period_doubling_depth": args.depth, "branch": {k: v for k, v in br.to_dict(coefficients=False).items()
                                                                      if k != "provenance"}}}   # in the top level
    doc["provenance"] = provenance.collect(call, provenance.cli_settings(
        args, omegas=om, **{**provenance.defaults_of(diagram), "rtol": 1e-10, "atol": 1e-12,   # diagram's integrator
                            "lyapunov": provenance.defaults_of(largest_lyapunov), "samples": args.samples,
                            "max_periods": args.max_periods, "hbm": br.provenance["settings"]}))
    if conv is not None:
        doc["physical"] = br.physical
    write_text(os.path.join(args.out, "bifurcation.json"), json.dumps(doc, indent=1))
    si = conv is not None   # columns with units in their names; absent (not NaN) without a gear pair
    rows = ["omega,direction,period,classification,lyapunov,poincare_x" + (",rpm,mesh_hz,poincare_x_um" if si else "")]
    rows += [",".join([_csv_value(q["omega"]), q["direction"], str(int(q["period"])), q["classification"],
                       _csv_value(q["lyapunov"]), _csv_value(v)]
                      + ([_csv_value(q["rpm"]), _csv_value(q["mesh_hz"]), _csv_value(v_um)] if si else []))
             for q in points for v, v_um in zip(q["poincare"], q.get("poincare_um", q["poincare"]))]
    write_text(os.path.join(args.out, "bifurcation.csv"), "\n".join(rows) + "\n")
    provenance.write_sidecar(os.path.join(args.out, "bifurcation.csv"), doc["provenance"], br.inputs())
    from ..plotting.figures import bifurcation_figure, save
    periods = [str(q) for q in sorted({b.period for b in br.all_branches()})]   # each period once
    periods = " and ".join([", ".join(periods[:-1]), periods[-1]] if len(periods) > 1 else periods)
    save(bifurcation_figure(points, br, conversion=conv,
                            title=f"{gear_pair_label(args, conv)}: Poincare samples of time-integration sweeps over the HBM "
                                  f"period {periods} branch{'es' if len(br.all_branches()) > 1 else ''}"),
         os.path.join(args.out, "bifurcation.png"))
    counts = {}
    for p in pts:
        counts[p.classification] = counts.get(p.classification, 0) + 1
    _say(args, f"{len(pts)} sweep points ({', '.join(f'{k}: {v}' for k, v in sorted(counts.items()))}); "
               f"wrote {args.out}/bifurcation.json, bifurcation.csv, bifurcation.png")
    return 0
