"""Sphinx configuration of the hbm-core documentation (docs/).

Build (warnings are errors, every cross-reference must resolve, nothing is fetched)::

    .venv/bin/python -m sphinx -W -n -b html docs docs/_build/html

tests/e2e/test_docs.py builds a copy of docs/ into a temporary folder the same way (sphinx-gallery writes
the executed tutorial into the source folder, so the checkout is never built in place by the suite).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if os.environ.get("HBM_CORE_DOCS_ROOT"):           # the suite builds a copy of docs/ elsewhere
    ROOT = Path(os.environ["HBM_CORE_DOCS_ROOT"])
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import hbm_core  # noqa: E402

project = "hbm-core"
author = "hbm-core developers"
copyright = "2026, hbm-core developers"
release = version = hbm_core.__version__

extensions = [
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "screenshots", "tutorial_src/README.txt", "sg_execution_times.rst"]
root_doc = "index"

# -- API reference: numpydoc, the layout of numpy's and scipy's docstrings ---------------------------------
autodoc_typehints = "none"            # the types are in the numpydoc sections, in words and units
autodoc_member_order = "bysource"
numpydoc_show_class_members = False   # the members a class documents are listed explicitly in docs/api
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

# -- offline: no intersphinx; MathJax is only referenced by the pages, never fetched at build time --------
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|scipy|dask|fmpy|concurrent)\..*"),
]

# -- the guide's Markdown pages (docs/*.md, written for GitHub as well) -------------------------------------
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing", "myst.header"]

# -- the tutorial: sphinx-gallery runs docs/tutorial_src/plot_*.py and renders it with its figures ---------
sphinx_gallery_conf = {
    "examples_dirs": "tutorial_src",
    "gallery_dirs": "tutorial",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,   # a cell that fails fails the build (and the suite)
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "plot_gallery": "True",
    "within_subsection_order": "FileNameSortKey",
    "write_computation_times": False,
    "show_memory": False,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
}

# -- HTML ----------------------------------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"hbm-core {release}"
html_static_path = []
html_theme_options = {
    "description": "Nonlinear dynamics of right-angle gear pairs: HBM, continuation, Floquet, time integration, FMU",
    "page_width": "1180px",
    "sidebar_width": "240px",
}
