"""``hbm-core study``: the paper's studies fig3..fig7."""

from __future__ import annotations

import os
import sys
import time

from ..common.errors import ParameterError
from .console import _say
from .outdir import _prepare_out
from .progress import Progress
from .signals import exit_promptly


def cmd_study(args):
    from ..studies import runner as studies
    from ..common import checks
    names = list(studies.STUDIES) if args.name == "all" else [args.name]
    if args.harmonics is not None:
        checks.integer("--harmonics", args.harmonics, 1, checks.MAX_HARMONICS)
    if args.dask_scheduler and args.workers > 1:
        raise ParameterError("--workers", args.workers, "is for local processes: with --dask-scheduler the "
                                                        "cluster's workers compute (leave --workers out)")
    conv = None
    if args.gear_pair is not None:   # the study around an SI gear pair instead of Table 1's baseline
        from .options import load_gear_pair_arg
        conv = load_gear_pair_arg(args.gear_pair).dimensionless()
    from ..frf.adaptive import check_state_tol
    state_tol = check_state_tol(args.state_tol, "--state-tol")
    _prepare_out(args.out)
    ex, close = studies.make_executor(args.workers, args.dask_scheduler)
    prog = Progress(args.quiet, f"study {args.name}")
    prog("computing the curves" + (f" on {args.workers} processes" if args.workers > 1 else ""))
    t0 = time.perf_counter()

    def progress(k, n, label):
        prog(f"{k}/{n} curves done (last: {label})", k, n)
        prog.say(args, f"  {k}/{n} {label} ({time.perf_counter() - t0:.1f} s)")
    try:
        results = studies.run_many(names, args.out, ex, harmonics=args.harmonics, resume=not args.no_resume,
                                   progress=progress, subdirs=args.name == "all", gear_pair=conv,
                                   state_tol=state_tol)
    except BaseException as exc:
        close(abort=True)  # Ctrl-C or an error: the workers are stopped, not waited for
        exit_promptly(exc)
        raise
    else:
        close()
    finally:
        prog.done()
    failed = 0
    for res in results:
        n = res.study.name
        where = os.path.join(args.out, n) if args.name == "all" else args.out
        _say(args, f"{n}: {len(res.curves)} curves; wrote {where}/{n}.json, {n}.png and a CSV per curve")
        for note in (_coincide_note(res), _state_tol_note(res)):
            if note:
                _say(args, f"{n}: note: {note}")
        for c in res.failed:
            failed += 1
            print(f"hbm-core: curve {c['label']} ({c['changes']}) {c['status']}: {c['error']}", file=sys.stderr)
    _say(args, f"{sum(len(r.curves) for r in results)} curves in {time.perf_counter() - t0:.1f} s")
    return 0 if not failed else 1


def _state_tol_note(res):
    """A line naming the curves that are complete but miss the state tolerance at some points (reported, not
    a failure: success is coverage), else ''."""
    bad = [(label, sum(p.state_tol_met is False for x in b.all_branches() for p in x.points))
           for label, b in res.branches() if b.state_tol_met is False]
    if not bad:
        return ""
    return ("state tolerance not met at some points of " + ", ".join(f"{label} ({k})" for label, k in bad)
            + ": flagged (state_tol_met 0) in their CSVs and named in their messages; the curves are complete")


def _coincide_note(res):
    """A line when every curve of a study is the same branch (its parameter has no effect here, e.g. r_k on
    a gear pair that never reaches the coast flank), else ''."""
    import numpy as np
    brs = [b for _, b in res.branches()]
    if len(brs) < 2 or not all(len(b.points) == len(brs[0].points) and np.array_equal(b.rms, brs[0].rms)
                               for b in brs[1:]):
        return ""
    why = ""
    if all(float(np.min([p.min_x for p in b.points])) > -1.0 for b in brs):
        why = " (min x~ > -1 on every point: the coast flank is never reached)"
    return (f"the {len(brs)} curves coincide: {res.study.parameter} has no effect on these parameters over "
            f"the range{why}")
