"""Rebuild a frequency response from its CSV's sidecar alone (``branch.csv.provenance.json``).

The sidecar holds the parameter set and, for a gear pair, its SI fields (``inputs``), the call's settings
and the record's (``provenance.settings``): that is the whole run, with no file or command line to find
again. The rebuilt branch's CSV is the original byte for byte (a CSV holds no time stamp; the sidecar's
``started`` and ``durations_s`` are the only entries that differ, results.provenance.VOLATILE).
"""

from __future__ import annotations

import json
import os

from ..analysis.continuation import ContinuationSettings
from ..common.errors import ParameterError
from ..model.params import from_dict
from ..results.branch import Branch
from .nvh import SIColumns
from .response import frequency_response

#: the record hooks a sidecar can name (``provenance.settings.record.kind``)
RECORDS = {SIColumns.KIND: SIColumns}


def rerun(sidecar, out=None, progress=None) -> Branch:
    """The frequency response that ``sidecar`` records, computed again (and written to ``out``).

    Parameters
    ----------
    sidecar : str or path-like
        A ``branch.csv.provenance.json`` written by ``Branch.to_csv`` (``hbm-core frf``, ``hbm-core run``,
        a study's CSV, or the API).
    out : str or path-like, optional
        A folder: ``branch.csv`` (with its sidecar) and ``branch.json`` are written there.
    progress : callable, optional
        As for :func:`hbm_core.frequency_response`.

    Returns
    -------
    Branch

    Raises
    ------
    ParameterError
        If the file is not the sidecar of a frequency response, or lacks its inputs (written by a version
        before the sidecar held them).
    """
    with open(sidecar, encoding="utf-8") as fh:
        doc = json.load(fh)
    rec = doc.get("provenance") or {}
    if not str(rec.get("call", "")).startswith("frequency_response("):
        raise ParameterError("sidecar", os.fspath(sidecar), "is not the sidecar of a frequency response "
                                                            "(its provenance records no frequency_response call)")
    if "inputs" not in doc:
        raise ParameterError("sidecar", os.fspath(sidecar), "holds no inputs (the parameter set): written by an "
                                                            "older hbm-core")
    inputs, s = doc["inputs"], rec["settings"]
    record = None
    if "record" in s:
        kind = s["record"].get("kind")
        if kind not in RECORDS:
            raise ParameterError("record.kind", kind, f"must be one of {', '.join(RECORDS)}")
        record = RECORDS[kind].from_settings(s["record"], inputs["physical"])
    br = frequency_response(from_dict(inputs["params"]), s["omega_min"], s["omega_max"], harmonics=s["harmonics"],
                            n_samples=s["samples"], aft=s["aft"], direction=s["direction"],
                            settings=ContinuationSettings(**s["continuation"]), events=s["events"],
                            stability=s["stability"], period_doubling_depth=s["period_doubling_depth"],
                            progress=progress, search=s["search"], record=record,
                            state_tol=s.get("state_tol"))   # absent: written before adaptive harmonics, fixed R
    if out is not None:
        os.makedirs(out, exist_ok=True)
        br.to_json(os.path.join(out, "branch.json"))
        br.to_csv(os.path.join(out, "branch.csv"))
    return br
