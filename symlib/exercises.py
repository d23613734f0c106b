"""Checks for the course's exercises: the reader's function against the library's, on random inputs.

Each ``check_*`` helper draws random inputs from a seeded generator, calls the reader's function
and the library's on them and compares the results. It prints a one-line verdict and returns True
when they agree; otherwise it raises ``AssertionError`` with the first failing input, the expected
and the received values, and a hint. A reader's function that still raises
``NotImplementedError`` (the student stub) is reported as "not done yet" and the error is
re-raised, so the notebook shows where to start.

Every check takes `seed`, the seed of the generator that draws its inputs, and most take `atol`,
the absolute tolerance of the comparison (each check fixes its relative tolerance); each returns
True or raises ``AssertionError``. The docstrings below describe `seed` and `atol` only where a
check gives them a meaning of its own.

All lengths are in normalized shape units (the units of the transformation space).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from symlib import langevin as _langevin
from symlib import space as _space
from symlib.symmetry import reflect_points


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


# --- chapters 1 to 7 --------------------------------------------------------------------------
def check_mean_shift_step(fn, n_trials=5, seed=0, atol=1e-4):
    """Check a Gaussian mean-shift step against `symlib.langevin.mean_shift_step`.

    Parameters
    ----------
    fn : callable
        ``fn(x (p, d), votes (n, d), bandwidth) -> (p, d)``: the kernel-weighted mean of the votes
        around each x, with kernel exp(-|x - y|^2 / bandwidth^2) (paper eq. langevin-dynamic).
    n_trials : int
        Random problems (12 particles, 150 votes in [-1, 1]^d, d = 2 and 3 in turn, bandwidths
        0.05 to 1).
    """
    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        # fixed sizes, so that the library's jitted step compiles once per dimension
        d = 2 + trial % 2
        x = rng.uniform(-1, 1, (12, d))
        votes = rng.uniform(-1, 1, (150, d))
        bandwidth = float(rng.uniform(0.05, 1.0))
        got = _call(fn, "Mean-shift step", x, votes, bandwidth)
        expected = _langevin.mean_shift_step(x, votes, bandwidth)
        _compare("Mean-shift step", got, expected, {"x": x, "bandwidth": bandwidth}, atol, 1e-4,
                 "Weights are exp(-|x - y_i|^2 / h^2) normalized to sum to 1 over the votes; "
                 "subtract the largest exponent before exp to avoid underflow.")
    return _verdict("Mean-shift step", n_trials)


def check_langevin_step(fn, n_trials=6, seed=0, atol=1e-4):
    """Check one Euclidean Langevin step against the library's (paper Section 3.1, Algorithm 1).

    Without noise (beta = 0) the reader's step is compared with
    ``symlib.langevin.langevin_step`` on ``EuclideanSpace(2)``. With noise, the reader's step is
    given the noise `eps` explicitly, so it is compared with the same step assembled from the
    library's parts: ``EuclideanSpace(2).walk`` for the noise move and
    ``symlib.langevin.mean_shift_step`` for the score (the library draws its own noise inside
    `langevin_step`).

    Parameters
    ----------
    fn : callable
        ``fn(x (p, 2), votes (n, 2), sigma, alpha, beta, eps (p, 2)) -> (p, 2)``, Algorithm 1's
        order: first the noise move x' = x + sqrt(2 alpha) beta eps, then the score move
        x' + alpha * score(x'), with score(x) = (weighted mean of the votes - x) / sigma^2 and
        weights exp(-|x - y_i|^2 / sigma^2).
    n_trials : int
        Trials alternate beta = 0, 0.5 and 1.
    """
    rng = np.random.default_rng(seed)
    euclid = _space.EuclideanSpace(2)
    for trial in range(n_trials):
        x = rng.uniform(-1, 1, (12, 2)).astype(np.float32)
        votes = rng.uniform(-1, 1, (150, 2)).astype(np.float32)
        sigma = float(rng.uniform(0.1, 0.8))
        alpha = float(rng.uniform(0.1, 1.0)) * sigma**2
        beta = (0.0, 0.5, 1.0)[trial % 3]
        eps = rng.standard_normal(x.shape).astype(np.float32)
        got = _call(fn, "Langevin step", x, votes, sigma, alpha, beta, eps)
        if beta == 0:
            key = jax.random.PRNGKey(seed * 1000 + trial)
            expected = _langevin.langevin_step(euclid, x, votes, sigma, alpha, beta, key)
        else:
            moved = np.asarray(euclid.walk(x, np.sqrt(2.0 * alpha) * beta * eps))
            mean = np.asarray(_langevin.mean_shift_step(moved, votes, sigma))
            expected = np.asarray(euclid.walk(moved, alpha / sigma**2 * (mean - moved)))
        _compare("Langevin step", got, expected,
                 {"x": x, "sigma": sigma, "alpha": alpha, "beta": beta}, atol, 1e-4,
                 "Move by sqrt(2 alpha) * beta * eps first, then evaluate the score at the moved "
                 "point and add alpha times it.")
    return _verdict("Langevin step", n_trials)


def check_embed(fn, n_cases=500, seed=0, atol=1e-5):
    """Check the embedding of point pairs against `symlib.space.embed` (paper eq. sym_emb).

    Parameters
    ----------
    fn : callable
        ``fn(p (n, d), q (n, d), k) -> T (n, d)``: T = n (sign(l) k + l) with
        n = (p - q)/|p - q|, l = (p + q)/2 . n.
    n_cases : int
        Random pairs in [-1, 1]^d, d = 2 and 3, for two values of k.
    """
    rng = np.random.default_rng(seed)
    for d in (2, 3):
        for k in (0.3, 0.5):
            p, q = _random_pairs(rng, n_cases, d)
            got = _call(fn, "Embedding", p, q, k)
            expected = _space.embed(p, q, k)
            _compare("Embedding", got, expected, {"p": p, "q": q, "k": k}, atol, 1e-5,
                     "The normal points from q to p; the offset l is the midpoint's component "
                     "along it, and the shift is +k when l >= 0, -k when l < 0.")
    return _verdict("Embedding", 4 * n_cases)


def check_to_plane(fn, n_cases=500, seed=0, atol=1e-5):
    """Check the inverse of the embedding against `symlib.space.to_plane`.

    Parameters
    ----------
    fn : callable
        ``fn(x (n, d), k) -> (normals (n, d), offsets (n,))`` for points |x| >= k: the plane
        {y : normal . y = offset} that x stands for, with offset >= 0.
    n_cases : int
    """
    rng = np.random.default_rng(seed)
    for d in (2, 3):
        k = 0.3 if d == 2 else 0.5
        p, q = _random_pairs(rng, n_cases, d)
        x = np.asarray(_space.embed(p, q, k), dtype=float)
        normals, offsets = _call(fn, "Inverse embedding", x, k)
        exp_n, exp_o = _space.to_plane(x, k)
        for part, got, expected in (("normals", normals, exp_n), ("offsets", offsets, exp_o)):
            _compare(f"Inverse embedding ({part})", got, expected, {"x": x, "k": k}, atol, 1e-5,
                     "The normal is x / |x| and the offset |x| - k.")
        # the round trip: the plane found must swap the pair
        back = np.stack([reflect_points(p[i:i + 1], exp_n[i], exp_o[i])[0] for i in range(5)])
        np.testing.assert_allclose(back, q[:5], atol=1e-4)
    return _verdict("Inverse embedding", 2 * n_cases)


def _check_2d_distance(fn, exercise, library, n_cases, seed, atol, rtol, hint):
    """Compare ``fn(x (2,), y (2,), k)`` with ``library(x, y, k)`` on pairs outside the disc."""
    rng = np.random.default_rng(seed)
    for k in (0.3, 0.6):
        x, y = _outside_points(rng, n_cases, k), _outside_points(rng, n_cases, k)
        got = np.array([float(d) for d in _each(fn, exercise, (x, y), k)])
        expected = library(x.astype(np.float32), y.astype(np.float32), k)
        _compare(exercise, got, expected, {"x": x, "y": y, "k": k}, atol, rtol, hint)
    return _verdict(exercise, 2 * n_cases)


def check_outside_distance(fn, n_cases=300, seed=0, atol=1e-4):
    """Check the 2D outside term against `symlib.space.outside_distance`.

    Parameters
    ----------
    fn : callable
        ``fn(x (2,), y (2,), k) -> float``: the length of the shortest path from x to y that does
        not enter the open disc |z| < k (straight, or tangent + arc + tangent). Called one pair at
        a time, so plain Python with ``if`` is fine.
    n_cases : int
        Random pairs with k <= |x|, |y| <= 2, for k = 0.3 and 0.6.
    """
    return _check_2d_distance(
        fn, "Outside distance", _space.outside_distance, n_cases, seed, atol, 1e-4,
        "The segment clears the disc when its closest point to the origin is at least k away (or "
        "lies outside the segment); otherwise go tangent, arc, tangent: sqrt(|x|^2 - k^2) + "
        "sqrt(|y|^2 - k^2) + k (angle - arccos(k/|x|) - arccos(k/|y|)).")


def check_through_distance(fn, n_cases=200, seed=0, atol=2e-3):
    """Check a 2D through term, min over |z| = k of |x - z| + |y + z|, against the library's.

    Compared with ``symlib.space.through_distance(x, y, k, through="paper")``.

    Parameters
    ----------
    fn : callable
        ``fn(x (2,), y (2,), k) -> float``, e.g. by brute force over many points of the circle.
    n_cases : int
    atol : float
        A brute-force minimum over N points of the circle is too large by O((k / N)^2 |x|).
    """
    return _check_2d_distance(
        fn, "Through distance", functools.partial(_space.through_distance, through="paper"),
        n_cases, seed, atol, 1e-3,
        "Minimise |x - z| + |y + z| over z = k (cos t, sin t); note the plus sign: the path jumps "
        "from z to the glued point -z.")


def mean_shift_vs_langevin(mean_shift_fn, votes, init, bandwidth, n_steps=5, seed=0):
    """Run mean-shift and noise-free Langevin side by side and measure the gap at every step.

    From the same particles, one step of `mean_shift_fn` and one
    ``symlib.langevin.langevin_step`` on ``EuclideanSpace(2)`` with beta = 0 and
    alpha = bandwidth^2 (paper eq. langevin-dynamic) are taken; the chain continues from the
    Langevin result.

    Parameters
    ----------
    mean_shift_fn : callable
        ``fn(x (p, 2), votes (n, 2), bandwidth) -> (p, 2)``, e.g.
        ``symlib.langevin.mean_shift_step``.
    votes : array, shape (n, 2)
    init : array, shape (p, 2)
    bandwidth : float
        h = sigma.
    n_steps : int
    seed : int
        Seeds the (unused, beta = 0) noise keys.

    Returns
    -------
    gaps : array, shape (n_steps,)
        max over particles of |mean-shift step - Langevin step| at each step.
    moves : array, shape (n_steps,)
        max over particles of the length of the Langevin step, for scale.
    """
    euclid = _space.EuclideanSpace(2)
    x = np.asarray(init, dtype=np.float32)
    gaps, moves = [], []
    for t in range(n_steps):
        key = jax.random.fold_in(jax.random.PRNGKey(seed), t)
        lang = np.asarray(_langevin.langevin_step(euclid, x, votes, bandwidth, bandwidth**2, 0.0,
                                                  key))
        ms = np.asarray(mean_shift_fn(x, np.asarray(votes), bandwidth), dtype=float)
        gaps.append(float(np.abs(ms - lang).max()))
        moves.append(float(np.linalg.norm(lang - x, axis=1).max()))
        x = lang
    return np.array(gaps), np.array(moves)


def check_field(fn, n_cases=40, seed=0, atol=2e-4):
    """Check the Riemannian field g_sigma at one point against `symlib.langevin.field`.

    Parameters
    ----------
    fn : callable
        ``fn(x (2,), votes (n, 2), sigma, k) -> (2,)``: with d_i, grad_i from
        ``symlib.space.geodesic_and_grad(x, votes, k)``,
        g = -sum_i w_i d_i grad_i / |grad_i|^2, w = softmax(-d^2 / sigma^2) (paper Section 3.3).
    n_cases : int
        Random points, each against 200 random votes of the 2D reflection space, k = 0.3 and 0.5,
        sigma from 0.03 to 0.3.
    """
    rng = np.random.default_rng(seed)
    for k in (0.3, 0.5):
        space = _space.ReflectionSpace(2, k)
        votes = _random_votes(rng, 200, k)
        x = _random_votes(rng, n_cases, k)
        sigma = float(rng.uniform(0.03, 0.3))
        got = np.stack([np.asarray(g, dtype=float).reshape(-1)
                        for g in _each(fn, "Field", (x,), votes, sigma, k)])
        expected = np.asarray(_langevin.field(space, x, votes, sigma))
        _compare("Field", got, expected, {"x": x, "sigma": sigma, "k": k}, atol, 1e-3,
                 "Weights are softmax(-d^2 / sigma^2) over the votes (subtract the largest logit); "
                 "each vote contributes -d grad / |grad|^2, the move that would reach it.")
    return _verdict("Field", 2 * n_cases)


def check_annealed_level(fn, n_trials=3, seed=0, atol=1e-3):
    """Check one annealed level (T Langevin steps at one sigma) against the library's run.

    The library runs ``symlib.langevin.annealed_langevin`` with ``Schedule(sigmas=(sigma,),
    steps_per_level=T, step_size, noise=beta, n_refine=0)`` and the exact engine; the reader's
    function gets the very noise the library draws, so the two must agree step for step.

    Parameters
    ----------
    fn : callable
        ``fn(x (p, 2), votes (n, 2), sigma, step_size, beta, eps (T, p, 2), k) -> (p, 2)``: for
        t = 0 .. T-1, alpha = step_size sigma^2, x' = walk(x, sqrt(2 alpha) beta eps[t]), then
        x = walk(x', step_size * g_sigma(x')) (Algorithm 1; ``symlib.space.walk`` and
        ``symlib.langevin.field``).
    n_trials : int
        Trials alternate beta = 0, 1, 0.5; 16 particles, 300 votes, T = 5, k = 0.3.
    """
    rng = np.random.default_rng(seed)
    k, n_steps = 0.3, 5
    space = _space.ReflectionSpace(2, k)
    for trial in range(n_trials):
        votes = _random_votes(rng, 300, k)
        x = votes[rng.choice(len(votes), 16, replace=False)]
        sigma = float(rng.uniform(0.05, 0.2))
        step_size = float(rng.uniform(0.1, 0.6))
        beta = (0.0, 1.0, 0.5)[trial % 3]
        key = jax.random.PRNGKey(seed * 100 + trial)
        ids = jnp.arange(len(x))
        eps = np.stack([np.asarray(_langevin._noise(key, jnp.full(len(x), t), ids, 2))
                        for t in range(n_steps)])
        schedule = _langevin.Schedule(sigmas=(sigma,), steps_per_level=n_steps,
                                      step_size=step_size, noise=beta, n_refine=0)
        expected = _langevin.annealed_langevin(space, votes, x, schedule, key,
                                               engine="exact").particles
        got = _call(fn, "Annealed level", x, votes, sigma, step_size, beta, eps, k)
        _compare("Annealed level", got, expected,
                 {"x": x, "sigma": sigma, "step_size": step_size, "beta": beta}, atol, 1e-3,
                 "Noise move first, sqrt(2 alpha) beta eps[t] with alpha = step_size sigma^2, "
                 "then the field move step_size * g_sigma at the moved point; both through walk.")
    return _verdict("Annealed level", n_trials)


def check_mirror_support(fn, n_cases=12, seed=0):
    """Check the mirror support of a plane against `symlib.support.mirror_support`.

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), normal (d,), offset, eps) -> bool array (n,)``: True where the
        reflection x - 2 (n.x - offset) n of a point lies within eps of some point of the shape.
    n_cases : int
        Random planes (the mirror axis among them) on a random half-mirrored 2D set.
    """
    from symlib.support import mirror_support

    rng = np.random.default_rng(seed)
    pts = _letter_like(rng)
    for normal, offset in _planes_with_axis(rng, n_cases, 0):
        eps = float(rng.uniform(0.01, 0.05))
        got = np.asarray(_call(fn, "Mirror support", pts, normal, offset, eps)).astype(bool)
        expected = mirror_support(pts, normal, offset, eps)
        # as 0 / 1, compared exactly, one case per point
        _compare("Mirror support", got, expected,
                 {"point": pts, "normal": normal, "offset": offset, "eps": eps}, 0.0, 0.0,
                 "Return one bool per point: reflect every point, then ask a k-d tree for its "
                 "nearest neighbour's distance.")
    return _verdict("Mirror support", n_cases)


def check_rank_by_support(fn, n_trials=5, seed=0):
    """Check a ranking of candidate planes by verified support (mirror support share).

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), planes list of (normal, offset), eps) -> int array (m,)``: the plane
        indices ordered by `symlib.support.mirror_support` share, largest first (ties keep the
        given order).
    n_trials : int
    """
    from symlib.support import mirror_support

    rng = np.random.default_rng(seed)
    for _ in range(n_trials):
        pts = _letter_like(rng)
        planes = _planes_with_axis(rng, 6, 2)
        eps = 0.03
        share = np.array([mirror_support(pts, n, o, eps).mean() for n, o in planes])
        expected = np.argsort(-share, kind="stable")
        got = np.asarray(_call(fn, "Rank by support", pts, planes, eps)).astype(int)
        if got.shape != expected.shape or (got != expected).any():
            raise AssertionError(
                f"Rank by support: expected the order {expected.tolist()} (support shares "
                f"{np.round(share, 3).tolist()}), got {got.tolist()}. Sort by the share of "
                "supported points, largest first, with a stable sort.")
    return _verdict("Rank by support", n_trials)


def check_reflect_mesh(fn, seed=0):
    """Check the mirror image of a mesh: vertices reflected, faces reversed to stay outward.

    Parameters
    ----------
    fn : callable
        ``fn(vertices (v, 3), faces (f, 3), normal (3,), offset) -> (vertices (v, 3),
        faces (f, 3))``. A reflection reverses orientation, so the reflected triangles must list
        their vertices in the opposite order for the face normals to point out of the solid.
    """
    import trimesh

    rng = np.random.default_rng(seed)
    mesh = trimesh.creation.box(extents=[1.0, 0.6, 0.3])
    mesh.apply_translation([0.3, -0.1, 0.2])
    normals = _unit_rows(rng, 4, 3)
    for normal in normals:
        offset = float(rng.uniform(-0.5, 0.5))
        verts, faces = _call(fn, "Reflect mesh", mesh.vertices.copy(), mesh.faces.copy(),
                             normal, offset)
        expected = reflect_points(mesh.vertices, normal, offset)
        _compare("Reflect mesh (vertices)", verts, expected, {"normal": normal}, 1e-9, 1e-9,
                 "Reflect each vertex: x - 2 (n . x - offset) n with a unit normal.")
        out = trimesh.Trimesh(np.asarray(verts), np.asarray(faces), process=False)
        want = mesh.face_normals - 2.0 * (mesh.face_normals @ normal)[:, None] * normal
        _compare("Reflect mesh (face normals)", out.face_normals, want, {"normal": normal},
                 1e-6, 1e-6, "The face normals point inward: reverse the order of each face's "
                 "vertices (faces[:, ::-1]).")
        if out.volume <= 0:
            raise AssertionError("Reflect mesh: the reflected mesh has negative volume; reverse "
                                 "the faces.")
    return _verdict("Reflect mesh", len(normals))


def check_normal_consistency(fn, n_cases=400, seed=0):
    """Check the normal-consistency test of a point pair against the one `symlib.detect` applies.

    Parameters
    ----------
    fn : callable
        ``fn(normal_p (d,), normal_q (d,), plane_normal (d,), max_angle) -> bool``: True when the
        mirror image of normal_p in the plane is within max_angle degrees of normal_q, up to sign
        (sampled normals are often unoriented).
    n_cases : int
        Random pairs in 3D, half of them nearly consistent.
    """
    from symlib.kinds import _normal_consistent

    rng = np.random.default_rng(seed)
    space = _space.ReflectionSpace(3, 0.5)
    votes = np.asarray(space.embed(*_random_pairs(rng, n_cases, 3)), np.float32)
    plane_n = np.asarray(space.to_plane(votes)[0], np.float64)
    a = _unit_rows(rng, n_cases, 3)
    mirrored = a - 2.0 * np.sum(a * plane_n, axis=1, keepdims=True) * plane_n
    b = mirrored + rng.normal(scale=0.25, size=a.shape)
    b[::2] = rng.normal(size=b[::2].shape)
    b *= rng.choice([-1.0, 1.0], (n_cases, 1))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    max_angle = 20.0
    normals = np.concatenate([a, b])
    pairs = np.stack([np.arange(n_cases), n_cases + np.arange(n_cases)], axis=1)
    expected = _normal_consistent(pairs, normals, votes, space, max_angle)
    got = [bool(c) for c in _each(fn, "Normal consistency", (a, b, plane_n), max_angle)]
    # as 0 / 1: True and False compared exactly
    _compare("Normal consistency", got, expected,
             {"normal_p": a, "normal_q": b, "plane_normal": plane_n}, 0.0, 0.0,
             "Reflect normal_p (a direction: no offset), then compare |cos| of the angle with "
             "cos(max_angle).")
    return _verdict("Normal consistency", n_cases)


def check_association(fn, n_trials=4, seed=0, atol=2e-3):
    """Check an association score against `symlib.association_score.association` (Section 4.6).

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), planes list of (normal, offset), eps) -> float``: for each plane the
        share f_j of points whose mirror image lies within eps of a point *other than itself*;
        then the area under S(tau) = share of planes with f_j > tau, tau in [0, 1] (0 for no
        planes).
    n_trials : int
    atol : float
        The library integrates S on a grid of 1001 values of tau.
    """
    from symlib.association_score import association

    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        pts = _letter_like(rng)
        planes = _planes_with_axis(rng, 1 + trial, 0)
        eps = float(rng.uniform(0.01, 0.05))
        got = float(_call(fn, "Association", pts, planes, eps))
        expected = association(pts, planes, eps)
        _compare("Association", np.array([got]), np.array([expected]),
                 {"eps": eps, "planes": len(planes)}, atol, 0.0,
                 "A point on the plane maps onto itself: query the two nearest neighbours and "
                 "skip the point itself. The area under the survival curve is about the mean "
                 "of the fractions.")
    return _verdict("Association", n_trials)


def check_greedy_matching(fn, n_trials=20, seed=0):
    """Check greedy one-to-one matching (precision and recall) against `symlib.metrics`.

    Parameters
    ----------
    fn : callable
        ``fn(pred (m, d + 1), gt (g, d + 1), max_angle, max_offset) -> (precision, recall)``:
        rows ``[*unit_normal, offset]``; predictions in order, each matched to the unmatched
        ground-truth plane of least cost angle / max_angle + offset / max_offset among those with
        angle <= max_angle and offset <= max_offset (`symlib.metrics.plane_distance`, which
        identifies (n, o) with (-n, -o)). Empty sets follow `precision_recall_f1`.
    n_trials : int
        Random 2D problems under the strict protocol (5 degrees, 0.05).
    """
    from symlib.metrics import PROTOCOLS, precision_recall_f1

    max_angle, max_offset, _ = PROTOCOLS["strict"]
    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        g = int(rng.integers(0, 5))
        normals, offsets = _random_planes(rng, g)
        gt = np.column_stack([normals, offsets])
        m = int(rng.integers(0, 6)) if trial else 0
        pick = rng.integers(0, max(g, 1), m)
        angle = np.radians(rng.uniform(0, 8, m)) * rng.choice([-1, 1], m)
        base = gt[pick] if g else np.column_stack(_random_planes(rng, m))
        rot = np.stack([np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)], 1)
        pn = np.einsum("mij,mj->mi", rot.reshape(m, 2, 2), base[:, :2])
        po = base[:, 2] + rng.uniform(-0.08, 0.08, m)
        flip = rng.choice([-1.0, 1.0], (m, 1))
        pred = np.column_stack([pn, po]) * flip
        scores = precision_recall_f1(pred, gt, "strict")
        expected = np.array([scores["precision"], scores["recall"]])
        got = np.asarray(_call(fn, "Greedy matching", pred, gt, max_angle, max_offset),
                         dtype=float).reshape(-1)
        _compare("Greedy matching", got[None], expected[None],
                 {"n_pred": m, "n_gt": g}, 1e-9, 0.0,
                 "Orient each ground-truth normal to agree with the prediction (flip the offset "
                 "with it) before comparing offsets; no predictions and no ground truth scores "
                 "(1, 1), an empty side otherwise scores 0.")
    return _verdict("Greedy matching", n_trials)


# --- chapter 8: applications -----------------------------------------------------------------
def check_rotation_from_pair(fn, n_cases=300, seed=0, atol=1e-4):
    """Check the 2D rotation voted for by a pair of points with normals (`symlib.motions`).

    Compared with ``symlib.motions.RotationSpace(2)``: its `embed` of the pair, read back with
    `to_motion`.

    Parameters
    ----------
    fn : callable
        ``fn(p (2,), q (2,), n_p (2,), n_q (2,)) -> (angle, centre (2,))``: the rotation taking p
        to q and the unit normal n_p to n_q; the angle counter-clockwise in [0, 2 pi), the centre
        on the bisector of p q. Called one pair at a time.
    n_cases : int
        Random pairs in [-1, 1]^2 with random unit normals, angles between 30 and 330 degrees
        (nearer the identity the centre runs off: the library drops those votes).
    atol : float
        The library computes in float32.
    """
    from symlib.motions import RotationSpace

    rng = np.random.default_rng(seed)
    space = RotationSpace(2)
    p, q = _random_pairs(rng, 4 * n_cases, 2)
    n_p, n_q = _unit_rows(rng, 4 * n_cases, 2), _unit_rows(rng, 4 * n_cases, 2)
    turn = np.arctan2(n_p[:, 0] * n_q[:, 1] - n_p[:, 1] * n_q[:, 0], np.sum(n_p * n_q, axis=1))
    keep = np.flatnonzero(np.abs(turn) >= np.radians(30))[:n_cases]
    p, q, n_p, n_q = p[keep], q[keep], n_p[keep], n_q[keep]
    votes, _ = space.embed(p, q, n_p, n_q)
    expected = np.array([np.r_[a, c] for a, c, _ in map(space.to_motion, np.asarray(votes))])
    got = np.array([np.r_[float(angle) % (2 * np.pi), np.asarray(centre, dtype=float).reshape(-1)]
                    for angle, centre in _each(fn, "Rotation from a pair", (p, q, n_p, n_q))])
    hint = ("The angle is the signed angle from n_p to n_q (arctan2 of their cross and dot "
            "products), taken modulo 2 pi; the centre is "
            "(p + q) / 2 + cot(angle / 2) / 2 J (q - p) with J the rotation by +90 degrees, "
            "J (x, y) = (-y, x).")
    _compare("Rotation from a pair", got, expected,
             {"p": p, "q": q, "n_p": n_p, "n_q": n_q}, atol, 1e-4, hint)
    return _verdict("Rotation from a pair", len(keep))


def check_fit_plane(fn, n_trials=12, seed=0, atol=1e-6):
    """Check the least-squares plane of mirror pairs against `symlib.apps.fit_plane`.

    Parameters
    ----------
    fn : callable
        ``fn(p (m, d), q (m, d), prior (d,)) -> (normal (d,), offset)``: the unit normal is the
        leading eigenvector of sum_i (p_i - q_i)(p_i - q_i)^T, oriented so that
        ``normal @ prior >= 0``, and the offset the mean of ``normal @ (p_i + q_i) / 2``
        (Mitra et al. 2007).
    n_trials : int
        Random planes in 2D and 3D in turn; q is the mirror image of p plus noise, 40 to 200
        pairs, and the prior a perturbed copy of the true normal, sometimes flipped.
    """
    from symlib.apps import fit_plane

    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        d = 2 + trial % 2
        m = int(rng.integers(40, 201))
        normal = _unit_rows(rng, 1, d)[0]
        offset = float(rng.uniform(-0.5, 0.5))
        p = rng.uniform(-1, 1, (m, d))
        q = reflect_points(p, normal, offset) + rng.normal(scale=0.02, size=(m, d))
        prior = (normal + rng.normal(scale=0.2, size=d)) * rng.choice([-1.0, 1.0])
        exp_n, exp_o = fit_plane(p, q, prior)
        got_n, got_o = _call(fn, "Plane fit", p, q, prior)
        inputs = {"dimension": d, "pairs": m, "prior": prior}
        hint = ("Take the eigenvector of the largest eigenvalue of D^T D with D = p - q "
                "(np.linalg.eigh sorts them in ascending order), flip it when it points away from "
                "the prior, then average normal . (p + q) / 2.")
        _compare("Plane fit (normal)", np.asarray(got_n, dtype=float)[None], exp_n[None], inputs,
                 atol, 1e-6, hint)
        _compare("Plane fit (offset)", np.array([float(got_o)]), np.array([exp_o]), inputs, atol,
                 1e-6, hint)
    return _verdict("Plane fit", n_trials)
