"""The ``hbm-core`` command: the parser and exit codes (``app``), one module per command, and the
shared parts (parameter options, the output folder and its lock, progress, signals, CSV writing).

Imports: anything in hbm_core, and ``fmu_src`` (build-fmu, run); nothing imports it.
"""

from .app import main  # noqa: F401  (the console script hbm_core.cli:main)
