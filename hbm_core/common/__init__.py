"""Foundation of hbm-core: what every layer may use, and which imports nothing of hbm-core.

* ``errors``: ParameterError (bad input, naming the parameter and its range) and interrupt detection;
* ``checks``: the scalar rules and the limits (harmonics, samples, periods, file sizes), each with its reason;
* ``atomic``: atomic file writes with the umask's modes;
* ``jit``: the numba shim (``jit``, ``HAVE_NUMBA``, the first-run compile watch).

Imports: the standard library, numpy and numba only.
"""
