"""The transformation spaces of rotations and translations (paper Section 5.2).

The paper claims that the detector extends to any symmetry type with a representative, bounded
transformation space, and that only the space changes. `symlib.pipeline.detect` shows it: with
``kind="rotation"`` or ``"translation"`` it runs the pair sampler, the Langevin engine and DBSCAN
on the premetric on one of the spaces below; only the embedding of a vote, its premetric and the
motion-specific steps of verification (`symlib.motion_support`) are new.

Both spaces below are flat: a vote is a point x of R^D, the premetric is the antipodal chord

    d(x, y) = min(|x - y|, |x + y|),

x and -x stand for the same motion, and ``walk`` moves in a straight line (then, for rotations,
retracts onto the embedded manifold). The fast engine's lower bound (`symlib.engine._antipodal`)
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
Refinement on the shape, scoring and group completion (powers, roots and products of verified
motions) are in `symlib.motion_support`; each space provides the pieces that differ (`rigid`,
`rigid_variants`, `refit`, `powers`, `products`, `to_symmetry`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial.transform import Rotation as _ScipyRotation

from symlib.space import DEGENERATE_TOL, _sample_pairs
from symlib.symmetry import Symmetry, rotation_matrix
from symlib.validation import check_dim, check_positive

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
        object.__setattr__(self, "dim", check_dim(self.dim))
        object.__setattr__(self, "k", check_positive(self.k, "k"))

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

    def rigid(self, x):
        """``(R (dim, dim), t (dim,))`` with the translation y = R x + t: R = I, t = x."""
        return np.eye(self.dim), np.asarray(x, np.float64)

    def rigid_variants(self, x):
        """The motions `x` stands for: the translation by x and its inverse, by -x.

        A translation's support is measured both ways (each point's image under one lands on
        the shape where the other's does not).
        """
        rot, shift = self.rigid(x)
        return [(rot, shift), (rot, -shift)]

    def refit(self, src, dst, x):
        """The translation fitted to matches dst ~ src + t: the mean displacement."""
        return np.mean(dst - src, axis=0)

    def powers(self, x):
        """The multiples 2x, 3x, ... that stay within the normalized box, shape (m, dim)."""
        out = []
        for power in range(2, 100):
            if np.max(np.abs(power * np.asarray(x))) > 2.0:  # longer than the normalized box
                break
            out.append(power * np.asarray(x, np.float64))
        return np.reshape(out, (-1, self.dim))

    def products(self, xs):
        """None: compositions of translations are sums of their multiples, shape (0, dim)."""
        return np.zeros((0, self.dim))

    def to_symmetry(self, x, normalization, **measures):
        """The `Symmetry` of the translation `x` (normalized units) in input coordinates."""
        vector = self.to_vector(x) * normalization.scale
        return Symmetry(kind="translation", normal=None, offset=float("nan"), vector=vector,
                        **measures)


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
        object.__setattr__(self, "dim", check_dim(self.dim))
        for name in ("k", "lever", "max_center"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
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

    def rigid_variants(self, x):
        """The motions `x` stands for, as ``[(R, t)]``: one (x and -x give the same rotation)."""
        return [self.rigid(x)]

    def refit(self, src, dst, x):
        """The rotation fitted to matches dst ~ R src + t (Kabsch), or None near the identity.

        Refinement polishes a mode; an ICP step that slides to within the near-identity angle
        is rejected, and the caller keeps the mode.
        """
        new = self.from_rigid(*kabsch(src, dst))
        if abs(math.sin(self.to_motion(new)[0] / 2)) < math.sin(self.min_angle / 2):
            return None
        return new

    def to_symmetry(self, x, normalization, **measures):
        """The `Symmetry` of the rotation `x` (normalized units) in input coordinates."""
        angle, center, axis = self.to_motion(x)
        center = normalization.to_input(center[None])[0]
        return Symmetry(kind="rotation", normal=None, offset=float("nan"), angle=float(angle),
                        center=center, axis=axis, **measures)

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


def kabsch(src, dst):
    """Least-squares rigid motion (R, t) with dst ~ R src + t (proper rotations only)."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - ms).T @ (dst - md))
    fix = np.eye(src.shape[1])
    fix[-1, -1] = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rot = vt.T @ fix @ u.T
    return rot, md - rot @ ms
