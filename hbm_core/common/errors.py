"""The one exception type hbm_core raises for bad input."""


class ParameterError(ValueError):
    """A parameter (model, solver or file) is invalid: the one exception for bad input.

    A subclass of ValueError. ``str(err)`` is a single line naming the parameter, the value given and
    the valid range.

    Parameters
    ----------
    name : str
        The parameter (``err.name``).
    value : object
        What was given (``err.value``).
    valid : str
        The valid range in words (``err.valid``).

    Examples
    --------
    >>> import hbm_core as hc
    >>> try:
    ...     hc.baseline().replace(zeta=-1)
    ... except hc.ParameterError as err:
    ...     print(err.name, "|", err)
    zeta | zeta = -1 is invalid: must be >= 0
    """

    def __init__(self, name, value, valid):
        self.name = str(name)
        self.value = value
        self.valid = str(valid)
        super().__init__(f"{self.name} = {show_value(value)} is invalid: {self.valid}")

    def __reduce__(self):
        # pickled with its three arguments: a process pool or Dask worker sends it back to the caller (the
        # default, from the message alone, failed to unpickle there and broke the whole pool)
        return (type(self), (self.name, self.value, self.valid))


ParameterError.__module__ = "hbm_core"   # its public name (tracebacks, docs): hbm_core.ParameterError


def show_value(value, limit: int = 120) -> str:
    """repr of the value as a user wrote it: plain numbers (numpy 2 prints np.float64(...)), at most
    ``limit`` characters (a 5000-digit input is not echoed back whole)."""
    try:
        return _show(value, limit)
    except RecursionError:  # a list or table nested thousands deep (a hostile TOML file)
        return f"<a {type(value).__name__} nested too deeply to show>"


def _show(value, limit: int) -> str:
    if hasattr(value, "item") and getattr(value, "ndim", None) == 0:  # numpy scalar
        value = value.item()
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        if value.bit_length() < 14000:  # below Python's 4300-digit limit on int -> str
            return f"<an integer of {len(str(abs(value)))} digits>"
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    elif isinstance(value, (tuple, list)):
        text = ", ".join(_show(v, limit) for v in value)
        text = f"({text})" if isinstance(value, tuple) else f"[{text}]"
        return text if len(text) <= limit else text[: limit - 5] + " ...]"
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 30]}... ({len(text)} characters)"


def is_interrupt(exc: BaseException) -> bool:
    """True for a KeyboardInterrupt, also when numba reports it as a SystemError.

    Compiled functions call back into Python to box their returned arrays (numba's
    ``_numba_unpickle``); a Ctrl-C that lands there surfaces as "SystemError: ... returned a result
    with an exception set", with the KeyboardInterrupt as its cause.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
