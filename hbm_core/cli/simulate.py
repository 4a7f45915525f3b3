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
    md = fmurun.model_description(args.fmu)
    items, stop, step = _gear_pair_starts(args, md)
    stop, step = fmurun.check_times(stop, step)
    start = fmurun.start_values(md, items)
    inp = fmurun.read_input(args.input, md) if args.input else None
    _prepare_out(args.out)
    physical = fmurun.item_name(md, "units", start) == "physical"   # the time axis is then in s, x in µm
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
        from ..results import provenance
        provenance.write_sidecar(os.path.join(args.out, "simulation.csv"),
                                 provenance.collect(None, provenance.cli_settings(args)))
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
        own = fmurun.start_values(md, args.start)      # the title names what the user gave, not every SI value
        starts = ", ".join(([f"gear pair {os.path.basename(args.gear_pair)}"] if args.gear_pair else [])
                           + ([f"{args.at_rpm:g} rpm"] if args.at_rpm else [])
                           + [f"{k} = {fmurun.item_name(md, k, own) or v}" for k, v in own.items()])  # init = hbm
        save(simulation_figure(res, physical=physical,
                               title=f"{os.path.basename(args.fmu)}" + (f": {starts}" if starts else "")),
             os.path.join(args.out, "simulation.png"))
    _say(args, f"{len(res)} samples; wrote {args.out}/simulation.csv" + ("" if args.no_plot else ", simulation.png"))
    return 0


def _gear_pair_starts(args, md):
    """(--start items, stop time, step): with --gear-pair, the gear pair's SI start values (units = physical)
    before the user's --start items, the pinion speed of --at-rpm, and stop / step defaults of 50 mesh
    periods / 1/100 period at that speed; without, 100 and 0.05 (dimensionless time)."""
    import math
    if args.gear_pair is None:
        if args.at_rpm is not None:
            raise UserError("hbm-core: error: --at-rpm needs --gear-pair PAIR (the gear pair's start values in SI)")
        return list(args.start), (100.0 if args.stop_time is None else args.stop_time), \
            (0.05 if args.step is None else args.step)
    from fmu_src.si import gear_pair_start_values
    from . import fmurun
    from .options import load_gear_pair_arg
    names = {v.name for v in md.modelVariables}
    given = fmurun.start_values(md, args.start)   # the user's --start values, typed (a bad one named here)
    for k in ("units", "units_int"):
        if k in given:
            raise UserError(f"hbm-core: error: --gear-pair runs the FMU in units = physical (its SI parameters): "
                            f"leave --start {k} out")
    if args.at_rpm is None and not given.keys() & {"pinion_speed", "mesh_frequency"}:
        raise UserError("hbm-core: error: --gear-pair needs the speed: --at-rpm RPM (or --start "
                        "pinion_speed=RAD_PER_S)")
    gp = load_gear_pair_arg(args.gear_pair)
    if args.at_rpm is not None:   # refused in rpm, as --at-rpm of the other commands
        from .options import speed_to_omega
        speed_to_omega(gp.dimensionless(), "--at-rpm", args.at_rpm, "rpm")
    sv = gear_pair_start_values(gp)
    if args.at_rpm is not None:
        sv.update(frequency_input="pinion_speed", pinion_speed=args.at_rpm * 2 * math.pi / 60)
    missing = sorted(set(sv) - names)
    if missing:
        raise ParameterError("--gear-pair", args.fmu, f"needs the project's HypoidGearPair.fmu (this FMU has no "
                             f"{', '.join(missing[:3])})")
    items = [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in sv.items()] + list(args.start)
    # the mesh frequency [rad/s] that sets the default stop and step: the user's --start, else --at-rpm's
    mesh = given.get("mesh_frequency", gp.z_p * given.get("pinion_speed", sv.get("pinion_speed", 0.0)))
    period = 2 * math.pi / mesh if mesh > 0 else None
    if period is None and (args.stop_time is None or args.step is None):
        raise UserError("hbm-core: error: with --gear-pair at pinion speed 0 give --stop-time and --step [s]")
    return items, (50 * period if args.stop_time is None else args.stop_time), \
        (period / 100 if args.step is None else args.step)

