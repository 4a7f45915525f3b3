"""Inputs at and beyond the limits of hbm_core/common/checks.py: series lengths, TOML nesting, physical
quantities that would break a scale of Eqs. (18-31), parameters without a static balance of Eq. (31a); each
refusal is one ParameterError (or one line of the CLI, exit 2) naming the parameter."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_a_series_longer_than_the_highest_harmonic_is_one_error(tmp_path):
    import hbm_core as hc
    from hbm_core.common import checks
    assert checks.MAX_SERIES == 2 * checks.MAX_HARMONICS
    hc.baseline().replace(k_d=[0.0] * checks.MAX_SERIES)  # the limit itself is accepted
    with pytest.raises(hc.ParameterError) as ei:
        hc.baseline().replace(k_d=[0.0] * 5000)
    msg = str(ei.value)
    assert msg.startswith("k_d = <a list of 5000 coefficients> is invalid") and "512" in msg and "\n" not in msg
    cfg = tmp_path / "long.toml"
    cfg.write_text("k_d = [" + ", ".join(["0.0"] * 5000) + "]\n")
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--config", str(cfg), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "at most 512 coefficients" in r.stderr


_DEEP = {"array": lambda n: "k_d = " + "[" * n + "]" * n + "\n",
         "inline-table": lambda n: "zeta = " + "{a = " * n + "1" + "}" * n + "\n",
         "dotted-key": lambda n: "zeta" + ".a" * n + " = 1\n"}


@pytest.mark.parametrize("kind", sorted(_DEEP))
def test_a_toml_file_nested_thousands_deep_is_one_parameter_error(tmp_path, kind):
    import hbm_core as hc
    from hbm_core.model import params
    for n in (3000, 5000):
        f = tmp_path / f"deep{n}.toml"
        f.write_text(_DEEP[kind](n))
        with pytest.raises(hc.ParameterError) as ei:
            params.load_toml(f)
        assert "\n" not in str(ei.value) and len(str(ei.value)) < 600


def test_a_deeply_nested_toml_is_exit_2_with_one_line(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text(_DEEP["array"](5000))
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "frf", "--config", str(f), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-2000:]
    assert "too deeply" in r.stderr


@pytest.mark.parametrize("name,value", [("k_d1", 5e-324), ("I_p", 5e-324), ("lambda_pd1", 1e-300), ("b", 1e40)])
def test_a_physical_quantity_that_would_break_a_scale_is_refused_naming_it(name, value):
    import hbm_core as hc
    from hbm_core.common import checks
    from hbm_core.model.physical import PAPER_SECTION_41, PhysicalParams, pinion_scales
    d = dict(b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026)
    sc = pinion_scales(0.75, **d)  # the documented range holds the paper's gear pair
    assert all(checks.normal_positive(v) for v in (sc.m_ed1, sc.omega_n, sc.torque, sc.force))
    d[name] = value
    with pytest.raises(hc.ParameterError, match=rf"^{name} = .* must be >= 1e-30 and <= 1e\+30"):
        pinion_scales(0.75, **d)
    tab = dict(PAPER_SECTION_41, lambda_pc1=0.026, lambda_gc1=0.1119, k_c1=1.2e8, c_d1=100.0, c_c1=100.0)
    tab[name] = value
    with pytest.raises(hc.ParameterError, match=rf"^{name} = "):
        PhysicalParams(**tab)


def test_an_extreme_sigma_names_sigma_not_omega_n():
    import hbm_core as hc
    from hbm_core.model.physical import pinion_scales
    with pytest.raises(hc.ParameterError, match=r"^sigma = 1e\+308 is invalid: gives"):
        pinion_scales(1e308, 20e-6, 1.2e8, 0.03, 0.026)


@pytest.mark.parametrize("changes,named", [({"zeta": 1e308}, "zeta"), ({"lambda_pd": (1e308, 0.0)}, "lambda_pd"),
                                           ({"k_d": (-1.0, 0.0)}, "k_d")])
def test_a_parameter_without_a_static_balance_is_named(changes, named, recwarn):
    """Eq. (31a) at rest: the balance x = -N(0) / (dN/dx) is not finite (an overflow, or a stiffness
    1 + k_d2 cos(phi) that reaches 0): the error names the parameter, not "x = nan"."""
    import hbm_core as hc
    with pytest.raises(hc.ParameterError, match=rf"^{named} = .* gives no static balance of Eq. \(31a\)"):
        hc.Model(hc.baseline().replace(**changes)).static_deflection(0.0)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
