"""``hbm-core run``: the main job (FMU, baseline frequency response, FMU runs, plot, summary)."""

from __future__ import annotations

import os
import time

from ..common.errors import ParameterError
from .build_fmu import _BackgroundBuild
from .console import _fail, _n, _plain, _say, _state_tol_line
from .csvout import _records_csv
from .frf import _frf_title
from .options import gear_pair_from_args, gear_pair_label
from .outdir import _prepare_out
from .progress import Progress, _branch_progress, _compile_note, _compiled
from .signals import _raise_if_signalled


def cmd_run(args):
    import numpy as np
    from ..common.atomic import write_text
    from ..frf.response import frequency_response, solutions_at
    from ..plotting.figures import fmu_runs_figure, frf_figure, save
    from ..results.branch import LANDMARK_KINDS
    from ..common import checks
    from . import fmurun
    params, conv = gear_pair_from_args(args)
    if conv is not None and args.omega_n is not None:
        raise ParameterError("--omega-n", args.omega_n, "comes from the gear pair (--gear-pair): leave it out")
    lo, hi = checks.frequency("--omega-min", args.omega_min), checks.frequency("--omega-max", args.omega_max)
    if not lo < hi:
        raise ParameterError("--omega-min/--omega-max", (lo, hi), "needs omega-min < omega-max")
    if conv is not None and not lo <= args.omega <= hi:   # the FMU runs are compared with the curve there
        from .console import UserError
        at = f"--at-rpm {args.at_rpm:g}" if getattr(args, "at_rpm", None) is not None else f"--omega {args.omega:g}"
        raise UserError(f"hbm-core: error: {at} is outside the frequency response's range, "
                        f"{conv.rpm_from_omega(lo):.6g} ... {conv.rpm_from_omega(hi):.6g} rpm (give --rpm MIN MAX "
                        "around it)")
    checks.real("--omega", args.omega, lo, hi)  # the FMU runs are compared with the curve there
    checks.integer("--periods", args.periods, 1, checks.MAX_OUTPUT_SAMPLES // 100)
    if args.omega_n is not None:
        checks.real("--omega-n", args.omega_n, 0.0, lo_open=True)
    if conv is not None:
        args.omega_n = conv.scales.omega_n
    pset = _fmu_params(params)   # refuses a series the FMU cannot hold, before any work
    _prepare_out(args.out)
    t0 = time.perf_counter()
    _say(args, "1/4 building the FMU (in a second process, while the frequency response is computed)")
    builder = _BackgroundBuild(args.out)
    try:
        _say(args, f"2/4 frequency response {args.omega_min}-{args.omega_max} with stability")
        prog = Progress(args.quiet, "frf")
        c0 = _compiled()
        from ..frf.nvh import SIColumns
        br = frequency_response(params, args.omega_min, args.omega_max, progress=_branch_progress(prog),
                                record=SIColumns(conv) if conv is not None else None)
        prog.done()
        compiled = _compile_note(c0)
        br.to_json(os.path.join(args.out, "branch.json"))
        br.to_csv(os.path.join(args.out, "branch.csv"))
        _say(args, f"    {len(br.points)} points, {_n(len(br.events), 'landmark')} in {br.stats['time_total_s']:.2f} s"
                   f"{compiled}")
        fmu, problems = builder.result()
    finally:
        builder.stop()
    _say(args, f"    the FMU: {fmu} (fmpy validate: {'no problems' if not problems else problems})")
    _say(args, f"3/4 FMU runs at omega = {args.omega}: from the HBM initialiser and from rest")
    T = 2 * np.pi / args.omega
    stop = args.periods * T
    what = {"hbm": "the HBM initialiser", "rest": "rest"}
    runs, failed = {}, {}
    unwritten = []
    for name, init in (("hbm", "hbm"), ("rest", "rest")):
        sv = dict(pset, init=init, omega=args.omega, Tp=params.Tp)
        prog = Progress(args.quiet, f"FMU from {what[name]}")
        r, failure = fmurun.simulate(str(fmu), sv, stop, T / 100,
                                     ["x", "v", "dte", "mesh_force", "contact", "impacts"],
                                     progress=(lambda t, prog=prog: prog(f"{t / T:.0f} of {args.periods} mesh "
                                                                         "periods", t / T, args.periods))
                                     if prog.on else None)
        prog.done()
        _raise_if_signalled()  # an FMU reports a Ctrl-C that landed inside it as a failed call
        if failure:
            failed[name] = failure
            _fail(f"the FMU run from {what[name]} failed: {failure}")
        if r is None or not len(r):
            # no samples: an earlier run's file of this name would pass for this run's
            stale = os.path.join(args.out, f"fmu_{name}.csv")
            if os.path.isfile(stale):
                os.remove(stale)
            unwritten.append(f"fmu_{name}.csv")
            continue
        runs[name] = r
        write_text(os.path.join(args.out, f"fmu_{name}.csv"), _records_csv(r, ("contact", "impacts")))
        from ..results import provenance
        provenance.write_sidecar(os.path.join(args.out, f"fmu_{name}.csv"), provenance.collect(
            None, provenance.cli_settings(args, fmu_start=name)), br.inputs())
    sols = solutions_at(br, args.omega)
    _say(args, "4/4 plot and summary")
    last = slice(-101, -1)   # the last mesh period (100 samples)
    marks = [(args.omega, float(np.std(runs[n]["x"][last])), float(np.mean(runs[n]["x"][last])), n,
              f"FMU from {what[n]}, last period") for n in ("hbm", "rest") if n in runs and n not in failed]
    fig = frf_figure(br, title=_frf_title(gear_pair_label(args, conv), br, " and the FMU"), markers=marks, omega_n=args.omega_n)
    save(fig, os.path.join(args.out, "frf.png"))
    save(fmu_runs_figure(runs, args.omega, title=f"{gear_pair_label(args, conv)}: the FMU at omega = {args.omega:g}, "
                         f"{args.periods} mesh periods", failed=failed), os.path.join(args.out, "fmu_runs.png"))
    # summary: landmarks by frequency, fixed precision
    rows = ["| landmark | omega | RMS | mean |", "|---|---|---|---|"]
    rows += [f"| {LANDMARK_KINDS[e.kind].table} | {e.omega:.6f} | {e.rms:.5f} | {e.mean:.5f} |"
             for e in sorted(br.events, key=lambda e: e.omega)]
    sol_rows = ["| solution | RMS | mean | stable | max abs(mu) | state error |", "|---|---|---|---|---|---|"]
    sol_rows += [f"| {i} | {s.rms:.5f} | {s.mean:.5f} | {'yes' if s.stable else 'no'} | "
                 f"{np.max(np.abs(s.multipliers)):.4f} | {s.state_error:.2g} |" for i, s in enumerate(sols)]
    if not sols:
        sol_rows.append("| none found | | | | | |")
    fmu_rows = ["| FMU start | RMS, last period | mean, last period | closest stable HBM RMS |", "|---|---|---|---|"]
    for name in ("hbm", "rest"):
        if name in failed:
            fmu_rows.append(f"| {name} | failed: {failed[name].replace('|', '/')} | | |")
            continue
        x = runs[name]["x"][last]
        st = [s.rms for s in sols if s.stable]
        near = f"{min(st, key=lambda v: abs(v - np.std(x))):.5f}" if st else "none stable"
        fmu_rows.append(f"| {name} | {np.std(x):.5f} | {np.mean(x):.5f} | {near} |")
    unit = "" if not args.omega_n else f" (mesh frequency {args.omega_n * args.omega / (2 * np.pi):.4g} Hz)"
    files = ["HypoidGearPair.fmu", "branch.json", "branch.csv", "frf.png", "fmu_runs.png",
             *(f"fmu_{n}.csv" for n in ("hbm", "rest") if f"fmu_{n}.csv" not in unwritten), "summary.md"]
    text = "\n".join([f"# hbm-core run: {gear_pair_label(args, conv)}", "",
                       f"Frequency response {args.omega_min}-{args.omega_max}: {len(br.points)} points, "
                       f"{br.stats['time_total_s']:.2f} s{compiled}; {_plain(br.message)}.", "",
                       "Landmarks, by frequency (RMS of x - mean, and mean, of the solution there):", "",
                       *rows, "",
                       f"## Period-one solutions at omega = {args.omega}{unit}", "", *sol_rows, "",
                       "Stable: every Floquet multiplier mu inside the unit circle. State error: the distance of "
                       "the HBM state at phase 0 to the periodic orbit (max over x and x', a posteriori, from the "
                       "shooting polish); the FMU's HBM start is on the polished orbit.", "",
                       f"## FMU ({args.periods} mesh periods, step T/100; RMS from 100 samples)", "", *fmu_rows, "",
                       *_gear_pair_section(conv, sols, br.params),
                       f"Total {time.perf_counter() - t0:.1f} s. Files: {', '.join(files)}"
                       + (f" (not written: {', '.join(unwritten)}: no samples)" if unwritten else "")
                       + ". branch.json holds every parameter.", ""])
    from ..results import provenance
    write_text(os.path.join(args.out, "summary.md"), text + "\n" + provenance.markdown(br.provenance))
    _say(args, text)
    if _state_tol_line(br):
        _say(args, _state_tol_line(br))
    if not br.success:
        _fail(f"the frequency response did not complete: {br.message}")
    return 0 if br.success and not problems and not failed else 1


def _fmu_params(params):
    """The FMU's start values of a parameter set: the scalars but Tp (an input) and every series coefficient
    the FMU has (k_d2 ... k_d7, ...; the ones a series does not give are 0, not the FMU's Table 1 start values)."""
    from ..model.params import SERIES
    from fmu_src.variables import SERIES_HARMONICS, series_names
    pset = {k: v for k, v in params.to_dict().items() if not isinstance(v, list) and k != "Tp"}
    for key in SERIES:
        names = series_names(key)
        coeffs = list(getattr(params, key))
        if any(coeffs[len(names):]):
            raise ParameterError(key, coeffs, f"has more than the FMU's {SERIES_HARMONICS} harmonics "
                                 f"({len(names)} coefficients) for the FMU runs of 'run'")
        coeffs += [0.0] * (len(names) - len(coeffs))
        pset.update(zip(names, coeffs[:len(names)]))
    return pset


def _gear_pair_section(conv, sols, params):
    """The summary's section on the SI gear pair: the conversion, the terms that were zero, and the SI
    values of the period-one solutions at the FMU's speed."""
    if conv is None:
        return []
    from ..frf.nvh import point_columns
    rows = ["| solution | rpm | DTE RMS [µm] | DTE p-p [µm] | mesh force max [N] | dynamic factor | "
            "order 1 [µm] |", "|---|---|---|---|---|---|---|"]
    for i, s in enumerate(sols):
        c = point_columns(s, params, conv)
        rows.append(f"| {i} | {c['rpm']:.1f} | {c['dte_rms_um']:.4g} | {c['dte_pp_um']:.4g} | {c['force_max_N']:.5g} | "
                    f"{c['dynamic_factor']:.4g} | {c['dte_o1_um']:.4g} |")
    return ["## Gear pair (SI)", "", *[f"- {line}" for line in conv.summary()], "", *rows, ""]
