"""Reflection planes {x : normal @ x == offset}: their forms, how far apart two are, their fit.

The forms a plane may be given in (`as_plane`, `as_planes`), one comparison and one fit, shared
by mode extraction, verification, the ground truth, the metrics and the applications. A plane
may be given as a ``(normal, offset)`` pair, a row ``[*normal, offset]`` of an array of shape
(m, d + 1), an object with ``normal`` and ``offset`` attributes (`symlib.symmetry.Symmetry`,
`symlib.parts.Plane`), or, for a list of planes, a `Detection` (its symmetries).
(normal, offset) and (-normal, -offset) are the same plane, so every comparison first orients
one normal to agree with the other. Offsets are in whatever units the planes are in.
"""

from __future__ import annotations

import math

import numpy as np

from symlib.symmetry import Detection, Symmetry


def plane_gap(a, b):
    """Angle and offset difference between two planes, identifying (n, l) with (-n, -l).

    The normal of `b` is oriented to agree with that of `a` (the sign that makes
    ``n_a @ n_b >= 0``), so the angle lies in [0, 90] degrees and the offsets are compared on
    the same orientation. For perpendicular planes both orientations are equally aligned and
    the smaller offset difference is returned.

    Parameters
    ----------
    a, b : (normal, offset)
        normal : array, shape (d,), unit; offset : float. Both planes in the same units.

    Returns
    -------
    angle_deg : float
        Angle between the normals, in degrees, in [0, 90].
    offset_diff : float
        Absolute difference of the offsets along the aligned unit normals, in the planes' units.
    """
    cos = float(a[0] @ b[0])
    angle = math.degrees(math.acos(min(1.0, abs(cos))))
    if cos > 0:
        diff = abs(a[1] - b[1])
    elif cos < 0:
        diff = abs(a[1] + b[1])
    else:
        diff = min(abs(a[1] - b[1]), abs(a[1] + b[1]))
    return angle, diff


def plane_gaps(normals_a, offsets_a, normals_b, offsets_b):
    """`plane_gap` between every plane of a set and every plane of another, as two matrices.

    Parameters
    ----------
    normals_a : array, shape (m, d)
        Unit normals; `offsets_a` : array, shape (m,).
    normals_b : array, shape (k, d)
        Unit normals; `offsets_b` : array, shape (k,).

    Returns
    -------
    angle_deg, offset_diff : array, shape (m, k)
        As `plane_gap` of plane i of the first set and plane j of the second.
    """
    normals_a, normals_b = np.asarray(normals_a, float), np.asarray(normals_b, float)
    offsets_a, offsets_b = np.asarray(offsets_a, float), np.asarray(offsets_b, float)
    cos = normals_a @ normals_b.T
    angle = np.degrees(np.arccos(np.minimum(1.0, np.abs(cos))))
    same = np.abs(offsets_a[:, None] - offsets_b[None, :])
    flipped = np.abs(offsets_a[:, None] + offsets_b[None, :])
    diff = np.where(cos > 0, same, np.where(cos < 0, flipped, np.minimum(same, flipped)))
    return angle, diff


def same_plane(a, b, max_angle, max_offset):
    """Whether two planes (normal, offset) are within `max_angle` degrees and `max_offset`.

    Both bounds are inclusive (``<=``); see `plane_gap` for how the two are measured.
    """
    angle, diff = plane_gap(a, b)
    return angle <= max_angle and diff <= max_offset


def mirror_normal(p, q, prior, min_gap=0.0):
    """Normal of the plane that best swaps each p with its q, or None when the pairs cannot tell.

    The leading eigenvector of sum (p - q)(p - q)^T over the pairs at least `min_gap` apart
    (pairs straddling the plane closely give no stable direction: noise sets their difference),
    oriented so that ``normal @ prior >= 0``.

    Parameters
    ----------
    p, q : array, shape (m, d)
        Paired points.
    prior : array, shape (d,)
        Orients the result.
    min_gap : float
        In the units of the points.

    Returns
    -------
    array, shape (d,), or None
        None when fewer than d pairs are at least `min_gap` apart.
    """
    diff = p - q
    wide = np.linalg.norm(diff, axis=1) >= min_gap
    if wide.sum() < p.shape[1]:
        return None
    _, vectors = np.linalg.eigh(diff[wide].T @ diff[wide])
    return vectors[:, -1] if vectors[:, -1] @ prior >= 0 else -vectors[:, -1]


def fit_plane(p, q, normal, min_gap=0.0):
    """Least-squares reflection plane of point pairs (the closed form of Mitra et al. 2007).

    The plane whose reflection best swaps each p with its q: the normal is `mirror_normal`, the
    leading eigenvector of sum (p - q)(p - q)^T, the offset the mean of n @ (p + q) / 2. One
    step of `symlib.refit.refine_plane` is this fit on the pairs it captures.

    Parameters
    ----------
    p, q : array, shape (m, d)
        Paired points (input units).
    normal : array, shape (d,)
        A prior normal: orients the result, and is kept when fewer than d pairs are at least
        `min_gap` apart (then only the offset is refitted).
    min_gap : float
        Pairs closer than this give no direction (they straddle the plane, where noise sets the
        difference) and are left out of the normal, not the offset; input units.

    Returns
    -------
    normal : array, shape (d,)
        Unit normal, ``normal @ prior >= 0``.
    offset : float
        Input units.
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    prior = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    new = mirror_normal(p, q, prior, min_gap)
    new = prior if new is None else new
    return new, float(np.mean((p + q) @ new) / 2.0)


def as_plane(plane, name="plane"):
    """Convert one plane to a unit normal and an offset.

    Parameters
    ----------
    plane : Symmetry, symlib.parts.Plane, tuple (normal, offset) or array, shape (d + 1,)
        The plane {x : normal @ x == offset}; the normal need not be unit length. Any object
        with ``normal`` and ``offset`` attributes is accepted.
    name : str
        The argument name used in error messages.

    Returns
    -------
    normal : array, shape (d,)
        Unit normal.
    offset : float
        Offset along the unit normal, in the units the plane was given in.
    """
    if isinstance(plane, Symmetry) and plane.kind != "reflection":
        raise ValueError(f"{name}: a {plane.kind} is not a plane; the plane metrics score "
                         "reflections")
    if isinstance(plane, Symmetry) or (hasattr(plane, "normal") and hasattr(plane, "offset")):
        normal, offset = plane.normal, plane.offset
    elif isinstance(plane, tuple) and len(plane) == 2:
        normal, offset = plane
    else:
        row = np.asarray(plane, dtype=float)
        if row.ndim != 1 or row.size < 3:
            raise ValueError(f"{name}: expected (normal, offset) or a row [*normal, offset]")
        normal, offset = row[:-1], row[-1]
    normal = np.asarray(normal, dtype=float)
    if normal.ndim != 1 or normal.size < 2:
        raise ValueError(f"{name}: the normal must be a vector of length d >= 2")
    offset = float(np.asarray(offset, dtype=float))
    norm = float(np.linalg.norm(normal))
    if not (np.isfinite(norm) and norm > 0 and np.isfinite(offset)):
        raise ValueError(f"{name}: expected a finite plane with a non-zero normal")
    return normal / norm, offset / norm


def as_planes(planes, name="planes", dims=None):
    """Convert a list of planes to an array of rows ``[*unit_normal, offset]``.

    Parameters
    ----------
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        See `as_plane` for the accepted forms of one plane. ``None`` means no planes.
    name : str
        The argument name used in error messages.
    dims : int, optional
        The required dimension d of the normals.

    Returns
    -------
    array, shape (m, d + 1)
        Unit normals and offsets, in the order given (strongest first for detections).
    """
    if planes is None:
        planes = ()
    if isinstance(planes, Detection):
        planes = planes.symmetries
    if isinstance(planes, np.ndarray):
        if planes.ndim != 2:
            raise ValueError(f"{name}: an array of planes must have shape (m, d + 1)")
        planes = list(planes)
    rows = []
    for i, plane in enumerate(planes):
        normal, offset = as_plane(plane, name=f"{name}[{i}]")
        rows.append(np.append(normal, offset))
    if not rows:
        width = 0 if dims is None else dims + 1
        return np.zeros((0, width))
    if len({row.size for row in rows}) != 1:
        raise ValueError(f"{name}: all planes must have the same dimension")
    out = np.stack(rows)
    if dims is not None and out.shape[1] != dims + 1:
        raise ValueError(f"{name}: expected planes in {dims} dimensions, got {out.shape[1] - 1}")
    return out
