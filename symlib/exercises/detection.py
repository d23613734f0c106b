"""Checks of chapters 4-6: the Riemannian field, annealed Langevin, support, 3D detection."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from symlib import langevin as _langevin
from symlib import space as _space
from symlib.exercises._common import (
    _call,
    _compare,
    _each,
    _letter_like,
    _planes_with_axis,
    _random_pairs,
    _random_votes,
    _unit_rows,
    _verdict,
)
from symlib.symmetry import reflect_points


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


