"""``hbm-core runup``: run-up / run-down of an SI gear pair at a rate in rpm/s, with order tracking of the mesh
orders and a waterfall, over the HBM's order-1 frequency response."""

from __future__ import annotations

import json
import os

from .. import __version__
from ..common.errors import ParameterError
from .console import UserError, _say
from .csvout import _csv_value
from .options import gear_pair_from_args, gear_pair_label
from .outdir import _prepare_out
from .progress import Progress, _branch_progress


def cmd_runup(args):
    import numpy as np
    from ..common import checks
    from ..common.atomic import write_text
    from ..timedomain.runup import rate_from_rpm_per_s, run_up
    if args.gear_pair is None:
        raise UserError("hbm-core: error: runup needs --gear-pair PAIR (a TOML file with a [gear_pair] table, or "
                        "paper-4.1, truck-axle, light-load): its speeds are pinion rpm")
    if args.rpm is None:
        raise UserError("hbm-core: error: runup needs --rpm MIN MAX (pinion rpm; the run-up goes from MIN to MAX, the run-down back)")
    params, conv = gear_pair_from_args(args)
    rate = checks.real("--rate", args.rate, 0.0, lo_open=True)
    checks.integer("--orders", args.orders, 1, 8)
    checks.integer("--window", args.window, 1, 10_000)
    lo, hi = sorted((args.omega_min, args.omega_max))   # each checked in rpm by gear_pair_from_args
    w = rate_from_rpm_per_s(rate, conv)
    periods = 0.5 * (lo + hi) * (hi - lo) / w / (2 * np.pi)
    if periods < args.window:   # not one tracking window: in the user's rpm/s, before any work
        raise UserError(f"hbm-core: error: --rate {rate:g} rpm/s gives a ramp of {periods:.3g} mesh periods over "
                        f"--rpm {args.rpm[0]:g} {args.rpm[1]:g}, shorter than one --window of {args.window} mesh "
                        "periods: a slower --rate, a wider --rpm range or a shorter --window")
    if periods > checks.MAX_PERIODS:
        raise ParameterError("--rate", rate, f"gives {periods:.3g} mesh periods per run; at most "
                             f"{checks.MAX_PERIODS} (a faster rate or a shorter range)")
    _prepare_out(args.out)
    from ..results import provenance
    call = provenance.call_of("run_up", {"params": params, "omega_start": lo, "omega_end": hi, "rate": w,
                                         "orders": args.orders, "window": args.window,
                                         "direction": args.direction})
    dirs = {"up": [(lo, hi)], "down": [(hi, lo)], "both": [(lo, hi), (hi, lo)]}[args.direction]
    runs = []
    for a, b in dirs:
        prog = Progress(args.quiet, "runup")
        prog(f"run-{'up' if b > a else 'down'} {conv.rpm_from_omega(a):.0f} -> {conv.rpm_from_omega(b):.0f} rpm "
             f"at {rate:g} rpm/s ({periods:.0f} mesh periods)")
        r = run_up(params, a, b, w, orders=args.orders, window=args.window)
        prog.done()
        if not r.success:
            raise RuntimeError(f"the time integration of the run-{r.direction} failed: {r.message}")
        runs.append(r.in_si(conv, rate))
    br = None
    if not args.no_hbm:
        from ..frf.nvh import SIColumns
        from ..frf.response import frequency_response
        prog = Progress(args.quiet, "frf")
        from ..frf.response import DEFAULT_R, check_depth
        depth = check_depth(args.period_doubling_depth, DEFAULT_R, "--period-doubling-depth")
        br = frequency_response(params, lo, hi, progress=_branch_progress(prog), record=SIColumns(conv),
                                period_doubling_depth=depth)
        prog.done()
    from ..timedomain.runup import jump_after_fold
    fold_rpm = [] if br is None else sorted(conv.rpm_from_omega(e.omega) for e in br.events_of("fold"))
    jumps = [jump_after_fold(r.rpm, r.orders[:, 0], fold_rpm, r.direction) if r.orders.size else None for r in runs]
    # the whole orders, then the half orders 0.5 ... orders - 0.5 (a period-2 motion's; empty for an odd --window)
    cols = ["direction", "rpm", "mesh_hz"] + [f"dte_o{m}_um" for m in range(1, args.orders + 1)] \
        + [f"dte_o{m - 0.5:g}_um" for m in range(1, args.orders + 1)]
    lines = [",".join(cols)]
    for r in runs:
        for i, rpm in enumerate(r.rpm):
            lines.append(",".join([r.direction, _csv_value(rpm), _csv_value(rpm * r.hz_per_rpm)]
                                  + [_csv_value(v) for v in r.orders[i]] + [_csv_value(v) for v in r.half_orders[i]]))
    physical = {"gear_pair": conv.gear_pair.to_dict(), "scales": conv.scales.to_dict(), "zero": list(conv.zero)}
    doc = {**physical, "rate_rpm_s": rate, "window_mesh_periods": args.window, "version": __version__,
           "f_n_hz": runs[0].f_n_hz, "rpm_at_fn": runs[0].rpm_at_fn,
           "runs": [{"direction": r.direction, "rpm": r.rpm.tolist(), "orders_um": r.orders.tolist(),
                     "half_orders_um": [[None if v != v else v for v in row] for row in r.half_orders.tolist()],
                     "jump": None if j is None else {"rpm": j.speed, "step_rpm": j.step, "window_rpm": j.resolution,
                                                     "after_fold_rpm": j.fold, "delay_rpm": j.delay}}
                    for r, j in zip(runs, jumps)]}
    # how the runs were made, as every result file records it (CONTRIBUTING.md): the settings of run_up (its
    # defaults: settling, sampling, waterfall block, tolerances), the rate both in rpm/s and as d omega~/d t~
    doc["provenance"] = provenance.collect(call, provenance.cli_settings(
        args, **{**{k: v for k, v in provenance.defaults_of(run_up).items() if k not in ("orders", "window")},
                 "rate_dimensionless": w, "omega_start": lo, "omega_end": hi,
                 **({"hbm": br.provenance["settings"]} if br is not None else {})}))
    write_text(os.path.join(args.out, "runup.csv"), "\n".join(lines) + "\n")
    provenance.write_sidecar(os.path.join(args.out, "runup.csv"), doc["provenance"],
                             provenance.inputs_of(params, physical))
    write_text(os.path.join(args.out, "runup.json"), json.dumps(doc, indent=1))
    files = ["runup.csv", "runup.csv.provenance.json", "runup.json"]
    if br is not None:
        br.to_json(os.path.join(args.out, "branch.json"))
        br.to_csv(os.path.join(args.out, "branch.csv"))
        files += ["branch.json", "branch.csv"]
    if args.plot:
        from ..plotting.figures import campbell_figure, runup_figure, save
        save(runup_figure(runs, br, title=f"{gear_pair_label(args, conv)}: run-up/down at {rate:g} rpm/s, "
                          "order tracking" + (" over the HBM" if br is not None else ""), db=args.db),
             os.path.join(args.out, "runup.png"))
        save(campbell_figure(runs[0], title=f"{gear_pair_label(args, conv)}: Campbell diagram of the "
                             f"run-{runs[0].direction} at {rate:g} rpm/s"), os.path.join(args.out, "campbell.png"))
        files += ["runup.png", "campbell.png"]
    for line in conv.summary():
        _say(args, "gear pair: " + line)
    if br is not None:
        for f in fold_rpm:
            _say(args, f"HBM fold (a jump of a run-up or run-down) at {f:.1f} rpm")
        for e in sorted((e for e in br.events if e.type in ("period_doubling", "neimark_sacker")), key=lambda e: e.omega):
            what = "period doubling (the motion leaves period one: order 0.5)" if e.type == "period_doubling" \
                else "Neimark-Sacker point (the motion leaves period one: quasi-periodic)"
            _say(args, f"HBM {what} at {conv.rpm_from_omega(e.omega):.1f} rpm")
    for r, jump in zip(runs, jumps):
        d = np.abs(np.diff(r.orders[:, 0]))
        if d.size:
            i = int(np.argmax(d))
            _say(args, f"run-{r.direction}: largest step of order 1 between {r.rpm[i]:.1f} and {r.rpm[i + 1]:.1f} "
                       f"rpm ({r.orders[i, 0]:.4g} -> {r.orders[i + 1, 0]:.4g} µm)")
        if r.half_orders.size and np.all(np.isfinite(r.half_orders[:, 0])):
            i = int(np.argmax(r.half_orders[:, 0]))
            _say(args, f"run-{r.direction}: largest order 0.5 {r.half_orders[i, 0]:.4g} µm at {r.rpm[i]:.1f} rpm "
                       f"(order 1 there: {r.orders[i, 0]:.4g} µm)")
        if jump is not None and jump.fold is not None:
            _say(args, f"run-{r.direction}: jumps at {jump.speed:.1f} rpm, {jump.delay:+.1f} rpm "
                       f"({100 * jump.delay / jump.fold:+.2f} %) after the HBM fold at {jump.fold:.1f} rpm "
                       f"(one tracking window: {jump.resolution:.1f} rpm); the run jumps after the fold by a delay "
                       f"that grows with the rate ({rate:g} rpm/s here; docs/performance.md, \"Run-up jumps\")")
        elif jump is not None and br is not None:
            _say(args, f"run-{r.direction}: its largest step ({jump.speed:.1f} rpm) follows no HBM fold in the range: "
                       "not a jump off a vanished orbit")
    _say(args, f"wrote {args.out}/" + ", ".join(files))
    return 0
