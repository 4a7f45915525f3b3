"""The run-up waterfall (hbm_core.timedomain.runup.waterfall): a sine's amplitude is its own, each block's DC and
drift are removed (no band at 0 Hz), and the spectrum between the orders stays at the window's side-lobe floor
whatever fraction of a period a block holds (no stripes)."""

from __future__ import annotations

import numpy as np
import pytest

from hbm_core.timedomain.runup import waterfall

N = 1024


def _signal(periods_per_block, mean=107.0, drift=3.0, amp=20.0, blocks=12):
    """A DTE-like record in µm: a large mean drifting over the record and a mesh order whose frequency gives
    ``periods_per_block`` periods per block (not an integer), sampled at t = 0, 1, 2, ..."""
    t = np.arange(blocks * N, dtype=float)
    return t, mean + drift * t / t[-1] + amp * np.sin(2 * np.pi * periods_per_block * t / N + 0.3)


@pytest.mark.parametrize("frac", [0.0, 0.25, 0.5, 0.75])
def test_dc_and_drift_are_removed_and_the_floor_does_not_move(frac):
    """Bin 0 is exactly 0 (the 107 µm mean and its drift leave nothing); 8 bins and more from the order the
    spectrum is below 1e-4 of its amplitude (-80 dB: the colour range of the plot), for every fraction of a
    period per block. The plain mean and a Hann window (the former waterfall) fail both: the check can fail."""
    t, y = _signal(40.0 + frac)
    _, f, spec = waterfall(t, y, block=N)
    k = 40 + round(frac)
    far = np.r_[1:k - 8, k + 9:spec.shape[1]]
    assert np.all(spec[:, 0] < 1e-12 * 107.0)
    assert spec[:, far].max() < 1e-4 * 20.0
    assert spec[:, k - 1:k + 3].max() == pytest.approx(20.0, rel=0.1)      # within the 0.83 dB scalloping
    w = np.hanning(N)                                                       # the former: plain mean, Hann
    old = np.array([2 * np.abs(np.fft.rfft((y[i:i + N] - y[i:i + N].mean()) * w)) / w.sum()
                    for i in range(0, y.size - N + 1, N // 2)])
    if frac:
        assert old[:, 0].max() > 1e-2 and old[:, far].max() > 1e-4 * 20.0


def test_a_sine_on_a_bin_shows_its_amplitude():
    t = np.arange(8 * N, dtype=float)
    _, f, spec = waterfall(t, 1.5 * np.sin(2 * np.pi * 50 * t / N), block=N)
    assert f[np.argmax(spec[2])] == pytest.approx(50 / N)
    assert spec[2].max() == pytest.approx(1.5, rel=2e-3)    # the symmetric window's sum differs from its DFT by 1/N
