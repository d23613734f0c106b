"""Verification of a symmetry on the shape: mirror support and its largest connected region.

A reflection T is supported at a point p when T(p) lands within `eps` of some point of the shape
(paper Section 2.1: D(T(R), R) <= eps for the region R). Lengths are in the units of `points`.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from symlib.symmetry import reflect_points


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
    dist, _ = tree.query(reflect_points(points, normal, offset), k=1)
    return dist <= eps


def largest_region(points, mask, n_neighbors=8, tree=None):
    """The largest connected part of `mask` on the k-nearest-neighbour graph of `points`.

    Region growing as in Mitra et al. 2006: two supported points are connected when one is among
    the other's `n_neighbors` nearest neighbours.

    Parameters
    ----------
    points : array, shape (n, d)
    mask : array of bool, shape (n,)
    n_neighbors : int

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
    tree = cKDTree(points) if tree is None else tree
    kk = min(n_neighbors + 1, len(points))
    _, nbr = tree.query(points[idx], k=kk)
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
