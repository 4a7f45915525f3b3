"""``hbm-core simulate``: run an FMU through fmpy and write CSV (and a plot)."""

from __future__ import annotations

import os

from ..common.errors import ParameterError
from .console import UserError, _fail, _say
from .csvout import _records_csv
from .outdir import _prepare_out
from .progress import Progress
from .signals import _raise_if_signalled


def cmd_simulate(args):
    try:
        import fmpy  # noqa: F401
    except ImportError:
        raise ParameterError("simulate", "fmpy", "needs the FMU extra: pip install 'hbm-core[fmu]'") from None
    from . import fmurun
    stop, step = fmurun.check_times(args.stop_time, args.step)
    md = fmurun.model_description(args.fmu)
    start = fmurun.start_values(md, args.start)
    inp = fmurun.read_input(args.input, md) if args.input else None
    _prepare_out(args.out)
    physical = fmurun.item_name(md, "units", start) == "physical"   # the time axis is then in s
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    integers = {v.name for v in md.modelVariables if v.type in ("Integer", "Boolean", "Enumeration")}
    prog = Progress(args.quiet, "simulate")
    res, failure = fmurun.simulate(args.fmu, start, stop, step, outputs, inp,
                                   progress=(lambda t: prog(f"t = {t:.4g} of {stop:g}", t, stop)) if prog.on else None)
    prog.done()
    _raise_if_signalled()  # an FMU reports a Ctrl-C that landed inside it as a failed call
    from ..common.atomic import write_text
    if res is not None and len(res):
        write_text(os.path.join(args.out, "simulation.csv"), _records_csv(res, integers))
    if failure and (res is None or not len(res)):
        # the FMU refused what it was given (a start value, the combination) before its first step: bad input
        raise UserError(f"hbm-core: error: the FMU did not start with these start values: {failure}")
    if failure:
        n = 0 if res is None else len(res)
        _fail(f"simulation failed: {failure}" + (f" ({n} samples up to the failure written to "
                                                 f"{args.out}/simulation.csv)" if n else ""))
        return 1
    if not args.no_plot:
        from ..plotting.figures import save, simulation_figure
        starts = ", ".join(f"{k} = {fmurun.item_name(md, k, start) or v}" for k, v in start.items())  # init = hbm
        save(simulation_figure(res, physical=physical,
                               title=f"{os.path.basename(args.fmu)}" + (f": {starts}" if starts else "")),
             os.path.join(args.out, "simulation.png"))
    _say(args, f"{len(res)} samples; wrote {args.out}/simulation.csv" + ("" if args.no_plot else ", simulation.png"))
    return 0
