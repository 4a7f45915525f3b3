"""Results of a continuation: Branch, its points and events, with JSON and CSV I/O.

``branch.json`` schema (keys beyond these may be added):

* ``params``: the full dimensionless parameter set (TOML key names);
* ``solver``: harmonics, samples, tolerances, version, ...;
* ``points``: ``{omega, mean, rms, rms_total, min_x, max_x, stable,
  multipliers: [[re, im], [re, im]], contact: "none"|"single"|"double", period}``
  in branch order (``rms`` = RMS of x - mean);
* ``events``: ``{type, omega, ...}`` in branch order, ``type`` one of
  ``fold, period_doubling, neimark_sacker, contact_loss, double_sided_impact``;
* ``detached``: period-one branches not connected to this one (isolas, high-amplitude branches), each
  a branch of its own (points, events, ``origin``: the seed that found it), and ``search``: what the
  detached-branch search did (method, frequencies, seeds, budget, branches found).

``branch.csv``: the points of the branch and of its period-n sub-branches, one row each, with the
columns of :data:`CSV_COLUMNS` (``branch`` 0: this branch; k: the k-th of its period-n sub-branches,
then of its detached branches, :meth:`Branch.all_branches`).

A branch of an SI gear pair (``hbm_core.frf.nvh.attach``) has extra ``columns`` (names with units:
``rpm, mesh_hz, dte_rms_um, ..., force_o5_N``): each JSON point carries them as keys, the CSV as
columns after ``branch``, and ``physical`` holds the gear pair, its scales and its zero terms. A
dimensionless branch has none of them (absent, not NaN).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..common.atomic import write_text
from ..model.params import Params, from_dict

EVENT_TYPES = ("fold", "period_doubling", "neimark_sacker", "contact_loss", "double_sided_impact")
CSV_COLUMNS = ("index", "omega", "mean", "rms", "rms_total", "min_x", "max_x", "stable",
               "mu1_re", "mu1_im", "mu2_re", "mu2_im", "contact", "period", "floquet_converged", "graze_distance",
               "branch")


def contact_state(min_x: float, max_x: float) -> str:
    """'none': never leaves one flank (or never touches); 'single': leaves the drive flank without
    reaching the coast flank (single-sided impact); 'double': reaches both (double-sided impact)."""
    if min_x <= -1.0 and max_x >= 1.0:
        return "double"
    if min_x >= 1.0 or max_x <= -1.0 or (min_x > -1.0 and max_x < 1.0):
        return "none"
    return "single"


@dataclass
class BranchPoint:
    omega: float
    X: np.ndarray
    mean: float
    rms: float
    rms_total: float
    min_x: float
    max_x: float
    multipliers: np.ndarray
    stable: bool
    contact: str
    period: int = 1
    floquet_converged: bool = True   # the shooting polish reached the integrator's accuracy
    graze_distance: float = float("nan")  # nearest distance of an extremum of x to a switching level

    def to_dict(self, coefficients: bool = True) -> dict:
        d = {"omega": self.omega, "mean": self.mean, "rms": self.rms, "rms_total": self.rms_total,
             "min_x": self.min_x, "max_x": self.max_x, "stable": bool(self.stable),
             "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
             "contact": self.contact, "period": int(self.period),
             "floquet_converged": bool(self.floquet_converged), "graze_distance": float(self.graze_distance)}
        if coefficients:
            d["coefficients"] = [float(c) for c in self.X]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "BranchPoint":
        mu = np.array([complex(a, b) for a, b in d["multipliers"]])
        return cls(d["omega"], np.array(d.get("coefficients", [])), d["mean"], d["rms"], d["rms_total"],
                   d["min_x"], d["max_x"], mu, d["stable"], d["contact"], d.get("period", 1),
                   d.get("floquet_converged", True), d.get("graze_distance", float("nan")))


@dataclass
class Event:
    type: str
    omega: float
    index: int                  # the event lies between points index and index + 1
    mean: float = float("nan")
    rms: float = float("nan")
    min_x: float = float("nan")
    multipliers: Any = None
    located: bool = True        # False if the bisection did not converge (omega is then interpolated)
    detail: str = ""

    @property
    def kind(self) -> str:
        """The type, refined by the detail for labels and markers: a fold at the corner of a grazing point
        is a non-smooth turning point ("fold_nonsmooth", multipliers need not pass +1 there), a contact
        event that min x crosses back as omega rises is "contact_regained" / "coast_contact_left"."""
        if self.type == "fold" and self.detail.startswith("non-smooth"):
            return "fold_nonsmooth"
        if self.type == "contact_loss" and "contact regained" in self.detail:
            return "contact_regained"
        if self.type == "double_sided_impact" and "coast flank left" in self.detail:
            return "coast_contact_left"
        return self.type

    def to_dict(self) -> dict:
        d = {"type": self.type, "omega": self.omega, "index": self.index, "mean": self.mean,
             "rms": self.rms, "min_x": self.min_x, "located": self.located}
        if self.multipliers is not None:
            d["multipliers"] = [[float(m.real), float(m.imag)] for m in self.multipliers]
        if self.detail:
            d["detail"] = self.detail
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Event":
        mu = d.get("multipliers")
        mu = None if mu is None else np.array([complex(a, b) for a, b in mu])
        return cls(d["type"], d["omega"], d["index"], d.get("mean", np.nan), d.get("rms", np.nan),
                   d.get("min_x", np.nan), mu, d.get("located", True), d.get("detail", ""))


@dataclass
class Branch:
    params: Params
    solver: dict
    points: list = field(default_factory=list)
    events: list = field(default_factory=list)
    success: bool = True
    message: str = ""
    stats: dict = field(default_factory=dict)
    subbranches: list = field(default_factory=list)   # period-2, -4, ... branches (period doubling)
    origin: dict = None                               # for a sub-branch: where it was born
    detached: list = field(default_factory=list)      # detached period-one branches (isolas), issue 23
    search: dict = None                               # what the detached-branch search did
    #: extra per-point columns (name with its unit -> one value per point), e.g. the SI columns of
    #: hbm_core.frf.nvh; written into each point of branch.json and as extra columns of branch.csv
    columns: dict = field(default_factory=dict)
    physical: dict = None                             # the SI gear pair and its scales, if known

    # -- arrays ---------------------------------------------------------------------------
    def array(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points])

    @property
    def omega(self):
        return self.array("omega")

    @property
    def rms(self):
        return self.array("rms")

    @property
    def mean(self):
        return self.array("mean")

    @property
    def stable(self):
        return self.array("stable").astype(bool)

    def events_of(self, kind: str) -> list:
        return [e for e in self.events if e.type == kind]

    # -- I/O ------------------------------------------------------------------------------
    @property
    def period(self) -> int:
        return int(self.solver.get("period", 1))

    def to_dict(self, coefficients: bool = True) -> dict:
        d = {"params": self.params.to_dict(), "solver": self.solver, "period": self.period,
             "success": self.success, "message": self.message, "stats": self.stats,
             "points": [p.to_dict(coefficients) for p in self.points],
             "events": [e.to_dict() for e in self.events]}
        for name, vals in self.columns.items():
            for q, v in zip(d["points"], vals):
                q[name] = float(v)
        if self.physical is not None:
            d["physical"] = self.physical
        if self.origin is not None:
            d["origin"] = self.origin
        if self.subbranches:
            d["subbranches"] = [{k: v for k, v in s.to_dict(coefficients).items() if k not in ("params", "physical")}
                                for s in self.subbranches]
        if self.detached:
            d["detached"] = [{k: v for k, v in s.to_dict(coefficients).items() if k not in ("params", "physical")}
                             for s in self.detached]
        if self.search is not None:
            d["search"] = self.search
        return d

    @classmethod
    def from_dict(cls, d: dict, params: Params | None = None) -> "Branch":
        p = from_dict(d["params"]) if "params" in d else params
        br = cls(p, d["solver"], [BranchPoint.from_dict(q) for q in d["points"]],
                 [Event.from_dict(e) for e in d["events"]], d.get("success", True),
                 d.get("message", ""), d.get("stats", {}))
        br.origin = d.get("origin")
        br.physical = d.get("physical")
        std = set(BranchPoint(0.0, np.zeros(1), 0, 0, 0, 0, 0, np.zeros(0), True, "none").to_dict())
        extra = [k for k in (d["points"][0] if d["points"] else {}) if k not in std]
        br.columns = {k: np.array([q.get(k, np.nan) for q in d["points"]], dtype=float) for k in extra}
        br.subbranches = [cls.from_dict(s, p) for s in d.get("subbranches", [])]
        br.detached = [cls.from_dict(s, p) for s in d.get("detached", [])]
        br.search = d.get("search")
        return br

    def all_branches(self):
        """This branch, its period-n sub-branches and its detached branches."""
        return [self] + list(self.subbranches) + list(self.detached)

    def period_one_branches(self):
        """This branch and its detached branches: every period-one curve that was found."""
        return [self] + list(self.detached)

    def to_json(self, path=None, coefficients: bool = True) -> str:
        text = json.dumps(_jsonable(self.to_dict(coefficients)), indent=1, allow_nan=True)
        if path is not None:
            write_text(path, text)
        return text

    @classmethod
    def from_json(cls, path) -> "Branch":
        with open(path, encoding="utf-8") as fh:
            return cls.from_dict(json.load(fh))

    def to_csv(self, path=None) -> str:
        """One row per point of this branch (``branch`` 0) and of each period-n sub-branch (``branch`` k =
        the k-th entry of ``subbranches`` + ``detached`` in branch.json), with its ``period``; plain numbers."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        extra = list(self.columns)   # extra columns (SI): the same names on every sub-branch
        w.writerow(CSV_COLUMNS + tuple(extra))
        f = _plain
        for k, b in enumerate(self.all_branches()):
            cols = [b.columns.get(c, [np.nan] * len(b.points)) for c in extra]
            for i, p in enumerate(b.points):
                m = list(p.multipliers) + [complex(np.nan)] * (2 - len(p.multipliers))
                w.writerow([i, f(p.omega), f(p.mean), f(p.rms), f(p.rms_total), f(p.min_x), f(p.max_x),
                            int(p.stable), f(m[0].real), f(m[0].imag), f(m[1].real), f(m[1].imag), p.contact,
                            int(p.period), int(p.floquet_converged), f(p.graze_distance), k]
                           + [f(c[i]) for c in cols])
        text = buf.getvalue()
        if path is not None:
            write_text(path, text)
        return text


def _plain(v) -> str:
    """repr of the value as a Python float: numpy 2 writes its scalars as np.float64(...)."""
    return repr(float(v))


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    return o
