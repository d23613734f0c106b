"""Association: how much of a point set each symmetry maps onto itself (paper Section 4.6).

A measure of a set of planes that needs no ground truth: for each plane, the share of points
whose mirror image lands near another point, summarized as the area under the curve "share of
planes whose fraction exceeds tau", tau in [0, 1]. It rewards planes that hold, so it serves as a
precision proxy; `symlib.compression` is its recall counterpart. `eps` is a length in the units of
the points; use normalized points and planes (`symlib.shapes.normalize`) to compare shapes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from symlib.planes import as_planes
from symlib.symmetry import reflect_points
from symlib.validation import check_count, check_points, check_positive


def _partner_distance(tree, points, images):
    """Distance from each image to the nearest point of the tree other than its own source."""
    dist, idx = tree.query(images, k=2)
    own = idx[:, 0] == np.arange(len(points))
    return np.where(own, dist[:, 1], dist[:, 0])


def association_fractions(points, planes, eps):
    """For each plane, the share of points whose mirror image lies within `eps` of another point.

    A point on the plane reflects onto itself; that trivial self-match does not count: the image
    of point i is compared with the nearest point other than i (the two nearest neighbours are
    queried).

    Parameters
    ----------
    points : array, shape (n, d)
        At least two distinct points, d in {2, 3}.
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        In the units of `points` (any form `symlib.planes.as_planes` accepts).
    eps : float
        Tolerance, in the units of `points` (normalized shape units for benchmark scores).

    Returns
    -------
    array, shape (m,)
        Fractions in [0, 1], one per plane, in the given order.
    """
    points = check_points(points, "points", min_points=2)
    eps = check_positive(eps, "eps")
    rows = as_planes(planes, dims=points.shape[1])
    tree = cKDTree(points)
    d = points.shape[1]
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        images = reflect_points(points, row[:d], row[d])
        out[i] = np.mean(_partner_distance(tree, points, images) <= eps)
    return out


def association(points, planes, eps, n_grid=1001):
    """Association score of a set of symmetries (paper Section 4.6): higher is better.

    With f_j the `association_fractions` of the m planes, the score is the area under the curve
    S(tau) = (1/m) #{j : f_j > tau} for tau in [0, 1], integrated by the trapezoidal rule on
    `n_grid` equally spaced values. S is the survival function of the fractions, so the area
    equals their mean up to the grid step; no planes scores 0.

    Parameters
    ----------
    points, planes, eps
        As in `association_fractions`.
    n_grid : int
        Number of tau values in [0, 1] (at least 2).

    Returns
    -------
    float
        In [0, 1].
    """
    n_grid = check_count(n_grid, "n_grid", minimum=2)
    fractions = association_fractions(points, planes, eps)
    if fractions.size == 0:
        return 0.0
    tau = np.linspace(0.0, 1.0, n_grid)
    survival = np.mean(fractions[None, :] > tau[:, None], axis=1)
    return float(np.sum((survival[1:] + survival[:-1]) * np.diff(tau)) / 2.0)
