"""A library of shapes whose reflection planes are known by construction.

Every shape is built from simple parts (polygons in 2D; boxes and 32-sided cylinders from
trimesh in 3D) in a local frame where its planes are easy to state, then moved to a generic
pose (rotated and translated), planes and all. Planes are reported in the shape's own *input*
coordinates, like every result in symlib.

Ground-truth format
-------------------
A `Plane` is {x : normal @ x == offset} with a unit `normal` and an `offset` in input units,
`part` the tuple of part labels (see `Shape.part_labels`) whose union the reflection maps onto
itself, `kind` ``"global"`` when that union is the whole shape, else ``"partial"``, and `share`
the part's share of the whole shape (of the outline length in 2D, of the surface area in 3D;
exact, from the construction, so 1.0 for a global plane).

How the 3D planes are found
---------------------------
Candidates are the planes normal to the local axes through a part's centre or midway between
two parts' centres. A candidate is a symmetry of part i if the mirror image of part i is,
exactly, some part j (same primitive, same size, mirrored centre). Every box and cylinder used
here is symmetric under the three local axis reflections through its own centre, and no box has
two equal side lengths, so these are all the axis-normal planes. Not listed: the oblique planes
through a cylinder's axis (a 32-gon prism has 32 of them) and rotational symmetries.

Letters
-------
``"letter/<A-Z>/<font>"`` names the glyph outline of the 2D dataset; its global axes come from
the hand-checked table in ``symlib/data/letter_axes.json`` (see `letter_axes`); share 1.0.

Composites
----------
``"composite/<family>_<i>"`` names a benchmark shape of distinct parts in their own poses, each
plane partial, built deterministically by `symlib.composites` (its docstring says how):
``letters_0`` to ``letters_7`` (2D, two letters of different sizes side by side, one part each),
``boxes_0`` to ``boxes_3`` (three boxes) and ``mixed_0`` to ``mixed_3`` (boxes, cylinders and
triangular or hexagonal prisms). `list_shapes` lists them only with ``composites=True``.
"""

from __future__ import annotations

import json
import string
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np
from scipy.spatial.transform import Rotation

from symlib.shapes import (
    FONTS,
    _check_count,
    glyph_outline,
    outline_normalization,
    sample_polylines,
)
from symlib.support import mirror_support
from symlib.symmetry import reflect_points

LETTERS = tuple(string.ascii_uppercase)
_LETTER_PREFIX = "letter/"
_AXIS_NORMALS = {"vertical": (1.0, 0.0), "horizontal": (0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class Plane:
    """A ground-truth reflection plane (a line in 2D), in input coordinates.

    Attributes
    ----------
    normal : array, shape (d,)
        Unit normal.
    offset : float
        The plane is {x : normal @ x == offset}; input units.
    part : tuple of int
        Part labels (`Shape.part_labels`) whose union the reflection maps onto itself.
    kind : str
        ``"global"`` (the whole shape) or ``"partial"``.
    share : float
        The part's share of the whole shape, in [0, 1]: of the outline length in 2D, of the
        surface area in 3D. Defaults to 1.0, the share of a global plane.
    """

    normal: np.ndarray
    offset: float
    part: tuple
    kind: str
    share: float = 1.0

    def reflect(self, points):
        """Reflect points, shape (n, d), in this plane."""
        return reflect_points(points, self.normal, self.offset)

    def to_dict(self):
        """JSON-friendly form."""
        return {
            "normal": [float(v) for v in self.normal],
            "offset": float(self.offset),
            "part": [int(p) for p in self.part],
            "kind": self.kind,
            "share": float(self.share),
        }


@dataclass(frozen=True, eq=False)
class Shape:
    """A sampled shape with its ground-truth planes.

    Attributes
    ----------
    name : str
    dim : int
        2 or 3.
    points : array, shape (n, d)
        Input units.
    normals : array, shape (n, d) or None
        Unit surface normals (3D); None for 2D outlines.
    planes : tuple of Plane
        Global planes first, then partial planes, larger parts first.
    mesh : trimesh.Trimesh or None
        The surface the 3D points were sampled from (None in 2D).
    part_labels : array of int, shape (n,)
        Which part each point was sampled from.
    part_names : tuple of str
        Name of each part label.
    """

    name: str
    dim: int
    points: np.ndarray
    normals: np.ndarray | None
    planes: tuple
    mesh: object
    part_labels: np.ndarray
    part_names: tuple = ()

    def part_mask(self, plane):
        """Return the points of the part a plane belongs to, as a bool array of shape (n,)."""
        return np.isin(self.part_labels, np.asarray(plane.part, dtype=int))

    @property
    def global_planes(self):
        """The planes of kind ``"global"``."""
        return tuple(p for p in self.planes if p.kind == "global")

    @property
    def partial_planes(self):
        """The planes of kind ``"partial"``."""
        return tuple(p for p in self.planes if p.kind == "partial")


# --------------------------------------------------------------------------------------------
# Poses: planes move with the shape
# --------------------------------------------------------------------------------------------


def _rotation(dim, angles):
    if dim == 2:
        c, s = np.cos(angles), np.sin(angles)
        return np.array([[c, -s], [s, c]])
    return Rotation.from_euler("xyz", angles).as_matrix()


def _move_plane(normal, offset, rot, shift):
    # x' = R x + t maps {n . x = c} to {(R n) . x' = c + (R n) . t}.
    normal = rot @ (np.asarray(normal, dtype=float) / np.linalg.norm(normal))
    return normal, float(offset + normal @ shift)


def _line(point, angle):
    """Return normal and offset of the 2D line through `point` at direction `angle` (radians)."""
    normal = np.array([-np.sin(angle), np.cos(angle)])
    return normal, float(normal @ np.asarray(point, dtype=float))


# --------------------------------------------------------------------------------------------
# 2D shapes
# --------------------------------------------------------------------------------------------


def _closed(vertices):
    vertices = np.asarray(vertices, dtype=float)
    return np.vstack([vertices, vertices[:1]])


def _regular(n_sides, radius=1.0, center=(0.0, 0.0), phase=np.pi / 2):
    angles = phase + 2 * np.pi * np.arange(n_sides) / n_sides
    outline = np.asarray(center) + radius * np.c_[np.cos(angles), np.sin(angles)]
    # Axes through each vertex and each edge midpoint: directions phase + k pi / n.
    axes = [_line(center, phase + k * np.pi / n_sides) for k in range(n_sides)]
    return _closed(outline), axes


def _star(radius=1.0):
    inner = radius * np.cos(2 * np.pi / 5) / np.cos(np.pi / 5)  # the pentagram's inner radius
    angles = np.pi / 2 + np.pi * np.arange(10) / 5
    radii = np.where(np.arange(10) % 2 == 0, radius, inner)
    outline = radii[:, None] * np.c_[np.cos(angles), np.sin(angles)]
    return _closed(outline), [_line((0, 0), np.pi / 2 + k * np.pi / 5) for k in range(5)]


def _rectangle(width, height, center=(0.0, 0.0)):
    cx, cy = center
    w, h = width / 2, height / 2
    outline = [(cx - w, cy - h), (cx + w, cy - h), (cx + w, cy + h), (cx - w, cy + h)]
    return _closed(outline), [_line(center, 0.0), _line(center, np.pi / 2)]


def _polygon_shape(n_sides):
    def build():
        outline, axes = _regular(n_sides)
        return [outline], [0], ["polygon"], [(n, c, (0,)) for n, c in axes]

    return build


def _star_shape():
    outline, axes = _star()
    return [outline], [0], ["star"], [(n, c, (0,)) for n, c in axes]


def _rectangle_shape():
    outline, axes = _rectangle(2.0, 1.0)
    return [outline], [0], ["rectangle"], [(n, c, (0,)) for n, c in axes]


def _square_and_triangle():
    square, square_axes = _regular(4, radius=np.sqrt(0.5), center=(-1.3, 0.2), phase=np.pi / 4)
    apex, base = (1.2, 1.1), [(0.6, -0.5), (1.8, -0.5)]
    triangle = _closed([base[0], base[1], apex])
    planes = [(n, c, (0,)) for n, c in square_axes] + [(*_line((1.2, 0.0), np.pi / 2), (1,))]
    return [square, triangle], [0, 1], ["square", "triangle"], planes


def _twin_squares():
    outlines, planes = [], []
    for label, cx in enumerate((-1.2, 1.2)):
        square, axes = _regular(4, radius=np.sqrt(0.5), center=(cx, 0.0), phase=np.pi / 4)
        outlines.append(square)
        # The axis along the line of centres is global; the other three are this square's own.
        planes += [(n, c, (label,)) for n, c in axes if abs(n[1]) < 0.99]
    planes += [(*_line((0, 0), 0.0), (0, 1)), (*_line((0, 0), np.pi / 2), (0, 1))]
    return outlines, [0, 1], ["left square", "right square"], planes


# name: (builder, rotation angle, translation); the poses keep shapes generic.
_SHAPES_2D = {
    "triangle": (_polygon_shape(3), 0.2, (0.3, -0.4)),
    "square": (_polygon_shape(4), 0.35, (-0.5, 0.2)),
    "pentagon": (_polygon_shape(5), -0.1, (1.0, 0.5)),
    "hexagon": (_polygon_shape(6), 0.05, (0.0, -1.2)),
    "star": (_star_shape, 0.3, (0.4, 0.7)),
    "rectangle": (_rectangle_shape, np.deg2rad(20), (0.5, -0.3)),
    "square_and_triangle": (_square_and_triangle, np.deg2rad(-15), (0.4, -0.2)),
    "twin_squares": (_twin_squares, np.deg2rad(10), (0.3, 0.7)),
}


# --------------------------------------------------------------------------------------------
# 3D shapes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Part:
    """A primitive in the local frame: a box (extents) or a cylinder (radius, height, axis).

    A cylinder is a prism over a regular polygon of `sections` sides (a vertex on the local x
    axis before the turn onto `axis`); 3 and 6 sides make triangular and hexagonal prisms.
    """

    name: str
    kind: str
    size: tuple
    center: tuple
    axis: int = 2  # cylinders only: the local axis they run along
    sections: int = 32  # cylinders only

    def mesh(self):
        import trimesh

        transform = np.eye(4)
        transform[:3, 3] = self.center
        if self.kind == "box":
            return trimesh.creation.box(extents=self.size, transform=transform)
        if self.axis != 2:
            # Turn the cylinder's z axis onto the requested axis; a quarter turn keeps the
            # 32-gon symmetric about the other two axis planes.
            about = np.eye(3)[1 - self.axis] if self.axis in (0, 1) else None
            transform[:3, :3] = Rotation.from_rotvec(np.pi / 2 * about).as_matrix()
        radius, height = self.size
        return trimesh.creation.cylinder(
            radius=radius, height=height, sections=self.sections, transform=transform
        )

    def mirrored_center(self, axis, offset):
        center = np.array(self.center, dtype=float)
        center[axis] = 2 * offset - center[axis]
        return center


def _box(name, size, center):
    return _Part(name, "box", tuple(size), tuple(center))


def _cylinder(name, radius, height, center, axis=2):
    return _Part(name, "cylinder", (radius, height), tuple(center), axis)


def _table():
    parts = [_box("top", (1.6, 0.9, 0.06), (0, 0, 0.75))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_box("leg", (0.08, 0.1, 0.72), (0.7 * sx, 0.35 * sy, 0.36)))
    return parts


def _chair():
    parts = [_box("seat", (0.5, 0.46, 0.05), (0, 0, 0.45))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_box("leg", (0.05, 0.06, 0.425), (0.2 * sx, 0.18 * sy, 0.2125)))
    parts.append(_box("backrest", (0.5, 0.04, 0.55), (0, -0.21, 0.75)))
    return parts


def _torii():
    return [
        _cylinder("pillar", 0.1, 2.0, (-0.8, 0, 1.0)),
        _cylinder("pillar", 0.1, 2.0, (0.8, 0, 1.0)),
        _box("kasagi (top beam)", (2.4, 0.3, 0.15), (0, 0, 2.075)),
        _box("nuki (tie beam)", (2.0, 0.16, 0.12), (0, 0, 1.6)),
        _box("gakuzuka (strut)", (0.12, 0.1, 0.34), (0, 0, 1.83)),
    ]


def _castle_wall():
    parts = [_box("wall", (8.0, 0.4, 1.5), (0, 0, 0.75))]
    parts += [_box("tower", (1.0, 0.8, 2.5), (x, 0, 1.25)) for x in (-3.0, -1.0, 1.0, 3.0)]
    return parts


def _mug():
    # The handle sits above the body's mid-height, so z-planes are partial, not global.
    return [
        _cylinder("body", 0.4, 1.0, (0, 0, 0.5)),
        _box("handle top", (0.3, 0.08, 0.07), (0.55, 0, 0.8)),
        _box("handle bottom", (0.3, 0.08, 0.07), (0.55, 0, 0.34)),
        _box("handle grip", (0.07, 0.09, 0.53), (0.665, 0, 0.57)),
    ]


def _airplane():
    return [
        _cylinder("fuselage", 0.25, 4.0, (0, 0, 0), axis=0),
        _box("wings", (1.0, 4.0, 0.08), (0.2, 0, 0)),
        _box("stabilizer", (0.5, 1.4, 0.05), (-1.7, 0, 0)),
        _box("fin", (0.6, 0.05, 0.7), (-1.7, 0, 0.55)),
    ]


def _box_shape():
    return [_box("box", (1.0, 0.5, 0.25), (0, 0, 0))]


# name: (builder, Euler angles xyz in radians, translation).
_SHAPES_3D = {
    "box": (_box_shape, (0.3, -0.2, 0.5), (0.2, -0.1, 0.3)),
    "table": (_table, (0.0, 0.0, 0.45), (0.5, 1.0, 0.0)),
    "chair": (_chair, (0.1, 0.0, -0.6), (-0.3, 0.2, 0.1)),
    "torii": (_torii, (0.0, 0.0, 0.3), (1.0, -0.5, 0.0)),
    "castle_wall": (_castle_wall, (0.0, 0.0, np.deg2rad(30)), (2.0, 1.0, 0.0)),
    "mug": (_mug, (0.2, 0.1, 0.7), (0.0, 0.3, -0.2)),
    "airplane": (_airplane, (0.05, 0.1, 1.2), (-1.0, 0.5, 2.0)),
}


def _part_planes(parts, tol=1e-9):
    """Axis-normal planes of an assembly and the parts each maps onto themselves."""
    planes = []
    for axis in range(3):
        centres = sorted({round(p.center[axis], 9) for p in parts})
        offsets = sorted({round((a + b) / 2, 9) for a in centres for b in centres})
        for offset in offsets:
            mapped = []
            for i, part in enumerate(parts):
                image = part.mirrored_center(axis, offset)
                if any(
                    q.kind == part.kind
                    and q.size == part.size
                    and q.axis == part.axis
                    and q.sections == part.sections
                    and np.allclose(q.center, image, atol=tol)
                    for q in parts
                ):
                    mapped.append(i)
            if mapped:
                planes.append((np.eye(3)[axis], float(offset), tuple(mapped)))
    return planes


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------

_COMPOSITE_PREFIX = "composite/"


def list_shapes(dim=None, letters=False, composites=False):
    """Names of the library's shapes.

    Parameters
    ----------
    dim : {None, 2, 3}
        Only shapes of this dimension.
    letters : bool
        Also list the 2D letter dataset, ``"letter/<A-Z>/<font>"`` for every font in FONTS.
    composites : bool
        Also list the composites, ``"composite/<family>_<i>"`` (see `symlib.composites`), after
        the other shapes of their dimension.

    Returns
    -------
    list of str
    """
    if dim not in (None, 2, 3):
        raise ValueError(f"dim: expected None, 2 or 3, got {dim!r}")
    if composites:
        from symlib.composites import composite_names
    names = []
    if dim in (None, 2):
        names += list(_SHAPES_2D)
        if letters:
            names += [f"{_LETTER_PREFIX}{c}/{font}" for font in FONTS for c in LETTERS]
        if composites:
            names += composite_names(2)
    if dim in (None, 3):
        names += list(_SHAPES_3D)
        if composites:
            names += composite_names(3)
    return names


def load_shape(name, n=None, seed=0):
    """Sample a library shape with its ground-truth planes (in input coordinates).

    Parameters
    ----------
    name : str
        One of `list_shapes(letters=True, composites=True)`.
    n : int, optional
        Number of points: default 2000 in 2D (uniform by arc length, jittered strata) and 5000
        in 3D (area-weighted surface samples, as `symlib.shapes.mesh_points`).
    seed : int
        Seed of the sampling; a composite's construction does not depend on it.

    Returns
    -------
    Shape
    """
    if not isinstance(name, str):
        raise ValueError(f"name: expected a shape name (str), got {name!r}")
    if n is not None:
        n = _check_count(n)
    if name.startswith(_LETTER_PREFIX):
        return _load_letter(name, 2000 if n is None else n, seed)
    if name in _SHAPES_2D:
        return _load_2d(name, 2000 if n is None else n, seed)
    if name in _SHAPES_3D:
        return _load_3d(name, 5000 if n is None else n, seed)
    if name.startswith(_COMPOSITE_PREFIX):
        from symlib.composites import load_composite

        return load_composite(name, n, seed)
    raise ValueError(f"name: unknown shape {name!r}; expected one of {list_shapes()} or letters")


def _load_2d(name, n, seed):
    builder, angle, shift = _SHAPES_2D[name]
    outlines, labels, part_names, planes = builder()
    rot, shift = _rotation(2, angle), np.asarray(shift, dtype=float)
    outlines = [line @ rot.T + shift for line in outlines]
    planes = [(*_move_plane(normal, offset, rot, shift), part) for normal, offset, part in planes]
    return _sample_outlines(name, outlines, labels, part_names, planes, n, seed)


def _sample_outlines(name, outlines, labels, part_names, planes, n, seed):
    """Sample posed 2D outlines into a `Shape`.

    Parameters
    ----------
    outlines : list of array, each shape (m_i, 2)
        Closed polylines in input coordinates.
    labels : list of int
        The part label of each outline.
    part_names : list of str
    planes : list of (normal, offset, part)
        In input coordinates.
    """
    labels = np.asarray(labels, dtype=int)
    points, owner = sample_polylines(outlines, n, seed=seed, return_index=True)
    lengths = [np.linalg.norm(np.diff(line, axis=0), axis=1).sum() for line in outlines]
    part_lengths = np.bincount(labels, weights=lengths, minlength=len(part_names))
    part_labels = labels[owner]
    return Shape(
        name=name,
        dim=2,
        points=points,
        normals=None,
        planes=_planes(planes, part_lengths, order_sizes=np.bincount(part_labels)),
        mesh=None,
        part_labels=part_labels,
        part_names=tuple(part_names),
    )


def _load_3d(name, n, seed):
    builder, angles, shift = _SHAPES_3D[name]
    parts = builder()
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = _rotation(3, angles), shift
    planes = [
        (*_move_plane(normal, offset, pose[:3, :3], pose[:3, 3]), part)
        for normal, offset, part in _part_planes(parts)
    ]
    meshes = [p.mesh() for p in parts]
    return _sample_meshes(name, meshes, [p.name for p in parts], planes, n, seed, pose)


def _sample_meshes(name, meshes, part_names, planes, n, seed, pose=None):
    """Sample part meshes, moved by `pose` (a 4 x 4 transform), into a `Shape`.

    `planes` are (normal, offset, part) triples in input coordinates (after `pose`).
    """
    import trimesh

    face_part = np.concatenate([np.full(len(m.faces), i) for i, m in enumerate(meshes)])
    mesh = trimesh.util.concatenate(meshes)
    if pose is not None:
        mesh.apply_transform(pose)
    points, faces = trimesh.sample.sample_surface(mesh, n, seed=seed)
    areas = np.array([m.area for m in meshes])
    return Shape(
        name=name,
        dim=3,
        points=np.asarray(points, dtype=float),
        normals=np.asarray(mesh.face_normals[faces], dtype=float),
        planes=_planes(planes, areas, order_sizes=areas),
        mesh=mesh,
        part_labels=face_part[faces],
        part_names=tuple(part_names),
    )


def _planes(planes, part_sizes, order_sizes):
    """`Plane`s from (normal, offset, part) triples, with kind and share from the part sizes.

    Global planes come first, then partial ones by `order_sizes` (length, area or point count)
    of their part.
    """
    part_sizes = np.asarray(part_sizes, dtype=float)
    every = set(range(len(part_sizes)))
    made = []
    for normal, offset, part in planes:
        part = tuple(int(p) for p in part)
        kind = "global" if set(part) == every else "partial"
        share = 1.0 if kind == "global" else part_sizes[list(part)].sum() / part_sizes.sum()
        made.append(Plane(np.asarray(normal, dtype=float), float(offset), part, kind, float(share)))
    size = np.asarray(order_sizes, dtype=float)
    return tuple(sorted(made, key=lambda p: (p.kind != "global", -size[list(p.part)].sum())))

# --------------------------------------------------------------------------------------------
# Letters
# --------------------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _letter_table():
    text = resources.files("symlib").joinpath("data/letter_axes.json").read_text("utf-8")
    return json.loads(text)


def _check_letter_font(letter, font):
    if not isinstance(letter, str) or letter not in LETTERS:
        raise ValueError(f"letter: expected an upper-case letter A-Z, got {letter!r}")
    if font not in FONTS:
        raise ValueError(f"font: the letter table covers {list(FONTS)}, got {font!r}")


def glyph_normalization(letter, font="DejaVu Sans"):
    """Return the exact normalization of a glyph outline (`outline_normalization`), em units."""
    return outline_normalization(glyph_outline(letter, font))


def letter_axes(letter, font="DejaVu Sans", normalization=None):
    """Global reflection axes of a letter, from the hand-checked table.

    The candidates are the vertical and the horizontal line through the outline's centre of
    mass; ``symlib/data/letter_axes.json`` records which are symmetries (its ``"rule"`` says how
    the table was made).

    Parameters
    ----------
    letter : str
        ``"A"`` to ``"Z"``.
    font : str
        An entry of FONTS.
    normalization : Normalization, optional
        Report the axes in these normalized coordinates (e.g. the one `normalize` returned for
        ``glyph_points(letter, font)``). By default the exact normalization of the outline
        (`glyph_normalization`) is used, in which every axis has offset 0.

    Returns
    -------
    list of (normal, offset)
        normal : array, shape (2,), unit; offset : float, normalized units.
    """
    _check_letter_font(letter, font)
    entry = _letter_table()["fonts"][font]
    names = [axis for axis in ("vertical", "horizontal") if letter in entry[axis]]
    axes = [(np.array(_AXIS_NORMALS[axis]), 0.0) for axis in names]
    if normalization is None or not axes:
        return axes
    exact = glyph_normalization(letter, font)
    return [normalization.plane_to_normalized(*exact.plane_to_input(n, c)) for n, c in axes]


def letter_axis_support(letter, font="DejaVu Sans", n=4000, eps=0.01, seed=1):
    """Mirror support of the vertical and horizontal candidate axes of a clean letter outline.

    The measurement behind the letter table: the outline is sampled (n points), normalized
    exactly (`glyph_normalization`), and each candidate axis through the centre of mass is
    checked with `symlib.support.mirror_support` at tolerance `eps` (normalized units).

    Returns
    -------
    dict
        ``{"vertical": share, "horizontal": share}``, shares of points in [0, 1].
    """
    outline = glyph_outline(letter, font)
    points = outline_normalization(outline).to_normalized(sample_polylines(outline, n, seed))
    return {
        axis: float(mirror_support(points, normal, 0.0, eps).mean())
        for axis, normal in _AXIS_NORMALS.items()
    }


def _load_letter(name, n, seed):
    parts = name[len(_LETTER_PREFIX) :].split("/", 1)
    if len(parts) != 2:
        raise ValueError(f"name: expected 'letter/<A-Z>/<font>', got {name!r}")
    letter, font = parts
    _check_letter_font(letter, font)
    outline = glyph_outline(letter, font)
    exact = outline_normalization(outline)
    planes = tuple(
        Plane(*exact.plane_to_input(normal, offset), (0,), "global", 1.0)
        for normal, offset in letter_axes(letter, font)
    )
    points = sample_polylines(outline, n, seed=seed)
    return Shape(
        name=name,
        dim=2,
        points=points,
        normals=None,
        planes=planes,
        mesh=None,
        part_labels=np.zeros(n, dtype=int),
        part_names=("glyph",),
    )
