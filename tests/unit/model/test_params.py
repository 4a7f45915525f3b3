"""Parameters of Eq. (31): Table 1 preset, validation, TOML I/O, physical scales (Eqs. 18-31)."""

import math

import numpy as np
import pytest

import hbm_core as hc
from hbm_core.common.errors import ParameterError
from hbm_core.model.params import KEYS, Params, dumps_toml, from_dict, load_toml, parse_assignment, save_toml
from hbm_core.model.physical import PAPER_SECTION_41, PhysicalParams, dimensionless


def test_baseline_is_table_1():
    p = hc.baseline()
    assert (p.Tp, p.zeta, p.sigma) == (0.1, 0.03, 0.75)
    assert p.k_d == p.k_c == (-0.0405, 0.0294)
    assert p.c_d == p.c_c == ()
    assert p.lambda_pd == p.lambda_pc == p.lambda_gd == p.lambda_gc == (0.01, 0.0)
    assert p.e == (0.0, -0.5)
    assert p.r_k == p.r_da == p.r_p == p.r_g == 1.0
    assert (p.x_switch, p.x_switch_g) == (1.0, 0.0)  # thresholds as printed in (31f)-(31m)


def test_immutable():
    p = hc.baseline()
    with pytest.raises(Exception):
        p.Tp = 1.0


def test_toml_roundtrip_and_partial_override(tmp_path):
    p = hc.baseline().replace(r_k=0.5, k_d=(-0.081, 0.0588, 0.01))
    f = tmp_path / "p.toml"
    save_toml(p, f)
    assert load_toml(f) == p
    g = tmp_path / "partial.toml"
    g.write_text("r_p = 1.15\nr_g = 1.15\n")
    q = load_toml(g)
    assert q == hc.baseline().replace(r_p=1.15, r_g=1.15)
    # every key of the dump is a documented key
    keys = [line.split("=")[0].strip() for line in dumps_toml(p).splitlines() if "=" in line and not line.startswith("#")]
    assert tuple(keys) == KEYS


def test_unknown_toml_key_is_named(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("Tp = 0.1\nstifness = 2\n")
    with pytest.raises(ParameterError) as ei:
        load_toml(f)
    assert ei.value.name == "stifness"
    assert "valid keys" in str(ei.value)


def test_malformed_toml_shows_the_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("Tp = 0.1\nzeta = = 3\n")
    with pytest.raises(ParameterError) as ei:
        load_toml(f)
    assert "line 2" in str(ei.value)


def test_missing_file():
    with pytest.raises(ParameterError) as ei:
        load_toml("/nonexistent/p.toml")
    assert "readable" in str(ei.value)


@pytest.mark.parametrize("key,value,valid", [
    ("sigma", 0.0, "> 0"), ("sigma", -1.0, "> 0"), ("zeta", -0.01, ">= 0"), ("Tp", math.nan, "finite"),
    ("Tp", math.inf, "finite"), ("r_p", 0.0, "> 0"), ("r_k", -0.5, ">= 0"), ("zeta", "0.03", "real number"),
    ("k_d", 0.3, "list"), ("k_d", "abc", "list"), ("e", [0.0, math.nan], "finite"), ("lambda_pd", [1, "x"], "finite"),
])
def test_invalid_values_name_parameter_and_range(key, value, valid):
    with pytest.raises(ParameterError) as ei:
        hc.baseline().replace(**{key: value})
    assert ei.value.name.startswith(key)
    assert valid in ei.value.valid


def test_set_assignment_parsing():
    assert parse_assignment("k_d=[-0.0405,0.0294]") == ("k_d", [-0.0405, 0.0294])
    assert parse_assignment("r_k=0.5") == ("r_k", 0.5)
    with pytest.raises(ParameterError):
        parse_assignment("r_k")
    with pytest.raises(ParameterError):
        parse_assignment("r_k=[1,")


def test_physical_converter_is_consistent():
    """Eqs. (18)-(31): ratios and the dimensionally consistent T~p = lambda_pd1 T_p / (b omega_n^2 I_p)."""
    phys = PhysicalParams(I_p=0.03, I_g=0.08, lambda_pd1=0.026, lambda_pc1=0.026 * 1.05, lambda_gd1=0.1119,
                          lambda_gc1=0.1119 * 0.95, k_d1=1.2e8, k_c1=0.6e8, c_d1=500.0, c_c1=250.0,
                          b=20e-6, T_p=0.5)
    p, sc = dimensionless(phys, k_d=[-0.0405, 0.0294], e_m=[0.0, -10e-6])
    m_ed1 = 1 / (0.026**2 / 0.03 + 0.1119**2 / 0.08)
    assert sc.m_ed1 == pytest.approx(m_ed1)
    assert sc.omega_n == pytest.approx(math.sqrt(1.2e8 / m_ed1))
    assert p.sigma == pytest.approx(0.1119**2 * 0.03 / (0.026**2 * 0.08))
    assert p.zeta == pytest.approx(0.026**2 * 500 / (2 * 0.03 * sc.omega_n))
    assert (p.r_k, p.r_da, p.r_p, p.r_g) == pytest.approx((0.5, 0.5, 1.05, 0.95))
    assert p.e == pytest.approx((0.0, -0.5))
    assert sc.torque * p.Tp == pytest.approx(0.5)
    # static deflection of (18a) with T_g = T_p lambda_gd1/lambda_pd1: x = b + m_ed1 (lambda_p T_p/I_p + lambda_g T_g/I_g)/k_d1
    x_phys_static = 20e-6 + (0.5 * 0.026 / 0.03 + 0.5 * (0.1119 / 0.026) * 0.1119 / 0.08) * m_ed1 / 1.2e8
    x_dimless = hc.Model(p.replace(k_d=(), lambda_pd=(), lambda_pc=(), lambda_gd=(), lambda_gc=())).static_deflection()
    assert x_dimless * sc.length == pytest.approx(x_phys_static, rel=1e-12)


def test_paper_section_41_values():
    """The numbers the paper quotes for Table 2 / Section 4.1, and what Eqs. (18)-(31) give."""
    q = PAPER_SECTION_41
    phys = PhysicalParams(I_p=q["I_p"], I_g=q["I_g"], lambda_pd1=q["lambda_pd1"], lambda_pc1=q["lambda_pd1"],
                          lambda_gd1=q["lambda_gd1"], lambda_gc1=q["lambda_gd1"], k_d1=q["k_d1"], k_c1=q["k_d1"],
                          c_d1=0.0, c_c1=0.0, b=q["b"], T_p=q["T_p"])
    p, sc = dimensionless(phys)
    # Eq. (18c) and omega_n = sqrt(k_d1/m_ed1) give 4635 rad/s; the paper quotes ~4893 rad/s (a 5.6 % difference,
    # documented in docs/validation.md); sigma = 6.95, not Table 1's 0.75.
    assert sc.omega_n == pytest.approx(4635.4, rel=1e-4)
    assert p.sigma == pytest.approx(6.946, rel=1e-3)
