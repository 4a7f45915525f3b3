"""``hbm-core map``: rpm x torque map of an SI gear pair (the frequency response at each torque)."""

from __future__ import annotations

import json
import os
import sys
import time

from ..common.errors import ParameterError
from .console import UserError, _fail, _n, _say
from .outdir import _prepare_out
from .progress import Progress
from .signals import exit_promptly


def _refuse(opt, values, why):
    raise UserError(f"hbm-core: error: {opt} {' '.join(f'{v:g}' for v in values)} is invalid: {why}")


def cmd_map(args):
    import math
    from ..common import checks
    from ..studies import maps
    from ..studies import runner
    from .options import load_gear_pair_arg, speed_range
    if args.torques < 1 or args.torques > 1000:
        raise UserError(f"hbm-core: error: --torques {args.torques} is invalid: must be 1 ... 1000")
    lo, hi = args.torque
    if not (math.isfinite(lo) and math.isfinite(hi)):
        _refuse("--torque", args.torque, "the torques in N m must be finite")
    if args.torques == 1 and lo != hi:
        _refuse("--torque", args.torque, "one torque (--torques 1) needs MIN = MAX in N m")
    if args.torques > 1 and not lo < hi:
        _refuse("--torque", args.torque, f"MIN must be below MAX in N m for {args.torques} torques")
    if args.harmonics is not None:
        checks.integer("--harmonics", args.harmonics, 1, checks.MAX_HARMONICS)
    if args.quantity not in _quantities():
        _refuse_quantity(args.quantity)
    if args.dask_scheduler and args.workers > 1:
        raise ParameterError("--workers", args.workers, "is for local processes: with --dask-scheduler the "
                                                        "cluster's workers compute (leave --workers out)")
    gp = load_gear_pair_arg(args.gear_pair)
    for T in {lo, hi}:   # the rpm window in rpm, at the torques that bound the map (the pair's omega_n)
        speed_range(gp.at_torque(T).dimensionless(), "--rpm", args.rpm, "rpm")
    _prepare_out(args.out)
    ex, close = runner.make_executor(args.workers, args.dask_scheduler)
    prog = Progress(args.quiet, "map")
    prog(f"computing {_n(args.torques, 'torque')}" + (f" on {args.workers} processes" if args.workers > 1 else ""))
    t0 = time.perf_counter()

    def progress(k, n, label):
        prog(f"{k}/{n} torques done (last: {label})", k, n)

    try:
        m = maps.rpm_torque_map(gp, tuple(args.rpm), tuple(args.torque), args.torques, harmonics=args.harmonics,
                                executor=ex, out=args.out, resume=not args.no_resume, progress=progress,
                                notify=lambda msg: print(f"hbm-core: {msg}", file=sys.stderr))
    except BaseException as exc:
        close(abort=True)   # Ctrl-C or an error: the workers are stopped; the finished torques are saved
        exit_promptly(exc)
        raise
    else:
        close()
    finally:
        prog.done()
    m.to_csv(os.path.join(args.out, "map.csv"))
    m.landmarks_to_csv(os.path.join(args.out, "landmarks.csv"))
    from ..common.atomic import write_text
    write_text(os.path.join(args.out, "map.json"), json.dumps(
        {"gear_pair": gp.to_dict(), "rpm": list(m.rpm), "torques_Nm": [float(t) for t in m.torques],
         "quantity": args.quantity, "success": m.success, "message": m.message, "torques": list(m.records),
         "provenance": m.provenance}, indent=1))
    wrote = ["map.csv", "landmarks.csv", "map.json"]
    if not args.no_plot:
        from ..frf.nvh import SI_COLUMNS
        from ..plotting.figures import save
        from ..plotting.mapfig import map_figure
        rpm, T, z = m.grid(args.quantity)
        label = dict(SI_COLUMNS)[args.quantity]
        title = (f"{os.path.basename(args.gear_pair)}: {args.quantity} over rpm and torque, HBM R = {args.harmonics} "
                 "(the largest stable solution where several coexist)")
        save(map_figure(rpm, T, z, m.landmarks, label, title=title, z_p=gp.z_p), os.path.join(args.out, "map.png"))
        wrote.append("map.png")
    for rec, br in zip(m.records, m.branches):
        _say(args, _torque_line(rec, br, m))
    _say(args, f"{m.message} in {time.perf_counter() - t0:.1f} s; wrote {args.out}/" + ", ".join(wrote))
    if not m.success:
        _fail(f"the map did not complete: {m.message}")
    return 0 if m.success else 1


def _torque_line(rec, br, m) -> str:
    """'T_p = 20 N m: 104 points; fold at 4781, 5836 rpm; contact loss at 5713 rpm (reused)'."""
    import numpy as np
    T = rec["torque"]
    head = f"T_p = {T:g} N m: "
    if br is None:
        return head + f"{rec['status']}: {rec['error']}"
    n = sum(len(b.points) for b in br.all_branches())
    parts = [f"{n} points"]
    lm = m.landmarks
    for typ, word in (("fold", "fold"), ("contact_loss", "contact loss/regained"),
                      ("period_doubling", "period doubling")):
        r = np.sort(lm["rpm"][(lm["torque_Nm"] == T) & (lm["type"] == typ)])
        if r.size:
            parts.append(f"{word} at {', '.join(f'{x:.0f}' for x in r)} rpm")
    tail = " (reused)" if rec["reused"] else ""
    if rec["status"] != "ok":
        tail += f" ({rec['status']}: {rec['error']})"
    return head + "; ".join(parts) + tail


def _quantities():
    from ..frf.nvh import COLUMN_NAMES
    return [c for c in COLUMN_NAMES if c not in ("rpm", "mesh_hz")]


def _refuse_quantity(q):
    from ..common.checks import did_you_mean
    ok = _quantities()
    raise UserError(f"hbm-core: error: --quantity {q!r} is invalid: must be one of {', '.join(ok)}"
                    f"{did_you_mean(q, ok, cutoff=0.8)}")
