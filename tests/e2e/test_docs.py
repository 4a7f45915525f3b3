"""The documentation: every public name documented with an example that runs, and the Sphinx build.

* Every name ``hbm_core`` exports has a numpydoc docstring (a Parameters/Attributes section where it takes
  or holds anything, Returns for a function that returns, Examples), and its examples run as doctests.
* The pages build with warnings as errors and nitpicky cross-references (``sphinx-build -W -n``), offline,
  from a copy of docs/ (sphinx-gallery writes the executed tutorial into its source folder), and the
  tutorial runs in that build: a cell that fails fails the build.
* The built pages exist and hold their figures: the landing page, the API page of frequency_response with
  its sections, the tutorial with one figure per plot.
"""

from __future__ import annotations

import doctest
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hbm_core as hc

ROOT = Path(__file__).resolve().parents[2]
PUBLIC = [n for n in hc.__all__ if not n.startswith("_")]


def _doc(name):
    return inspect.getdoc(getattr(hc, name)) or ""


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_name_has_a_numpydoc_docstring_with_examples(name):
    obj = getattr(hc, name)
    doc = _doc(name)
    assert doc, f"{name} has no docstring"
    assert re.search(r"^Examples\n-{8}", doc, re.M), f"{name}: no Examples section"
    assert ">>> " in doc, f"{name}: the Examples section has no example"
    if inspect.isfunction(obj) and inspect.signature(obj).parameters:
        assert re.search(r"^Parameters\n-{10}", doc, re.M), f"{name}: no Parameters section"
        assert re.search(r"^Returns\n-{7}", doc, re.M), f"{name}: no Returns section"
        assert re.search(r"^Raises\n-{6}", doc, re.M), f"{name}: no Raises section"
    if inspect.isclass(obj) and not issubclass(obj, BaseException):
        assert re.search(r"^(Parameters|Attributes)\n-{10}", doc, re.M), f"{name}: no Parameters/Attributes"


def _doctests():
    """Every docstring of the public names and of their documented members."""
    finder = doctest.DocTestFinder(recurse=False)
    tests = []
    for name in PUBLIC:
        obj = getattr(hc, name)
        tests += finder.find(obj, f"hbm_core.{name}", globs={})
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                target = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
                target = target.fget if isinstance(target, property) else target
                if getattr(target, "__doc__", None) and ">>>" in target.__doc__:
                    tests += doctest.DocTestFinder(recurse=False).find(target, f"hbm_core.{name}.{attr}",
                                                                       globs={})
    return [t for t in tests if t.examples]


DOCTESTS = _doctests()


@pytest.mark.parametrize("test", DOCTESTS, ids=[t.name for t in DOCTESTS])
def test_docstring_examples_run(test):
    report = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """docs/ copied and built into html with -W -n; the build's stderr for the record."""
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    pytest.importorskip("sphinx_gallery")
    d = tmp_path_factory.mktemp("docs")
    src = d / "src"
    shutil.copytree(ROOT / "docs", src, ignore=shutil.ignore_patterns("_build", "tutorial", "screenshots",
                                                                      "__pycache__"))
    shutil.copy(ROOT / "README.md", d / "README.md")   # docs/cli.md includes its command-line section
    html = d / "html"
    env = dict(os.environ, MPLBACKEND="Agg", HBM_CORE_DOCS_ROOT=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-n", "--keep-going", "-q", "-b", "html",
                        "-d", str(d / "doctrees"), str(src), str(html)], env=env, capture_output=True,
                       text=True, timeout=900, cwd=d)
    assert r.returncode == 0, f"sphinx-build -W -n failed:\n{r.stdout[-4000:]}\n{r.stderr[-6000:]}"
    return html


def test_the_landing_page_links_the_tutorial_api_and_guide(built):
    text = (built / "index.html").read_text(encoding="utf-8")
    for page in ("tutorial/plot_tutorial.html", "api/index.html", "guide.html"):
        assert page in text, page
    assert "numpydoc" in text and "Sphinx" in text   # the choice of tool, and why


def test_the_api_page_of_frequency_response_has_its_sections(built):
    text = (built / "api" / "frequency_response.html").read_text(encoding="utf-8")
    assert 'id="hbm_core.frequency_response"' in text
    for section in ("Parameters", "Returns", "Raises", "Examples"):
        assert f">{section}" in text, section
    for name in ("Branch", "solutions_at", "problem_for", "BranchPoint", "Event"):
        assert f'id="hbm_core.{name}"' in text, name


def test_the_tutorial_page_holds_its_figures_and_output(built):
    page = built / "tutorial" / "plot_tutorial.html"
    text = page.read_text(encoding="utf-8")
    imgs = re.findall(r'<img[^>]+src="([^"]+\.png)"', text)
    figs = [i for i in imgs if "sphx_glr_plot_tutorial" in i]
    assert len(figs) >= 5, imgs        # FRF, solutions, time integration, FMU, Dask study
    for src in figs:
        assert (page.parent / src).is_file() and (page.parent / src).stat().st_size > 5000, src
    for text_out in ("lands on solution", "max |x_FMU - x_HBM|", "zeta = 0.05"):
        assert text_out in text, text_out


def test_the_si_tutorial_page_holds_its_figures_and_checks(built):
    """The SI tutorial ran: a gear pair from mesh data, its frf against rpm, a run-up and its Campbell
    diagram, meshes at several torques and an rpm x torque map, the FMU in physical units through fmpy (its
    DTE RMS against the HBM's)."""
    page = built / "tutorial" / "plot_si_tutorial.html"
    text = page.read_text(encoding="utf-8")
    figs = [i for i in re.findall(r'<img[^>]+src="([^"]+\.png)"', text) if "sphx_glr_plot_si_tutorial" in i]
    assert len(figs) >= 5, figs          # frf in rpm, run-up, Campbell diagram, map, FMU
    for src in figs:
        assert (page.parent / src).is_file() and (page.parent / src).stat().st_size > 5000, src
    for out in ("mesh harmonics kept", "folds at [4781.0, 5835.7] rpm", "after the upper fold",
                "orders 1, 1.5, 2 cross it at 7559, 5040, 3780 rpm", "FMU DTE RMS",
                "k_d1 at 10, 15, 40 N m: 85.00, 92.50, 112.00 N/µm", "3 of 3 torques complete over 4000-7000 rpm"):
        assert out in text, out


def test_the_si_page_and_its_api_entries_are_built(built):
    si = (built / "si.html").read_text(encoding="utf-8")
    assert "mesh_conventions.png" in si and "output_interval" in si and "pinion_torque" in si
    assert "Half backlash" in si and "maps.html" in si and "plot_si_tutorial.html" in si
    assert "units.html#mesh-data-at-several-torques" in si
    api = (built / "api" / "si.html").read_text(encoding="utf-8")
    for name in ("hbm_core.model.physical.Conversion", "hbm_core.frf.nvh.attach", "hbm_core.frf.nvh.SIColumns",
                 "hbm_core.plotting.figures.si_frf_figure", "hbm_core.plotting.figures.campbell_figure",
                 "hbm_core.timedomain.runup.RunUpSI", "fmu_src.si.gear_pair_start_values"):
        assert f'id="{name}"' in api, name
    assert "next section" not in (built / "units.html").read_text(encoding="utf-8")


def test_the_guide_pages_are_built(built):
    for page in ("guide", "cli", "units", "si", "fmu", "validation", "performance", "reliability", "driveline"):
        assert (built / f"{page}.html").is_file(), page
    cli = (built / "cli.html").read_text(encoding="utf-8")
    assert "<table" in cli and "bifurcation.json" in cli and "simulation.csv" in cli   # the README table
    assert "fmi2Discard" in (built / "fmu.html").read_text(encoding="utf-8")
    for img in re.findall(r'<img[^>]+src="([^"]+)"', (built / "validation.html").read_text(encoding="utf-8")):
        assert (built / img).is_file(), img


def test_the_screenshots_are_kept():
    for name in ("landing", "api_frequency_response", "tutorial"):
        png = ROOT / "docs" / "screenshots" / f"{name}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
