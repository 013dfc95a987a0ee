"""Sphinx configuration of the documentation site: `python -m sphinx docs docs/_build/html` (README)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "docs" / "_ext")]

project = "shuttle-hil"
author = "the shuttle-hil authors"
copyright = "2026, the shuttle-hil authors (MIT)"
extensions = [
    "myst_parser",
    "sphinxarg.ext",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "generated_pages",  # docs/_ext: the pages whose content comes from the sources (DBC, exit codes, ...)
]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3
html_theme = "furo"
smartquotes = False  # code and messages quoted as the program prints them
html_title = "shuttle-hil"
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True  # `params=DEFAULT`, not its whole repr
# only the project's own pages are checked (`-b linkcheck`, tests/test_docs.py): no network
linkcheck_ignore = [r"https?://.*"]

os.environ.setdefault("NUMEXPR_MAX_THREADS", str(os.cpu_count()))  # else numexpr logs a line at import
