"""The course's notebooks: pairs in sync, first cells that import and seed, exercises up to date.

Executing the notebooks is nbmake's job (pytest collects notebooks/ and exercises/); these tests
check their structure and the generator in `symlib.course`.
"""

import ast
import json
import re
import shutil
from pathlib import Path

import nbformat
import pytest

from symlib import course

ROOT = Path(__file__).resolve().parents[1]
SOURCES = course.chapter_sources(ROOT)
IDS = [p.stem for p in SOURCES]
# chapters and the maintainer's appendices: paired, executed, set up in their first cell
ALL = SOURCES + course.appendix_sources(ROOT)
ALL_IDS = [p.stem for p in ALL]


def test_there_are_chapters():
    # Nine chapters, numbered in reading order.
    assert [p.stem[:2] for p in SOURCES] == ["01", "02", "03", "04", "05", "06", "07", "08", "09"]


@pytest.mark.parametrize("source", ALL, ids=ALL_IDS)
def test_each_percent_script_has_an_agreeing_ipynb(source):
    assert source.with_suffix(".ipynb").exists()
    assert course.pair_problems(source) == []
    a, b = course.read(source), course.read(source.with_suffix(".ipynb"))
    assert [c.source for c in a.cells] == [c.source for c in b.cells]


@pytest.mark.parametrize("source", ALL, ids=ALL_IDS)
def test_the_committed_ipynb_is_executed_with_figures(source):
    nb = json.loads(source.with_suffix(".ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(c["execution_count"] is not None for c in code), "execute the notebook"
    assert not any(o["output_type"] == "error" for c in code for o in c["outputs"])
    images = [o for c in code for o in c["outputs"] if "image/png" in o.get("data", {})]
    assert len(images) >= 3


@pytest.mark.parametrize("source", ALL, ids=ALL_IDS)
def test_first_code_cell_imports_and_seeds(source):
    cells = [c for c in course.read(source).cells if c.cell_type == "code"]
    first = cells[0].source
    tree = ast.parse("\n".join(line for line in first.splitlines() if not line.startswith("%")))
    assert any(isinstance(node, (ast.Import, ast.ImportFrom)) for node in tree.body)
    assert re.search(r"^SEED\s*=\s*\d+", first, re.M), "define SEED in the first cell"
    assert re.search(r"default_rng\(SEED\)|PRNGKey\(SEED\)", first), "seed from SEED"
    # nothing imports or seeds later: the first cell is the whole set-up
    assert not any(re.search(r"^\s*(import|from)\s", c.source, re.M) for c in cells[1:])


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_each_chapter_has_real_exercises(source):
    nb = course.read(source)
    found = course.find_exercises(nb, source.name)
    assert len(found) >= 2
    for ex in found:
        assert re.search(rf"check_\w+\(\s*{ex.name}\b", nb.cells[ex.check].source)
        prompt = nb.cells[ex.solution - 1].source
        assert f"Exercise {ex.number}" in prompt and ex.name in prompt


def test_exercises_folder_is_exactly_what_the_generator_makes():
    assert course.check(ROOT) == []
    for source in SOURCES:
        path = course.exercise_path(source, ROOT)
        assert path.read_text(encoding="utf-8") == course.exercise_text(source)


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_student_versions_have_stubs_tags_and_no_outputs(source):
    nb = nbformat.read(course.exercise_path(source, ROOT), as_version=4)
    solutions = course.find_exercises(course.read(source))
    for ex in solutions:
        stub, check = nb.cells[ex.solution], nb.cells[ex.check]
        assert course.ALLOW_ERROR_TAG in stub.metadata["tags"]
        assert course.ALLOW_ERROR_TAG in check.metadata["tags"]
        assert course.SOLUTION_TAG not in stub.metadata["tags"]
        assert f'raise NotImplementedError("Exercise {ex.number}:' in stub.source
        assert stub.source.startswith(f"def {ex.name}(")
        namespace = {}
        exec(stub.source, namespace)  # the stub defines the function, calling it raises
        with pytest.raises(NotImplementedError, match=f"Exercise {ex.number}"):
            namespace[ex.name](*([None] * namespace[ex.name].__code__.co_argcount))
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


SOLUTION = '''def double(x, factor=2):
    """Return factor times x."""
    y = factor * x
    return y'''


def _chapter(cells):
    nb = nbformat.v4.new_notebook()
    for kind, source, tags in cells:
        cell = (nbformat.v4.new_markdown_cell if kind == "md" else nbformat.v4.new_code_cell)(
            source)
        if tags:
            cell.metadata["tags"] = tags
        nb.cells.append(cell)
    return nb


def test_stub_keeps_signature_and_docstring():
    stub = course.stub_source(SOLUTION, 4)
    assert stub.splitlines()[:2] == SOLUTION.splitlines()[:2]
    assert "factor * x" not in stub
    message = "Exercise 4: write double (see the prompt above)"
    assert stub.endswith(f'raise NotImplementedError("{message}")')
    no_doc = course.stub_source("def f(a,\n      b):\n    return a + b", 1)
    assert no_doc.splitlines()[:2] == ["def f(a,", "      b):"]


def test_find_exercises_enforces_the_structure():
    good = [("code", "import x", None), ("md", "### Exercise 1: write double", None),
            ("code", SOLUTION, ["solution"]), ("code", "check_double(double)", None),
            ("code", "print(library_double(3))", None)]
    (ex,) = course.find_exercises(_chapter(good))
    assert (ex.number, ex.name, ex.solution, ex.check) == (1, "double", 2, 3)
    uses_reader = good + [("code", "print(double(3))", None)]
    with pytest.raises(ValueError, match="uses the reader's double"):
        course.find_exercises(_chapter(uses_reader))
    no_check = good[:3] + [("code", "print(1)", None)]
    with pytest.raises(ValueError, match="check_"):
        course.find_exercises(_chapter(no_check))
    two_defs = [good[1], ("code", SOLUTION + "\n\ndef g():\n    pass", ["solution"]), good[3]]
    with pytest.raises(ValueError, match="exactly one function"):
        course.find_exercises(_chapter(two_defs))
    no_prompt = [good[0], good[2], good[3]]
    with pytest.raises(ValueError, match="markdown prompt"):
        course.find_exercises(_chapter(no_prompt))


def test_make_exercise_tags_and_strips():
    nb = _chapter([("md", "### Exercise 1: write double", None),
                   ("code", SOLUTION, ["solution", "keep"]), ("code", "check_double(double)", None),
                   ("code", "print(2)", None)])
    nb.cells[3].outputs = [nbformat.v4.new_output("stream", text="2\n")]
    out = course.make_exercise(nb)
    assert out.cells[1].metadata["tags"] == ["keep", "raises-exception"]
    assert out.cells[2].metadata["tags"] == ["raises-exception"]
    assert "tags" not in out.cells[3].metadata and out.cells[3].outputs == []
    assert [c.id for c in out.cells] == ["cell-000", "cell-001", "cell-002", "cell-003"]
    assert nb.cells[1].source == SOLUTION  # the input is not modified


def test_an_answer_cell_is_replaced_in_the_student_version():
    nb = _chapter([("md", "Predict: what happens when k = 0.1?", None),
                   ("md", "The seam closes, because ...", ["answer"]),
                   ("code", "x = 1", ["answer"])])
    with pytest.raises(ValueError, match="must be markdown"):
        course.make_exercise(nb)
    nb.cells.pop()
    out = course.make_exercise(nb)
    assert out.cells[1].source == course.ANSWER_PLACEHOLDER
    assert "seam closes" not in nbformat.writes(out)


def test_answer_cells_must_be_collapsed_in_the_instructors_copy(tmp_path):
    import jupytext

    cell = '# %% [markdown] tags=["answer"]{}\n# The seam closes.\n'
    for hidden, expected in (("", 1), (' jupyter={"source_hidden": true}', 0)):
        source = tmp_path / "01_x.py"
        source.write_text("# %%\nx = 1\n\n" + cell.format(hidden))
        jupytext.write(jupytext.read(str(source)), str(source.with_suffix(".ipynb")))
        problems = course.pair_problems(source)
        assert len([p for p in problems if "not collapsed" in p]) == expected


def test_cli_detects_stale_and_regenerates(tmp_path, capsys):
    (tmp_path / "notebooks").mkdir()
    for source in SOURCES[:1]:
        shutil.copy(source, tmp_path / "notebooks" / source.name)
        shutil.copy(source.with_suffix(".ipynb"), tmp_path / "notebooks")
    root = str(tmp_path)
    assert course.main(["check", "--root", root]) == 1  # exercises/ missing
    assert course.main(["exercises", "--root", root]) == 0
    assert course.main(["check", "--root", root]) == 0
    student = course.exercise_path(SOURCES[0], tmp_path)
    student.write_text(student.read_text().replace("NotImplementedError", "ValueError"))
    assert course.main(["check", "--root", root]) == 1
    assert "stale" in capsys.readouterr().err
    course.main(["exercises", "--root", root])
    (tmp_path / "exercises" / "99_orphan.ipynb").write_text("{}")
    assert course.main(["check", "--root", root]) == 1
    course.generate(root)
    assert not (tmp_path / "exercises" / "99_orphan.ipynb").exists()
    # an edited script whose ipynb was not regenerated is reported
    script = tmp_path / "notebooks" / SOURCES[0].name
    script.write_text(script.read_text().replace("# # Chapter 1", "# # Chapter One"))
    course.generate(root)
    problems = course.check(root)
    assert problems and "differs" in problems[0]
