"""The premetric of the reflection space and its gradient (paper Section 3.3, Algorithm 2).

A plane is a point of the closed exterior of the ball |T| < k, with antipodal points of the
sphere |T| = k glued (`symlib.space`). Between two such points

    d(x, y) = min( min_{|z| = k} |x - z| + |y + z| ,  d_out(x, y) )

* ``d_out`` ("outside term") is the length of the shortest path from x to y that stays outside the
  open ball: the straight segment if it clears the ball, else tangent + arc + tangent. It is
  computed in closed form in the plane through the origin, x and y (any dimension).
* The "through term" is a path that reaches the seam at z, continues from the glued point -z and
  goes on to y. Writing y' = -y, it is min_z |x - z| + |y' - z|. If the segment x -> y' meets the
  ball, a point of it lies on the sphere and the minimum is |x + y|; otherwise it is Alhazen's
  reflection problem on the circle through x and y' (the minimiser lies in their plane, on the
  short arc between them). With t = tan(theta / 2) for the angle of z, the reflection law is a
  quartic in t with a unique root on the bracket where both legs see z; `N_NEWTON` (four)
  safeguarded Newton steps from a small-angle start reach float32 precision in value and
  gradient (``tests/test_space.py`` compares them with 60 steps and with float64). The gradient
  follows from the envelope theorem: (x - z*) / |x - z*|, the direction of the leg z* -> x. On
  the sphere (planes through the origin, onto which float32 rounds many votes) z* = x and that
  leg has no direction; the gradient there is its limit from outside, which the reflection law
  gives: the direction of the other leg, y' -> z*, mirrored in the tangent plane at z*.

Lengths are in the units of the embedding: normalized shape units when the votes come from a
normalized shape (Section 4.5).

`through` selects the through term:

``"paper"`` (default)
    The formula above. As written it lets a leg cross the invalid ball: when the segment x -> -y
    passes through the ball, the value |x + y| is the length of a path that is partly inside it.
``"valid"``
    Both legs stay outside: min_z d_out(x, z) + d_out(-z, y). Because the ball is symmetric,
    d_out(-z, y) = d_out(z, -y), so this equals the Alhazen minimum where the segment x -> -y clears
    the ball and d_out(x, -y) (tangent + arc + tangent) where it does not. Hence
    ``valid >= paper`` everywhere, with equality wherever the segment x -> -y clears the ball
    (``benchmarks/bench_space.py`` measures how often they differ on votes).
``"fixed"``
    The authors' shortcut, a fixed z = k x / |x| (the radial projection of x): an over-estimate of
    the paper's minimum, kept so that the course can measure the difference.

Useful facts (checked in ``tests/test_space.py``):

* ``d(x, y) >= min(|x - y|, |x + y|)``: any path is at least as long as the straight segment, and
  |x - z| + |y + z| >= |x + y| by the triangle inequality.
* d(x, x) = 0, d(x, y) = d(y, x), and d(z, -z) = 0 for z on the sphere (the same plane).

Invalid inputs (|x| < k, which no plane maps to) are first projected radially onto the sphere
(x = 0 goes to k e_0); values and gradients are those at the projected point, never NaN.

Forms
-----
All are pure, jitted with `k` traced: :func:`geodesic` and :func:`geodesic_and_grad` on arrays of
shape (..., d); :func:`outside_distance` and :func:`through_distance`, each term alone (the course
draws them); :func:`geodesic_and_grad_parts` on lists of coordinate arrays, and
:func:`field_terms_polar` on the per-point :func:`polar_parts`, the forms the fast Langevin
engine (`symlib.langevin`) evaluates. The double-where helpers below are shared with
`symlib.space` (the embedding and the walk).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from symlib.validation import check_choice

THROUGH_MODES = ("paper", "valid", "fixed")
"""Accepted values of the `through` argument (see the module docstring)."""

N_NEWTON = 4
"""Newton steps for the Alhazen problem (the through term); enough for float32 values and
gradients (see `_alhazen`)."""

PARTS_TERMS = ("min", "outside", "through")
"""Accepted values of `geodesic_and_grad_parts`' `term`."""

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
    """Return arctan2(y, x) to about 3e-7 rad, because XLA's arctan2 is far slower on the CPU.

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
# the through term's Alhazen problem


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
    The bracket is not shrunk as the iterates go: a step then costs one pass over the quartic, and
    no bisection fallback can throw a converged root away.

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


# --------------------------------------------------------------------------------------------------
# both terms in the plane of x and y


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



class _Pair(NamedTuple):
    """What both terms need of a pair (x, y) in their plane; all arrays of the broadcast shape.

    r1, r2: radii clamped to >= k; t1, t2: tangent lengths; tau1, tau2: tan(alpha / 2); inv1:
    1 / r1; sum2, diff2: |u +- u_y|^2; cos_g, sin_g: of gamma = angle(x, y); across: y's
    component along w; cos_a, sin_a: of alpha12 = arccos(k / r1) + arccos(k / r2), the angle of
    the two tangent points; radial, tangential: the outside term's gradient where it wraps;
    dr: r1 - r2.
    """

    k: jax.Array
    r1: jax.Array
    r2: jax.Array
    t1: jax.Array
    t2: jax.Array
    tau1: jax.Array
    tau2: jax.Array
    inv1: jax.Array
    sum2: jax.Array
    diff2: jax.Array
    cos_g: jax.Array
    sin_g: jax.Array
    across: jax.Array
    cos_a: jax.Array
    sin_a: jax.Array
    radial: jax.Array
    tangential: jax.Array
    dr: jax.Array


def _frame(u, uy):
    """The angle between the directions u and u_y, and a unit w perpendicular to u in their plane.

    Returns ``(sum2, diff2, cos_g, sin_g, w, resolved, w_inv)``: gamma from |u + u_y|^2 =
    4 cos^2(gamma / 2) and |u - u_y|^2 = 4 sin^2(gamma / 2), its cosine and sine, free of
    cancellation at gamma = 0 and at gamma = pi alike; where ``resolved`` (sin_g > 1e-6),
    w = (u_y - cos_g u) w_inv with w_inv = 1 / sin_g, and elsewhere a fixed unit vector
    perpendicular to u.
    """
    sum2 = sum((a + b) * (a + b) for a, b in zip(u, uy, strict=True))
    diff2 = sum((a - b) * (a - b) for a, b in zip(u, uy, strict=True))
    cos_g = 0.25 * (sum2 - diff2)
    sin_g = 0.5 * _safe_sqrt(sum2 * diff2)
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
    return sum2, diff2, cos_g, sin_g, w, resolved, w_inv


def _outside_term(g):
    """``(d_out, c_u, c_w)`` of a `_Pair`: straight if the segment clears the ball, else around.

    Straight where gamma <= alpha12, else tangent + arc + tangent with the arc angle
    gamma - alpha12 from the difference identities. In the frame, x - y = du u - across w,
    du = r1 - r2 cos_g, and |x - y|^2 = (r1 - r2)^2 + r1 r2 |u - u_y|^2.
    """
    dr = g.dr
    du = dr + 0.5 * g.r2 * g.diff2
    dist = _safe_sqrt(dr * dr + g.r1 * g.r2 * g.diff2)
    # below float32 resolution of |x|, du and across are rounding noise (that XLA may round
    # differently in the fusions that use them): the points coincide, d = 0 and grad = 0
    dist = jnp.where(dist > 1e-6 * g.r1, dist, 0.0)
    clear = g.cos_g >= g.cos_a
    arc = _atan2(g.sin_g * g.cos_a - g.cos_g * g.sin_a, g.cos_g * g.cos_a + g.sin_g * g.sin_a)
    d_out = jnp.where(clear, dist, g.t1 + g.t2 + g.k * arc)
    inv_dist = _safe_div(1.0, dist)
    out_u = jnp.where(clear, du * inv_dist, g.radial)
    out_w = jnp.where(clear, -g.across * inv_dist, -g.tangential)
    return d_out, out_u, out_w


def _through_term(g, through, n_newton):
    """``(d_thr, c_u, c_w)`` of a `_Pair`: the through term that `through` names."""
    dr = g.dr
    if through == "fixed":
        # z = k u: |x - z| = r1 - k; y + z = (r2 cos_g + k) u + across w, differentiated
        # through u
        su = g.r2 * g.cos_g + g.k
        ns = _safe_sqrt(su * su + g.across * g.across)
        return (g.r1 - g.k) + ns, jnp.ones_like(ns), g.tangential * g.across * _safe_div(1.0, ns)
    # gamma' = pi - gamma = angle(x, -y); the segment x -> -y meets the ball iff gamma' >= alpha12
    meets = -g.cos_g <= g.cos_a
    # tan(gamma' / 2) = cot(gamma / 2); only the masked branch (gamma' > alpha12) nears the cap
    big_t = jnp.where(g.diff2 > 0, _safe_sqrt(g.sum2 / jnp.where(g.diff2 > 0, g.diff2, 1.0)),
                      _T_MAX)
    d_alh, alh_u, alh_w = _alhazen(g.r1, g.r2, g.k, g.tau1, g.tau2, jnp.minimum(big_t, _T_MAX),
                                   n_newton)
    if through == "paper":  # |x + y|: x + y = (r1 + r2 cos_g) u + across w
        su = dr + 0.5 * g.r2 * g.sum2
        ns = _safe_sqrt(dr * dr + g.r1 * g.r2 * g.sum2)
        inv = _safe_div(1.0, ns)
        d_meet, meet_u, meet_w = ns, su * inv, g.across * inv
    else:  # "valid": d_out(x, -y), tangent + arc + tangent around the ball
        arc_p = _atan2(g.sin_g * g.cos_a + g.cos_g * g.sin_a, g.sin_g * g.sin_a - g.cos_g * g.cos_a)
        d_meet, meet_u, meet_w = g.t1 + g.t2 + g.k * arc_p, g.radial, g.tangential
    return (jnp.where(meets, d_meet, d_alh), jnp.where(meets, meet_u, alh_u),
            jnp.where(meets, meet_w, alh_w))


def _premetric_polar_frame(px, py, k, through, n_newton):
    """`_premetric_polar`, and the frame's ``(cos_g, resolved, w_inv)`` (see `_frame`)."""
    check_choice(through, "through", THROUGH_MODES)
    k = jnp.asarray(k, px[1].dtype)
    u, r1, inv1, t1, tau1 = px
    uy, r2, inv2, t2, tau2 = py
    sum2, diff2, cos_g, sin_g, w, resolved, w_inv = _frame(u, uy)
    # alpha12 itself is never needed: its cosine and sine are rational in r, t, and every
    # comparison of angles in [0, pi] becomes one of cosines
    inv_rr = inv1 * inv2
    cos_a, sin_a = (k * k - t1 * t2) * inv_rr, k * (t1 + t2) * inv_rr
    g = _Pair(k, r1, r2, t1, t2, tau1, tau2, inv1, sum2, diff2, cos_g, sin_g,
              across=r2 * sin_g, cos_a=cos_a, sin_a=sin_a, radial=t1 * inv1,
              tangential=k * inv1, dr=r1 - r2)
    d_out, out_u, out_w = _outside_term(g)
    d_thr, thr_u, thr_w = _through_term(g, through, n_newton)
    terms = (d_out, (out_u, out_w), d_thr, (thr_u, thr_w), u, w)
    return terms, (cos_g, resolved, w_inv)

# --------------------------------------------------------------------------------------------------
# the public forms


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
    x, y, k
        As in :func:`outside_distance`.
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
    per-vote intermediates (:func:`polar_parts`) are computed at their own (un-broadcast)
    shapes.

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
    check_choice(term, "term", PARTS_TERMS)
    xs, ys = [_as_float(a) for a in xs], [_as_float(a) for a in ys]
    return _pick_term(_premetric_parts(xs, ys, k, through, n_newton), term)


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
    """Per-point quantities of the premetric, for :func:`field_terms_polar`.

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
    where z = x on the sphere), so s = d there; "fixed" divides by |grad|^2. The fast Langevin
    engine computes the votes' polar parts once per run and gathers them for each (particle,
    block) pair, so that the pass over pairs computes no per-vote square roots.

    Where the frame is unresolved (sin(gamma) <= 1e-6: y within 1e-6 rad of the direction of x or
    of -x), beta = 0 and the tangential part, c_w along the fallback perpendicular, is dropped.
    For a straight segment and for the through term it is below 1e-6 d there; for the outside
    term's arc at gamma = pi every direction around the ball is a geodesic, and
    `geodesic_and_grad` returns one of them. Where the frame is resolved but u and u_y are
    nearly (anti)parallel, the decomposition loses about 1e-7 / sin(gamma) relative precision,
    as w itself does in `geodesic_and_grad` (`tests/test_space.py` compares the two).

    Parameters
    ----------
    px, py : tuples from :func:`polar_parts`
        Broadcast against each other, e.g. arrays of shape (c, 1) and (c, b).
    k, through, n_newton, term
        As in :func:`geodesic_and_grad_parts`.

    Returns
    -------
    d, alpha, beta : arrays of the broadcast shape
    """
    check_choice(term, "term", PARTS_TERMS)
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


@functools.partial(jax.jit, static_argnames=("through", "n_newton"))
def geodesic(x, y, k, through="paper", n_newton=N_NEWTON):
    """Premetric d(x, y) of Section 3.3, shape (...,); see :func:`geodesic_and_grad`."""
    d_out, _, d_thr, _, _, _ = _premetric(x, y, k, through, n_newton)
    return jnp.minimum(d_out, d_thr)
