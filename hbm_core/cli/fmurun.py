"""Running an FMU through fmpy for the command line: inputs checked, the FMU's error log captured.

:func:`simulate` returns ``(result, failure)``: the samples recorded (also those before a failure:
nothing is lost) and None, or a one-line reason that names what the FMU logged. fmpy alone says
nothing of an FMU's errors unless debug logging is on, raises on an Error status, and retries a
discarded step for ever when the FMU does not ask to terminate; here each of these ends the run
with the FMU's own message.
"""

from __future__ import annotations

import csv
import math
import os
import zipfile

import numpy as np

from ..common import checks
from ..common.errors import ParameterError

_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def model_description(path):
    """fmpy's model description of the FMU at ``path``; ParameterError if it is not a readable FMU."""
    if not os.path.isfile(path):
        raise ParameterError("FMU", path, "must be an existing .fmu file")
    if not zipfile.is_zipfile(path):
        raise ParameterError("FMU", path, "is not an FMU (an FMU is a zip archive with a modelDescription.xml)")
    from fmpy import read_model_description
    try:
        return read_model_description(path)
    except Exception as exc:  # fmpy raises several types for a broken archive or XML
        raise ParameterError("FMU", path, f"has no readable modelDescription.xml ({exc})") from None


def _enum_items(md, var):
    for t in getattr(md, "typeDefinitions", []) or []:
        if var.declaredType is not None and t.name == var.declaredType.name:
            return {it.name: int(it.value) for it in t.items}
    return {}


def item_name(md, name, start=None):
    """The item name of Enumeration variable ``name`` at its start value (``start`` overrides the FMU's
    declared start), or None if the FMU has no such Enumeration."""
    var = next((v for v in md.modelVariables if v.name == name), None)
    if var is None or var.type != "Enumeration":
        return None
    value = (start or {}).get(name, var.start)
    by_value = {v: k for k, v in _enum_items(md, var).items()}
    try:
        return by_value.get(int(value))
    except (TypeError, ValueError):
        return None


def start_values(md, items) -> dict:
    """``NAME=VALUE`` strings -> {name: value of the variable's type}; ParameterError naming a bad one."""
    names = {v.name: v for v in md.modelVariables}
    out = {}
    for it in items:
        if "=" not in it:
            raise ParameterError("--start", it, "must be NAME=VALUE")
        k, _, text = it.partition("=")
        k, text = k.strip(), text.strip()
        if k not in names:
            raise ParameterError("--start", k, "is not a variable of the FMU"
                                 + checks.did_you_mean(k, [n for n, v in names.items()
                                                           if v.causality in ("parameter", "input")]))
        var = names[k]
        # FMI 2.0: only parameters and inputs take a start value from the importer (fmpy raises otherwise)
        if var.causality not in ("parameter", "input") or var.variability == "constant":
            kind = ("a calculated parameter" if var.causality == "calculatedParameter" else
                    f"an {var.causality}" if var.causality in ("output", "input", "independent") else
                    f"a {var.causality} variable" if var.variability != "constant" else "a constant")
            raise ParameterError("--start", k, f"is {kind} of the FMU and takes no start value "
                                               "(only parameters and inputs do)")
        try:
            if var.type == "Real":
                out[k] = checks.real(k, float(text), finite=False)
            elif var.type == "Integer":
                out[k] = checks.integer(k, int(text), -2**31, 2**31 - 1)
            elif var.type == "Enumeration":
                items_ = _enum_items(md, var)
                out[k] = items_[text] if text in items_ else checks.integer(k, int(text), -2**31, 2**31 - 1)
            elif var.type == "Boolean":
                low = text.lower()
                if low not in ("true", "false", "1", "0"):
                    raise ValueError
                out[k] = low in ("true", "1")
            else:
                out[k] = text
        except (ValueError, OverflowError):
            kinds = {"Real": "a number", "Integer": "an integer", "Boolean": "true or false",
                     "Enumeration": "one of " + ", ".join(_enum_items(md, var)) + " (or its integer value)"}
            raise ParameterError(f"--start {k}", text, f"must be {kinds.get(var.type, 'a value')}") from None
    return out


def read_input(path, md):
    """An input CSV: a header 'time,<FMU inputs>', then rows of numbers (NaN allowed: the FMU judges it)."""
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    try:
        st = os.stat(path)
        if not os.path.isfile(path):
            raise ParameterError("--input", path, "must be a regular file")
        if st.st_size > 64 * checks.MAX_CONFIG_BYTES:
            raise ParameterError("--input", path, f"must be at most {64 * checks.MAX_CONFIG_BYTES} bytes")
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise ParameterError("--input", path, f"must be a readable file ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ParameterError("--input", path, f"is not a CSV text file ({exc})") from None
    if len(rows) < 2:
        raise ParameterError("--input", path, "must have a header 'time,<input>,...' and at least one row")
    head = [h.strip() for h in rows[0]]
    bad = [h for h in head[1:] if h not in inputs]
    if head[0] != "time" or bad or len(head) < 2:
        raise ParameterError("--input", path, "must be a CSV whose header is 'time' and FMU inputs "
                             f"({', '.join(sorted(inputs))})" + (f"; not inputs: {', '.join(bad)}" if bad else ""))
    data = []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(head):
            raise ParameterError("--input", path, f"line {i} has {len(r)} values, the header {len(head)}")
        try:
            data.append(tuple(float(c) for c in r))
        except ValueError:
            raise ParameterError("--input", path, f"line {i} holds a value that is not a number") from None
    t = np.array([d[0] for d in data])
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ParameterError("--input", path, "its time column must be finite and non-decreasing")
    return np.array(data, dtype=[(h, "f8") for h in head])


def check_times(stop_time, step):
    stop_time = checks.real("--stop-time", stop_time, 0.0, lo_open=True)
    step = checks.real("--step", step, 0.0, lo_open=True)
    if stop_time / step > checks.MAX_OUTPUT_SAMPLES:
        raise ParameterError("--stop-time/--step", (stop_time, step),
                             f"would record {math.ceil(stop_time / step)} samples; at most "
                             f"{checks.MAX_OUTPUT_SAMPLES} (use a larger --step)")
    return stop_time, step


def simulate(path, start=None, stop_time=100.0, step=0.05, output=None, input=None, progress=None):
    """Run the FMU with fmpy; returns (result, failure: None or a one-line reason)."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException
    errors = []

    def logger(env, instance, status, category, message):
        if status >= 1:  # warnings and worse; the FMU may log an error before the status that reports it
            text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
            errors.append((_STATUS[status] if 0 <= status < len(_STATUS) else str(status), text.strip()))

    last = [None]
    recorded = []

    def step_finished(t, recorder):
        recorded[:] = [recorder]
        if last[0] is not None and t <= last[0]:
            return False  # the FMU discarded the step and did not ask to terminate: fmpy would retry forever
        last[0] = t
        if progress:
            progress(t)
        return True

    def reason(default):
        msgs = [m for s, m in errors if s in ("Error", "Fatal", "Discard")] or [m for _, m in errors]
        return (msgs[-1].splitlines()[0] if msgs else default)

    start = dict(start or {})
    if any(isinstance(v, str) for v in start.values()):  # fmpy sets an Enumeration by its value: init="hbm" -> 3
        md = model_description(path)
        names = [v.name for v in md.modelVariables if v.type == "Enumeration" and isinstance(start.get(v.name), str)]
        start.update(start_values(md, [f"{n}={start[n]}" for n in names]))
    try:
        res = simulate_fmu(path, start_values=start, input=input, stop_time=stop_time,
                           output_interval=step, step_size=step, output=output, logger=logger,
                           debug_logging=True, step_finished=step_finished)
    except FMICallException as exc:
        res = recorded[0].result() if recorded else None
        return res, f"{exc} ({reason('the FMU logged no reason')})"
    if len(res) and res["time"][-1] < stop_time - 1e-9 * max(1.0, stop_time):
        return res, (f"the FMU stopped at t = {res['time'][-1]:.6g} of {stop_time:g}: "
                     f"{reason('no reason logged')}")
    return res, None
