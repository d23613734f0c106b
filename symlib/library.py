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

Generated assemblies
--------------------
``"generated/<i>"``, i < 200, names an assembly of 2-4 posed parts (boxes, prisms, cylinders,
extruded letters) drawn from a seed, a quarter of them symmetric as a whole, with its planes by
construction (`symlib.generated`); `list_shapes` lists them only with ``generated=True``.
"""

from __future__ import annotations

import numpy as np

from symlib.composites import PREFIX as _COMPOSITE_PREFIX
from symlib.composites import composite_names, load_composite
from symlib.generated import PREFIX as _GENERATED_PREFIX
from symlib.generated import generated_names, load_generated
from symlib.letters import LETTER_PREFIX, LETTERS, load_letter
from symlib.parts import Part, move_plane, rotation, sample_meshes, sample_outlines
from symlib.shapes import FONTS
from symlib.validation import check_count

# --------------------------------------------------------------------------------------------
# Poses: planes move with the shape
# --------------------------------------------------------------------------------------------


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


def _box(name, size, center):
    return Part(name, "box", tuple(size), tuple(center))


def _cylinder(name, radius, height, center, axis=2):
    return Part(name, "cylinder", (radius, height), tuple(center), axis)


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



def list_shapes(dim=None, letters=False, composites=False, generated=False):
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
    generated : bool
        Also list the generated 3D set, ``"generated/<i>"`` (see `symlib.generated`), last.

    Returns
    -------
    list of str
    """
    if dim not in (None, 2, 3):
        raise ValueError(f"dim: expected None, 2 or 3, got {dim!r}")
    names = []
    if dim in (None, 2):
        names += list(_SHAPES_2D)
        if letters:
            names += [f"{LETTER_PREFIX}{c}/{font}" for font in FONTS for c in LETTERS]
        if composites:
            names += composite_names(2)
    if dim in (None, 3):
        names += list(_SHAPES_3D)
        if composites:
            names += composite_names(3)
        if generated:
            names += generated_names()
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
        n = check_count(n, "n")
    if name.startswith(LETTER_PREFIX):
        return load_letter(name, 2000 if n is None else n, seed)
    if name in _SHAPES_2D:
        return _load_2d(name, 2000 if n is None else n, seed)
    if name in _SHAPES_3D:
        return _load_3d(name, 5000 if n is None else n, seed)
    if name.startswith(_COMPOSITE_PREFIX):
        return load_composite(name, n, seed)
    if name.startswith(_GENERATED_PREFIX):
        return load_generated(name, n, seed)
    raise ValueError(f"name: unknown shape {name!r}; expected one of {list_shapes()} or letters")


def _load_2d(name, n, seed):
    builder, angle, shift = _SHAPES_2D[name]
    outlines, labels, part_names, planes = builder()
    rot, shift = rotation(2, angle), np.asarray(shift, dtype=float)
    outlines = [line @ rot.T + shift for line in outlines]
    planes = [(*move_plane(normal, offset, rot, shift), part) for normal, offset, part in planes]
    return sample_outlines(name, outlines, labels, part_names, planes, n, seed)


def _load_3d(name, n, seed):
    builder, angles, shift = _SHAPES_3D[name]
    parts = builder()
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation(3, angles), shift
    planes = [
        (*move_plane(normal, offset, pose[:3, :3], pose[:3, 3]), part)
        for normal, offset, part in _part_planes(parts)
    ]
    meshes = [p.mesh() for p in parts]
    return sample_meshes(name, meshes, [p.name for p in parts], planes, n, seed, pose)


# --------------------------------------------------------------------------------------------
# Letters
# --------------------------------------------------------------------------------------------


