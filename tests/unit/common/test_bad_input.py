"""Bad input to the library raises hbm_core.ParameterError naming the parameter and its valid range."""

import math

import numpy as np
import pytest

import hbm_core as hc
from hbm_core import ParameterError
from hbm_core.analysis.continuation import ContinuationSettings
from hbm_core.hbm.problem import HBMProblem
from hbm_core.timedomain.sweeps import sweep
from hbm_core.timedomain.integrator import Integrator, Profile


@pytest.mark.parametrize("kw,name", [
    ({"R": 0}, "R"), ({"R": -3}, "R"), ({"R": 2.5}, "R"), ({"R": 4, "n_samples": 8}, "n_samples"),
    ({"R": 4, "n_samples": 6}, "n_samples"), ({"aft": "fft"}, "aft"),
])
def test_hbm_settings(kw, name):
    with pytest.raises(ParameterError) as ei:
        HBMProblem(hc.baseline(), **kw)
    assert ei.value.name.startswith(name)
    assert ei.value.valid


@pytest.mark.parametrize("wmin,wmax", [(0.0, 1.0), (-1.0, 1.0), (1.0, 1.0), (2.0, 1.0), (math.nan, 1.0),
                                       (0.2, math.inf), ("a", 1.0)])
def test_frequency_range(wmin, wmax):
    with pytest.raises(ParameterError) as ei:
        hc.frequency_response(hc.baseline(), wmin, wmax)
    assert "omega" in ei.value.name


def test_continuation_settings():
    with pytest.raises(ParameterError):
        ContinuationSettings(ds=-1)
    with pytest.raises(ParameterError):
        ContinuationSettings(max_steps=0)
    with pytest.raises(ParameterError):
        ContinuationSettings(ds_min=1.0, ds_max=0.1)


def test_time_domain_inputs():
    it = Integrator(hc.baseline())
    with pytest.raises(ParameterError):
        it.reset(0.0, math.nan)
    it.reset(0.0, 1.1)
    with pytest.raises(ParameterError):
        it.advance(-1.0, 1.0)
    with pytest.raises(ParameterError):
        it.advance(1.0, math.inf)
    with pytest.raises(ParameterError):
        it.advance(1.0, -0.5)
    with pytest.raises(ParameterError):
        it.advance(1.0, lambda t: 1.0)
    with pytest.raises(ParameterError):
        Profile((0, 0), (1, 2))
    with pytest.raises(ParameterError):
        Integrator(hc.baseline(), rtol=0)
    with pytest.raises(ParameterError):
        sweep(hc.baseline(), [], "up")
    with pytest.raises(ParameterError):
        sweep(hc.baseline(), [0.5], "sideways")


def test_one_exception_type_for_all():
    assert issubclass(ParameterError, ValueError)
    for bad in (lambda: hc.baseline().replace(sigma=0), lambda: hc.baseline().replace(k_d=[]) and HBMProblem(hc.baseline(), R=0)):
        with pytest.raises(ParameterError):
            bad()
