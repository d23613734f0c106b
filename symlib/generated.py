"""A generated 3D benchmark set: assemblies of posed parts, ground truth by construction.

``"generated/<i>"``, i < `N_GENERATED`, names assembly i, built from
``np.random.default_rng((SEED, i))`` alone (`build_assembly`), so its parts, poses and planes do
not depend on the sampling seed of `load_generated`. Lengths are in input units.

Parts
-----
Every part sits in its own local frame, centred at the origin, with its planes through the
origin:

``box``
    Side lengths distinct (ratios 1.25-1.8 between them); planes: its three mid-planes.
``triangular prism``, ``hexagonal prism``
    A prism over a regular 3- or 6-gon (`symlib.parts.Part` with ``sections`` 3 or 6), axis z;
    planes: the mid-plane normal to the axis and the n planes through the axis at angles
    k pi / n from a vertex, k < n.
``cylinder``
    A 32-gon prism; planes as `symlib.composites` lists them: the mid-plane and the planes
    through the axis along local x and y (its other 30 planes through the axis are true
    symmetries left out).
``letter``
    A capital letter's glyph outline (`symlib.shapes.glyph_outline`), centred at its outline
    centre of mass and extruded along local z: the side walls only, quads between the outline at
    z = -depth / 2 and z = depth / 2, no caps (no polygon triangulator ships with the
    environment). The letter is drawn from the (letter, font) pairs with a global axis in
    `symlib.letters.letter_axes`, I excepted (a bar: an extruded rectangle, symmetric like a box),
    and so are the pairs whose other candidate axis is a near-symmetry in the letter table. Planes:
    the mid-plane normal to the extrusion, which is exact, and each table axis as the plane
    that contains it and the extrusion direction.

Boxes and prisms are drawn as in `symlib.composites` (a length of 0.6-1.4, a prism's radius
0.2-0.6 of its length), a prism again until its height is at least 1.25 times the diameter of
its circumcircle (one about as high as wide nearly maps onto itself in its diagonal planes, at
the tolerance of a support test); a letter's height is 0.6-1.4 and its depth 0.2-0.5 of its
height. Each part is then scaled so that it holds a drawn share of the surface area: weights
drawn in [1, 2.5], one per part (a mirror pair shares one), divided by their sum.

Assemblies
----------
Assembly i has 2-4 parts (drawn uniformly). Parts are drawn again (their kinds too, after 100
failed draws: four prisms, say, rarely meet the rules) until no two are alike (their
bounding dimensions, sorted, differ by at least 25% somewhere, which also rules out mirror pairs
between parts; `symlib.composites` asks for 15%) and no plane of one part is nearly a symmetry
plane of another (listed or not: within 20 degrees of one of its planes and passing within 25% of
its radius of its centre), the rule of `symlib.composites`; the two parts of a mirror pair are
the one exception to the first rule.

*Posed independently* (i % 4 != 0): the part kinds are drawn uniformly from `KINDS`, with
repetition; the parts are placed with their bounding spheres 15-40% of the largest radius apart
and turned by independent uniform rotations. Every plane is partial: it maps its part onto itself
and nothing else.

*Symmetric as a whole* (i % 4 == 0): in an assembly frame whose plane x = 0 is the global
plane, the parts are one mirror pair (2 parts), a mirror pair and a part on the plane (3), or two
mirror pairs or a pair and two parts on the plane (4, drawn evenly). A mirror pair is a part in a
uniform random pose at x >= its radius plus half the gap, and the same part turned by
M R S, where R is the first part's rotation, M the reflection in x = 0 and S the reflection in
the part's first local plane: a proper rotation (det = +1), and since S maps the part onto
itself, the second part is exactly the mirror image of the first. A part on the plane has its
centre at x = 0 and one of its listed planes (drawn) turned onto x = 0, about which it is then
symmetric. Mirror pairs are never cylinders: any plane through a cylinder's axis nearly maps it
onto itself, so the plane through the axis and the mirror normal would be a near-symmetry of
the pair. The whole assembly is then moved to a uniform random pose. Planes: the global one
(share 1), then every part's own planes, partial, except the plane of a part on the plane that
is the global plane.

Each plane's ``share`` is its part's exact share of the surface area (`symlib.parts.make_planes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from symlib.composites import SHARED_PLANE_3D, draw_part, local_planes, part_dimensions, place_apart
from symlib.letters import LETTERS, letter_axes, letter_table
from symlib.parts import Part, move_plane, sample_meshes
from symlib.shapes import FONTS, glyph_outline, outline_normalization
from symlib.validation import check_count

PREFIX = "generated/"
#: Construction seed: assembly i is drawn from np.random.default_rng((SEED, i)).
SEED = 20241
N_GENERATED = 200
#: Part kinds; a ``"letter"`` is an extruded capital letter (`ExtrudedLetter`).
KINDS = ("box", "triangular prism", "hexagonal prism", "cylinder", "letter")
#: Assembly i is symmetric as a whole when i % SYMMETRIC_EVERY == 0.
SYMMETRIC_EVERY = 4

_PAIR_KINDS = tuple(k for k in KINDS if k != "cylinder")  # see "Symmetric as a whole"
_WEIGHTS = (1.0, 2.5)  # share weights of the parts (see the module docstring)
# Relative difference in some sorted bounding dimension of two parts: wider than composites'
# 15%, since at the tolerance of a support test (twice the sample spacing) parts 15-25% apart
# in one dimension, turned alike by chance, nearly map onto each other.
_MIN_DIFFERENCE = 0.25
_MAX_TRIES = 1000
_KIND_TRIES = 100  # the part kinds are drawn again after this many failed draws of the parts
_ELONGATION = 1.25  # a prism's least ratio of height to circumcircle diameter
_MIRROR = np.diag([-1.0, 1.0, 1.0])  # M: the reflection in the assembly frame's plane x = 0


# --------------------------------------------------------------------------------------------
# Parts
# --------------------------------------------------------------------------------------------


def _primitive_name(kind, size):
    if kind == "box":
        return f"box {size[0]:.2f} x {size[1]:.2f} x {size[2]:.2f}"
    return f"{kind} r {size[0]:.2f} h {size[1]:.2f}"


@dataclass(frozen=True)
class Primitive:
    """A box, prism or 32-gon cylinder centred at the origin, axis z (`symlib.parts.Part`).

    Attributes
    ----------
    kind : str
        ``"box"``, ``"triangular prism"``, ``"hexagonal prism"`` or ``"cylinder"``.
    part : symlib.parts.Part
        Sizes in input units.
    """

    kind: str
    part: Part

    @property
    def name(self):
        """The part's name, e.g. ``"box 1.00 x 0.70 x 0.50"``."""
        return self.part.name

    def area(self):
        """Exact surface area, input units squared."""
        if self.kind == "box":
            a, b, c = self.part.size
            return 2.0 * (a * b + b * c + c * a)
        # A regular n-gon of circumradius r (trimesh puts the vertices on the circle).
        n, (radius, height) = self.part.sections, self.part.size
        side = 2.0 * radius * np.sin(np.pi / n)
        return n * side * height + n * radius**2 * np.sin(2.0 * np.pi / n)

    def radius(self):
        """Bounding radius about the centre, input units."""
        if self.kind == "box":
            return float(np.linalg.norm(self.part.size) / 2.0)
        radius, height = self.part.size
        return float(np.hypot(radius, height / 2.0))

    def dimensions(self):
        """Sorted bounding dimensions, array of shape (3,), input units."""
        return part_dimensions(self.part)

    def local_planes(self, unlisted=False):
        """Unit normals, each shape (3,), of the part's planes through its centre.

        With `unlisted`, also the true planes the ground truth leaves out (the 32-gon's).
        """
        return local_planes(self.part, unlisted)

    def scaled(self, factor):
        """The part scaled by `factor` about its centre."""
        size = tuple(float(factor * s) for s in self.part.size)
        part = Part(_primitive_name(self.kind, size), self.part.kind, size, self.part.center,
                    sections=self.part.sections)
        return Primitive(self.kind, part)

    def mesh(self):
        """The part as a trimesh, in its local frame."""
        return self.part.mesh()


@lru_cache(maxsize=None)
def _glyph(letter, font):
    """A glyph's rings, its outline length, bounding width and height and radius, em units.

    The rings are the closed contours without the repeated vertex, centred at the outline's
    centre of mass.
    """
    outline = glyph_outline(letter, font)
    centre = outline_normalization(outline).center
    rings = []
    for contour in outline:
        ring = contour[:-1] - centre
        # Drop repeated vertices: they would make zero-area wall faces.
        ring = ring[np.linalg.norm(ring - np.roll(ring, -1, axis=0), axis=1) > 1e-12]
        ring.flags.writeable = False
        rings.append(ring)
    every = np.vstack(rings)
    length = sum(np.linalg.norm(r - np.roll(r, -1, axis=0), axis=1).sum() for r in rings)
    width, height = np.ptp(every, axis=0)
    return tuple(rings), float(length), float(width), float(height), float(
        np.linalg.norm(every, axis=1).max())


@lru_cache(maxsize=1)
def letter_pool():
    """The (letter, font) pairs an extruded letter is drawn from (see the module docstring).

    Returns
    -------
    tuple of (str, str)
    """
    near = letter_table()["near"]
    return tuple(
        (c, font) for font in FONTS for c in LETTERS
        if c != "I" and letter_axes(c, font) and not any(k.startswith(f"{c} ") for k in near[font])
    )


@dataclass(frozen=True)
class ExtrudedLetter:
    """A capital letter's outline extruded along local z: its side walls, no caps.

    The outline's centre of mass is at the origin and the walls run from z = -depth / 2 to
    z = depth / 2.

    Attributes
    ----------
    letter : str
        ``"A"`` to ``"Z"``, one of `letter_pool`.
    font : str
        An entry of `symlib.shapes.FONTS`.
    scale : float
        Input units per em.
    depth : float
        Length of the extrusion, input units.
    """

    letter: str
    font: str
    scale: float
    depth: float
    kind: ClassVar[str] = "letter"

    @property
    def name(self):
        """The part's name, e.g. ``"letter A (DejaVu Sans) h 1.00 d 0.30"``."""
        height = _glyph(self.letter, self.font)[3] * self.scale
        return f"letter {self.letter} ({self.font}) h {height:.2f} d {self.depth:.2f}"

    def area(self):
        """Exact area of the walls (outline length times depth), input units squared."""
        return _glyph(self.letter, self.font)[1] * self.scale * self.depth

    def radius(self):
        """Bounding radius about the centre, input units."""
        return float(np.hypot(_glyph(self.letter, self.font)[4] * self.scale, self.depth / 2.0))

    def dimensions(self):
        """Sorted bounding dimensions, array of shape (3,), input units."""
        _, _, width, height, _ = _glyph(self.letter, self.font)
        return np.sort([width * self.scale, height * self.scale, self.depth])

    def local_planes(self, unlisted=False):
        """Unit normals, each shape (3,): the mid-plane first, then the letter's table axes.

        `unlisted` is accepted for the interface of `Primitive`; a letter lists all its planes.
        """
        axes = [np.append(normal, 0.0) for normal, _ in letter_axes(self.letter, self.font)]
        return [np.eye(3)[2]] + axes

    def scaled(self, factor):
        """The letter scaled by `factor` about its centre."""
        return ExtrudedLetter(self.letter, self.font, float(factor * self.scale),
                              float(factor * self.depth))

    def mesh(self):
        """The walls as a trimesh, in the local frame: two triangles per outline segment."""
        import trimesh

        vertices, faces, start = [], [], 0
        for ring in _glyph(self.letter, self.font)[0]:
            m = len(ring)
            flat = ring * self.scale
            for z in (-self.depth / 2.0, self.depth / 2.0):
                vertices.append(np.column_stack([flat, np.full(m, z)]))
            k = np.arange(m)
            after = (k + 1) % m
            faces += [np.column_stack([k, after, m + after]) + start,
                      np.column_stack([k, m + after, m + k]) + start]
            start += 2 * m
        return trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=False)


def _draw_piece(kind, rng):
    """A part of this kind centred at the origin, random sizes (before the share scaling)."""
    if kind != "letter":
        for _ in range(_MAX_TRIES):
            part = draw_part(kind, rng)
            # A prism about as high as wide nearly maps onto itself in its diagonal planes.
            if kind == "box" or part.size[1] >= _ELONGATION * 2.0 * part.size[0]:
                return Primitive(kind, part)
        raise RuntimeError("no elongated prism was drawn")  # pragma: no cover
    pool = letter_pool()
    letter, font = pool[rng.integers(len(pool))]
    height = rng.uniform(0.6, 1.4)
    return ExtrudedLetter(letter, font, height / _glyph(letter, font)[3],
                          height * rng.uniform(0.2, 0.5))


def _scaled_to_shares(pieces, copies, rng):
    """The pieces scaled so that each holds a drawn share of the area (a pair: each copy)."""
    copies = np.asarray(copies, dtype=float)
    shares = rng.uniform(*_WEIGHTS, len(pieces))
    shares /= copies @ shares
    areas = np.array([p.area() for p in pieces])
    factors = np.sqrt(shares * (copies @ areas) / areas)
    return [p.scaled(f) for p, f in zip(pieces, factors, strict=True)]


def _alike(pieces):
    dims = [p.dimensions() for p in pieces]
    return any(
        np.max(np.abs(a - b) / np.maximum(a, b)) < _MIN_DIFFERENCE
        for i, a in enumerate(dims)
        for b in dims[i + 1 :]
    )


# --------------------------------------------------------------------------------------------
# Assemblies
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Assembly:
    """How a generated assembly is built: its parts, their poses and its planes.

    Attributes
    ----------
    pieces : tuple of Primitive or ExtrudedLetter
        Each part in its local frame, centred at the origin.
    rotations : array, shape (k, 3, 3)
        Part j's points are ``rotations[j] @ x + centres[j]`` for x in its local frame.
    centres : array, shape (k, 3)
        Input units.
    planes : tuple of triples
        Ground truth in input coordinates, one (normal, offset, part) triple per plane: unit
        normal, shape (3,); offset, input units; the tuple of part labels (indices into
        `pieces`) the reflection maps onto itself.
    symmetric : bool
        Whether the first plane is global (maps every part).
    """

    pieces: tuple
    rotations: np.ndarray
    centres: np.ndarray
    planes: tuple
    symmetric: bool

    @property
    def part_names(self):
        """Name of each part; the second of a mirror pair is marked ``"(mirror)"``."""
        return [f"{p.name} (mirror)" if p in self.pieces[:j] else p.name
                for j, p in enumerate(self.pieces)]

    def meshes(self):
        """The parts as trimeshes in their poses, input coordinates."""
        meshes = []
        for piece, rot, centre in zip(self.pieces, self.rotations, self.centres, strict=True):
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rot, centre
            meshes.append(piece.mesh().apply_transform(pose))
        return meshes


def _posed_planes(pieces, rotations, centres, skip=None):
    """The listed planes and every plane (listed or not) of posed parts, as (n, c, (label,)).

    `skip` holds, per part, a local normal to leave out of both lists (or None).
    """
    skip = [None] * len(pieces) if skip is None else skip
    listed, every = [], []
    for label, (piece, rot, centre) in enumerate(zip(pieces, rotations, centres, strict=True)):
        for unlisted, found in ((False, listed), (True, every)):
            found += [(*move_plane(normal, 0.0, rot, centre), (label,))
                      for normal in piece.local_planes(unlisted)
                      if skip[label] is None or abs(normal @ skip[label]) < 1.0 - 1e-9]
    return listed, every


def _nearly_shared(planes, centres, radii):
    """Whether a plane of some parts is nearly a plane of other parts.

    `symlib.composites`'s rule, for planes of several parts: their normals are within the
    angle of ``SHARED_PLANE_3D`` and one passes within its reach of a centre of the other's parts.
    `planes` are (normal, offset, part labels); `centres`, shape (k, 3), and `radii`, shape
    (k,), are the parts', input units.
    """
    angle, reach = SHARED_PLANE_3D
    for normal, offset, part in planes:
        for other, _, others in planes:
            if set(part) & set(others) or abs(normal @ other) <= np.cos(angle):
                continue
            if any(abs(normal @ centres[j] - offset) < reach * radii[j] for j in others):
                return True
    return False


def _independent(rng):
    """An assembly of 2-4 parts, each in its own pose, every plane partial."""
    count = int(rng.integers(2, 5))
    for attempt in range(_MAX_TRIES):
        if attempt % _KIND_TRIES == 0:
            kinds = [KINDS[j] for j in rng.integers(len(KINDS), size=count)]
        pieces = _scaled_to_shares([_draw_piece(k, rng) for k in kinds], np.ones(count), rng)
        if _alike(pieces):
            continue
        radii = [p.radius() for p in pieces]
        centres = place_apart(radii, rng)
        rotations = Rotation.random(count, random_state=rng).as_matrix()
        planes, every = _posed_planes(pieces, rotations, centres)
        if not _nearly_shared(every, centres, radii):
            return Assembly(tuple(pieces), rotations, centres, tuple(planes), False)
    raise RuntimeError("no parts met the assembly's constraints")  # pragma: no cover


def _place_mirrored(radii, roles, rng):
    """Centres in the assembly frame: a pair's first part at x > 0, a part on the plane at x = 0.

    Every sphere, mirrored ones included, is apart from the others by 15-40% of the largest
    radius. Returns an array of shape (len(roles), 3).
    """
    gap = rng.uniform(0.15, 0.4) * max(radii)
    width = sum(radii) + gap
    spheres, centres = [], []
    for radius, role in zip(radii, roles, strict=True):
        for _ in range(_MAX_TRIES):
            centre = rng.uniform(-width, width, 3)
            centre[0] = rng.uniform(radius + gap / 2, radius + gap / 2 + width) if role else 0.0
            new = [centre, _MIRROR @ centre] if role else [centre]
            if all(np.linalg.norm(a - c) >= radius + r + gap for a in new for c, r in spheres):
                spheres += [(a, radius) for a in new]
                centres.append(centre)
                break
        else:  # pragma: no cover
            raise RuntimeError("could not place the assembly's parts apart")
    return np.array(centres)


def _turned_onto_mirror(normal, rng):
    """A random rotation R with R @ normal = +-e_x: the part's plane turned onto x = 0."""
    turn = Rotation.random(random_state=rng).as_matrix()
    v = turn @ normal
    target = np.sign(v[0]) * np.eye(3)[0] if v[0] else np.eye(3)[0]
    axis = np.cross(v, target)
    sine = np.linalg.norm(axis)
    if sine < 1e-12:
        return turn
    angle = np.arctan2(sine, v @ target)
    return Rotation.from_rotvec(axis / sine * angle).as_matrix() @ turn


def _mirrored_poses(prototypes, roles, rng):
    """Pieces, rotations, centres (assembly frame) and skipped local normals of the parts."""
    centres = _place_mirrored([p.radius() for p in prototypes], roles, rng)
    pieces, rotations, placed, skip = [], [], [], []
    for piece, pair, centre in zip(prototypes, roles, centres, strict=True):
        if pair:
            rot = Rotation.random(random_state=rng).as_matrix()
            first = piece.local_planes()[0]
            # S, the reflection in the part's first plane, maps the part onto itself.
            flip = np.eye(3) - 2.0 * np.outer(first, first)
            pieces += [piece, piece]
            rotations += [rot, _MIRROR @ rot @ flip]
            placed += [centre, _MIRROR @ centre]
            skip += [None, None]
        else:
            normals = piece.local_planes()
            normal = normals[rng.integers(len(normals))]
            pieces.append(piece)
            rotations.append(_turned_onto_mirror(normal, rng))
            placed.append(centre)
            skip.append(normal)
    return pieces, np.array(rotations), np.array(placed), skip


def _mirrored(rng):
    """An assembly of 2-4 parts symmetric about one global plane (mirror pairs, parts on it)."""
    count = int(rng.integers(2, 5))
    layouts = {2: [(True,)], 3: [(True, False)], 4: [(True, True), (True, False, False)]}
    roles = layouts[count][rng.integers(len(layouts[count]))]  # True: a mirror pair
    copies = [2 if pair else 1 for pair in roles]
    for attempt in range(_MAX_TRIES):
        if attempt % _KIND_TRIES == 0:
            pools = [_PAIR_KINDS if pair else KINDS for pair in roles]
            kinds = [pool[rng.integers(len(pool))] for pool in pools]
        prototypes = _scaled_to_shares([_draw_piece(k, rng) for k in kinds], copies, rng)
        if _alike(prototypes):
            continue
        pieces, rotations, centres, skip = _mirrored_poses(prototypes, roles, rng)
        turn = Rotation.random(random_state=rng).as_matrix()
        shift = rng.uniform(-1.0, 1.0, 3)
        rotations, centres = turn @ rotations, centres @ turn.T + shift
        planes, every = _posed_planes(pieces, rotations, centres, skip)
        mirror = move_plane(np.eye(3)[0], 0.0, turn, shift)
        on_plane = tuple(j for j, normal in enumerate(skip) if normal is not None)
        # The global plane, as the plane of the parts on it, must not be nearly another's.
        every += [(*mirror, on_plane)] if on_plane else []
        if not _nearly_shared(every, centres, [p.radius() for p in pieces]):
            planes = [(*mirror, tuple(range(len(pieces))))] + planes
            return Assembly(tuple(pieces), rotations, centres, tuple(planes), True)
    raise RuntimeError("no parts met the assembly's constraints")  # pragma: no cover


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def generated_names(count=N_GENERATED):
    """Names of the first `count` assemblies, ``"generated/<i>"``.

    Parameters
    ----------
    count : int
        At most `N_GENERATED`.

    Returns
    -------
    list of str
    """
    count = check_count(count, "count")
    if count > N_GENERATED:
        raise ValueError(f"count: expected at most {N_GENERATED}, got {count}")
    return [f"{PREFIX}{i}" for i in range(count)]


def build_assembly(index):
    """The construction of assembly `index`, from ``np.random.default_rng((SEED, index))``.

    Parameters
    ----------
    index : int
        0 <= index < `N_GENERATED`.

    Returns
    -------
    Assembly
    """
    index = check_count(index, "index", minimum=0)
    if index >= N_GENERATED:
        raise ValueError(f"index: expected an integer below {N_GENERATED}, got {index}")
    rng = np.random.default_rng((SEED, index))
    return _mirrored(rng) if index % SYMMETRIC_EVERY == 0 else _independent(rng)


def _index(name):
    tail = name[len(PREFIX) :] if isinstance(name, str) and name.startswith(PREFIX) else ""
    if not (tail.isdigit() and tail.isascii() and str(int(tail)) == tail
            and int(tail) < N_GENERATED):
        raise ValueError(f"name: unknown generated assembly {name!r}; expected "
                         f"'{PREFIX}<i>' with 0 <= i < {N_GENERATED}")
    return int(tail)


def load_generated(name, n=None, seed=0):
    """Sample a generated assembly with its planes, as `symlib.library.load_shape` does.

    Parameters
    ----------
    name : str
        One of `generated_names()`.
    n : int, optional
        Number of surface samples (area-weighted), default 5000.
    seed : int
        Seed of the sampling only; the construction is fixed by the name.

    Returns
    -------
    symlib.parts.Shape
        Points in input units; planes in input coordinates, the global one (if any) first.
    """
    index = _index(name)
    n = 5000 if n is None else check_count(n, "n")
    assembly = build_assembly(index)
    return sample_meshes(name, assembly.meshes(), assembly.part_names, list(assembly.planes),
                         n, seed)
