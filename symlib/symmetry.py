"""Result types shared by every detector: a `Symmetry` and a `Detection`.

All geometry in these objects is in the user's *input* coordinates unless a field says otherwise;
the transformation-space arrays (`votes`, `particles`, `trajectory`) live in normalized shape units
(the shape centred at its centre of mass and scaled into [-1, 1]^d, paper Section 4.5).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


def reflect_points(points, normal, offset):
    """Reflect points in the plane {x : normal @ x == offset}.

    Parameters
    ----------
    points : array, shape (n, d)
    normal : array, shape (d,)
        Need not be unit length; it is normalized here.
    offset : float
        Offset of the plane along the unit normal, in the units of `points`.

    Returns
    -------
    array, shape (n, d)
        T(x) = x - 2 (n . x - offset) n  (paper Section 2.2, reflection across a hyperplane).
    """
    points = np.asarray(points, dtype=float)
    normal = np.asarray(normal, dtype=float)
    norm = np.linalg.norm(normal)
    if norm == 0 or not np.isfinite(norm):
        raise ValueError("normal: expected a finite non-zero vector")
    normal = normal / norm
    offset = float(offset) / norm
    signed = points @ normal - offset
    return points - 2.0 * signed[:, None] * normal[None, :]


def reflect_many(points, normals, offsets):
    """Images of the points in each of many planes, shape (m, n, d).

    Parameters
    ----------
    points : array, shape (n, d)
    normals : array, shape (m, d)
        Unit normals.
    offsets : array, shape (m,)
        In the units of `points`.
    """
    side = points @ normals.T - offsets[None]  # (n, m)
    return points[None] - 2.0 * side.T[:, :, None] * normals[:, None, :]


def rotation_matrix(angle, axis=None):
    """The rotation matrix by `angle` (radians), shape (2, 2), or about `axis`, shape (3, 3).

    Parameters
    ----------
    angle : float
        Counter-clockwise in 2D (`axis` None); right-handed about `axis` in 3D.
    axis : array, shape (3,), optional
        Need not be unit length.

    Returns
    -------
    array, shape (2, 2) or (3, 3)
    """
    c, s = np.cos(angle), np.sin(angle)
    if axis is None:
        return np.array([[c, -s], [s, c]])
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    cross = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    # Rodrigues' formula
    return c * np.eye(3) + s * cross + (1.0 - c) * np.outer(u, u)


#: The kinds of symmetry a `Symmetry` can hold.
SYMMETRY_KINDS = ("reflection", "rotation", "translation")


@dataclass(frozen=True, eq=False)
class Symmetry:
    """One detected symmetry, in input coordinates.

    Attributes
    ----------
    normal : array, shape (d,)
        Unit normal of the reflection plane {x : normal @ x == offset}.
    offset : float
        Signed offset of the plane along `normal`, in input units.
    support : float
        Share of the input points that the reflection maps within epsilon of the shape, in [0, 1].
    strength : float
        Share of the points in the largest connected supported region (`region_mask`).
    density : float
        Vote density at the mode (kernel density of the votes, normalized so the votes sum to 1).
    score : float
        The confidence a detector gives the symmetry: detections list their symmetries by
        decreasing score, and ranked evaluation (`symlib.metrics.ranked_scores`) sweeps a
        threshold over it. Comparable within one detector's outputs, not across detectors. NaN
        when the detector gave none (then `strength` stands in for it).
    mass : float
        Share of the Langevin particles that ended at the symmetry, the mass of its mode: those
        within 5 degrees and 0.05 normalized units of the refined plane
        (`symlib.support.particle_mass`), or those of the mode's own cluster where they are
        more (the refit can move a plane away from the particles that found it). NaN for
        detectors without particles and for rotations and translations.
    kind : str
        ``"reflection"``, ``"rotation"`` or ``"translation"`` (`symlib.motions`).
    support_mask : array of bool, shape (n,), optional
        Which input points are associated with the symmetry.
    region_mask : array of bool, shape (n,), optional
        The largest connected region of `support_mask` (region growing on
        `symlib.regions.region_graph`).
    center : array, shape (d,), optional
        Rotations: the centre (2D) or a point of the axis (3D), input units.
    angle : float, optional
        Rotations: the angle in radians, counter-clockwise in [0, 2 pi) in 2D, right-handed
        about `axis` in (0, pi] in 3D.
    axis : array, shape (3,), optional
        3D rotations: the unit axis direction.
    vector : array, shape (d,), optional
        Translations: the displacement, input units (the translation by -vector is the same
        symmetry; `apply` uses +vector).

    Reflections keep `normal` and `offset`; the other kinds have ``normal=None`` and
    ``offset=nan``, and `reflect` refuses them (use `apply`).
    """

    normal: np.ndarray
    offset: float
    support: float
    strength: float
    density: float = float("nan")
    score: float = float("nan")
    mass: float = float("nan")
    kind: str = "reflection"
    support_mask: np.ndarray | None = field(default=None, repr=False)
    region_mask: np.ndarray | None = field(default=None, repr=False)
    center: np.ndarray | None = None
    angle: float | None = None
    axis: np.ndarray | None = None
    vector: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in SYMMETRY_KINDS:
            raise ValueError(f"kind: expected one of {SYMMETRY_KINDS}, got {self.kind!r}")
        if self.kind == "rotation":
            if self.center is None or self.angle is None:
                raise ValueError("center, angle: a rotation needs both")
            center = np.asarray(self.center, dtype=float)
            if center.shape == (3,) and self.axis is None:
                raise ValueError("axis: a 3D rotation needs an axis")
            object.__setattr__(self, "center", center)
            object.__setattr__(self, "angle", float(self.angle))
            if self.axis is not None:
                axis = np.asarray(self.axis, dtype=float)
                norm = np.linalg.norm(axis)
                if axis.shape != (3,) or center.shape != (3,) or not norm > 0:
                    raise ValueError("axis: expected a non-zero vector of shape (3,) in 3D")
                object.__setattr__(self, "axis", axis / norm)
        elif self.kind == "translation":
            if self.vector is None:
                raise ValueError("vector: a translation needs one")
            object.__setattr__(self, "vector", np.asarray(self.vector, dtype=float))

    def reflect(self, points):
        """Apply the reflection to `points` (array, shape (n, d), input units)."""
        if self.kind != "reflection":
            raise TypeError(f"reflect: this symmetry is a {self.kind}, not a reflection; "
                            "use apply(points)")
        return reflect_points(points, self.normal, self.offset)

    def apply(self, points):
        """Apply the symmetry to `points` (array, shape (n, d), input units), any kind."""
        if self.kind == "reflection":
            return reflect_points(points, self.normal, self.offset)
        points = np.asarray(points, dtype=float)
        if self.kind == "translation":
            return points + self.vector
        rot = rotation_matrix(self.angle, self.axis)
        return (points - self.center) @ rot.T + self.center

    def to_dict(self):
        """JSON-friendly summary (no masks)."""
        if self.kind == "reflection":
            geometry = {"normal": [float(v) for v in self.normal], "offset": float(self.offset)}
        elif self.kind == "rotation":
            geometry = {"center": [float(v) for v in self.center], "angle": self.angle,
                        "axis": None if self.axis is None else [float(v) for v in self.axis]}
        else:
            geometry = {"vector": [float(v) for v in self.vector]}
        return {
            "kind": self.kind,
            **geometry,
            "support": float(self.support),
            "strength": float(self.strength),
            "density": float(self.density),
            "score": float(self.confidence),
            "mass": float(self.mass),
        }

    @property
    def confidence(self):
        """`score`, or `strength` where the detector gave no score."""
        return float(self.strength) if np.isnan(self.score) else float(self.score)


@dataclass(frozen=True, eq=False)
class Detection:
    """What a detector returns.

    Attributes
    ----------
    symmetries : tuple of Symmetry
        Strongest first.
    points : array, shape (n, d)
        The input points (input units).
    votes : array, shape (m, d), optional
        The votes in transformation space (normalized units).
    particles : array, shape (p, d), optional
        Final particle positions in transformation space (normalized units).
    trajectory : array, shape (s, p, d), optional
        Particle positions recorded every few steps, if requested.
    params : dict
        The parameters that produced the result.
    normalization : object, optional
        The `symlib.shapes.Normalization` that maps normalized coordinates to input coordinates.
    """

    symmetries: tuple
    points: np.ndarray
    votes: np.ndarray | None = None
    particles: np.ndarray | None = None
    trajectory: np.ndarray | None = None
    params: dict[str, Any] = field(default_factory=dict)
    normalization: Any = None

    def __len__(self):
        return len(self.symmetries)

    def __iter__(self):
        return iter(self.symmetries)

    def to_dict(self):
        """JSON-friendly summary: ``{"symmetries": [...], "params": {...}}``."""
        params = {k: _jsonable(v) for k, v in self.params.items()}
        return {"symmetries": [s.to_dict() for s in self.symmetries], "params": params}


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, list)):
        return [_jsonable(v) for v in value]
    return value
