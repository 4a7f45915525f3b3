"""A run-up too short for one order-tracking window is refused, naming the rate and the window, instead
of an IndexError in the waterfall (a ramp shorter than one sample) or success = True with no tracking
window at all; the CLI says it in rpm/s before any work."""

import numpy as np
import pytest

import hbm_core as hc
from hbm_core import ParameterError
from hbm_core.cli import main


@pytest.mark.parametrize("w0, w1, rate", [(0.001, 0.002, 1e-6), (0.5, 0.6, 1e3), (0.5, 0.6, 1e12)])
def test_a_ramp_shorter_than_one_window_is_refused(w0, w1, rate):
    with pytest.raises(ParameterError, match=r"rate = .* is invalid: gives a ramp of .* mesh periods, shorter than "
                                             r"one tracking window of 8"):
        hc.run_up(hc.baseline(), w0, w1, rate, settle_periods=0)


def test_a_ramp_of_a_few_windows_tracks_each_window_once():
    """0.5 -> 0.6 at 1e-3: 0.55 x 100 / 2 pi = 8.75 mesh periods, one window of 8 (the check's boundary)."""
    ru = hc.run_up(hc.baseline(), 0.5, 0.6, rate=1e-3, settle_periods=0, window=8, block=64)
    assert ru.success and ru.orders.shape == (1, 3) and np.all(np.isfinite(ru.orders))
    assert 0.5 < ru.omega[0] < 0.6


def test_runup_with_a_rate_too_fast_for_one_window_is_one_line_in_rpm_per_s(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["runup", "--gear-pair", "light-load", "--rpm", "4000", "7000", "--rate", "1e12", "--out", str(out),
                 "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hbm-core: error: --rate 1e+12 rpm/s gives a ramp of") \
        and "shorter than one --window of 8 mesh periods" in err[0], err
    assert not out.exists()
