"""Shapes whose reflection planes are known by construction: the records and their parts.

`Plane` and `Shape` are the ground-truth records of `symlib.library`, `symlib.letters` and
`symlib.composites`; `Part` is a primitive (a box or a prism) in a local frame; `rotation` and
`move_plane` pose a shape, planes and all; `sample_outlines` and `sample_meshes` sample posed
outlines or meshes into a `Shape`, each plane with the share of the shape its part holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from symlib.shapes import sample_polylines
from symlib.symmetry import reflect_points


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


def rotation(dim, angles):
    """The rotation matrix of a pose: an angle in 2D, x-y-z Euler angles in 3D."""
    if dim == 2:
        c, s = np.cos(angles), np.sin(angles)
        return np.array([[c, -s], [s, c]])
    return Rotation.from_euler("xyz", angles).as_matrix()


def move_plane(normal, offset, rot, shift):
    """The plane {n . x = c} moved by x' = R x + t: {(R n) . x' = c + (R n) . t}."""
    normal = rot @ (np.asarray(normal, dtype=float) / np.linalg.norm(normal))
    return normal, float(offset + normal @ shift)


@dataclass(frozen=True)
class Part:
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
        """The part as a trimesh, in its local frame."""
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
        """The part's centre reflected in the plane {x[axis] = offset} of the local frame."""
        center = np.array(self.center, dtype=float)
        center[axis] = 2 * offset - center[axis]
        return center


def sample_outlines(name, outlines, labels, part_names, planes, n, seed):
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
        planes=make_planes(planes, part_lengths, order_sizes=np.bincount(part_labels)),
        mesh=None,
        part_labels=part_labels,
        part_names=tuple(part_names),
    )


def sample_meshes(name, meshes, part_names, planes, n, seed, pose=None):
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
        planes=make_planes(planes, areas, order_sizes=areas),
        mesh=mesh,
        part_labels=face_part[faces],
        part_names=tuple(part_names),
    )


def make_planes(planes, part_sizes, order_sizes):
    """`Plane` records from (normal, offset, part) triples, kind and share from the part sizes.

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
