"""The peers' problem solved by pyHarm-os (PyPI ``pyharm-os``): the worker that bench_peers.py runs in its
throwaway venv (it needs pyHarm, not hbm_core). Taken from the steering's reference input
(../shared/peers/pyharm_backlash.py), with a line protocol so that its runs interleave with hbm-core's.

Problem (1 DOF, clearance 1 on each side, unit stiffness outside it):
    x'' + 2 zeta x' + f(x) = F0 + A omega^2 cos(omega t),
    f(x) = x - 1 (x > 1), 0 (|x| <= 1), x + 1 (x < -1),
    zeta = 0.05, F0 = 0.1, A = 0.02, omega from 0.3 to 2.0, NH harmonics.
pyHarm settings: arc-length corrector, tangent predictor, acceptance step sizer, scipy root solver,
ds0 0.01, ds_max 0.02, nti = 16 NH time samples. pyHarm computes no stability.

Protocol: one line ``NH`` on stdin -> one JSON line on stdout: {"nh", "cpu", "wall", "omega", "rms"}
(process CPU and wall time of one run; the accepted points). An empty line ends it.
"""
import json
import logging
import sys
import time

import numpy as np
import pyHarm

ZETA, F0, A = 0.05, 0.1, 0.02
WMIN, WMAX = 0.3, 2.0


def make_input(nh, ds_max=0.02):
    return {
        "analysis": {"FRF": {"study": "frf", "puls_inf": WMIN, "puls_sup": WMAX, "ds0": 0.01,
                             "ds_min": 1e-8, "ds_max": ds_max, "sign_ds": 1, "verbose": False,
                             "stepsizer": "acceptance", "predictor": "tangent", "corrector": "arc_length",
                             "preconditioner": "nopreconditioner", "stopper": "bounds", "solver": "scipyroot"}},
        "system": {"type": "Base", "nh": nh, "nti": 16 * nh},
        "substructures": {"sub1": {"matrix": {"M": np.array([[1.0]]), "K": np.array([[0.0]]),
                                              "C": np.array([[2 * ZETA]])}, "ndofs": 1}},
        "connectors": {
            "mean": {"type": "GOForcing", "connect": {"sub1": [0]}, "dirs": [0], "dto": 0, "ho": 0, "amp": F0},
            # dto = 2: force = omega^2 * (second derivative of amp cos) -> amp = -A gives +A omega^2 cos(omega t)
            "te": {"type": "GOForcing", "connect": {"sub1": [0]}, "dirs": [0], "dto": 2, "ho": 1, "amp": -A},
            "backlash": {"type": "PenaltyBilateralGap", "connect": {"sub1": [0]}, "dirs": [0], "g": 1.0, "k": 1.0},
        },
    }


def run(nh):
    c, t = time.process_time(), time.perf_counter()
    m = pyHarm.Maestro(make_input(nh))
    x0 = np.zeros(2 * nh + 1)
    x0[0] = 1.0 + F0
    m.operate(x0)
    cpu, wall = time.process_time() - c, time.perf_counter() - t
    acc = [s for s in m.nls["FRF"].SolList if s.flag_accepted]
    w = np.array([s.x[-1] for s in acc])
    rms = np.sqrt(0.5 * np.sum(np.array([s.x[1:-1] for s in acc]) ** 2, axis=1))   # Parseval, mean excluded
    return cpu, wall, w, rms


if __name__ == "__main__":
    logging.disable(logging.CRITICAL)
    out, sys.stdout = sys.stdout, sys.stderr   # whatever pyHarm prints goes to stderr, not into the protocol
    for line in sys.stdin:
        if not line.strip():
            break
        nh = int(line)
        cpu, wall, w, rms = run(nh)
        out.write(json.dumps({"nh": nh, "cpu": cpu, "wall": wall, "omega": w.tolist(), "rms": rms.tolist()}) + "\n")
        out.flush()
