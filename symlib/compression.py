"""Compression of a point set by its reflections (paper Sections 4.6 and 6).

`compress` removes, step by step, the points that a reflection reconstructs from retained ones
within a tolerance `eps`, and counts the bytes of the result; `decompress` undoes the steps. The
byte ratio measures how much of the shape a set of symmetries explains, so it serves as a recall
proxy (lower is better); `symlib.association_score` is its precision counterpart. `eps` is a
length in the units of the points; use normalized points and planes to compare shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from symlib.planes import as_planes
from symlib.symmetry import reflect_points
from symlib.validation import check_points, check_positive

_FLOAT_BYTES = 4  # coordinates and plane parameters are counted as float32
_INDEX_BYTES = 4  # the plane index of a step is counted as int32


@dataclass(frozen=True, eq=False)
class Compressed:
    """A point set compressed by a sequence of reflections (see `compress`).

    Attributes
    ----------
    retained : array, shape (k, d)
        The points stored verbatim (units of the input points).
    planes : array, shape (s, d + 1)
        The planes ``[*unit_normal, offset]`` in the order they were applied when compressing.
    plane_indices : array of int, shape (s,)
        For each step, the index of its plane in the list handed to `compress`.
    source_masks : tuple of s arrays of bool
        ``source_masks[t]`` has one entry per point the decoder holds just before it undoes step
        t; the marked points are reflected in ``planes[t]`` and appended.
    n_removed : tuple of int
        How many input points each step removed.
    n_points : int
        Number of input points n.
    eps : float
        The tolerance: every input point lies within `eps` of a decoded point and vice versa.
    nbytes : int
        Size of the compressed object (see `compress`).
    original_nbytes : int
        Size of the input, ``4 * n * d`` (float32 coordinates).
    """

    retained: np.ndarray
    planes: np.ndarray
    plane_indices: np.ndarray
    source_masks: tuple
    n_removed: tuple
    n_points: int
    eps: float
    nbytes: int
    original_nbytes: int

    @property
    def ratio(self):
        """Compressed bytes / original bytes; lower is better, 1 when nothing was removed."""
        return self.nbytes / self.original_nbytes


def _step_nbytes(d, n_present):
    """Bytes one step costs: its plane, its plane index and its source bit mask."""
    return _FLOAT_BYTES * (d + 1) + _INDEX_BYTES + math.ceil(n_present / 8)


def _greedy_removal(points, alive, error, plane, eps):
    """Which alive points one reflection can remove, and from which alive sources.

    A point x is removable when an alive point s, neither removed nor itself removable in this
    step, lies within eps of its image T(x): decoding reflects s and puts T(s) within
    |T(s) - x| = |s - T(x)| of x. `error` bounds how far each alive point's dependants (points
    already reconstructed from it) are from their originals; reflections are isometries, so
    moving x by delta moves its dependants by delta too, and x is removed only if
    delta + error[x] <= eps keeps every decoded point within eps.

    Points are visited from the negative side of the plane to the positive side, so for a clean
    symmetry one half is removed and the other half becomes the sources.
    """
    d = points.shape[1]
    idx = np.flatnonzero(alive)
    local = points[idx]
    images = reflect_points(local, plane[:d], plane[d])
    tree = cKDTree(local)
    neighbours = tree.query_ball_point(images, r=eps)
    order = np.argsort(local @ plane[:d] - plane[d], kind="stable")
    removed = np.zeros(len(idx), dtype=bool)
    source = np.zeros(len(idx), dtype=bool)
    pairs = []
    for i in order:
        if source[i]:
            continue
        budget = eps - error[idx[i]]
        if budget < 0:
            continue
        best, best_dist = -1, np.inf
        for j in neighbours[i]:
            if j == i or removed[j]:
                continue
            dist = float(np.linalg.norm(images[i] - local[j]))
            if dist <= budget and dist < best_dist:
                best, best_dist = j, dist
        if best >= 0:
            removed[i] = True
            source[best] = True
            pairs.append((idx[i], idx[best], best_dist))
    return pairs


def _greedy_steps(points, rows, eps):
    """The compression steps: each the plane that removes the most points, while that saves bytes.

    Returns the mask of retained points and the steps, each ``(plane index, {removed point:
    source point})`` in the order they were applied.
    """
    n, d = points.shape
    alive = np.ones(n, dtype=bool)
    error = np.zeros(n)
    steps = []
    while rows.shape[0] and alive.sum() > 1:
        best = None
        for k, row in enumerate(rows):
            pairs = _greedy_removal(points, alive, error, row, eps)
            if best is None or len(pairs) > len(best[1]):
                best = (k, pairs)
        k, pairs = best
        n_after = int(alive.sum()) - len(pairs)
        if _FLOAT_BYTES * d * len(pairs) <= _step_nbytes(d, n_after):
            break
        for x, s, dist in pairs:
            alive[x] = False
            error[s] = max(error[s], dist + error[x])
        steps.append((k, {int(x): int(s) for x, s, _ in pairs}))
    return alive, steps


def _source_masks(kept, steps):
    """The decoder's bit mask of each step, in the order the steps were applied.

    The layout is built backwards: the decoder starts from the retained points and, undoing the
    last step first, appends the reflections of the marked points. `position` maps each input
    point present at a stage to the decoded point standing for it.
    """
    position = {int(i): p for p, i in enumerate(kept)}
    n_present = len(kept)
    masks = []
    for _, sources in reversed(steps):
        mask = np.zeros(n_present, dtype=bool)
        for s in sources.values():
            mask[position[s]] = True
        appended = {int(p): n_present + r for r, p in enumerate(np.flatnonzero(mask))}
        for x, s in sources.items():
            position[x] = appended[position[s]]
        n_present += len(appended)
        masks.append(mask)
    masks.reverse()
    return masks


def compress(points, planes, eps):
    """Greedy sequential compression of a point set by reflections (paper Sections 4.6 and 6).

    Each step applies the plane (any of `planes`, reuse allowed) that removes the most of the
    remaining points: a point is removed when its mirror image lies within `eps` of a retained
    point, from which the decoder reconstructs it (`_greedy_removal` explains the rule and the
    error budget that keeps every decoded point within `eps` after several steps). The steps
    stop when no plane saves bytes.

    Byte count (the storage format this ratio assumes):

    * each retained point: d float32 coordinates, ``4 d`` bytes;
    * each step: its plane as d + 1 float32 values, the index of the plane in `planes` as one
      int32, and a bit mask over the points the decoder holds at that step saying which of them
      to reflect, ``ceil(n_present / 8)`` bytes;

    the original is ``4 n d`` bytes. No header is counted. With no planes, or none that helps,
    nothing is removed and the ratio is exactly 1.

    Parameters
    ----------
    points : array, shape (n, d)
        At least two distinct points, d in {2, 3}.
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Candidate symmetries, in the units of `points`.
    eps : float
        Reconstruction tolerance, in the units of `points`.

    Returns
    -------
    Compressed
    """
    points = check_points(points, "points", min_points=2)
    eps = check_positive(eps, "eps")
    n, d = points.shape
    rows = as_planes(planes, dims=d)
    alive, steps = _greedy_steps(points, rows, eps)
    kept = np.flatnonzero(alive)
    masks = _source_masks(kept, steps)
    nbytes = _FLOAT_BYTES * d * len(kept) + sum(_step_nbytes(d, m.size) for m in masks)
    return Compressed(
        retained=points[kept].copy(),
        planes=rows[[k for k, _ in steps]] if steps else np.zeros((0, d + 1)),
        plane_indices=np.array([k for k, _ in steps], dtype=int),
        source_masks=tuple(masks),
        n_removed=tuple(len(sources) for _, sources in steps),
        n_points=n,
        eps=eps,
        nbytes=int(nbytes),
        original_nbytes=_FLOAT_BYTES * n * d,
    )


def decompress(compressed):
    """Reconstruct the point set from a `Compressed` object.

    Parameters
    ----------
    compressed : Compressed

    Returns
    -------
    array, shape (n', d)
        The decoded points (units of the compressed input); n' <= n because one reflected point
        may stand for several removed ones. Every input point lies within ``compressed.eps`` of a
        decoded point and every decoded point within ``compressed.eps`` of an input point.
    """
    if not isinstance(compressed, Compressed):
        raise ValueError("compressed: expected a Compressed object from compress()")
    out = np.asarray(compressed.retained, dtype=float)
    d = out.shape[1]
    for plane, mask in zip(compressed.planes[::-1], compressed.source_masks[::-1], strict=True):
        if mask.size != len(out):
            raise ValueError("compressed: a source mask does not match the decoded points")
        out = np.concatenate([out, reflect_points(out[mask], plane[:d], plane[d])])
    return out
