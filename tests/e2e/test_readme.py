"""The README is a test: every command line and snippet it shows runs here and succeeds (and those of the
guide's pages that hold its former sections, ``GUIDE``).

* The quick start's two commands are exactly what `.ci/run` runs (CI runs them on a clean clone).
* Every other command line in a code block (bash) runs from a scratch folder, as written or, where
  it would take minutes, with the small change listed in ``ADAPT`` (each entry must still match the
  README, so the table cannot go stale); every inline command (`python build_fmu.py`, ...) too.
* Every Python snippet runs in a fresh interpreter; every TOML snippet loads as a parameter file.
* Every subcommand named in the README's command table has at least one example that runs.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import sys
from pathlib import Path

import pytest

import procs

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
#: the user guide's pages that hold the README's former sections: their commands and snippets run here too
GUIDE = ("docs/guide.md", "docs/units.md", "docs/fmu.md")
TEXT = "\n".join([README, *((ROOT / g).read_text(encoding="utf-8") for g in GUIDE)])
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", TEXT, re.S | re.M)
QUICK = re.search(r"## Quick start.*?^```\w*\n(.*?)^```", README, re.S | re.M).group(1)

#: README command -> what the suite runs instead (same command, smaller or redirected). generate_validation
#: reads the studies from runs/studies, where the README's `study fig3` and `study fig7` (run before it, in
#: the same scratch folder) wrote theirs: it reuses them and runs the other three.
ADAPT = {
    ".venv/bin/python docs/generate_validation.py":
        ".venv/bin/python docs/generate_validation.py --out runs/studies --doc validation/validation.md",
}
EXECUTABLES = ("hbm-core ", ".venv/bin/", "python ", "python3 ")


def _shell_lines(text):
    lines, cur = [], ""
    for raw in text.splitlines():
        line = raw.rstrip()
        if not cur and (not line or line.lstrip().startswith("#")):
            continue
        cur += line[:-1] + " " if line.endswith("\\") else line
        if not line.endswith("\\"):
            lines.append(cur.strip())
            cur = ""
    return lines


def _is_synopsis(cmd):
    """A usage line (optional [parts], alternatives a|b, placeholders), not a command to run."""
    return bool(re.search(r"\[|\\\||\|(?!\|)|\.\.\.|\bDIR\b|\bFILE\b", cmd))


def _commands():
    quick = set(_shell_lines(QUICK))
    cmds = []
    for lang, body in BLOCKS:
        if lang in ("", "bash", "sh", "shell", "console"):
            cmds += [c for c in _shell_lines(body) if c not in quick]
    for span in re.findall(r"`([^`\n]+)`", TEXT):
        if span.startswith(EXECUTABLES) and not _is_synopsis(span) and span not in cmds and span not in quick:
            cmds.append(span)
    return cmds


COMMANDS = _commands()
SNIPPETS = [body for lang, body in BLOCKS if lang == "python"]
TOMLS = [body for lang, body in BLOCKS if lang == "toml"]


@pytest.fixture(scope="module")
def scratch(tmp_path_factory, fmu_path):
    """A folder that looks like the repository root to the README's commands: .venv/bin, docs/,
    build_fmu.py, and the FMU where the quick start and build-fmu put it."""
    d = tmp_path_factory.mktemp("readme")
    (d / ".venv").symlink_to(Path(sys.prefix))  # the environment running the tests (the venv itself:
    # a venv's python finds its site-packages through ../pyvenv.cfg relative to the path it was run by)
    (d / "docs").symlink_to(ROOT / "docs")
    (d / "build_fmu.py").symlink_to(ROOT / "build_fmu.py")
    for sub in ("out", "dist"):
        (d / sub).mkdir()
        shutil.copy(fmu_path, d / sub / "HypoidGearPair.fmu")
    return d


def _env():
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def test_quick_start_is_what_ci_runs():
    """Two commands: install + the main job, then the tests; .ci/run runs exactly these."""
    quick = _shell_lines(QUICK)
    assert len(quick) == 2, quick
    assert "pip install" in quick[0] and "hbm-core run" in quick[0]
    assert "pytest" in quick[1]
    ci = (ROOT / ".ci" / "run").read_text()
    ci_cmds = [c for c in _shell_lines(ci) if not c.startswith(("set ", "cd ", "#!"))]
    norm = lambda c: c.replace(" -q ", " ")  # CI may install quietly
    # .ci/run may first install system packages the tests use (mingw-w64, wine64); then exactly these two
    assert [norm(c) for c in ci_cmds[-2:]] == [norm(c) for c in quick], (ci_cmds, quick)
    assert all("apt-get" in c or not c.startswith(("python", ".venv")) for c in ci_cmds[:-2]), ci_cmds


def test_adaptations_match_the_readme():
    for cmd in ADAPT:
        assert cmd in COMMANDS, f"ADAPT entry no longer in the README: {cmd}"


def test_every_subcommand_in_the_table_has_a_running_example():
    table = set(re.findall(r"^\| `hbm-core ([\w-]+)", README, re.M))
    assert table, "the README's command table was not found"
    shown = {shlex.split(c)[1] for c in COMMANDS if c.startswith("hbm-core ")}
    assert table <= shown, f"commands without an example in the README: {sorted(table - shown)}"


@pytest.mark.slow
@pytest.mark.parametrize("cmd", COMMANDS)
def test_command_runs(cmd, scratch):
    run = ADAPT.get(cmd, cmd)
    r = procs.run(["bash", "-c", run], cwd=scratch, env=_env(), timeout=900)
    assert r.returncode == 0, f"{run}\nstdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i}" for i in range(len(SNIPPETS))])
def test_python_snippet_runs(code, scratch):
    r = procs.run([sys.executable, "-c", code], cwd=scratch, env=_env(),
                       timeout=900)
    assert r.returncode == 0, f"{code}\nstderr:\n{r.stderr[-3000:]}"


@pytest.mark.parametrize("text", TOMLS, ids=[f"toml{i}" for i in range(len(TOMLS))])
def test_toml_snippet_loads(text, tmp_path):
    from hbm_core.model.params import load_toml
    f = tmp_path / "p.toml"
    f.write_text(text)
    load_toml(f)
