"""The paper's validation and parametric studies (Figs. 3-7) over any concurrent.futures.Executor.

A study is a list of independent curves (a parameter set each). Each curve is computed by a
top-level function (so process pools and Dask can ship it), written to ``DIR/curves/<label>.json``
atomically as soon as it finishes, and skipped when a later run finds it there (resume after an
interruption). The assembled ``DIR/<study>.json`` lists every curve in definition order, whatever
order they finished in, so the result does not depend on the executor. A curve that fails is
reported with its parameters and the error; the others complete.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..common import checks
from ..common.atomic import remove_stale, write_text
from ..results.branch import Branch
from ..common.errors import ParameterError, is_interrupt
from ..model.params import Params, baseline


@dataclass(frozen=True)
class Curve:
    label: str
    changes: dict                # parameter changes against the baseline


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    section: str
    parameter: str               # what varies, for the legend
    curves: tuple
    omega_min: float = 0.2
    omega_max: float = 2.5
    zoom: tuple = (0.4, 1.0)     # panel (b): the primary resonance, enlarged
    sweeps: bool = False         # fig3: time-integration sweeps too
    sweep_omegas: tuple = ()

    def params(self, curve: Curve) -> Params:
        return baseline().replace(**curve.changes)


def _lam(v):
    return {k: (v, 0.0) for k in ("lambda_pd", "lambda_pc", "lambda_gd", "lambda_gc")}


STUDIES = {
    "fig3": Study("fig3", "Fig. 3: baseline HBM (stable/unstable) vs time integration, up and down sweeps",
                  "4.1", "baseline", (Curve("baseline", {}),), sweeps=True,
                  sweep_omegas=tuple(np.round(np.linspace(0.2, 2.5, 47), 4))),
    "fig4": Study("fig4", "Fig. 4: directional rotation radii variation", "4.2.1",
                  "lambda_pd2 = lambda_pc2 = lambda_gd2 = lambda_gc2",
                  tuple(Curve(f"lambda2={v:g}", _lam(v)) for v in (0.01, 0.1, 0.15, 0.18, 0.25))),
    "fig5": Study("fig5", "Fig. 5: directional rotation radii asymmetry", "4.2.2", "r_p = r_g",
                  tuple(Curve(f"r_p=r_g={v:g}", {"r_p": v, "r_g": v}) for v in (0.85, 0.95, 1.00, 1.05, 1.15))),
    "fig6": Study("fig6", "Fig. 6: mesh stiffness variation", "4.2.3", "(k_d2 = k_c2, k_d3 = k_c3)",
                  tuple(Curve(f"k2,k3=({a:g},{b:g})", {"k_d": (a, b), "k_c": (a, b)})
                        for a, b in ((-0.0405, 0.0294), (-0.081, 0.0588), (-0.162, 0.1176), (-0.243, 0.1764),
                                     (-0.324, 0.2352)))),
    "fig7": Study("fig7", "Fig. 7: mesh stiffness asymmetry", "4.2.4", "r_k",
                  tuple(Curve(f"r_k={v:g}", {"r_k": v}) for v in (0.25, 0.5, 1.0, 2.0, 4.0))),
}


def get(name: str) -> Study:
    try:
        return STUDIES[name]
    except KeyError:
        raise ParameterError("study", name, f"must be one of {', '.join(STUDIES)}") from None


# -- the work units (top level: picklable) ---------------------------------------------------------
def signature(harmonics=None, base=None, state_tol="default") -> str:
    """What a cached curve depends on besides its changes: solver settings (with the tolerance of the adaptive
    harmonics, ``state_tol``), version and, for a study around a gear pair (``base``: its parameter set of
    Eq. 31), that parameter set."""
    from ..analysis.continuation import ContinuationSettings
    from ..hbm.problem import DEFAULT_R
    import dataclasses
    if isinstance(state_tol, str) and state_tol == "default":
        from ..frf.adaptive import DEFAULT_STATE_TOL as state_tol
    d = {"version": __version__, "harmonics": harmonics or DEFAULT_R,
         "continuation": dataclasses.asdict(ContinuationSettings()),
         "detached_search": "default",   # curves cached before it lack it
         "state_tol": state_tol}         # and this: curves cached at a fixed R are computed again
    if base:
        d["base"] = base
    return json.dumps(d, sort_keys=True)


def compute_curve(changes: dict, omega_min: float, omega_max: float, harmonics: int | None = None,
                  state_tol="default") -> dict:
    """One branch with stability and landmarks, as the branch.json dictionary (``changes`` against Table 1;
    a study around a gear pair passes its whole parameter set with the curve's changes on top; ``state_tol``:
    frequency_response's, "default" its default)."""
    from ..frf.response import frequency_response
    from ..hbm.problem import DEFAULT_R
    p = baseline().replace(**changes)
    kw = {} if isinstance(state_tol, str) and state_tol == "default" else {"state_tol": state_tol}
    br = frequency_response(p, omega_min, omega_max, harmonics=harmonics or DEFAULT_R, **kw)
    d = br.to_dict()
    d.pop("provenance", None)   # the study's document has one record for all its curves (_write)
    return d


def compute_sweep(changes: dict, omegas, direction: str) -> list:
    from ..timedomain.sweeps import sweep
    pts = sweep(baseline().replace(**changes), list(omegas), direction)
    return [p.to_dict() for p in pts]


class SerialExecutor(Executor):
    """Runs each task at submit time, in this process (the reference for the other executors)."""

    def submit(self, fn, *args, **kwargs):
        f = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - reported with the curve, not lost
            if is_interrupt(exc):
                raise
            f.set_exception(exc)
        return f


#: seconds to wait for a Dask scheduler to answer
DASK_CONNECT_TIMEOUT = 10


def _dask_address(addr: str) -> str:
    """A scheduler address: scheme://host:port (tcp, tls, inproc, ucx, ws, wss) or host:port."""
    import re
    if not isinstance(addr, str) or not re.fullmatch(r"((tcp|tls|ucx|ws|wss)://)?[\w.\-\[\]:]+:\d{1,5}|inproc://\S+", addr):
        raise ParameterError("--dask-scheduler", addr, "must be a scheduler address such as tcp://host:8786")
    return addr


def make_executor(workers: int = 1, dask_scheduler: str | None = None):
    """(executor, closer): local processes, a Dask cluster, or serial."""
    if dask_scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError("--dask-scheduler", dask_scheduler,
                                 "needs Dask: pip install 'hbm-core[dask]'") from None
        addr = _dask_address(dask_scheduler)
        try:
            client = Client(addr, timeout=DASK_CONNECT_TIMEOUT)
        except Exception as exc:  # OSError/TimeoutError without a message of their own
            why = str(exc) or type(exc).__name__
            raise ParameterError("--dask-scheduler", dask_scheduler,
                                 f"no Dask scheduler answers there within {DASK_CONNECT_TIMEOUT} s ({why})") from None
        return client.get_executor(), lambda abort=False: client.close()
    workers = checks.integer("--workers", workers, 1, 1024)
    if workers == 1:
        return SerialExecutor(), lambda abort=False: None
    from concurrent.futures import ProcessPoolExecutor
    ex = ProcessPoolExecutor(workers, initializer=_worker_ignores_sigint)
    return ex, lambda abort=False: _close_pool(ex, abort)


def _worker_ignores_sigint():
    """A terminal's Ctrl-C goes to the whole process group: the workers ignore it and the main
    process alone decides (cancels, kills the workers, exits 130). A worker that raised
    KeyboardInterrupt itself left the pool's pipes half-read and the main process waiting for good."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _close_pool(ex, abort: bool):
    """Normal end: wait for the pool. After an interrupt or an error: cancel what has not started and
    kill the workers (a running curve is lost anyway; the finished ones are saved already)."""
    if not abort:
        ex.shutdown(cancel_futures=True)
        return
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for pr in procs:   # first: a pool thread blocked on a worker's pipe is freed by its end
        try:
            pr.kill()
        except (OSError, ValueError):  # gone already
            pass
    ex.shutdown(wait=False, cancel_futures=True)
    for pr in procs:
        pr.join(10)


@dataclass(slots=True)
class StudyResult:
    study: Study
    curves: list = field(default_factory=list)     # dicts: label, changes, status, error, branch
    sweeps: list = field(default_factory=list)     # fig3: list of sweep point dicts
    seconds: float = 0.0
    started: str = ""                              # UTC start time (provenance)
    signature: str = "{}"                          # the settings every curve was computed with

    def branches(self):
        return [(c["label"], Branch.from_dict(c["branch"])) for c in self.curves if c["status"] == "ok"]

    @property
    def failed(self):
        return [c for c in self.curves if c["status"] != "ok"]


def _now():
    from ..results.provenance import now
    return now()


def _slug(label):
    """A file-name-friendly form of a curve label: letters, digits, '.', '-', '_' only ("r_p=r_g=0.85" ->
    "r_p_r_g_0.85", "k2,k3=(-0.0405,0.0294)" -> "k2_k3_-0.0405_0.0294"): no '=' or ',' that shells,
    Windows tools or URLs treat specially."""
    import re
    return re.sub(r"_+", "_", "".join(ch if ch.isalnum() or ch in ".-_" else "_" for ch in label)).strip("_")


def _old_slug(label):
    """The name of earlier versions (kept '='): their cached curves are still reused, under the new name."""
    return "".join(ch if ch.isalnum() or ch in "=.-_" else "_" for ch in label)


def _adopt_old_name(folder, label, ext, prefix=""):
    """Rename a file of an earlier version's name to the current one (a resumed study reuses it)."""
    old = os.path.join(folder, prefix + _old_slug(label) + ext)
    new = os.path.join(folder, prefix + _slug(label) + ext)
    if old != new and os.path.exists(old):
        try:
            if os.path.exists(new):
                os.remove(old)  # the current name wins; the old file is a stale copy
            else:
                os.replace(old, new)
        except OSError:
            pass


def run(name: str, out: str, executor: Executor | None = None, harmonics: int | None = None,
        resume: bool = True, progress=None, plot: bool = True, notify=None, gear_pair=None,
        state_tol="default") -> StudyResult:
    """Compute a study into ``out`` (see the module docstring). Returns the StudyResult."""
    return run_many([name], out, executor, harmonics, resume, progress, plot, subdirs=False, notify=notify,
                    gear_pair=gear_pair, state_tol=state_tol)[0]


def _warn(message: str):
    print(f"hbm-core: {message}", file=sys.stderr)


def _cached(path: str, check, notify):
    """The checked content of a cached result file, or None (absent, or damaged: reported, recomputed)."""
    if not os.path.exists(path):
        return None
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
        if not raw.strip():
            raise ValueError("the file is empty")
        return check(json.loads(raw.decode("utf-8")))
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError, IndexError,
            ParameterError) as exc:
        why = (f"not valid JSON ({exc.msg} at line {exc.lineno})" if isinstance(exc, json.JSONDecodeError)
               else "not UTF-8" if isinstance(exc, UnicodeDecodeError)
               else f"unreadable ({exc.strerror})" if isinstance(exc, OSError)
               else f"not a result file of this program ({type(exc).__name__}: {exc})")
        notify(f"{path} is damaged: {why}; computing it again")
        return None


def _check_curve(label, sig):
    def check(rec):
        if not isinstance(rec, dict) or rec.get("label") != label:
            raise ValueError(f"it is not the record of curve {label}")
        if rec.get("status") != "ok" or rec.get("signature") != sig:
            return None  # failed earlier, or computed with other settings: recomputed without a word
        Branch.from_dict(rec["branch"])  # complete and of the right shape
        return rec
    return check


def _check_sweep(sig):
    from ..timedomain.sweeps import SweepPoint

    def check(rec):
        if not isinstance(rec, dict) or not isinstance(rec.get("points"), list):
            raise ValueError("it holds no sweep points")
        if rec.get("signature") != sig:
            return None
        for p in rec["points"]:
            SweepPoint(**p)
        return rec["points"]
    return check


def run_many(names, out: str, executor: Executor | None = None, harmonics: int | None = None,
             resume: bool = True, progress=None, plot: bool = True, subdirs: bool = True, notify=None,
             gear_pair=None, state_tol="default") -> list:
    """Several studies at once: every curve is submitted before any is collected, so an executor with
    several workers stays busy across studies. With ``subdirs`` each study goes to ``out/<name>``.
    ``notify(message)`` hears of cached files that are damaged and recomputed (default: stderr).

    ``gear_pair`` (a hbm_core.model.physical.Conversion, ``GearPair.dimensionless()``): the study around
    that gear pair instead of Table 1's baseline. Each curve is the pair's parameter set of Eq. (31) with
    the curve's (dimensionless) changes on top, e.g. fig7's r_k; the CSVs gain the SI columns (rpm, DTE in
    µm, force in N, ...) and the study's document records the gear pair.

    ``state_tol``: the tolerance of frequency_response's adaptive harmonics for every curve ("default": its
    default, 1e-4; None or "off": every point at ``harmonics``)."""
    from ..frf.adaptive import DEFAULT_STATE_TOL, check_state_tol
    state_tol = DEFAULT_STATE_TOL if isinstance(state_tol, str) and state_tol == "default" \
        else check_state_tol(state_tol)
    if harmonics is not None:
        harmonics = checks.integer("harmonics", harmonics, 1, checks.MAX_HARMONICS)
    notify = notify or _warn
    studies_ = [get(n) for n in names]
    ex = executor or SerialExecutor()
    total = sum(len(st.curves) for st in studies_)
    count = [0]

    def tick(label):   # called as each curve finishes (at submit time with the serial executor)
        count[0] += 1
        if progress:
            progress(count[0], total, label)
    pend = [_submit(st, os.path.join(out, st.name) if subdirs else out, ex, harmonics, resume, notify, tick,
                    gear_pair, state_tol) for st in studies_]
    return [_collect(p, plot) for p in pend]


def _submit(st: Study, out: str, ex: Executor, harmonics, resume, notify, tick=lambda label: None,
            gear_pair=None, state_tol=None) -> dict:
    cdir = os.path.join(out, "curves")
    os.makedirs(cdir, exist_ok=True)
    for folder in (out, cdir):
        remove_stale(folder)  # temporary files of a run that was killed
    futures, records, errors = {}, {}, []
    base = _jsonable(gear_pair.params.to_dict()) if gear_pair is not None else {}
    sig = signature(harmonics, base, state_tol)
    for c in st.curves:
        _adopt_old_name(cdir, c.label, ".json")
        path = os.path.join(cdir, _slug(c.label) + ".json")
        rec = _cached(path, _check_curve(c.label, sig), notify) if resume else None
        if rec is not None:
            records[c.label] = rec
            tick(c.label + " (reused)")
            continue
        f = ex.submit(compute_curve, {**base, **c.changes}, st.omega_min, st.omega_max, harmonics, state_tol)
        # saved the moment it finishes (an interrupted study keeps every finished curve)
        f.add_done_callback(_saver(c, cdir, sig, tick, errors))
        futures[c.label] = f
        if errors:  # a curve could not be saved (a full disk): stop here, reported as one line
            raise errors[0]
    sweep_futs = []
    if st.sweeps:
        for d in ("up", "down"):
            cached = _cached(os.path.join(cdir, f"sweep_{d}.json"), _check_sweep(sig), notify) if resume else None
            if cached is not None:
                sweep_futs.append((d, None, cached))
            else:
                sweep_futs.append((d, ex.submit(compute_sweep, dict(base), st.sweep_omegas, d), None))
    return {"study": st, "out": out, "cdir": cdir, "futures": futures, "records": records, "sig": sig,
            "sweeps": sweep_futs, "t0": time.perf_counter(), "started": _now(),
            "errors": errors, "gear_pair": gear_pair}


def _saver(c: Curve, cdir: str, sig: str, tick, errors: list):
    """The done-callback of a curve: save it and tick. It runs in the pool's thread, where an error
    would only be printed as "exception calling callback" tracebacks: it is kept in ``errors`` and
    raised in the main thread instead. A cancelled curve (after Ctrl-C) is neither saved nor counted."""
    def done(f):
        if f.cancelled():
            return
        try:
            _save(cdir, _record(c, f, sig))
        except BaseException as exc:  # noqa: BLE001 - raised again by _submit / _collect
            errors.append(exc)
            return
        tick(c.label)
    return done


def _record(c: Curve, f: Future, sig: str) -> dict:
    try:
        br = f.result()
        rec = {"label": c.label, "changes": _jsonable(c.changes), "status": "ok", "error": "",
               "signature": sig, "branch": br}
    except Exception as exc:  # reported with its parameters, not lost
        rec = {"label": c.label, "changes": _jsonable(c.changes), "status": "failed",
               "error": f"{type(exc).__name__}: {exc}", "signature": sig, "branch": None}
    # success is coverage: a curve that misses the state tolerance at some points (flagged, state_tol_met
    # False, stats["state_tol"]["met"] False; its message says where) is a complete curve of the study
    if rec["status"] == "ok" and not rec["branch"].get("success", True):
        rec["status"] = "incomplete"
        rec["error"] = rec["branch"].get("message", "")
    return rec


def _save(cdir, rec):
    if not (rec["status"] == "failed" and rec["error"].startswith("CancelledError")):
        write_text(os.path.join(cdir, _slug(rec["label"]) + ".json"), json.dumps(rec))


def _collect(pend: dict, plot: bool) -> StudyResult:
    st, sig, records, cdir = pend["study"], pend["sig"], pend["records"], pend["cdir"]
    for c in st.curves:
        if c.label in records:
            continue
        f = pend["futures"][c.label]
        f.exception()  # wait (a KeyboardInterrupt here leaves the finished curves saved)
        if pend["errors"]:
            raise pend["errors"][0]
        records[c.label] = _record(c, f, sig)
    sweeps = []
    for d, f, data in pend["sweeps"]:
        if data is None:
            data = f.result()
            write_text(os.path.join(cdir, f"sweep_{d}.json"), json.dumps({"signature": sig, "points": data}))
        sweeps.extend(data)
    res = StudyResult(st, [records[c.label] for c in st.curves], sweeps, time.perf_counter() - pend["t0"],
                      pend["started"], sig)
    _write(res, pend["out"], plot, pend["gear_pair"])
    return res


def _jsonable(d):
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def _write(res: StudyResult, out: str, plot: bool, gear_pair=None):
    st = res.study
    doc = {"study": st.name, "title": st.title, "section": st.section, "parameter": st.parameter,
           "omega_range": [st.omega_min, st.omega_max], "version": __version__,
           "curves": res.curves, "failed": [{"label": c["label"], "changes": c["changes"], "error": c["error"]}
                                            for c in res.failed]}
    if st.sweeps:
        doc["sweeps"] = res.sweeps
    if gear_pair is not None:
        doc["gear_pair"] = gear_pair.gear_pair.to_dict()
        doc["zero"] = list(gear_pair.zero)
    from ..results import provenance
    doc["provenance"] = provenance.collect(
        {"call": f"hbm_core.studies.runner.run({st.name!r}, ...)", "started": res.started},
        {"study": st.name, "omega_range": [st.omega_min, st.omega_max], "signature": json.loads(res.signature),
         "curves": {c.label: _jsonable(c.changes) for c in st.curves}, "sweeps": bool(st.sweeps)},
        {"total": res.seconds})
    write_text(os.path.join(out, f"{st.name}.json"), json.dumps(doc, indent=1))
    for label, br in res.branches():
        _adopt_old_name(out, label, ".csv", f"{st.name}_")  # replaced below: no second copy of the old name
        if gear_pair is not None:   # the SI columns of this curve's parameters with the gear pair's scales
            from ..frf.nvh import attach
            attach(br, gear_pair)
        br.to_csv(os.path.join(out, f"{st.name}_{_slug(label)}.csv"))
        provenance.write_sidecar(os.path.join(out, f"{st.name}_{_slug(label)}.csv"), doc["provenance"],
                                 br.inputs())
    if plot:
        from ..plotting.figures import frf_figure, save
        from ..timedomain.sweeps import SweepPoint
        brs = res.branches()
        sw = [SweepPoint(**p) for p in res.sweeps] if res.sweeps else None
        # around a gear pair: the axes in its units, pinion rpm (mesh Hz on top) and x in µm
        title = st.title + (f" (around the gear pair, z_p = {gear_pair.z_p})" if gear_pair is not None else "")
        if st.sweeps:
            fig = frf_figure([b for _, b in brs], sweeps=sw, title=title, xlim=(st.omega_min, st.omega_max),
                             conversion=gear_pair)
        else:
            fig = frf_figure([b for _, b in brs], labels=[l.split("=")[-1] for l, _ in brs], title=title,
                             xlim=(st.omega_min, st.omega_max), zoom=st.zoom, legend_title=st.parameter,
                             conversion=gear_pair)
        save(fig, os.path.join(out, f"{st.name}.png"))
