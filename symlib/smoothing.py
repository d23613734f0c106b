"""Smoothing a noisy outline before verification: moving-least-squares projection.

Verification asks, for every point, whether its mirror image lands within `eps` of the shape.
On a noisy outline the images scatter across the stroke by about the noise, so the tolerance
grows with it (`symlib.tolerance.default_eps`) and so do chance's regions. Projecting every
point onto the line (2D) or plane (3D) fitted to its neighbours, weighted by a Gaussian of
their distance (a moving-least-squares projection; Levin 2003, Alexa et al. 2003 for
surfaces), pulls the points back towards the curve they were sampled from, so that a true
mirror pair's images land closer than chance's. The detectors verify on these points where the
noise sets the tolerance (`verification_points`, called by
`symlib.support.prepare_verification`), at the raw points' tolerance. Lengths are in
normalized shape units.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from symlib.tolerance import EPS_FLOOR, EPS_NOISES, estimate_noise
from symlib.validation import check_count, check_points, check_positive

#: Verification smooths the points where the noise term of its tolerance
#: (`symlib.tolerance.default_eps`) is at least this many times the clean floor of the dimension
#: (`symlib.tolerance.EPS_FLOOR`): where the noise sets the tolerance (the same factor as
#: `symlib.refit.NOISY_REFIT`'s). 2D only: the 3D defaults were not tuned with it. Chosen on
#: the tuning font, DejaVu Sans (results/README.md, "What decides at 5% noise (2D)").
SMOOTH_FROM = {2: 1.3}
#: The Gaussian width of the projection, in noise estimates (`symlib.tolerance.estimate_noise`).
SMOOTH_WIDTH = 3.0
#: Neighbours each point is fitted to.
SMOOTH_NEIGHBORS = 64


def mls_project(points, width, n_neighbors=SMOOTH_NEIGHBORS, tree=None):
    """Each point projected onto the weighted principal line or plane of its neighbours.

    For a point q with neighbours x_i (its `n_neighbors` nearest, q among them) and weights
    w_i = exp(-|x_i - q|^2 / width^2), the weighted mean mu and covariance C of the x_i give
    the local fit; q moves along the eigenvector v of C's smallest eigenvalue (the local normal
    of a curve in 2D or a surface in 3D) to q - ((q - mu) . v) v. A point on a straight line
    or a flat face stays where it is; noise across a smooth curve shrinks by about the square
    root of the neighbours the width covers; a curve of radius r is pulled inwards by about
    width^2 / (2 r) at most.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units, d = 2 or 3.
    width : float
        Gaussian width, normalized units (> 0).
    n_neighbors : int
    tree : scipy.spatial.cKDTree, optional
        A tree of `points`, to reuse.

    Returns
    -------
    array, shape (n, d)
        The projected points, in the order of `points`.
    """
    points = check_points(points)
    check_positive(width, "width")
    kk = min(check_count(n_neighbors, "n_neighbors", minimum=2), len(points))
    tree = cKDTree(points) if tree is None else tree
    dist, idx = tree.query(points, k=kk, workers=-1)
    weights = np.exp(-((dist / width) ** 2))
    weights /= weights.sum(axis=1, keepdims=True)
    near = points[idx]  # (n, kk, d)
    mean = np.einsum("nk,nkd->nd", weights, near)
    local = near - mean[:, None]
    cov = np.einsum("nk,nki,nkj->nij", weights, local, local)
    normal = np.linalg.eigh(cov)[1][:, :, 0]  # eigenvector of the smallest eigenvalue
    along = np.einsum("nd,nd->n", points - mean, normal)
    return points - along[:, None] * normal


def verification_points(points, tree=None):
    """The points verification measures supports on: smoothed where the noise sets the tolerance.

    `mls_project` of the points with width `SMOOTH_WIDTH` noise estimates where the tolerance's
    noise term (`symlib.tolerance.EPS_NOISES` noise estimates) is at least `SMOOTH_FROM` times
    the dimension's floor (2D); the points unchanged elsewhere: a clean or lightly noisy shape,
    every 3D shape, and a clean sampling whose tolerance its spacing sets while its neighbourhoods
    stay on straight or gently curved pieces (on a very sparse one they span bends, which
    `estimate_noise` reads as noise, and it is smoothed).

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    tree : scipy.spatial.cKDTree, optional
        A tree of `points`, to reuse.

    Returns
    -------
    array, shape (n, d)
    """
    points = check_points(points)
    factor = SMOOTH_FROM.get(points.shape[1])
    if factor is None:
        return points
    tree = cKDTree(points) if tree is None else tree
    noise = estimate_noise(points, tree=tree)
    if EPS_NOISES * noise < factor * EPS_FLOOR[points.shape[1]]:
        return points
    return mls_project(points, SMOOTH_WIDTH * noise, tree=tree)
