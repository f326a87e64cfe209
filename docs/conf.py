"""Sphinx configuration: ``python -m sphinx -W -b html docs docs/_build/html``.

The API reference (``api/``) is written from the package's ``__all__`` lists before Sphinx
reads anything (``_ext/apigen.py``); the gallery (``auto_examples/``) is built from
``examples/`` by running each script. Both are generated and not kept in git.
"""

from __future__ import annotations

import os
import pathlib
import re
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")
# One BLAS thread for the gallery's examples, set before numpy is first imported: the own-robot
# example took 54.6 s of CPU with OpenBLAS's default threads and 15.2 s with one on this
# loaded 2-core machine (its LSCDE fit and draws are many small products).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import apigen  # noqa: E402
from sphinx.ext import autosummary  # noqa: E402

import statrl_drake  # noqa: E402

apigen.write_api_pages(HERE / "api")


class _SentenceEnds:
    """Where autosummary may end a summary's first sentence: at ". " outside ``literals``.

    Its own pattern also splits inside a literal (``p-hat(. | s, a)``), which leaves the
    summary with an unclosed literal (a warning, so a failed build)."""

    def split(self, text: str) -> list[str]:
        parts, start = [], 0
        for match in re.finditer(r"\.\s+", text):
            if text.count("``", 0, match.start()) % 2 == 0:
                parts.append(text[start : match.start()])
                start = match.end()
        return [*parts, text[start:]]


autosummary.periods_re = _SentenceEnds()
(HERE / "_extra" / "recordings").mkdir(parents=True, exist_ok=True)

project = "statrl_drake"
author = "the statrl_drake authors"
copyright = "2025, the statrl_drake authors"
release = statrl_drake.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "aliases",  # _ext/aliases.py: references to re-exported names link to their entry
]

exclude_patterns = ["_build", "_extra", "examples/README.rst", "**.ipynb_checkpoints"]
templates_path: list[str] = []
html_static_path = ["_static"]
html_extra_path = ["_extra"]
html_css_files = ["custom.css"]

# -- autodoc / autosummary / numpydoc --------------------------------------------------------
autosummary_generate = False  # apigen writes the object pages
autodoc_typehints = "none"  # the numpydoc "Parameters" sections give the types
autodoc_default_options = {"member-order": "bysource"}
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False  # the class template lists members itself
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
add_module_names = False
python_display_short_literal_types = True


# -- gallery ---------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",  # every plot_*.py runs when the docs build
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("matplotlib", "recording_scraper.scrape"),
    "download_all_examples": False,
    "remove_config_comments": False,
    "abort_on_example_error": True,  # an example that raises fails the build
    "show_memory": False,
    "min_reported_time": 1,
    "matplotlib_animations": False,
}

# -- HTML ------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"statrl_drake {release}"
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "collapse_navigation": True,  # a sidebar of 500 API pages on every page is slow to build
    # gallery pages give the width to their code; the rest show their contents on the right
    "secondary_sidebar_items": {"auto_examples/*": []},
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"index": [], "getting_started": [], "reproducing": []}
html_show_sourcelink = False
