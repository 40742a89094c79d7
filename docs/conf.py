"""Sphinx configuration of the skgru documentation.

Build it from the project's root with::

    sphinx-build -W --keep-going -b html docs docs/_build/html

The gallery scripts in ``examples/`` run during the build. Set
``SKGRU_DOCS_QUICK=1`` to run them at a reduced size (the test suite does), and
``SKGRU_MIT_WALKING`` to the path of ``motion.mat`` for the motion example.
"""

import re
import sys
from pathlib import Path

import skgru

DOCS_DIR = Path(__file__).resolve().parent
# Local extensions (the gallery's GIF scraper).
sys.path.insert(0, str(DOCS_DIR / "_ext"))

# -- Project -----------------------------------------------------------------

project = "skgru"
author = "the skgru developers"
copyright = "the skgru developers"
release = skgru.__version__
version = re.match(r"\d+(\.\d+)?", release).group(0)

# -- General -----------------------------------------------------------------

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]
root_doc = "index"
default_role = "obj"
# References to scikit-learn, numpy or matplotlib objects stay plain text: the
# docs build offline, so there is no intersphinx inventory to resolve them.
nitpicky = False

# -- autodoc, autosummary, numpydoc ------------------------------------------

autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": True}
autodoc_typehints = "none"

# autosummary lists the members on each class page; numpydoc would list them a
# second time.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# Checks of skgru's own docstrings that point at real mistakes: a parameter in
# the signature but not in the docstring (PR01) or the other way round (PR02),
# sections out of order (GL07), a public object without a docstring (GL08).
# Style checks (summary punctuation, descriptions of every return value) are
# left out. Objects scikit-learn generates or documents are not skgru's.
numpydoc_validation_checks = {"PR01", "PR02", "GL07", "GL08"}
numpydoc_validation_exclude = {
    r"\.set_\w+_request$",
    r"\.get_metadata_routing$",
    r"\.get_params$",
    r"\.set_params$",
    r"\.set_output$",
    r"\.fit_transform$",
    r"\.__init__$",
    r"\.__sklearn_tags__$",
    # A dataclass: its fields are documented once, as its attributes.
    r"^skgru\.mocap\.BVHMotion$",
}


def _unlink_sklearn_references(app, what, name, obj, options, lines):
    """Keep the text of scikit-learn's cross-references in inherited methods.

    Methods inherited from scikit-learn (``set_output``,
    ``get_metadata_routing``...) refer to labels of scikit-learn's own
    documentation, which do not exist here: they become plain text that says
    where to look.
    """
    module = getattr(obj, "__module__", None) or ""
    if not module.startswith("sklearn"):
        return
    for i, line in enumerate(lines):
        line = re.sub(
            r"(?:\bthe\s+)?:(?:ref|term):`([^`<]+?)\s*<[^`>]+>`", r"scikit-learn's \1", line
        )
        line = re.sub(r":ref:`[^`]+`", "scikit-learn's documentation", line)
        lines[i] = re.sub(r":term:`([^`]+)`", r"\1", line)


# -- sphinx-gallery ----------------------------------------------------------


sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    # Only plot_*.py scripts belong to the gallery (and are run); other scripts
    # in examples/ are documented from the pages that use them.
    "filename_pattern": r"plot_",
    "ignore_pattern": r"^(?!plot_)",
    "doc_module": ("skgru",),
    "backreferences_dir": "generated/backreferences",
    "reference_url": {"skgru": None},
    "reset_modules": ("matplotlib",),
    # GIFs that examples write (skgru.mocap.save_gif) are shown like figures.
    "image_scrapers": ("matplotlib", "gallery_gifs.scrape_gifs"),
    "within_subsection_order": "FileNameSortKey",
    "remove_config_comments": True,
    "download_all_examples": False,
    "show_memory": False,
    "abort_on_example_error": False,
}

# -- HTML --------------------------------------------------------------------

html_theme = "alabaster"
html_title = f"skgru {release}"
html_static_path = []
html_theme_options = {
    "description": "Recurrent sequence models with a scikit-learn interface",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "240px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}

# -- Pages written by other parts of the project -----------------------------

# The distributed-tuning page is listed in the main toctree and linked from the
# user guide; until its source exists, the entry is left out and the links are
# plain text, so the build does not fail on a missing page.
_OPTIONAL_PAGES = ("distributed",)


def _drop_missing_pages(app, docname, source):
    for page in _OPTIONAL_PAGES:
        if (DOCS_DIR / f"{page}.rst").is_file():
            continue
        if docname == root_doc:
            source[0] = re.sub(rf"(?m)^\s+{page}\s*$\n?", "", source[0])
        # Links to it become plain text.
        source[0] = re.sub(rf":doc:`(?:\.\./)?{page}`", f"the {page} page", source[0])


def setup(app):
    app.connect("source-read", _drop_missing_pages)
    app.connect("autodoc-process-docstring", _unlink_sklearn_references)
