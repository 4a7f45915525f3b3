"""Any bad scalar parameter (NaN, inf, text, None, a list) is one ParameterError naming it and its range."""

from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

import hbm_core as hc


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.sampled_from(["Tp", "zeta", "sigma", "r_k", "r_da", "r_p", "r_g", "x_switch"]),
       st.one_of(st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")), st.text(max_size=3),
                 st.none(), st.lists(st.floats(), max_size=2)))
def test_any_bad_scalar_is_one_error_naming_it(key, value):
    with pytest.raises(hc.ParameterError) as ei:
        hc.baseline().replace(**{key: value})
    assert ei.value.name == key and ei.value.valid
