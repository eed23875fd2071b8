"""Sphinx configuration of the granmd manual.

Build (from the repository root, after ``pip install '.[docs]'``)::

    sphinx-build -W --keep-going -b html docs docs/_build/html

Pages are MyST Markdown; the CLI reference comes from the click commands (sphinx-click), the
API pages from the docstrings (autodoc). Files in ``generated/`` are written by commands
(``granmd config --markdown``, ``scripts/*.py --docs``) and included by the pages; they are not
pages themselves.
"""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from granmd import __version__  # noqa: E402

project = "granmd"
author = "granmd developers"
copyright = "granmd developers"
version = release = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx_click"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "generated", "img", "Thumbs.db", ".DS_Store"]

myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True,
                           "exclude-members": "model_config, model_fields, model_computed_fields"}
# pydantic models have long Annotated signatures: types only where a docstring documents them
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"

html_theme = "furo"
html_title = f"granmd {__version__}"
