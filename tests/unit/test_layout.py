"""The layout shows the architecture: the import graph of hbm_core's subpackages runs one way,
from the command line down to the model, with no circle; private names stay inside their subpackage; the
FMU's Python half (fmu_src) uses the library and the library never imports it; the FMU bundles the library
and fmu_src without the command line and the plots; CONTRIBUTING.md's recipes name files that exist."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: the layers, bottom up: a module may import its own subpackage and the layers below it
LAYERS = ["common", "model", "results", "hbm", "timedomain", "analysis", "frf", "plotting", "studies", "cli"]
#: fmu_src sits beside cli: it may use the library up to the frequency response (the HBM start)
FMU_MAY_USE = set(LAYERS[:LAYERS.index("frf") + 1])


def _modules():
    for top in ("hbm_core", "fmu_src"):
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


def _imports(mod, path):
    """(imported module, imported names) of every import statement, also inside functions."""
    is_pkg = path.name == "__init__.py"
    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            yield target, [a.name for a in node.names]


def _unit(mod):
    """The layer unit of a module: 'hbm_core.<subpackage>', 'hbm_core' (the package's own __init__) or 'fmu_src'."""
    parts = mod.split(".")
    if parts[0] == "fmu_src":
        return "fmu_src"
    if parts[0] == "hbm_core":
        return "hbm_core." + parts[1] if len(parts) > 1 else "hbm_core"
    return None


def _edges():
    """(from unit, to unit, importing module, imported module, names) for every import inside the project."""
    mods = dict(_modules())
    for mod, path in mods.items():
        for target, names in _imports(mod, path):
            if _unit(target) is None:
                continue
            # `from hbm_core.frf import response` imports the module hbm_core.frf.response
            targets = [f"{target}.{n}" if f"{target}.{n}" in mods else target for n in names] or [target]
            for t in set(targets):
                yield _unit(mod), _unit(t), mod, t, names


def test_the_subpackages_are_the_layers():
    have = sorted(p.name for p in (ROOT / "hbm_core").iterdir() if (p / "__init__.py").is_file())
    assert have == sorted(LAYERS)
    flat = sorted(p.name for p in (ROOT / "hbm_core").glob("*.py"))
    assert flat == ["__init__.py"], f"modules outside a layer: {flat}"


def test_imports_run_one_way_down_the_layers():
    wrong = []
    for src, dst, mod, target, _ in _edges():
        if src == dst or dst == "hbm_core" and target == "hbm_core":
            continue   # within a subpackage, or the package's own __version__ / ParameterError
        if src == "hbm_core":
            continue   # hbm_core/__init__.py: the lazy public names
        if dst == "fmu_src":
            if src != "hbm_core.cli":
                wrong.append(f"{mod} imports {target}: the library never imports the FMU's package")
            continue
        lower = dst.split(".")[1]
        if src == "fmu_src":
            if lower not in FMU_MAY_USE:
                wrong.append(f"{mod} imports {target}: the FMU uses the library up to frf only")
            continue
        upper = src.split(".")[1]
        if LAYERS.index(lower) >= LAYERS.index(upper):
            wrong.append(f"{mod} imports {target}: {upper} may import only the layers below it")
    assert wrong == []


def test_no_circle_between_modules():
    graph = {}
    for _, _, mod, target, _ in _edges():
        if target != mod and not mod == "hbm_core":
            graph.setdefault(mod, set()).add(target)
    # a circle through package __init__s re-exporting is a circle too; find one by depth-first search
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in graph.get(m, ()):
            if state.get(n) == 1:
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in list(graph):
        if m not in state:
            visit(m)


def test_private_names_stay_inside_their_subpackage():
    leaks = [f"{mod} imports {n} from {target}" for src, dst, mod, target, names in _edges()
             for n in names if n.startswith("_") and not n.startswith("__") and src != dst]
    assert leaks == []


@pytest.mark.parametrize("unit", LAYERS)
def test_each_subpackage_says_what_it_holds_and_may_import(unit):
    doc = ast.get_docstring(ast.parse((ROOT / "hbm_core" / unit / "__init__.py").read_text()))
    assert doc and "Imports:" in doc, f"hbm_core/{unit}/__init__.py"


def test_the_fmu_bundles_the_library_and_its_package_without_cli_and_plots(tmp_path):
    # the copy build_fmu hands to pythonfmu, which puts each folder as it is under resources/ (the FMU tests
    # run that bundled copy; building a whole FMU here only to read its file list took minutes)
    from fmu_src.build import PACKAGES, copy_package
    names = [f"resources/{p.relative_to(tmp_path).as_posix()}"
             for pkg in PACKAGES for p in copy_package(pkg, tmp_path).rglob("*") if p.is_file()]
    assert "resources/hbm_core/model/equation.py" in names and "resources/hbm_core/__init__.py" in names
    assert "resources/hbm_core/frf/response.py" in names
    assert "resources/fmu_src/slave.py" in names and "resources/fmu_src/cosim.py" in names
    assert not [n for n in names if n.startswith(("resources/hbm_core/cli/", "resources/hbm_core/plotting/"))]
    assert not [n for n in names if n.startswith("resources/fmu_src/") and n.endswith((".c", ".h", "build.py"))]


def test_contributing_recipes_name_files_that_exist():
    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    for title in ("add a parameter", "add a CLI command", "add an FMU variable"):
        assert re.search(r"^#+ .*" + re.escape(title), text, re.M | re.I), title
    named = set(re.findall(r"`((?:hbm_core|fmu_src|tests|benchmarks|docs)/[\w/.]+\.(?:py|c|md))`", text))
    assert len(named) >= 10
    missing = sorted(n for n in named if not (ROOT / n).is_file())
    assert missing == []
