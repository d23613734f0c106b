"""Mode extraction after Langevin dynamics (paper Section 3.4).

After the walk the particles sit in tight groups at the modes of the vote density. We cluster them
with scikit-learn's DBSCAN on the premetric (``metric="precomputed"``), so the two antipodal copies
of a plane through the origin (T and -T on the sphere |T| = k) fall into one cluster. The paper
sets DBSCAN to "a very high density and a small distance threshold" because Langevin has already
separated the modes; we use ``eps = 0.5 * kernel_size`` (after the noise-free refinement steps a
converged group is far tighter than that). The paper also asks for a high minimum density, to
drop stragglers, because it reads modes by their vote density. We rank by verified support
instead (`symlib.detect`), which rejects a straggler's plane on the shape itself, so we keep
``min_samples = 1``: a weak partial symmetry that only one or two particles reached is still a
candidate (a larger minimum loses the partial planes of shapes made of parts).

Centroids are computed on the manifold: each member is read as a plane (n, l), oriented to agree
with the cluster's medoid (the planes (n, l) and (-n, -l) are one plane, which is exactly the seam
identification), averaged, and embedded again. Modes whose planes lie within a small angle and
offset of a stronger one are merged (`symlib.planes.same_plane`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from sklearn.cluster import DBSCAN

from symlib.planes import plane_gaps
from symlib.validation import check_count, check_positive

#: DBSCAN radius in units of the kernel size, and its minimum cluster size.
DBSCAN_EPS = 0.5
DBSCAN_MIN_SAMPLES = 1
#: Modes closer than this (degrees, normalized units) are one symmetry.
MERGE_ANGLE = 2.0
MERGE_OFFSET = 0.02


@dataclass(frozen=True)
class Mode:
    """One extracted mode, in normalized shape units.

    Attributes
    ----------
    point : array, shape (d,)
        The centroid in the transformation space.
    normal : array, shape (d,)
        Unit normal of the plane it stands for.
    offset : float
        Offset of the plane (normalized units, >= 0).
    count : int
        Particles in the cluster.
    density : float
        Vote density at the mode: mean over votes of exp(-d^2 / sigma^2).
    """

    point: np.ndarray
    normal: np.ndarray
    offset: float
    count: int
    density: float


def _pad_rows(a, minimum=8):
    """`a` (m, d) padded with copies of its first row to a power-of-two row count.

    JAX compiles an eager operation once per input shape; the number of clusters and of their
    members changes from shape to shape, so without padding every detection would compile a
    handful of small kernels again. Callers slice the first m rows of the result.
    """
    a = np.asarray(a, np.float32)
    m = len(a)
    size = max(minimum, 1 << max(0, (m - 1).bit_length()))
    if size == m:
        return a
    return np.concatenate([a, np.repeat(a[:1], size - m, axis=0)])


def particle_planes(space, particles):
    """The plane each particle stands for, as float64 arrays.

    Parameters
    ----------
    space : symlib.space.ReflectionSpace
    particles : array, shape (p, d)
        Normalized units.

    Returns
    -------
    normals : array, shape (p, d)
        Unit normals.
    offsets : array, shape (p,)
        Normalized units.
    """
    particles = np.asarray(particles, np.float32).reshape(-1, space.dim)
    if len(particles) == 0:
        return np.zeros((0, space.dim)), np.zeros(0)
    return _planes(space, particles)


def _planes(space, points):
    """`space.to_plane` on (m, d) points, padded (see `_pad_rows`); float64 arrays."""
    m = len(points)
    normals, offsets = space.to_plane(jnp.asarray(_pad_rows(points)))
    return np.asarray(normals, np.float64)[:m], np.asarray(offsets, np.float64)[:m]


def pairwise_geodesic(space, points):
    """Symmetric premetric matrix between particles.

    Parameters
    ----------
    space : transformation space
    points : array, shape (p, d)

    Returns
    -------
    array, shape (p, p)
        d(x_i, x_j), symmetrized by the elementwise minimum with its transpose (the two are
        equal up to float32 rounding) and with an exact zero diagonal, as DBSCAN expects.
    """
    n = len(points)
    x = jnp.asarray(_pad_rows(points), jnp.float32)
    dist = np.asarray(space.geodesic(x[:, None, :], x[None, :, :]), dtype=np.float64)[:n, :n]
    dist = np.minimum(dist, dist.T)
    np.fill_diagonal(dist, 0.0)
    return np.maximum(dist, 0.0)


def _orient(normals, offsets, reference):
    """Flip (n, l) to (-n, -l) where that agrees better with the reference normal."""
    flip = normals @ reference < 0
    sign = np.where(flip, -1.0, 1.0)
    return normals * sign[:, None], offsets * sign


def cluster_centroid(space, members, medoid):
    """Centroid of particles that stand for nearly the same plane, computed on the manifold.

    Parameters
    ----------
    space : ReflectionSpace
    members : array, shape (m, d)
    medoid : array, shape (d,)
        The member with the least total distance to the others.

    Returns
    -------
    array, shape (d,)
        The embedding of the mean plane (seam-safe: members on either side of the seam of a
        plane through the origin are oriented alike before averaging).
    """
    normals, offsets = _planes(space, members)
    ref_n = _planes(space, np.asarray(medoid)[None])[0][0]
    return _mean_plane(space, normals, offsets, ref_n)


def _mean_plane(space, normals, offsets, ref_n):
    """`cluster_centroid` from the members' planes and the medoid's normal."""
    normals, signed = _orient(normals, offsets, ref_n)
    n = normals.mean(axis=0)
    n /= np.linalg.norm(n)
    lval = float(signed.mean())
    scale = (space.k if lval >= 0 else -space.k) + lval
    return (n * scale).astype(np.float32)


def vote_density(space, points, votes, sigma):
    """Kernel density of the votes at `points`: mean_i exp(-d(x, y_i)^2 / sigma^2).

    Parameters
    ----------
    space : transformation space
    points : array, shape (m, d)
    votes : array, shape (n, d)
    sigma : float

    Returns
    -------
    array, shape (m,)
    """
    m = len(points)
    x = jnp.asarray(_pad_rows(points), jnp.float32)
    votes = np.asarray(votes, np.float32)
    n = len(votes)
    chunk = 16384
    out = np.zeros(len(x))
    for start in range(0, n, chunk):
        y = votes[start : start + chunk]
        valid = np.ones(chunk, np.float32)
        if len(y) < chunk:  # pad the last chunk too, with zero weight
            valid[len(y):] = 0.0
            y = np.concatenate([y, np.repeat(y[:1], chunk - len(y), axis=0)])
        out += np.asarray(_density_chunk(space, x, jnp.asarray(y), jnp.asarray(valid),
                                         float(sigma)), np.float64)
    return out[:m] / n


@partial(jax.jit, static_argnums=(0,))
def _density_chunk(space, x, y, valid, sigma):
    d = space.geodesic(x[:, None, :], y[None])
    return jnp.sum(valid[None] * jnp.exp(-(d * d) / sigma**2), axis=1)


def extract_modes(space, particles, votes, kernel_size, *, eps=None, min_samples=None,
                  density=True):
    """Cluster converged particles into modes (paper Section 3.4).

    Parameters
    ----------
    space : ReflectionSpace
    particles : array, shape (p, d)
        Final particles (normalized units).
    votes : array, shape (n, d)
        The votes (for the density at each mode).
    kernel_size : float
        The final noise level sigma_L (normalized units).
    eps : float, optional
        DBSCAN radius (default ``DBSCAN_EPS * kernel_size``).
    min_samples : int, optional
        DBSCAN minimum cluster size (default ``DBSCAN_MIN_SAMPLES``).
    density : bool
        Compute each mode's vote density (one pass over the votes per mode); when False it is
        NaN, and `vote_density` can be called later for the modes that matter.

    Returns
    -------
    list of Mode
        Sorted by particle count, largest first, near-duplicates merged.
    """
    particles = np.asarray(particles, np.float32)
    eps = DBSCAN_EPS * kernel_size if eps is None else check_positive(eps, "eps")
    min_samples = (DBSCAN_MIN_SAMPLES if min_samples is None
                   else check_count(min_samples, "min_samples"))
    if len(particles) == 0:
        return []
    dist = pairwise_geodesic(space, particles)
    labels = DBSCAN(eps=eps, min_samples=min(min_samples, len(particles)),
                    metric="precomputed").fit(dist).labels_
    # every particle's plane at once (`cluster_centroid` for each cluster, without a call per
    # cluster)
    planes_n, planes_l = _planes(space, particles)
    centres, counts = [], []
    for lab in np.unique(labels[labels >= 0]):
        idx = np.flatnonzero(labels == lab)
        medoid = idx[np.argmin(dist[np.ix_(idx, idx)].sum(axis=1))]
        centres.append(_mean_plane(space, planes_n[idx], planes_l[idx], planes_n[medoid]))
        counts.append(len(idx))
    if not centres:
        return []
    centres = np.stack(centres)
    dens = (vote_density(space, centres, votes, kernel_size) if density
            else np.full(len(centres), np.nan))
    normals, offsets = _planes(space, centres)
    angle, gap = plane_gaps(normals, offsets, normals, offsets)
    close = (angle <= MERGE_ANGLE) & (gap <= MERGE_OFFSET)  # `same_plane`, for every pair
    kept = []
    for i in np.argsort(-np.asarray(counts), kind="stable"):
        if not close[i, kept].any():
            kept.append(i)
    return [Mode(centres[i], normals[i], float(offsets[i]), int(counts[i]), float(dens[i]))
            for i in kept]
