"""The period-doubling depth is limited by the harmonics: R 2^K must stay <= MAX_HARMONICS; beyond, the
refusal comes before any work."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest


def test_a_period_doubling_depth_beyond_the_harmonics_limit_is_refused_at_once(tmp_path):
    """Each doubling doubles R (the period-2^K branch is an HBM of R 2^K harmonics): at R = 24, depth 4
    needs 384 > MAX_HARMONICS = 256 (it ran past 600 s and 6.2 GB); it is refused before any work."""
    import hbm_core as hc
    from hbm_core.frf.response import check_depth
    assert check_depth(3, 24) == 3 and check_depth(4, 16) == 4
    t0 = time.perf_counter()
    with pytest.raises(hc.ParameterError, match=r"period_doubling_depth = 4 is invalid: needs R x 2\^4 = 384"):
        hc.frequency_response(hc.baseline(), 0.2, 2.5, period_doubling_depth=4)
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--period-doubling-depth", "4", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "at R = 24 the depth must be <= 3" in r.stderr
