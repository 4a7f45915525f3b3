"""order_amplitudes at the edges of its input: samples near the float limit give the amplitudes of the
same signal scaled (not NaN with a RuntimeWarning), and a complex signal is refused (numpy would drop
its imaginary part with a ComplexWarning)."""

import warnings

import numpy as np
import pytest

import hbm_core as hc
from hbm_core import ParameterError

PHI = 2 * np.pi * np.arange(64) / 64


def test_a_signal_near_the_float_limit_has_the_amplitudes_of_the_scaled_signal():
    y = np.cos(PHI) + 0.4 * np.sin(3 * PHI)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        big = hc.order_amplitudes(1e308 * y, 1, 4)
    np.testing.assert_allclose(big / 1e308, hc.order_amplitudes(y, 1, 4), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(big / 1e308, [1.0, 0.0, 0.4, 0.0], atol=1e-13)


def test_a_complex_signal_is_refused():
    with pytest.raises(ParameterError, match="signal = 'complex' is invalid: must be real"):
        hc.order_amplitudes(np.exp(1j * PHI), 1, 3)
