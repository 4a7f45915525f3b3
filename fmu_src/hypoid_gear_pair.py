"""HypoidGearPair: a Co-Simulation FMU (FMI 2.0) of Eq. (31a).

The implementation is fmu_src.slave.GearPairSlave (written against pythonfmu's Fmi2Slave, which
also generates the model description from it); the FMU's binary (fmu_src/binding.c and its Python
half fmu_src/runtime.py) imports this script once per process and instantiates the class below.
"""

from fmu_src.slave import SERIES_HARMONICS, UNITS, GearPairSlave, series_names  # noqa: F401


class HypoidGearPair(GearPairSlave):
    """Nonlinear hypoid/spiral bevel gear pair, Eq. (31a) (see fmu_src.slave.GearPairSlave)."""
