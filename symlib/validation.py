"""Argument checks shared by every public function, with one wording for each kind of mistake.

Every check names the argument and says what was expected: a value of the wrong type (a bool
where a number belongs, a string, a float where a count belongs) raises `TypeError`; a value of
the right type but outside its range, or an array of the wrong shape or with NaN or infinite
entries, raises `ValueError`. Each returns the checked value in the form the caller computes
with (a float, an int, a float64 array), so a call site reads ``k = check_positive(k, "k")``.
"""

from __future__ import annotations

import math

import numpy as np

_REAL = (int, float, np.integer, np.floating)


def _is_number(value):
    return isinstance(value, _REAL) and not isinstance(value, (bool, np.bool_))


def _is_int(value):
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def check_number(value, name, what="a number"):
    """`value` as a float, or TypeError naming `name` if it is not a real number (bools are not)."""
    if not _is_number(value):
        raise TypeError(f"{name}: expected {what}, got {type(value).__name__}")
    return float(value)


def check_positive(value, name, upper=None):
    """`value` as a float if it is a finite number > 0 (and <= `upper` when given)."""
    bound = "" if upper is None else f" at most {upper}"
    what = f"a positive finite number{bound}"
    value = check_number(value, name, what)
    if not (math.isfinite(value) and value > 0 and (upper is None or value <= upper)):
        raise ValueError(f"{name}: expected {what}, got {value!r}")
    return value


def check_nonnegative(value, name):
    """`value` as a float if it is a finite number >= 0."""
    what = "a non-negative finite number"
    value = check_number(value, name, what)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: expected {what}, got {value!r}")
    return value


def check_share(value, name, below_one=False):
    """`value` as a float if it is a share in [0, 1] ([0, 1) with `below_one`)."""
    what = f"a share in [0, {'1)' if below_one else '1]'}"
    value = check_number(value, name, what)
    if not (0 <= value and (value < 1 if below_one else value <= 1)):
        raise ValueError(f"{name}: expected {what}, got {value!r}")
    return value


def check_count(value, name, minimum=1):
    """`value` as an int if it is an integer >= `minimum` (a positive integer by default)."""
    what = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    if not _is_int(value):
        raise TypeError(f"{name}: expected {what}, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name}: expected {what}, got {value!r}")
    return int(value)


def check_seed(seed, name="seed"):
    """`seed` as an int: any integer (NumPy and JAX seeds)."""
    if not _is_int(seed):
        raise TypeError(f"{name}: expected an int, got {type(seed).__name__}")
    return int(seed)


def check_bool(value, name):
    """`value` as a bool, or TypeError if it is not one."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: expected a bool, got {type(value).__name__}")
    return bool(value)


def check_choice(value, name, choices):
    """`value` if it is one of `choices`, else ValueError listing them."""
    if value not in choices:
        raise ValueError(f"{name}: expected one of {tuple(choices)}, got {value!r}")
    return value


def check_dim(dim, name="dim"):
    """`dim` as an int if it is 2 or 3."""
    if not _is_int(dim) or dim not in (2, 3):
        raise ValueError(f"{name}: expected 2 or 3, got {dim!r}")
    return int(dim)


def check_points(points, name="points", dims=(2, 3), min_points=3):
    """Check a point array and return it as a float64 copy.

    Parameters
    ----------
    points : array_like, shape (n, d)
    name : str
        The argument name used in error messages.
    dims : tuple of int
        Accepted dimensions d.
    min_points : int
        Least number of *distinct* points.

    Returns
    -------
    array of float64, shape (n, d)

    Raises
    ------
    ValueError
        For non-numeric input, a rank other than 2, a dimension not in `dims`, fewer than
        `min_points` (distinct) points, or NaN/inf values.
    """
    try:
        arr = np.array(points)
    except Exception as exc:  # ragged nested lists and the like
        raise ValueError(f"{name}: expected a numeric array of shape (n, d), got {exc}") from None
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise ValueError(f"{name}: expected real numbers, got complex values")
    if arr.ndim != 2:
        raise ValueError(f"{name}: expected an array of shape (n, d), got shape {arr.shape}")
    if arr.shape[1] not in dims:
        raise ValueError(f"{name}: expected dimension d in {tuple(dims)}, got d={arr.shape[1]}")
    arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    if len(arr) < min_points:
        raise ValueError(f"{name}: expected at least {min_points} points, got {len(arr)}")
    if min_points > 1 and len(np.unique(arr, axis=0)) < min_points:
        raise ValueError(f"{name}: expected at least {min_points} distinct points")
    return arr


def check_normals(normals, points, name="normals"):
    """Unit normals, one per point: `normals` of shape ``points.shape``, finite and non-zero."""
    try:
        arr = np.asarray(normals, np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected an array of numbers, got {type(normals).__name__}"
                        ) from None
    if arr.shape != np.shape(points):
        raise ValueError(f"{name}: expected shape {np.shape(points)}, got {arr.shape}")
    length = np.linalg.norm(arr, axis=1)
    if not np.all(np.isfinite(arr)) or np.any(length == 0):
        raise ValueError(f"{name}: expected finite non-zero vectors")
    return arr / length[:, None]
