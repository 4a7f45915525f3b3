"""The co-simulation step (fmu_src/cosim.py): an integrator failure inside a step is reported and the state
rolled back to the step's start."""

from __future__ import annotations

import numpy as np

import hbm_core as hc


def test_integrator_failure_in_a_step_is_reported_and_rolled_back():
    from fmu_src.cosim import GearPairCoSim
    sim = GearPairCoSim(hc.baseline(), max_steps_per_step=3)
    # a state off balance (at the balance x'' = 0, and the integrator's first step guess is tiny)
    sim.start(0.0, 0.7, 0.1, "state", x0=1.175, v0=0.0)
    assert sim.step(0.0, 0.01, 0.7, 0.1)[0]
    before = (sim.integ.t, sim.integ.y.copy())
    ok, msg, _ = sim.step(0.01, 50.0, 0.7, 0.1)       # needs far more than 3 RK steps
    assert not ok and "maximum number of steps" in msg
    assert sim.integ.t == before[0] and np.array_equal(sim.integ.y, before[1])
    assert sim.step(0.01, 0.01, 0.7, 0.1)[0]          # still usable
