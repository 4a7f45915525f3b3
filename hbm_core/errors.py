"""The one exception type hbm_core raises for bad input."""


class ParameterError(ValueError):
    """A parameter (model, solver or file) is invalid.

    ``name`` is the parameter, ``value`` what was given, ``valid`` the valid
    range in words. ``str(err)`` is a single line naming all three.
    """

    def __init__(self, name, value, valid):
        self.name = str(name)
        self.value = value
        self.valid = str(valid)
        super().__init__(f"{self.name} = {value!r} is invalid: {self.valid}")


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
