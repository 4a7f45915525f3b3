"""The README's snippets run as shown (the quick start itself is .ci/run)."""

import os
import re
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
PYTHON = re.findall(r"```python\n(.*?)```", README, re.S)
TOML = re.findall(r"```toml\n(.*?)```", README, re.S)


@pytest.mark.parametrize("code", PYTHON, ids=[f"python-{i}" for i in range(len(PYTHON))])
def test_python_snippet_runs(code, fmu_path, tmp_path):
    """In a folder where the quick start has run (out/HypoidGearPair.fmu), in a fresh interpreter."""
    os.makedirs(tmp_path / "out")
    shutil.copyfile(fmu_path, tmp_path / "out" / "HypoidGearPair.fmu")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]


@pytest.mark.parametrize("text", TOML, ids=[f"toml-{i}" for i in range(len(TOML))])
def test_toml_snippet_loads(text, tmp_path):
    from hbm_core.params import _toml, load_toml
    f = tmp_path / "p.toml"
    f.write_text(text)
    got = load_toml(str(f)).to_dict()
    for key, value in _toml.loads(text).items():
        assert got[key] == pytest.approx(value), key
