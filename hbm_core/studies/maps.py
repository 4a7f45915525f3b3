"""rpm x torque maps of an SI gear pair: the frequency response at each of several pinion torques.

Each torque is one independent frequency response (``frequency_response`` of the pair's parameter set at that
torque, ``GearPair.at_torque``, with the SI columns of ``frf.nvh``), so a map is a batch of them over any
``concurrent.futures.Executor`` (local processes or Dask, as ``studies.runner``): it costs the sum of its
frequency responses. With a folder ``out`` each torque is written to ``out/torques/T_<torque>.json``
atomically as soon as it finishes and reused by a later call that finds it there with the same settings
(resume after an interruption).

The table is the frequency responses' ``branch.csv`` rows (every point of every branch: the period-one branch
and its detached branches) with the torque in front: the map at one torque *is* the frequency response at that
torque. The colour map (:meth:`TorqueMap.grid`) reads one value per (rpm, torque) from it: where several
solutions coexist (between the folds of a bent-over resonance), the largest of the *stable* period-one
solutions, the worst case that a run-up or run-down can meet; where none is stable (between period doublings),
none.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
import warnings
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..common import checks
from ..common.atomic import remove_stale, write_text
from ..common.errors import ParameterError, is_interrupt
from ..results.branch import Branch

#: the landmark types a map draws and lists (Event.type)
MAP_LANDMARKS = ("fold", "contact_loss", "period_doubling")
#: the quantity of the colour map by default (an SI column of frf.nvh)
DEFAULT_QUANTITY = "dte_rms_um"
#: columns of the table that are integers / text (the others are floats)
_INT_COLUMNS = ("index", "stable", "period", "floquet_converged", "branch")
_TEXT_COLUMNS = ("contact",)
LANDMARK_COLUMNS = ("torque_Nm", "branch", "type", "kind", "omega", "rpm", "located")


# -- the work unit (top level: picklable for process pools and Dask) ----------------------------------
def compute_torque(gear_pair, torque: float, rpm_min: float, rpm_max: float, harmonics: int) -> dict:
    """The frequency response of ``gear_pair.at_torque(torque)`` over [rpm_min, rpm_max] pinion rpm with its SI
    columns, as the branch.json dictionary."""
    from ..frf.nvh import SIColumns
    from ..frf.response import frequency_response
    from ..model.physical import PhysicalWarning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalWarning)   # reported once, by the caller (rpm_torque_map)
        conv = gear_pair.at_torque(torque).dimensionless()
    br = frequency_response(conv.params, float(conv.omega_from_rpm(rpm_min)), float(conv.omega_from_rpm(rpm_max)),
                            harmonics=harmonics, record=SIColumns(conv))
    return br.to_dict()


def signature(pair_at_torque, rpm, harmonics) -> str:
    """What a cached torque depends on: the pair at that torque, the rpm window, the solver settings, the
    version."""
    import dataclasses
    from ..analysis.continuation import ContinuationSettings
    from ..frf.nvh import N_PER_MESH
    return json.dumps({"version": __version__, "harmonics": harmonics, "rpm": [float(r) for r in rpm],
                       "gear_pair": pair_at_torque.to_dict(), "n_per_mesh": N_PER_MESH, "search": "default",
                       "continuation": dataclasses.asdict(ContinuationSettings())}, sort_keys=True)


def _cache_name(torque: float) -> str:
    return f"T_{float(torque)!r}.json"   # repr: exact and file-name safe (digits, '.', '-', 'e')


# -- the result ---------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class TorqueMap:
    """The frequency responses of a gear pair at several pinion torques, and their table.

    Returned by :func:`rpm_torque_map`.

    Attributes
    ----------
    gear_pair : GearPair
        The pair the map was made from (each torque's pair is ``gear_pair.at_torque(T)``).
    rpm : tuple of float
        The pinion speed window (MIN, MAX) [rpm].
    torques : ndarray
        The pinion torques T_p [N m], increasing.
    branches : tuple of Branch or None
        The frequency response at each torque (None where it failed), with its SI columns.
    records : tuple of dict
        Per torque: ``torque``, ``status`` ("ok", "incomplete", "failed"), ``error`` (the branch's message or
        the exception), ``reused`` (read from the folder of an earlier run).
    table : dict of str to ndarray
        The points: ``torque_Nm`` [N m], then the columns of the frequency response's ``branch.csv``
        (``CSV_COLUMNS``: omega, rms, stable, contact, period, branch, ...; then the SI columns rpm, mesh_hz,
        dte_rms_um, ..., dynamic_factor, dte_o1_um, ...), one entry per point of each torque's branches.
    landmarks : dict of str to ndarray
        The located folds, contact losses and period doublings: ``torque_Nm``, ``branch``, ``type``, ``kind``,
        ``omega``, ``rpm``, ``located``.
    seconds : float
        Wall time of the call [s].
    provenance : dict
        How the map was made (``hbm_core.results.provenance``).

    Examples
    --------
    >>> import hbm_core as hc
    >>> m = hc.rpm_torque_map(hc.gear_pair_preset("light-load"), (4000.0, 4400.0), (20.0, 40.0), 2)
    >>> rpm, T, z = m.grid("dynamic_factor", n_rpm=5)
    >>> z.shape, T.tolist(), m.message
    ((2, 5), [20.0, 40.0], '2 of 2 torques complete over 4000-4400 rpm')
    """

    gear_pair: object
    rpm: tuple
    torques: np.ndarray
    branches: tuple
    records: tuple
    table: dict
    landmarks: dict
    seconds: float = 0.0
    provenance: dict = field(default_factory=dict)
    _csv: tuple = ()            # the table's rows as text, per torque (the branch.csv rows)
    _pairs: tuple = ()          # the pair at each torque (to_dict), for the sidecar

    @property
    def success(self) -> bool:
        """True if every torque's frequency response covered the whole window."""
        return all(r["status"] == "ok" for r in self.records)

    @property
    def message(self) -> str:
        """What the map covers, or which torques it misses and why."""
        bad = [r for r in self.records if r["status"] != "ok"]
        n = len(self.records)
        if not bad:
            return f"{n} of {n} torques complete over {self.rpm[0]:g}-{self.rpm[1]:g} rpm"
        return (f"{n - len(bad)} of {n} torques complete; " + "; ".join(
            f"T_p = {r['torque']:g} N m {r['status']}: {r['error']}" for r in bad))

    def to_csv(self, path=None) -> str:
        """The table as CSV (``map.csv``): a header, then per torque its frequency response's ``branch.csv``
        rows with ``torque_Nm`` in front. With ``path``: written atomically, with the provenance sidecar
        ``<path>.provenance.json``."""
        text = ",".join(self.table) + "\n" + "".join(self._csv)
        if path is not None:
            write_text(path, text)
            self._sidecar(path)
        return text

    def landmarks_to_csv(self, path=None) -> str:
        """The landmarks as CSV (``landmarks.csv``), written atomically with its sidecar if ``path``."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(LANDMARK_COLUMNS)
        for row in zip(*(self.landmarks[c] for c in LANDMARK_COLUMNS)):
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else
                        (int(v) if isinstance(v, (bool, np.bool_, np.integer)) else v) for v in row])
        text = buf.getvalue()
        if path is not None:
            write_text(path, text)
            self._sidecar(path)
        return text

    def _sidecar(self, path):
        from ..results import provenance
        provenance.write_sidecar(path, self.provenance, {
            "gear_pair": self.gear_pair.to_dict(), "torques_Nm": [float(t) for t in self.torques],
            "at_torque": list(self._pairs)})

    def grid(self, quantity: str = DEFAULT_QUANTITY, n_rpm: int = 241):
        """One value of ``quantity`` per (rpm, torque): the colour map.

        At each rpm of an even grid, the largest value of the *stable* period-one solutions there (linear
        between neighbouring points of a branch that are both stable: the worst case that a run-up or run-down
        meets where solutions coexist); NaN where no period-one solution is stable (between period doublings,
        or a torque that failed).

        Parameters
        ----------
        quantity : str
            An SI column of the table (``dte_rms_um``, ``dynamic_factor``, ``dte_o1_um``, ``force_rms_N``, ...).
        n_rpm : int
            Grid points in rpm, 2 ... 100000.

        Returns
        -------
        rpm : ndarray, shape (n_rpm,)
            [rpm].
        torques : ndarray, shape (n_torques,)
            [N m].
        values : ndarray, shape (n_torques, n_rpm)
            In the quantity's unit.

        Raises
        ------
        ParameterError
            If ``quantity`` is not a value column of the table or ``n_rpm`` not an integer 2 ... 100000.
        """
        check_quantity(quantity)
        n_rpm = checks.integer("n_rpm", n_rpm, 2, 100000)
        rpm = np.linspace(self.rpm[0], self.rpm[1], n_rpm)
        z = np.full((len(self.torques), n_rpm), np.nan)
        for k, br in enumerate(self.branches):
            if br is None:
                continue
            for b in br.period_one_branches():
                if quantity not in b.columns or len(b.points) < 2:
                    continue
                r, v, st = b.columns["rpm"], b.columns[quantity], b.stable
                for lo, hi in (b.stats.get("segments") or [[0, len(b.points) - 1]]):
                    i = np.arange(lo, hi)   # the pieces (i, i + 1) of this segment
                    i = i[st[i] & st[i + 1]]
                    if not i.size:
                        continue
                    a, c = np.minimum(r[i], r[i + 1]), np.maximum(r[i], r[i + 1])
                    inside = (rpm[None, :] >= a[:, None]) & (rpm[None, :] <= c[:, None])
                    d = r[i + 1] - r[i]
                    t = np.clip((rpm[None, :] - r[i][:, None]) / np.where(d != 0, d, 1.0)[:, None], 0.0, 1.0)
                    val = np.where(inside, v[i][:, None] + t * (v[i + 1] - v[i])[:, None], -np.inf).max(axis=0)
                    z[k] = np.fmax(z[k], np.where(np.isfinite(val), val, np.nan))
        return rpm, np.asarray(self.torques, dtype=float), z


def check_quantity(quantity):
    """``quantity`` if it is a value column of the SI table, else ParameterError listing them."""
    from ..frf.nvh import COLUMN_NAMES
    ok = [c for c in COLUMN_NAMES if c not in ("rpm", "mesh_hz")]
    if not isinstance(quantity, str) or quantity not in ok:
        raise ParameterError("quantity", quantity, f"must be one of {', '.join(ok)}")
    return quantity


# -- input checks --------------------------------------------------------------------------------------
def _pair_of(name, value):
    try:
        a, b = value
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "must be a pair (MIN, MAX) of numbers") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ParameterError(name, value, "must be finite")
    return a, b


def torque_values(torque, torques) -> np.ndarray:
    """The torques of a map: ``torques`` evenly spaced from MIN to MAX of ``torque`` [N m] (MIN = MAX with
    ``torques`` = 1)."""
    lo, hi = _pair_of("torque", torque)
    n = checks.integer("torques", torques, 1, 1000)
    if n == 1 and lo != hi:
        raise ParameterError("torques", n, f"is 1: give torque MIN = MAX (got {lo:g} ... {hi:g} N m), or 2 or more")
    if n > 1 and not lo < hi:
        raise ParameterError("torque", (lo, hi), f"must have MIN < MAX [N m] for {n} torques")
    return np.linspace(lo, hi, n)


def _check_rpm(rpm, pairs):
    lo, hi = _pair_of("rpm", rpm)
    if not 0.0 < lo < hi:
        raise ParameterError("rpm", (lo, hi), "must have 0 < MIN < MAX [pinion rpm]")
    for T, gp in pairs:
        conv = gp.dimensionless()
        if conv.omega_from_rpm(lo) < checks.OMEGA_MIN:
            raise ParameterError("rpm", (lo, hi), f"MIN must be at least {conv.rpm_from_omega(checks.OMEGA_MIN):.4g} "
                                 f"rpm for this gear pair at T_p = {T:g} N m (omega~ = {checks.OMEGA_MIN:g})")
    return lo, hi


# -- the map -----------------------------------------------------------------------------------------
def rpm_torque_map(gear_pair, rpm, torque, torques: int = 10, *, harmonics: int | None = None,
                   executor: Executor | None = None, out=None, resume: bool = True, progress=None,
                   notify=None) -> TorqueMap:
    """The frequency response of an SI gear pair at several pinion torques over a pinion speed window.

    The pair at torque T is ``gear_pair.at_torque(T)``; its frequency response (``frequency_response`` with
    stability, landmarks and the SI columns, over the window converted with that pair's omega_n) is one
    task of ``executor``, so a map costs the sum of its frequency responses.

    Parameters
    ----------
    gear_pair : GearPair
        The gear pair in SI.
    rpm : (float, float)
        Pinion speed window (MIN, MAX) [rpm], 0 < MIN < MAX.
    torque : (float, float)
        Pinion torque range (MIN, MAX) [N m].
    torques : int, optional
        Torques evenly spaced over ``torque``, 1 ... 1000 (1: MIN = MAX).
    harmonics : int, optional
        Harmonics R of the HBM, 1 ... 256 (default 24).
    executor : concurrent.futures.Executor, optional
        Where the frequency responses run (a process pool, a Dask client's executor; default: here, one
        after the other).
    out : str or path-like, optional
        A folder: each finished torque is saved to ``out/torques/`` at once, and reused by a later call with
        the same settings (resume).
    resume : bool, optional
        Reuse the torques saved in ``out``; False computes them again.
    progress : callable, optional
        ``progress(done, total, label)`` after each torque.
    notify : callable, optional
        ``notify(message)`` hears of damaged files in ``out`` (recomputed) and of the gear pair's
        PhysicalWarnings (default: as warnings).

    Returns
    -------
    TorqueMap
        The branches, the table (``TorqueMap.table``, the same rows as ``to_csv``), the landmarks and
        ``success`` / ``message`` (which torques did not complete).

    Raises
    ------
    ParameterError
        If ``gear_pair`` is not a GearPair, ``rpm`` or ``torque`` is not a pair of finite numbers in range,
        ``torques`` or ``harmonics`` not an integer in range, or ``out`` not a folder name.

    Examples
    --------
    >>> import hbm_core as hc
    >>> m = hc.rpm_torque_map(hc.gear_pair_preset("light-load"), (4000.0, 4400.0), (20.0, 40.0), 2)
    >>> m.success, sorted(set(m.table["torque_Nm"].tolist()))
    (True, [20.0, 40.0])
    >>> sorted(m.table)[:3], m.table["dte_rms_um"].shape == m.table["rpm"].shape
    (['branch', 'contact', 'dte_o0.5_um'], True)
    """
    arguments = dict(locals())
    from ..hbm.problem import DEFAULT_R
    from ..model.physical import GearPair, PhysicalWarning
    from ..results import provenance
    from .runner import SerialExecutor, _cached
    call = provenance.call_of("hbm_core.rpm_torque_map", arguments)
    if not isinstance(gear_pair, GearPair):
        raise ParameterError("gear_pair", gear_pair, "must be a hbm_core.GearPair")
    Ts = torque_values(torque, torques)
    harmonics = checks.integer("harmonics", DEFAULT_R if harmonics is None else harmonics, 1, checks.MAX_HARMONICS)
    if out is not None and not isinstance(out, (str, os.PathLike)):
        raise ParameterError("out", out, "must be a folder name (str or path-like) or None")
    if executor is not None and not isinstance(executor, Executor):
        raise ParameterError("executor", executor, "must be a concurrent.futures.Executor or None")
    say = notify or (lambda m: warnings.warn(m, PhysicalWarning, stacklevel=3))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", PhysicalWarning)
        gear_pair.at_torque(gear_pair.T_p)
        known = {str(w.message) for w in seen}   # the pair's own warnings: given when it was made
        del seen[:]
        pairs = [(float(T), gear_pair.at_torque(float(T))) for T in Ts]
    for text in dict.fromkeys(str(w.message) for w in seen):   # each new text once, not once per torque
        if text not in known:
            say(text)
    lo, hi = _check_rpm(rpm, pairs)
    t0, started = time.perf_counter(), provenance.now()
    cdir = None
    if out is not None:
        cdir = os.path.join(os.fspath(out), "torques")
        os.makedirs(cdir, exist_ok=True)
        remove_stale(cdir)
    ex = executor or SerialExecutor()
    sigs = [signature(gp, (lo, hi), harmonics) for _, gp in pairs]
    sig_of = {T: sig for (T, _), sig in zip(pairs, sigs)}
    done, errors, futures = {}, [], {}
    count = [0]

    def tick(T, reused=False):
        count[0] += 1
        if progress:
            progress(count[0], len(pairs), f"T_p = {T:g} N m" + (" (reused)" if reused else ""))

    for (T, gp), sig in zip(pairs, sigs):
        path = os.path.join(cdir, _cache_name(T)) if cdir else None
        rec = _cached(path, _check_torque(T, sig), notify or _warn) if (path and resume) else None
        if rec is not None:
            done[T] = dict(rec, reused=True)
            tick(T, True)
            continue
        f = ex.submit(compute_torque, gear_pair, T, lo, hi, harmonics)
        f.add_done_callback(_saver(T, sig, path, tick, errors))
        futures[T] = f
        if errors:
            raise errors[0]
    for T, f in futures.items():
        f.exception()   # wait (an interrupt here leaves every finished torque saved)
        if errors:
            raise errors[0]
        done[T] = dict(_record(T, f, sig_of[T]), reused=False)
    recs, branches = [], []
    for T, _ in pairs:
        r = done[T]
        branches.append(Branch.from_dict(r["branch"]) if r["branch"] is not None else None)
        recs.append({"torque": T, "status": r["status"], "error": r["error"], "reused": r["reused"]})
    seconds = time.perf_counter() - t0
    call["started"] = started
    solver = {k: v for k, v in json.loads(sigs[0]).items() if k != "gear_pair"}   # the same for every torque
    prov = provenance.collect(call, {"rpm": [lo, hi], "torques_Nm": [T for T, _ in pairs], "harmonics": harmonics,
                                     "resume": bool(resume), "executor": type(ex).__name__, "solver": solver},
                              {"total": seconds})
    table, rows = _table(pairs, branches)
    return TorqueMap(gear_pair, (lo, hi), np.array([T for T, _ in pairs]), tuple(branches), tuple(recs), table,
                     _landmarks(pairs, branches), seconds, prov, tuple(rows),
                     tuple({"torque_Nm": T, **gp.to_dict()} for T, gp in pairs))


def _warn(message: str):
    import sys
    print(f"hbm-core: {message}", file=sys.stderr)


def _check_torque(T, sig):
    def check(rec):
        if not isinstance(rec, dict) or rec.get("torque") != T:
            raise ValueError(f"it is not the record of T_p = {T!r} N m")
        if rec.get("status") != "ok" or rec.get("signature") != sig:
            return None   # failed earlier, or other settings: computed again without a word
        Branch.from_dict(rec["branch"])   # complete and of the right shape
        return rec
    return check


def _record(T, f, sig) -> dict:
    try:
        d = f.result()
        rec = {"torque": T, "status": "ok", "error": "", "signature": sig, "branch": d}
        if not d.get("success", True):
            rec.update(status="incomplete", error=d.get("message", ""))
    except Exception as exc:   # reported with its torque, not lost
        if is_interrupt(exc):
            raise
        rec = {"torque": T, "status": "failed", "error": f"{type(exc).__name__}: {exc}", "signature": sig,
               "branch": None}
    return rec


def _saver(T, sig, path, tick, errors):
    """The done-callback of a torque: saved the moment it finishes (an interrupted map keeps it), then
    counted. It runs in the pool's thread: an error is kept in ``errors`` and raised in the main thread."""
    def cb(f):
        if f.cancelled():
            return
        try:
            if path is not None:
                rec = _record(T, f, sig)
                if rec["status"] != "failed":
                    write_text(path, json.dumps(rec))
        except BaseException as exc:  # noqa: BLE001 - raised again by rpm_torque_map
            errors.append(exc)
            return
        tick(T)
    return cb


def _table(pairs, branches):
    """(table, text rows): every branch.csv row of every torque with torque_Nm in front, one source for both."""
    header, rows, cells = None, [], []
    for (T, _), br in zip(pairs, branches):
        if br is None:
            rows.append("")
            continue
        lines = br.to_csv().splitlines()
        header = header or ["torque_Nm"] + lines[0].split(",")
        body = [f"{T!r},{line}\n" for line in lines[1:]]
        rows.append("".join(body))
        cells.extend(csv.reader(body))
    if header is None:
        from ..frf.nvh import COLUMN_NAMES
        from ..results.branch import CSV_COLUMNS
        header = ["torque_Nm", *CSV_COLUMNS, *COLUMN_NAMES]
    cols = list(zip(*cells)) if cells else [()] * len(header)
    table = {}
    for name, vals in zip(header, cols):
        if name in _TEXT_COLUMNS:
            table[name] = np.array(vals, dtype=str)
        elif name in _INT_COLUMNS:
            table[name] = np.array([int(v) for v in vals], dtype=int)
        else:
            table[name] = np.array([float(v) for v in vals], dtype=float)
    return table, rows


def _landmarks(pairs, branches) -> dict:
    out = {c: [] for c in LANDMARK_COLUMNS}
    for (T, gp), br in zip(pairs, branches):
        if br is None:
            continue
        conv = gp.dimensionless()
        for k, b in enumerate(br.all_branches()):
            for e in sorted((e for e in b.events if e.type in MAP_LANDMARKS), key=lambda e: e.omega):
                for c, v in zip(LANDMARK_COLUMNS, (T, k, e.type, e.kind, float(e.omega),
                                                   float(conv.rpm_from_omega(e.omega)), bool(e.located))):
                    out[c].append(v)
    return {c: np.array(v, dtype={"type": str, "kind": str, "branch": int, "located": bool}.get(c, float))
            for c, v in out.items()}
