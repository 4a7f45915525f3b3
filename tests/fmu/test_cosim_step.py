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


def test_the_native_flange_step_and_getter_are_the_flange_models_bit_for_bit():
    """coupling = flanges: the compiled entry points the binary calls (cosim.flange_step_core, flange_output_core,
    through their C addresses) against FlangeCoSim.step, which advances the library's TwoFlanges in Python, and
    TwoFlanges.shafts: the same state and shaft angles and speeds bit for bit, through a pinion and a gear
    torque step; a step the torques would turn backwards, and a NaN torque, are refused with the state
    unchanged."""
    import ctypes
    import math
    from fmu_src import cosim
    from hbm_core.model.physical import gear_pair_preset
    from hbm_core.timedomain.flanges import FlangeScales
    fns = cosim.native_flange_functions()
    if fns is None:
        import pytest
        pytest.skip("no numba: no native entry points")
    gp = gear_pair_preset("truck-axle")
    conv, d = gp.dimensionless(), gp.to_dict()
    fs = FlangeScales.of({k: d[k] for k in ("b", "lambda_pd1", "lambda_gd1", "z_p", "I_p", "I_g")}, conv.scales)
    w = 3000 * 2 * math.pi / 60
    sims = []
    for _ in range(2):
        inp = np.array([0.0, 0.0, 0.0, gp.T_p, 0.0, gp.T_p * fs.n])
        s = cosim.FlangeCoSim(conv.params, conv.scales, fs, inputs=inp, torque_slots=(3, 5))
        s.start(0.0, w, gp.T_p, "rest")
        sims.append((s, inp))
    (a, ia), (b, ib) = sims
    step = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_double, ctypes.c_double)(fns[0])
    get = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint32), ctypes.c_int64,
                           ctypes.POINTER(ctypes.c_double))(fns[1])
    kinds = np.array([*cosim.FLANGE_KINDS, cosim.X, cosim.TORQUE_P], dtype=np.int64)   # value reference i: kinds[i]
    table, keep = b.native_context(kinds)
    vr, out = (ctypes.c_uint32 * 6)(*range(6)), (ctypes.c_double * 6)()
    h, t = 2 * math.pi / (w * gp.z_p) / 50, 0.0
    for k in range(300):
        if k == 100:
            ia[5] = ib[5] = 1500.0          # the load drops: the shafts accelerate
        if k == 200:
            ia[3] = ib[3] = 900.0
        assert a.step(t, h)[0] and step(table.ctypes.data, t, h) >= 0
        t += h
    assert np.array_equal(a.integ.y, b.integ.y) and np.array_equal(a.st, b.st)
    assert get(table.ctypes.data, vr, 6, out) == 0
    shafts = list(a._pull().shafts())
    assert list(out)[:4] == shafts == [a.output(q) for q in cosim.FLANGE_KINDS]
    assert list(out)[4:] == [a.integ.y[0], a.output(cosim.TORQUE_P)]
    assert shafts[1] > 1.05 * w               # the pinion sped up (by 10 %)
    st, y = b.st.copy(), b.integ.y.copy()
    for value, code in ((1e7, cosim.NEG_FREQ), (float("nan"), cosim.BAD_INPUT)):
        ib[5] = value
        assert step(table.ctypes.data, t, h) == code
        assert np.array_equal(b.st, st) and np.array_equal(b.integ.y, y)
