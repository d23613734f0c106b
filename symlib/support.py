"""Verification of a symmetry on the shape: mirror support and its largest connected region.

A reflection T is supported at a point p when T(p) lands within `eps` of some point of the shape
(paper Section 2.1: D(T(R), R) <= eps for the region R). Lengths are in the units of `points`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from symlib.planes import mirror_normal, plane_gap
from symlib.symmetry import Symmetry, reflect_points


def mirror_support(points, normal, offset, eps, tree=None):
    """Which points the reflection in {x : normal @ x == offset} maps within `eps` of the shape.

    Parameters
    ----------
    points : array, shape (n, d)
    normal : array, shape (d,)
    offset : float
    eps : float
        Tolerance, in the units of `points`.
    tree : scipy.spatial.cKDTree, optional
        A tree built on `points`, reused across calls.

    Returns
    -------
    array of bool, shape (n,)
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    # the bound prunes the search; nextafter keeps "<= eps" (the bound itself is excluded)
    dist, _ = tree.query(reflect_points(points, normal, offset), k=1,
                         distance_upper_bound=np.nextafter(eps, np.inf))
    return dist <= eps


def knn_graph(points, n_neighbors=8, tree=None):
    """Each point's `n_neighbors` nearest neighbours (itself first), shape (n, n_neighbors + 1).

    Computed once per shape and passed to `largest_region` / `largest_regions` when many masks
    are grown.
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    return tree.query(points, k=min(n_neighbors + 1, len(points)))[1].reshape(len(points), -1)


#: `spacing_graph`: a point's reach is this many times its distance to its `SPACING_RANK`-th
#: nearest neighbour, and it keeps at most `MAX_NEIGHBORS` neighbours within it.
SPACING_FACTOR = 2.5
MAX_NEIGHBORS = 12


def _spacing_rank(dim):
    """Neighbour whose distance measures the local spacing: the 4th in 2D, the 6th in 3D."""
    return 2 * dim


def spacing_graph(points, factor=SPACING_FACTOR, max_neighbors=MAX_NEIGHBORS, tree=None):
    """Each point's neighbours within a reach set by its local spacing, shape (n, kk).

    Point i reaches the nearest of the points within ``factor * s_i``, where s_i is its
    distance to its 2d-th nearest neighbour (the 4th on a curve in 2D, the 6th on a surface in
    3D): at the default factor about five sample spacings along a curve and three and a half on
    a surface, wherever the sampling is dense or sparse, so a support mask with the few wide gaps
    that i.i.d. samples leave stays one region. Two points are connected when either reaches
    the other (`largest_regions` reads the graph as undirected). Rows hold the point itself
    where they have fewer than kk neighbours, which adds no edge.

    Parameters
    ----------
    points : array, shape (n, d)
    factor : float
        The reach in units of the local spacing.
    max_neighbors : int
        The most neighbours a point keeps (the nearest ones).
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.

    Returns
    -------
    array of int, shape (n, kk)
        kk = min(max_neighbors, n) columns, the point itself first.
    """
    points = np.asarray(points, dtype=float)
    n, dim = points.shape
    tree = cKDTree(points) if tree is None else tree
    kk = min(int(max_neighbors), n)
    dist, idx = tree.query(points, k=kk)
    dist, idx = dist.reshape(n, kk), idx.reshape(n, kk)
    reach = factor * dist[:, min(_spacing_rank(dim), kk - 1)]
    return np.where(dist <= reach[:, None], idx, np.arange(n)[:, None])


def largest_region(points, mask, n_neighbors=8, tree=None, neighbors=None):
    """The largest connected part of `mask` on the k-nearest-neighbour graph of `points`.

    Region growing as in Mitra et al. 2006: two supported points are connected when one is among
    the other's `n_neighbors` nearest neighbours. `largest_regions` with one mask.

    Parameters
    ----------
    points : array, shape (n, d)
    mask : array of bool, shape (n,)
    n_neighbors : int
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.
    neighbors : array of int, shape (n, kk), optional
        A region graph of the points (`knn_graph`, `spacing_graph`), reused across calls; by
        default `knn_graph` with `n_neighbors`.

    Returns
    -------
    array of bool, shape (n,)
    """
    if neighbors is None:
        neighbors = knn_graph(points, n_neighbors, tree)
    return largest_regions(np.asarray(mask, dtype=bool)[None], neighbors)[0]


#: A value of the paper's absolute threshold tau on M(R) = |R| / n (`verify_planes`'
#: ``min_support``); the detectors apply none by default and judge a region against chance
#: instead (`SIGNIFICANCE`), because on a noisy shape random planes alone reach such shares.
MIN_SUPPORT = 0.4

#: A parallel plane within this offset (normalized units) whose region lies at least this much
#: inside a stronger plane's support is a shifted copy of it (see `verify_planes`).
SHIFTED_OFFSET = 0.25
SHIFTED_OVERLAP = 0.8
#: A plane within this angle (degrees) and offset of a stronger one whose region lies at least
#: this much inside the stronger plane's support is a blurred copy of it (see `verify_planes`).
BLURRED_ANGLE = 15.0
BLURRED_OFFSET = 0.15
BLURRED_OVERLAP = 0.5


#: Refits after which `verify_planes` drops candidates below its threshold (see
#: `refine_planes`' ``floor``).
PRUNE_STEPS = 1


def refine_plane(points, normal, offset, eps, steps=3, n_neighbors=8, tree=None, neighbors=None):
    """Refine a candidate plane on the shape, in the spirit of Mitra et al.'s ICP step.

    Each step pairs every point p of the largest region supported within a capture radius
    (``eps * 2 ** (steps - 1 - step)``, halving down to `eps`) with the point q nearest its
    mirror image, and refits the plane to the pairs (`symlib.planes.fit_plane`): the normal is
    the leading eigenvector of sum (p - q)(p - q)^T over pairs at least `eps` apart (pairs
    straddling the plane closely give no stable direction), the offset the mean of
    n @ (p + q) / 2. A mode of the votes is blurred by the bandwidth; this moves it onto the
    symmetry the shape supports. `refine_planes` does the same for many planes at once.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    normal : array, shape (d,)
    offset : float
        Normalized shape units.
    eps : float
        Mirror-support tolerance, normalized shape units.
    steps : int
        Number of refits (0 returns the plane unchanged).
    n_neighbors : int
        For the region growing (`largest_region`).
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.
    neighbors : array of int, optional
        `knn_graph` of the points (default: built with `n_neighbors`).

    Returns
    -------
    normal : array, shape (d,)
        Unit normal, oriented like the input normal.
    offset : float
    """
    tree = cKDTree(points) if tree is None else tree
    neighbors = knn_graph(points, n_neighbors, tree) if neighbors is None else neighbors
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    offset = float(offset)
    for step in range(steps):
        # A capture radius shrinking to eps: a blurred mode (a degree off, say) matches only
        # part of a long symmetric shape within eps, and fitting that part alone stays put.
        radius = eps * 2.0 ** (steps - 1 - step)
        images = points - 2.0 * (points @ normal - offset)[:, None] * normal
        dist, idx = tree.query(images, distance_upper_bound=np.nextafter(radius, np.inf))
        region = largest_region(points, dist <= radius, neighbors=neighbors)
        p, q = points[region], points[idx[region]]
        new = mirror_normal(p, q, normal, eps)
        if new is None:  # too few pairs to set a direction: the plane stays
            break
        normal, offset = new, float(np.mean((p + q) @ new) / 2.0)
    return normal, offset


def _components(masks, neighbors):
    """The supported (mask, point) nodes, row-major, and the connected component of each.

    One graph holds a copy of the shape per mask (no edges between copies), so a single
    `connected_components` call grows every mask's components; they are labelled in the order of
    their first node.
    """
    m, n = masks.shape
    cand, node = np.nonzero(masks)
    if cand.size == 0:
        return cand, node, np.zeros(0, dtype=np.int32)
    # numbering the nodes in row-major order makes the graph's rows come sorted
    local = np.full((m, n), -1, dtype=np.int64)
    local[cand, node] = np.arange(cand.size)
    # neighbours in index order make every row's columns sorted: the graph is then in canonical
    # form, and scipy neither sorts it nor sums duplicates
    cols = local[cand[:, None], np.sort(neighbors, axis=1)[node]]  # -1: neighbour not supported
    keep = cols >= 0
    indptr = np.concatenate([[0], np.cumsum(keep.sum(axis=1))])
    graph = csr_matrix((np.ones(indptr[-1]), cols[keep], indptr), shape=(cand.size, cand.size))
    graph.has_canonical_format = True
    _, lab = connected_components(graph, directed=False)
    return cand, node, lab


def region_labels(masks, neighbors):
    """The connected components of each mask on one shape's region graph (the region grower).

    Two supported points of a mask are connected when one is among the other's neighbours in
    `neighbors`. `largest_regions` keeps the largest component of each mask; a caller that
    weighs components otherwise (`symlib.groundtruth.review_measure`) reads the labels.

    Parameters
    ----------
    masks : array of bool, shape (m, n)
    neighbors : array of int, shape (n, kk)
        A region graph of the shape (`knn_graph`, `spacing_graph`).

    Returns
    -------
    array of int, shape (m, n)
        The component of each supported point, numbered across all masks in the order of the
        component's first point (mask by mask); -1 where a mask is False.
    """
    masks = np.asarray(masks, dtype=bool)
    cand, node, lab = _components(masks, neighbors)
    labels = np.full(masks.shape, -1, dtype=np.int64)
    labels[cand, node] = lab
    return labels


def largest_regions(masks, neighbors):
    """The largest connected part of each of many masks, on one shape's region graph.

    The components are those of `region_labels` (the same arguments); ties go to the component
    with the lowest point index.

    Returns
    -------
    array of bool, shape (m, n)
    """
    masks = np.asarray(masks, dtype=bool)
    out = np.zeros_like(masks)
    cand, node, lab = _components(masks, neighbors)
    if cand.size == 0:
        return out
    sizes = np.bincount(lab)
    # per mask: the largest component (lowest label on ties)
    order = np.lexsort((lab, -sizes[lab], cand))
    first = np.ones(order.size, dtype=bool)
    first[1:] = cand[order][1:] != cand[order][:-1]
    best = np.full(masks.shape[0], -1)
    best[cand[order][first]] = lab[order][first]
    inside = lab == best[cand]
    out[cand[inside], node[inside]] = True
    return out


def _query(tree, images, radius):
    """Nearest point of the tree to each image, within `radius` (inclusive)."""
    shape = images.shape[:-1]
    dist, idx = tree.query(images.reshape(-1, images.shape[-1]),
                           distance_upper_bound=np.nextafter(radius, np.inf), workers=-1)
    return dist.reshape(shape), idx.reshape(shape)


def _reflect_many(points, normals, offsets):
    """Images of the points in each plane, shape (m, n, d)."""
    side = points @ normals.T - offsets[None]  # (n, m)
    return points[None] - 2.0 * side.T[:, :, None] * normals[:, None, :]


def refine_planes(points, normals, offsets, eps, steps=3, tree=None, neighbors=None,
                  n_neighbors=8, floor=None, floor_steps=PRUNE_STEPS):
    """`refine_plane` for many candidate planes at once (the same refits, batched).

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    eps, steps, tree, neighbors, n_neighbors
        As in `refine_plane`.
    floor : float, optional
        After each of the first `floor_steps` refits, stop refining the candidates whose
        largest region at that step's capture radius holds less than this share of the points.
    floor_steps : int

    Returns
    -------
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    alive : array of bool, shape (m,)
        Only when `floor` is given: the candidates that were not dropped.

    Notes
    -----
    The floor is a heuristic, not a bound. A plane's supported share can only shrink as the
    radius shrinks, so a candidate below the floor at the first radius (8 eps) would need the
    later refits to move it far to reach the floor at eps; `verify_planes` passes its threshold
    as the floor, after the first refit only (`PRUNE_STEPS`): there it saves much of the
    refinement without changing a detection, while a floor after the second refit (4 eps)
    already drops true partial planes that are still moving into place.
    """
    points = np.asarray(points, dtype=float)
    n, dim = points.shape
    tree = cKDTree(points) if tree is None else tree
    neighbors = knn_graph(points, n_neighbors, tree) if neighbors is None else neighbors
    normals = np.asarray(normals, dtype=float).reshape(-1, dim)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.asarray(offsets, dtype=float).reshape(-1).copy()
    active = np.ones(len(normals), dtype=bool)
    alive = np.ones(len(normals), dtype=bool)
    for step in range(steps):
        if not active.any():
            break
        radius = eps * 2.0 ** (steps - 1 - step)
        act = np.flatnonzero(active)
        images = _reflect_many(points, normals[act], offsets[act])
        dist, idx = _query(tree, images, radius)
        region = largest_regions(dist <= radius, neighbors)
        if floor is not None and step < floor_steps:
            weak = region.mean(axis=1) < floor
            alive[act[weak]] = False
            active[act[weak]] = False
            keep = ~weak
            act, dist, idx, region = act[keep], dist[keep], idx[keep], region[keep]
        partner = points[np.where(region, idx, 0)]  # (a, n, d)
        diff = points[None] - partner
        wide = region & (np.linalg.norm(diff, axis=-1) >= eps)
        enough = wide.sum(axis=1) >= dim
        scatter = np.einsum("an,ani,anj->aij", wide.astype(float), diff, diff)
        _, vectors = np.linalg.eigh(np.where(enough[:, None, None], scatter, np.eye(dim)))
        new = vectors[:, :, -1]
        new = np.where((np.sum(new * normals[act], axis=1) >= 0)[:, None], new, -new)
        mid = np.einsum("and,ad->an", points[None] + partner, new) / 2.0
        count = np.maximum(region.sum(axis=1), 1)
        new_offsets = np.sum(np.where(region, mid, 0.0), axis=1) / count
        upd = act[enough]
        normals[upd] = new[enough]
        offsets[upd] = new_offsets[enough]
        active[act[~enough]] = False
    if floor is not None:
        return normals, offsets, alive
    return normals, offsets


#: Random point pairs whose bisector planes `chance_regions` measures.
CHANCE_PAIRS = 256


def chance_regions(points, eps, n_pairs=CHANCE_PAIRS, seed=0, tree=None, neighbors=None):
    """Largest supported region of the bisector planes of random point pairs, as shares.

    The null the detectors' candidates are judged against. Every vote of a voting detector is
    such a plane (the plane that swaps a pair of points), so these are the planes a detector
    meets when nothing is symmetric: on a flat face or a straight stroke most pairs vote for a
    plane across it, which maps the face onto itself and holds a large region without being a
    symmetry of anything; on a noisy shape the tolerance `eps` grows with the noise and so does
    every region. Random planes with uniformly random normals are rarely across a face, and
    would let such planes through.

    Parameters
    ----------
    points : array, shape (n, d)
    eps : float
        Tolerance, in the units of `points`.
    n_pairs : int
    seed : int
        Seeds the pairs (fixed by default: the same shape always gets the same values).
    tree, neighbors : optional
        A `cKDTree` and a region graph (`spacing_graph`) of the points, reused.

    Returns
    -------
    array, shape (m,)
        The shares of the m <= n_pairs pairs of distinct points, in [0, 1].
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    tree = cKDTree(points) if tree is None else tree
    neighbors = spacing_graph(points, tree=tree) if neighbors is None else neighbors
    rng = np.random.default_rng(seed)
    first = rng.integers(n, size=int(n_pairs))
    second = rng.integers(n - 1, size=int(n_pairs))
    second += second >= first
    diff = points[first] - points[second]
    length = np.linalg.norm(diff, axis=1)
    keep = length > 1e-12
    normals = diff[keep] / length[keep, None]
    offsets = np.sum(normals * (points[first[keep]] + points[second[keep]]), axis=1) / 2.0
    dist, _ = _query(tree, _reflect_many(points, normals, offsets), eps)
    return largest_regions(dist <= eps, neighbors).mean(axis=1)


#: The quantile of `chance_regions` that `chance_support` reports, and the share of what is left
#: above it that `verify_planes` asks of a region (see `chance_support`).
CHANCE_QUANTILE = 0.98
SIGNIFICANCE = 0.1


def chance_support(points, eps, n_pairs=CHANCE_PAIRS, quantile=CHANCE_QUANTILE, seed=0,
                   tree=None, neighbors=None):
    """The region a plane holds by chance at tolerance `eps`: a high quantile of `chance_regions`.

    A quantile and not the largest value, because a random pair is now and then a mirror pair
    of a true symmetry, whose plane holds that symmetry's whole region: the largest value would
    judge a symmetry against itself, or against a stronger one, and a part's symmetry against
    the whole's. `verify_planes` keeps a region R when |R| / n >= c + `SIGNIFICANCE` (1 - c) and
    scores it (|R| / n - c) / (1 - c), a score that, unlike the share |R| / n itself, compares
    across noise levels and shapes.

    Parameters
    ----------
    points : array, shape (n, d)
    eps : float
    n_pairs : int
    quantile : float in [0, 1]
    seed, tree, neighbors
        As in `chance_regions`.

    Returns
    -------
    float in [0, 1]
    """
    shares = chance_regions(points, eps, n_pairs, seed, tree, neighbors)
    return float(np.quantile(shares, quantile)) if shares.size else 0.0


def verify_planes(points, normalization, candidates, votes_share, eps, min_support=None,
                  n_neighbors=None, merge_angle=5.0, merge_offset=0.05, max_candidates=None,
                  refine_steps=4, chance=None, prune_steps=PRUNE_STEPS,
                  significance=SIGNIFICANCE, tree=None, neighbors=None):
    """Refine and region-grow each candidate plane; keep the significant ones, merge duplicates.

    Shared by every detector in symlib (the Langevin method and the Mitra baselines), so their
    planes are verified, scored, ranked and deduplicated the same way. A candidate is kept when
    its largest connected supported region R holds more than chance leaves,
    |R| / n >= c + significance (1 - c), with c what random pairs' planes reach on the same
    points (`chance_support`), and, where the user asks for it, the paper's share
    M(R) = |R| / n >= `min_support`. Its score is (|R| / n - c) / (1 - c), the share of what
    chance leaves that its region holds. A part's symmetry is judged against chance, not by
    its share of the whole shape: a symmetry of a tenth of a clean shape passes where chance
    reaches a few percent.

    Parameters
    ----------
    points : array, shape (n, d)
        The shape in normalized units.
    normalization : symlib.shapes.Normalization
        Maps the kept planes back to input coordinates.
    candidates : sequence of (normal (d,), offset)
        Candidate planes in normalized units, in order of preference.
    votes_share : sequence of float, or callable
        A density for each candidate (kept as `Symmetry.density`, and breaks ties); or a
        function from an array of candidate indices to their densities, called once, for the
        candidates that pass only (a density costs a pass over all votes).
    eps : float
        Mirror-support tolerance, normalized units.
    min_support : float, optional
        The paper's significance threshold tau on M(R) = |R| / n, a share in [0, 1]; None (the
        default) keeps every plane above chance.
    n_neighbors : int, optional
        Grow regions on the k-nearest-neighbour graph with this k instead of the local-spacing
        graph (`spacing_graph`, the default).
    merge_angle, merge_offset : float
        A plane within this angle (degrees) and offset (normalized units) of a stronger kept one
        is its duplicate; so is a parallel one within `SHIFTED_OFFSET` whose region lies mostly
        (`SHIFTED_OVERLAP`) inside the stronger one's support, and one within `BLURRED_ANGLE` and
        `BLURRED_OFFSET` whose region lies at least `BLURRED_OVERLAP` inside it.
    max_candidates : int, optional
        Verify at most this many candidates.
    refine_steps : int
        Refits on the shape before verification (`refine_plane`).
    chance : float, optional
        The chance region c (default `chance_support` of the points at `eps`).
    prune_steps : int
        After each of the first `prune_steps` refits (the widest capture radius, 8 eps, by
        default), drop the candidates whose largest region is already below the share they must
        reach at eps (`refine_planes`' ``floor``); 0 verifies every candidate to the end.
    significance : float
        The share of what chance leaves that a region must hold beyond it.
    tree, neighbors : optional
        The points' `cKDTree` and region graph when the caller has them already (as for
        `chance_support`), so that they are built once; `neighbors` must be the graph that
        `n_neighbors` asks for.

    Returns
    -------
    tuple of Symmetry
        By decreasing score, in input coordinates.
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    if neighbors is None:
        neighbors = (spacing_graph(points, tree=tree) if n_neighbors is None
                     else knn_graph(points, n_neighbors, tree))
    candidates = list(candidates)[:max_candidates]
    lazy = callable(votes_share)
    shares = (np.zeros(len(candidates)) if lazy
              else np.asarray(list(votes_share)[:max_candidates], dtype=float))
    if len(shares) != len(candidates):
        raise ValueError("votes_share: expected one value per candidate")
    if chance is None:
        chance = chance_support(points, eps, tree=tree, neighbors=neighbors)
    min_support = 0.0 if min_support is None else float(min_support)
    threshold = max(chance + significance * (1.0 - chance), min_support)
    found = []
    if candidates:
        normals, offsets, supports, regions = _refine_and_measure(
            points, candidates, eps, refine_steps, tree, neighbors, threshold, prune_steps)
        found = _significant(normals, offsets, supports, regions, threshold, chance,
                             votes_share if lazy else shares)
    kept = _deduplicate(found, merge_angle, merge_offset)
    return tuple(_to_symmetry(v, normalization) for v in kept)


class _Verified(NamedTuple):
    """A candidate plane that passed verification, in normalized units."""

    score: float
    density: float
    normal: np.ndarray
    offset: float
    support: np.ndarray
    region: np.ndarray
    strength: float


def _refine_and_measure(points, candidates, eps, steps, tree, neighbors, threshold,
                        prune_steps):
    """Refine every candidate and grow its largest supported region at `eps`, all at once.

    The same computation as `refine_plane` + `mirror_support` + `largest_region` per candidate
    (`refine_planes`, `largest_regions`), without a Python loop over candidates; a candidate
    pruned during refinement keeps an empty support.

    Returns
    -------
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    supports, regions : array of bool, shape (m, n)
    """
    normals = np.stack([np.asarray(c[0], dtype=float) for c in candidates])
    offsets = np.array([float(c[1]) for c in candidates])
    normals, offsets, alive = refine_planes(points, normals, offsets, eps, steps, tree,
                                            neighbors, floor=threshold, floor_steps=prune_steps)
    supports = np.zeros((len(normals), len(points)), dtype=bool)
    live = np.flatnonzero(alive)
    dist, _ = _query(tree, _reflect_many(points, normals[live], offsets[live]), eps)
    supports[live] = dist <= eps
    return normals, offsets, supports, largest_regions(supports, neighbors)


def _significant(normals, offsets, supports, regions, threshold, chance, densities):
    """The candidates whose region reaches `threshold`, scored by the share beyond chance.

    `densities` is one value per candidate, or a function of the passing candidates' indices
    (called once, only when some pass).
    """
    strengths = regions.mean(axis=1)
    passed = np.flatnonzero(strengths >= threshold)
    if callable(densities):
        if not passed.size:
            return []
        dens = [float(v) for v in np.asarray(densities(passed), dtype=float)]
    else:
        dens = [densities[i] for i in passed]
    room = max(1.0 - chance, 1.0 / regions.shape[1])
    return [_Verified((float(strengths[i]) - chance) / room, share, normals[i], float(offsets[i]),
                      supports[i], regions[i], float(strengths[i]))
            for i, share in zip(passed, dens, strict=True)]


def _duplicate(weaker, stronger, merge_angle, merge_offset):
    """Whether a verified plane is a copy of a stronger kept one (see `verify_planes`)."""
    angle, offset = plane_gap((weaker.normal, weaker.offset), (stronger.normal, stronger.offset))
    if angle <= merge_angle and offset <= merge_offset:
        return True
    inside = (np.count_nonzero(weaker.region & stronger.support)
              / max(1, np.count_nonzero(weaker.region)))
    shifted = angle <= merge_angle and offset <= SHIFTED_OFFSET and inside >= SHIFTED_OVERLAP
    blurred = angle <= BLURRED_ANGLE and offset <= BLURRED_OFFSET and inside >= BLURRED_OVERLAP
    return shifted or blurred


def _deduplicate(found, merge_angle, merge_offset):
    """Strongest first (ties by density), each plane dropped when it copies a kept stronger one.

    A copy is a plane within the merging tolerance; a parallel plane shifted by less than
    `SHIFTED_OFFSET` whose region the stronger plane's support already holds (on extruded parts,
    such as a box, a shifted plane still maps the side faces onto themselves); or a plane tilted
    and shifted within `BLURRED_ANGLE` and `BLURRED_OFFSET` whose region lies mostly inside the
    stronger one's support (on a noisy shape the tolerance grows with the noise and lets such
    copies pass verification).
    """
    kept = []
    for f in sorted(found, key=lambda f: (-f.score, -f.density)):
        if not any(_duplicate(f, k, merge_angle, merge_offset) for k in kept):
            kept.append(f)
    return kept


def _to_symmetry(verified, normalization):
    """A `Symmetry` in input coordinates."""
    normal_in, offset_in = normalization.plane_to_input(verified.normal, verified.offset)
    return Symmetry(
        normal=np.asarray(normal_in, dtype=float),
        offset=float(offset_in),
        support=float(verified.support.mean()),
        strength=verified.strength,
        density=float(verified.density),
        score=verified.score,
        support_mask=verified.support,
        region_mask=verified.region,
    )
