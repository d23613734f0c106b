"""Rotation and translation symmetries: the same pipeline on other transformation spaces.

The paper (Section 5.2, "Applications") claims that the detector extends to any symmetry type with
a representative, bounded transformation space, and that only the space changes. This module
shows it: the pair sampler, the Langevin engine (`symlib.langevin.annealed_langevin`, fast or
exact), DBSCAN on the premetric and the verification on the shape (`symlib.support`) are the ones
the reflection detector uses; only the embedding of a vote and its premetric are new.

Both spaces below are flat: a vote is a point x of R^D, the premetric is the antipodal chord

    d(x, y) = min(|x - y|, |x + y|),

x and -x stand for the same motion, and ``walk`` moves in a straight line (then, for rotations,
retracts onto the embedded manifold). The fast engine's lower bound (`symlib.langevin._antipodal`)
d(x, y) >= min(|x - y|, |x + y|) holds with equality. Lengths are normalized shape units.

Translations (`TranslationSpace`)
---------------------------------
A point pair (p, q) votes for its displacement t = q - p (paper Section 5.2: "we directly extract
vector displacement for every point pair"). The pair (q, p) votes for -t: the translation by t and
the one by -t are the same symmetry (each maps the supported part of the shape onto the other),
hence the antipodal premetric. Pairs closer than `k` (default 0.1, 5% of the box width [-1, 1])
are near-identity votes and are dropped: every point has neighbours along its curve or surface,
and their displacements pile up around t = 0 with a density that grows like 1 / |t|.

Rotations (`RotationSpace`)
---------------------------
A pair of points *with normals* determines the rotation that maps (p, n_p) to (q, n_q):

* 2D: the angle theta is the angle from n_p to n_q; the centre lies on the bisector of p q, at
  c = (p + q) / 2 + cot(theta / 2) / 2 J (q - p), with J the rotation by +90 degrees. Normals
  estimated by PCA are unoriented, so a pair then votes for theta and theta + pi (n_q and -n_q):
  the wrong candidate of a symmetric pair scatters and verification rejects what survives.
* 3D: a pure rotation (no slide along its axis) moves every point and every vector
  perpendicularly to its axis u, so u is orthogonal to q - p and to n_q - n_p:
  u = (q - p) x (n_q - n_p) / |...|. The angle is the signed angle about u from n_p to n_q,
  both projected on the plane perpendicular to u, and the axis passes through the 2D centre of
  the projected problem in that plane. Mesh normals are oriented; unoriented ones vote twice.

A rotation by theta about the unit axis u through the point c (its foot c_perp, the point of the
axis nearest the origin) is embedded as

    x = (2 L q, c_perp x u_w)        q = (cos(theta / 2), sin(theta / 2) u),  u_w = sign(sin) u,

a point of R^7 (the real part of a unit dual quaternion, scaled, and the moment of the axis line
with the sign of the quaternion's vector part). The rotation by theta about u is the one by
2 pi - theta about -u, which gives the same x; the quaternion -q is the same rotation too, and it
gives -x: the identification is the global antipodal map, so the engine's search around x and -x
is exactly right. In 2D, u = e_z and x = (2 L cos(theta / 2), 2 L sin(theta / 2), s c_y, -s c_x)
with s = sign(sin(theta / 2)), a point of R^4: the restriction of the 3D embedding.

Why this premetric: for nearby rotations about the same axis, |x - y| = 4 L sin(|d theta| / 4),
about L |d theta|, the distance a point at the lever arm L from the centre moves (L = 1 by
default, the half-width of the normalized box), and for the same angle it is |d c_perp|. So a
kernel size means the same thing for angles and centres. The chord is a premetric, not the
intrinsic geodesic of the 5-dimensional (3D) or 3-dimensional (2D) manifold of rotations; the
Langevin field is the Euclidean mean-shift field of the embedded votes, and `walk` retracts each
move onto the manifold (renormalizes the quaternion to 2 L and, in 3D, makes the moment
perpendicular to the axis), a first-order retraction.

Bounded space: rotations that move a point at the lever arm by less than `k` (default 0.25:
angles below 2 asin(k / 2L) = 14.4 degrees) are near-identity votes with an unstable centre
(dc / dtheta = |q - p| / (4 sin^2(theta / 2))) and are dropped, and so are votes whose axis lies
farther than `max_center` (default 1.5) from the shape's centre of mass.

Verification and group structure
--------------------------------
As for reflections (`symlib.support`): each mode is refined on the shape (an ICP refit of the
rigid motion to the points its supported region maps onto, projected back onto the symmetry
type), then the support is the share of points whose image lands within `eps` of the shape and
the strength the share of the largest connected supported region (`largest_region` on the k-NN
graph). For a translation both t and -t are tried (each point's image under one of them lands on
the shape where the other's does not) and the support is their mean. The powers R^2, R^3 ... of
a verified rotation (until they come back within the near-identity angle), its roots (by theta / j)
and the multiples 2t, 3t ... of a verified translation (while they stay in the box) are
candidates too: a 72 degree rotation of a star implies the 144, 216 and 288 degree ones, and these
are separate symmetries; a 120 degree rotation of a hexagonal prism finds the axis on which the
60 degree one is then verified. So are the products R_a R_b of the strongest verified rotations
(`RotationSpace.products`): the prism's half-turn through two opposite face centres is neither a
power nor a root of another symmetry, only a product (a half-turn across the axis with a
rotation about it); without products the chapter 8 detection missed it. Only motions at least
half as strong as the strongest are multiplied.
Duplicates (premetric below `merge`) are merged, the stronger kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation as _ScipyRotation
from sklearn.cluster import DBSCAN

from symlib.extract import pairwise_geodesic
from symlib.langevin import DetectorDefaults, _positive_int, annealed_langevin
from symlib.shapes import normalize, validate_points
from symlib.space import DEGENERATE_TOL, _sample_pairs
from symlib.support import default_eps, knn_graph, largest_region
from symlib.symmetry import Detection, Symmetry, rotation_matrix

KINDS = ("rotation", "translation")
ENGINES = ("fast", "exact")

#: DBSCAN radius in units of the kernel size (as `symlib.extract`).
DBSCAN_EPS = 0.5
#: Candidates whose embeddings are closer than this (normalized units: about 6 degrees at the
#: lever arm, or a centre 0.1 away) are one symmetry.
MERGE = 0.1
#: ICP refits at the final capture radius eps, after the shrinking ones (`_refine`).
EXTRA_REFITS = 3
#: Group completion: the powers of this many of the strongest verified motions are verified
#: (and, for rotations, their pairwise products).
MAX_CLOSED = 8
#: Group completion: products R_a R_b are formed of the strongest motions whose strength is at
#: least this share of the strongest one's.
PRODUCT_SHARE = 0.5
#: Group completion: the roots R^(1/j) of a verified rotation are tried up to this j.
MAX_ROOT = 6


# --------------------------------------------------------------------------------------------
# small JAX helpers (double-where: no NaN in values or gradients)
# --------------------------------------------------------------------------------------------
def _f32(a):
    a = jnp.asarray(a)
    return a if jnp.issubdtype(a.dtype, jnp.floating) else a.astype(jnp.float32)


def _norm(a):
    sq = jnp.sum(a * a, axis=-1)
    pos = sq > 1e-30
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def _unit(a, n):
    ok = n > 1e-30
    return jnp.where(ok[..., None], a / jnp.where(ok, n, 1.0)[..., None], 0.0)


@jax.jit
def antipodal_and_grad(x, y):
    """The antipodal chord d = min(|x - y|, |x + y|) and its gradient in x.

    Parameters
    ----------
    x, y : array, shape (..., D)
        Broadcast against each other (normalized units).

    Returns
    -------
    d : array, shape (...,)
    grad : array, shape (..., D)
        (x - y) / |x - y| or (x + y) / |x + y|, whichever term is the minimum (0 where d = 0).
    """
    x, y = _f32(x), _f32(y)
    minus, plus = x - y, x + y
    dm, dp = _norm(minus), _norm(plus)
    use_minus = dm <= dp
    dist = jnp.where(use_minus, dm, dp)
    return dist, _unit(jnp.where(use_minus[..., None], minus, plus), dist)


def _check_dim(dim):
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim not in (2, 3):
        raise ValueError(f"dim: expected 2 or 3, got {dim!r}")
    return int(dim)


def _positive(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {type(value).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
    return float(value)


class _AntipodalChord:
    """Premetric, gradient and lower bound shared by both spaces (d = min(|x-y|, |x+y|))."""

    def geodesic(self, x, y):
        """Premetric d(x, y) = min(|x - y|, |x + y|), shape (...,)."""
        return antipodal_and_grad(x, y)[0]

    def grad_geodesic(self, x, y):
        """Gradient of d(x, y) in x, shape (..., D)."""
        return antipodal_and_grad(x, y)[1]

    def geodesic_and_grad(self, x, y):
        """``(d (...,), grad_x (..., D))`` in one pass."""
        return antipodal_and_grad(x, y)

    def lower_bound(self, x, y):
        """The fast engine's bound min(|x - y|, |x + y|) <= d(x, y) (here equal), shape (...,)."""
        x, y = _f32(x), _f32(y)
        return jnp.minimum(_norm(x - y), _norm(x + y))


# --------------------------------------------------------------------------------------------
# translations
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TranslationSpace(_AntipodalChord):
    """Translations of R^dim, t and -t identified (module docstring).

    Parameters
    ----------
    dim : int
        2 or 3; votes have D = dim coordinates.
    k : float
        Near-identity radius: pairs closer than `k` (normalized units) cast no vote.
    """

    dim: int
    k: float = 0.1

    def __post_init__(self):
        object.__setattr__(self, "dim", _check_dim(self.dim))
        object.__setattr__(self, "k", _positive(self.k, "k"))

    @property
    def n_coords(self):
        """D, the number of coordinates of a vote."""
        return self.dim

    def embed(self, p, q):
        """Votes t = q - p, shape (..., dim), for points p, q (..., dim)."""
        return _f32(q) - _f32(p)

    def pair_votes(self, points, n_pairs, seed):
        """Sample point pairs at least `k` apart and embed them.

        Parameters
        ----------
        points : array, shape (n, dim)
            The normalized shape.
        n_pairs : int
            Distinct unordered pairs to draw (all of them if there are fewer).
        seed : int

        Returns
        -------
        votes : array, shape (m, dim), float32
        pairs : array of int64, shape (m, 2)
        """
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, self.k)
        pts = np.asarray(points, np.float32)
        return pts[pairs[:, 1]] - pts[pairs[:, 0]], pairs

    def walk(self, x, v):
        """Return x + v, shape (..., dim)."""
        return _f32(x) + _f32(v)

    def project(self, x):
        """The space is all of R^dim: the identity."""
        return _f32(x)

    def from_vector(self, vector):
        """Embedding of the translation by `vector` (dim,): the vector itself."""
        return np.asarray(vector, np.float64)

    def to_vector(self, x):
        """A canonical representative of +-x, shape (dim,): its largest component positive."""
        x = np.asarray(x, np.float64)
        return x if x[np.argmax(np.abs(x))] >= 0 else -x


# --------------------------------------------------------------------------------------------
# rotations
# --------------------------------------------------------------------------------------------
def _cross(a, b):
    return jnp.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                      a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                      a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _perp(a):
    """J a: a 2D vector rotated by +90 degrees."""
    return jnp.stack([-a[..., 1], a[..., 0]], axis=-1)


def _plane_rotation(p, q, n_p, n_q):
    """Angle (-pi, pi] and centre (..., 2) of the 2D rotation taking (p, n_p) to (q, n_q)."""
    sin = n_p[..., 0] * n_q[..., 1] - n_p[..., 1] * n_q[..., 0]
    cos = jnp.sum(n_p * n_q, axis=-1)
    theta = jnp.arctan2(sin, cos)
    half_sin = jnp.sin(theta / 2)
    safe = jnp.where(jnp.abs(half_sin) > 1e-6, half_sin, 1.0)
    centre = 0.5 * (p + q) + (0.5 * jnp.cos(theta / 2) / safe)[..., None] * _perp(q - p)
    return theta, centre



@jax.jit
def _votes_2d(p, q, n_p, n_q, lever, min_sin, max_center):
    theta, centre = _plane_rotation(p, q, n_p, n_q)
    h = theta / 2
    sign = jnp.where(jnp.sin(h) >= 0, 1.0, -1.0)
    x = jnp.concatenate([2.0 * lever * jnp.stack([jnp.cos(h), jnp.sin(h)], axis=-1),
                         sign[..., None] * jnp.stack([centre[..., 1], -centre[..., 0]], axis=-1)],
                        axis=-1)
    valid = (jnp.abs(jnp.sin(h)) >= min_sin) & (_norm(centre) <= max_center)
    return x, valid


@jax.jit
def _votes_3d(p, q, n_p, n_q, lever, min_sin, max_center):
    a, b = q - p, n_q - n_p
    axis = _cross(a, b)
    size = _norm(axis)
    u = _unit(axis, size)
    # an orthonormal basis (e1, e2) of the plane perpendicular to u, with e1 x e2 = u
    ex = jnp.asarray([1.0, 0.0, 0.0], p.dtype)
    ey = jnp.asarray([0.0, 1.0, 0.0], p.dtype)
    helper = jnp.where((jnp.abs(u[..., 0]) < 0.9)[..., None], ex, ey)
    e1 = helper - jnp.sum(helper * u, axis=-1, keepdims=True) * u
    e1 = _unit(e1, _norm(e1))
    e2 = _cross(u, e1)

    def in_plane(v):
        return jnp.stack([jnp.sum(v * e1, axis=-1), jnp.sum(v * e2, axis=-1)], axis=-1)

    np_, nq_ = in_plane(n_p), in_plane(n_q)
    theta, centre = _plane_rotation(in_plane(p), in_plane(q), np_, nq_)
    foot = centre[..., :1] * e1 + centre[..., 1:] * e2
    h = theta / 2
    sign = jnp.where(jnp.sin(h) >= 0, 1.0, -1.0)
    x = jnp.concatenate([2.0 * lever * jnp.cos(h)[..., None],
                         2.0 * lever * jnp.sin(h)[..., None] * u,
                         _cross(foot, sign[..., None] * u)], axis=-1)
    # The axis is unstable when q - p and n_q - n_p are nearly parallel, and the angle when the
    # normals are nearly along the axis.
    valid = ((size >= 0.05 * _norm(a) * _norm(b)) & (_norm(np_) >= 0.1) & (_norm(nq_) >= 0.1)
             & (jnp.abs(jnp.sin(h)) >= min_sin) & (_norm(foot) <= max_center))
    return x, valid


@dataclass(frozen=True)
class RotationSpace(_AntipodalChord):
    """Rotations of R^dim about a point (2D) or an axis line (3D), embedded in R^4 or R^7.

    See the module docstring for the embedding, the votes and the premetric.

    Parameters
    ----------
    dim : int
        2 or 3.
    k : float
        Near-identity radius: rotations that move a point at distance `lever` from the centre
        by less than `k` cast no vote (minimum angle 2 asin(k / (2 lever))), normalized units.
    lever : float
        L: converts angles to lengths (an angle error d theta counts as L d theta), normalized
        units.
    max_center : float
        Votes whose centre (2D) or axis (3D) lies farther than this from the origin (the shape's
        centre of mass) are dropped, normalized units.
    """

    dim: int
    k: float = 0.25
    lever: float = 1.0
    max_center: float = 1.5

    def __post_init__(self):
        object.__setattr__(self, "dim", _check_dim(self.dim))
        for name in ("k", "lever", "max_center"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        if self.k >= 2 * self.lever:
            raise ValueError(f"k: expected less than 2 lever = {2 * self.lever}, got {self.k}")

    @property
    def n_coords(self):
        """D, the number of coordinates of a vote: 4 in 2D, 7 in 3D."""
        return 4 if self.dim == 2 else 7

    @property
    def min_angle(self):
        """The smallest rotation angle that casts a vote, radians."""
        return 2.0 * math.asin(self.k / (2.0 * self.lever))

    def embed(self, p, q, n_p, n_q):
        """The rotations taking (p, n_p) to (q, n_q), and which of them are valid votes.

        Parameters
        ----------
        p, q : array, shape (..., dim)
            Point pairs, normalized units.
        n_p, n_q : array, shape (..., dim)
            Their unit normals (oriented alike: the rotation maps n_p to n_q).

        Returns
        -------
        votes : array, shape (..., D)
        valid : array of bool, shape (...,)
            False for near-identity rotations, centres beyond `max_center` and degenerate pairs.
        """
        fn = _votes_2d if self.dim == 2 else _votes_3d
        args = [_f32(a) for a in (p, q, n_p, n_q)]
        return fn(*args, self.lever, math.sin(self.min_angle / 2), self.max_center)

    def pair_votes(self, points, normals, n_pairs, seed, oriented=True):
        """Sample point pairs and embed the rotations they vote for.

        Parameters
        ----------
        points : array, shape (n, dim)
            The normalized shape.
        normals : array, shape (n, dim)
            Unit normals.
        n_pairs : int
            Distinct unordered pairs to draw (all of them if there are fewer).
        seed : int
        oriented : bool
            Whether the normals are oriented consistently (mesh normals); if not, each pair also
            votes with -n_q (in 2D: the angle theta + pi).

        Returns
        -------
        votes : array, shape (m, D), float32
        pairs : array of int64, shape (m, 2)
            The pair (i, j) of each vote (a pair may appear twice when `oriented` is False).
        """
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, DEGENERATE_TOL)
        pts = np.asarray(points, np.float32)
        nrm = np.asarray(normals, np.float32)
        p, q, n_p, n_q = pts[pairs[:, 0]], pts[pairs[:, 1]], nrm[pairs[:, 0]], nrm[pairs[:, 1]]
        votes, valid = self.embed(p, q, n_p, n_q)
        votes, valid = [np.asarray(votes)], [np.asarray(valid)]
        every = [pairs]
        if not oriented:
            flipped, ok = self.embed(p, q, n_p, -n_q)
            votes.append(np.asarray(flipped))
            valid.append(np.asarray(ok))
            every.append(pairs)
        votes, valid, every = (np.concatenate(a) for a in (votes, valid, every))
        return votes[valid].astype(np.float32), every[valid]

    def walk(self, x, v):
        """Move x by v and retract onto the embedded manifold, shape (..., D)."""
        return self.project(_f32(x) + _f32(v))

    def project(self, x):
        """The nearest embedded rotation (a retraction), shape (..., D).

        The quaternion part goes to the sphere of radius 2 L and, in 3D, the moment part loses
        its component along the axis.
        """
        x = _f32(x)
        n_q = 2 if self.dim == 2 else 4
        quat, moment = x[..., :n_q], x[..., n_q:]
        quat = 2.0 * self.lever * _unit(quat, _norm(quat))
        if self.dim == 3:
            u = _unit(quat[..., 1:], _norm(quat[..., 1:]))
            moment = moment - jnp.sum(moment * u, axis=-1, keepdims=True) * u
        return jnp.concatenate([quat, moment], axis=-1)

    def from_motion(self, angle, center, axis=None):
        """Embed the rotation by `angle` (radians) about `center` (and the unit `axis` in 3D).

        Parameters
        ----------
        angle : float
            Counter-clockwise in 2D; right-handed about `axis` in 3D.
        center : array, shape (dim,)
            The centre (2D) or any point of the axis (3D), normalized units.
        axis : array, shape (3,), optional
            3D only.

        Returns
        -------
        array, shape (D,), float64
        """
        h = 0.5 * float(angle)
        sign = 1.0 if math.sin(h) >= 0 else -1.0
        c = np.asarray(center, np.float64)
        if self.dim == 2:
            return np.array([2 * self.lever * math.cos(h), 2 * self.lever * math.sin(h),
                             sign * c[1], -sign * c[0]])
        u = np.asarray(axis, np.float64)
        u = u / np.linalg.norm(u)
        foot = c - (c @ u) * u
        return np.concatenate([[2 * self.lever * math.cos(h)], 2 * self.lever * math.sin(h) * u,
                               np.cross(foot, sign * u)])

    def to_motion(self, x):
        """The rotation an embedded point stands for (inverse of `from_motion`).

        Parameters
        ----------
        x : array, shape (D,)

        Returns
        -------
        angle : float
            In [0, 2 pi), counter-clockwise, in 2D; in [0, pi] about `axis` in 3D.
        center : array, shape (dim,)
            The centre (2D) or the point of the axis nearest the origin (3D), normalized units.
        axis : array, shape (3,) or None
            Unit axis (3D), None in 2D.
        """
        x = np.asarray(x, np.float64)
        if self.dim == 2:
            quat = x[:2] / np.linalg.norm(x[:2])
            sign = 1.0 if quat[1] >= 0 else -1.0
            angle = 2.0 * math.atan2(sign * quat[1], sign * quat[0])
            return angle % (2 * math.pi), sign * np.array([-x[3], x[2]]), None
        quat = x[:4] / np.linalg.norm(x[:4])
        size = np.linalg.norm(quat[1:])
        u = quat[1:] / size if size > 0 else np.array([0.0, 0.0, 1.0])
        angle = 2.0 * math.atan2(size, quat[0])
        foot = np.cross(u, x[4:])
        if angle > math.pi:
            angle, u = 2 * math.pi - angle, -u
        return angle, foot, u

    def rigid(self, x):
        """``(R (dim, dim), t (dim,))`` with the rotation y = R x + t of an embedded point."""
        angle, center, axis = self.to_motion(x)
        rot = rotation_matrix(angle, axis)
        return rot, center - rot @ center

    def from_rigid(self, rot, shift):
        """Embed the pure rotation nearest y = R x + t (3D: the slide along the axis dropped)."""
        if self.dim == 2:
            angle = math.atan2(rot[1, 0], rot[0, 0]) % (2 * math.pi)
            axis = None
        else:
            vec = _ScipyRotation.from_matrix(rot).as_rotvec()
            angle = float(np.linalg.norm(vec))
            axis = vec / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
        # (I - R) c = t: the minimum-norm least-squares solution is the foot of the axis, and it
        # ignores the part of t along the axis (a screw's slide)
        center = np.linalg.lstsq(np.eye(self.dim) - rot, shift, rcond=1e-6)[0]
        return self.from_motion(angle, center, axis)

    def products(self, xs):
        """The compositions R_a R_b of the rotations `xs` stands for, a != b, shape (m, D).

        Group completion's third source, after powers and roots: a hexagonal prism's half-turn
        about the axis through two opposite face centres is no power or root of a verified
        motion, but it is the product of another half-turn across the axis with a rotation about
        it. Near-identity products (angle below `min_angle`) are left out.
        """
        rigid = [self.rigid(x) for x in np.asarray(xs, np.float64)]
        out = []
        for a, (rot_a, t_a) in enumerate(rigid):
            for b, (rot_b, t_b) in enumerate(rigid):
                if a == b:
                    continue
                rot = rot_a @ rot_b  # y = R_a (R_b x + t_b) + t_a
                cos = (np.trace(rot) - (self.dim - 2)) / 2  # cos of the rotation angle
                if cos > math.cos(self.min_angle):
                    continue
                out.append(self.from_rigid(rot, rot_a @ t_b + t_a))
        return np.reshape(out, (-1, self.n_coords))

    def powers(self, x, max_power=24, max_root=MAX_ROOT):
        """Rotations about the same centre or axis the group structure suggests, shape (m, D).

        The powers R^2, R^3, ... of the rotation R by theta that `x` stands for (until one comes
        back near the identity, at most `max_power`), and the roots, by theta / j for
        j <= `max_root` above the near-identity angle: a 120 degree rotation of a hexagonal
        prism does not imply the 60 degree one, but it finds the axis on which to try it.
        """
        angle, center, axis = self.to_motion(x)
        angles = [angle / j for j in range(2, max_root + 1) if angle / j >= self.min_angle]
        for power in range(2, max_power + 1):
            a = (power * angle) % (2 * math.pi)
            if abs(math.sin(a / 2)) < math.sin(self.min_angle / 2):
                break
            angles.append(a)
        out = [self.from_motion(a, center, axis) for a in angles]
        return np.reshape(out, (-1, self.n_coords))


def _translation_rigid(space, x):
    return np.eye(space.dim), np.asarray(x, np.float64)


def _translation_powers(space, x):
    out = []
    for power in range(2, 100):
        if np.max(np.abs(power * np.asarray(x))) > 2.0:  # longer than the normalized box
            break
        out.append(power * np.asarray(x, np.float64))
    return np.reshape(out, (-1, space.dim))


# --------------------------------------------------------------------------------------------
# normals, modes, verification
# --------------------------------------------------------------------------------------------
def pca_normals(points, k=10):
    """Unoriented unit normals by PCA of each point's k nearest neighbours (2D or 3D).

    Parameters
    ----------
    points : array, shape (n, d)
    k : int
        Neighbourhood size, the point included.

    Returns
    -------
    array, shape (n, d)
        The direction of least variance of each neighbourhood; its sign is arbitrary.
    """
    points = np.asarray(points, np.float64)
    k = min(int(k), len(points))
    _, nbr = cKDTree(points).query(points, k=k)
    local = points[nbr] - points[nbr].mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))
    return vecs[:, :, 0]


def extract_motions(space, particles, kernel_size, eps=None):
    """Cluster converged particles with DBSCAN on the premetric; centroids on the manifold.

    Parameters
    ----------
    space : RotationSpace or TranslationSpace
    particles : array, shape (p, D)
    kernel_size : float
    eps : float, optional
        DBSCAN radius (default ``DBSCAN_EPS * kernel_size``), normalized units.

    Returns
    -------
    centres : array, shape (m, D)
        Each cluster's members flipped to the side of its medoid (x and -x are one motion),
        averaged and projected onto the space; the largest cluster first.
    counts : array of int, shape (m,)
    """
    particles = np.asarray(particles, np.float32)
    eps = DBSCAN_EPS * kernel_size if eps is None else float(eps)
    dist = pairwise_geodesic(space, particles)
    labels = DBSCAN(eps=eps, min_samples=1, metric="precomputed").fit(dist).labels_
    centres, counts = [], []
    for lab in np.unique(labels):
        idx = np.flatnonzero(labels == lab)
        medoid = particles[idx[np.argmin(dist[np.ix_(idx, idx)].sum(axis=1))]]
        members = particles[idx]
        flip = np.sum((members - medoid) ** 2, 1) > np.sum((members + medoid) ** 2, 1)
        members = np.where(flip[:, None], -members, members)
        centres.append(np.asarray(space.project(members.mean(axis=0))))
        counts.append(len(idx))
    order = np.argsort(-np.asarray(counts), kind="stable")
    return np.asarray(centres, np.float64)[order], np.asarray(counts)[order]


def motion_density(x, votes, sigma, tree=None):
    """Kernel density of the votes at `x`: mean_i exp(-d(x, y_i)^2 / sigma^2), d the chord.

    The same quantity as `symlib.extract.vote_density`, by a k-d tree search around x and -x
    (votes beyond 4 sigma weigh less than e^-16): NumPy, so no compilation per batch size.

    Parameters
    ----------
    x : array, shape (m, D)
    votes : array, shape (n, D)
    sigma : float
    tree : scipy.spatial.cKDTree, optional
        Built on `votes`.

    Returns
    -------
    array, shape (m,)
    """
    votes = np.asarray(votes, np.float64)
    tree = cKDTree(votes) if tree is None else tree
    out = np.zeros(len(x))
    for i, xi in enumerate(np.asarray(x, np.float64)):
        near = np.union1d(tree.query_ball_point(xi, 4 * sigma),
                          tree.query_ball_point(-xi, 4 * sigma)).astype(int)
        y = votes[near]
        d2 = np.minimum(np.sum((y - xi) ** 2, axis=1), np.sum((y + xi) ** 2, axis=1))
        out[i] = np.exp(-d2 / sigma**2).sum()
    return out / len(votes)


def _kabsch(src, dst):
    """Least-squares rigid motion (R, t) with dst ~ R src + t (proper rotations only)."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - ms).T @ (dst - md))
    fix = np.eye(src.shape[1])
    fix[-1, -1] = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rot = vt.T @ fix @ u.T
    return rot, md - rot @ ms


@dataclass(frozen=True)
class _Verifier:
    """The shape, its k-d tree and k-NN graph, and the tolerance, shared by every candidate."""

    points: np.ndarray
    eps: float
    n_neighbors: int = 8
    tree: cKDTree = field(init=False, repr=False)
    neighbors: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "tree", cKDTree(self.points))
        object.__setattr__(self, "neighbors", knn_graph(self.points, self.n_neighbors, self.tree))

    def matches(self, rot, shift, radius):
        """Distance of each point's image to the shape (inf beyond `radius`), and its match."""
        images = self.points @ rot.T + shift
        return self.tree.query(images, distance_upper_bound=np.nextafter(radius, np.inf))

    def region(self, mask):
        return largest_region(self.points, mask, n_neighbors=self.n_neighbors, tree=self.tree,
                              neighbors=self.neighbors)


def _rigid(space, x):
    return space.rigid(x) if isinstance(space, RotationSpace) else _translation_rigid(space, x)


def _refine(space, verifier, x, steps, min_share=0.0, max_move=0.1):
    """ICP on the shape: refit the motion to the matches of its largest supported region.

    The capture radius halves from ``eps 2^(steps - 1)`` down to `eps`, as `refine_plane` does
    for reflections: a mode blurred by the kernel maps only part of the shape within eps.

    Returns None (rejected) when fewer than `min_share` of the points map within 2 eps before
    refining (a mode is within about a kernel size of its symmetry, so a genuine one maps its
    support that close; measured on the star, 185 modes of 200 particles, most of them
    scattered stragglers: verification took 6.0 s without this test), or when the refit moves
    the motion farther than `max_move` in the premetric (normalized units): refinement polishes
    a mode, and a long slide ends at trivial near-identity motions that flat faces support (on a
    hexagonal prism, rotations by 15 degrees with support 0.4-0.55 and no votes around them).
    """
    dim = verifier.points.shape[1]
    start = np.asarray(x, np.float64)
    rot, shift = _rigid(space, x)
    if np.mean(verifier.matches(rot, shift, 2 * verifier.eps)[0] <= 2 * verifier.eps) < min_share:
        return None
    # after the shrinking radii, a few more refits at eps itself: a 3D axis a few degrees off
    # needs them (measured on the prism: support 0.76 after the four radii, 0.93 once converged)
    for step in range(steps + EXTRA_REFITS):
        radius = verifier.eps * 2.0 ** max(0, steps - 1 - step)
        rot, shift = _rigid(space, x)
        dist, idx = verifier.matches(rot, shift, radius)
        region = verifier.region(dist <= radius)
        if region.sum() <= dim:
            break
        src, dst = verifier.points[region], verifier.points[idx[region]]
        if isinstance(space, RotationSpace):
            new = space.from_rigid(*_kabsch(src, dst))
            if abs(math.sin(space.to_motion(new)[0] / 2)) < math.sin(space.min_angle / 2):
                break  # ICP slid towards the identity: keep the mode
            x = new
        else:
            x = np.mean(dst - src, axis=0)
    x = np.asarray(x, np.float64)
    if min(np.linalg.norm(x - start), np.linalg.norm(x + start)) > max_move:
        return None
    return x


def _score(space, verifier, x):
    """Support, strength, support mask and region mask of a motion (normalized units)."""
    rot, shift = _rigid(space, x)
    masks = [verifier.matches(rot, shift, verifier.eps)[0] <= verifier.eps]
    if isinstance(space, TranslationSpace):
        masks.append(verifier.matches(rot, -shift, verifier.eps)[0] <= verifier.eps)
    regions = [verifier.region(m) for m in masks]
    support = float(np.mean([m.mean() for m in masks]))
    region = max(regions, key=lambda r: r.sum())
    return support, float(region.mean()), np.logical_or.reduce(masks), region


def _same_motion(space, verifier, x, y, merge):
    """Whether x and y are one symmetry.

    Close in the premetric, or moving every point of the shape to within 2 eps of each other: on
    a coarse sampling eps is wide (measured on a prism of 2000 points, eps = 0.1: rotations by
    60 and 67 degrees about its axis both verified).
    """
    if min(np.linalg.norm(x - y), np.linalg.norm(x + y)) <= merge:
        return True
    (ra, ta), (rb, tb) = _rigid(space, x), _rigid(space, y)
    pts = verifier.points
    gap = np.max(np.linalg.norm(pts @ (ra - rb).T + (ta - tb), axis=1))
    if isinstance(space, TranslationSpace):
        gap = min(gap, np.linalg.norm(ta + tb))
    return gap <= 2 * verifier.eps


def verify_motions(space, points, candidates, densities, votes, kernel_size, eps, min_support,
                   refine_steps=4, merge=MERGE, close_group=True):
    """Refine, score, complete under powers, rank and deduplicate candidate motions.

    Parameters
    ----------
    space : RotationSpace or TranslationSpace
    points : array, shape (n, dim)
        The normalized shape.
    candidates : array, shape (m, D)
        Embedded candidates (e.g. `extract_motions`' centres), in order of preference.
    densities : array, shape (m,)
        Vote density at each candidate (kept as `Symmetry.density`, breaks ties).
    votes : array, shape (v, D)
        For the density of the candidates the group completion adds.
    kernel_size : float
    eps : float
        Support tolerance, normalized units.
    min_support : float
        Keep a motion when its largest connected supported region holds at least this share.
    refine_steps : int
        ICP refits before scoring (`_refine`).
    merge : float
        Candidates closer than this in the premetric are one symmetry.
    close_group : bool
        Also verify the powers of every kept motion (module docstring).

    Returns
    -------
    list of tuple
        ``(x (D,), support, strength, density, support_mask, region_mask)``, strongest first.
    """
    verifier = _Verifier(np.asarray(points, np.float64), float(eps))
    kept = []

    def near_kept(x):
        # the premetric in NumPy: a jitted call would recompile for every number of motions
        return any(min(np.linalg.norm(x - f[0]), np.linalg.norm(x + f[0])) <= merge
                   for f in kept)

    def consider(batch, dens):
        for x, density in zip(batch, dens, strict=True):
            # a candidate within `merge` of a verified motion would refine onto it: skip it
            if near_kept(x):
                continue
            x = _refine(space, verifier, x, refine_steps, min_support)
            if x is None or near_kept(x):
                continue
            support, strength, mask, region = _score(space, verifier, x)
            if strength >= min_support:
                kept.append((x, support, strength, float(density), mask, region))

    consider(np.asarray(candidates, np.float64), densities)
    powers = space.powers if isinstance(space, RotationSpace) else (
        lambda x: _translation_powers(space, x))
    closed = 0
    # two rounds: a root found in the first (60 degrees from 120) has powers of its own
    for _ in range(2 if close_group else 0):
        # the strongest few only: on a flat-faced solid dozens of weak near-identity motions
        # pass, and each would add up to 23 powers
        strongest = sorted(kept[closed:], key=lambda f: -f[2])[:MAX_CLOSED]
        closed = len(kept)
        if not strongest:
            break
        extra = np.concatenate([powers(f[0]) for f in strongest])
        # products of strong motions only: weak partial rotations about scattered centres (a
        # star's, support 0.1-0.2) compose into dozens more of them (20 -> 58 listed)
        strong = [f[0] for f in strongest if f[2] >= PRODUCT_SHARE * strongest[0][2]]
        if isinstance(space, RotationSpace) and len(strong) > 1:
            extra = np.concatenate([extra, space.products(strong)])
        if len(extra):
            consider(extra, motion_density(extra, votes, kernel_size))
    kept.sort(key=lambda f: (-f[2], -f[1], -f[3]))
    out = []
    for f in kept:
        if not any(_same_motion(space, verifier, f[0], o[0], merge) for o in out):
            out.append(f)
    return out


# --------------------------------------------------------------------------------------------
# the detector
# --------------------------------------------------------------------------------------------
#: Per-(kind, dimension) defaults of `detect_motions` (normalized units): the reflection
#: detector's kind of defaults, with k the space's near-identity radius.
MotionDefaults = DetectorDefaults


DEFAULTS = {
    ("translation", 2): MotionDefaults(kernel_size=0.025, k=0.1),
    ("translation", 3): MotionDefaults(kernel_size=0.05, k=0.1),
    ("rotation", 2): MotionDefaults(kernel_size=0.025, k=0.25),
    # 3D: the votes cover a 5-dimensional manifold, so thinly that at 0.05 nearly every vote is
    # its own mode (a hexagonal prism, 43k votes: 197 modes of 200 particles, the 6-fold axis
    # found for 1 seed in 3); verification's ICP refit restores the accuracy.
    ("rotation", 3): MotionDefaults(kernel_size=0.2, k=0.25),
}


def _check_normals(normals, points):
    try:
        arr = np.asarray(normals, np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"normals: expected an array of numbers, got {type(normals).__name__}"
                        ) from None
    if arr.shape != points.shape:
        raise ValueError(f"normals: expected shape {points.shape}, got {arr.shape}")
    length = np.linalg.norm(arr, axis=1)
    if not np.all(np.isfinite(arr)) or np.any(length == 0):
        raise ValueError("normals: expected finite non-zero vectors")
    return arr / length[:, None]


def detect_motions(
    points,
    kind,
    *,
    normals=None,
    oriented=None,
    kernel_size=None,
    k=None,
    n_steps=None,
    n_particles=200,
    n_pairs=50_000,
    engine="fast",
    seed=0,
    eps=None,
    min_support=0.1,
    max_center=1.5,
    close_group=True,
    record_every=None,
):
    """Detect rotational or translational symmetries of a point set (paper Section 5.2).

    The reflection detector's pipeline (`symlib.detect`) on `RotationSpace` or
    `TranslationSpace`: pair votes, annealed Langevin, DBSCAN on the premetric, verification on
    the shape (module docstring).

    Parameters
    ----------
    points : array, shape (n, d)
        d = 2 or 3, any position, scale and orientation (input units).
    kind : {"rotation", "translation"}
    normals : array, shape (n, d), optional
        Point normals (rotations only), e.g. from `symlib.shapes.mesh_points`. Default: PCA
        estimates from 10 neighbours (`pca_normals`), unoriented.
    oriented : bool, optional
        Whether `normals` are consistently oriented (default: True when given, False when
        estimated); unoriented normals vote twice per pair.
    kernel_size : float, optional
        Final noise level sigma_L, normalized units (default `DEFAULTS`: 0.025 in 2D, 0.05 in 3D).
    k : float, optional
        Near-identity radius, normalized units (default 0.1 for translations: shorter
        displacements cast no vote; 0.25 for rotations: rotations moving a point at distance 1
        from the centre by less than that, i.e. below 14.4 degrees, cast no vote).
    n_steps : int, optional
        Total Langevin steps (default 80: two levels of 30 and 20 refinement steps).
    n_particles : int
    n_pairs : int
        Point pairs sampled for votes (rotations with unoriented normals vote twice per pair).
    engine : {"fast", "exact"}
    seed : int
        Seeds the pair sampling, the initialization and the Langevin noise.
    eps : float, optional
        Support tolerance, normalized units (default `symlib.support.default_eps`).
    min_support : float
        Drop symmetries whose largest connected supported region holds less than this share.
    max_center : float
        Rotations only: votes with a centre or axis farther than this from the centre of mass
        are dropped, normalized units.
    close_group : bool
        Also verify the powers of every verified symmetry (R^2, R^3, ...; 2t, 3t, ...).
    record_every : int, optional
        Record the particles every this many steps into `Detection.trajectory`.

    Returns
    -------
    Detection
        ``symmetries`` strongest first, in input coordinates (`Symmetry.center`, `angle`, `axis`
        for rotations, `vector` for translations); ``votes``, ``particles``, ``trajectory`` in
        the space's normalized coordinates; ``params`` with every setting and timings.
    """
    points = validate_points(points, "points", min_points=3)
    dim = points.shape[1]
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {ENGINES}, got {engine!r}")
    dflt = DEFAULTS[(kind, dim)]
    kernel_size = dflt.kernel_size if kernel_size is None else _positive(kernel_size, "kernel_size")
    k = dflt.k if k is None else _positive(k, "k")
    if n_steps is not None:
        _positive_int(n_steps, "n_steps")
    n_particles = _positive_int(n_particles, "n_particles")
    n_pairs = _positive_int(n_pairs, "n_pairs")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an int, got {type(seed).__name__}")
    if eps is not None:
        eps = _positive(eps, "eps")
    if isinstance(min_support, bool) or not isinstance(min_support, (int, float, np.number)):
        raise TypeError(f"min_support: expected a number, got {type(min_support).__name__}")
    if not (0 <= min_support <= 1):
        raise ValueError(f"min_support: expected a share in [0, 1], got {min_support!r}")
    max_center = _positive(max_center, "max_center")
    if oriented is not None and not isinstance(oriented, (bool, np.bool_)):
        raise TypeError(f"oriented: expected a bool, got {type(oriented).__name__}")
    if normals is not None:
        if kind != "rotation":
            raise ValueError("normals: only rotations use normals")
        normals = _check_normals(normals, points)
    if record_every is not None:
        _positive_int(record_every, "record_every")
    schedule = dflt.schedule(kernel_size, n_steps)
    space = (RotationSpace(dim, k, max_center=max_center) if kind == "rotation"
             else TranslationSpace(dim, k))

    timings = {}
    t0 = time.perf_counter()
    normalized, normalization = normalize(points)
    if kind == "rotation":
        if normals is None:
            normals, oriented = pca_normals(normalized), False
        oriented = True if oriented is None else bool(oriented)
        votes, pairs = space.pair_votes(normalized, normals, n_pairs, int(seed), oriented)
    else:
        votes, pairs = space.pair_votes(normalized, n_pairs, int(seed))
    timings["votes"] = time.perf_counter() - t0

    params = {
        "kind": kind, "dim": dim, "kernel_size": kernel_size, "k": k,
        "sigmas": list(schedule.sigmas), "steps_per_level": schedule.steps_per_level,
        "n_refine": schedule.n_refine, "n_steps": schedule.n_steps,
        "step_size": schedule.step_size, "noise": schedule.noise, "n_particles": n_particles,
        "n_pairs": n_pairs, "n_votes": len(votes), "engine": engine, "seed": int(seed),
        "min_support": float(min_support), "oriented": oriented,
        "max_center": max_center if kind == "rotation" else None, "close_group": close_group,
    }
    if len(votes) == 0:
        params.update(eps=eps, n_modes=0, timings=timings)
        return Detection(symmetries=(), points=points, votes=votes, params=params,
                         normalization=normalization)

    rng = np.random.default_rng(seed)
    init = votes[rng.choice(len(votes), size=n_particles, replace=len(votes) < n_particles)]
    t0 = time.perf_counter()
    run = annealed_langevin(space, votes, init, schedule, jax.random.PRNGKey(seed), engine=engine,
                            record_every=record_every)
    timings["langevin"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    centres, _ = extract_motions(space, run.particles, schedule.sigmas[-1])
    densities = motion_density(centres, votes, schedule.sigmas[-1])
    eps = default_eps(normalized) if eps is None else eps
    found = verify_motions(space, normalized, centres, densities, votes, schedule.sigmas[-1], eps,
                           min_support, close_group=close_group)
    timings["extract"] = time.perf_counter() - t0
    params.update(eps=float(eps), n_modes=len(centres), timings=timings,
                  engine_stats=run.stats)
    return Detection(
        symmetries=tuple(_to_symmetry(space, normalization, f) for f in found),
        points=points,
        votes=votes,
        particles=run.particles,
        trajectory=run.trajectory,
        params=params,
        normalization=normalization,
    )


def _to_symmetry(space, normalization, found):
    """A `Symmetry` in input coordinates from a verified motion in normalized units."""
    x, support, strength, density, mask, region = found
    common = dict(normal=None, offset=float("nan"), support=support, strength=strength,
                  density=density, support_mask=mask, region_mask=region)
    if isinstance(space, TranslationSpace):
        vector = space.to_vector(x) * normalization.scale
        return Symmetry(kind="translation", vector=vector, **common)
    angle, center, axis = space.to_motion(x)
    center = normalization.to_input(center[None])[0]
    return Symmetry(kind="rotation", angle=float(angle), center=center, axis=axis, **common)
