"""Sphinx configuration of the course website.

Build it with ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.

The site is built from what is committed: the chapters' ``.ipynb`` files with their stored
outputs (MyST-NB, never executed), the instructor note and the docstrings of ``symlib``. Sphinx
reads only files under ``docs/``, so every build first mirrors the notebooks into
``docs/course/`` (git-ignored): the chapters ``notebooks/NN_*.ipynb`` and the maintainer's
appendices ``notebooks/A<n>_*.ipynb``, found by glob, and ``notebooks/README.md``. The student
copies in ``exercises/`` are not part of the site.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
NOTEBOOKS = ROOT / "notebooks"
COURSE = DOCS / "course"
sys.path.insert(0, str(ROOT))
# nbformat (under MyST-NB) imports jsonschema, which builds ~40 IRI grammars at import when the
# optional rfc3987_syntax is installed (jupyterlab brings it): a sixth of a clean build. No
# notebook field is an IRI, so the build goes without that format check.
sys.modules.setdefault("rfc3987_syntax", None)

import symlib  # noqa: E402  (lazy: this loads none of its modules)
from symlib.course import ANSWER_TAG  # noqa: E402


def chapters():
    """The numbered chapters, in reading order."""
    return sorted(p for p in NOTEBOOKS.glob("*.ipynb") if re.fullmatch(r"\d\d_\w+", p.stem))


def appendices():
    """The maintainer's appendices A1, A2, ..., in order."""
    found = [p for p in NOTEBOOKS.glob("*.ipynb") if re.fullmatch(r"A\d+_\w+", p.stem)]
    return sorted(found, key=lambda p: int(re.match(r"A(\d+)", p.stem).group(1)))


_UP_LINK = re.compile(r"(\]\(|src=[\"'])\.\./")


def _site_notebook(path):
    """The notebook as the site shows it from docs/course/.

    An ``answer`` cell folds behind "Show the answer"; a markdown link up out of notebooks/
    (``../results/x.png``) goes one more level up, to the same file.
    """
    nb = json.loads(path.read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        if cell["cell_type"] == "markdown":
            cell["source"] = _UP_LINK.sub(r"\1../../", "".join(cell["source"]))
        if cell["cell_type"] == "markdown" and ANSWER_TAG in cell["metadata"].get("tags", []):
            body = "".join(cell["source"])
            cell["source"] = ("<details>\n<summary>Show the answer</summary>\n\n"
                              f"{body}\n\n</details>")
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def mirror_course(chapters, appendices):
    """Mirror the chapters, appendices and instructor note into docs/course/.

    A file is rewritten only when its text changes, so an incremental build re-reads only what
    changed, and a notebook removed from notebooks/ disappears from the site.
    """
    COURSE.mkdir(exist_ok=True)
    wanted = {p.name: _site_notebook(p) for p in chapters + appendices}
    wanted["README.md"] = (NOTEBOOKS / "README.md").read_text(encoding="utf-8")
    for stale in COURSE.iterdir():
        if stale.name not in wanted:
            stale.unlink()
    for name, text in wanted.items():
        target = COURSE / name
        if not target.exists() or target.read_text(encoding="utf-8") != text:
            target.write_text(text, encoding="utf-8")


def course_toctrees(chapters, appendices):
    """The toctrees of the chapters and, once there are any, of the appendices (MyST)."""
    blocks = [("Chapters", chapters), ("Maintainer's appendix", appendices)]
    out = []
    for caption, paths in blocks:
        if paths:
            entries = "\n".join(f"course/{p.stem}" for p in paths)
            out.append(f"```{{toctree}}\n:caption: {caption}\n:maxdepth: 1\n\n{entries}\n```\n")
    return "\n".join(out)


CHAPTERS, APPENDICES = chapters(), appendices()  # one look at notebooks/ for the whole build
mirror_course(CHAPTERS, APPENDICES)

project = "symlib"
author = "the symlib authors"
copyright = "the symlib authors (MIT licence)"
release = version = "0.1.0"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
templates_path = ["_templates"]
exclude_patterns = ["_build", "_templates", "**/.ipynb_checkpoints"]
root_doc = "index"

# Notebooks: the committed outputs are the content; nothing is executed.
nb_execution_mode = "off"
# plotly's notebook output carries text/html (a div and plotly.js from its CDN) and may also
# carry application/vnd.plotly.v1+json, which HTML cannot show: text/html must win.
nb_mime_priority_overrides = [
    ("html", "application/vnd.plotly.v1+json", None),
    ("html", "text/html", 25),
]
# MyST-NB parses every mime type of an output before it picks one, and has no parser for
# plotly's JSON; an output with nothing HTML can show still fails the build (mystnb.mime_priority).
suppress_warnings = ["mystnb.unknown_mime_type"]
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# The API reference: one page per module of symlib (docs/api/, written by autosummary).
autosummary_generate = True
autosummary_imported_members = False
autosummary_context = {"symlib_exports": sorted(f"{module}.{name}" for name, module in
                                               symlib._EXPORTS.items())}
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
# Types ("array, shape (n, d)") stay text: as fields they would link each word to an attribute.
napoleon_use_param = False
napoleon_use_rtype = False

html_theme = "sphinx_book_theme"
html_title = "symlib: robust symmetry detection"
# The sidebar shows the open branch only: rendering the whole tree on every page was a third of
# the build's time.
html_theme_options = {"show_toc_level": 2, "home_page_in_toc": True, "collapse_navbar": True}
html_last_updated_fmt = None
html_show_sourcelink = False


_LITERALS = re.compile(r"(``.*?``|`[^`]*`)")


def _escape_bars(app, what, name, obj, options, lines):
    """Let the docstrings' plain-text norms, |x - y|, through reST (not substitutions).

    Inline literals, roles, literal blocks and doctests keep their bars.
    """
    literal_indent = None
    for i, line in enumerate(lines):
        text = line.lstrip()
        indent = len(line) - len(text)
        if literal_indent is not None:
            if not text or indent > literal_indent:
                continue
            literal_indent = None
        if text.startswith(">>>"):
            continue
        parts = _LITERALS.split(line)
        parts[::2] = [part.replace("|", r"\|") for part in parts[::2]]
        lines[i] = "".join(parts)
        if line.rstrip().endswith("::"):
            literal_indent = indent


def _add_course_toctrees(app, docname, source):
    if docname == root_doc:
        toctrees = course_toctrees(CHAPTERS, APPENDICES)
        source[0] = source[0].replace("<!-- course toctrees -->", toctrees)


def _index_always_outdated(app, env, added, changed, removed):
    return [root_doc]


def setup(app):
    """Fill the index's course toctrees from the notebooks on disk; escape docstring bars."""
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("source-read", _add_course_toctrees)
    app.connect("env-get-outdated", _index_always_outdated)
