"""The second-edition checks of chapters 4-6: each accepts a correct answer, rejects a plausible
wrong one with a helpful message and reports a stub as not done yet."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from symlib.exercises import detection as ex
from symlib.space import ReflectionSpace
from symlib.viz3d import plane_patch


def _stub(*args):
    raise NotImplementedError("Exercise: write me")


# --- chapter 4: share of particles on planes ---------------------------------------------------
def _points_of(planes, k, flip=True):
    rows = [((-n, -o) if (o < 0 and flip) else (n, o)) for n, o in planes]
    return np.array([np.asarray(n) * (k + o) for n, o in rows], np.float32)


def share_on_planes(particles, planes, k, tol):
    d = np.asarray(ReflectionSpace(2, k).geodesic(np.asarray(particles, np.float32)[:, None],
                                                  _points_of(planes, k)[None]))
    return float((d.min(axis=1) < tol).mean())


def share_euclidean(particles, planes, k, tol):
    d = np.linalg.norm(particles[:, None] - _points_of(planes, k)[None], axis=-1)
    return float((d.min(axis=1) < tol).mean())


def share_no_flip(particles, planes, k, tol):
    d = np.asarray(ReflectionSpace(2, k).geodesic(np.asarray(particles, np.float32)[:, None],
                                                  _points_of(planes, k, flip=False)[None]))
    return float((d.min(axis=1) < tol).mean())


def test_share_on_planes():
    assert ex.check_share_on_planes(share_on_planes)
    with pytest.raises(AssertionError, match="premetric"):
        ex.check_share_on_planes(share_euclidean)
    with pytest.raises(AssertionError, match="negative offset"):
        ex.check_share_on_planes(share_no_flip)
    with pytest.raises(NotImplementedError):
        ex.check_share_on_planes(_stub)


# --- chapter 5: the largest connected region ----------------------------------------------------
def _largest(points, mask, n_neighbors, among_supported=False, directed=False):
    n = len(points)
    if among_supported:
        idx = np.flatnonzero(mask)
        _, nbr = cKDTree(points[idx]).query(points[idx], k=min(n_neighbors + 1, len(idx)))
        rows = np.repeat(idx, nbr.shape[1])
        cols = idx[nbr.reshape(-1)]
    else:
        _, nbr = cKDTree(points).query(points, k=n_neighbors + 1)
        rows, cols = np.repeat(np.arange(n), n_neighbors + 1), nbr.reshape(-1)
    keep = mask[rows] & mask[cols]
    graph = coo_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(n, n))
    _, labels = connected_components(graph, directed=True,
                                     connection="strong" if directed else "weak")
    labels = np.where(mask, labels, -1)
    best = np.bincount(labels[mask]).argmax()
    return labels == best


def test_largest_region():
    assert ex.check_largest_region(_largest)
    with pytest.raises(AssertionError, match="among all the points"):
        ex.check_largest_region(lambda p, m, k: _largest(p, m, k, among_supported=True))
    with pytest.raises(AssertionError, match="both ways"):
        ex.check_largest_region(lambda p, m, k: _largest(p, m, k, directed=True))
    with pytest.raises(AssertionError, match="outside the mask"):
        ex.check_largest_region(lambda p, m, k: _largest(p, m, k) | ~m)
    with pytest.raises(NotImplementedError):
        ex.check_largest_region(_stub)


# --- chapter 6: the patch of a plane in a box, pair normals, planes back to input units ---------
def test_plane_patch():
    assert ex.check_plane_patch(plane_patch)

    def unsorted(normal, offset, lo, hi):
        poly = plane_patch(normal, offset, lo, hi)
        return poly[np.argsort(poly[:, 0])]

    with pytest.raises(AssertionError, match="order"):
        ex.check_plane_patch(unsorted)

    def corners_only(normal, offset, lo, hi):
        return plane_patch(normal, offset, lo, hi)[:3]

    with pytest.raises(AssertionError, match="12 edges"):
        ex.check_plane_patch(corners_only)
    with pytest.raises(NotImplementedError):
        ex.check_plane_patch(_stub)


def pair_normals(p, q, normal_p, normal_q, max_angle):
    unit = (q - p) / np.linalg.norm(q - p)
    mirrored = normal_p - 2.0 * (normal_p @ unit) * unit
    return abs(mirrored @ normal_q) >= np.cos(np.radians(max_angle))


def test_pair_normals():
    assert ex.check_pair_normals(pair_normals)

    def oriented(p, q, normal_p, normal_q, max_angle):
        unit = (q - p) / np.linalg.norm(q - p)
        mirrored = normal_p - 2.0 * (normal_p @ unit) * unit
        return mirrored @ normal_q >= np.cos(np.radians(max_angle))

    def wrong_plane(p, q, normal_p, normal_q, max_angle):
        unit = (q + p) / np.linalg.norm(q + p)
        mirrored = normal_p - 2.0 * (normal_p @ unit) * unit
        return abs(mirrored @ normal_q) >= np.cos(np.radians(max_angle))

    for wrong in (oriented, wrong_plane):
        with pytest.raises(AssertionError, match="either way"):
            ex.check_pair_normals(wrong)
    with pytest.raises(NotImplementedError):
        ex.check_pair_normals(_stub)


def plane_to_input(normal, offset, center, scale):
    return normal, offset * scale + normal @ center


def test_plane_to_input():
    assert ex.check_plane_to_input(plane_to_input)
    assert ex.check_plane_to_input(lambda n, o, c, s: (-n, -(o * s + n @ c)))  # same plane
    with pytest.raises(AssertionError, match="shifted by normal . center"):
        ex.check_plane_to_input(lambda n, o, c, s: (n, o * s))
    with pytest.raises(AssertionError, match="scaled"):
        ex.check_plane_to_input(lambda n, o, c, s: (n, o + n @ c))
    with pytest.raises(NotImplementedError):
        ex.check_plane_to_input(_stub)
