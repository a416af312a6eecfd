"""Sphinx configuration of the irs-gym documentation.

Build with ``docs/build.sh`` (warnings are errors). Pages that describe code
are generated from it at build time by the local extension ``irs_docs``
(``docs/_ext/irs_docs``): the environment pages from the env classes'
docstrings, the catalogue and similitude tables, the benchmark protocol, the
controllers' table and the programs' ``--help``. The tutorials in
``docs/tutorials`` run during the build (sphinx-gallery).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

# One BLAS thread: the tutorials and the rendered frames run in this process.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import irs_gym  # noqa: E402

project = "irs-gym"
author = "irs-gym developers"
copyright = "irs-gym developers"
release = irs_gym.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "irs_docs.sphinx_ext",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = [
    "_build",
    "_generated",
    "tutorials",  # the tutorial scripts: sphinx-gallery turns them into auto_tutorials/
    "benchmark/latest",  # the committed report, included by benchmark/report.md
    "**/GALLERY_HEADER.rst",
    "auto_tutorials/*.ipynb",
    "auto_tutorials/*.py",
    "auto_tutorials/*.zip",
]

# Every cross-reference must resolve (a broken one is an error with -W). Names
# of other libraries are not linked (no network at build time, so no
# intersphinx): they are listed here.
nitpicky = True
_OTHERS = sorted(
    {*sys.stdlib_module_names}
    | {"numpy", "np", "gymnasium", "gym", "scipy", "control", "torch", "stable_baselines3",
       "sb3_contrib", "ray", "matplotlib", "yaml", "threadpoolctl", "numba", "tqdm", "rich"}
)  # fmt: skip
nitpick_ignore_regex = [(r"py:.*", rf"({'|'.join(_OTHERS)})(\..*)?")]

# autodoc / autosummary / numpydoc
from irs_docs.apipages import shadowed_modules  # noqa: E402

autosummary_generate = True
autosummary_imported_members = False
API_PACKAGES = ("irs_gym", "baselines", "train")
autosummary_context = {"shadowed_modules": shadowed_modules(API_PACKAGES)}
autodoc_typehints = "none"  # the numpydoc sections carry the types (with units)
autodoc_member_order = "bysource"
# Each object once, under the module that defines it (the packages' __all__ re-export).
autodoc_default_options = {"show-inheritance": True, "ignore-module-all": True}
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# MyST
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# sphinx-gallery: every tutorial runs at build time, an error fails the build.
sphinx_gallery_conf = {
    "examples_dirs": ["tutorials"],
    "gallery_dirs": ["auto_tutorials"],
    "filename_pattern": r"/tutorial_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1,
    "reference_url": {},
    "capture_repr": (),
}

# No smart quotes: "--help" in a link text must stay two hyphens, not an en dash.
smartquotes = False

html_theme = "furo"
html_title = f"irs-gym {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
