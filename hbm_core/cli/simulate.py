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
    both = [n for n, opt in (("pinion_torque", args.pinion_torque), ("gear_torque", args.gear_torque))
            if opt is not None and inp is not None and n in inp.dtype.names]
    if both:
        raise UserError(f"hbm-core: error: --{both[0].replace('_', '-')} and the --input column {both[0]} both give "
                        f"the input {both[0]}: give one of them")
    _prepare_out(args.out)
    physical = fmurun.item_name(md, "units", start) == "physical"   # the time axis is then in s, x in µm
    outputs = _columns(md, args.coupling)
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
                           + (["coupling = flanges"] if args.coupling == "flanges" else [])
                           + [f"{k} = {fmurun.item_name(md, k, own) or v}" for k, v in own.items()])  # init = hbm
        save(simulation_figure(res, physical=physical,
                               title=f"{os.path.basename(args.fmu)}" + (f": {starts}" if starts else "")),
             os.path.join(args.out, "simulation.png"))
    _say(args, f"{len(res)} samples; wrote {args.out}/simulation.csv" + ("" if args.no_plot else ", simulation.png"))
    return 0


def _columns(md, coupling):
    """The variables simulation.csv records: the FMU's outputs; for the project's FMU (it has ``coupling``) those
    of the coupling mode: in speed mode without the flange outputs (0 there), in flanges mode with the flange
    torques the FMU was given (its inputs, read back)."""
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    if not any(v.name == "coupling" for v in md.modelVariables):
        return outputs
    from fmu_src.variables import COUPLING_PORTS, FLANGE_OUTPUTS
    if coupling == "speed":
        return [n for n in outputs if n not in FLANGE_OUTPUTS]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    return [n for n in COUPLING_PORTS["flanges"] if n in inputs] + outputs


def _torque(opt, value):
    """A torque option's value [N.m], finite (refused in N.m)."""
    import math
    if not math.isfinite(value):
        raise UserError(f"hbm-core: error: {opt} {value:g} N.m is invalid: a torque must be a finite number [N.m]")
    return value


def _coupling_starts(args, given, gp):
    """The start values of --coupling, --pinion-torque and --gear-torque (and the refusals of what contradicts
    them), with the gear pair ``gp`` (None: none given)."""
    for k in ("coupling", "coupling_int"):
        if k in given:
            raise UserError(f"hbm-core: error: leave --start {k} out: --coupling speed|flanges chooses the FMU's "
                            "driveline causality")
    if gp is None:
        for opt, value in (("--coupling flanges", args.coupling == "flanges" or None),
                           ("--pinion-torque", args.pinion_torque), ("--gear-torque", args.gear_torque)):
            if value is not None:
                raise UserError(f"hbm-core: error: {opt} needs --gear-pair PAIR: the flanges mode and the torques "
                                "in N.m are the FMU's units = physical (dimensionless: --start Tp=T~p, speed mode)")
        return {}
    if "pinion_torque" in given and args.pinion_torque is not None:
        raise UserError("hbm-core: error: --pinion-torque and --start pinion_torque both give the pinion torque: "
                        "give one of them")
    out = {}
    if args.pinion_torque is not None:
        out["pinion_torque"] = _torque("--pinion-torque", args.pinion_torque)
    if args.coupling == "speed":
        if args.gear_torque is not None:
            raise UserError("hbm-core: error: --gear-torque is the gear flange's load of --coupling flanges; in speed "
                            "mode the gear torque is the balance T_p lambda_gd1 / lambda_pd1 (Eq. 31e)")
        return out
    if "gear_torque" in given and args.gear_torque is not None:
        raise UserError("hbm-core: error: --gear-torque and --start gear_torque both give the gear torque: "
                        "give one of them")
    out["coupling"] = "flanges"
    if "gear_torque" not in given:   # the balance of the pinion torque (Eq. 31e): the speed stays constant
        Tp = out.get("pinion_torque", given.get("pinion_torque", float(gp.T_p)))
        out["gear_torque"] = (_torque("--gear-torque", args.gear_torque) if args.gear_torque is not None
                              else Tp * gp.lambda_gd1 / gp.lambda_pd1)
    return out


def _gear_pair_starts(args, md):
    """(--start items, stop time, step): with --gear-pair, the gear pair's SI start values (units = physical)
    before the user's --start items, the pinion speed of --at-rpm, and stop / step defaults of 50 mesh
    periods / 1/100 period at that speed; without, 100 and 0.05 (dimensionless time)."""
    import math
    if args.gear_pair is None:
        if args.at_rpm is not None:
            raise UserError("hbm-core: error: --at-rpm needs --gear-pair PAIR (the gear pair's start values in SI)")
        from . import fmurun
        _coupling_starts(args, fmurun.start_values(md, args.start), None)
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
    flanges = args.coupling == "flanges"
    speeds = {"pinion_speed_start"} if flanges else {"pinion_speed", "mesh_frequency"}
    for k in ({"pinion_speed", "mesh_frequency"} & given.keys()) if flanges else ():
        raise UserError(f"hbm-core: error: --coupling flanges does not read --start {k}: the pinion speed is "
                        "then an output (pinion_speed_out); give the start speed as --at-rpm RPM")
    if args.at_rpm is None and not given.keys() & speeds:
        raise UserError("hbm-core: error: --gear-pair needs the speed: --at-rpm RPM (or --start "
                        + ("pinion_speed_start=RAD_PER_S)" if flanges else "pinion_speed=RAD_PER_S)"))
    gp = load_gear_pair_arg(args.gear_pair)
    if args.at_rpm is not None:   # refused in rpm, as --at-rpm of the other commands
        from .options import speed_to_omega
        speed_to_omega(gp.dimensionless(), "--at-rpm", args.at_rpm, "rpm")
    sv = gear_pair_start_values(gp)
    sv.update(_coupling_starts(args, given, gp))
    if args.at_rpm is not None and flanges:   # the rigid body's start speed; the speed is an output then
        sv["pinion_speed_start"] = args.at_rpm * 2 * math.pi / 60
    elif args.at_rpm is not None:
        sv.update(frequency_input="pinion_speed", pinion_speed=args.at_rpm * 2 * math.pi / 60)
    missing = sorted(set(sv) - names)
    if missing:
        raise ParameterError("--gear-pair", args.fmu, f"needs the project's HypoidGearPair.fmu (this FMU has no "
                             f"{', '.join(missing[:3])})")
    items = [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in sv.items()] + list(args.start)
    # the mesh frequency [rad/s] that sets the default stop and step: the user's --start, else --at-rpm's
    speed = given.get("pinion_speed_start", sv.get("pinion_speed_start", 0.0)) if flanges else \
        given.get("pinion_speed", sv.get("pinion_speed", 0.0))
    mesh = gp.z_p * speed if flanges else given.get("mesh_frequency", gp.z_p * speed)
    period = 2 * math.pi / mesh if mesh > 0 else None
    if period is None and (args.stop_time is None or args.step is None):
        raise UserError("hbm-core: error: with --gear-pair at pinion speed 0 give --stop-time and --step [s]")
    return items, (50 * period if args.stop_time is None else args.stop_time), \
        (period / 100 if args.step is None else args.step)

