"""CSV writing: plain numbers, integers as integers."""

from __future__ import annotations


def _csv_value(v) -> str:
    """A plain number (numpy 2's repr of its scalars is np.float64(...)), an integer without '.0', or text."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(int(v))
    if hasattr(v, "dtype") and v.dtype.kind in "iub" or isinstance(v, int):
        return str(int(v))
    return repr(float(v))


def _records_csv(res, integers=()) -> str:
    """A structured array of FMU results as CSV: integer variables as integers, reals as plain numbers."""
    cols = res.dtype.names
    rows = [",".join(cols)]
    for r in res:
        rows.append(",".join(str(int(r[c])) if c in integers else repr(float(r[c])) for c in cols))
    return "\n".join(rows) + "\n"
