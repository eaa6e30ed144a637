"""Sphinx configuration of the smarttire documentation (``make docs``).

Built with warnings as errors (``sphinx-build -W``) in ``make test``. Pages
that must follow the code are generated at build time by the local extension
``_ext/smarttire_docs.py``: the methods page from the estimator registry and
the command line reference from the commands' own ``--help``.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any

# numexpr (under pandas, in the gallery's examples) logs an INFO line when its thread
# count is not set.
os.environ.setdefault("NUMEXPR_MAX_THREADS", str(os.cpu_count() or 1))

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
# The package is installed (editable) in the venv; the source tree comes first
# anyway, so the pages describe the code next to them.
sys.path.insert(0, str(HERE.parent / "src"))

import smarttire  # noqa: E402

project = "smarttire"
author = "the smarttire developers"
copyright = "2026, the smarttire developers"
version = release = smarttire.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "smarttire_docs",
]

root_doc = "index"
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]
templates_path: list[str] = []
language = "en"
# ``code`` in the guide is literal text, as in the docstrings.
default_role = "literal"

# -- autodoc, autosummary, numpydoc ------------------------------------------------
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
# Signatures keep their annotations; the parameter types are the docstrings'
# (numpydoc), which carry the units.
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autosummary_generate = False
# numpydoc: the member tables are autodoc's (:members:), not numpydoc's, and
# parameter types stay the docstrings' own words ("float [Hz]"), not links.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -- sphinx-gallery ---------------------------------------------------------------
# The scripts in examples/gallery run at every build (on the sample data, a few
# seconds each), so an example that breaks fails `make test`. The figures go
# into the page; nothing is downloaded.
sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples" / "gallery"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "show_signature": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "plot_gallery": "True",
}

# -- HTML -------------------------------------------------------------------------
html_theme = "furo"
html_title = f"smarttire {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
html_copy_source = False
html_last_updated_fmt = None

# No docstring points outside the repository any more, and none needs a fix-up
# here: a fault in a docstring fails the build.


def _quiet_root_logger(app: Any) -> None:
    # accessible-pygments (a dependency of furo) calls logging.basicConfig at
    # INFO when imported, so every library's INFO lines (numexpr's thread
    # count, say) would print during the build. Sphinx's own messages do not go
    # through the root logger.
    logging.getLogger().setLevel(logging.WARNING)


def setup(app: Any) -> None:
    app.connect("builder-inited", _quiet_root_logger)

