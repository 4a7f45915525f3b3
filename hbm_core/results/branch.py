"""Results of a continuation: Branch, its points and events, with JSON and CSV I/O.

``branch.json`` schema (keys beyond these may be added):

* ``params``: the full dimensionless parameter set (TOML key names);
* ``solver``: harmonics, samples, tolerances, version, ...;
* ``points``: ``{omega, mean, rms, rms_total, min_x, max_x, stable,
  multipliers: [[re, im], [re, im]], contact: "none"|"single"|"double", period, floquet_converged,
  graze_distance, state_error, harmonics, state_tol_met}`` in branch order (``rms`` = RMS of x - mean;
  ``state_error``: the a-posteriori distance of the HBM state to the periodic orbit; ``harmonics``: the R
  the point was solved with; ``state_tol_met``: its state error within the run's ``state_tol``, null
  without one; :class:`BranchPoint`);
* ``events``: ``{type, omega, ...}`` in branch order, ``type`` one of
  ``fold, period_doubling, neimark_sacker, contact_loss, double_sided_impact``;
* ``detached``: period-one branches not connected to this one (isolas, high-amplitude branches), each
  a branch of its own (points, events, ``origin``: the seed that found it), and ``search``: what the
  detached-branch search did (method, frequencies, seeds, budget, branches found).

``branch.csv``: the points of the branch and of its period-n sub-branches, one row each, with the
columns of :data:`CSV_COLUMNS` (``branch`` 0: this branch; k: the k-th of its period-n sub-branches,
then of its detached branches, :meth:`Branch.all_branches`).

A branch can record extra columns at its points, as part of the run: a :class:`PointRecord` (the record
hook, as BifurcationKit's ``record_from_solution``) passed to ``frequency_response(..., record=...)``. The
SI columns of a gear pair are one (``hbm_core.frf.nvh.SIColumns``; names with units: ``rpm, mesh_hz,
dte_rms_um, ..., force_o5_N``): each JSON point carries them as keys, the CSV as columns after ``branch``,
``physical`` holds the gear pair, its scales and its zero terms, and the record's settings are in the
provenance. A dimensionless branch has none of them (absent, not NaN).

``branch.csv.provenance.json``, the CSV's sidecar, holds what rebuilds the CSV: the ``inputs`` (the
parameter set and, for a gear pair, ``physical``) and the ``provenance`` (the call's settings, the record's
settings, the versions); ``hbm_core.frf.rerun.rerun`` recomputes the branch from it alone.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..common.atomic import write_text
from ..model.params import Params, from_dict



@dataclass(frozen=True, slots=True)
class LandmarkKind:
    """How one kind of landmark (:attr:`Event.kind`) is named and drawn.

    Attributes
    ----------
    name : str
        The kind, as :attr:`Event.kind` returns it.
    type : str
        The :attr:`Event.type` it belongs to (the kind itself, or the type it refines).
    label : str
        Legend label (says the level crossed, where there is one).
    table : str
        Name in tables and in the CLI's landmark lines.
    marker : str
        Matplotlib marker.
    size : float
        Marker size in points.
    filled : bool
        Filled in the curve's colour (else open, white face).
    zorder : float
        Drawing order: large open markers lie under small filled ones, so that a fold and an impact onset
        at the same frequency show both.
    """

    name: str
    type: str
    label: str
    table: str
    marker: str
    size: float
    filled: bool
    zorder: float


#: every landmark kind by name: the five event types first (in the order of EVENT_TYPES), then the kinds
#: that refine a type by its detail (Event.kind)
LANDMARK_KINDS = {k.name: k for k in (
    LandmarkKind("fold", "fold", "fold", "fold", "v", 10, False, 5),
    LandmarkKind("period_doubling", "period_doubling", "period doubling", "period doubling", "s", 8, False, 5.1),
    LandmarkKind("neimark_sacker", "neimark_sacker", "Neimark-Sacker", "Neimark-Sacker", "D", 8, False, 5.1),
    LandmarkKind("contact_loss", "contact_loss", "contact loss (min x = 1)", "contact loss", "^", 6, True, 5.3),
    LandmarkKind("double_sided_impact", "double_sided_impact", "double-sided impact (min x = -1)",
                 "double-sided impact", "*", 8, True, 5.4),
    LandmarkKind("fold_nonsmooth", "fold", "non-smooth turning point (grazing corner)", "non-smooth turning point",
                 "<", 9, False, 5),
    LandmarkKind("contact_regained", "contact_loss", "contact regained (min x = 1)", "contact regained", ">", 6,
                 True, 5.3),
    LandmarkKind("coast_contact_left", "double_sided_impact", "coast flank left (min x = -1)", "coast flank left",
                 "P", 8, True, 5.4),
)}
#: the event types (Event.type): the kinds that refine none
EVENT_TYPES = tuple(k.name for k in LANDMARK_KINDS.values() if k.type == k.name)
CSV_COLUMNS = ("index", "omega", "mean", "rms", "rms_total", "min_x", "max_x", "stable",
               "mu1_re", "mu1_im", "mu2_re", "mu2_im", "contact", "period", "floquet_converged", "graze_distance",
               "state_error", "harmonics", "state_tol_met", "branch")


def _flag(v) -> str | int:
    """A bool or None as a plain CSV number: 1, 0, or nan (not checked: no tolerance or no state error)."""
    return "nan" if v is None else int(v)


def contact_state(min_x: float, max_x: float) -> str:
    """'none': never leaves one flank (or never touches); 'single': leaves the drive flank without
    reaching the coast flank (single-sided impact); 'double': reaches both (double-sided impact)."""
    if min_x <= -1.0 and max_x >= 1.0:
        return "double"
    if min_x >= 1.0 or max_x <= -1.0 or (min_x > -1.0 and max_x < 1.0):
        return "none"
    return "single"


@dataclass(slots=True)
class BranchPoint:
    """One periodic solution on a :class:`Branch` (all quantities dimensionless).

    Attributes
    ----------
    omega : float
        Mesh frequency (units of omega_n).
    X : ndarray, shape (2R + 1,)
        Fourier coefficients of x (mean, then cos/sin pairs of harmonics 1..R of the branch's period);
        ``problem_for(branch).orbit(X, phi)`` gives x at the mesh phases ``phi``. Every point of a branch
        has the same length (R = ``branch.solver["harmonics_max"]``, the highest R of any point): a point
        solved with fewer harmonics (``harmonics``) has zeros above them.
    mean : float
        Mean of x (half backlashes).
    rms : float
        RMS of x - mean (the dynamic part).
    rms_total : float
        RMS of x.
    min_x, max_x : float
        Extrema of x over the period.
    multipliers : ndarray of complex, shape (2,)
        Floquet multipliers (NaN if stability was not computed).
    stable : bool
        All multipliers inside the unit circle.
    contact : str
        ``"none"`` (no impact), ``"single"`` (leaves the drive flank), ``"double"`` (hits the coast flank).
    period : int
        In mesh periods (1 period-one; 2, 4, ... on period-n branches).
    floquet_converged : bool
        The shooting polish of the multipliers reached the integrator's accuracy.
    graze_distance : float
        Smallest distance of an extremum of x to a switching level (a small value: near grazing). The
        library passes a function instead, computed on first access (the extrema's phases cost ~0.2 ms a
        point, ~10 % of a frequency response that no one reads them from).
    state_error : float
        A-posteriori estimate of the HBM's error: the distance (max norm over x and x' = dx/dt, dimensionless)
        of the HBM state at phase 0 to the true periodic orbit's, from the shooting polish of the Floquet
        analysis (``hbm_core.analysis.stability``; first order where ``floquet_converged`` is False, NaN
        where stability was not computed). Below ~1e-9 it is the period map's accuracy, not the HBM's.
    harmonics : int
        The number of harmonics R this point was solved with (``frequency_response(..., state_tol=...)``
        raises it where the state error exceeds the tolerance; 0: not known, a file written before).
    state_tol_met : bool or None
        ``state_error <= state_tol`` of the run; False where R reached its bound (or the refinement did not
        converge) with the error still above it: the point is flagged; None without a tolerance.

    Examples
    --------
    >>> import hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
    >>> pt = br.points[0]
    >>> pt.contact, pt.period, len(pt.multipliers)
    ('none', 1, 2)
    """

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
    state_error: float = float("nan")     # |HBM state - periodic orbit| at phase 0, a posteriori
    harmonics: int = 0                    # R this point was solved with (0: not known)
    state_tol_met: bool | None = None     # state_error <= the run's state_tol (None: no tolerance)

    def to_dict(self, coefficients: bool = True) -> dict:
        d = {"omega": self.omega, "mean": self.mean, "rms": self.rms, "rms_total": self.rms_total,
             "min_x": self.min_x, "max_x": self.max_x, "stable": bool(self.stable),
             "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
             "contact": self.contact, "period": int(self.period),
             "floquet_converged": bool(self.floquet_converged), "graze_distance": float(self.graze_distance),
             "state_error": float(self.state_error), "harmonics": int(self.harmonics),
             "state_tol_met": None if self.state_tol_met is None else bool(self.state_tol_met)}
        if coefficients:
            d["coefficients"] = [float(c) for c in self.X]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "BranchPoint":
        mu = np.array([complex(a, b) for a, b in d["multipliers"]])
        return cls(d["omega"], np.array(d.get("coefficients", [])), d["mean"], d["rms"], d["rms_total"],
                   d["min_x"], d["max_x"], mu, d["stable"], d["contact"], d.get("period", 1),
                   d.get("floquet_converged", True), d.get("graze_distance", float("nan")),
                   d.get("state_error", float("nan")), d.get("harmonics", 0), d.get("state_tol_met"))


def _lazy_graze():
    """BranchPoint.graze_distance as a property over its slot: a callable stored there (the library's
    deferred computation) is called on first access and replaced by its value. Construction, comparison,
    repr, pickling and to_dict all read it through the property, so a point behaves as if the float
    were stored."""
    slot = BranchPoint.graze_distance   # the member descriptor of the slot

    def get(self):
        v = slot.__get__(self, BranchPoint)
        if callable(v):
            v = float(v())
            slot.__set__(self, v)
        return v

    # no docstring of its own: numpydoc would then link the class's Attributes entry to an undocumented member
    BranchPoint.graze_distance = property(get, slot.__set__)


_lazy_graze()


@dataclass(slots=True)
class Event:
    """A landmark located on a branch.

    Attributes
    ----------
    type : str
        One of ``fold``, ``period_doubling``, ``neimark_sacker``, ``contact_loss``,
        ``double_sided_impact``.
    omega : float
        Where it lies (dimensionless mesh frequency), located by bisection.
    index : int
        It lies between ``points[index]`` and ``points[index + 1]``.
    mean, rms, min_x : float
        Of the solution there.
    multipliers : ndarray of complex or None
        Floquet multipliers there.
    located : bool
        False if the bisection did not converge (``omega`` is then interpolated).
    detail : str
        Extra information in words.
    info : object or None
        In memory only (not serialised): the located solution (``frf.driver.PointInfo``), from which a
        period doubling is switched onto its period-2 branch; None when the event was not located.

    Examples
    --------
    >>> import hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 2.5)
    >>> sorted({e.type for e in br.events})
    ['contact_loss', 'double_sided_impact', 'fold', 'period_doubling']
    """

    type: str
    omega: float
    index: int                  # the event lies between points index and index + 1
    mean: float = float("nan")
    rms: float = float("nan")
    min_x: float = float("nan")
    multipliers: Any = None
    located: bool = True        # False if the bisection did not converge (omega is then interpolated)
    detail: str = ""
    info: Any = field(default=None, repr=False, compare=False)   # in memory: the located solution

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


@dataclass(slots=True)
class Branch:
    """A branch of periodic solutions over a frequency window, with its landmarks and what it covered.

    Returned by :func:`hbm_core.frequency_response`. The array properties (``omega``, ``rms``, ``mean``,
    ``stable``) run over the points in branch order (along the curve, which folds back: ``omega`` is not
    monotonic there).

    Attributes
    ----------
    params : Params
        The parameter set.
    solver : dict
        The settings: ``harmonics``, ``samples``, ``aft``, tolerances, the window (``omega_min``,
        ``omega_max``), ``period``, the version.
    points : list of BranchPoint
        The solutions in branch order.
    events : list of Event
        The located landmarks in branch order.
    success : bool
        True if the whole window was covered (nothing missed). It does not depend on the tolerance of the
        adaptive harmonics: see ``state_tol_met``.
    message : str
        What was covered, or what was not and why.
    stats : dict
        Work counters and ``segments`` (index ranges where the branch leaves the window and comes back).
    subbranches : list of Branch
        Period-2, -4, ... branches born at period doublings (``period_doubling_depth``).
    origin : dict or None
        For a sub-branch: where it was born.
    detached : list of Branch
        Detached period-one branches (isolas, high-amplitude branches not connected to this one), found by
        the search of :func:`hbm_core.frequency_response` (``search``).
    search : dict or None
        What the detached-branch search did (method, frequencies, seeds, budget, branches found).
    provenance : dict or None
        How the branch was made (``hbm_core.results.provenance``): the call and its settings, the
        versions, the git commit, the start time. Written into ``branch.json``.

    Examples
    --------
    >>> import hbm_core as hc
    >>> br = hc.frequency_response(hc.baseline(), 0.2, 2.5)
    >>> br.success, br.omega.shape == br.rms.shape == br.stable.shape
    (True, True)
    >>> bool(br.stable[0]), br.period
    (True, 1)
    >>> len(br.events_of("fold")) > 0          # backlash bends the resonance over: folds
    True
    """

    params: Params
    solver: dict
    points: list = field(default_factory=list)
    events: list = field(default_factory=list)
    success: bool = True
    message: str = ""
    stats: dict = field(default_factory=dict)
    subbranches: list = field(default_factory=list)   # period-2, -4, ... branches (period doubling)
    origin: dict = None                               # for a sub-branch: where it was born
    provenance: dict = None                           # how it was made (results.provenance)
    detached: list = field(default_factory=list)      # detached period-one branches (isolas)
    search: dict = None                               # what the detached-branch search did
    #: extra per-point columns (name with its unit -> one value per point), e.g. the SI columns of
    #: hbm_core.frf.nvh; written into each point of branch.json and as extra columns of branch.csv
    columns: dict = field(default_factory=dict)
    physical: dict = None                             # the SI gear pair and its scales, if known

    # -- arrays ---------------------------------------------------------------------------
    def array(self, name: str) -> np.ndarray:
        """One attribute of every point, in branch order.

        Parameters
        ----------
        name : str
            An attribute of :class:`BranchPoint`: ``omega``, ``mean``, ``rms``, ``rms_total``, ``min_x``,
            ``max_x``, ``stable``, ``period``, ``graze_distance``, ``multipliers`` (shape (n, 2)), ...

        Returns
        -------
        ndarray, shape (n,) or (n, ...)

        Raises
        ------
        ParameterError
            If ``name`` is not an attribute of BranchPoint.

        Examples
        --------
        >>> import hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> br.array("max_x").shape == br.omega.shape
        True
        """
        if not isinstance(name, str) or name not in BranchPoint.__dataclass_fields__:
            from ..common.errors import ParameterError
            raise ParameterError("name", name, "must be a field of BranchPoint: "
                                 + ", ".join(BranchPoint.__dataclass_fields__))
        return np.array([getattr(p, name) for p in self.points])

    @property
    def omega(self) -> np.ndarray:
        """Mesh frequency of every point (dimensionless, units of omega_n), in branch order."""
        return self.array("omega")

    @property
    def rms(self) -> np.ndarray:
        """RMS of x - mean of every point (half backlashes b)."""
        return self.array("rms")

    @property
    def mean(self) -> np.ndarray:
        """Mean of x of every point (half backlashes b)."""
        return self.array("mean")

    @property
    def stable(self) -> np.ndarray:
        """Floquet stability of every point (bool array)."""
        return self.array("stable").astype(bool)

    def events_of(self, kind: str) -> list:
        """The events of one type, in branch order.

        Parameters
        ----------
        kind : str
            One of ``fold``, ``period_doubling``, ``neimark_sacker``, ``contact_loss``,
            ``double_sided_impact``.

        Returns
        -------
        list of Event

        Raises
        ------
        ParameterError
            If ``kind`` is not an event type.

        Examples
        --------
        >>> import hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 2.5)
        >>> len(br.events_of("contact_loss")) >= 1
        True
        """
        if kind not in EVENT_TYPES:
            from ..common.errors import ParameterError
            raise ParameterError("kind", kind, f"must be one of {', '.join(EVENT_TYPES)}")
        return [e for e in self.events if e.type == kind]

    # -- I/O ------------------------------------------------------------------------------
    @property
    def state_tol_met(self) -> bool | None:
        """Whether every point of the branch, its sub-branches and its detached branches meets the run's
        ``state_tol`` (``BranchPoint.state_tol_met`` not False anywhere); None where no point was checked (no
        tolerance, or no stability). A separate verdict from ``success`` (coverage): a point left above the
        tolerance with R at its bound is reported (flagged, named in ``message``), not missed."""
        flags = [p.state_tol_met for b in self.all_branches() for p in b.points]
        if all(f is None for f in flags):
            return None
        return not any(f is False for f in flags)

    @property
    def period(self) -> int:
        """The period of the branch's solutions in mesh periods (1, 2, 4, ...)."""
        return int(self.solver.get("period", 1))

    def to_dict(self, coefficients: bool = True) -> dict:
        # wall times go with the provenance (they differ from run to run; the rest of the file does not)
        timings = {k: v for k, v in self.stats.items() if k.startswith("time_")}
        stats = {k: v for k, v in self.stats.items() if k not in timings}
        d = {"params": self.params.to_dict(), "solver": self.solver, "period": self.period,
             "success": self.success, "message": self.message, "stats": stats,
             "points": [p.to_dict(coefficients) for p in self.points],
             "events": [e.to_dict() for e in self.events]}
        for name, vals in self.columns.items():
            for q, v in zip(d["points"], vals):
                q[name] = float(v)
        if self.physical is not None:
            d["physical"] = self.physical
        if self.origin is not None:
            d["origin"] = self.origin
        if self.provenance is not None:
            d["provenance"] = dict(self.provenance)
            if timings:
                d["provenance"]["durations_s"] = timings
        if self.subbranches:
            d["subbranches"] = [{k: v for k, v in s.to_dict(coefficients).items() if k not in ("params", "physical")}
                                for s in self.subbranches]
        if self.detached:
            d["detached"] = [{k: v for k, v in s.to_dict(coefficients).items() if k not in ("params", "physical")}
                             for s in self.detached]
        if self.search is not None:
            d["search"] = _without_times(self.search)   # its wall times: in provenance.durations_s
            if self.provenance is not None:
                d["provenance"].setdefault("durations_s", {})["search"] = _times_of(self.search)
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
        br.provenance = d.get("provenance")
        br.subbranches = [cls.from_dict(s, p) for s in d.get("subbranches", [])]
        br.detached = [cls.from_dict(s, p) for s in d.get("detached", [])]
        br.search = d.get("search")
        return br

    def all_branches(self):
        """This branch, its period-n sub-branches and its detached branches.

        Returns
        -------
        list of Branch

        Examples
        --------
        >>> import hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> len(br.all_branches())
        1
        """
        return [self] + list(self.subbranches) + list(self.detached)

    def period_one_branches(self):
        """This branch and its detached branches: every period-one curve that was found.

        Returns
        -------
        list of Branch

        Examples
        --------
        >>> import hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> br.period_one_branches()[0] is br
        True
        """
        return [self] + list(self.detached)

    def to_json(self, path=None, coefficients: bool = True) -> str:
        """The branch as JSON (``branch.json``), written atomically to ``path`` if given.

        Parameters
        ----------
        path : str or path-like, optional
            File to write (temporary file + rename).
        coefficients : bool, optional
            Include every point's Fourier coefficients (needed by :func:`hbm_core.solutions_at` after
            :meth:`from_json`).

        Returns
        -------
        str
            The JSON text: ``params``, ``solver``, ``points``, ``events``, ``success``, ``message``,
            ``stats``, ``provenance``, and ``subbranches`` if any.

        Examples
        --------
        >>> import json, hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> d = json.loads(br.to_json())
        >>> sorted(d)[:4], d["provenance"]["hbm_core"]
        (['events', 'message', 'params', 'period'], '0.1.0')
        >>> hc.Branch.from_dict(d).omega.shape == br.omega.shape
        True
        """
        text = json.dumps(_jsonable(self.to_dict(coefficients)), indent=1, allow_nan=True)
        if path is not None:
            write_text(path, text)
        return text

    @classmethod
    def from_json(cls, path) -> "Branch":
        """Read a branch written by :meth:`to_json`.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        Branch

        Examples
        --------
        >>> import os, tempfile, hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> f = os.path.join(tempfile.mkdtemp(), "branch.json")
        >>> _ = br.to_json(f)
        >>> hc.Branch.from_json(f).points[0].omega == br.points[0].omega
        True
        """
        with open(path, encoding="utf-8") as fh:
            return cls.from_dict(json.load(fh))

    def to_csv(self, path=None) -> str:
        """The points as CSV (``branch.csv``), written atomically to ``path`` if given.

        One row per point of this branch (``branch`` 0) and of each period-n sub-branch (``branch`` k =
        the k-th entry of ``subbranches`` + ``detached`` in branch.json), with its ``period``; plain numbers. The
        columns are ``hbm_core.results.branch.CSV_COLUMNS``. With ``path``, the provenance goes into a sidecar
        ``<path>.provenance.json`` (so the CSV stays plain for csv, numpy and pandas readers). Every column
        but ``contact`` is a number: ``state_tol_met`` is 1, 0, or nan where nothing was checked (no
        tolerance, or no state error: stability off).

        Parameters
        ----------
        path : str or path-like, optional

        Returns
        -------
        str
            The CSV text.

        Examples
        --------
        >>> import hbm_core as hc
        >>> br = hc.frequency_response(hc.baseline(), 0.2, 0.3)
        >>> br.to_csv().splitlines()[0].split(",")[:4]
        ['index', 'omega', 'mean', 'rms']
        """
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
                            int(p.period), int(p.floquet_converged), f(p.graze_distance), f(p.state_error), int(p.harmonics),
                            _flag(p.state_tol_met), k]
                           + [f(c[i]) for c in cols])
        text = buf.getvalue()
        if path is not None:
            write_text(path, text)
            if self.provenance is not None:
                from .provenance import write_sidecar
                write_sidecar(path, self.provenance, self.inputs())
        return text

    def inputs(self) -> dict:
        """What the run started from, for the CSV's sidecar: the parameter set (TOML names) and, for a gear
        pair, ``physical`` (the SI gear pair's fields, its scales, the zero terms)."""
        from .provenance import inputs_of
        return inputs_of(self.params, self.physical)


@runtime_checkable
class PointRecord(Protocol):
    """Extra columns recorded for every point of a branch, as part of its run (the record hook; in
    BifurcationKit ``record_from_solution``). ``frequency_response(..., record=rec)`` calls it on the
    finished branch and on each of its sub-branches and detached branches (:func:`record_points`).

    Methods
    -------
    columns(branch) -> dict of str to ndarray
        Column name (with its unit, e.g. ``dte_rms_um``) -> one value per point of ``branch.points``,
        float arrays of that length; the same names for every branch. Computed over the whole branch at
        once (vectorised: the SI columns of a 300-point branch take ~0.1 s).
    settings() -> dict
        JSON: everything that, with the branch's ``physical``, rebuilds the record (``kind`` names it);
        written into the provenance's settings as ``record``.
    physical() -> dict or None
        What the branch keeps beside the columns as :attr:`Branch.physical` (the SI gear pair, its
        scales and zero terms), or None.
    """

    def columns(self, branch: "Branch") -> dict:
        ...

    def settings(self) -> dict:
        ...

    def physical(self) -> dict | None:
        ...


def record_points(branch: Branch, record: PointRecord) -> Branch:
    """Fill ``columns`` of ``branch`` and of its sub- and detached branches from ``record``, ``physical`` from
    ``record.physical()``, and put ``record.settings()`` into the provenance's settings (if the branch has a
    provenance); returns the branch."""
    for b in branch.all_branches():
        b.columns = record.columns(b)
    branch.physical = record.physical()
    if branch.provenance is not None:
        branch.provenance["settings"]["record"] = record.settings()
    return branch


def _without_times(o):
    """``o`` without its wall-clock entries (keys ``time_*``), at any depth."""
    if isinstance(o, dict):
        return {k: _without_times(v) for k, v in o.items() if not str(k).startswith("time_")}
    if isinstance(o, list):
        return [_without_times(v) for v in o]
    return o


def _times_of(o):
    """Only the wall-clock entries of ``o`` (keys ``time_*``), keeping the structure that holds them."""
    if isinstance(o, dict):
        out = {k: v for k, v in o.items() if str(k).startswith("time_")}
        out.update({k: t for k, t in ((k, _times_of(v)) for k, v in o.items() if not str(k).startswith("time_"))
                    if t not in (None, {}, [])})
        return out
    if isinstance(o, list):
        t = [_times_of(v) for v in o]
        return t if any(t) else None
    return None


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
