"""Transformation spaces: where the votes live and the Langevin particles walk.

The reflection space (paper Section 3.2, eq. sym_emb) maps the plane {y : n . y = l} to

    T = n (sign(l) k + l),       |T| = k + |l| >= k,

so every plane is a point outside the open ball of radius `k` (the "invalid region"), and a plane
through the origin (l = 0) is a point of the sphere |T| = k. On that sphere T and -T are the same
plane: the space is the closed exterior of the ball with antipodal points of the sphere glued (the
"seam"). Lengths here are in the units of the embedding, i.e. normalized shape units when the
votes come from a normalized shape (Section 4.5).

Premetric (Section 3.3)
-----------------------
    d(x, y) = min( min_{|z| = k} |x - z| + |y + z| ,  d_out(x, y) )

* ``d_out`` ("outside term") is the length of the shortest path from x to y that stays outside the
  open ball: the straight segment if it clears the ball, else tangent + arc + tangent. It is
  computed in closed form in the plane through the origin, x and y (any dimension).
* The "through term" is a path that reaches the seam at z, continues from the glued point -z and
  goes on to y. Writing y' = -y, it is min_z |x - z| + |y' - z|. If the segment x -> y' meets the
  ball, a point of it lies on the sphere and the minimum is |x + y|; otherwise it is Alhazen's
  reflection problem on the circle through x and y' (the minimiser lies in their plane, on the
  short arc between them). With t = tan(theta / 2) for the angle of z, the reflection law is a
  quartic in t with a unique root on the bracket where both legs see z; three safeguarded Newton
  steps from a small-angle start reach float32 precision (float64 error < 1e-11 after three
  steps on 200,000 random pairs, near-sphere points included). The gradient follows from the
  envelope theorem: (x - z*) / |x - z*|, the direction of the leg z* -> x. On the sphere (planes
  through the origin, onto which float32 rounds many votes) z* = x and that leg has no
  direction; the gradient there is its limit from outside, which the reflection law gives: the
  direction of the other leg, y' -> z*, mirrored in the tangent plane at z*. In float32 against
  float64, on 12,000 pairs of normal points with k = 0.5 (12% of them inside the ball in 2D, 3%
  in 3D, hence on the sphere), four steps leave no gradient error above 1e-5 in 2D or 3D (at
  most 5e-6 and 7e-6), three steps 16 pairs in 2D and 11 in 3D (at most 1e-3).

`through` selects the through term:

``"paper"`` (default)
    The formula above. As written it lets a leg cross the invalid ball: when the segment x -> -y
    passes through the ball, the value |x + y| is the length of a path that is partly inside it.
``"valid"``
    Both legs stay outside: min_z d_out(x, z) + d_out(-z, y). Because the ball is symmetric,
    d_out(-z, y) = d_out(z, -y), so this equals the Alhazen minimum where the segment x -> -y clears
    the ball and d_out(x, -y) (tangent + arc + tangent) where it does not. Hence
    ``valid >= paper`` everywhere, with equality wherever the segment x -> -y clears the ball.
    Measured on pairs of votes of random point pairs of [-1, 1]^d (``benchmarks/bench_space.py``):
    d differs for 2.1% of pairs in 2D (k = 0.3, by up to 0.04) and 8.3% in 3D (k = 0.5, up to
    0.08); for pairs uniform in the box |x_i| <= k + 1, under 0.1%.
``"fixed"``
    The authors' shortcut, a fixed z = k x / |x| (the radial projection of x): an over-estimate of
    the paper's minimum, kept so that the course can measure the difference. On the same vote
    pairs it over-estimates d for 48% of pairs in 2D (median 0.038, max 0.13) and 50% in 3D
    (median 0.067, max 0.19); among the pairs that matter to the kernel (d < 3 kernel sizes:
    0.075 in 2D, 0.24 in 3D) for 7% in 2D and 25% in 3D.

Useful facts (checked in ``tests/test_space.py``):

* ``d(x, y) >= min(|x - y|, |x + y|)`` (:func:`lower_bound`): any path is at least as long as the
  straight segment, and |x - z| + |y + z| >= |x + y| by the triangle inequality.
* d(x, x) = 0, d(x, y) = d(y, x), and d(z, -z) = 0 for z on the sphere (the same plane).

Invalid inputs (|x| < k, which no plane maps to) are first projected radially onto the sphere
(x = 0 goes to k e_0); values and gradients are those at the projected point, never NaN.

Walking (Algorithm 3)
---------------------
``walk(x, v, k)`` moves x along the straight segment x + s v. If the segment enters the ball, it
stops at the first point Y of the sphere (|Y| = k, unit normal m = Y / k) and the rest of the
move, r = (1 - s) v, continues from the glued point -Y as

    r' = 2 (r . m) m - r,

that is, the tangential component of r flips and the radial one is kept. Why: a plane (m, l) that
moves through the origin keeps its normal rotating and its offset decreasing; with x = (k + l) m
before and x = -(k - l) m after the crossing, dx/ds = l' m + k m' turns into l' m - k m'. Since
r . m < 0 at the entry, the radial part points out of the ball at -Y, so the continuation is a
straight line that never re-enters: one crossing handles any step length, any k, and moves that
would pass through the ball and out of the other side. The path x -> Y, -Y -> target obeys the
reflection law at Y, so it is the minimiser of the through term and
``d(x, walk(x, v)) = |v|`` (as long as the through term is the shorter one).

Interface
---------
Every space (this module's :class:`ReflectionSpace` and :class:`EuclideanSpace`; rotation and
translation spaces later) follows :class:`TransformationSpace`: ``embed``, ``pair_votes``,
``geodesic``, ``grad_geodesic``, ``geodesic_and_grad``, ``walk``, batched over leading axes. The
module-level functions (``geodesic_and_grad(x, y, k, through)`` ...) are pure and jitted with `k`
as a traced argument; the methods are validating wrappers around them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import jax
import jax.numpy as jnp
import numpy as np

THROUGH_MODES = ("paper", "valid", "fixed")
"""Accepted values of the `through` argument (see the module docstring)."""

DEGENERATE_TOL = 1e-6
"""Pairs with |p - q| below this (normalized shape units) cast no vote."""

N_NEWTON = 4
"""Newton steps for the Alhazen problem (the through term); enough for float32 values and
gradients (see `_alhazen`)."""

_T_MAX = 1e6  # cap on tan(theta / 2): keeps the masked branch finite, only matters for |x| > 1e6 k


# --------------------------------------------------------------------------------------------------
# small NaN-free helpers (double-where: the unsafe branch never sees a value that makes a NaN, so
# neither the value nor its autodiff gradient is NaN)


def _as_float(a):
    a = jnp.asarray(a)
    if not jnp.issubdtype(a.dtype, jnp.floating):
        a = a.astype(jnp.float32)
    return a


def _dot(a, b):
    return jnp.sum(a * b, axis=-1)


def _tiny(dtype):
    return jnp.finfo(dtype).tiny * 1e4


def _safe_sqrt(a):
    pos = a > _tiny(a.dtype)
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, a, 1.0)), 0.0)


def _safe_norm(a):
    return _safe_sqrt(_dot(a, a))


def _safe_div(a, b):
    """Return a / b, and 0 where b is (almost) zero."""
    ok = b > _tiny(b.dtype)
    return jnp.where(ok, a / jnp.where(ok, b, 1.0), 0.0)


def _unit_or(a, n, fallback):
    """Return a / n (n = |a|, shape (...,)), or `fallback` where n is zero."""
    ok = n > _tiny(n.dtype)
    return jnp.where(ok[..., None], a / jnp.where(ok, n, 1.0)[..., None], fallback)


def _basis(dim, i, dtype):
    return jnp.zeros((dim,), dtype).at[i].set(1.0)


def _polar(x, k):
    """Return the unit direction of x and its radius clamped to >= k (radial projection)."""
    r = _safe_norm(x)
    u = _unit_or(x, r, _basis(x.shape[-1], 0, x.dtype))
    return u, jnp.maximum(r, k)


def _atan2(y, x):
    """Return arctan2(y, x) to about 3e-7 rad: XLA's CPU arctan2 costs ~30 times more.

    Octant reduction to |a| <= tan(pi / 8) and the Cephes single-precision arctan polynomial;
    branch-free, so it differentiates everywhere except at y = x = 0.
    """
    ax, ay = jnp.abs(x), jnp.abs(y)
    big, small = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    a = small / jnp.where(big > 0, big, 1.0)
    reduced = a > 0.41421356237309503
    a = jnp.where(reduced, (a - 1.0) / (a + 1.0), a)
    z = a * a
    p = ((((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z
          - 3.33329491539e-1) * z * a + a)
    p = jnp.where(reduced, p + math.pi / 4, p)
    p = jnp.where(ay > ax, math.pi / 2 - p, p)
    p = jnp.where(x < 0, math.pi - p, p)
    return jnp.where(y < 0, -p, p)


# --------------------------------------------------------------------------------------------------
# embedding (eq. sym_emb)


@functools.partial(jax.jit, static_argnames=("tol",))
def embed(p, q, k, tol=DEGENERATE_TOL):
    """Embed the plane that reflects p onto q (paper eq. sym_emb).

    Parameters
    ----------
    p, q : array, shape (..., d)
        Point pairs (normalized shape units), broadcast against each other.
    k : float
        Radius of the invalid region.
    tol : float
        Pairs with |p - q| < tol are degenerate (no plane); they map to k e_0 so that nothing is
        NaN. :meth:`ReflectionSpace.pair_votes` drops them.

    Returns
    -------
    array, shape (..., d)
        T = n (sign(l) k + l) with n = (p - q)/|p - q|, l = (p + q)/2 . n and sign(0) = +1, so
        |T| = k + |l|.
    """
    p, q = _as_float(p), _as_float(q)
    diff = p - q
    dist = _safe_norm(diff)
    ok = dist >= tol
    n = _unit_or(diff, jnp.where(ok, dist, 0.0), _basis(p.shape[-1], 0, p.dtype))
    offset = jnp.where(ok, _dot(0.5 * (p + q), n), 0.0)  # l
    scale = jnp.where(offset >= 0, k, -k) + offset
    return n * scale[..., None]


@jax.jit
def to_plane(x, k):
    """Return the plane a point of the reflection space stands for (inverse of :func:`embed`).

    Parameters
    ----------
    x : array, shape (..., d)
        Points of the space (|x| >= k; points inside the ball are projected radially first).
    k : float
        Radius of the invalid region.

    Returns
    -------
    normals : array, shape (..., d)
        Unit normals x / |x|.
    offsets : array, shape (...,)
        |x| - k >= 0, in the units of x; the plane is {y : normal . y = offset}.
    """
    x = _as_float(x)
    u, r = _polar(x, k)
    return u, r - k


# --------------------------------------------------------------------------------------------------
# premetric (Section 3.3, Algorithm 2)


def _alhazen(r1, r2, k, tau1, tau2, big_t, n_newton):
    """Minimise |x - z| + |y' - z| over the short arc (x = r1 u, y' at angle gamma from x).

    ``big_t`` is T = tan(gamma / 2) (clipped to a finite value).

    theta is the angle of z from x towards y', represented by t = tan(theta / 2). The stationarity
    condition is the reflection law, equal incidence angles psi at z, and with
    tan psi_1 = 2 r1 t / (h1 - (r1 + k) t^2) (h = r - k) and t_phi = tan((gamma - theta) / 2) =
    (T - t) / (1 + T t), T = tan(gamma / 2), clearing the (positive) denominators gives Alhazen's
    quartic p(t) = 0, solved by Newton with no transcendental and no square root per step. The
    root is unique on the bracket where both legs see z (t < tau1 = tan(alpha1 / 2) and
    t_phi < tau2), p < 0 below it and p > 0 above; every step is clipped into that bracket.

    The bracket is not shrunk as the iterates go (that took three fusions of the quartic per step
    on the CPU, one for each of t, lo and hi, and its bisection fallback could throw a converged
    root away); one step then costs one pass, so `N_NEWTON` = 4 clipped steps cost less than 3
    bracketed ones did and are far more accurate. Measured on 400,000 random pairs per dimension
    (half of them within 10^-7..1 of the sphere, a quarter with y near -x) against 60 steps, with
    the radial part of x - z computed as r1 - k cos(theta): the gradient's largest error fell
    from 1.3e-3 (3 bracketed steps) to 1.1e-5 in 2D and from 1.1e-3 to 2.5e-5 in 3D, the value's
    stayed at 2-5e-7; the fast engine's field on the 3D table took about 7% less time. Against
    float64 (pairs of that kind, in float32), that gradient erred by more than 1e-5 at 3.5% of
    pairs in 2D and 3D; with the radial part free of cancellation (below), at 0.12% in 2D and
    0.03% in 3D (at most 1e-4 in 3D; in 2D up to 1e-2 where y is within 2e-3 rad of -x,
    float32's limit for the frame, see `field_terms_polar`).

    Returns the value and its gradient in x as coefficients of u and w, each shape (...,); the
    gradient is the unit vector (x - z) / |x - z| at the optimal z, and its limit from outside
    where x is on the sphere.
    """
    h1, h2 = r1 - k, r2 - k
    # start: split gamma in the ratio (h1/r1) : (h2/r2), the root of the reflection law with small
    # incidence angles (tan psi ~ r theta / h; near the sphere, the ratio of the heights), and
    # tan(ratio * gamma / 2) ~ ratio T / (1 + (1 - ratio)(sqrt(1 + T^2) - 1)), exact at
    # ratio = 0, 1/2, 1
    w1, w2 = h1 * r2, h2 * r1
    ratio = _safe_div(w1, w1 + w2) + jnp.where(w1 + w2 > _tiny(w1.dtype), 0.0, 0.5)
    t = ratio * big_t / (1.0 + (1.0 - ratio) * (jnp.sqrt(1.0 + big_t * big_t) - 1.0))
    lo = jnp.maximum(0.0, (big_t - tau2) / (1.0 + big_t * tau2))
    hi = jnp.minimum(big_t, tau1)
    t = jnp.clip(t, lo, hi)
    c1, c2 = r1 + k, r2 + k

    def newton(_, t):
        dd = 1.0 + big_t * t
        nn = big_t - t
        e1 = h1 - c1 * t * t
        e2 = h2 * dd * dd - c2 * nn * nn
        p = r1 * t * e2 - r2 * nn * dd * e1
        dp = (r1 * e2 + r1 * t * (2.0 * h2 * big_t * dd + 2.0 * c2 * nn)
              - r2 * (e1 * (big_t * nn - dd) - 2.0 * c1 * t * nn * dd))
        good = dp > 0
        return jnp.clip(jnp.where(good, t - p / jnp.where(good, dp, 1.0), t), lo, hi)

    # a loop, not unrolled: its state is materialized, so XLA does not re-evaluate the Newton
    # chain inside every fusion that uses the root (the gradient's and the value's)
    t = jax.lax.fori_loop(0, n_newton, newton, t)

    tt = t * t
    inv_tt = 1.0 / (1.0 + tt)
    s = 2.0 * t * inv_tt  # sin(theta)
    t_phi = jnp.maximum(big_t - t, 0.0) / (1.0 + big_t * t)  # tan((gamma - theta) / 2)
    pp = t_phi * t_phi
    inv_pp = 1.0 / (1.0 + pp)
    # |x - z|^2 = h1^2 + 4 r1 k sin^2(theta / 2), free of the cancellation in 1 - cos(theta)
    a = _safe_sqrt(h1 * h1 + 4.0 * r1 * k * tt * inv_tt)
    b = _safe_sqrt(h2 * h2 + 4.0 * r2 * k * pp * inv_pp)  # |y' - z|
    # envelope theorem: the gradient in x at the optimal z = k (cos(theta) u - s w) is
    # (x - z) / |x - z|, x - z = (h1 + 2 k sin^2(theta / 2)) u + k s w (r1 - k cos(theta) would
    # cancel near the sphere, and an error of one ulp of k in it turns into k / |x - z| ulps of
    # the direction). On the sphere z = x and that leg has no direction; its limit from outside
    # is, by the reflection law, the direction of the other leg, y' -> z, mirrored in the tangent
    # plane at z = k u (theta = 0): (r2 cos(gamma) - k, r2 sin(gamma)) / |y' - z| in the frame
    off = a > _tiny(a.dtype)
    inv_leg = _safe_div(1.0, jnp.where(off, a, b))
    grad_u = jnp.where(off, h1 + 2.0 * k * tt * inv_tt, (h2 - c2 * pp) * inv_pp) * inv_leg
    grad_w = jnp.where(off, k * s, 2.0 * r2 * t_phi * inv_pp) * inv_leg
    return a + b, grad_u, grad_w


def _components(comps, k):
    """Unit-direction components and the radius clamped to >= k of points given by coordinates.

    Everything below works on lists of (...,) arrays rather than on (..., d) arrays: with no
    reductions over a trailing axis, XLA fuses the whole premetric into a few loops.
    """
    r = _safe_sqrt(sum(c * c for c in comps))
    ok = r > _tiny(r.dtype)
    inv = jnp.where(ok, 1.0 / jnp.where(ok, r, 1.0), 0.0)
    unit = [c * inv for c in comps]
    unit[0] = jnp.where(ok, unit[0], 1.0)  # the origin goes to k e_0
    return unit, jnp.maximum(r, k)


def _polar_parts(comps, k):
    """What the premetric needs of one point: ``(unit, r, 1 / r, t, tau)``.

    unit: the direction's components (a list), r = max(|x|, k), t = sqrt(r^2 - k^2) (the tangent
    length to the sphere) and tau = tan(alpha / 2) = sqrt((r - k) / (r + k)), alpha = arccos(k / r).
    Computed once per point, so that a pass over pairs does no per-point square roots.
    """
    unit, r = _components(comps, k)
    # (r - k)(r + k), not r^2 - k^2: exactly 0 on the sphere, where an FMA-contracted
    # r * r - k * k leaves ~1e-9 and its square root 3e-5 (a gradient error of 1e-4 for a point
    # projected onto the sphere)
    return unit, r, 1.0 / r, _safe_sqrt((r - k) * (r + k)), _safe_sqrt((r - k) / (r + k))


def _premetric(x, y, k, through, n_newton):
    """Both terms of the premetric and their gradients in x.

    Everything happens in the plane through the origin, x and y, with the orthonormal frame
    u = x / |x| and w (the direction of y's component perpendicular to u). Gradients are returned
    as coefficients (c_u, c_w) of that frame, together with the frame.
    """
    x, y = _as_float(x), _as_float(y)
    dtype = jnp.result_type(x, y)
    x, y = x.astype(dtype), y.astype(dtype)
    return _premetric_parts([x[..., i] for i in range(x.shape[-1])],
                            [y[..., i] for i in range(y.shape[-1])], k, through, n_newton)


def _premetric_parts(xc, yc, k, through, n_newton):
    """`_premetric` of points given as lists of coordinate arrays (same dtype, broadcastable)."""
    k = jnp.asarray(k, xc[0].dtype)
    return _premetric_polar(_polar_parts(xc, k), _polar_parts(yc, k), k, through, n_newton)


def _premetric_polar(px, py, k, through, n_newton):
    """`_premetric` of points given by their `_polar_parts`."""
    return _premetric_polar_frame(px, py, k, through, n_newton)[0]


def _premetric_polar_frame(px, py, k, through, n_newton):
    """`_premetric_polar`, and the frame's ``(cos_g, resolved, w_inv)``.

    gamma is the angle between x and y; where ``resolved`` (sin_g > 1e-6), w = (u_y - cos_g u)
    w_inv with w_inv = 1 / sin_g, and elsewhere w is a fixed unit vector perpendicular to u.
    """
    if through not in THROUGH_MODES:
        raise ValueError(f"through: expected one of {THROUGH_MODES}, got {through!r}")
    k = jnp.asarray(k, px[1].dtype)
    u, r1, inv1, t1, tau1 = px
    uy, r2, inv2, t2, tau2 = py
    # gamma = angle(x, y) from |u + u_y|^2 = 4 cos^2(gamma / 2) and |u - u_y|^2 =
    # 4 sin^2(gamma / 2): its cosine, sine and both half-angle tangents, free of cancellation
    # at gamma = 0 and at gamma = pi alike
    sum2 = sum((a + b) * (a + b) for a, b in zip(u, uy, strict=True))
    diff2 = sum((a - b) * (a - b) for a, b in zip(u, uy, strict=True))
    cos_g = 0.25 * (sum2 - diff2)
    sin_g = 0.5 * _safe_sqrt(sum2 * diff2)
    across = r2 * sin_g  # y = r2 cos_g u + across w
    # below float32 resolution the perpendicular direction is noise: use any perpendicular of u
    # (Gram-Schmidt on e_0, or on e_1 when u is close to e_0)
    use_e0 = jnp.abs(u[0]) < 0.9
    e_dot_u = jnp.where(use_e0, u[0], u[1])
    fallback = [-e_dot_u * c for c in u]
    fallback[0] = fallback[0] + jnp.where(use_e0, 1.0, 0.0)
    fallback[1] = fallback[1] + jnp.where(use_e0, 0.0, 1.0)
    f_inv = 1.0 / jnp.sqrt(1.0 - e_dot_u * e_dot_u)  # |e . u| < 0.9 by the choice of e
    fallback = [f * f_inv for f in fallback]
    resolved = sin_g > 1e-6
    w_inv = 1.0 / jnp.where(resolved, sin_g, 1.0)
    w = [jnp.where(resolved, (b - cos_g * a) * w_inv, f)
         for a, b, f in zip(u, uy, fallback, strict=True)]
    dr = r1 - r2

    # alpha12 = arccos(k/r1) + arccos(k/r2), the angle of the two tangent points, never needed
    # itself: its cosine and sine are rational in r, t, and every comparison of angles in [0, pi]
    # becomes one of cosines
    inv_rr = inv1 * inv2
    cos_a, sin_a = (k * k - t1 * t2) * inv_rr, k * (t1 + t2) * inv_rr

    # outside term: straight if the segment clears the ball (gamma <= alpha12), else
    # tangent + arc + tangent with the arc angle gamma - alpha12 from the difference identities.
    # In the frame, x - y = du u - across w, du = r1 - r2 cos_g, and
    # |x - y|^2 = (r1 - r2)^2 + r1 r2 |u - u_y|^2
    du = dr + 0.5 * r2 * diff2
    dist = _safe_sqrt(dr * dr + r1 * r2 * diff2)
    # below float32 resolution of |x|, du and across are rounding noise (that XLA may round
    # differently in the fusions that use them): the points coincide, d = 0 and grad = 0
    dist = jnp.where(dist > 1e-6 * r1, dist, 0.0)
    clear = cos_g >= cos_a
    arc = _atan2(sin_g * cos_a - cos_g * sin_a, cos_g * cos_a + sin_g * sin_a)
    d_out = jnp.where(clear, dist, t1 + t2 + k * arc)
    inv_dist = _safe_div(1.0, dist)
    radial, tangential = t1 * inv1, k * inv1
    out_u = jnp.where(clear, du * inv_dist, radial)
    out_w = jnp.where(clear, -across * inv_dist, -tangential)

    if through == "fixed":
        # z = k u: |x - z| = r1 - k; y + z = (r2 cos_g + k) u + across w, differentiated
        # through u
        su = r2 * cos_g + k
        ns = _safe_sqrt(su * su + across * across)
        d_thr = (r1 - k) + ns
        thr_u, thr_w = jnp.ones_like(ns), tangential * across * _safe_div(1.0, ns)
    else:
        # gamma' = pi - gamma = angle(x, -y); the segment x -> -y meets the ball iff
        # gamma' >= alpha12
        meets = -cos_g <= cos_a
        # tan(gamma' / 2) = cot(gamma / 2); only the masked branch (gamma' > alpha12) nears the cap
        big_t = jnp.where(diff2 > 0, _safe_sqrt(sum2 / jnp.where(diff2 > 0, diff2, 1.0)), _T_MAX)
        d_alh, alh_u, alh_w = _alhazen(r1, r2, k, tau1, tau2, jnp.minimum(big_t, _T_MAX),
                                       n_newton)
        if through == "paper":  # |x + y|: x + y = (r1 + r2 cos_g) u + across w
            su = dr + 0.5 * r2 * sum2
            ns = _safe_sqrt(dr * dr + r1 * r2 * sum2)
            inv = _safe_div(1.0, ns)
            d_meet, meet_u, meet_w = ns, su * inv, across * inv
        else:  # "valid": d_out(x, -y), tangent + arc + tangent around the ball
            arc_p = _atan2(sin_g * cos_a + cos_g * sin_a, sin_g * sin_a - cos_g * cos_a)
            d_meet, meet_u, meet_w = t1 + t2 + k * arc_p, radial, tangential
        d_thr = jnp.where(meets, d_meet, d_alh)
        thr_u = jnp.where(meets, meet_u, alh_u)
        thr_w = jnp.where(meets, meet_w, alh_w)
    terms = (d_out, (out_u, out_w), d_thr, (thr_u, thr_w), u, w)
    return terms, (cos_g, resolved, w_inv)


def _assemble(coef, u, w):
    """Return the vector c_u u + c_w w, shape (..., d)."""
    cu, cw = coef
    return jnp.stack([cu * a + cw * b for a, b in zip(u, w, strict=True)], axis=-1)


@jax.jit
def outside_distance(x, y, k):
    """Length of the shortest path from x to y that stays outside the open ball |z| < k.

    Parameters
    ----------
    x, y : array, shape (..., d)
        Points of the reflection space (normalized shape units), broadcast against each other.
    k : float
        Radius of the invalid region.

    Returns
    -------
    array, shape (...,)
        |x - y| if that segment clears the ball, else sqrt(|x|^2 - k^2) + sqrt(|y|^2 - k^2)
        + k (angle(x, y) - arccos(k/|x|) - arccos(k/|y|)).
    """
    return _premetric(x, y, k, "paper", 0)[0]


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def through_distance(x, y, k, through="paper", n_newton=N_NEWTON):
    """Return the through-the-origin term of the premetric (Section 3.3), shape (...,).

    Parameters
    ----------
    x, y : array, shape (..., d)
        Points of the reflection space (normalized shape units), broadcast against each other.
    k : float
        Radius of the invalid region.
    through : {"paper", "valid", "fixed"}
        ``"paper"``: min_{|z|=k} |x - z| + |y + z|; ``"valid"``: min_z d_out(x, z) + d_out(-z, y);
        ``"fixed"``: |x - z| + |y + z| at z = k x/|x| (see the module docstring).
    n_newton : int
        Newton steps for the Alhazen problem.
    """
    return _premetric(x, y, k, through, n_newton)[2]


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def geodesic_and_grad(x, y, k, through="paper", n_newton=N_NEWTON):
    """Premetric d(x, y) and its gradient in x, in one fused closed-form pass (the hot path).

    Branch-free (``jnp.where``) and NaN-free in value and gradient. Per pair: one arctangent (a
    polynomial, for the arc; two with ``through="valid"``), seven square roots (three of them in
    the Alhazen problem) and `N_NEWTON` Newton steps of rational arithmetic; per-particle and
    per-vote intermediates (`polar_parts`) are computed at their own (un-broadcast) shapes.

    Parameters
    ----------
    x : array, shape (..., d)
        Particles, e.g. shape (p, 1, d).
    y : array, shape (..., d)
        Votes, e.g. shape (1, m, d); broadcast against `x`.
    k : float
        Radius of the invalid region (normalized shape units).
    through : {"paper", "valid", "fixed"}
        Which through term (module docstring).
    n_newton : int
        Newton steps for the Alhazen problem (4 reach float32 precision in value and gradient).

    Returns
    -------
    d : array, shape (...,)
        d(x, y) = min(through term, outside term), normalized shape units.
    grad_x : array, shape (..., d)
        Its gradient in x (a unit vector away from x = y; 0 at x = y). Where the two terms tie, or
        at the other non-smooth points (x antipodal to y, ...), it is one of the one-sided
        gradients; for x on the sphere, the limit from outside.
    """
    d, grad = _pick_term(_premetric(x, y, k, through, n_newton), "min")
    return d, jnp.stack(grad, axis=-1)


PARTS_TERMS = ("min", "outside", "through")
"""Accepted values of `geodesic_and_grad_parts`' `term`."""


@functools.partial(jax.jit, static_argnames=("through", "n_newton", "term"))
def geodesic_and_grad_parts(xs, ys, k, through="paper", n_newton=N_NEWTON, term="min"):
    """:func:`geodesic_and_grad` of points given by coordinates: the fast engine's hot path.

    Parameters
    ----------
    xs, ys : sequence of d arrays, broadcast against each other
        The coordinates of x and of y, e.g. d arrays of shape (c, 1) and d of shape (c, b).
    k, through, n_newton
        As in :func:`geodesic_and_grad`.
    term : {"min", "outside", "through"}
        The premetric (the smaller term), or one term alone with its gradient (the other term's
        arithmetic is then never evaluated: XLA drops it). The fast engine asks for one term
        where the other is known to exceed its cutoff radius.

    Returns
    -------
    d : array
    grad : list of d arrays
        The components of the gradient in x.

    Coordinates in separate arrays spare XLA the (..., d) layouts whose trailing axis of 2 or 3
    it vectorizes poorly; the values are those of :func:`geodesic_and_grad`.
    """
    _check_term(term)
    xs, ys = [_as_float(a) for a in xs], [_as_float(a) for a in ys]
    return _pick_term(_premetric_parts(xs, ys, k, through, n_newton), term)


def _check_term(term):
    if term not in PARTS_TERMS:
        raise ValueError(f"term: expected one of {PARTS_TERMS}, got {term!r}")


def _pick_coef(terms, term):
    """``(d, c_u, c_w)`` of `_premetric_polar`'s output: the smaller term, or one alone."""
    d_out, g_out, d_thr, g_thr, _, _ = terms
    if term != "min":
        d, (cu, cw) = (d_out, g_out) if term == "outside" else (d_thr, g_thr)
        return d, cu, cw
    use_out = d_out <= d_thr
    return (jnp.where(use_out, d_out, d_thr), jnp.where(use_out, g_out[0], g_thr[0]),
            jnp.where(use_out, g_out[1], g_thr[1]))


def _pick_term(terms, term):
    """``(d, grad components)`` of `_premetric_polar`'s output: the smaller term, or one alone."""
    d, cu, cw = _pick_coef(terms, term)
    u, w = terms[4], terms[5]
    return d, [cu * a + cw * b for a, b in zip(u, w, strict=True)]


@jax.jit
def polar_parts(comps, k):
    """Per-point quantities of the premetric, for :func:`geodesic_and_grad_polar`.

    Parameters
    ----------
    comps : sequence of d arrays
        The coordinates of the points (normalized shape units), e.g. d arrays of shape (m, b).
    k : float
        Radius of the invalid region.

    Returns
    -------
    tuple ``(unit, r, inv_r, t, tau)``
        unit: list of d arrays, the direction (e_0 for the origin); r = max(|x|, k);
        inv_r = 1 / r; t = sqrt(r^2 - k^2), the tangent length; tau = tan(arccos(k / r) / 2).
        Each array has the shape of the coordinates.
    """
    comps = [_as_float(a) for a in comps]
    return _polar_parts(comps, jnp.asarray(k, comps[0].dtype))


@functools.partial(jax.jit, static_argnames=("through", "n_newton", "term"))
def geodesic_and_grad_polar(px, py, k, through="paper", n_newton=N_NEWTON, term="min"):
    """:func:`geodesic_and_grad_parts` of points given by their :func:`polar_parts`.

    The fast Langevin engine computes the votes' polar parts once per run and gathers them for
    each (particle, block) pair, so that the pass over pairs computes no per-vote square roots
    (the array form gets the same economy by broadcasting). On the 3D table at the defaults
    this took the fast engine's whole run from 2.42 to 2.22 s on 2 CPU cores (medians of 6
    interleaved runs). Its kernels now call :func:`field_terms_polar`, the same premetric in
    the form the field needs.

    Parameters
    ----------
    px, py : tuples from :func:`polar_parts`
        Broadcast against each other, e.g. arrays of shape (c, 1) and (c, b).
    k, through, n_newton, term
        As in :func:`geodesic_and_grad_parts`.

    Returns
    -------
    d : array
    grad : list of d arrays
    """
    _check_term(term)
    return _pick_term(_premetric_polar(px, py, k, through, n_newton), term)


@functools.partial(jax.jit, static_argnames=("through", "n_newton", "term"))
def field_terms_polar(px, py, k, through="paper", n_newton=N_NEWTON, term="min"):
    """The Langevin field's per-vote term of points given by :func:`polar_parts`, in the frame.

    The field (`symlib.langevin`) needs, of each (x, y) pair, d and the displacement
    -d grad / |grad|^2. In the plane of the premetric (`_premetric`) the gradient is
    c_u u + c_w w with w = (u_y - cos(gamma) u) / sin(gamma), u and u_y the directions of x and
    y, so the displacement is

        -(alpha u + beta u_y),   beta = s c_w / sin(gamma),   alpha = s c_u - beta cos(gamma),

    with s = d / |grad|^2. u is the particle's, so a sum of weighted displacements over votes
    takes one scalar sum and the sum of beta u_y: the d components of w and of the gradient are
    never formed. The gradients of the "paper" and "valid" premetrics are unit vectors (each
    term's is (x - z) / |x - z| for the z where its path leaves x, or its limit from outside
    where z = x on the sphere), so s = d there; "fixed" divides by |grad|^2.

    Where the frame is unresolved (sin(gamma) <= 1e-6: y within 1e-6 rad of the direction of x or
    of -x), beta = 0 and the tangential part, c_w along the fallback perpendicular, is dropped.
    For a straight segment and for the through term it is below 1e-6 d there; for the outside
    term's arc at gamma = pi every direction around the ball is a geodesic, and
    `geodesic_and_grad` returns one of them. Where the frame is resolved but u and u_y are
    nearly (anti)parallel, the decomposition loses about 1e-7 / sin(gamma) relative precision,
    as w itself does in `geodesic_and_grad` (`tests/test_space.py` compares the two).

    Measured with the fast engine on the 3D table at the defaults (2 CPU cores, medians of 5
    interleaved runs): the whole run took 1.72 s instead of 2.09 s, together with the frame of
    `_premetric_polar` built from |u +- u_y| (which took the exact engine's field from 0.99 to
    0.90 s in 3D and from 0.90 to 0.77 s in 2D).

    Parameters are those of :func:`geodesic_and_grad_polar`; returns ``(d, alpha, beta)``,
    arrays of the broadcast shape.
    """
    _check_term(term)
    terms, (cos_g, resolved, w_inv) = _premetric_polar_frame(px, py, k, through, n_newton)
    d, cu, cw = _pick_coef(terms, term)
    if through == "fixed":
        gn2 = cu * cu + cw * cw
        safe = gn2 > 1e-12
        scale = jnp.where(safe, d / jnp.where(safe, gn2, 1.0), 0.0)
    else:
        scale = d
    beta = jnp.where(resolved, scale * cw * w_inv, 0.0)
    return d, scale * cu - beta * cos_g, beta


@jax.jit
def outside_and_grad(x, y, k):
    """The outside term and its gradient in x alone, ``(d_out (...,), grad (..., d))``.

    Equals :func:`geodesic_and_grad` wherever the through term is the longer one, e.g. for every
    y with |x + y| >= d_out(x, y); about three times cheaper (no Alhazen problem).
    """
    d_out, g_out, _, _, u, w = _premetric(x, y, k, "paper", 0)
    return d_out, _assemble(g_out, u, w)


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def through_and_grad(x, y, k, through="paper", n_newton=N_NEWTON):
    """The through term and its gradient in x alone, ``(d_thr (...,), grad (..., d))``.

    Equals :func:`geodesic_and_grad` wherever the outside term is the longer one, e.g. for every
    y with |x - y| >= d_thr(x, y).
    """
    _, _, d_thr, g_thr, u, w = _premetric(x, y, k, through, n_newton)
    return d_thr, _assemble(g_thr, u, w)


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def geodesic(x, y, k, through="paper", n_newton=N_NEWTON):
    """Premetric d(x, y) of Section 3.3, shape (...,); see :func:`geodesic_and_grad`."""
    d_out, _, d_thr, _, _, _ = _premetric(x, y, k, through, n_newton)
    return jnp.minimum(d_out, d_thr)


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def grad_geodesic(x, y, k, through="paper", n_newton=N_NEWTON):
    """Closed-form gradient in x of d(x, y), shape (..., d); see :func:`geodesic_and_grad`."""
    return geodesic_and_grad(x, y, k, through, n_newton)[1]


@jax.jit
def lower_bound(x, y):
    """min(|x - y|, |x + y|) <= d(x, y) for valid x, y (any `through`), shape (...,).

    Any outside path is at least as long as the segment, and |x - z| + |y + z| >= |x + y|. The
    fast engine uses it to skip votes whose kernel weight is negligible.
    """
    x, y = _as_float(x), _as_float(y)
    return jnp.minimum(_safe_norm(x - y), _safe_norm(x + y))


# --------------------------------------------------------------------------------------------------
# walking (Algorithm 3)


@jax.jit
def walk(x, v, k):
    """Move x by the displacement v on the reflection space, crossing the seam if needed.

    Parameters
    ----------
    x : array, shape (..., d)
        Start points (|x| >= k; points inside the ball are projected radially first).
    v : array, shape (..., d)
        Displacements (normalized shape units), broadcast against `x`.
    k : float
        Radius of the invalid region.

    Returns
    -------
    array, shape (..., d)
        x + v if the segment stays outside the open ball; otherwise -Y + r', where Y is the first
        point of the sphere on the segment, r the rest of the move and r' = 2 (r . m) m - r with
        m = Y / k (tangential part flipped; module docstring). The radius is clamped to >= k
        against rounding.
    """
    x, v = _as_float(x), _as_float(v)
    dtype = jnp.result_type(x, v)
    x, v = x.astype(dtype), v.astype(dtype)
    x, v = jnp.broadcast_arrays(x, v)
    k = jnp.asarray(k, dtype)
    u, r = _polar(x, k)
    x = r[..., None] * u
    xv, vv = _dot(x, v), _dot(v, v)
    c = jnp.maximum(r * r - k * k, 0.0)
    disc = xv * xv - vv * c
    q = -xv + _safe_sqrt(disc)
    s_hit = c * _safe_div(1.0, q)  # smaller root of |x + s v| = k, in the cancellation-free form
    cross = (xv < 0) & (disc > 0) & (s_hit < 1)
    hit = x + s_hit[..., None] * v
    m = _unit_or(hit, _safe_norm(hit), u)
    rest = (1.0 - s_hit)[..., None] * v
    crossed = -k * m + 2.0 * _dot(rest, m)[..., None] * m - rest
    out = jnp.where(cross[..., None], crossed, x + v)
    # |crossed| >= k and x + v is outside when there is no crossing: this only undoes rounding
    return out * jnp.maximum(1.0, _safe_div(k, _safe_norm(out)))[..., None]


# --------------------------------------------------------------------------------------------------
# Python-boundary validation


def _concrete(a):
    return not isinstance(a, jax.core.Tracer)


def _check_array(name, a, dim):
    """Validate a concrete array of shape (..., dim) with finite entries; tracers pass through."""
    if not _concrete(a):
        if a.shape[-1:] != (dim,):
            raise ValueError(f"{name}: expected shape (..., {dim}), got {a.shape}")
        return a
    try:
        arr = np.asarray(a)
    except Exception as exc:  # noqa: BLE001 - anything that is not array-like
        raise TypeError(f"{name}: expected an array of numbers, got {type(a).__name__}") from exc
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.number)):
        raise TypeError(f"{name}: expected an array of real numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if arr.ndim < 1 or arr.shape[-1] != dim:
        raise ValueError(f"{name}: expected shape (..., {dim}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, found NaN or inf")
    return a


def _check_pair(names, a, b, dim):
    a = _check_array(names[0], a, dim)
    b = _check_array(names[1], b, dim)
    try:
        np.broadcast_shapes(np.shape(a)[:-1], np.shape(b)[:-1])
    except ValueError:
        raise ValueError(
            f"{names[0]}, {names[1]}: batch shapes {np.shape(a)[:-1]} and {np.shape(b)[:-1]} "
            "do not broadcast"
        ) from None
    return a, b


def _check_dim(dim):
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim not in (2, 3):
        raise ValueError(f"dim: expected 2 or 3, got {dim!r}")
    return int(dim)


def check_share(value, name, below_one=False):
    """Return `value` as a float if it is a share in [0, 1] ([0, 1) with `below_one`).

    Raises
    ------
    ValueError
        Naming `name`, for a bool, a non-number or a value outside the interval.
    """
    if (isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
            or not (0 <= value and (value < 1 if below_one else value <= 1))):
        interval = "[0, 1)" if below_one else "[0, 1]"
        raise ValueError(f"{name}: expected a share in {interval}, got {value!r}")
    return float(value)


#: Local pairs (`_sample_pairs`): the partner is drawn among this share of the shape's points
#: nearest to the first point.
NEIGHBOURHOOD_SHARE = 0.1
#: At most this many neighbour indices are held at once while drawing local pairs.
_NEIGHBOUR_BLOCK = 2_000_000


def _sample_pairs(points, n_pairs, seed, dim, tol, local_share=0.0):
    """Index pairs (i < j) with |p_i - p_j| >= tol; all pairs if there are few.

    ``round(local_share * n_pairs)`` of them are *local*: i uniform, j uniform among the
    `NEIGHBOURHOOD_SHARE` of the points nearest to p_i (a local pair may repeat another pair).
    The rest are distinct and uniform over all pairs.
    Why: a part holding a share s of the points receives about s^2 of the uniform pairs but about
    s of the local ones, so a part's own symmetry gets votes in proportion to the part.
    """
    pts = _check_array("points", points, dim)
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2:
        raise ValueError(f"points: expected shape (n, {dim}), got {pts.shape}")
    n = len(pts)
    if n < 2 or np.all(np.abs(pts - pts[0]).max(axis=1) == 0):
        raise ValueError("points: expected at least 2 distinct points")
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, (int, np.integer)) or n_pairs < 1:
        raise ValueError(f"n_pairs: expected a positive int, got {n_pairs!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an int, got {type(seed).__name__}")
    check_share(local_share, "local_share")
    total = n * (n - 1) // 2
    n_local = int(round(local_share * n_pairs)) if n_pairs < total else 0
    n_uniform = n_pairs - n_local
    if n_uniform >= total:
        i, j = np.triu_indices(n, 1)
    else:
        rng = np.random.default_rng(seed)
        idx = rng.choice(total, size=n_uniform, replace=False)
        # row i of the strict upper triangle starts at i n - i (i + 1) / 2
        root = np.sqrt(-8.0 * idx + 4.0 * n * (n - 1) - 7)
        i = (n - 2 - np.floor(root / 2.0 - 0.5)).astype(np.int64)
        j = idx + i + 1 - total + (n - i) * (n - i - 1) // 2
    pairs = np.stack([i, j], axis=1).astype(np.int64)
    if n_local:
        pairs = np.concatenate([pairs, _local_pairs(pts, n_local, seed)])
    keep = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1) >= tol
    return pairs[keep]


def _local_pairs(pts, n_pairs, seed):
    """`n_pairs` pairs (i < j): i uniform, j among the nearest `NEIGHBOURHOOD_SHARE` of p_i."""
    from scipy.spatial import cKDTree

    n = len(pts)
    n_near = min(n, max(2, int(round(NEIGHBOURHOOD_SHARE * n))))
    # its own stream, so the uniform pairs of a seed do not depend on the local share
    rng = np.random.default_rng([int(seed), 1])
    first = rng.integers(n, size=n_pairs)
    # rank 0 is the point itself (or a duplicate of it: the tol filter drops those)
    rank = rng.integers(1, n_near, size=n_pairs)
    # each distinct first point's neighbourhood is listed once, a bounded block of them at a time
    tree = cKDTree(pts)
    seeds, which = np.unique(first, return_inverse=True)
    second = np.empty(n_pairs, dtype=np.int64)
    block = max(1, _NEIGHBOUR_BLOCK // n_near)
    for start in range(0, len(seeds), block):
        _, near = tree.query(pts[seeds[start:start + block]], k=n_near)
        near = np.asarray(near).reshape(-1, n_near)
        here = np.flatnonzero((which >= start) & (which < start + block))
        second[here] = near[which[here] - start, rank[here]]
    return np.sort(np.stack([first, second], axis=1), axis=1).astype(np.int64)


# --------------------------------------------------------------------------------------------------
# spaces


@runtime_checkable
class TransformationSpace(Protocol):
    """What the Langevin engine needs from a transformation space (all batched over leading axes).

    ``embed(p, q)`` maps point pairs (..., d) to votes (..., dim); ``pair_votes(points, n_pairs,
    seed)`` samples pairs and returns ``(votes (m, dim), pairs (m, 2))``; ``geodesic(x, y)`` the
    premetric (...,); ``grad_geodesic(x, y)`` its gradient in x (..., dim);
    ``geodesic_and_grad(x, y)`` both at once; ``walk(x, v)`` the move of x by v (..., dim).
    Implementations are hashable (frozen dataclasses) so they can be static arguments of
    ``jax.jit``.
    """

    dim: int

    def embed(self, p, q): ...  # noqa: D102

    def pair_votes(self, points, n_pairs, seed): ...  # noqa: D102

    def geodesic(self, x, y): ...  # noqa: D102

    def grad_geodesic(self, x, y): ...  # noqa: D102

    def geodesic_and_grad(self, x, y): ...  # noqa: D102

    def walk(self, x, v): ...  # noqa: D102


@dataclass(frozen=True)
class ReflectionSpace:
    """The space of reflection planes in R^dim (paper Sections 3.2-3.3, Algorithms 2-3).

    Parameters
    ----------
    dim : int
        2 or 3.
    k : float
        Radius of the invalid region, > 0 (normalized shape units; the paper uses 0.3 in 2D and
        0.5 in 3D).
    through : {"paper", "valid", "fixed"}
        Which through-the-origin term the premetric uses (module docstring).

    Notes
    -----
    The methods validate concrete inputs (shape, finiteness, broadcastability; ``ValueError``
    naming the argument) and skip the checks for JAX tracers, so they also work inside ``jax.jit``
    (the instance is hashable and can be a static argument).
    """

    dim: int
    k: float
    through: str = "paper"

    def __post_init__(self):
        object.__setattr__(self, "dim", _check_dim(self.dim))
        k = self.k
        if isinstance(k, bool) or not isinstance(k, (int, float, np.integer, np.floating)):
            raise ValueError(f"k: expected a positive number, got {k!r}")
        if not (math.isfinite(k) and k > 0):
            raise ValueError(f"k: expected a finite number > 0, got {k!r}")
        object.__setattr__(self, "k", float(k))
        if self.through not in THROUGH_MODES:
            raise ValueError(f"through: expected one of {THROUGH_MODES}, got {self.through!r}")

    @property
    def ball_radius(self):
        """k, the radius of the invalid ball; the fast Langevin engine culls with it.

        Two facts of the premetric's terms that `symlib.langevin` relies on: the through term
        is >= (|x| - k) + (|y| - k) (``tests/test_space.py``), and the outside term equals
        |x - y| wherever the segment x -> y clears the ball, i.e. where the angle between x and
        y is at most arccos(k / |x|) + arccos(k / |y|) (``tests/test_langevin.py``).
        """
        return self.k

    def embed(self, p, q, tol=DEGENERATE_TOL):
        """Votes T(p, q), shape (..., dim); see :func:`embed`."""
        p, q = _check_pair(("p", "q"), p, q, self.dim)
        return embed(p, q, self.k, tol=tol)

    def to_plane(self, x):
        """Return ``(normals (..., dim), offsets (...,))`` of the planes; see :func:`to_plane`."""
        return to_plane(_check_array("x", x, self.dim), self.k)

    def pair_votes(self, points, n_pairs, seed, tol=DEGENERATE_TOL, local_share=0.0):
        """Sample point pairs and embed them.

        Parameters
        ----------
        points : array, shape (n, dim)
            The (normalized) shape.
        n_pairs : int
            How many unordered pairs i < j to draw; all n (n - 1) / 2 pairs if there are no more
            than that.
        seed : int
            Seed of ``numpy.random.default_rng``.
        tol : float
            Pairs closer than this (normalized units) are degenerate and dropped, so fewer than
            `n_pairs` votes may come back.
        local_share : float
            The share of the pairs drawn within neighbourhoods, in [0, 1]: the second point among
            the `NEIGHBOURHOOD_SHARE` (10%) of the points nearest to the first. The others are
            distinct pairs drawn uniformly without repetition (the paper draws them all so).
            Local pairs give a part's own symmetry votes in proportion to the part's share s of
            the points, where uniform pairs give it s^2.

        Returns
        -------
        votes : array, shape (m, dim), float32
        pairs : array of int64, shape (m, 2)
            Indices (i, j) into `points` of each vote.
        """
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, tol, local_share)
        pts = jnp.asarray(np.asarray(points, dtype=np.float32))
        votes = embed(pts[pairs[:, 0]], pts[pairs[:, 1]], self.k, tol=tol)
        return votes.astype(jnp.float32), pairs

    def geodesic(self, x, y):
        """Premetric d(x, y), shape (...,); see :func:`geodesic`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return geodesic(x, y, self.k, through=self.through)

    def grad_geodesic(self, x, y):
        """Gradient of d(x, y) in x, shape (..., dim); see :func:`geodesic_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return grad_geodesic(x, y, self.k, through=self.through)

    def geodesic_and_grad(self, x, y):
        """``(d (...,), grad_x (..., dim))`` in one pass; see :func:`geodesic_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return geodesic_and_grad(x, y, self.k, through=self.through)

    def geodesic_and_grad_parts(self, xs, ys, term="min"):
        """``(d, [grad_1, ..., grad_d])`` of coordinate lists; see :func:`geodesic_and_grad_parts`.

        Unvalidated: the fast Langevin engine calls it inside ``jax.jit``. `term` picks the
        premetric ("min") or one of its terms ("outside", "through").
        """
        return geodesic_and_grad_parts(xs, ys, self.k, through=self.through, term=term)

    def polar_parts(self, comps):
        """Per-point quantities of coordinate lists; see :func:`polar_parts` (unvalidated)."""
        return polar_parts(comps, self.k)

    def geodesic_and_grad_polar(self, px, py, term="min"):
        """`geodesic_and_grad_parts` of `polar_parts`; see :func:`geodesic_and_grad_polar`.

        Unvalidated, like `geodesic_and_grad_parts`: the fast Langevin engine's hot path.
        """
        return geodesic_and_grad_polar(px, py, self.k, through=self.through, term=term)

    def field_terms_polar(self, px, py, term="min"):
        """The field's per-vote terms of `polar_parts`; see :func:`field_terms_polar`.

        Unvalidated: the fast Langevin engine's hot path.
        """
        return field_terms_polar(px, py, self.k, through=self.through, term=term)

    def outside_and_grad(self, x, y):
        """The outside term alone and its gradient; see :func:`outside_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return outside_and_grad(x, y, self.k)

    def through_and_grad(self, x, y):
        """The through term alone and its gradient; see :func:`through_and_grad`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return through_and_grad(x, y, self.k, through=self.through)

    def walk(self, x, v):
        """Move x by v, crossing the seam when needed, shape (..., dim); see :func:`walk`."""
        x, v = _check_pair(("x", "v"), x, v, self.dim)
        return walk(x, v, self.k)

    def lower_bound(self, x, y):
        """min(|x - y|, |x + y|) <= d(x, y), shape (...,); see :func:`lower_bound`."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return lower_bound(x, y)


@jax.jit
def _euclid_and_grad(x, y):
    x, y = _as_float(x), _as_float(y)
    diff = x - y
    dist = _safe_norm(diff)
    return dist, _unit_or(diff, dist, 0.0)


@dataclass(frozen=True)
class EuclideanSpace:
    """R^dim with the Euclidean distance: Langevin here is Gaussian mean-shift (Section 3.1).

    Parameters
    ----------
    dim : int
        2 or 3.

    Notes
    -----
    ``geodesic = |x - y|``, ``grad_geodesic = (x - y)/|x - y|`` (0 at x = y), ``walk = x + v``.
    ``embed(p, q) = q - p`` (the displacement, i.e. a translation vote), so the same pair sampler
    serves both spaces.
    """

    dim: int
    #: No antipodal identification: d(x, y) = |x - y| (see `symlib.langevin`'s fast engine).
    antipodal = False

    def __post_init__(self):
        object.__setattr__(self, "dim", _check_dim(self.dim))

    def embed(self, p, q):
        """Displacements q - p, shape (..., dim)."""
        p, q = _check_pair(("p", "q"), p, q, self.dim)
        return _as_float(q) - _as_float(p)

    def pair_votes(self, points, n_pairs, seed, tol=DEGENERATE_TOL):
        """Return ``(q - p (m, dim) float32, pairs (m, 2))``; see ReflectionSpace.pair_votes."""
        pairs = _sample_pairs(points, n_pairs, seed, self.dim, tol)
        pts = np.asarray(points, dtype=np.float32)
        return jnp.asarray(pts[pairs[:, 1]] - pts[pairs[:, 0]]), pairs

    def geodesic(self, x, y):
        """|x - y|, shape (...,)."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)[0]

    def grad_geodesic(self, x, y):
        """(x - y)/|x - y| (0 at x = y), shape (..., dim)."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)[1]

    def geodesic_and_grad(self, x, y):
        """``(|x - y| (...,), (x - y)/|x - y| (..., dim))``."""
        x, y = _check_pair(("x", "y"), x, y, self.dim)
        return _euclid_and_grad(x, y)

    def walk(self, x, v):
        """Return x + v, shape (..., dim)."""
        x, v = _check_pair(("x", "v"), x, v, self.dim)
        return _as_float(x) + _as_float(v)
