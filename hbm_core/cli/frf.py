"""``hbm-core frf``: the period-one frequency response with stability."""

from __future__ import annotations

import os
import time

from ..common.errors import ParameterError
from .console import _fail, _n, _plain, _say, _state_tol_line
from .options import gear_pair_from_args, gear_pair_label
from .outdir import _prepare_out
from .progress import Progress, _branch_progress, _compile_note, _compiled


def _landmark_lines(br, conv=None):
    """Landmarks of a branch by frequency (the JSON keeps the branch order); with a gear pair also in rpm."""
    from ..results.branch import LANDMARK_KINDS
    return [f"  {LANDMARK_KINDS[e.kind].label:42s} omega = {e.omega:.6f}  RMS = {e.rms:.5f}  mean = {e.mean:.5f}"
            + (f"  ({conv.rpm_from_omega(e.omega):.1f} pinion rpm)" if conv is not None else "")
            + ("" if e.located else "  (not located: interpolated)")
            for e in sorted(br.events, key=lambda e: e.omega)]


def cmd_frf(args):
    from ..analysis.continuation import ContinuationSettings
    from ..frf.response import frequency_response
    from ..common import checks
    params, conv = gear_pair_from_args(args)
    if conv is not None and args.omega_n is not None:
        raise ParameterError("--omega-n", args.omega_n, "comes from the gear pair (--gear-pair): leave it out")
    if args.omega_n is not None:
        checks.real("--omega-n", args.omega_n, 0.0, lo_open=True)
        if not args.plot:
            raise ParameterError("--omega-n", args.omega_n, "labels the plot's Hz axis only: give --plot too")
    checks.integer("--period-doubling-depth", args.period_doubling_depth, 0, 4)
    from ..frf.response import check_depth
    check_depth(args.period_doubling_depth, args.harmonics, "--period-doubling-depth")
    from ..frf.adaptive import check_state_tol
    state_tol = check_state_tol(args.state_tol, "--state-tol")
    settings = ContinuationSettings(ds_max=args.ds_max, dp_max=args.dp_max)
    _prepare_out(args.out)
    prog = Progress(args.quiet, "frf")
    t0, c0 = time.perf_counter(), _compiled()
    record = None
    if conv is not None:   # the SI columns, part of the run: one vectorised pass over each branch (frf.nvh)
        from ..frf.nvh import SIColumns
        record = SIColumns(conv)
    br = frequency_response(params, args.omega_min, args.omega_max, harmonics=args.harmonics,
                            n_samples=args.samples, aft=args.aft, direction=args.direction,
                            settings=settings, period_doubling_depth=args.period_doubling_depth,
                            progress=_branch_progress(prog), search=args.search, record=record,
                            state_tol=state_tol)
    wall = time.perf_counter() - t0
    prog.done()
    br.to_json(os.path.join(args.out, "branch.json"))
    br.to_csv(os.path.join(args.out, "branch.csv"))
    if args.plot:
        from ..plotting.figures import frf_figure, save
        if conv is not None:
            from ..plotting.figures import si_frf_figure
            fig = si_frf_figure(br, panels=args.panels, title=_frf_title(gear_pair_label(args, conv), br),
                                db=args.db)
        else:
            fig = frf_figure(br, title=_frf_title(gear_pair_label(args, conv), br), omega_n=args.omega_n)
        save(fig, os.path.join(args.out, "frf.png"))
    t1 = br.stats["time_total_s"]
    _say(args, f"period-one branch: {len(br.points)} points, {_n(len(br.events), 'landmark')} in {t1:.2f} s "
               f"({_plain(br.message)}{_compile_note(c0)})")
    for line in _landmark_lines(br, conv):
        _say(args, line)
    if conv is not None:
        for line in conv.summary():
            _say(args, "gear pair: " + line)
    for sb in br.subbranches:
        _say(args, f"period-{sb.period} branch from the period doubling at omega = {sb.origin['omega']:.6f}: "
                   f"{len(sb.points)} points, omega {sb.omega.min():.4f}-{sb.omega.max():.4f} ({_plain(sb.message)})")
    for db in br.detached:
        _say(args, f"detached period-one branch: {len(db.points)} points ({_plain(db.message)})")
    if br.subbranches:
        _say(args, f"{_n(len(br.subbranches), 'period-doubling sub-branch', 'period-doubling sub-branches')} in {wall - t1:.2f} s; total {wall:.2f} s")
    line = _state_tol_line(br)
    if line:
        _say(args, line)
    _say(args, f"wrote {args.out}/branch.json, branch.csv" + (", frf.png" if args.plot else ""))
    if not br.success:
        _fail(f"the frequency response did not complete: {br.message}")
    return 0 if br.success else 1


def _frf_title(preset, br, extra=""):
    periods = sorted({sb.period for sb in br.subbranches})
    what = "period-one HBM" if not periods else \
        "HBM, period one and period " + ", ".join(str(q) for q in periods) + " (period doubling)"
    R, top = br.solver["harmonics"], br.solver.get("harmonics_max", br.solver["harmonics"])
    return f"{preset}: {what} (R = {R}{f'-{top}' if top != R else ''}){extra}"
