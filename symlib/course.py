"""The course's notebooks: generate the student exercises and check that everything is in sync.

``notebooks/NN_slug.py`` (jupytext percent format) is the source of each chapter, paired with
``notebooks/NN_slug.ipynb`` (executed, with outputs). An exercise in a chapter is

1. a markdown prompt,
2. a code cell tagged ``solution`` holding exactly one function definition, the worked answer,
3. the next code cell, the check: it calls a ``symlib.exercises.check_*`` helper on that function.

No later cell may use the reader's function; they call the library's implementation, so that the
student version still runs to the end.

``exercises/NN_slug.ipynb`` is the student version, generated from the ``.py`` source: each
solution keeps its signature (and docstring) and its body becomes
``raise NotImplementedError("Exercise N: ...")``; the stub and its check cell are tagged
``raises-exception`` (nbmake then lets them fail); outputs are empty. A markdown cell tagged
``answer`` (the answer to a question the chapter asks) is collapsed in ``notebooks/`` and
replaced by a place for the reader's own answer in the student version.

``notebooks/A<n>_slug.py`` are the maintainer's appendices, outside the numbered arc: paired and
executed like the chapters, without exercises or a student version.

Command line::

    python -m symlib.course exercises   # regenerate exercises/ from notebooks/
    python -m symlib.course check       # exit 1 if exercises/ is stale or a pair disagrees
    python -m symlib.course execute notebooks/05_detection_2d.ipynb [...]   # run in place

``exercises`` and ``check`` take ``--root`` (default: the current directory), the repository
root. ``execute`` runs each notebook top to bottom in a fresh kernel and writes it back with its
outputs, as ``jupyter nbconvert --to notebook --execute --inplace`` does, but with the kernel's
replies polled in one-second slices (`sliced_poll`), because a reply that pyzmq's poller misses
is otherwise seen only when the cell's whole timeout has passed. jupytext, nbformat, nbclient and
jupyter_client come with the ``notebooks`` extra and are imported only inside the functions that
use them.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

SOLUTION_TAG = "solution"
"""Cell tag of a worked answer in notebooks/."""

ALLOW_ERROR_TAG = "raises-exception"
"""nbmake's tag for a cell that may raise."""

ANSWER_TAG = "answer"
"""Cell tag of a markdown answer to a question (a widget's guided question, a "predict, then
run" task). In notebooks/ it is collapsed (``jupyter.source_hidden``); in the student version
it becomes `ANSWER_PLACEHOLDER`."""

ANSWER_PLACEHOLDER = ("**Your answer:** *(write it here; the instructor's copy in notebooks/ "
                      "has ours)*")
"""What an answer cell becomes in exercises/."""

CHAPTER_PATTERN = re.compile(r"^\d\d_[a-z0-9_]+\.py$")
"""File names of chapter sources in notebooks/."""

APPENDIX_PATTERN = re.compile(r"^A\d_[a-z0-9_]+\.py$")
"""File names of the maintainer's appendices in notebooks/ (outside the numbered arc: no
exercises, no student version)."""


@dataclass(frozen=True)
class Exercise:
    """One exercise of a chapter.

    Attributes
    ----------
    number : int
        1, 2, ... in the order of the chapter.
    name : str
        The function the reader writes.
    solution : int
        Index of the solution cell.
    check : int
        Index of the check cell (the next code cell).
    """

    number: int
    name: str
    solution: int
    check: int


def chapter_sources(root="."):
    """Return the chapter sources ``notebooks/NN_*.py`` under the repository root, in order."""
    folder = Path(root) / "notebooks"
    return sorted(p for p in folder.glob("*.py") if CHAPTER_PATTERN.match(p.name))


def appendix_sources(root="."):
    """Return the appendix sources ``notebooks/A<n>_*.py`` under the repository root, in order."""
    folder = Path(root) / "notebooks"
    return sorted(p for p in folder.glob("*.py") if APPENDIX_PATTERN.match(p.name))


def read(path):
    """Read a notebook (``.py`` percent script or ``.ipynb``) with jupytext."""
    import jupytext

    return jupytext.read(str(path))


def _tags(cell):
    return list(cell.get("metadata", {}).get("tags", []))


def _function(source, where):
    """Return the single top-level function definition of a solution cell's source."""
    tree = ast.parse(source)
    defs = [node for node in tree.body if isinstance(node, ast.FunctionDef)]
    if len(tree.body) != 1 or len(defs) != 1:
        raise ValueError(f"{where}: a solution cell must hold exactly one function definition")
    return defs[0]


def find_exercises(nb, where="notebook"):
    """List the exercises of a notebook and validate their structure.

    Parameters
    ----------
    nb : nbformat.NotebookNode
    where : str
        Name used in error messages.

    Returns
    -------
    list of Exercise

    Raises
    ------
    ValueError
        If a solution cell is not one function definition, is not preceded by a markdown prompt,
        is not followed by a check cell calling ``check_*`` on the function, or if a later cell
        uses the reader's function.
    """
    cells = nb.cells
    found = []
    for i, cell in enumerate(cells):
        if cell.cell_type != "code" or SOLUTION_TAG not in _tags(cell):
            continue
        number = len(found) + 1
        here = f"{where}, exercise {number}"
        name = _function(cell.source, here).name
        if i == 0 or cells[i - 1].cell_type != "markdown":
            raise ValueError(f"{here}: the solution cell must follow a markdown prompt")
        after = [j for j in range(i + 1, len(cells)) if cells[j].cell_type == "code"]
        if not after or not re.search(rf"check_\w+\(\s*{name}\b", cells[after[0]].source):
            raise ValueError(f"{here}: the next code cell must call a check_* helper on {name}")
        check = after[0]
        for j in after[1:]:
            if re.search(rf"\b{name}\b", cells[j].source):
                raise ValueError(f"{here}: cell {j} uses the reader's {name}; use the library's")
        found.append(Exercise(number, name, i, check))
    return found


def stub_source(source, number):
    """Turn a solution cell's source into the student's stub.

    Keeps everything up to the end of the signature, and the docstring if there is one, and
    replaces the body by ``raise NotImplementedError("Exercise N: ...")``.
    """
    func = _function(source, f"exercise {number}")
    lines = source.splitlines()
    body = func.body
    has_doc = (isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
               and isinstance(body[0].value.value, str))
    keep = body[0].end_lineno if has_doc else body[0].lineno - 1
    indent = " " * body[0].col_offset
    message = f"Exercise {number}: write {func.name} (see the prompt above)"
    return "\n".join(lines[:keep] + [f'{indent}raise NotImplementedError("{message}")'])


def make_exercise(nb):
    """Return the student version of a chapter (a new notebook; `nb` is not modified).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The chapter with its solutions, as read by :func:`read`.

    Returns
    -------
    nbformat.NotebookNode
        Solutions replaced by stubs, stubs and checks tagged ``raises-exception``, no outputs,
        deterministic cell ids, and only the kernelspec kept in the metadata.
    """
    import nbformat

    exercises = {e.solution: e for e in find_exercises(nb)}
    checks = {e.check for e in exercises.values()}
    out = nbformat.v4.new_notebook()
    kernelspec = nb.metadata.get("kernelspec")
    if kernelspec:
        out.metadata["kernelspec"] = dict(kernelspec)
    for i, cell in enumerate(nb.cells):
        tags = [t for t in _tags(cell) if t != SOLUTION_TAG]
        source = cell.source
        if ANSWER_TAG in tags:
            if cell.cell_type != "markdown":
                raise ValueError(f"cell {i}: an '{ANSWER_TAG}' cell must be markdown")
            source = ANSWER_PLACEHOLDER
        if i in exercises:
            source = stub_source(source, exercises[i].number)
        if i in exercises or i in checks:
            tags = tags + [ALLOW_ERROR_TAG] if ALLOW_ERROR_TAG not in tags else tags
        if cell.cell_type == "code":
            new = nbformat.v4.new_code_cell(source)
        elif cell.cell_type == "markdown":
            new = nbformat.v4.new_markdown_cell(source)
        else:
            new = nbformat.v4.new_raw_cell(source)
        new["id"] = f"cell-{i:03d}"
        if tags:
            new.metadata["tags"] = tags
        out.cells.append(new)
    return out


def exercise_text(source_path):
    """Return the exact text of ``exercises/<name>.ipynb`` for a chapter source."""
    import nbformat

    return nbformat.writes(make_exercise(read(source_path))) + "\n"


def exercise_path(source_path, root="."):
    """Return where the student version of a chapter source goes: ``exercises/NN_slug.ipynb``."""
    return Path(root) / "exercises" / (Path(source_path).stem + ".ipynb")


def generate(root="."):
    """Regenerate ``exercises/`` from ``notebooks/``; return the paths written.

    Student notebooks with no chapter source any more are removed.
    """
    root = Path(root)
    (root / "exercises").mkdir(exist_ok=True)
    written = []
    for src in chapter_sources(root):
        path = exercise_path(src, root)
        path.write_text(exercise_text(src), encoding="utf-8")
        written.append(path)
    for stale in (root / "exercises").glob("*.ipynb"):
        if stale not in written:
            stale.unlink()
    return written


def pair_problems(source_path):
    """List the differences between a chapter's ``.py`` and its ``.ipynb`` (cell types, sources).

    Returns
    -------
    list of str
        Empty when the pair agrees.
    """
    source_path = Path(source_path)
    ipynb = source_path.with_suffix(".ipynb")
    if not ipynb.exists():
        return [f"{ipynb}: missing (jupytext --to ipynb {source_path})"]
    a, b = read(source_path).cells, read(ipynb).cells
    problems = []
    if len(a) != len(b):
        problems.append(f"{ipynb}: {len(b)} cells, {source_path.name} has {len(a)}")
    for i, (ca, cb) in enumerate(zip(a, b, strict=False)):
        if ca.cell_type != cb.cell_type or ca.source.strip() != cb.source.strip():
            problems.append(f"{ipynb}: cell {i} differs from {source_path.name}")
            break
        if SOLUTION_TAG in _tags(ca) and SOLUTION_TAG not in _tags(cb):
            problems.append(f"{ipynb}: cell {i} lost its '{SOLUTION_TAG}' tag")
        if ANSWER_TAG in _tags(cb) and not cb.metadata.get("jupyter", {}).get("source_hidden"):
            problems.append(f"{ipynb}: answer cell {i} is not collapsed (in the .py: "
                            "tags=[\"answer\"] jupyter={\"source_hidden\": true})")
    return problems


def check(root="."):
    """List the course's problems: stale or missing exercises, disagreeing pairs, bad exercises.

    Returns
    -------
    list of str
        Empty when all is in sync.
    """
    root = Path(root)
    problems = []
    sources = chapter_sources(root)
    for src in sources:
        problems += pair_problems(src)
        try:
            expected = exercise_text(src)
        except ValueError as exc:
            problems.append(str(exc))
            continue
        path = exercise_path(src, root)
        if not path.exists():
            problems.append(f"{path}: missing (python -m symlib.course exercises)")
        elif path.read_text(encoding="utf-8") != expected:
            problems.append(f"{path}: stale (python -m symlib.course exercises)")
    for src in appendix_sources(root):
        problems += pair_problems(src)
    names = {exercise_path(s, root).name for s in sources}
    for extra in sorted((root / "exercises").glob("*.ipynb")):
        if extra.name not in names:
            problems.append(f"{extra}: no chapter source in notebooks/")
    return problems


POLL_SLICE = 1.0
"""Longest single wait, in seconds, for a kernel message (`sliced_poll`)."""


def sliced_poll(get_msg):
    """Wrap a kernel channel's async ``get_msg`` so that it waits in slices of `POLL_SLICE` s.

    nbclient waits for a cell's reply with one poll of the kernel's shell socket, as long as the
    cell timeout. pyzmq's asyncio poller now and then misses the wake-up of a message that has
    already arrived (an edge-triggered ZMQ file descriptor; pyzmq issue 1558 describes the
    pattern) and sees it only when the poll times out. A poll that times out looks again at once,
    so slices find such a message within a second; the wrapped wait still returns a message if
    one arrives before its timeout and raises ``queue.Empty`` otherwise. The original is kept as
    ``__wrapped__``.

    Parameters
    ----------
    get_msg : coroutine function
        ``get_msg(channel, timeout=None)``, e.g. ``jupyter_client.channels``'
        ``AsyncZMQSocketChannel.get_msg``.

    Returns
    -------
    coroutine function
        The same call, polling in slices.
    """
    async def get_msg_sliced(self, timeout=None):
        from queue import Empty

        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = POLL_SLICE if deadline is None else deadline - time.monotonic()
            try:
                return await get_msg(self, timeout=max(0.0, min(POLL_SLICE, left)))
            except Empty:
                if deadline is not None and time.monotonic() >= deadline:
                    raise

    get_msg_sliced.__wrapped__ = get_msg
    return get_msg_sliced


def _notebook_client(nb, timeout, kernel, folder):
    """An nbclient ``NotebookClient`` whose kernel client polls its shell channel in slices.

    Only this client's channel is sliced (a subclass, chosen through the kernel manager's
    ``client_factory``); jupyter_client's own classes are left as they are.
    """
    from jupyter_client.asynchronous import AsyncKernelClient
    from jupyter_client.channels import AsyncZMQSocketChannel
    from nbclient import NotebookClient
    from traitlets import Type
    from traitlets.config import Config

    class SlicedShellChannel(AsyncZMQSocketChannel):
        get_msg = sliced_poll(AsyncZMQSocketChannel.get_msg)

    class SlicedKernelClient(AsyncKernelClient):
        shell_channel_class = Type(SlicedShellChannel)

    config = Config({"KernelManager": {"client_factory": SlicedKernelClient}})
    return NotebookClient(nb, timeout=timeout, kernel_name=kernel, config=config,
                          resources={"metadata": {"path": str(folder)}})


def execute(path, timeout=600):
    """Run a notebook top to bottom in a fresh kernel and write it back with its outputs.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.ipynb`` file; it runs in its own folder, as under Jupyter.
    timeout : int
        Seconds a cell may take (every cell of the course takes seconds).

    Returns
    -------
    float
        Seconds the run took.
    """
    import nbformat

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    kernel = nb.metadata.get("kernelspec", {}).get("name", "python3")
    _notebook_client(nb, timeout, kernel, path.parent).execute()
    nbformat.write(nb, path)
    return time.perf_counter() - start


def main(argv=None):
    """Command line: ``exercises``, ``check`` (exit status 1 on problems) and ``execute``."""
    parser = argparse.ArgumentParser(prog="python -m symlib.course", description=__doc__.split(
        "\n\n")[0])
    parser.add_argument("command", choices=("exercises", "check", "execute"))
    parser.add_argument("paths", nargs="*", help="execute: the notebooks to run in place")
    parser.add_argument("--root", default=".", help="repository root (default: .)")
    args = parser.parse_args(argv)
    if args.command == "execute":
        if not args.paths:
            parser.error("execute: name at least one notebook")
        for name in args.paths:
            if not Path(name).is_file():
                print(f"execute: no such notebook: {name}", file=sys.stderr)
                return 2
        for name in args.paths:
            print(f"executed {name} in {execute(name):.1f} s")
        return 0
    if args.paths:
        parser.error(f"{args.command}: takes no paths")
    if not chapter_sources(args.root):
        print(f"no chapter sources under {Path(args.root) / 'notebooks'}", file=sys.stderr)
        return 1
    if args.command == "exercises":
        for path in generate(args.root):
            print(f"wrote {path}")
        return 0
    problems = check(args.root)
    for problem in problems:
        print(problem, file=sys.stderr)
    if not problems:
        print("course: exercises/ and every notebook pair are in sync")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
