"""Applications of detected symmetries (paper Section 5.2 and the sparse-view appendix).

Three uses of what `symlib.detect` returns:

* **symmetrization** (`symmetrize`, `symmetrize_mesh`): pull an imperfect shape onto a detected
  reflection, a simplified form of Mitra, Guibas and Pauly 2007, measured by `asymmetry`;
* **compression** (`compress`, `decompress`): the paper's sequential compression by the detected
  modes, a thin wrapper around `symlib.compression.compress` that also reports the reconstruction
  error;
* **sparse views** (`sparse_view_study`): detection on point clouds back-projected from 4, 6 and
  8 depth maps, scored against a library shape's planes.

Lengths are in the units of the input points unless a name or docstring says *normalized* (the
shape centred and scaled into [-1, 1]^d, paper Section 4.5).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from symlib import compression as _compression
from symlib import metrics
from symlib.planes import as_plane, as_planes, fit_plane
from symlib.shapes import mesh_normalization, noisy_mesh, normalize
from symlib.support import mirror_support
from symlib.symmetry import Detection, reflect_points
from symlib.tolerance import default_eps
from symlib.validation import (
    check_count,
    check_number,
    check_points,
    check_positive,
    check_seed,
    check_share,
)

# --------------------------------------------------------------------------------------------
# argument checks
# --------------------------------------------------------------------------------------------


#: Two distinct points are the least a reflection can pair up.
_MIN_POINTS = 2


def _check_plane(symmetry, dim, name="symmetry"):
    """Unit normal and offset of a plane-like argument, checked against the dimension."""
    plane_like = (hasattr(symmetry, "normal") and hasattr(symmetry, "offset")) or (
        isinstance(symmetry, tuple) and len(symmetry) == 2) or isinstance(symmetry, np.ndarray)
    if not plane_like:
        raise TypeError(f"{name}: expected a Symmetry, a Plane or a (normal, offset) pair, "
                        f"got {type(symmetry).__name__}")
    normal, offset = as_plane(symmetry, name=name)
    if normal.size != dim:
        raise ValueError(f"{name}: expected a plane in {dim} dimensions, got one in "
                         f"{normal.size}")
    return normal, offset


def tolerance(points):
    """Default mirror tolerance of a shape, in input units.

    `symlib.tolerance.default_eps` on the normalized shape (the tolerance `symlib.detect` verifies
    with when its ``eps`` is not given), mapped back to the units of `points`.

    Parameters
    ----------
    points : array, shape (n, d)

    Returns
    -------
    float
        Input units.
    """
    points = check_points(points, min_points=_MIN_POINTS)
    normalized, normalization = normalize(points)
    return float(normalization.length_to_input(default_eps(normalized)))


def _resolve_eps(points, eps):
    return tolerance(points) if eps is None else check_positive(eps, "eps")


def _resolve_support(points, symmetry, normal, offset, support, eps, tree):
    """The support mask: given, carried by the symmetry when it fits the points, else recomputed.

    A detection's `support_mask` belongs to the points it ran on; a mesh's vertices or a
    resampled surface are different points, so there the mask is recomputed with
    `symlib.support.mirror_support` at tolerance `eps`.
    """
    n = len(points)
    if support is not None:
        mask = np.asarray(support)
        if mask.dtype != bool or mask.shape != (n,):
            raise ValueError(f"support: expected a bool array of shape ({n},)")
        return mask
    carried = getattr(symmetry, "support_mask", None)
    if carried is not None and np.shape(carried) == (n,):
        return np.asarray(carried, dtype=bool)
    return mirror_support(points, normal, offset, _resolve_eps(points, eps), tree=tree)


# --------------------------------------------------------------------------------------------
# symmetrization
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Symmetrization:
    """What `symmetrize` returns.

    It has ``normal``, ``offset`` and ``support_mask`` like a `symlib.symmetry.Symmetry`, so it
    can be handed to `asymmetry` (and to `symmetrize` again) as the symmetry of `points`.

    Attributes
    ----------
    points : array, shape (n, d)
        The symmetrized points, input units, in the order of the input (unsupported points are
        the input's, unchanged).
    normal : array, shape (d,)
        Unit normal of the refitted plane {x : normal @ x == offset}, oriented like the input's.
    offset : float
        Input units.
    support_mask : array of bool, shape (n,)
        The points that were moved (the symmetry's support on the input points).
    partners : array of int, shape (n,)
        For each supported point, the index of its mirror partner in the input (the nearest
        neighbour of its mirror image, last iteration); -1 for unsupported points.
    """

    points: np.ndarray
    normal: np.ndarray
    offset: float
    support_mask: np.ndarray
    partners: np.ndarray

    def reflect(self, points):
        """Reflect points (array, shape (m, d), input units) in the refitted plane."""
        return reflect_points(points, self.normal, self.offset)


def symmetrize(points, symmetry, strength=1.0, *, support=None, eps=None, iterations=1):
    """Move a shape toward exact reflective symmetry (simplified Mitra, Guibas and Pauly 2007).

    1. Correspondences: every supported point p is paired with q, the nearest point of the shape
       to its mirror image T(p).
    2. Plane: the least-squares plane of those pairs (`fit_plane`). This is one ICP-like step:
       pairs may slide along the surface, so a plane far off moves only part of the way; the
       planes of `symlib.detect` have already been refined on the shape
       (`symlib.refit.refine_planes`), and here the fit only absorbs what the shape's
       imperfection shifts.
    3. Move: with T now the refitted reflection, each supported p goes to
       ``p + strength / 2 * (T(q) - p)``. Its partner does the same toward T(p), so a mutual
       pair at ``strength=1`` meets half-way at exact mirror images, and a point paired with
       itself (on the plane) is projected onto the plane.

    Points outside the support do not move. This is simpler than Mitra et al.'s method (which
    the paper uses), where a smooth deformation of the whole shape, found by minimizing a
    deformation energy, carries the unmatched parts along; here a mesh's unsupported vertices
    stay where they were. Nearest-neighbour pairs need not be
    mutual (q's nearest mirror neighbour may be another point), so one pass leaves a residual;
    ``iterations > 1`` repeats steps 1 and 3 on the moved points with the plane of the first pass,
    and `strength` then scales the total move.

    Parameters
    ----------
    points : array, shape (n, d)
        d = 2 or 3, input units.
    symmetry : Symmetry, symlib.parts.Plane, (normal, offset) or Symmetrization
        The reflection, in the units of `points`; its ``support_mask`` is used when it has one
        entry per point.
    strength : float in [0, 1]
        Share of the move: 0 leaves the points unchanged, 1 goes to the symmetric positions.
    support : array of bool, shape (n,), optional
        The points to move; overrides the symmetry's mask.
    eps : float, optional
        Mirror tolerance (input units) for recomputing the support when neither `support` nor a
        fitting mask is given, and the least pair gap of the plane fit. Default `tolerance`.
    iterations : int
        Correspondence-and-move passes.

    Returns
    -------
    Symmetrization
        The new points, the refitted plane, the support and the partners.
    """
    points = check_points(points, min_points=_MIN_POINTS)
    normal, offset = _check_plane(symmetry, points.shape[1])
    strength = check_share(strength, "strength")
    iterations = check_count(iterations, "iterations")
    eps = _resolve_eps(points, eps)
    tree = cKDTree(points)
    mask = _resolve_support(points, symmetry, normal, offset, support, eps, tree)
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        raise ValueError("symmetry: no point of the shape is supported; pass support= or a "
                         "larger eps")

    partner = tree.query(reflect_points(points[idx], normal, offset))[1]
    normal, offset = fit_plane(points[idx], points[partner], normal, min_gap=eps)
    current = points
    for it in range(iterations):
        if it:
            partner = cKDTree(current).query(reflect_points(current[idx], normal, offset))[1]
        moved = current.copy()
        moved[idx] = (current[idx] + reflect_points(current[partner], normal, offset)) / 2.0
        current = moved
    partners = np.full(len(points), -1)
    partners[idx] = partner
    return Symmetrization(
        points=points + strength * (current - points),
        normal=normal,
        offset=offset,
        support_mask=mask,
        partners=partners,
    )


def symmetrize_mesh(mesh, symmetry, strength=1.0, *, support=None, eps=None, iterations=1,
                    return_result=False):
    """Symmetrize a triangle mesh's vertices (`symmetrize`); the faces are kept.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    symmetry : Symmetry, symlib.parts.Plane or (normal, offset)
        In the mesh's units. A detection on surface samples carries a mask for those samples, not
        for the vertices, so the support is recomputed on the vertices at `eps` unless `support`
        is given.
    strength, support, eps, iterations
        As in `symmetrize` (`support` has one entry per vertex).
    return_result : bool
        Also return the `Symmetrization` of the vertices (refitted plane, support).

    Returns
    -------
    trimesh.Trimesh
        A new mesh; `mesh` is left unchanged.
    Symmetrization
        Only with ``return_result=True``.
    """
    import trimesh

    if not isinstance(mesh, trimesh.Trimesh):
        raise TypeError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    result = symmetrize(np.asarray(mesh.vertices), symmetry, strength, support=support, eps=eps,
                        iterations=iterations)
    out = trimesh.Trimesh(vertices=result.points, faces=np.array(mesh.faces), process=False)
    return (out, result) if return_result else out


def asymmetry(points, symmetry_or_plane, *, support=None, eps=None, per_point=False):
    """Mirror asymmetry: mean distance from the reflected support to the nearest shape point.

    Zero for a shape that the reflection maps onto itself point for point.

    Parameters
    ----------
    points : array, shape (n, d)
        Input units.
    symmetry_or_plane : Symmetry, Symmetrization, symlib.parts.Plane or (normal, offset)
        The reflection; a ``support_mask`` with one entry per point is used as the support.
    support : array of bool, shape (n,), optional
        The points to measure (overrides the mask). Compare shapes before and after
        `symmetrize` on the same mask.
    eps : float, optional
        Tolerance (input units) for recomputing the support when no mask fits (default
        `tolerance`).
    per_point : bool
        Return every supported point's distance instead of their mean.

    Returns
    -------
    float, or array of shape (k,) with `per_point`
        Input units.
    """
    points = check_points(points, min_points=_MIN_POINTS)
    normal, offset = _check_plane(symmetry_or_plane, points.shape[1], "symmetry_or_plane")
    tree = cKDTree(points)
    if eps is not None:
        check_positive(eps, "eps")
    mask = _resolve_support(points, symmetry_or_plane, normal, offset, support, eps, tree)
    if not mask.any():
        raise ValueError("support: no point to measure")
    dist, _ = tree.query(reflect_points(points[mask], normal, offset))
    return dist if per_point else float(np.mean(dist))


def asymmetric_mesh(mesh, plane, amount=0.05, noise=0.01, seed=0, max_edge=0.05):
    """An imperfect copy of a symmetric mesh: refined, deformed asymmetrically, noisy.

    Stands in for the paper's image-to-mesh output. The mesh is subdivided to edges of at most
    `max_edge`; each vertex x, at signed normalized distance t from `plane`, moves by
    ``amount * scale * (t * e + max(t, 0) * n)``, a shear along e (the in-plane direction of
    largest vertex spread) and a stretch of one side along the normal n; then every vertex moves
    along its normal by Gaussian noise (`symlib.shapes.noisy_mesh`).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    plane : Symmetry, symlib.parts.Plane or (normal, offset)
        The symmetry to break, in the mesh's units.
    amount : float
        Deformation per normalized unit of distance from the plane (0.05: a point 1 half-size
        from the plane shifts by 5% of the half-size).
    noise : float
        Standard deviation of the normal noise, as a fraction of the half-size.
    seed : int
        Seeds the noise.
    max_edge : float
        Longest edge after subdivision, normalized units (the vertices are the shape the
        symmetrization sees, so they must sample the surface).

    Returns
    -------
    trimesh.Trimesh
        A new mesh; `mesh` is left unchanged.
    """
    import trimesh

    if not isinstance(mesh, trimesh.Trimesh):
        raise TypeError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    normal, offset = _check_plane(plane, 3, "plane")
    amount = check_number(amount, "amount")
    scale = mesh_normalization(mesh).scale
    fine = mesh.subdivide_to_size(check_positive(max_edge, "max_edge") * scale)
    fine.merge_vertices()
    vertices = np.asarray(fine.vertices, dtype=float)
    t = (vertices @ normal - offset) / scale
    in_plane = vertices - np.outer(vertices @ normal, normal)
    _, _, axes = np.linalg.svd(in_plane - in_plane.mean(axis=0), full_matrices=False)
    shear = axes[0] - (axes[0] @ normal) * normal
    shear /= np.linalg.norm(shear)
    moved = vertices + amount * scale * (np.outer(t, shear) + np.outer(np.maximum(t, 0), normal))
    deformed = trimesh.Trimesh(vertices=moved, faces=np.array(fine.faces), process=False)
    return noisy_mesh(deformed, noise, seed=seed)


# --------------------------------------------------------------------------------------------
# compression
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Compression:
    """What `compress` returns: the compressed object and how well it reconstructs.

    Attributes
    ----------
    compressed : symlib.compression.Compressed
        Retained points, planes and steps (see `symlib.compression.compress` for the byte count).
    ratio : float
        Compressed bytes / original bytes (lower is better; 1 when nothing was removed).
    error : float
        Symmetric Hausdorff distance between the decoded and the input points, input units;
        at most `eps` by construction.
    mean_error : float
        Mean distance from each input point to the nearest decoded point, input units.
    eps : float
        The reconstruction tolerance used, input units.
    planes : array, shape (m, d + 1)
        The candidate planes handed to the compressor, ``[*unit_normal, offset]``, input units.
    """

    compressed: _compression.Compressed
    ratio: float
    error: float
    mean_error: float
    eps: float
    planes: np.ndarray

    @property
    def n_steps(self):
        """Number of reflection steps the compressor applied."""
        return len(self.compressed.n_removed)


def compress(points, symmetries, eps=None, n_modes=None):
    """Compress a shape by its detected symmetries (paper Section 5.2, "shape compression").

    The greedy sequential compression of `symlib.compression.compress`: each step applies the
    candidate plane that removes the most remaining points (a point goes when its mirror image is
    within `eps` of a kept one), until no plane saves bytes. The round trip is decoded here to
    report its error.

    Parameters
    ----------
    points : array, shape (n, d)
        Input units.
    symmetries : Detection, sequence of Symmetry / planes, or array, shape (m, d + 1)
        Candidate planes in the units of `points`, strongest first.
    eps : float, optional
        Reconstruction tolerance, input units. Default `tolerance` (the tolerance `symlib.detect`
        verified the symmetries with): a point is compressible under a plane exactly when that
        plane supports it.
    n_modes : int, optional
        Use only the first `n_modes` symmetries (the paper uses the first four).

    Returns
    -------
    Compression
    """
    points = check_points(points, min_points=_MIN_POINTS)
    if isinstance(symmetries, Detection):
        symmetries = symmetries.symmetries
    planes = as_planes(symmetries, name="symmetries")
    if planes.shape[0] and planes.shape[1] != points.shape[1] + 1:
        raise ValueError(f"symmetries: planes in {planes.shape[1] - 1} dimensions for points in "
                         f"{points.shape[1]}")
    if n_modes is not None:
        planes = planes[:check_count(n_modes, "n_modes")]
    eps = _resolve_eps(points, eps)
    packed = _compression.compress(points, planes, eps)
    decoded = _compression.decompress(packed)
    to_decoded, _ = cKDTree(decoded).query(points)
    to_input, _ = cKDTree(points).query(decoded)
    return Compression(
        compressed=packed,
        ratio=float(packed.ratio),
        error=float(max(to_decoded.max(), to_input.max())),
        mean_error=float(to_decoded.mean()),
        eps=eps,
        planes=planes,
    )


def decompress(compression):
    """Decode a `Compression` (or a `symlib.compression.Compressed`) back to points.

    Parameters
    ----------
    compression : Compression or symlib.compression.Compressed

    Returns
    -------
    array, shape (n', d)
        Input units; every input point is within ``eps`` of a decoded point and vice versa
        (n' <= n: one reflected point may stand for several removed ones).
    """
    if isinstance(compression, Compression):
        compression = compression.compressed
    if not isinstance(compression, _compression.Compressed):
        raise TypeError(f"compression: expected a Compression from compress(), got "
                        f"{type(compression).__name__}")
    return _compression.decompress(compression)


# --------------------------------------------------------------------------------------------
# sparse views
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SparseViewResult:
    """One row of `sparse_view_study`.

    Attributes
    ----------
    shape : str
    views : int
        Depth maps back-projected.
    n_points : int
        Points in the reconstructed cloud.
    strict, loose : dict
        `symlib.metrics.precision_recall_f1` against all the shape's planes (global and
        partial), strict (5 degrees, 0.05) and loose (20 degrees, 0.3) protocols.
    global_recall : float
        Share of the shape's global planes matched (strict) by some prediction.
    top : array, shape (k, 4)
        The `top` strongest predictions ``[*unit_normal, offset]``, normalized units of the cloud.
    top_error : array, shape (k, 2)
        For each of them, angle (degrees) and offset difference (normalized) to the nearest
        ground-truth plane (nearest by angle / 5 degrees + offset / 0.05).
    seconds : float
        Wall time of the detection.
    detection : Detection
    """

    shape: str
    views: int
    n_points: int
    strict: dict
    loose: dict
    global_recall: float
    top: np.ndarray
    top_error: np.ndarray
    seconds: float
    detection: Detection

    def to_row(self):
        """Flat dict for a table: counts, scores, top-plane errors."""
        return {
            "shape": self.shape, "views": self.views, "n_points": self.n_points,
            "n_pred": len(self.detection.symmetries),
            "f1": self.strict["f1"], "precision": self.strict["precision"],
            "recall": self.strict["recall"], "f1_loose": self.loose["f1"],
            "global_recall": self.global_recall,
            "top_angle_deg": [float(a) for a in self.top_error[:, 0]],
            "top_offset": [float(o) for o in self.top_error[:, 1]],
            "seconds": self.seconds,
        }


def _view_seed(seed, views):
    # Independent camera draws per view count, reproducible from one seed.
    return int(np.random.SeedSequence([int(seed), int(views)]).generate_state(1)[0])


def _nearest(plane, truth):
    """Angle and offset to the ground-truth plane closest on the strict protocol's scales."""
    max_angle, max_offset, _ = metrics.PROTOCOLS["strict"]
    if not len(truth):
        return (float("nan"), float("nan"))
    gaps = [metrics.plane_distance(plane, other) for other in truth]
    return min(gaps, key=lambda g: g[0] / max_angle + g[1] / max_offset)


def sparse_view_study(shape, views=(4, 6, 8), *, seed=0, resolution=64, top=3, detect_kw=None):
    """Detect symmetries on sparse-view reconstructions of a library shape (paper appendix).

    For each view count, `symlib.shapes.sparse_view_points` back-projects that many random depth
    maps of the shape's mesh into a cloud that holds only the surfaces some camera saw; the
    cloud is detected on (`symlib.detect`) and its planes are scored against the shape's
    ground-truth planes in the cloud's normalized units.

    Parameters
    ----------
    shape : str or symlib.parts.Shape
        A 3D library shape (it carries its mesh and planes).
    views : sequence of int
        View counts (the paper: 4, 6, 8).
    seed : int
        Seeds the cameras (one independent draw per view count) and the detection.
    resolution : int
        Rays per image side.
    top : int
        How many of the strongest planes to report.
    detect_kw : dict, optional
        Further `symlib.detect` arguments (e.g. smaller ``n_pairs`` for a quick run).

    Returns
    -------
    tuple of SparseViewResult
        One per view count, in the given order.
    """
    from symlib.library import load_shape
    from symlib.pipeline import detect
    from symlib.shapes import sparse_view_points

    if isinstance(shape, str):
        shape = load_shape(shape)
    if getattr(shape, "mesh", None) is None or getattr(shape, "dim", None) != 3:
        raise ValueError("shape: expected a 3D library shape (a name or a Shape with a mesh)")
    views = tuple(check_count(v, "views") for v in np.atleast_1d(views).tolist())
    top = check_count(top, "top")
    seed = check_seed(seed)
    out = []
    for n_views in views:
        cloud = sparse_view_points(shape.mesh, views=n_views, seed=_view_seed(seed, n_views),
                                   resolution=resolution)
        if len(cloud) < 3:
            raise ValueError(f"views: {n_views} views saw fewer than 3 points of the shape")
        start = time.perf_counter()
        det = detect(cloud, seed=seed, **(detect_kw or {}))
        seconds = time.perf_counter() - start
        pred = metrics.normalized_planes(det)
        truth = metrics.normalized_planes(shape.planes, det.normalization)
        glob = metrics.normalized_planes(shape.global_planes, det.normalization)
        matched = metrics.match_planes(pred, glob, "strict")
        best = pred[:top]
        error = np.array([_nearest(plane, truth) for plane in best]).reshape(-1, 2)
        out.append(SparseViewResult(
            shape=shape.name,
            views=n_views,
            n_points=len(cloud),
            strict=metrics.precision_recall_f1(pred, truth, "strict"),
            loose=metrics.precision_recall_f1(pred, truth, "loose"),
            global_recall=len(matched) / len(glob) if len(glob) else float("nan"),
            top=best,
            top_error=error,
            seconds=seconds,
            detection=det,
        ))
    return tuple(out)
