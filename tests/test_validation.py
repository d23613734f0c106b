import numpy as np
import pytest

from symlib.validation import (
    check_bool,
    check_choice,
    check_count,
    check_dim,
    check_nonnegative,
    check_normals,
    check_points,
    check_positive,
    check_seed,
    check_share,
)


def test_check_points_returns_float64_copy():
    raw = np.array([[0, 0], [1, 0], [0, 1]], dtype=np.int32)
    out = check_points(raw)
    assert out.dtype == np.float64
    out[0, 0] = 5
    assert raw[0, 0] == 0


@pytest.mark.parametrize(
    "bad, match",
    [
        ([["a", "b"], ["c", "d"], ["e", "f"]], "numeric"),
        (np.ones((3, 2), dtype=bool), "numeric"),
        (np.ones((3, 2)) * 1j, "complex"),
        (np.arange(6.0), r"shape \(n, d\)"),
        (np.ones((2, 3, 2)), r"shape \(n, d\)"),
        (np.random.default_rng(0).random((5, 4)), "dimension"),
        (np.random.default_rng(0).random((5, 1)), "dimension"),
        (np.zeros((0, 2)), "at least 3"),
        (np.zeros((1, 3)), "at least 3"),
        (np.zeros((10, 2)), "distinct"),
        ([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]], "NaN"),
        ([[0.0, 0.0], [1.0, np.inf], [0.0, 1.0]], "NaN or infinite"),
        ([[0.0, 0.0], [1.0]], "numeric array"),
    ],
)
def test_check_points_rejects(bad, match):
    with pytest.raises(ValueError, match=f"points: .*{match}|{match}"):
        check_points(bad)


def test_check_points_names_the_argument_and_honours_options():
    with pytest.raises(ValueError, match="^votes: "):
        check_points(np.zeros((2, 2)), name="votes")
    assert check_points(np.eye(3)[:1], dims=(3,), min_points=1).shape == (1, 3)
    with pytest.raises(ValueError, match="dimension"):
        check_points(np.eye(3), dims=(2,))


@pytest.mark.parametrize("check,value,exc,text", [
    (check_positive, 0.0, ValueError, "x: expected a positive finite number, got 0.0"),
    (check_positive, float("inf"), ValueError, "positive finite"),
    (check_positive, True, TypeError, "x: expected a positive finite number, got bool"),
    (check_positive, "1", TypeError, "got str"),
    (check_nonnegative, -1e-9, ValueError, "non-negative"),
    (check_share, 1.5, ValueError, r"x: expected a share in \[0, 1\], got 1.5"),
    (check_share, None, TypeError, "got NoneType"),
    (check_count, 0, ValueError, "x: expected a positive integer, got 0"),
    (check_count, 2.0, TypeError, "x: expected a positive integer, got float"),
    (check_count, np.bool_(True), TypeError, "got bool"),
    (check_seed, 1.5, TypeError, "x: expected an int, got float"),
    (check_bool, 1, TypeError, "x: expected a bool, got int"),
    (check_dim, 4, ValueError, "x: expected 2 or 3, got 4"),
])
def test_each_check_names_the_argument_and_the_expectation(check, value, exc, text):
    with pytest.raises(exc, match=f"^{text}" if text.startswith("x:") else text):
        check(value, "x")


def test_checks_return_the_value_in_the_form_callers_compute_with():
    assert check_positive(np.float32(0.5), "x") == 0.5 and isinstance(check_positive(2, "x"), float)
    assert check_share(1, "x") == 1.0
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        check_share(1.0, "x", below_one=True)
    assert check_count(np.int64(3), "x") == 3 and isinstance(check_count(np.int64(3), "x"), int)
    assert check_count(0, "x", minimum=0) == 0
    with pytest.raises(ValueError, match="an integer >= 2"):
        check_count(1, "x", minimum=2)
    assert check_seed(-7) == -7
    assert check_choice("fast", "engine", ("fast", "exact")) == "fast"
    with pytest.raises(ValueError, match=r"engine: expected one of \('fast', 'exact'\), got 'gpu'"):
        check_choice("gpu", "engine", ("fast", "exact"))


def test_check_normals_returns_unit_vectors_and_rejects_bad_ones():
    points = np.zeros((3, 2))
    out = check_normals([[3.0, 4.0], [0.0, 2.0], [-1.0, 0.0]], points)
    np.testing.assert_allclose(out, [[0.6, 0.8], [0.0, 1.0], [-1.0, 0.0]])
    with pytest.raises(ValueError, match=r"normals: expected shape \(3, 2\)"):
        check_normals(np.ones((2, 2)), points)
    with pytest.raises(ValueError, match="non-zero"):
        check_normals([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]], points)
    with pytest.raises(ValueError, match="finite"):
        check_normals([[np.nan, 0.0], [0.0, 1.0], [1.0, 0.0]], points)
