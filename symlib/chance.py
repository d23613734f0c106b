"""What chance gives a region: the null that verification judges a candidate plane against.

Every vote of a voting detector is the bisector plane of a point pair, so those planes, drawn
from random pairs, are what a detector meets when nothing is symmetric (`chance_regions`). A
high quantile of their largest supported regions is the chance region c of the shape
(`chance_support`). A shape that falls into separate parts (two letters side by side, posed
boxes) also gets a chance region per part (`part_chances`, from pairs within the part): a part's
symmetry is then judged against what chance gives on that part, not on the whole shape
(`chance_model`, used by `symlib.support.verify_planes`). Lengths are in the units of `points`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from symlib.regions import largest_regions, nearest_within, region_graph, shape_parts
from symlib.symmetry import reflect_many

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
        A `cKDTree` and a region graph (`region_graph`) of the points, reused.

    Returns
    -------
    array, shape (m,)
        The shares of the m <= n_pairs pairs of distinct points, in [0, 1].
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    tree = cKDTree(points) if tree is None else tree
    neighbors = region_graph(points, tree=tree) if neighbors is None else neighbors
    rng = np.random.default_rng(seed)
    first = rng.integers(n, size=int(n_pairs))
    second = rng.integers(n - 1, size=int(n_pairs))
    second += second >= first
    return _region_shares(points, np.arange(n), *_bisectors(points, first, second), eps, tree,
                          neighbors)


def _bisectors(points, first, second):
    """Unit normals (m, d) and offsets (m,) of the bisector planes of the distinct point pairs."""
    diff = points[first] - points[second]
    length = np.linalg.norm(diff, axis=1)
    keep = length > 1e-12
    normals = diff[keep] / length[keep, None]
    offsets = np.sum(normals * (points[first[keep]] + points[second[keep]]), axis=1) / 2.0
    return normals, offsets


def _region_shares(points, idx, normals, offsets, eps, tree, neighbors):
    """Each plane's largest supported region within the points `idx`, over len(idx), shape (m,).

    The points `idx` are reflected; an image is supported within `eps` of the whole shape.
    """
    dist, _ = nearest_within(tree, reflect_many(points[idx], normals, offsets), eps)
    masks = np.zeros((len(normals), len(points)), dtype=bool)
    masks[:, idx] = dist <= eps
    return largest_regions(masks, neighbors).sum(axis=1) / len(idx)


#: The quantile of `chance_regions` that `chance_support` reports.
CHANCE_QUANTILE = 0.98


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


def part_chances(points, eps, labels, n_parts, n_pairs=CHANCE_PAIRS, quantile=CHANCE_QUANTILE,
                 seed=0, tree=None, neighbors=None):
    """The chance region of each part, as a share of the part's points.

    For part P, the bisector planes of random pairs of P's points (`n_pairs` of them) reflect
    P's points; a point is supported when its image lands within `eps` of the shape (the whole
    shape, as a candidate's support is measured), and the largest connected supported region
    within P, over |P|, is that plane's share. The chance region c_P is their `quantile`, as
    `chance_support` is for the whole shape.

    Parameters
    ----------
    points : array, shape (n, d)
    eps : float
    labels : array of int, shape (n,)
        Part of each point, 0 to n_parts - 1, or -1 (`symlib.regions.shape_parts`).
    n_parts : int
    n_pairs, quantile, seed, tree, neighbors
        As in `chance_support`; part p draws its pairs from ``default_rng([seed, p])``.

    Returns
    -------
    array, shape (n_parts,)
        Shares in [0, 1].
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    neighbors = region_graph(points, tree=tree) if neighbors is None else neighbors
    out = np.zeros(int(n_parts))
    for part in range(int(n_parts)):
        idx = np.flatnonzero(labels == part)
        rng = np.random.default_rng([int(seed), part])
        first = idx[rng.integers(len(idx), size=int(n_pairs))]
        second = idx[rng.integers(len(idx), size=int(n_pairs))]
        normals, offsets = _bisectors(points, first, second)
        if len(normals):
            shares = _region_shares(points, idx, normals, offsets, eps, tree, neighbors)
            out[part] = float(np.quantile(shares, quantile))
    return out


@dataclass(frozen=True, eq=False)
class Chance:
    """What chance gives a region on one shape, whole and part by part (`chance_model`).

    Attributes
    ----------
    share : float
        The chance region c of the whole shape, a share of its points (`chance_support`).
    labels : array of int, shape (n,)
        Part of each point (`symlib.regions.shape_parts`): -1 everywhere for a shape that is one
        whole.
    part_shares : array, shape (p,)
        Each part's share of the points (empty for one whole).
    part_chances : array, shape (p,)
        Each part's chance region c_P, a share of the part's points (`part_chances`).
    """

    share: float
    labels: np.ndarray
    part_shares: np.ndarray
    part_chances: np.ndarray

    def params(self):
        """What `Detection.params` records of it.

        ``chance_support`` (c), ``part_shares`` and ``part_chances`` (lists, empty for one whole).
        """
        return {"chance_support": float(self.share),
                "part_shares": [float(v) for v in self.part_shares],
                "part_chances": [float(v) for v in self.part_chances]}


def chance_model(points, eps, tree=None, neighbors=None, seed=0):
    """The chance regions of a shape at tolerance `eps`: of the whole, and of each separate part.

    Parameters
    ----------
    points : array, shape (n, d)
    eps : float
        Tolerance, in the units of `points`.
    tree, neighbors : optional
        The points' `cKDTree` and region graph (`region_graph`), reused.
    seed : int
        Seeds the random pairs.

    Returns
    -------
    Chance
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    neighbors = region_graph(points, tree=tree) if neighbors is None else neighbors
    share = chance_support(points, eps, seed=seed, tree=tree, neighbors=neighbors)
    labels, shares = shape_parts(points, neighbors)
    chances = part_chances(points, eps, labels, len(shares), seed=seed, tree=tree,
                           neighbors=neighbors)
    return Chance(share, labels, shares, chances)
