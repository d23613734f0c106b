"""Shapes to detect symmetries on: glyph outlines, mesh surfaces, point clouds, and their noise.

Everything here is plain NumPy at the edge of the library (matplotlib for glyphs, trimesh for
meshes). The detectors work in *normalized shape units*: the shape centred at its centre of mass
and scaled into [-1, 1]^d (paper Section 4.5). `normalize` returns the `Normalization` that maps
results back to the user's *input units*.

Sampling conventions
--------------------
* Glyph and polygon outlines (`glyph_points`) are sampled by *jittered stratified* arc length:
  the total length is cut into n equal strata and one point is drawn uniformly inside each, so
  the density along the outline is uniform up to one point per stratum, and the centre of mass of
  the samples matches the outline's to about 1/n of its size. The samples are returned in a
  random order (so that ``points[:k]`` is still spread over the whole outline).
* Mesh surfaces (`mesh_points`) are sampled i.i.d., area-weighted, by trimesh.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from symlib.validation import check_count, check_nonnegative, check_points

#: The 2D dataset's fonts: ten upright faces that ship with matplotlib. An entry is a family name
#: optionally followed by ``":bold"`` (parsed by `font_properties`).
FONTS = (
    "DejaVu Sans",
    "DejaVu Sans:bold",
    "DejaVu Serif",
    "DejaVu Serif:bold",
    "DejaVu Sans Mono",
    "DejaVu Sans Mono:bold",
    "STIXGeneral",
    "STIXGeneral:bold",
    "cmr10",
    "cmss10",
)

_WEIGHTS = {"normal": 400, "regular": 400, "bold": 700}
_MESH_SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}
_CLOUD_SUFFIXES = {".xyz", ".npy", ".csv", ".txt"}
# Curve pieces of a glyph are flattened into this many chords; with a font size of 1 em the
# chord error of a quadratic/cubic Bezier piece is then below 1e-5 em.
_BEZIER_STEPS = 64


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# Normalization
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Normalization:
    """The similarity x_norm = (x_input - center) / scale used by `normalize`.

    Planes are written {x : normal @ x == offset}. Uniform scaling and translation keep the
    normal, so only the offset changes: offset_input = offset_norm * scale + normal @ center
    (for a unit normal).

    Attributes
    ----------
    center : array, shape (d,)
        Centre of mass of the input points, in input units.
    scale : float
        max |coordinate| after centring, in input units; normalized points lie in [-1, 1]^d.
    """

    center: np.ndarray
    scale: float

    @property
    def dim(self):
        """Dimension d of the space."""
        return len(self.center)

    def _points(self, points):
        arr = check_points(points, dims=(self.dim,), min_points=0)
        return arr

    def _plane(self, normal, offset):
        normal = np.asarray(normal, dtype=float)
        if normal.shape != (self.dim,):
            raise ValueError(f"normal: expected shape ({self.dim},), got {normal.shape}")
        norm = np.linalg.norm(normal)
        if not np.isfinite(norm) or norm == 0:
            raise ValueError("normal: expected a finite non-zero vector")
        offset = float(offset)
        if not np.isfinite(offset):
            raise ValueError("offset: expected a finite number")
        return normal / norm, offset / norm

    def to_normalized(self, points):
        """Map input points, shape (n, d), to normalized units."""
        return (self._points(points) - self.center) / self.scale

    def to_input(self, points):
        """Map normalized points, shape (n, d), back to input units."""
        return self._points(points) * self.scale + self.center

    def plane_to_input(self, normal, offset):
        """Map a plane from normalized to input coordinates.

        Parameters
        ----------
        normal : array, shape (d,)
            Need not be unit length.
        offset : float
            In normalized units (relative to `normal`'s length).

        Returns
        -------
        normal : array, shape (d,)
            Unit normal (unchanged direction).
        offset : float
            In input units.
        """
        unit, off = self._plane(normal, offset)
        return unit, float(off * self.scale + unit @ self.center)

    def plane_to_normalized(self, normal, offset):
        """Map a plane from input to normalized coordinates; the inverse of `plane_to_input`.

        Returns
        -------
        normal : array, shape (d,)
            Unit normal.
        offset : float
            In normalized units.
        """
        unit, off = self._plane(normal, offset)
        return unit, float((off - unit @ self.center) / self.scale)

    def length_to_input(self, length):
        """Convert a length (e.g. an epsilon) from normalized to input units."""
        return float(length) * self.scale

    def length_to_normalized(self, length):
        """Convert a length from input to normalized units."""
        return float(length) / self.scale


def normalize(points):
    """Centre points at their centre of mass and scale them into [-1, 1]^d (paper Sec. 4.5).

    Parameters
    ----------
    points : array_like, shape (n, d), d in {2, 3}
        Input units.

    Returns
    -------
    points : array, shape (n, d)
        Normalized units: mean zero, max |coordinate| == 1.
    transform : Normalization
        Maps points, planes and lengths between the two coordinate systems.
    """
    arr = check_points(points)
    center = arr.mean(axis=0)
    scale = float(np.max(np.abs(arr - center)))
    transform = Normalization(center=center, scale=scale)
    return (arr - center) / scale, transform


# --------------------------------------------------------------------------------------------
# Outlines (polylines) and glyphs
# --------------------------------------------------------------------------------------------


def sample_polylines(polylines, n, seed=0, return_index=False):
    """Sample n points uniformly by arc length on closed or open polylines (jittered strata).

    Parameters
    ----------
    polylines : list of array, each shape (m_i, d)
        Vertex chains; a closed contour repeats its first vertex at the end.
    n : int
    seed : int
    return_index : bool
        Also return which polyline each point lies on.

    Returns
    -------
    points : array, shape (n, d)
        In random order.
    index : array of int, shape (n,)
        Only if `return_index`.
    """
    n = check_count(n, "n")
    starts, vectors, owner = [], [], []
    for i, line in enumerate(polylines):
        line = np.asarray(line, dtype=float)
        if len(line) >= 2:
            starts.append(line[:-1])
            vectors.append(np.diff(line, axis=0))
            owner.append(np.full(len(line) - 1, i))
    if not starts:
        raise ValueError("polylines: expected at least one chain of two or more vertices")
    starts, vectors, owner = np.concatenate(starts), np.concatenate(vectors), np.concatenate(owner)
    lengths = np.linalg.norm(vectors, axis=1)
    total = lengths.sum()
    if not np.isfinite(total) or total <= 0:
        raise ValueError("polylines: the outline has zero length")
    rng = np.random.default_rng(seed)
    # One uniform draw per stratum of length total / n: uniform density without clumps.
    s = (np.arange(n) + rng.random(n)) * (total / n)
    cumulative = np.cumsum(lengths)
    seg = np.minimum(np.searchsorted(cumulative, s, side="right"), len(lengths) - 1)
    # Zero-length segments are never chosen: searchsorted skips repeated cumulative values.
    t = (s - (cumulative[seg] - lengths[seg])) / np.where(lengths[seg] > 0, lengths[seg], 1.0)
    points = starts[seg] + np.clip(t, 0.0, 1.0)[:, None] * vectors[seg]
    order = rng.permutation(n)
    if return_index:
        return points[order], owner[seg][order]
    return points[order]


def outline_normalization(polylines):
    """Return the exact `Normalization` of an outline: arc-length centroid, max |coordinate|.

    This is the limit of `normalize` on ever denser arc-length samples of the outline.

    Parameters
    ----------
    polylines : list of array, each shape (m_i, d)

    Returns
    -------
    Normalization
    """
    a = np.concatenate([np.asarray(c, dtype=float)[:-1] for c in polylines])
    b = np.concatenate([np.asarray(c, dtype=float)[1:] for c in polylines])
    length = np.linalg.norm(b - a, axis=1)
    if length.sum() <= 0:
        raise ValueError("polylines: the outline has zero length")
    # Each segment's mass sits at its midpoint, weighted by its length.
    center = ((a + b) / 2.0 * length[:, None]).sum(axis=0) / length.sum()
    scale = float(np.max(np.abs(np.concatenate([a, b]) - center)))
    return Normalization(center=center, scale=scale)


def font_properties(font):
    """Resolve a font entry to matplotlib `FontProperties`, refusing silent fallbacks.

    Parameters
    ----------
    font : str or os.PathLike
        A path to a .ttf/.otf file, or a family name known to matplotlib optionally followed by
        ``":bold"`` (or ``":normal"``), e.g. ``"DejaVu Serif:bold"``.

    Returns
    -------
    matplotlib.font_manager.FontProperties

    Raises
    ------
    ValueError
        For an unknown family or weight, or a missing font file.
    """
    from matplotlib import font_manager

    if isinstance(font, os.PathLike) or (
        isinstance(font, str) and Path(font).suffix.lower() in {".ttf", ".otf"}
    ):
        path = Path(font)
        if not path.is_file():
            raise ValueError(f"font: font file {str(path)!r} does not exist")
        return font_manager.FontProperties(fname=str(path))
    if not isinstance(font, str) or not font.strip():
        raise ValueError(f"font: expected a family name or a font file path, got {font!r}")
    family, _, weight = font.partition(":")
    family, weight = family.strip(), (weight.strip().lower() or "normal")
    if weight not in _WEIGHTS:
        raise ValueError(f"font: unknown weight {weight!r} in {font!r}; use ':bold' or ':normal'")
    prop = font_manager.FontProperties(family=family, weight=weight)
    with warnings.catch_warnings():
        # findfont warns before falling back to another weight; we check the weight ourselves.
        warnings.simplefilter("ignore")
        try:
            fname = font_manager.findfont(prop, fallback_to_default=False)
        except ValueError:
            raise ValueError(f"font: unknown font family {family!r}") from None
    entries = [e for e in font_manager.fontManager.ttflist if e.fname == fname]
    found = entries[0].weight if entries else _WEIGHTS[weight]
    found = _WEIGHTS.get(found, found) if isinstance(found, str) else found
    if abs(int(found) - _WEIGHTS[weight]) > 100:
        raise ValueError(f"font: family {family!r} has no {weight} face")
    return font_manager.FontProperties(fname=fname)


def _check_letter(letter):
    if not isinstance(letter, str) or len(letter) != 1:
        raise ValueError(f"letter: expected a single character, got {letter!r}")
    if not letter.isprintable() or letter.isspace():
        raise ValueError(f"letter: expected a printable, non-blank character, got {letter!r}")
    return letter


def glyph_outline(letter, font="DejaVu Sans"):
    """Return the outline of a glyph as closed polylines, Bezier curves flattened finely.

    Parameters
    ----------
    letter : str
        A single printable character present in the font.
    font : str or os.PathLike
        See `font_properties`.

    Returns
    -------
    list of array, each shape (m_i, 2)
        Closed contours (first vertex repeated at the end), outer outlines and holes alike,
        in em units (font size 1).
    """
    from matplotlib.font_manager import get_font
    from matplotlib.textpath import TextPath

    letter = _check_letter(letter)
    prop = font_properties(font)
    try:
        face = get_font(prop.get_file())
    except Exception as exc:  # not a font file FreeType can read
        raise ValueError(f"font: could not read font {font!r}: {exc}") from None
    if face.get_char_index(ord(letter)) == 0:
        raise ValueError(f"letter: {letter!r} has no glyph in font {font!r}")
    try:
        path = TextPath((0, 0), letter, size=1, prop=prop)
    except Exception as exc:
        raise ValueError(f"letter: could not render {letter!r} in font {font!r}: {exc}") from None
    contours, current = [], []
    steps = np.linspace(0.0, 1.0, _BEZIER_STEPS + 1)[1:]
    for segment, _code in path.iter_bezier():
        if segment.degree == 0:  # MOVETO starts a new contour
            if len(current) > 1:
                contours.append(np.vstack(current))
            current = [segment.control_points]
            continue
        ts = steps if segment.degree > 1 else np.array([1.0])
        current.append(segment(ts))
    if len(current) > 1:
        contours.append(np.vstack(current))
    closed = []
    for c in contours:
        if not np.allclose(c[0], c[-1]):
            c = np.vstack([c, c[:1]])
        closed.append(c)
    if not closed or sum(np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in closed) == 0:
        raise ValueError(f"letter: {letter!r} has an empty glyph in font {font!r}")
    return closed


def glyph_points(letter, font="DejaVu Sans", n=2000, seed=0):
    """Sample points uniformly by arc length on the outline of a glyph.

    All contours count, holes included (the inside of 'O' as well as its outside). Sampling is
    jittered stratified (see the module docstring), deterministic under `seed`.

    Parameters
    ----------
    letter : str
        A single printable character with a non-empty glyph in the font.
    font : str or os.PathLike
        A family name such as ``"DejaVu Sans"`` or ``"STIXGeneral:bold"`` (see `FONTS`), or a
        path to a .ttf/.otf file.
    n : int
        Number of points.
    seed : int

    Returns
    -------
    array, shape (n, 2)
        Em units (font size 1); y points up. Use `normalize` for the detector's units.
    """
    n = check_count(n, "n")
    return sample_polylines(glyph_outline(letter, font), n, seed=seed)


# --------------------------------------------------------------------------------------------
# Meshes and point clouds
# --------------------------------------------------------------------------------------------


def _as_path(value):
    if isinstance(value, (str, os.PathLike)):
        return Path(value)
    return None


def _read_cloud(path):
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            data = np.load(path, allow_pickle=False)
        else:
            delimiter = "," if suffix == ".csv" else None
            try:
                data = np.loadtxt(path, delimiter=delimiter, ndmin=2)
            except ValueError:  # a header row
                data = np.loadtxt(path, delimiter=delimiter, ndmin=2, skiprows=1)
    except Exception as exc:
        raise ValueError(f"mesh_or_path: could not read point cloud {str(path)!r}: {exc}") from None
    return data


def _cloud_arrays(data, name="mesh_or_path"):
    data = np.asarray(data)
    if data.ndim != 2 or data.shape[1] not in (3, 6):
        raise ValueError(
            f"{name}: expected a point cloud of shape (m, 3) or (m, 6), got {data.shape}"
        )
    points = check_points(data[:, :3], name=name, dims=(3,))
    normals = None
    if data.shape[1] == 6:
        normals = check_points(data[:, 3:], name=f"{name} normals", dims=(3,), min_points=1)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(length == 0):
            raise ValueError(f"{name}: contains zero-length normals")
        normals = normals / length
    return points, normals


def estimate_normals(points, k=16, orient=True):
    """Estimate unit normals of a point cloud by PCA of each point's k nearest neighbours.

    Each normal is the direction of least variance of the neighbourhood. With `orient`, it is
    turned away from the centroid of the cloud (right for star-shaped objects; a heuristic
    otherwise); without, its sign is arbitrary, as the rotation detector's pair votes expect of
    unoriented normals. In 2D it is the normal of a sampled curve.

    Parameters
    ----------
    points : array, shape (m, 3) or (m, 2)
    k : int
        Neighbourhood size (including the point itself).
    orient : bool

    Returns
    -------
    array, shape (m, d)
    """
    points = check_points(points)
    k = min(check_count(k, "k"), len(points))
    _, nbr = cKDTree(points).query(points, k=k, workers=-1)
    local = points[nbr] - points[nbr].mean(axis=1, keepdims=True)
    cov = np.einsum("mki,mkj->mij", local, local)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]  # eigh sorts ascending: column 0 is the least-variance direction
    if orient:
        outward = np.einsum("mi,mi->m", normals, points - points.mean(axis=0))
        normals[outward < 0] *= -1
    return normals


def load_mesh(mesh_or_path, name="mesh_or_path"):
    """Load a triangle mesh from a file or check a trimesh object.

    Parameters
    ----------
    mesh_or_path : trimesh.Trimesh, trimesh.Scene, str or os.PathLike
        .obj, .ply, .stl, .off, .glb or .gltf file; a scene is flattened into one mesh.

    Returns
    -------
    trimesh.Trimesh
        With at least one face of positive area.
    """
    import trimesh

    path = _as_path(mesh_or_path)
    if path is not None:
        if not path.is_file():
            raise ValueError(f"{name}: file {str(path)!r} does not exist")
        try:
            loaded = trimesh.load(str(path), force="mesh")
        except Exception as exc:
            raise ValueError(f"{name}: could not read mesh {str(path)!r}: {exc}") from None
    else:
        loaded = mesh_or_path
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh)]
        loaded = trimesh.util.concatenate(geoms) if geoms else None
    if not isinstance(loaded, trimesh.Trimesh):
        raise ValueError(f"{name}: expected a triangle mesh, got {type(loaded).__name__}")
    if len(loaded.faces) == 0 or not np.isfinite(loaded.area) or loaded.area <= 0:
        raise ValueError(f"{name}: the mesh has no faces of positive area")
    if not np.all(np.isfinite(loaded.vertices)):
        raise ValueError(f"{name}: the mesh has NaN or infinite vertices")
    return loaded


def mesh_points(mesh_or_path, n=5000, seed=0):
    """Sample points and normals on a mesh surface, or read and subsample a point cloud.

    Parameters
    ----------
    mesh_or_path : trimesh.Trimesh, trimesh.Scene, trimesh.PointCloud, array, str or PathLike
        A mesh (object or .obj/.ply/.stl/.off/.glb file) or a point cloud: an array of shape
        (m, 3) or (m, 6) (xyz + normals) or a .xyz/.txt (whitespace), .csv (comma, optional
        header row) or .npy file holding one.
    n : int
        Number of samples. Meshes are sampled area-weighted (i.i.d., trimesh); a point cloud
        returns min(n, m) of its points, chosen without replacement.
    seed : int

    Returns
    -------
    points : array, shape (n, 3)
        Input units.
    normals : array, shape (n, 3)
        Unit face normals for meshes; for clouds the stored normals or PCA estimates
        (`estimate_normals`).
    """
    import trimesh

    n = check_count(n, "n")
    path = _as_path(mesh_or_path)
    cloud = None
    if isinstance(mesh_or_path, np.ndarray):
        cloud = _cloud_arrays(mesh_or_path)
    elif isinstance(mesh_or_path, trimesh.PointCloud):
        cloud = _cloud_arrays(np.asarray(mesh_or_path.vertices))
    elif path is not None and path.suffix.lower() in _CLOUD_SUFFIXES:
        if not path.is_file():
            raise ValueError(f"mesh_or_path: file {str(path)!r} does not exist")
        cloud = _cloud_arrays(_read_cloud(path))
    elif path is not None and path.suffix.lower() not in _MESH_SUFFIXES:
        raise ValueError(
            f"mesh_or_path: unsupported file type {path.suffix!r}; expected one of "
            f"{sorted(_MESH_SUFFIXES | _CLOUD_SUFFIXES)}"
        )
    elif path is not None and path.suffix.lower() == ".ply" and path.is_file():
        # A PLY file may hold vertices only: treat it as a point cloud then.
        try:
            loaded = trimesh.load(str(path))
        except Exception as exc:
            raise ValueError(f"mesh_or_path: could not read {str(path)!r}: {exc}") from None
        if isinstance(loaded, trimesh.PointCloud):
            cloud = _cloud_arrays(np.asarray(loaded.vertices))
    if cloud is not None:
        points, normals = cloud
        rng = np.random.default_rng(seed)
        keep = rng.choice(len(points), size=min(n, len(points)), replace=False)
        if normals is None:
            normals = estimate_normals(points)
        return points[keep], normals[keep]
    mesh = load_mesh(mesh_or_path)
    points, faces = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(points, dtype=float), np.asarray(mesh.face_normals[faces], dtype=float)


def mesh_normalization(mesh):
    """Return the `Normalization` of a mesh surface (area-weighted centroid, max |coordinate|).

    This is what `normalize` gives on dense surface samples (the max of |coordinate| over a
    triangle is attained at a vertex).

    Parameters
    ----------
    mesh : trimesh.Trimesh

    Returns
    -------
    Normalization
    """
    mesh = load_mesh(mesh, name="mesh")
    area = mesh.area_faces
    center = (mesh.triangles_center * area[:, None]).sum(axis=0) / area.sum()
    used = np.unique(mesh.faces)
    scale = float(np.max(np.abs(mesh.vertices[used] - center)))
    return Normalization(center=center, scale=scale)


def add_noise(points, level, seed=0, normals=None):
    """Perturb points with Gaussian noise, as in the paper's robustness study (Sec. 4.5).

    Parameters
    ----------
    points : array, shape (n, d)
        Usually normalized units, so that `level` is a fraction of the shape's half-size.
    level : float
        Standard deviation of the noise, in the units of `points` (the paper uses 0, 0.01,
        0.03, 0.05 in 2D).
    seed : int
    normals : array, shape (n, d), optional
        If given, each point moves along its (unit-normalized) normal by a N(0, level^2)
        amount instead of isotropically.

    Returns
    -------
    array, shape (n, d)
    """
    points = check_points(points, min_points=1)
    level = check_nonnegative(level, "level")
    rng = np.random.default_rng(seed)
    if normals is None:
        return points + level * rng.standard_normal(points.shape)
    normals = check_points(normals, name="normals", dims=(points.shape[1],), min_points=1)
    if normals.shape != points.shape:
        raise ValueError(f"normals: expected shape {points.shape}, got {normals.shape}")
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(length == 0):
        raise ValueError("normals: contains zero-length vectors")
    return points + level * rng.standard_normal((len(points), 1)) * (normals / length)


def noisy_mesh(mesh, level, seed=0):
    """Displace every vertex along its vertex normal by Gaussian noise (paper Sec. 4.5, 3D).

    Parameters
    ----------
    mesh : trimesh.Trimesh or path
    level : float
        Standard deviation as a fraction of the mesh's normalized scale (`mesh_normalization`):
        0.01 is 1% of the shape's half-size. The paper goes up to 3%.
    seed : int

    Returns
    -------
    trimesh.Trimesh
        A new mesh with the same faces; `mesh` is left unchanged.
    """
    import trimesh

    mesh = load_mesh(mesh, name="mesh")
    level = check_nonnegative(level, "level")
    scale = mesh_normalization(mesh).scale
    rng = np.random.default_rng(seed)
    shift = level * scale * rng.standard_normal((len(mesh.vertices), 1))
    vertices = mesh.vertices + shift * mesh.vertex_normals
    return trimesh.Trimesh(vertices=vertices, faces=mesh.faces.copy(), process=False)


def sparse_view_points(mesh, views=4, seed=0, resolution=64):
    """Back-project depth maps from a few random views into a point cloud (paper appendix).

    Cameras sit on a sphere of three bounding radii around the mesh's bounding-box centre, at
    uniformly random directions, looking at the centre with a field of view that just holds the
    bounding sphere. Each casts a `resolution` x `resolution` grid of rays; the first hit of each
    ray is its depth, and back-projecting depth along the ray gives the hit point. Only surfaces
    seen from some camera appear, which is the incompleteness the appendix studies.

    Parameters
    ----------
    mesh : trimesh.Trimesh or path
    views : int
        Number of viewpoints (the paper uses 4, 6 and 8).
    seed : int
    resolution : int
        Rays per image side. 64 gives up to 4096 rays per view: about 0.1 s per view on the
        library's meshes with trimesh's rtree ray caster (no embree needed).

    Returns
    -------
    array, shape (m, 3)
        Input units; m depends on how much of each image the mesh covers.
    """
    mesh = load_mesh(mesh, name="mesh")
    views = check_count(views, "views")
    resolution = check_count(resolution, "resolution")
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    center = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo) / 2.0)
    distance = 3.0 * radius
    half_width = np.tan(np.arcsin(radius / distance))  # image-plane half size at depth 1
    grid = np.linspace(-half_width, half_width, resolution)
    u, v = (g.reshape(-1) for g in np.meshgrid(grid, grid))
    clouds = []
    for _ in range(views):
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        eye = center + distance * direction
        forward = -direction
        helper = np.eye(3)[np.argmin(np.abs(forward))]  # any axis not parallel to forward
        right = np.cross(forward, helper)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        rays = forward[None] + u[:, None] * right[None] + v[:, None] * up[None]
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        origins = np.repeat(eye[None], len(rays), axis=0)
        hits, ray_index, _ = mesh.ray.intersects_location(origins, rays, multiple_hits=False)
        if len(hits):
            depth = np.einsum("mi,mi->m", hits - eye, rays[ray_index])
            clouds.append(eye + depth[:, None] * rays[ray_index])
    if not clouds:
        return np.zeros((0, 3))
    return np.concatenate(clouds)
