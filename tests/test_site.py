"""The course website: built once from the committed notebooks (never executed), then read.

The build is the documented command, ``python -m sphinx -W --keep-going -b html docs OUT``, into
a folder of this test run; any warning (a broken docstring, a missing figure, an output with no
mime type HTML can show) fails it. The site's pages are then checked against the sources: every
PNG figure a notebook stores is an image of its page, byte for byte; every module of symlib has
its API page; the instructor note is there; a chapter's page shows its worked solutions, not
the student stubs of exercises/.

Under pytest-xdist the workers share one build (a file lock around a folder of the run).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import pkgutil
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from filelock import FileLock

import symlib

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
CHAPTERS = sorted(p for p in NOTEBOOKS.glob("*.ipynb") if re.fullmatch(r"\d\d_\w+", p.stem))
APPENDICES = sorted((p for p in NOTEBOOKS.glob("*.ipynb") if re.fullmatch(r"A\d+_\w+", p.stem)),
                    key=lambda p: int(re.match(r"A(\d+)", p.stem).group(1)))
BUILD_TIMEOUT = 900


def build_command(out):
    """The README's site command, into `out`, its doctrees beside it."""
    return [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
            "-d", str(Path(out).parent / "doctrees"), str(ROOT / "docs"), str(out)]


@pytest.fixture(scope="session")
def site(tmp_path_factory):
    """The built site's folder; the build's log if it failed."""
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent  # the run's folder, above every worker's own
    out, report = shared / "site" / "html", shared / "site.json"
    with FileLock(str(shared / "site.lock")):
        if not report.exists():
            done = subprocess.run(build_command(out), cwd=ROOT, capture_output=True, text=True,
                                  timeout=BUILD_TIMEOUT)
            report.write_text(json.dumps({"returncode": done.returncode,
                                          "log": done.stdout + done.stderr}))
    result = json.loads(report.read_text())
    if result["returncode"] != 0:
        pytest.fail(f"the site build failed (exit {result['returncode']}):\n"
                    f"{result['log'][-4000:]}")
    return out


class _Page(HTMLParser):
    """The images, links and element ids of an HTML page."""

    def __init__(self, path):
        super().__init__()
        self.images, self.links, self.ids = [], [], set()
        self.feed(path.read_text(encoding="utf-8"))

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "img" and attrs.get("src"):
            self.images.append(attrs["src"])
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])


def _local(page, url):
    """The file a relative URL of `page` names."""
    return (page.parent / unquote(urlsplit(url).path)).resolve()


def _outputs(notebook):
    nb = json.loads(notebook.read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        yield from cell.get("outputs", [])


def _text(value):
    return "".join(value) if isinstance(value, list) else value


@pytest.mark.parametrize("notebook", CHAPTERS + APPENDICES, ids=lambda p: p.stem)
def test_every_figure_of_the_notebook_is_an_image_of_its_page(site, notebook):
    page = site / "course" / f"{notebook.stem}.html"
    assert page.is_file(), f"no page for {notebook.name}"
    shown = set()
    for src in _Page(page).images:
        path = _local(page, src)
        assert path.is_file(), f"{page.name} shows {src}, which is not in the build"
        shown.add(hashlib.sha256(path.read_bytes()).hexdigest())
    figures = [base64.b64decode(_text(out["data"]["image/png"])) for out in _outputs(notebook)
               if "image/png" in out.get("data", {})]
    missing = [i for i, png in enumerate(figures) if hashlib.sha256(png).hexdigest() not in shown]
    assert not missing, (f"{notebook.name}: PNG outputs {missing} (of {len(figures)}) are not "
                         f"images of {page.name}")


@pytest.mark.parametrize("notebook", CHAPTERS + APPENDICES, ids=lambda p: p.stem)
def test_every_plotly_figure_of_the_notebook_is_drawn_on_its_page(site, notebook):
    html = (site / "course" / f"{notebook.stem}.html").read_text(encoding="utf-8")
    for out in _outputs(notebook):
        data = out.get("data", {})
        if "application/vnd.plotly.v1+json" not in data and "plotly-graph-div" not in _text(
                data.get("text/html", "")):
            continue
        assert "text/html" in data, f"{notebook.name}: a plotly output without its text/html"
        for div in re.findall(r'<div id="([^"]+)" class="plotly-graph-div"',
                              _text(data["text/html"])):
            assert f'id="{div}"' in html, f"{notebook.name}: plotly figure {div} not on the page"
        assert re.search(r'<script[^>]+src="[^"]*plotly[^"]*\.js"', html), (
            f"{notebook.name}: the page does not load plotly.js")


def test_the_index_lists_the_chapters_in_order_then_the_appendices(site):
    index = site / "index.html"
    pages = [Path(urlsplit(link).path).stem for link in _Page(index).links
             if urlsplit(link).path.startswith("course/")]
    course = [p.stem for p in CHAPTERS + APPENDICES]
    firsts = [pages.index(stem) for stem in course]  # ValueError: a page the index misses
    assert firsts == sorted(firsts), f"the index's order {pages} is not {course}"
    html = index.read_text(encoding="utf-8")
    assert "Chapters" in html
    assert ("Maintainer&#39;s appendix" in html or "Maintainer's appendix" in html) == bool(
        APPENDICES)


def _modules(path=tuple(symlib.__path__), prefix="symlib."):
    """The public modules under `path`, subpackages too, found without importing them."""
    for module in pkgutil.iter_modules(path, prefix):
        short = module.name.rsplit(".", 1)[1]
        if not short.startswith("_"):
            yield module.name
            if module.ispkg:
                yield from _modules((os.path.join(path[0], short),), module.name + ".")


@pytest.mark.parametrize("module", ["symlib", *_modules()])
def test_every_module_of_symlib_has_its_api_page(site, module):
    page = site / "api" / f"{module}.html"
    assert page.is_file(), f"no API page for {module}"
    assert f"module-{module}" in _Page(page).ids, f"{page.name} does not document {module}"


def test_the_instructor_note_is_a_page(site):
    title = next(line for line in (NOTEBOOKS / "README.md").read_text().splitlines()
                 if line.startswith("# "))[2:].strip()
    page = site / "course" / "README.html"
    assert page.is_file()
    assert title in page.read_text(encoding="utf-8")
    assert "course/README.html" in _Page(site / "index.html").links


class _Text(HTMLParser):
    def __init__(self, path):
        super().__init__()
        self.parts = []
        self.feed(path.read_text(encoding="utf-8"))

    def handle_data(self, data):
        self.parts.append(data)


@pytest.mark.parametrize("notebook", CHAPTERS + APPENDICES, ids=lambda p: p.stem)
def test_the_page_is_the_worked_notebook_not_the_student_copy(site, notebook):
    text = "".join(_Text(site / "course" / f"{notebook.stem}.html").parts)
    assert 'raise NotImplementedError("Exercise' not in text, (
        f"{notebook.stem}.html shows a student stub from exercises/")
    nb = json.loads(notebook.read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        if "solution" in cell["metadata"].get("tags", []):
            last = _text(cell["source"]).strip().splitlines()[-1].strip()
            assert last in text, f"{notebook.stem}.html lacks the worked solution line {last!r}"
    assert not (site / "exercises").exists()
