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
        The score used for ranking (the verified support of the largest connected region).
    density : float
        Vote density at the mode (kernel density of the votes, normalized so the votes sum to 1).
    kind : str
        ``"reflection"`` (rotations and translations come with the applications issue).
    support_mask : array of bool, shape (n,), optional
        Which input points are associated with the symmetry.
    region_mask : array of bool, shape (n,), optional
        The largest connected region of `support_mask` (region growing on a k-NN graph).
    """

    normal: np.ndarray
    offset: float
    support: float
    strength: float
    density: float = float("nan")
    kind: str = "reflection"
    support_mask: np.ndarray | None = field(default=None, repr=False)
    region_mask: np.ndarray | None = field(default=None, repr=False)

    def reflect(self, points):
        """Apply the reflection to `points` (array, shape (n, d), input units)."""
        return reflect_points(points, self.normal, self.offset)

    def to_dict(self):
        """JSON-friendly summary (no masks)."""
        return {
            "kind": self.kind,
            "normal": [float(v) for v in self.normal],
            "offset": float(self.offset),
            "support": float(self.support),
            "strength": float(self.strength),
            "density": float(self.density),
        }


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
