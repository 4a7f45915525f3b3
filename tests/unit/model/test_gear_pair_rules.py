"""Rules of the SI gear pair that the dimensionless form cannot hold, refused where the pair is made (not
later, not silently): a coast damping with no drive-side damping (Eq. 31g damps the coast flank with
r_da c_d1), a series longer than the harmonics the solvers take (refused before its coefficients are
read one by one); and GearPair.from_dimensionless inverts T~p (Eq. 31d) when T_p is not given."""

import math
import os
import time

import pytest

import hbm_core as hc
from hbm_core import ParameterError
from hbm_core.common import checks
from hbm_core.model.physical import GearPair, load_gear_pair

PAIR = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, k_d1=1e8, b=50e-6, T_p=20.0)


def test_coast_damping_without_drive_damping_is_refused():
    with pytest.raises(ParameterError, match=r"c_c1 = 500.0 is invalid: needs c_d1 > 0: the coast damping is r_da c_d1"):
        GearPair(**PAIR, c_d1=0.0, c_c1=500.0)
    # both zero, or drive-side alone, are what Eq. (31a) can hold
    assert GearPair(**PAIR, c_d1=0.0, c_c1=0.0).dimensionless().params.zeta == 0.0
    assert GearPair(**PAIR, c_d1=0.0).dimensionless().params.zeta == 0.0


def test_a_series_of_100000_coefficients_is_refused_at_load_naming_the_limit(tmp_path):
    f = tmp_path / "pair.toml"
    te = ", ".join(["1e-9"] * 100_000)
    f.write_text("[gear_pair]\n" + "".join(f"{k} = {v}\n" for k, v in PAIR.items())
                 + f"damping_ratio = 0.05\nte = [{te}]\n")
    if os.path.getsize(f) > (1 << 20):   # the reader's size limit would refuse it first: a shorter one
        f.write_text("[gear_pair]\n" + "".join(f"{k} = {v}\n" for k, v in PAIR.items())
                     + "damping_ratio = 0.05\nte = [" + ", ".join(["0"] * (checks.MAX_SERIES + 1)) + "]\n")
    with pytest.raises(ParameterError, match=rf"te = .* coefficients' is invalid: must have at most {checks.MAX_SERIES}"):
        load_gear_pair(f)
    with pytest.raises(ParameterError, match="te = '100000 coefficients' is invalid"):
        GearPair(**PAIR, damping_ratio=0.05, te=[1e-9] * 100_000)


def test_from_dimensionless_gives_tp_back_when_t_p_is_not_given():
    p = hc.baseline().replace(Tp=0.137)
    gp = GearPair.from_dimensionless(p, b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026, lambda_gd1=0.1119,
                                     z_p=10, z_g=43)
    # Eq. (31d), consistent form: T_p = T~p b omega_n^2 I_p / lambda_pd1
    assert math.isclose(gp.T_p, 0.137 * 20e-6 * gp.omega_n**2 * 0.03 / 0.026, rel_tol=1e-12)
    assert math.isclose(gp.dimensionless().params.Tp, 0.137, rel_tol=1e-12)
    given = GearPair.from_dimensionless(p, b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026, lambda_gd1=0.1119,
                                        z_p=10, z_g=43, T_p=2.5)
    assert given.T_p == 2.5
