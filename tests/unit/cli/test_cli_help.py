"""The README and ``hbm-core --help`` agree, and every option's help line shows its default."""

import argparse
import os
import re
import sys
from pathlib import Path

import pytest

from hbm_core.cli import app as cli

import procs

ROOT = str(Path(__file__).resolve().parents[3])
README = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*|-[A-Za-z])\b")


def _subparsers():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def _options(p):
    return {s for a in p._actions for s in a.option_strings}


def _section(title):
    start = README.index(f"## {title}")
    end = README.find("\n## ", start + 1)
    return README[start:end if end > 0 else None]


def _table_rows():
    """{command: the options its row of the README's command table shows}."""
    rows = {}
    for line in _section("Command line").splitlines():
        m = re.match(r"\|\s*`hbm-core ([a-z-]+)(.*?)`\s*\|", line)
        if m:
            rows[m.group(1)] = set(OPTION.findall(m.group(2)))
    return rows


def _parameter_commands():
    """The commands the README says take --preset/--config/--set."""
    m = re.search(r"([^.]*?) take the parameters:", _section("Command line"))
    assert m, "the README says which commands take --preset/--config/--set"
    return set(re.findall(r"`([a-z-]+)`", m.group(1)))


COMMON = {"-h", "--help", "-q", "--quiet"}
PARAMS = {"--preset", "--config", "--set"}


def test_every_command_has_a_row_in_the_readme():
    _, subs = _subparsers()
    assert set(_table_rows()) == set(subs)


@pytest.mark.parametrize("command", sorted(_subparsers()[1]))
def test_readme_options_exist_in_help_and_help_options_are_in_the_readme(command):
    _, subs = _subparsers()
    have = _options(subs[command])
    shown = _table_rows()[command]
    assert shown <= have, f"README shows options that `hbm-core {command} --help` does not have: {shown - have}"
    documented = shown | COMMON | (PARAMS if command in _parameter_commands() else set())
    missing = [a.option_strings for a in subs[command]._actions
               if a.option_strings and not set(a.option_strings) & documented]   # -R documents --harmonics
    assert not missing, f"`hbm-core {command}` options missing from the README: {missing}"
    # the parameter sentence is true of exactly the commands that take --preset/--config/--set
    assert (PARAMS <= have) == (command in _parameter_commands())


@pytest.mark.parametrize("command", sorted(_subparsers()[1]))
def test_every_option_has_a_help_line_with_its_default(command):
    _, subs = _subparsers()
    p = subs[command]
    fmt = p.formatter_class(p.prog)
    for a in p._actions:
        if not a.option_strings or isinstance(a, argparse._HelpAction):
            continue
        assert a.help and len(a.help) > 10, f"{command} {a.option_strings}: no help line"
        text = fmt._get_help_string(a)
        assert "(default:" in text or "(required)" in text, f"{command} {a.option_strings}: {text!r}"
        if "(default: %(default)s)" in text:
            shown = text % {"default": a.default}
            assert f"(default: {a.default})" in shown
    out = procs.run([sys.executable, "-m", "hbm_core.cli", command, "--help"], timeout=120).stdout
    for a in p._actions:
        for s in a.option_strings:
            assert s in out


def test_readme_metavars_are_the_help_metavars():
    """The README writes e.g. --omega-n RAD_PER_S as --help does."""
    _, subs = _subparsers()
    for command, p in subs.items():
        for line in _section("Command line").splitlines():
            if not (line.startswith(f"| `hbm-core {command} ") or line.startswith(f"| `hbm-core {command}`")):
                continue
            for opt, meta in re.findall(r"(--[a-z-]+) ([A-Z][A-Z_.=]+)\b", line.split("|")[1]):
                act = next(a for a in p._actions if opt in a.option_strings)
                first = act.metavar[0] if isinstance(act.metavar, tuple) else act.metavar   # --rpm MIN MAX
                assert first == meta, f"{command} {opt}: README {meta}, --help {act.metavar}"


def test_default_harmonics_shown_in_help_is_the_solver_default():
    from hbm_core.hbm.problem import DEFAULT_R
    assert cli.DEFAULT_R == DEFAULT_R


def test_default_state_tol_shown_in_help_is_the_library_default():
    from hbm_core.cli.options import DEFAULT_STATE_TOL
    from hbm_core.frf.adaptive import DEFAULT_STATE_TOL as lib
    from hbm_core.frf.response import frequency_response
    import inspect
    assert DEFAULT_STATE_TOL == lib == inspect.signature(frequency_response).parameters["state_tol"].default
    act = next(a for a in cli.build_parser()._subparsers._group_actions[0].choices["frf"]._actions
               if "--state-tol" in a.option_strings)
    assert f"default: {lib:g}" in act.help and float(act.default) == lib


def test_help_and_import_load_no_numerics():
    """`hbm-core --help` and `import hbm_core` import no numpy/scipy/numba/matplotlib/fmpy/dask (they cost
    0.6 s at every start: benchmarks/bench_startup.py); the names of the package are still there."""
    code = ("import sys, hbm_core, hbm_core.cli.app\n"
            "hbm_core.cli.app.build_parser().format_help()\n"
            "heavy = ('numpy', 'scipy', 'numba', 'matplotlib', 'fmpy', 'dask', 'distributed', 'pythonfmu')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n"
            "print(callable(hbm_core.frequency_response), hbm_core.baseline().Tp > 0)\n")
    r = procs.run([sys.executable, "-c", code], timeout=120)
    assert r.returncode == 0, r.stderr
    first, second = r.stdout.splitlines()
    assert first == "[]"
    assert second == "True True"


def test_package_names_resolve_lazily_and_stay_the_same_objects():
    import hbm_core as hc
    from hbm_core.analysis.continuation import continuation
    from hbm_core.frf.response import frequency_response
    assert hc.frequency_response is frequency_response
    assert hc.continuation is continuation          # the function, not the submodule of the same name
    assert set(hc.__all__) <= set(dir(hc))
    with pytest.raises(AttributeError):
        hc.no_such_name


def test_readme_fmu_snippet_uses_the_fmu_the_quick_start_writes():
    fmu_page = open(os.path.join(ROOT, "docs", "fmu.md"), encoding="utf-8").read()   # the README's FMU section
    snippets = re.findall(r"```python\n(.*?)```", README + fmu_page, re.S)
    fmus = [p for s in snippets for p in re.findall(r"[\"']([\w./-]+\.fmu)[\"']", s)]
    assert fmus, "the README or its FMU page (docs/fmu.md) shows how to load the FMU"
    quick = _section("Quick start")
    for path in fmus:
        assert path == "out/HypoidGearPair.fmu" and "--out out" in quick, path
