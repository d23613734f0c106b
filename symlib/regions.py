"""Region graphs of a sampled shape, the region grower, and the shape's separate parts.

A support mask (the points a transformation maps within `eps` of the shape) becomes a region
by connecting supported points that are neighbours on a graph of the points: `knn_graph` (the
k nearest, as Mitra et al. 2006), `spacing_graph` (a reach set by the local spacing) or
`region_graph`, what the detectors use: the spacing graph with each hole of the shape linked to
its outline (`link_holes`). `largest_regions` grows many masks at once; `shape_parts` applies
the same grower to the whole shape to find the parts it falls into. Lengths are in the units of
`points`.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree


def knn_graph(points, n_neighbors=8, tree=None):
    """Each point's `n_neighbors` nearest neighbours (itself first), shape (n, n_neighbors + 1).

    Computed once per shape and passed to `largest_region` / `largest_regions` when many masks
    are grown.
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    kk = min(n_neighbors + 1, len(points))
    return tree.query(points, k=kk, workers=-1)[1].reshape(len(points), -1)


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
    dist, idx = tree.query(points, k=kk, workers=-1)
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
    return part_regions(masks, neighbors, None, 0)[0]


def part_regions(supports, neighbors, labels, n_parts):
    """Each support's largest connected region, and its largest within each part of the shape.

    Parts are not connected to each other on the region graph (`symlib.regions.shape_parts`),
    so the components of a support restricted to a part are its components there: one growth
    of the components gives both, with the ties of `largest_regions`.

    Parameters
    ----------
    supports : array of bool, shape (m, n)
    neighbors : array of int, shape (n, kk)
        The region graph.
    labels : array of int, shape (n,)
        Part of each point, 0 to n_parts - 1, or -1 (a piece that is no part); unused (None
        will do) when n_parts is 0.
    n_parts : int

    Returns
    -------
    largest : array of bool, shape (m, n)
        As `largest_regions`.
    in_parts : array of bool, shape (n_parts, m, n)
    """
    supports = np.asarray(supports, dtype=bool)
    m = supports.shape[0]
    largest = np.zeros_like(supports)
    in_parts = np.zeros((int(n_parts), *supports.shape), dtype=bool)
    cand, node, lab = _components(supports, neighbors)
    if cand.size:
        inside = _largest_per_key(lab, cand, m)
        largest[cand[inside], node[inside]] = True
    if cand.size and n_parts:
        part = np.asarray(labels)[node]
        keep = part >= 0
        cand, node, lab, part = cand[keep], node[keep], lab[keep], part[keep]
        inside = _largest_per_key(lab, part * m + cand, int(n_parts) * m)
        in_parts[part[inside], cand[inside], node[inside]] = True
    return largest, in_parts


def _largest_per_key(lab, key, n_keys):
    """Which nodes lie in the largest component of their key (lowest label on ties).

    `lab` is each node's component and `key` (in [0, n_keys)) the group it is counted in: its
    mask, or its mask and part. A component lies within one key.
    """
    sizes = np.bincount(lab)
    order = np.lexsort((lab, -sizes[lab], key))
    first = np.ones(order.size, dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    best = np.full(n_keys, -1)
    best[key[order][first]] = lab[order][first]
    return lab == best[key]


def nearest_within(tree, images, radius):
    """Distance to and index of the tree's nearest point to each image, within `radius`.

    Parameters
    ----------
    tree : scipy.spatial.cKDTree
    images : array, shape (..., d)
    radius : float
        Inclusive bound: beyond it the distance is inf (and the index the tree's size).

    Returns
    -------
    dist : array, shape (...)
    idx : array of int, shape (...)
    """
    shape = images.shape[:-1]
    # the bound prunes the search; nextafter keeps "<= radius" (the bound itself is excluded)
    dist, idx = tree.query(images.reshape(-1, images.shape[-1]),
                           distance_upper_bound=np.nextafter(radius, np.inf), workers=-1)
    return dist.reshape(shape), idx.reshape(shape)


#: `shape_parts`: a part holds at least this share of the points (the share from which the
#: benchmark's protocol counts a part's plane as significant).
MIN_PART_SHARE = 0.1


def _inside_share(hull, points):
    """Share of `points` inside a convex hull given by its facets' equations (0 without one).

    A point is inside when it lies on the inner side of every facet (`scipy.spatial.ConvexHull`
    equations: unit outward normals and offsets), up to a rounding margin.
    """
    if hull is None:
        return 0.0
    normals, offsets, margin = hull
    return float(np.mean(np.all(points @ normals.T + offsets <= margin, axis=1)))


def _hull(points):
    """The convex hull of `points`: (facet normals, offsets, margin), or None if it is flat."""
    try:
        equations = ConvexHull(points).equations
    except QhullError:
        return None
    margin = 1e-9 * max(1.0, float(np.abs(points).max()))
    return equations[:, :-1], equations[:, -1], margin


def _owners(points, piece, min_share):
    """The piece each piece belongs to: itself, or the larger piece whose hull holds it.

    A piece mostly (more than half of its points) inside the convex hull of a larger piece
    that holds at least `min_share` of the points and belongs to itself belongs to that piece.
    Pieces are taken largest first.

    Returns
    -------
    owner : array of int, shape (pieces,)
    sizes : array of int, shape (pieces,)
    """
    n, dim = points.shape
    sizes = np.bincount(piece)
    owner = np.arange(len(sizes))
    hulls = {}
    order = np.argsort(-sizes, kind="stable")
    for rank, b in enumerate(order):
        if sizes[b] <= dim:
            continue
        for a in order[:rank]:
            if owner[a] != a or sizes[a] < min_share * n:
                continue
            if a not in hulls:
                hulls[a] = _hull(points[piece == a])
            if _inside_share(hulls[a], points[piece == b]) > 0.5:
                owner[b] = a
                break
    return owner, sizes


def shape_parts(points, neighbors, min_share=MIN_PART_SHARE):
    """The separate parts of a sampled shape: its connected pieces, holes kept with their outline.

    The pieces are the connected components of the whole shape on its region graph (what
    `largest_regions` grows a mask of every point into). A piece mostly (more than half of its
    points) inside the convex hull of a larger part belongs to that part: a letter's counter (the
    hole of an A or an O) is a piece of its own on the graph but part of the letter, while two
    letters side by side or boxes posed apart are each a part. Pieces and parts are taken
    largest first.

    Parameters
    ----------
    points : array, shape (n, d)
    neighbors : array of int, shape (n, kk)
        The region graph (`spacing_graph`, `knn_graph`, `region_graph`).
    min_share : float
        Parts holding less than this share of the points are not parts (their points get -1).

    Returns
    -------
    labels : array of int, shape (n,)
        The part of each point, numbered largest first; -1 for points in no part, and for every
        point when the shape has fewer than two parts (then it is judged as one whole).
    shares : array, shape (p,)
        Each part's share of the points; empty when there are fewer than two parts.
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    piece = region_labels(np.ones((1, n), dtype=bool), neighbors)[0]
    owner, sizes = _owners(points, piece, min_share)
    part_sizes = np.bincount(owner[piece], minlength=len(sizes))
    parts = [a for a in np.argsort(-part_sizes, kind="stable") if part_sizes[a] >= min_share * n]
    if len(parts) < 2:
        return np.full(n, -1), np.zeros(0)
    number = np.full(len(sizes), -1)
    number[parts] = np.arange(len(parts))
    return number[owner[piece]], part_sizes[parts] / n


def link_holes(points, neighbors, min_share=MIN_PART_SHARE):
    """The region graph with every hole linked to its outline, in one more column.

    A hole (the counter of an A or an O: a piece of the graph inside the hull of a larger piece,
    as `shape_parts` finds it) gets an edge from each of its points to the nearest point of its
    outline, across the stroke. A reflection that maps a letter and its counter onto
    themselves then holds one region, not two: on a clean O the outline alone holds 56% of
    the points, and its axes' largest region stayed below chance's 58% (noise bridged the
    stroke, so the axes passed at 3% and not on the clean letter). A supported part of the
    outline and a supported part of the hole join only where a point and its linked partner
    are both supported. The new column holds the point itself where it links nowhere; a shape
    without holes gets its graph back as it is.

    Parameters
    ----------
    points : array, shape (n, d)
    neighbors : array of int, shape (n, kk)
        A region graph of the points (`spacing_graph`).
    min_share : float
        An outline holds at least this share of the points (as in `shape_parts`).

    Returns
    -------
    array of int, shape (n, kk + 1), or `neighbors` itself where there is no hole
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    piece = region_labels(np.ones((1, n), dtype=bool), neighbors)[0]
    owner, _ = _owners(points, piece, min_share)
    outlines = np.unique(owner[owner != np.arange(len(owner))])
    if outlines.size == 0:
        return neighbors
    link = np.arange(n)
    for outline in outlines:
        inside = np.flatnonzero(owner[piece] == outline)
        held = inside[piece[inside] != outline]
        ring = inside[piece[inside] == outline]
        link[held] = ring[cKDTree(points[ring]).query(points[held])[1]]
    return np.column_stack([neighbors, link])


def region_graph(points, tree=None):
    """The graph the detectors grow supported regions on: `spacing_graph` with `link_holes`.

    Parameters
    ----------
    points : array, shape (n, d)
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.

    Returns
    -------
    array of int, shape (n, kk) or (n, kk + 1)
        See `link_holes`.
    """
    return link_holes(points, spacing_graph(points, tree=tree))
