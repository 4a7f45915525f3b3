"""Numbers as users give them: numpy scalars, huge values in the API and in files, plain numbers in messages,
a --set value with a newline, a dict where Params belongs."""

from __future__ import annotations

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.common.errors import ParameterError
from hbm_core.model.params import load_toml, parse_assignment


def test_set_with_a_newline_changes_nothing_silently():
    with pytest.raises(ParameterError, match="one KEY=VALUE"):
        parse_assignment("r_k=0.5\nzeta=5")


def test_huge_numbers_in_the_api_and_in_files(tmp_path):
    with pytest.raises(ParameterError, match="r_k = <an integer of 401 digits> is invalid: must be finite"):
        hc.baseline().replace(r_k=10**400)
    f = tmp_path / "p.toml"
    f.write_text("r_k = " + "9" * 5000 + "\n")
    with pytest.raises(ParameterError, match="more than 4300 digits"):
        load_toml(f)
    f.write_text("r_k = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match="r_k = <an integer of 401 digits>"):
        load_toml(f)


def test_numpy_numbers_are_numbers(baseline_params):
    br = hc.frequency_response(baseline_params, np.int64(2), np.float32(2.5))
    assert br.success and br.points[0].omega == 2.0 and type(br.points[0].omega) is float
    assert hc.baseline().replace(r_k=np.int64(2)).r_k == 2.0


def test_messages_show_plain_numbers():
    with pytest.raises(ParameterError) as e:
        hc.frequency_response(hc.baseline(), np.float64(1e-6), 1.0)
    assert "np.float64" not in str(e.value) and "omega_min = 1e-06" in str(e.value)


def test_api_frequency_response_with_a_dict_says_what_to_pass():
    with pytest.raises(ParameterError, match=r"params = 'dict' is invalid: must be a hbm_core.Params.*from_dict"):
        hc.frequency_response({"r_k": 1}, 0.2, 2.5)
