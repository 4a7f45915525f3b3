"""How a result was made, for every result file: the one place that gathers it.

A provenance record (a dict, written as the ``provenance`` key of every JSON result and as a sidecar
``<file>.provenance.json`` beside every CSV, so the CSV stays plain for csv, numpy and pandas readers) holds:

* ``hbm_core``: the version, and ``git_commit`` when run from a checkout (``git rev-parse HEAD`` with a
  timeout; omitted when there is no git or no checkout);
* ``python``, ``numpy``, ``scipy``, ``numba``, ``fmpy``: the versions (from the installed distributions'
  metadata, read once per process; nothing is imported; a missing one is omitted);
* ``command``: the command line (``hbm-core ...``) when run from the CLI, and ``call``: the API call with
  its arguments;
* in a CSV's sidecar, beside the record, ``inputs``: the parameter set and the gear pair's content (not
  only the command line's path to a file);
* ``settings``: every setting of the run (solver, tolerances, sweep and bifurcation settings);
* ``started``: the start time (UTC, ISO 8601) and ``durations_s``: wall times, the only entries that
  differ between two runs with the same inputs (tests/unit/results/test_provenance.py).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from datetime import datetime, timezone
from importlib import metadata

from ..common.atomic import write_text

#: the keys that differ between two runs with the same inputs (a test drops them and compares bytes)
VOLATILE = ("started", "durations_s")
_DISTRIBUTIONS = ("numpy", "scipy", "numba", "fmpy")
_command: list | None = None   # set by the CLI for the duration of a command
_commit_cache: dict = {}
_versions_cache: dict = {}   # the distributions' versions, read once per process (reading four
                             # metadata files on every call cost 3-10 % of a frequency response)


def set_command(argv) -> None:
    """Record the command line of the running CLI command (``None`` clears it)."""
    global _command
    _command = None if argv is None else ["hbm-core", *[str(a) for a in argv]]


def now() -> str:
    """The current time, UTC, ISO 8601 to the second."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


def _show(v) -> str:
    if type(v).__name__ == "Params":
        return "Params(...)"   # the parameter set is written in full beside the provenance
    if callable(v) and not isinstance(v, type):
        return getattr(v, "__name__", "<function>")
    text = repr(v.item() if hasattr(v, "item") and getattr(v, "ndim", None) == 0 else v)
    return text if len(text) <= 200 else text[:190] + "...)"


def call_of(name: str, arguments: dict) -> dict:
    """``{"call": "name(a=1, ...)", "started": now()}``, from a function's ``locals()`` at its start."""
    args = ", ".join(f"{k}={_show(v)}" for k, v in arguments.items() if not k.startswith("_"))
    return {"call": f"{name}({args})", "started": now()}


def git_commit() -> str | None:
    """The commit of the checkout hbm_core runs from, or None (installed copy, no git, or a timeout)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if root not in _commit_cache:
        commit = None
        if os.path.exists(os.path.join(root, ".git")):
            try:
                r = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True, text=True,
                                   timeout=5)
                if r.returncode == 0 and r.stdout.strip():
                    commit = r.stdout.strip()
            except (OSError, subprocess.SubprocessError):
                commit = None
        _commit_cache[root] = commit
    return _commit_cache[root]


def versions() -> dict:
    """hbm_core's version (and git commit), Python's and those of numpy, scipy, numba, fmpy."""
    from .. import __version__
    out = {"hbm_core": __version__}
    commit = git_commit()
    if commit:
        out["git_commit"] = commit
    out["python"] = platform.python_version()
    if not _versions_cache:
        for dist in _DISTRIBUTIONS:
            try:
                _versions_cache[dist] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                _versions_cache[dist] = None
    out.update((k, v) for k, v in _versions_cache.items() if v is not None)
    return out


def collect(call: dict | None, settings: dict, durations: dict | None = None) -> dict:
    """A provenance record: the versions, the command line (from the CLI), the call, its settings.

    Parameters
    ----------
    call : dict or None
        From :func:`call_of` (``call`` and ``started``).
    settings : dict
        Every setting of the run (JSON-serialisable).
    durations : dict, optional
        Wall times in seconds.
    """
    rec = versions()
    if _command is not None:
        rec["command"] = list(_command)
    call = call or {}
    if "call" in call:
        rec["call"] = call["call"]
    rec["settings"] = _plain(settings)
    rec["started"] = call.get("started", now())
    if durations:
        rec["durations_s"] = {k: float(v) for k, v in durations.items()}
    return rec


def cli_settings(args, **library) -> dict:
    """Every option of a CLI command (its argparse namespace, without the handler) and ``library``: the
    settings the command leaves at the library's defaults (tolerances, ...)."""
    out = {k: v for k, v in sorted(vars(args).items()) if k != "func" and not callable(v)}
    out.update(library)
    return _plain(out)


def defaults_of(fn) -> dict:
    """The keyword defaults of a function (the settings a caller did not change)."""
    import inspect
    return {k: p.default for k, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty and p.default is not None and not callable(p.default)}


def stable_part(record: dict) -> dict:
    """The record without the entries that change from run to run (:data:`VOLATILE`)."""
    return {k: v for k, v in record.items() if k not in VOLATILE}


def sidecar_path(path) -> str:
    return os.fspath(path) + ".provenance.json"


def inputs_of(params, physical: dict | None = None) -> dict:
    """What a run started from, for a CSV's sidecar: the parameter set (TOML names) and, for a gear pair,
    ``physical`` (its SI fields, scales and zero terms)."""
    d = {"params": params.to_dict()}
    if physical is not None:
        d["physical"] = physical
    return d


def write_sidecar(path, record: dict, inputs: dict | None = None) -> None:
    """Write ``<path>.provenance.json`` (atomically) for the file ``path``: ``file`` (its name), ``inputs``
    (what the run started from: the parameter set, the gear pair's content; given by the writer) and the
    ``provenance`` record."""
    doc = {"file": os.path.basename(os.fspath(path))}
    if inputs is not None:
        doc["inputs"] = inputs
    doc["provenance"] = record
    write_text(sidecar_path(path), json.dumps(_plain(doc), indent=1) + "\n")


def markdown(record: dict) -> str:
    """The record as a Markdown section (for summary.md)."""
    lines = ["## Provenance", ""]
    for k, v in record.items():
        if isinstance(v, dict):
            v = ", ".join(f"{a} = {b}" for a, b in v.items())
        elif isinstance(v, list):
            v = " ".join(str(a) for a in v)
        lines.append(f"- {k}: {v}")
    return "\n".join(lines) + "\n"


def _plain(o):
    """JSON-ready: numpy scalars and arrays as Python numbers and lists, tuples as lists."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if hasattr(o, "tolist"):
        return _plain(o.tolist())
    return o


def elapsed(t0: float) -> float:
    return time.perf_counter() - t0

