"""Checks of chapters 1-3: mean-shift and Langevin steps, the Hough embedding, the premetric."""

from __future__ import annotations

import functools

import jax
import numpy as np

from symlib import langevin as _langevin
from symlib import space as _space
from symlib.exercises._common import (
    _call,
    _compare,
    _each,
    _outside_points,
    _random_pairs,
    _unit_rows,
    _verdict,
)
from symlib.symmetry import reflect_points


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


def check_reflect_across_vote(fn, n_trials=8, seed=0, atol=1e-5):
    """Check a reflection across the plane a vote stands for (paper eq. sym_emb, Section 2.2).

    The reader's result is compared with ``symlib.symmetry.reflect_points`` in the plane
    ``symlib.space.to_plane(vote, k)``; for votes made from a pair (p, q), the pair itself is
    among the points, so a correct answer also maps p onto q.

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), vote (d,), k) -> (n, d)``: the points reflected in the plane
        {y : normal . y = offset} that the vote (|vote| >= k) stands for.
    n_trials : int
        Votes of random pairs in [-1, 1]^d (d = 2 and 3 in turn, both signs of the offset) and,
        every fourth trial, a vote on the seam |vote| = k (a plane through the origin).
    """
    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        d = 2 + trial % 2
        k = 0.3 if d == 2 else 0.5
        p, q = _random_pairs(rng, 1, d)
        vote = np.asarray(_space.embed(p, q, k), dtype=float)[0]
        if trial % 4 == 3:
            vote *= k / np.linalg.norm(vote)
            normal, offset = _space.to_plane(vote, k)
            p = rng.uniform(-1, 1, (1, d))
            q = reflect_points(p, np.asarray(normal), float(offset))
        points = np.concatenate([p, rng.uniform(-1, 1, (30, d))])
        got = _call(fn, "Reflection across a vote", points, vote.copy(), k)
        normal, offset = _space.to_plane(vote, k)
        expected = reflect_points(points, np.asarray(normal), float(offset))
        _compare("Reflection across a vote", got, expected,
                 {"vote": vote, "k": k, "points": points}, atol, 1e-5,
                 "The vote T stands for the plane with unit normal T / |T| and offset |T| - k "
                 "(the embedding pushed the plane out by k); then reflect y -> y - 2 (n.y - l) n.")
        np.testing.assert_allclose(np.asarray(got, dtype=float)[0], q[0], atol=1e-4,
                                   err_msg="the reflection must swap the pair that cast the vote")
    return _verdict("Reflection across a vote", n_trials)


def check_seam_walk(fn, n_cases=300, seed=0, atol=1e-4):
    """Check a 2D walk across the seam against `symlib.space.walk` (paper Algorithm 3).

    Parameters
    ----------
    fn : callable
        ``fn(x (2,), v (2,), k) -> (2,)``: x + v if the segment from x to x + v stays outside the
        open disc |z| < k; otherwise -Y + r', where Y is the first point of the circle on the
        segment, r the rest of the move and r' = 2 (r . m) m - r with m = Y / k. Called one move
        at a time, so plain Python with ``if`` is fine.
    n_cases : int
        Random starts with k + 0.01 <= |x| <= k + 0.6 and random moves, about half of them aimed at
        the disc, for k = 0.3 and 0.6. Moves that only graze the circle (closest approach within
        1e-3 of k, where rounding decides whether they cross) are left out.
    """
    rng = np.random.default_rng(seed)
    total = 0
    for k in (0.3, 0.6):
        x = _unit_rows(rng, n_cases, 2) * rng.uniform(k + 0.01, k + 0.6, (n_cases, 1))
        v = rng.normal(scale=0.4, size=(n_cases, 2))
        aimed = rng.uniform(size=n_cases) < 0.5
        v[aimed] = -rng.uniform(1.0, 2.5, (int(aimed.sum()), 1)) * x[aimed] + 0.3 * v[aimed]
        t = np.clip(-(x * v).sum(axis=1) / (v * v).sum(axis=1), 0.0, 1.0)
        keep = np.abs(np.linalg.norm(x + t[:, None] * v, axis=1) - k) > 1e-3
        x, v = x[keep], v[keep]
        got = np.array([np.asarray(e, dtype=float) for e in _each(fn, "Seam walk", (x, v), k)])
        expected = np.asarray(_space.walk(x, v, k), dtype=float)
        _compare("Seam walk", got, expected, {"x": x, "v": v, "k": k}, atol, 1e-4,
                 "Solve |x + t v| = k for the smaller root t; the move crosses when 0 <= t <= 1. "
                 "Then Y = x + t v, m = Y / k, r = (1 - t) v, and the walk ends at "
                 "-Y + 2 (r . m) m - r.")
        total += len(x)
    return _verdict("Seam walk", total)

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


