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
