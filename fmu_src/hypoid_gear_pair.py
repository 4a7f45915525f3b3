"""HypoidGearPair: a Co-Simulation FMU (FMI 2.0, pythonfmu) of Eq. (31a).

The implementation is hbm_core.fmu_slave.GearPairSlave. This script is short on
purpose: for every instance, pythonfmu 0.7's binary (findClass) compiles and runs
this file's source again and keeps the result (it leaks the MRO lists of the
classes it finds), so its size is memory per instance (~61 KB when the whole
slave lived here; see docs/reliability.md).

Keep exactly one method below. The same findClass releases a reference to this
module's globals that it never took; every function the re-run creates holds
one, so one method balances it. A class without a method frees the module's
namespace at the first instance and breaks the second (measured).
"""

from hbm_core.fmu_slave import SERIES_HARMONICS, UNITS, GearPairSlave, series_names  # noqa: F401


class HypoidGearPair(GearPairSlave):
    """Nonlinear hypoid/spiral bevel gear pair, Eq. (31a) (see hbm_core.fmu_slave.GearPairSlave)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
