"""What every check shares: calling the reader's function, comparing, random inputs."""

from __future__ import annotations

import numpy as np


def _call(fn, exercise, *args):
    try:
        return fn(*args)
    except NotImplementedError:
        print(f"{exercise}: not done yet - write the function above, then run this cell again.")
        raise


def _compare(exercise, got, expected, inputs, atol, rtol, hint):
    """Raise AssertionError naming the first case (leading index) where `got` and `expected` differ.

    `inputs` maps names to the inputs shown in the message; arrays with one row per case are
    shown at the failing row, anything else as it is.
    """
    got = np.asarray(got, dtype=float)
    expected = np.asarray(expected, dtype=float)
    if got.shape != expected.shape:
        raise AssertionError(
            f"{exercise}: wrong shape: expected {expected.shape}, got {got.shape}. {hint}")
    if not np.all(np.isfinite(got)):
        raise AssertionError(f"{exercise}: the result contains NaN or inf. {hint}")
    bad = ~np.isclose(got, expected, atol=atol, rtol=rtol)
    if not bad.any():
        return
    per_case = bad.reshape(len(bad), -1).any(axis=1) if bad.ndim else bad.reshape(1)
    i = int(np.argmax(per_case))
    n = len(per_case)

    def show(value):
        arr = np.asarray(value)
        if arr.ndim and len(arr) == n:
            arr = arr[i]
        return np.array2string(arr, precision=4)

    details = ", ".join(f"{name}={show(value)}" for name, value in inputs.items())
    exp_i = expected[i] if expected.ndim else expected
    got_i = got[i] if got.ndim else got
    raise AssertionError(
        f"{exercise}: {int(per_case.sum())} of {n} cases differ (atol={atol:g}). "
        f"First at {details}: expected {np.array2string(exp_i, precision=5)}, "
        f"got {np.array2string(got_i, precision=5)}. {hint}")


def _each(fn, exercise, columns, *extra):
    """Call `fn` one case at a time, on row i of every array in `columns` followed by `extra`."""
    return [_call(fn, exercise, *(c[i] for c in columns), *extra) for i in range(len(columns[0]))]


def _verdict(exercise, n_cases):
    print(f"{exercise}: correct - agrees with the library on {n_cases} random cases.")
    return True


# --- random inputs -------------------------------------------------------------------------
def _random_pairs(rng, n, d):
    return rng.uniform(-1, 1, (n, d)), rng.uniform(-1, 1, (n, d))


def _unit_rows(rng, n, d):
    v = rng.normal(size=(n, d))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _outside_points(rng, n, k, r_max=2.0):
    return _unit_rows(rng, n, 2) * rng.uniform(k, r_max, (n, 1))


def _random_votes(rng, n, k, spread=1.0):
    return _outside_points(rng, n, k, k + spread).astype(np.float32)


def _letter_like(rng, n=400):
    """A random symmetric-ish 2D point set in [-1, 1]^2: mirrored strokes plus clutter."""
    half = rng.uniform([0.05, -0.9], [0.9, 0.9], (n // 2, 2))
    pts = np.concatenate([half, half * [-1.0, 1.0]])
    pts[: n // 8] = rng.uniform(-1, 1, (n // 8, 2))
    return pts + 0.003 * rng.standard_normal(pts.shape)


def _random_planes(rng, m, d=2):
    return _unit_rows(rng, m, d), rng.uniform(-0.3, 0.3, m)


def _planes_with_axis(rng, m, axis):
    """`m` random 2D planes ``(normal, offset)``, the one at index `axis` the mirror axis x = 0."""
    normals, offsets = _random_planes(rng, m)
    normals[axis], offsets[axis] = [1.0, 0.0], 0.0
    return [(n, float(o)) for n, o in zip(normals, offsets, strict=True)]

