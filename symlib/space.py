"""The reflection space: where the votes live and the Langevin particles walk.

The reflection space (paper Section 3.2, eq. sym_emb) maps the plane {y : n . y = l} to

    T = n (sign(l) k + l),       |T| = k + |l| >= k,

so every plane is a point outside the open ball of radius `k` (the "invalid region"), and a plane
through the origin (l = 0) is a point of the sphere |T| = k. On that sphere T and -T are the same
plane: the space is the closed exterior of the ball with antipodal points of the sphere glued (the
"seam"). Lengths here are in the units of the embedding, i.e. normalized shape units when the
votes come from a normalized shape (Section 4.5).

This module holds the embedding (:func:`embed`, :func:`to_plane`), the walk across the seam
(:func:`walk`), the pair sampler, and the spaces (:class:`ReflectionSpace`,
:class:`EuclideanSpace`) that bundle them with the premetric of `symlib.premetric` (Section 3.3,
Algorithm 2), whose array forms (:func:`geodesic`, :func:`geodesic_and_grad`,
:func:`outside_distance`, :func:`through_distance`) are importable from here too.

Walking (Algorithm 3)
---------------------
``walk(x, v, k)`` moves x along the straight segment x + s v. If the segment enters the ball, it
stops at the first point Y of the sphere (|Y| = k, unit normal m = Y / k) and the rest of the
move, r = (1 - s) v, continues from the glued point -Y as

    r' = 2 (r . m) m - r,

that is, the tangential component of r flips and the radial one is kept. Why: a plane (m, l) that
moves through the origin keeps its normal rotating and its offset decreasing; with x = (k + l) m
before and x = -(k - l) m after the crossing, dx/ds = l' m + k m' turns into l' m - k m'. Since
r . m < 0 at the entry, the radial part points out of the ball at -Y, so the continuation is a
straight line that never re-enters: one crossing handles any step length, any k, and moves that
would pass through the ball and out of the other side. The path x -> Y, -Y -> target obeys the
reflection law at Y, so it is the minimiser of the through term and
``d(x, walk(x, v)) = |v|`` (as long as the through term is the shorter one).

Interface
---------
Every space (this module's :class:`ReflectionSpace` and :class:`EuclideanSpace`, and the rotation
and translation spaces of `symlib.motions`) follows :class:`TransformationSpace`: ``embed``,
``pair_votes``, ``geodesic``, ``grad_geodesic``, ``geodesic_and_grad``, ``walk``, batched over
leading axes. The module-level functions (``geodesic_and_grad(x, y, k, through)`` ...) are pure
and jitted with `k` as a traced argument; the methods are validating wrappers around them.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import jax
import jax.numpy as jnp
import numpy as np

from symlib.premetric import (
    N_NEWTON,
    THROUGH_MODES,
    _as_float,
    _basis,
    _dot,
    _polar,
    _safe_div,
    _safe_norm,
    _safe_sqrt,
    _unit_or,
    field_terms_polar,
    geodesic,
    geodesic_and_grad,
    geodesic_and_grad_parts,
    outside_distance,
    polar_parts,
    through_distance,
)
from symlib.validation import (
    check_choice,
    check_count,
    check_dim,
    check_points,
    check_positive,
    check_seed,
    check_share,
)

__all__ = [
    "DEGENERATE_TOL", "N_NEWTON", "NEIGHBOURHOOD_SHARE", "THROUGH_MODES", "EuclideanSpace",
    "ReflectionSpace", "TransformationSpace", "embed", "geodesic", "geodesic_and_grad",
    "outside_distance", "through_distance", "to_plane", "walk",
]

DEGENERATE_TOL = 1e-6
"""Pairs with |p - q| below this (normalized shape units) cast no vote."""

#: Local pairs (`_sample_pairs`): the partner is drawn among this share of the shape's points
#: nearest to the first point.
NEIGHBOURHOOD_SHARE = 0.1
#: At most this many neighbour indices are held at once while drawing local pairs.
_NEIGHBOUR_BLOCK = 2_000_000


# --------------------------------------------------------------------------------------------------
# Python-boundary validation


def _concrete(a):
    return not isinstance(a, jax.core.Tracer)


def _check_array(name, a, dim):
    """Validate a concrete array of shape (..., dim) with finite entries; tracers pass through."""
    if not _concrete(a):
        if a.shape[-1:] != (dim,):
            raise ValueError(f"{name}: expected shape (..., {dim}), got {a.shape}")
        return a
    try:
        arr = np.asarray(a)
    except Exception as exc:  # noqa: BLE001 - anything that is not array-like
        raise TypeError(f"{name}: expected an array of numbers, got {type(a).__name__}") from exc
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.number)):
        raise TypeError(f"{name}: expected an array of real numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if arr.ndim < 1 or arr.shape[-1] != dim:
        raise ValueError(f"{name}: expected shape (..., {dim}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, found NaN or inf")
    return a


def _check_pair(names, a, b, dim):
    a = _check_array(names[0], a, dim)
    b = _check_array(names[1], b, dim)
    try:
        np.broadcast_shapes(np.shape(a)[:-1], np.shape(b)[:-1])
    except ValueError:
        raise ValueError(
            f"{names[0]}, {names[1]}: batch shapes {np.shape(a)[:-1]} and {np.shape(b)[:-1]} "
            "do not broadcast"
        ) from None
    return a, b


# --------------------------------------------------------------------------------------------------
# embedding (eq. sym_emb)


@functools.partial(jax.jit, static_argnames=("tol",))
def embed(p, q, k, tol=DEGENERATE_TOL):
    """Embed the plane that reflects p onto q (paper eq. sym_emb).

    Parameters
    ----------
    p, q : array, shape (..., d)
        Point pairs (normalized shape units), broadcast against each other.
    k : float
        Radius of the invalid region.
    tol : float
        Pairs with |p - q| < tol are degenerate (no plane); they map to k e_0 so that nothing is
        NaN. :meth:`ReflectionSpace.pair_votes` drops them.

    Returns
    -------
    array, shape (..., d)
        T = n (sign(l) k + l) with n = (p - q)/|p - q|, l = (p + q)/2 . n and sign(0) = +1, so
        |T| = k + |l|.
    """
    p, q = _as_float(p), _as_float(q)
    diff = p - q
    dist = _safe_norm(diff)
    ok = dist >= tol
    n = _unit_or(diff, jnp.where(ok, dist, 0.0), _basis(p.shape[-1], 0, p.dtype))
    offset = jnp.where(ok, _dot(0.5 * (p + q), n), 0.0)  # l
    scale = jnp.where(offset >= 0, k, -k) + offset
    return n * scale[..., None]


@jax.jit
def to_plane(x, k):
    """Return the plane a point of the reflection space stands for (inverse of :func:`embed`).

    Parameters
    ----------
    x : array, shape (..., d)
        Points of the space (|x| >= k; points inside the ball are projected radially first).
    k : float
        Radius of the invalid region.

    Returns
    -------
    normals : array, shape (..., d)
        Unit normals x / |x|.
    offsets : array, shape (...,)
        |x| - k >= 0, in the units of x; the plane is {y : normal . y = offset}.
    """
    x = _as_float(x)
    u, r = _polar(x, k)
    return u, r - k


# --------------------------------------------------------------------------------------------------
# walking (Algorithm 3)


@jax.jit
def walk(x, v, k):
    """Move x by the displacement v on the reflection space, crossing the seam if needed.

    Parameters
    ----------
    x : array, shape (..., d)
        Start points (|x| >= k; points inside the ball are projected radially first).
    v : array, shape (..., d)
        Displacements (normalized shape units), broadcast against `x`.
    k : float
        Radius of the invalid region.

    Returns
    -------
    array, shape (..., d)
        x + v if the segment stays outside the open ball; otherwise -Y + r', where Y is the first
        point of the sphere on the segment, r the rest of the move and r' = 2 (r . m) m - r with
        m = Y / k (tangential part flipped; module docstring). The radius is clamped to >= k
        against rounding.
    """
    x, v = _as_float(x), _as_float(v)
    dtype = jnp.result_type(x, v)
    x, v = x.astype(dtype), v.astype(dtype)
    x, v = jnp.broadcast_arrays(x, v)
    k = jnp.asarray(k, dtype)
    u, r = _polar(x, k)
    x = r[..., None] * u
    xv, vv = _dot(x, v), _dot(v, v)
    c = jnp.maximum(r * r - k * k, 0.0)
    disc = xv * xv - vv * c
    q = -xv + _safe_sqrt(disc)
    s_hit = c * _safe_div(1.0, q)  # smaller root of |x + s v| = k, in the cancellation-free form
    cross = (xv < 0) & (disc > 0) & (s_hit < 1)
    hit = x + s_hit[..., None] * v
    m = _unit_or(hit, _safe_norm(hit), u)
    rest = (1.0 - s_hit)[..., None] * v
    crossed = -k * m + 2.0 * _dot(rest, m)[..., None] * m - rest
    out = jnp.where(cross[..., None], crossed, x + v)
    # |crossed| >= k and x + v is outside when there is no crossing: this only undoes rounding
    return out * jnp.maximum(1.0, _safe_div(k, _safe_norm(out)))[..., None]


# --------------------------------------------------------------------------------------------------
# pair sampling


def _sample_pairs(points, n_pairs, seed, dim, tol, local_share=0.0):
    """Index pairs (i < j) with |p_i - p_j| >= tol; all pairs if there are few.

    ``round(local_share * n_pairs)`` of them are *local*: i uniform, j uniform among the
    `NEIGHBOURHOOD_SHARE` of the points nearest to p_i (a local pair may repeat another pair).
    The rest are distinct and uniform over all pairs.
    Why: a part holding a share s of the points receives about s^2 of the uniform pairs but about
    s of the local ones, so a part's own symmetry gets votes in proportion to the part.
    """
    pts = check_points(points, "points", dims=(dim,), min_points=2)
    n_pairs = check_count(n_pairs, "n_pairs")
    seed = check_seed(seed)
    check_share(local_share, "local_share")
    n = len(pts)
    total = n * (n - 1) // 2
    n_local = int(round(local_share * n_pairs)) if n_pairs < total else 0
    n_uniform = n_pairs - n_local
    if n_uniform >= total:
        i, j = np.triu_indices(n, 1)
    else:
        rng = np.random.default_rng(seed)
        idx = rng.choice(total, size=n_uniform, replace=False)
        # row i of the strict upper triangle starts at i n - i (i + 1) / 2
        root = np.sqrt(-8.0 * idx + 4.0 * n * (n - 1) - 7)
        i = (n - 2 - np.floor(root / 2.0 - 0.5)).astype(np.int64)
        j = idx + i + 1 - total + (n - i) * (n - i - 1) // 2
    pairs = np.stack([i, j], axis=1).astype(np.int64)
    if n_local:
        pairs = np.concatenate([pairs, _local_pairs(pts, n_local, seed)])
    keep = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1) >= tol
    return pairs[keep]


def _local_pairs(pts, n_pairs, seed):
    """`n_pairs` pairs (i < j): i uniform, j among the nearest `NEIGHBOURHOOD_SHARE` of p_i."""
    from scipy.spatial import cKDTree

    n = len(pts)
    n_near = min(n, max(2, int(round(NEIGHBOURHOOD_SHARE * n))))
    # its own stream, so the uniform pairs of a seed do not depend on the local share
    rng = np.random.default_rng([int(seed), 1])
    first = rng.integers(n, size=n_pairs)
    # rank 0 is the point itself (or a duplicate of it: the tol filter drops those)
    rank = rng.integers(1, n_near, size=n_pairs)
    # each distinct first point's neighbourhood is listed once, a bounded block of them at a time
    tree = cKDTree(pts)
    seeds, which = np.unique(first, return_inverse=True)
    second = np.empty(n_pairs, dtype=np.int64)
    block = max(1, _NEIGHBOUR_BLOCK // n_near)
    for start in range(0, len(seeds), block):
        _, near = tree.query(pts[seeds[start:start + block]], k=n_near, workers=-1)
        near = np.asarray(near).reshape(-1, n_near)
        here = np.flatnonzero((which >= start) & (which < start + block))
        second[here] = near[which[here] - start, rank[here]]
    return np.sort(np.stack([first, second], axis=1), axis=1).astype(np.int64)


# --------------------------------------------------------------------------------------------------
# spaces


@runtime_checkable
class TransformationSpace(Protocol):
    """What the Langevin engine needs from a transformation space (all batched over leading axes).

    ``embed(p, q)`` maps point pairs (..., d) to votes (..., dim); ``pair_votes(points, n_pairs,
    seed)`` samples pairs and returns ``(votes (m, dim), pairs (m, 2))``; ``geodesic(x, y)`` the
    premetric (...,); ``grad_geodesic(x, y)`` its gradient in x (..., dim);
    ``geodesic_and_grad(x, y)`` both at once; ``walk(x, v)`` the move of x by v (..., dim).
    Implementations are hashable (frozen dataclasses) so they can be static arguments of
    ``jax.jit``.
    """

    dim: int

    def embed(self, p, q): ...  # noqa: D102

    def pair_votes(self, points, n_pairs, seed): ...  # noqa: D102

    def geodesic(self, x, y): ...  # noqa: D102

    def grad_geodesic(self, x, y): ...  # noqa: D102

    def geodesic_and_grad(self, x, y): ...  # noqa: D102

    def walk(self, x, v): ...  # noqa: D102


@dataclass(frozen=True)
class ReflectionSpace:
    """The space of reflection planes in R^dim (paper Sections 3.2-3.3, Algorithms 2-3).

    Parameters
    ----------
    dim : int
        2 or 3.
    k : float
        Radius of the invalid region, > 0 (normalized shape units; the paper uses 0.3 in 2D and
        0.5 in 3D).
    through : {"paper", "valid", "fixed"}
        Which through-the-origin term the premetric uses (`symlib.premetric`).

    Notes
    -----
    The methods validate concrete inputs (shape, finiteness, broadcastability; ``ValueError``
    naming the argument) and skip the checks for JAX tracers, so they also work inside ``jax.jit``
    (the instance is hashable and can be a static argument).
    """

    dim: int
    k: float
    through: str = "paper"

    def __post_init__(self):
        object.__setattr__(self, "dim", check_dim(self.dim))
        object.__setattr__(self, "k", check_positive(self.k, "k"))
        check_choice(self.through, "through", THROUGH_MODES)

    @property
    def ball_radius(self):
        """k, the radius of the invalid ball; the fast Langevin engine culls with it.

        Two facts of the premetric's terms that `symlib.langevin` relies on: the through term
        is >= (|x| - k) + (|y| - k) (``tests/test_space.py``), and the outside term equals
        |x - y| wherever the segment x -> y clears the ball, i.e. where the angle between x and
        y is at most arccos(k / |x|) + arccos(k / |y|) (``tests/test_langevin.py``).
        """
        return self.k

    def embed(self, p, q, tol=DEGENERATE_TOL):
        """Votes T(p, q), shape (..., dim); see :func:`embed`."""
        p, q = _check_pair(("p", "q"), p, q, self.dim)
        return embed(p, q, self.k, tol=tol)

    def to_plane(self, x):
        """Return ``(normals (..., dim), offsets (...,))`` of the planes; see :func:`to_plane`."""
        return to_plane(_check_array("x", x, self.dim), self.k)
        """Return ``(normals (..., dim), offsets (...,))`` of the planes; see :func:`to_plane`."""
        return to_plane(_check_array("x", x, self.dim), self.k)

    def pair_votes(self, points, n_pairs, seed, tol=DEGENERATE_TOL, local_share=0.0):
        """Sample point pairs and embed them.

        Parameters
        ----------
        points : array, shape (n, dim)
            The (normalized) shape.
        n_pairs : int
            How many unordered pairs i < j to draw; all n (n - 1) / 2 pairs if there are no more
            than that.
        seed : int
            Seed of ``numpy.random.default_rng``.
        tol : float
            Pairs closer than this (normalized units) are degenerate and dropped, so fewer than
            `n_pairs` votes may come back.
        local_share : float
            The share of the pairs drawn within neighbourhoods, in [0, 1]: the second point among
            the `NEIGHBOURHOOD_SHARE` (10%) of the points nearest to the first. The others are
            distinct pairs drawn uniformly without repetition (the paper draws them all so).
            Local pairs give a part's own symmetry votes in proportion to the part's share s of
            the points, where uniform pairs give it s^2.

        Returns
        -------
        votes : array, shape (m, dim), float32
        pairs : array of int64, shape (m, 2)
            Indices (i, j) into `points` of each vote.
        """
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, tol, local_share)
        pts = jnp.asarray(np.asarray(points, dtype=np.float32))
        votes = embed(pts[pairs[:, 0]], pts[pairs[:, 1]], self.k, tol=tol)
        return votes.astype(jnp.float32), pairs

    def geodesic(self, x, y):
        """Premetric d(x, y), shape (...,); see :func:`geodesic`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return geodesic(x, y, self.k, through=self.through)

    def grad_geodesic(self, x, y):
        """Gradient of d(x, y) in x, shape (..., dim); see :func:`geodesic_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return geodesic_and_grad(x, y, self.k, through=self.through)[1]

    def geodesic_and_grad(self, x, y):
        """``(d (...,), grad_x (..., dim))`` in one pass; see :func:`geodesic_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return geodesic_and_grad(x, y, self.k, through=self.through)

    def geodesic_and_grad_parts(self, xs, ys, term="min"):
        """``(d, [grad_1, ..., grad_d])`` of coordinate lists; see `geodesic_and_grad_parts`.

        Unvalidated: the fast Langevin engine calls it inside ``jax.jit``. `term` picks the
        premetric ("min") or one of its terms ("outside", "through").
        """
        return geodesic_and_grad_parts(xs, ys, self.k, through=self.through, term=term)

    def polar_parts(self, comps):
        """Per-point quantities of coordinate lists; see `symlib.premetric.polar_parts`."""
        return polar_parts(comps, self.k)

    def field_terms_polar(self, px, py, term="min"):
        """The field's per-vote terms of `polar_parts`; see `symlib.premetric.field_terms_polar`.

        Unvalidated: the fast Langevin engine's hot path.
        """
        return field_terms_polar(px, py, self.k, through=self.through, term=term)

    def walk(self, x, v):
        """Move x by v, crossing the seam when needed, shape (..., dim); see :func:`walk`."""
        x, v = _check_pair(("x", "v"), x, v, self.dim)
        return walk(x, v, self.k)


@jax.jit
def _euclid_and_grad(x, y):
    x, y = _as_float(x), _as_float(y)
    diff = x - y
    dist = _safe_norm(diff)
    return dist, _unit_or(diff, dist, 0.0)


@dataclass(frozen=True)
class EuclideanSpace:
    """R^dim with the Euclidean distance: Langevin here is Gaussian mean-shift (Section 3.1).

    Parameters
    ----------
    dim : int
        2 or 3.

    Notes
    -----
    ``geodesic = |x - y|``, ``grad_geodesic = (x - y)/|x - y|`` (0 at x = y), ``walk = x + v``.
    ``embed(p, q) = q - p`` (the displacement, i.e. a translation vote), so the same pair sampler
    serves both spaces.
    """

    dim: int
    #: No antipodal identification: d(x, y) = |x - y| (see `symlib.langevin`'s fast engine).
    antipodal = False

    def __post_init__(self):
        object.__setattr__(self, "dim", check_dim(self.dim))

    def embed(self, p, q):
        """Displacements q - p, shape (..., dim)."""
        p, q = _check_pair(("p", "q"), p, q, self.dim)
        return _as_float(q) - _as_float(p)

    def pair_votes(self, points, n_pairs, seed, tol=DEGENERATE_TOL):
        """Return ``(q - p (m, dim) float32, pairs (m, 2))``; see ReflectionSpace.pair_votes."""
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, tol)
        pts = np.asarray(points, dtype=np.float32)
        return jnp.asarray(pts[pairs[:, 1]] - pts[pairs[:, 0]]), pairs

    def geodesic(self, x, y):
        """|x - y|, shape (...,)."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)[0]

    def grad_geodesic(self, x, y):
        """(x - y)/|x - y| (0 at x = y), shape (..., dim)."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)[1]

    def geodesic_and_grad(self, x, y):
        """``(|x - y| (...,), (x - y)/|x - y| (..., dim))``."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)

    def walk(self, x, v):
        """Return x + v, shape (..., dim)."""
        x, v = _check_pair(("x", "v"), x, v, self.dim)
        return _as_float(x) + _as_float(v)
