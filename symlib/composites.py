"""Composite benchmark shapes: distinct parts, each in its own pose, each with its own planes.

Every plane of a composite is partial: it maps one part onto itself and nothing else, so a
detector has to find symmetries that each hold only a share of the points. The shapes are built
deterministically, composite i of a family from ``np.random.default_rng((SEED, family, i))``
(independent of the sampling seed of `symlib.library.load_shape`), and loaded, named
``"composite/<family>_<i>"``, through `symlib.library.load_shape`.

Families
--------
``letters_<i>`` (2D, i < 8)
    Two different capital letters side by side, each from a font of ``symlib.shapes.FONTS`` in
    which the letter has a global axis in the letter table (`symlib.letters.letter_axes`), I
    excepted (a bar, symmetric like any rectangle). The
    letter with the shorter outline is drawn larger, by a ratio in [1.2, 1.6], and a pair is
    drawn again until each letter holds 35-65% of the outline length. The second letter sits
    right of the first with a gap of 20-40% of the larger letter's height and is raised or
    lowered by 10-30% of that height, so that no horizontal axis is shared; then the pair is
    turned and moved to a random pose. Planes: each letter's table axes, through that letter's
    own outline centre of mass. Parts: one per letter.
``boxes_<i>`` (3D, i < 4)
    Three boxes, each with its own random rotation and position, side lengths distinct within a
    box (ratios of 1.25-1.8 between them). Planes: the three mid-planes of each box.
``mixed_<i>`` (3D, i < 4)
    Three or four parts of the recipe `_MIXED` [i]: boxes, 32-gon cylinders and triangular or
    hexagonal prisms (prisms over regular 3- and 6-gons, `symlib.library.Part` with
    ``sections`` 3 and 6), each in its own random pose. Planes of a prism over a regular n-gon:
    the mid-plane normal to its axis and the planes through the axis at angles k pi / n from a
    vertex, k < n (3 for the triangular and 6 for the hexagonal prism). For the 32-gon cylinder
    only the planes the rest of the library lists are given: the mid-plane and the two planes
    through the axis along its local x and y axes; its other 30 planes through the axis (angles
    k pi / 32 from a vertex) are true symmetries left out, and any plane through the axis
    nearly maps the cylinder onto itself.

In 3D, parts are drawn again until no two are alike (their bounding dimensions, sorted, differ
by at least 15% somewhere, which also rules out mirror pairs between parts), each part holds
15-45% of the surface area, and the parts' bounding spheres are apart by at least 15% of the
largest radius. In both dimensions a draw is also rejected when a plane of one part is nearly a
symmetry plane of another (listed or not: within 5 degrees, in 2D, or 20 degrees, in 3D, of one
of its planes and passing within 10%, or 25%, of its radius of its centre), so every plane is
partial and there is no global one. A plane can still carry a share of another part that is no
symmetry of it: points near the plane, flat faces or straight strokes it crosses at a right
angle (about a third of a part at most, at a tolerance of twice the spacing of 20000
samples; ``tests/test_composites.py`` checks it).
Each plane's ``share`` is its part's exact share of the outline length (2D) or of the surface
area (3D). Lengths are in input units: em units in 2D, library units in 3D.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from symlib.letters import LETTERS, letter_axes
from symlib.parts import Part, move_plane, rotation, sample_meshes, sample_outlines
from symlib.shapes import FONTS, glyph_outline, outline_normalization
from symlib.validation import check_count

PREFIX = "composite/"
#: Construction seed: composite i of family f is drawn from default_rng((SEED, f's number, i)).
SEED = 20240
#: family: (dimension, number of composites)
FAMILIES = {"letters": (2, 8), "boxes": (3, 4), "mixed": (3, 4)}

# Part kinds of each mixed composite.
_MIXED = (
    ("box", "cylinder", "triangular prism"),
    ("hexagonal prism", "box", "cylinder"),
    ("box", "triangular prism", "hexagonal prism", "cylinder"),
    ("box", "box", "triangular prism", "hexagonal prism"),
)
_SECTIONS = {"cylinder": 32, "triangular prism": 3, "hexagonal prism": 6}
_LISTED_32GON = (0, 16)  # the 32-gon's planes through its axis that are listed: local x and y

_SHARES = (0.15, 0.45)  # each 3D part's share of the surface area
_LETTER_SHARES = (0.35, 0.65)  # each letter's share of the outline length
_MIN_DIFFERENCE = 0.15  # relative difference in some sorted bounding dimension of two parts
# Two parts' planes count as one when their normals are closer than this angle and one passes
# this close to the other part's centre (a share of that part's radius); loose in 3D, where the
# tolerance of a support test is coarse next to the part sizes.
_SHARED_2D = (np.deg2rad(5.0), 0.1)
#: Two 3D parts' planes count as one within (this angle in radians, this share of a radius).
SHARED_PLANE_3D = (np.deg2rad(20.0), 0.25)
_MAX_TRIES = 1000


def composite_names(dim=None):
    """Names of the composites, ``"composite/<family>_<i>"``, optionally of one dimension."""
    return [
        f"{PREFIX}{family}_{i}"
        for family, (family_dim, count) in FAMILIES.items()
        if dim in (None, family_dim)
        for i in range(count)
    ]


def load_composite(name, n=None, seed=0):
    """Sample a composite with its planes, as `symlib.library.load_shape` does.

    Parameters
    ----------
    name : str
        One of `composite_names()`.
    n : int, optional
        Number of points: default 2000 in 2D (by arc length) and 5000 in 3D (by area).
    seed : int
        Seed of the sampling only; the construction is fixed by the name.

    Returns
    -------
    symlib.parts.Shape
    """
    if name not in composite_names():
        raise ValueError(f"name: unknown composite {name!r}; expected one of {composite_names()}")
    if n is not None:
        n = check_count(n, "n")
    family, index = name[len(PREFIX) :].rsplit("_", 1)
    rng = np.random.default_rng((SEED, list(FAMILIES).index(family), int(index)))
    if family == "letters":
        letters, part_names, planes = _letter_pair(rng)
        outlines = [contour for letter in letters for contour in letter]
        labels = [label for label, letter in enumerate(letters) for _ in letter]
        n = 2000 if n is None else n
        return sample_outlines(name, outlines, labels, part_names, planes, n, seed)
    kinds = ("box",) * 3 if family == "boxes" else _MIXED[int(index)]
    meshes, part_names, planes = _posed_parts(kinds, rng)
    return sample_meshes(name, meshes, part_names, planes, 5000 if n is None else n, seed)


def _shared_plane(planes, centres, radii, angle, reach):
    """Whether a plane of one part is (nearly) a plane of another part too.

    Parameters
    ----------
    planes : list of (normal, offset, part)
        The symmetry planes of every part, listed or not.
    centres : array, shape (k, d)
        Each part's centre, which its planes pass through.
    radii : array, shape (k,)
        Each part's bounding radius.
    angle : float
        Planes whose normals are closer than this (radians) ...
    reach : float
        ... and where one passes within reach * radius of the other part's centre, are alike.
    """
    for normal, offset, (i,) in planes:
        for other, _, (j,) in planes:
            if i != j and abs(normal @ other) > np.cos(angle):
                if abs(normal @ centres[j] - offset) < reach * radii[j]:
                    return True
    return False


# --------------------------------------------------------------------------------------------
# 2D: two letters
# --------------------------------------------------------------------------------------------


def _outline_length(outline):
    return sum(np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in outline)


def _letter_pair(rng):
    """Outlines (one list of contours per letter), part names and planes of a letter pair."""
    # I is left out: a bar, symmetric like any rectangle, too short to balance most letters.
    pool = [(c, font) for font in FONTS for c in LETTERS if c != "I" and letter_axes(c, font)]
    for _ in range(_MAX_TRIES):
        first, second = (pool[i] for i in rng.choice(len(pool), 2, replace=False))
        if first[0] == second[0]:
            continue
        letters = [first, second]
        outlines = [glyph_outline(c, font) for c, font in letters]
        lengths = np.array([_outline_length(o) for o in outlines])
        # The letter with the shorter outline is drawn larger, which evens out the shares.
        scales = np.ones(2)
        scales[np.argmin(lengths)] = rng.uniform(1.2, 1.6)
        if not _LETTER_SHARES[0] <= (scales * lengths)[0] / (scales @ lengths) <= _LETTER_SHARES[1]:
            continue
        centred = []
        for outline, scale in zip(outlines, scales, strict=True):
            centre = outline_normalization(outline).center
            centred.append([(c - centre) * scale for c in outline])
        lows, highs = zip(*[(np.vstack(o).min(0), np.vstack(o).max(0)) for o in centred],
                          strict=True)
        height = max(hi[1] - lo[1] for lo, hi in zip(lows, highs, strict=True))
        # Side by side with a gap, the second letter raised or lowered: no shared axis.
        shift = np.array([
            highs[0][0] + rng.uniform(0.2, 0.4) * height - lows[1][0],
            rng.choice([-1, 1]) * rng.uniform(0.1, 0.3) * height,
        ])
        radii = [np.linalg.norm(np.vstack(o), axis=1).max() for o in centred]
        rot, move = rotation(2, rng.uniform(-np.pi, np.pi)), rng.uniform(-1.0, 1.0, 2)
        centres = [move, rot @ shift + move]
        placed = [[(c + offset) @ rot.T + move for c in outline]
                  for outline, offset in zip(centred, (np.zeros(2), shift), strict=True)]
        planes = [
            (rot @ normal, float(rot @ normal @ centre), (label,))
            for label, ((c, font), centre) in enumerate(zip(letters, centres, strict=True))
            for normal, _ in letter_axes(c, font)
        ]
        if not _shared_plane(planes, centres, radii, *_SHARED_2D):
            names = [f"{c} ({font}, x{scale:.2f})" for (c, font), scale in
                     zip(letters, scales, strict=True)]
            return placed, names, planes
    raise RuntimeError("no letter pair met the composite's constraints")  # pragma: no cover


# --------------------------------------------------------------------------------------------
# 3D: posed parts
# --------------------------------------------------------------------------------------------


def draw_part(kind, rng):
    """A part of this kind centred at the origin (axis z), random sizes."""
    length = rng.uniform(0.6, 1.4)
    if kind == "box":
        ratios = rng.uniform(1.25, 1.8, 2)
        sides = length * np.array([1.0, 1 / ratios[0], 1 / ratios.prod()])
        return Part(f"box {sides[0]:.2f} x {sides[1]:.2f} x {sides[2]:.2f}", "box",
                     tuple(rng.permutation(sides)), (0.0, 0.0, 0.0))
    radius = length * rng.uniform(0.2, 0.6)
    return Part(f"{kind} r {radius:.2f} h {length:.2f}", "cylinder", (radius, length),
                 (0.0, 0.0, 0.0), sections=_SECTIONS[kind])


def part_dimensions(part):
    """Sorted bounding dimensions in the part's frame."""
    if part.kind == "box":
        return np.sort(part.size)
    radius, height = part.size
    return np.sort([2 * radius, 2 * radius, height])


def local_planes(part, unlisted=False):
    """Normals of the listed planes (and the unlisted ones too) through the part's centre.

    In the part's own frame; only the 32-gon cylinder has unlisted planes.
    """
    if part.kind == "box":
        return list(np.eye(3))
    n = part.sections
    listed = _LISTED_32GON if n == 32 and not unlisted else range(n)
    # The plane through the axis at angle a from the vertex on the x axis has normal
    # (-sin a, cos a, 0).
    return [np.eye(3)[2]] + [
        np.array([-np.sin(k * np.pi / n), np.cos(k * np.pi / n), 0.0]) for k in listed
    ]


def _alike(parts):
    dims = [part_dimensions(p) for p in parts]
    return any(
        np.max(np.abs(a - b) / np.maximum(a, b)) < _MIN_DIFFERENCE
        for i, a in enumerate(dims)
        for b in dims[i + 1 :]
    )


def place_apart(radii, rng):
    """Centres whose spheres of these radii are apart by 15-40% of the largest radius."""
    gap = rng.uniform(0.15, 0.4) * max(radii)
    width = sum(radii)
    centres = []
    for k, radius in enumerate(radii):
        for _ in range(_MAX_TRIES):
            centre = rng.uniform(-width, width, 3)
            if all(np.linalg.norm(centre - c) >= radius + r + gap
                   for c, r in zip(centres, radii[:k], strict=True)):
                centres.append(centre)
                break
        else:  # pragma: no cover
            raise RuntimeError("could not place the composite's parts apart")
    return np.array(centres) + rng.uniform(-1.0, 1.0, 3)


def _posed_parts(kinds, rng):
    """Meshes in their poses, part names and planes of a composite of these part kinds."""
    for _ in range(_MAX_TRIES):
        parts = [draw_part(kind, rng) for kind in kinds]
        meshes = [p.mesh() for p in parts]
        areas = np.array([m.area for m in meshes])
        if _alike(parts) or not np.all((areas / areas.sum() >= _SHARES[0])
                                       & (areas / areas.sum() <= _SHARES[1])):
            continue
        radii = [np.linalg.norm(m.vertices, axis=1).max() for m in meshes]
        centres = place_apart(radii, rng)
        rotations = Rotation.random(len(parts), random_state=rng).as_matrix()
        planes, every = [], []
        for label, (part, rot, centre) in enumerate(zip(parts, rotations, centres, strict=True)):
            for unlisted, found in ((False, planes), (True, every)):
                found += [(*move_plane(normal, 0.0, rot, centre), (label,))
                          for normal in local_planes(part, unlisted)]
        if _shared_plane(every, centres, radii, *SHARED_PLANE_3D):
            continue
        for mesh, rot, centre in zip(meshes, rotations, centres, strict=True):
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rot, centre
            mesh.apply_transform(pose)
        return meshes, [p.name for p in parts], planes
    raise RuntimeError("no parts met the composite's constraints")  # pragma: no cover
