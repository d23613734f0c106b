"""Verification of a symmetry on the shape: mirror support and its largest connected region.

A reflection T is supported at a point p when T(p) lands within `eps` of some point of the shape
(paper Section 2.1: D(T(R), R) <= eps for the region R). Lengths are in the units of `points`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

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

    Computed once per shape and passed to `largest_region` when many masks are grown.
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
    a surface, wherever the sampling is dense or sparse, so a support mask with a few gaps
    stays one region. At 1.5 the gaps of i.i.d. samples along a curve (a few in 2000 exceed six
    spacings) cut a square's outline into pieces. Two points are connected when either reaches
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
    the other's `n_neighbors` nearest neighbours.

    Parameters
    ----------
    points : array, shape (n, d)
    mask : array of bool, shape (n,)
    n_neighbors : int
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.
    neighbors : array of int, shape (n, n_neighbors + 1), optional
        `knn_graph` of the points, reused across calls.

    Returns
    -------
    array of bool, shape (n,)
    """
    points = np.asarray(points, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    out = np.zeros(len(points), dtype=bool)
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return out
    if idx.size == 1:
        out[idx] = True
        return out
    if neighbors is None:
        tree = cKDTree(points) if tree is None else tree
        kk = min(n_neighbors + 1, len(points))
        nbr = tree.query(points[idx], k=kk)[1].reshape(idx.size, -1)
    else:
        nbr = neighbors[idx]
        kk = nbr.shape[1]
    rows = np.repeat(np.arange(idx.size), kk)
    cols_global = nbr.reshape(-1)
    # Keep edges between supported points only, in local numbering.
    local = -np.ones(len(points), dtype=int)
    local[idx] = np.arange(idx.size)
    cols = local[cols_global]
    keep = cols >= 0
    graph = csr_matrix(
        (np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(idx.size, idx.size)
    )
    _, labels = connected_components(graph, directed=False)
    biggest = np.argmax(np.bincount(labels))
    out[idx[labels == biggest]] = True
    return out


def estimate_noise(points, n_neighbors=16, tree=None):
    """Typical deviation of the points from a locally flat curve or surface.

    The square root of the smallest eigenvalue of the covariance of each point's
    `n_neighbors` nearest neighbours, medianed over the shape: about the standard deviation of
    the noise across the curve (2D) or surface (3D), and near 0 on a clean sampling.

    Parameters
    ----------
    points : array, shape (n, d)
    n_neighbors : int

    Returns
    -------
    float
        In the units of `points`.
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    kk = min(n_neighbors, len(points))
    _, nbr = tree.query(points, k=kk)
    local = points[nbr] - points[nbr].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", local, local) / kk
    smallest = np.linalg.eigvalsh(cov)[:, 0]
    return float(np.median(np.sqrt(np.maximum(smallest, 0.0))))


def default_eps(points, tree=None):
    """Mirror-support tolerance for a sampled, possibly noisy shape (normalized units).

    The largest of 0.02 (a dense clean 2D outline), twice the median nearest-neighbour spacing
    (a sparse sampling, where mirror images fall between samples) and twice the estimated noise
    (`estimate_noise`; noisy points scatter their mirror images by about that much). Every
    detector in symlib verifies with this same tolerance, so their supports are comparable.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.

    Returns
    -------
    float
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    dist, _ = tree.query(points, k=2)
    spacing = float(np.median(dist[:, 1]))
    return max(0.02, 2.0 * spacing, 2.0 * estimate_noise(points, tree=tree))


#: Default share of the points, above chance, that a symmetry's largest connected supported
#: region must hold (every reflection detector in symlib; `verify_planes`). Measured on the 13
#: tuning letters ACEGIKMOQSUWY of DejaVu Sans at 0-5% noise and the 7 library shapes at 0-3%
#: (50,000 pairs): at an absolute 0.1 both the Langevin detector and the Mitra baseline returned
#: dozens of weak planes per shape (strict precision 0.02-0.08 for Langevin); at an absolute 0.4,
#: with the blurred-copy rule below, Langevin's pooled strict F1 was 0.84 / 0.87 / 0.58 / 0.16 in
#: 2D and 0.37 / 0.32 / 0.21 in 3D (Mitra 0.84 / 0.83 / 0.73 / 0.31, 0.31 / 0.29 / 0.24). At 5%
#: noise random planes already reached 0.51 (`chance_support`), so the threshold now applies
#: above chance, share >= c + 0.4 (1 - c): Langevin 0.83 / 0.83 / 0.61 / 0.46 in 2D and
#: 0.40 / 0.38 / 0.37 in 3D, Mitra 0.87 / 0.83 / 0.74 / 0.57 and 0.31 / 0.32 / 0.28 (0.35 and 0.45
#: in place of 0.4 were within 0.05 of these). The letters' partial ground-truth axes need a
#: support of 0.5 (`symlib.groundtruth`).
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


def _same_plane(a, b, max_angle, max_offset):
    cos = float(a[0] @ b[0])
    angle = math.degrees(math.acos(min(1.0, abs(cos))))
    offset = abs(a[1] - math.copysign(1.0, cos) * b[1])
    return angle <= max_angle and offset <= max_offset


def refine_plane(points, normal, offset, eps, steps=3, n_neighbors=8, tree=None, neighbors=None):
    """Refine a candidate plane on the shape, in the spirit of Mitra et al.'s ICP step.

    Each step pairs every point p of the largest region supported within a capture radius
    (``eps * 2 ** (steps - 1 - step)``, halving down to `eps`) with the point q nearest its
    mirror image, and refits the plane to the pairs: the normal is the leading eigenvector of
    sum (p - q)(p - q)^T over pairs at least `eps` apart (pairs straddling the plane closely give
    no stable direction), the offset the mean of n @ (p + q) / 2. A mode of the votes is blurred
    by the bandwidth; this moves it onto the symmetry the shape supports.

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
        `knn_graph` of the points.

    Returns
    -------
    normal : array, shape (d,)
        Unit normal, oriented like the input normal.
    offset : float
    """
    tree = cKDTree(points) if tree is None else tree
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    offset = float(offset)
    for step in range(steps):
        # A capture radius shrinking to eps: a blurred mode (a degree off, say) matches only
        # part of a long symmetric shape within eps, and fitting that part alone stays put.
        radius = eps * 2.0 ** (steps - 1 - step)
        images = points - 2.0 * (points @ normal - offset)[:, None] * normal
        dist, idx = tree.query(images, distance_upper_bound=np.nextafter(radius, np.inf))
        region = largest_region(points, dist <= radius, n_neighbors=n_neighbors, tree=tree,
                                neighbors=neighbors)
        p, q = points[region], points[idx[region]]
        diff = p - q
        wide = np.linalg.norm(diff, axis=1) >= eps
        if wide.sum() < points.shape[1]:
            break
        _, vectors = np.linalg.eigh(diff[wide].T @ diff[wide])
        new = vectors[:, -1] if vectors[:, -1] @ normal >= 0 else -vectors[:, -1]
        normal, offset = new, float(np.mean((p + q) @ new) / 2.0)
    return normal, offset


def largest_regions(masks, neighbors):
    """`largest_region` of many masks at once, on one shape's k-nearest-neighbour graph.

    One graph holds a copy of the shape per mask (no edges between copies), so a single
    `connected_components` call grows every region; ties go to the component with the lowest
    point index, as in `largest_region`.

    Parameters
    ----------
    masks : array of bool, shape (m, n)
    neighbors : array of int, shape (n, kk)
        `knn_graph` of the shape.

    Returns
    -------
    array of bool, shape (m, n)
    """
    masks = np.asarray(masks, dtype=bool)
    m, n = masks.shape
    out = np.zeros_like(masks)
    cand, node = np.nonzero(masks)
    if cand.size == 0:
        return out
    # the graph holds the supported (mask, point) nodes only, numbered in row-major order, so
    # its rows come sorted and its components are labelled in the order of their first point
    local = np.full((m, n), -1, dtype=np.int64)
    local[cand, node] = np.arange(cand.size)
    # neighbours in index order make every row's columns sorted: the graph is then in canonical
    # form, and scipy neither sorts it nor sums duplicates (a third of the call, measured)
    cols = local[cand[:, None], np.sort(neighbors, axis=1)[node]]  # -1: neighbour not supported
    keep = cols >= 0
    indptr = np.concatenate([[0], np.cumsum(keep.sum(axis=1))])
    graph = csr_matrix((np.ones(indptr[-1]), cols[keep], indptr), shape=(cand.size, cand.size))
    graph.has_canonical_format = True
    _, lab = connected_components(graph, directed=False)
    sizes = np.bincount(lab)
    # per mask: the largest component (lowest label on ties)
    order = np.lexsort((lab, -sizes[lab], cand))
    first = np.ones(order.size, dtype=bool)
    first[1:] = cand[order][1:] != cand[order][:-1]
    best = np.full(m, -1)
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
    as the floor. Measured with the floor after the first refit (``floor_steps=1``): no
    detection changed on 104 2D cases (the 26 letters of DejaVu Sans at noise 0, 1, 3 and 5%)
    or on the 14 cases of the 3D benchmark (noise 0 and 3%), and extraction took 40% (2D) and
    12% (3D) less time. After the first two refits (4 eps) the library's square_and_triangle
    lost its strongest partial plane (``tests/test_detect.py``), so the floor stops at one.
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
    every region. Random planes with uniformly random normals (the null this replaced) are
    rarely across a face, and let such planes through.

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
    of a true symmetry, whose plane holds that symmetry's whole region (on a square, 6 of 256
    pairs' planes held all of it): the largest value would judge a symmetry against itself, or
    against a stronger one, and a part's symmetry against the whole's. `verify_planes` keeps a
    region R when |R| / n >= c + `SIGNIFICANCE` (1 - c) and scores it (|R| / n - c) / (1 - c).
    Measured on the tuning set (13 letters of DejaVu Sans, two 2D library shapes and four
    letter pairs at 0, 3 and 5% noise; the 3D library and four composites at 0 and 3%;
    candidates from the Langevin detector at its defaults, strict protocol, regions grown with
    a reach of 1.5 spacings), that score ranks with an average precision of 0.60 (2D) and 0.21
    (3D), and F1 at the default margin is 0.52 and 0.33; the 0.9 quantile gave 0.54 / 0.20 and
    the largest value 0.61 / 0.23 (F1 0.63 / 0.29 at a margin of 0, but it holds partial
    symmetries to the strongest plane's region); the region share alone, 0.33 / 0.16 (shares
    are not comparable across noise levels and shapes). In 3D the candidates, not the score,
    are what is missing: 60 of the 174 true planes had a candidate within the strict
    tolerance.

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
                  significance=SIGNIFICANCE):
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

    Returns
    -------
    tuple of Symmetry
        By decreasing score, in input coordinates.
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points)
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
    room = max(1.0 - chance, 1.0 / len(points))
    found = []
    if candidates:
        # every candidate refined and verified at once (`refine_planes`, `largest_regions`):
        # the same computation as `refine_plane` + `mirror_support` + `largest_region` per
        # candidate, without a Python loop over candidates
        normals = np.stack([np.asarray(c[0], dtype=float) for c in candidates])
        offsets = np.array([float(c[1]) for c in candidates])
        normals, offsets, alive = refine_planes(points, normals, offsets, eps, refine_steps,
                                                tree, neighbors, floor=threshold,
                                                floor_steps=prune_steps)
        supports = np.zeros((len(normals), len(points)), dtype=bool)
        live = np.flatnonzero(alive)
        dist, _ = _query(tree, _reflect_many(points, normals[live], offsets[live]), eps)
        supports[live] = dist <= eps
        regions = largest_regions(supports, neighbors)
        strengths = regions.mean(axis=1)
        passed = np.flatnonzero(strengths >= threshold)
        for i in passed:
            found.append(((float(strengths[i]) - chance) / room, shares[i], normals[i],
                          float(offsets[i]),
                          supports[i], regions[i], float(strengths[i])))
        if lazy and found:
            dens = np.asarray(votes_share(passed), dtype=float)
            found = [(f[0], float(v), *f[2:]) for f, v in zip(found, dens, strict=True)]
    # Strongest first; a plane within the merging tolerance of a stronger one is its duplicate,
    # and so is a slightly shifted parallel copy whose region the stronger plane already explains
    # (on extruded parts, such as a box, a plane shifted along its normal still maps the side faces
    # onto themselves: measured on the library box, a copy shifted by 0.055 kept 79% support), and
    # a slightly tilted or shifted copy (within BLURRED_ANGLE and BLURRED_OFFSET) whose region lies
    # mostly inside the stronger one's support: on noisy shapes the tolerance eps grows with the
    # noise, and such copies passed verification in numbers (measured on 13 letters at 3% noise:
    # strict F1 of the Langevin detector 0.42 -> 0.58 with this rule, at min_support 0.4).
    found.sort(key=lambda f: (-f[0], -f[1]))
    kept = []
    for f in found:
        duplicate = False
        for k in kept:
            if _same_plane((f[2], f[3]), (k[2], k[3]), merge_angle, merge_offset):
                duplicate = True
            else:
                inside = np.count_nonzero(f[5] & k[4]) / max(1, np.count_nonzero(f[5]))
                if _same_plane((f[2], f[3]), (k[2], k[3]), merge_angle, SHIFTED_OFFSET):
                    duplicate = inside >= SHIFTED_OVERLAP
                if _same_plane((f[2], f[3]), (k[2], k[3]), BLURRED_ANGLE, BLURRED_OFFSET):
                    duplicate = duplicate or inside >= BLURRED_OVERLAP
            if duplicate:
                break
        if not duplicate:
            kept.append(f)
    symmetries = []
    for score, share, normal, offset, support, region, strength in kept:
        normal_in, offset_in = normalization.plane_to_input(normal, offset)
        symmetries.append(Symmetry(
            normal=np.asarray(normal_in, dtype=float),
            offset=float(offset_in),
            support=float(support.mean()),
            strength=strength,
            density=float(share),
            score=score,
            support_mask=support,
            region_mask=region,
        ))
    return tuple(symmetries)
