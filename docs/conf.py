"""Sphinx configuration of the overact_pin site.

Build (from the repository root)::

    pip install ".[docs]" && sphinx-build -W --keep-going -b html docs docs/_build/html

The API pages, the notebook copies and the paper comparison are generated at every build by
``_ext/overact_docs.py``; intersphinx reads only the inventories vendored in ``_intersphinx/``
(no network access, see ``_intersphinx/README.md``).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import overact_pin  # noqa: E402  (after the path set-up: the version below is the package's)

project = "overact_pin"
author = "overact_pin developers"
copyright = "overact_pin developers"  # noqa: A001  (Sphinx's name)
release = overact_pin.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.doctest",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx.ext.napoleon",
    "myst_nb",
    "sphinxarg.ext",
    "overact_docs",
]

exclude_patterns = ["_build", "_generated", "_intersphinx", "_templates", "**.ipynb_checkpoints",
                    "README.md"]
templates_path = ["_templates"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# -- API: autodoc + autosummary + napoleon (numpy-style docstrings) ---------------------------
# napoleon rather than numpydoc: it also reads the "Example" heading the package uses beside
# "Examples", and renders "Attributes" as fields, not as second descriptions of dataclass fields.
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
napoleon_use_rtype = False
add_module_names = False

# -- Cross-references to the ecosystem, offline only -----------------------------------------
# Each entry is (site the links point to, local inventory). A local file is never fetched, so
# the build does not touch the network; a project with no inventory available offline is left
# out (python-control and Pinocchio: see _intersphinx/README.md).
_INV = DOCS / "_intersphinx"
intersphinx_mapping = {
    "python": ("https://docs.python.org/3/", str(_INV / "python.inv")),
    "numpy": ("https://numpy.org/doc/stable/", str(_INV / "numpy.inv")),
    "scipy": ("https://docs.scipy.org/doc/scipy/reference/", str(_INV / "scipy.inv")),
    "matplotlib": ("https://matplotlib.org/stable/", str(_INV / "matplotlib.inv")),
}

# -- Notebooks: myst-nb, executed at build time (cached between local builds) ------------------
nb_execution_mode = "cache"
nb_execution_cache_path = str(DOCS / "_generated" / "jupyter_cache")
nb_execution_timeout = 180  # [s] per cell, as tests/test_notebooks.py
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_in_temp = True  # a notebook that writes files does not write into docs/
nb_output_stderr = "warn"  # a warning printed by a cell fails the build with -W
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# -- Doctests --------------------------------------------------------------------------------
# Only the ``.. doctest::`` blocks of the pages run here (the getting-started examples); the
# ``>>>`` examples of the docstrings assume their module's namespace and are not collected.
doctest_test_doctest_blocks = ""

# -- HTML ------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"overact_pin {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "icon_links": [],
}
html_static_path: list[str] = []
html_show_sourcelink = False
smartquotes_action = "qe"  # quotes and ellipses only: "--out" in the CLI help stays "--out"

# A short name that several public modules define (``dynamics``, ``identify``, ``allocator``,
# ``lower`` ...) resolves to its first target instead of warning: the API grew sub-packages
# (robot/, spacecraft/, structured/, tuning/) whose members share such names, and -W would turn
# each ambiguous short cross-reference into an error.
suppress_warnings = ["ref.python"]
