"""Baselines: Mitra, Guibas and Pauly 2006 voting for reflective symmetries (paper Section 2.2).

`mitra` is the baseline the paper compares against (Tables 1-2): point pairs vote for their
bisector planes, mean-shift finds the modes of the votes, and each mode is verified on the shape by
region growing. `mitra_dbscan` replaces mean-shift by DBSCAN with the parameters of Sander et al.
1998 (the appendix's DBSCAN ablation, Table A3).

The learned baselines of the paper, PRS-Net and E3Sym, need ShapeNet and training; they are not
reproduced here.

Vote representation. A pair (p, q) votes for the plane {x : n @ x == l} with
n = (p - q) / |p - q| and l = n @ (p + q) / 2, and (n, l), (-n, -l) are the same plane. Instead of
choosing a sign (every sign rule has a seam: flipping so that l >= 0 tears the planes through the
origin apart into n and -n; flipping so that n's first component is positive tears apart planes
whose normal is perpendicular to the first axis, such as a horizontal mirror line), each vote is
embedded by the sign-invariant map

    (n, l) -> (upper triangle of n n^T, off-diagonal entries times sqrt 2;  w * l * n),

of dimension d (d + 1) / 2 + d (5 in 2D, 9 in 3D). Both parts are unchanged by (n, l) -> (-n, -l)
and together they determine the plane (n n^T gives n up to sign, l n then gives l), so the
embedding has no seam at all; near a plane it measures sqrt(2) x the angle (radians) and w x the
offset change. A mode is mapped back by the leading eigenvector of its n n^T part. The offset
weight `w` (``offset_weight``, default 1) is in 1 / normalized shape units.

All clustering happens on the normalized shape (`symlib.shapes.normalize`: centred and scaled into
[-1, 1]^d, paper Section 4.5); ``eps`` and the merging tolerances are in normalized shape units,
and the returned planes are mapped back to input coordinates.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import DBSCAN, MeanShift, estimate_bandwidth

from symlib.shapes import normalize
from symlib.support import prepare_verification, verify_planes
from symlib.symmetry import Detection
from symlib.tolerance import default_eps
from symlib.validation import check_count, check_points, check_positive, check_seed, check_share


def _pair_votes(points, n_pairs, rng):
    """Bisector planes of random point pairs: unit normals (m, d) and offsets (m,)."""
    pairs = rng.integers(0, len(points), size=(n_pairs, 2))
    diff = points[pairs[:, 0]] - points[pairs[:, 1]]
    length = np.linalg.norm(diff, axis=1)
    # Coincident points define no plane (paper Section 3.2 discards p == q).
    keep = length > 1e-12
    normals = diff[keep] / length[keep, None]
    mids = 0.5 * (points[pairs[keep, 0]] + points[pairs[keep, 1]])
    return normals, np.einsum("ij,ij->i", normals, mids)


def embed_planes(normals, offsets, offset_weight=1.0):
    """Sign-invariant embedding of planes (see the module docstring).

    Parameters
    ----------
    normals : array, shape (m, d)
        Unit normals.
    offsets : array, shape (m,)
        Offsets along the normals, in normalized shape units.
    offset_weight : float
        Weight w of the offset part, in 1 / normalized shape units.

    Returns
    -------
    array, shape (m, d (d + 1) / 2 + d)
        ``[n_i n_j for i <= j (times sqrt 2 off the diagonal), w l n]``; (n, l) and (-n, -l)
        give the same row.
    """
    normals = np.asarray(normals, dtype=float)
    offsets = np.asarray(offsets, dtype=float)
    d = normals.shape[1]
    iu, ju = np.triu_indices(d)
    weight = np.where(iu == ju, 1.0, math.sqrt(2.0))
    outer = normals[:, iu] * normals[:, ju] * weight
    return np.hstack([outer, offset_weight * offsets[:, None] * normals])


def unembed_plane(row, d, offset_weight=1.0):
    """Plane of an embedded point (a mode or a mean of votes), the inverse of `embed_planes`.

    Parameters
    ----------
    row : array, shape (d (d + 1) / 2 + d,)
    d : int
        Dimension of the shape.
    offset_weight : float
        The weight used by `embed_planes`.

    Returns
    -------
    normal : array, shape (d,)
        Unit normal, its sign chosen so that its largest-magnitude component is positive.
    offset : float
        In normalized shape units.
    """
    row = np.asarray(row, dtype=float)
    iu, ju = np.triu_indices(d)
    weight = np.where(iu == ju, 1.0, math.sqrt(2.0))
    outer = np.zeros((d, d))
    outer[iu, ju] = row[: iu.size] / weight
    outer[ju, iu] = outer[iu, ju]
    # The mean of several n n^T is symmetric positive semi-definite; its leading eigenvector is
    # the average normal direction.
    _, vectors = np.linalg.eigh(outer)
    normal = vectors[:, -1]
    if normal[np.argmax(np.abs(normal))] < 0:
        normal = -normal
    offset = float(row[iu.size :] @ normal) / offset_weight
    return normal, offset


def knee_distance(votes, min_samples, n_probe=5000, rng=None):
    """DBSCAN radius by the k-distance heuristic of Sander et al. 1998.

    The distance of each (probed) vote to its k-th nearest neighbour, k = min_samples - 1 (the
    query counts the vote itself), is sorted in decreasing order; the knee of that curve separates
    the sparse background (left) from the votes inside clusters (right), and its distance is the
    radius. The knee is the point farthest from the chord joining the curve's two ends, with the
    rank scaled to [0, 1] and the *logarithm* of the distance scaled to [0, 1]: vote distances
    span orders of magnitude, and on a linear scale the knee falls inside the background, where
    DBSCAN then chains every vote into one cluster.

    Parameters
    ----------
    votes : array, shape (m, e)
    min_samples : int
        DBSCAN's ``min_samples`` (the point itself included).
    n_probe : int
        Number of votes whose k-distance is measured (against all votes).
    rng : numpy.random.Generator, optional
        Chooses the probed votes.

    Returns
    -------
    float
        The radius, in embedding units.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    votes = np.asarray(votes, dtype=float)
    probe = votes if len(votes) <= n_probe else votes[rng.choice(len(votes), n_probe, False)]
    dist, _ = cKDTree(votes).query(probe, k=min(int(min_samples), len(votes)))
    kdist = np.sort(dist[:, -1])[::-1]
    positive = kdist[kdist > 0]
    if positive.size == 0:
        raise ValueError("votes: all k-distances are zero; the votes have no spread")
    curve = np.log(np.maximum(kdist, positive.min()))
    x = np.linspace(0.0, 1.0, curve.size)
    span = curve[0] - curve[-1]
    y = (curve - curve[-1]) / span if span > 0 else np.zeros_like(curve)
    # Distance to the chord from (0, 1) to (1, 0), up to a constant factor.
    knee = int(np.argmax(np.abs(x + y - 1.0)))
    return float(kdist[knee])


def bin_seeds(votes, bandwidth, max_seeds, min_bin_freq=1):
    """Mean-shift seeds: centres of the fullest grid bins of side `bandwidth`.

    The same seeding as scikit-learn's ``bin_seeding=True``, keeping only the `max_seeds` bins
    holding the most votes (ties by bin order): the run time of mean-shift grows with the number
    of seeds, and a 2D glyph yields hundreds of bins, most of them background.

    Parameters
    ----------
    votes : array, shape (m, e)
    bandwidth : float
        Bin side, in embedding units.
    max_seeds : int
    min_bin_freq : int
        Bins with fewer votes give no seed.

    Returns
    -------
    array, shape (s, e)
        s <= max_seeds seeds, fullest bin first.
    """
    bins, counts = np.unique(np.round(votes / bandwidth).astype(np.int64), axis=0,
                             return_counts=True)
    order = np.argsort(-counts, kind="stable")
    order = order[counts[order] >= min_bin_freq][:max_seeds]
    return bins[order] * bandwidth


def _prepare(points, seed, n_pairs, eps, min_support, offset_weight):
    raw = check_points(points, "points", min_points=3)
    check_count(n_pairs, "n_pairs")
    if eps is not None:
        check_positive(eps, "eps")
    if min_support is not None:
        check_share(min_support, "min_support")
    check_positive(offset_weight, "offset_weight")
    check_seed(seed)
    normalized, normalization = normalize(raw)
    normalized = np.asarray(normalized, dtype=float)
    eps = default_eps(normalized) if eps is None else float(eps)
    rng = np.random.default_rng(int(seed))
    normals, offsets = _pair_votes(normalized, int(n_pairs), rng)
    if len(normals) == 0:
        raise ValueError("points: all sampled pairs coincide; the shape has no extent")
    votes = embed_planes(normals, offsets, offset_weight)
    return raw, normalized, normalization, rng, votes, eps


def _verify(normalized, normalization, candidates, shares, eps, min_support, n_neighbors,
            merge_angle, merge_offset, max_candidates, refine_steps):
    """`verify_planes` of the candidates on the points, tree, graph and chance model prepared once.

    `prepare_verification` grows the chance regions on the graph the candidates' regions grow on
    (the k-nearest-neighbour graph when `n_neighbors` is given). Returns the symmetries and the
    `Chance`.
    """
    if n_neighbors is not None:
        check_count(n_neighbors, "n_neighbors")
    points, tree, neighbors, chance = prepare_verification(normalized, eps, n_neighbors)
    symmetries = verify_planes(points, normalization, candidates, shares, eps, min_support,
                               n_neighbors, merge_angle, merge_offset, max_candidates,
                               check_count(refine_steps, "refine_steps", minimum=0), chance,
                               tree=tree, neighbors=neighbors)
    return symmetries, chance


def _clusters(votes, labels, d, offset_weight):
    """Planes of the clusters of `labels` (>= 0), largest first, with their vote shares."""
    valid = labels >= 0
    if not np.any(valid):
        return [], []
    sizes = np.bincount(labels[valid])
    order = [c for c in np.argsort(-sizes, kind="stable") if sizes[c] > 0]
    planes = [unembed_plane(votes[labels == c].mean(axis=0), d, offset_weight) for c in order]
    return planes, [sizes[c] / len(votes) for c in order]


def mitra(points, *, seed=0, n_pairs=50_000, quantile=0.02, min_support=None, eps=None,
          n_neighbors=None, offset_weight=1.0, max_candidates=30, max_seeds=50, min_bin_freq=5,
          bandwidth_samples=2000, max_iter=100, merge_angle=5.0, merge_offset=0.05, refine_steps=4):
    """Mitra et al. 2006 reflective-symmetry detection by mean-shift voting (paper Section 2.2).

    Steps: normalize the points; draw `n_pairs` random pairs, each voting for its bisector plane
    (`embed_planes`); mean-shift (scikit-learn's `MeanShift`, flat kernel, bandwidth from
    `estimate_bandwidth`) from the fullest bins (`bin_seeds`); rank the modes by the number of
    votes within a bandwidth; refine each of the first `max_candidates` on the shape
    (`symlib.refit.refine_planes`, with the same refit as the Langevin detector, on the same
    points: `symlib.support.prepare_verification` smooths a noisy 2D outline), grow its
    supported region (`mirror_support`, `largest_region`) and keep it if the region holds more
    than chance leaves (and `min_support` of the points, if given;
    `symlib.support.verify_planes`); merge duplicates; map the planes back to input coordinates.

    Parameters
    ----------
    points : array, shape (n, d)
        The shape, in input units.
    seed : int
        Seeds `numpy.random.default_rng` for the pairs and the bandwidth subsample.
    n_pairs : int
        Number of random point pairs; each votes for its bisector plane (pairs of coincident
        points are dropped).
    quantile : float
        Passed to `sklearn.cluster.estimate_bandwidth`: the bandwidth (embedding units) is the
        mean, over `bandwidth_samples` votes, of the distance to the farthest of each vote's
        ``quantile * bandwidth_samples`` nearest neighbours. Small, because most votes are
        background from unrelated pairs (0.02 gives about 0.1 on 2D outlines).
    min_support : float, optional
        The paper's threshold tau on the share of the points in a candidate's largest connected
        supported region, in [0, 1]; by default every candidate whose region is larger than
        chance leaves is kept (`symlib.support.verify_planes`, shared with `symlib.detect`).
    eps : float, optional
        Mirror-support tolerance, in normalized shape units; default
        `symlib.tolerance.default_eps` (spacing- and noise-aware, at least its floor), the same
        tolerance `symlib.detect` verifies with. ``params["eps"]`` records the value used.
    n_neighbors : int, optional
        Grow regions (the candidates' and the chance model's) on the k-nearest-neighbour
        graph with this k; by default on the region graph every detector verifies with
        (`symlib.regions.region_graph`).
    offset_weight : float
        Weight of the offset in the vote embedding (`embed_planes`), 1 / normalized units.
    max_candidates : int
        Verify at most this many clusters, largest first.
    max_seeds : int
        Mean-shift starts from the `max_seeds` fullest grid bins of side bandwidth (`bin_seeds`);
        each seed costs about 25 ms on 50,000 votes.
    min_bin_freq : int
        Bins holding fewer votes give no seed.
    bandwidth_samples : int
        Votes subsampled for `estimate_bandwidth` (it is quadratic in their number).
    max_iter : int
        Mean-shift iterations per seed.
    merge_angle, merge_offset : float
        Two verified planes closer than both (degrees; normalized units) are one symmetry; the
        stronger is kept.
    refine_steps : int
        Refits of each candidate on the shape before verification
        (`symlib.refit.refine_planes`); 0 keeps the modes as found.

    Returns
    -------
    Detection
        Symmetries strongest first (``strength`` = share of points in the verified region,
        ``density`` = share of votes in the mode's cluster), planes in input coordinates;
        ``votes`` holds the embedded votes (embedding of normalized planes, shape
        (m, d (d + 1) / 2 + d)); ``params`` the arguments and the bandwidth used.
    """
    raw, normalized, normalization, rng, votes, eps = _prepare(
        points, seed, n_pairs, eps, min_support, offset_weight)
    check_positive(quantile, "quantile", upper=1.0)
    max_candidates = check_count(max_candidates, "max_candidates")
    d = raw.shape[1]
    bandwidth = estimate_bandwidth(
        votes, quantile=quantile, n_samples=min(int(bandwidth_samples), len(votes)),
        random_state=int(rng.integers(2**31 - 1)))
    if not bandwidth > 0:
        raise ValueError("points: the votes have no spread; the shape is degenerate")
    # cluster_all=False leaves votes farther than a bandwidth from every mode unlabelled, so a
    # cluster's size counts the votes near its mode, not the background assigned to it.
    seeds = bin_seeds(votes, bandwidth, check_count(max_seeds, "max_seeds"),
                      check_count(min_bin_freq, "min_bin_freq"))
    shift = MeanShift(bandwidth=bandwidth, seeds=seeds, cluster_all=False,
                      max_iter=check_count(max_iter, "max_iter"), n_jobs=1)
    labels = shift.fit_predict(votes)
    # The mode itself (not the cluster mean, which a flat kernel of this width blurs) is the plane.
    sizes = np.bincount(labels[labels >= 0], minlength=len(shift.cluster_centers_))
    order = np.argsort(-sizes, kind="stable")
    candidates = [unembed_plane(shift.cluster_centers_[c], d, offset_weight) for c in order]
    shares = [sizes[c] / len(votes) for c in order]
    symmetries, chance = _verify(normalized, normalization, candidates, shares, eps, min_support,
                                 n_neighbors, merge_angle, merge_offset, max_candidates,
                                 refine_steps)
    params = dict(method="mitra", seed=int(seed), n_pairs=int(n_pairs), quantile=quantile,
                  min_support=min_support, **chance.params(), eps=eps, n_neighbors=n_neighbors,
                  offset_weight=offset_weight, max_candidates=max_candidates,
                  max_seeds=max_seeds, min_bin_freq=min_bin_freq,
                  bandwidth_samples=bandwidth_samples,
                  max_iter=max_iter, merge_angle=merge_angle, merge_offset=merge_offset,
                  refine_steps=refine_steps, bandwidth=float(bandwidth), n_clusters=len(candidates))
    return Detection(symmetries=symmetries, points=raw, votes=votes, params=params,
                     normalization=normalization)


def mitra_dbscan(points, *, seed=0, n_pairs=50_000, min_samples=None, dbscan_eps=None,
                 min_support=None, eps=None, n_neighbors=None, offset_weight=1.0,
                 max_candidates=30, n_probe=5000, merge_angle=5.0, merge_offset=0.05,
                 refine_steps=4):
    """Mitra et al. 2006 with DBSCAN in place of mean-shift (paper appendix, Table A3).

    Parameters
    ----------
    points : array, shape (n, d)
        The shape, in input units.
    seed : int
        Seeds `numpy.random.default_rng` for the pairs and the k-distance probe.
    n_pairs : int
        Number of random point pairs.
    min_samples : int, optional
        DBSCAN's ``min_samples``; default 2 e, e the embedding dimension (Sander et al. 1998's
        MinPts = 2 x dimension: 10 in 2D, 18 in 3D).
    dbscan_eps : float, optional
        DBSCAN's radius in embedding units; default the knee of the (log) k-distance curve
        with k = min_samples - 1 (`knee_distance`).
    min_support, eps, n_neighbors, offset_weight, max_candidates, merge_angle, merge_offset
        As in `mitra`.
    refine_steps : int
        As in `mitra`.
    n_probe : int
        Votes whose k-distance is measured for the knee.

    Returns
    -------
    Detection
        As `mitra`; a cluster's plane is the mean of its votes in the embedding, and ``params``
        records ``min_samples`` and ``dbscan_eps``.
    """
    raw, normalized, normalization, rng, votes, eps = _prepare(
        points, seed, n_pairs, eps, min_support, offset_weight)
    max_candidates = check_count(max_candidates, "max_candidates")
    d = raw.shape[1]
    if min_samples is None:
        min_samples = 2 * votes.shape[1]
    min_samples = check_count(min_samples, "min_samples", minimum=2)
    if dbscan_eps is None:
        dbscan_eps = knee_distance(votes, min_samples, int(n_probe), rng)
    dbscan_eps = check_positive(dbscan_eps, "dbscan_eps")
    labels = DBSCAN(eps=dbscan_eps, min_samples=min_samples).fit_predict(votes)
    candidates, shares = _clusters(votes, labels, d, offset_weight)
    symmetries, chance = _verify(normalized, normalization, candidates, shares, eps, min_support,
                                 n_neighbors, merge_angle, merge_offset, max_candidates,
                                 refine_steps)
    params = dict(method="mitra_dbscan", seed=int(seed), n_pairs=int(n_pairs),
                  min_samples=min_samples, dbscan_eps=float(dbscan_eps), min_support=min_support,
                  **chance.params(),
                  eps=eps, n_neighbors=n_neighbors, offset_weight=offset_weight,
                  max_candidates=max_candidates, n_probe=n_probe, merge_angle=merge_angle,
                  merge_offset=merge_offset, refine_steps=refine_steps,
                  n_clusters=len(candidates))
    return Detection(symmetries=symmetries, points=raw, votes=votes, params=params,
                     normalization=normalization)
