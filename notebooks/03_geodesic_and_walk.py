# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,jupyter,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Chapter 3 - A distance across the seam, and how to walk over it
#
# **The question.** In Chapter 2 every plane became a point $T$ outside the ball $\|T\| < k$, and a
# plane through the origin became *two* points, $T$ and $-T$ on the sphere $\|T\| = k$. Langevin
# dynamics needs a distance that knows they are the same plane, and a way to move a particle that
# would step into the ball. What are they?
#
# **You will learn**
#
# * the paper's premetric: the minimum of an *outside* term (paths that go around the invalid
#   ball) and a *through* term (paths that jump across the seam from $z$ to $-z$);
# * what the distance to one point looks like over the whole space (the paper's geodesic figure);
# * how to walk across the seam (the paper's stepping figure, Algorithm 3), and to write that walk
#   yourself.
#
# **You need** Chapter 2, and plane geometry (tangents to a circle). About 40 minutes.
#
# **Paper.** Section 3.3 ("Distance of Reflective Symmetry", "Stepping in the Transformation
# space"), Figures geodesic and step, Algorithms 2 and 3 in the paper's appendix.

# %%
# %matplotlib inline
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np

from symlib import viz
from symlib.exercises import check_outside_distance, check_through_distance
from symlib.exercises.foundations import check_seam_walk
from symlib.space import ReflectionSpace, geodesic, outside_distance, through_distance, walk

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
K = 0.3  # radius of the invalid disc, the paper's 2D value

# %% [markdown]
# ## 1. Why not the Euclidean distance?
#
# Take the vertical line through the origin. Its two votes are $z = (k, 0)$ and $-z = (-k, 0)$:
# Euclidean distance $2k$, yet the same line. Tilting the line slightly moves $z$ a little along
# the circle, or moves $-z$ - either way the distance should be small. The paper's premetric
# (Section 3.3) is
#
# $$ d(x, y) = \min\Big( \underbrace{\min_{\|z\| = k} \|x - z\| + \|y + z\|}_{\text{through}},\;
# \underbrace{\min_{r:\,x \to y,\ \|r(t)\| \ge k} \mathrm{length}(r)}_{\text{outside}} \Big). $$
#
# * **Outside**: the shortest path from $x$ to $y$ that stays out of the open ball - the straight
#   segment if it clears the ball, else tangent, arc along the circle, tangent.
# * **Through**: go from $x$ to a point $z$ of the seam, reappear at the glued point $-z$, go on to
#   $y$. Since $-z$ is also on the sphere, this is $\|x - z\| + \|{-z} - y\| = \|x - z\| + \|y + z\|$.

# %%
z = np.array([K, 0.0], np.float32)
tilted = np.array([-K * np.cos(0.2), K * np.sin(0.2)], np.float32)  # -z turned by 0.2 rad
for name, a, b in (("z, -z", z, -z), ("z, -z turned by 0.2 rad", z, tilted),
                   ("two far votes", np.array([0.9, 0.2]), np.array([-0.7, -0.5]))):
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    print(f"{name:24s} Euclidean {np.linalg.norm(a - b):.3f}   outside "
          f"{float(outside_distance(a, b, K)):.3f}   through {float(through_distance(a, b, K)):.3f}"
          f"   d {float(geodesic(a, b, K)):.3f}")

# %% [markdown]
# **Notice** $d(z, -z) = 0$; turning the line by 0.2 rad costs $0.2\,k = 0.06$ through the seam
# (the arc length), against 0.60 by the Euclidean distance.
#
# ### Exercise 1: the outside term in 2D
#
# Write `outside_path_length(x, y, k)` for single points `x`, `y` of shape (2,) with
# $\|x\|, \|y\| \ge k$: the length of the shortest path from $x$ to $y$ that never enters the
# open disc $\|z\| < k$.
#
# * The segment clears the disc when its point closest to the origin is at distance $\ge k$
#   (clamp the parameter of the closest point to $[0, 1]$). Then the answer is $\|x - y\|$.
# * Otherwise the path is tangent + arc + tangent. A tangent from $x$ has length
#   $\sqrt{\|x\|^2 - k^2}$ and touches the circle at angle $\arccos(k / \|x\|)$ from $x$'s
#   direction; the arc covers the rest of the angle between $x$ and $y$.

# %% tags=["solution"]
def outside_path_length(x, y, k):
    """Shortest path from x to y outside the open disc of radius k (2D)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    seg = y - x
    t = np.clip(-(x @ seg) / (seg @ seg), 0.0, 1.0) if seg @ seg > 0 else 0.0
    if np.linalg.norm(x + t * seg) >= k:
        return float(np.linalg.norm(seg))
    rx, ry = np.linalg.norm(x), np.linalg.norm(y)
    angle = np.arccos(np.clip(x @ y / (rx * ry), -1.0, 1.0))
    arc = angle - np.arccos(k / rx) - np.arccos(k / ry)
    return float(np.sqrt(rx**2 - k**2) + np.sqrt(ry**2 - k**2) + k * arc)


# %%
_ = check_outside_distance(outside_path_length)

# %% [markdown]
# ## 2. The distance to one point (the paper's geodesic figure)
#
# `symlib.viz.plot_geodesic` colours every point of the space by its premetric distance to a
# reference point $x$ (black): blue is close, red is far; the disc is blank. The white dot is $-x$,
# and the white star the seam point opposite $x$, $-k\,x/\|x\|$.

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
for ax, ref in zip(axes, ([0.7, 0.35], [0.32, 0.05], [0.0, 0.9]), strict=True):
    ref = np.array(ref, np.float32)
    opposite = -K * ref / np.linalg.norm(ref)
    viz.plot_geodesic(ref, K, ax=ax, extent=1.2)
    ax.scatter(*opposite, marker="*", s=160, color="w", edgecolor="k", zorder=6)
    ax.set_title(f"d(x, .) for x = ({ref[0]:g}, {ref[1]:g}), |x| = {np.linalg.norm(ref) / K:.2f} k")
    print(f"x = ({ref[0]:g}, {ref[1]:g}): |x| - k = {np.linalg.norm(ref) - K:.3f}, "
          f"d(x, star) = {float(geodesic(ref, opposite, K)):.3f}, "
          f"d(x, -x) = {float(geodesic(ref, -ref, K)):.3f}")

# %% [markdown]
# **Notice**
#
# * Far from the disc, the distance grows like the Euclidean one, except behind the disc, where
#   paths must bend around it.
# * A second blue basin opens against the disc on the side opposite $x$, around the white
#   star $-k\,x/\|x\|$: from there the path through the seam is the short one, and its length
#   at the star is only $\|x\| - k$ (printed above). It is not a basin around $-x$: the white
#   dot is at distance $2(\|x\| - k)$, twice as far, and for the two references away from the
#   circle (left, right: 0.97 and 1.20) it sits in the pale-yellow to orange part of the map,
#   outside the blue. Only for the reference near the circle (middle, $\|x\| = 1.08\,k$) are
#   the star and $-x$ both close (0.02 and 0.05), and the map nearly symmetric under
#   $T \mapsto -T$ near the disc.
#
# ### Predict, then run: how far is $-x$?
#
# Take $x = (0.6, 0)$, twice the radius $k = 0.3$. Before running the cell, predict the three
# numbers it prints: the Euclidean distance to $-x$, the outside term (around the disc) and the
# through term (through the seam). Which one is the premetric $d(x, -x)$?

# %%
x_ref = np.array([0.6, 0.0], np.float32)
print(f"Euclidean {np.linalg.norm(2 * x_ref):.3f}   outside "
      f"{float(outside_distance(x_ref, -x_ref, K)):.3f}   through "
      f"{float(through_distance(x_ref, -x_ref, K)):.3f}   d {float(geodesic(x_ref, -x_ref, K)):.3f}")

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answer.** Euclidean 1.200 (the segment through the disc, not allowed). Outside 1.353: two
# tangents of length $\sqrt{0.6^2 - 0.3^2} = 0.520$ each, plus the arc between the tangent
# points, $k(\pi - 2\arccos(k / \|x\|)) = 0.3\,(\pi - 2\pi/3) = 0.314$. Through 0.600: walk
# straight in to the seam point $(0.3, 0)$ (length 0.3), reappear at $(-0.3, 0)$ and walk out
# to $-x$ (another 0.3), i.e. $2(\|x\| - k)$. The premetric is the smaller, 0.600: half the
# Euclidean distance, but still twice the distance $\|x\| - k = 0.3$ from $x$ to the
# opposite seam point, which is why $-x$ is not in the second basin.
#
# ### Exercise 2: the through term by brute force
#
# Write `through_brute_force(x, y, k)`: the minimum of $\|x - z\| + \|y + z\|$ over many points
# $z = k(\cos\theta, \sin\theta)$ of the circle (a few thousand angles are plenty). Mind the plus
# sign. The check compares with the library's closed form, which solves the same minimum exactly
# (it is Alhazen's reflection problem).

# %% tags=["solution"]
def through_brute_force(x, y, k, n_angles=4096):
    """min over |z| = k of |x - z| + |y + z|, over n_angles points of the circle."""
    theta = np.linspace(0.0, 2.0 * np.pi, n_angles, endpoint=False)
    circle = k * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    lengths = np.linalg.norm(x - circle, axis=1) + np.linalg.norm(y + circle, axis=1)
    return float(lengths.min())


# %%
_ = check_through_distance(through_brute_force)

# %% [markdown]
# ## 3. Which through term? (a note)
#
# The paper's through term can take a path that partly runs inside the invalid disc; a strictly
# valid version changes the premetric on only a fraction of a percent of random pairs, while the
# authors' released code fixes $z$ instead of minimising over it and so over-estimates the
# through term on almost every pair. `symlib.space` offers all three (`through="paper"`,
# `"valid"`, `"fixed"`; the default is `"paper"`); the measurements, and maps of where the three
# differ, are in the maintainer's appendix
# [A2 - Audit of the authors' code](A2_audit_of_the_authors_code.ipynb).
#
# ## 4. Walking across the seam (the paper's stepping figure)
#
# A Langevin step moves a particle $x$ by a displacement $v$. If the straight move $x + v$ enters
# the disc, `symlib.space.walk` (Algorithm 3) stops it at the first seam point $Y$ ($\|Y\| = k$)
# and continues the rest of the move $r$ from the glued point $-Y$, with its tangential part
# flipped: $r' = 2 (r\cdot m) m - r$, $m = Y / k$. A plane that turns through the origin keeps
# turning the same way, so seen from $-Y$ the tangential motion is mirrored.

# %%
def random_votes(n, k, spread=1.5):
    """n random points of the space with k <= |x| <= k + spread, uniform in angle and radius."""
    direction = rng.normal(size=(n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return (direction * rng.uniform(k, k + spread, (n, 1))).astype(np.float32)


start, move = np.array([0.6, 0.25], np.float32), np.array([-0.9, -0.2], np.float32)
ax = viz.plot_walk(start, move, K)
ax.set_title("walk(x, v): to the seam point Y, on from -Y")
end = np.asarray(walk(start, move, K))
print(f"walk ends at {end.round(3)};  d(x, walk(x, v)) = {float(geodesic(start, end, K)):.4f},  "
      f"|v| = {np.linalg.norm(move):.4f}")

# %% [markdown]
# **Notice** the particle never enters the disc, and the premetric distance from $x$ to where the
# walk ends is exactly the length of the move: the walk follows the through term's shortest path
# (the path $x \to Y$, $-Y \to$ end obeys the reflection law at $Y$). The same walk is used for the
# noise move and the field move of every Langevin step. On many random moves:

# %%
space = ReflectionSpace(2, K)
starts = random_votes(2000, K, spread=0.5)
moves = rng.normal(scale=0.3, size=starts.shape).astype(np.float32)
ends = np.asarray(space.walk(starts, moves))
crossed = np.asarray([viz.seam_point(s, m, K) is not None for s, m in zip(starts, moves, strict=True)])
gap = np.asarray(space.geodesic(starts, ends)) - np.linalg.norm(moves, axis=1)
print(f"{crossed.mean():.0%} of the moves cross the seam; every end is valid: "
      f"{bool((np.linalg.norm(ends, axis=1) >= K - 1e-6).all())}")
print(f"d(x, walk(x, v)) - |v|: at most {gap.max():.1e} (never longer than the move; shorter "
      f"where an even shorter path exists)")

# %% [markdown]
# ### Exercise 3: the walk across the seam
#
# Write `walk_across_seam(x, v, k)` for single points: start `x` and move `v` of shape (2,), with
# $\|x\| > k$; return where the walk ends. Nothing above tells you where the move meets the
# circle: find the first $t \in [0, 1]$ with $\|x + t v\| = k$ (a quadratic in $t$; which root
# is the first contact?). If there is none, the move stays outside and ends at $x + v$. Otherwise
# stop at $Y = x + t v$, and continue the rest $r = (1 - t) v$ from $-Y$ with its tangential
# part flipped, $r' = 2 (r\cdot m) m - r$, $m = Y / k$. Why is one crossing enough (can the
# continued move enter the disc again)? The check compares with `symlib.space.walk` on moves of
# both kinds.

# %% tags=["solution"]
def walk_across_seam(x, v, k):
    """Move x by v outside the disc |z| < k, across the seam when the move would enter it."""
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    a, b, c = v @ v, 2.0 * (x @ v), x @ x - k**2
    disc = b * b - 4.0 * a * c
    if a == 0.0 or disc <= 0.0:
        return x + v
    t = (-b - np.sqrt(disc)) / (2.0 * a)  # the smaller root: where the segment first meets |z| = k
    if not 0.0 <= t <= 1.0:
        return x + v
    seam = x + t * v
    m, rest = seam / k, (1.0 - t) * v
    return -seam + 2.0 * (rest @ m) * m - rest


# %%
_ = check_seam_walk(walk_across_seam)

# %% [markdown]
# ## 5. Try it
#
# The heat map with the defaults, then sliders for $k$ and the reference point (its radius as a
# multiple of $k$, and its angle), at a preview resolution.

# %%
def show_geodesic(k=0.3, radius=1.3, angle=30.0):
    """Premetric distance to the reference point at (radius * k, angle in degrees)."""
    theta = np.deg2rad(angle)
    reference = radius * k * np.array([np.cos(theta), np.sin(theta)])
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    viz.plot_geodesic(reference, k, ax=ax, extent=1.2, resolution=90)
    plt.show()


show_geodesic()

# %%
_ = widgets.interact(
    show_geodesic,
    k=widgets.FloatSlider(value=0.3, min=0.1, max=0.6, step=0.05),
    radius=widgets.FloatSlider(value=1.3, min=1.0, max=3.5, step=0.1),
    angle=widgets.FloatSlider(value=30.0, min=-180.0, max=180.0, step=5.0),
)

# %% [markdown]
# **Guided questions** (move the sliders, then open our answers)
#
# 1. Set the radius to 1.0, so that the reference lies on the circle. What colour is $-x$ (the
#    white dot) now, and why?
# 2. Set the radius to 3.5 (the reference at $|x| = 1.05$). How deep is the second basin, the one
#    against the disc opposite $x$, and how far is $-x$?

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answers.**
#
# 1. Deep blue, like $x$ itself: on the circle $x$ and $-x$ are the two votes of one plane
#    through the origin, glued by the seam, and $d(x, -x) = 0$. The map is symmetric under
#    $T \mapsto -T$: two basins of the same size, one around $x$, one around $-x$.
# 2. The second basin is shallow: its lowest value, at the seam point $-k\,x/|x|$, is
#    $|x| - k = 0.75$, a small light-blue patch against the disc rather than a second deep
#    blue basin. $-x$ is at $2(|x| - k) = 1.5$, in the orange. The farther a plane is from the
#    origin, the less the seam matters for its neighbourhood.

# %% [markdown]
# ## Summary
#
# * The premetric is the shorter of a path around the invalid ball (straight, or tangent + arc +
#   tangent) and a path through the seam, which treats $z$ and $-z$ on the sphere as one point.
#   $d(z, -z) = 0$: the two votes of a plane through the origin are the same.
# * The distance to a point has two basins: around $x$, and against the disc at the seam point
#   opposite it, $-k\,x/\|x\|$. Only for a point near the seam is the second one around $-x$.
# * The paper's through term may cut through the ball; appendix A2 measures how little that, and
#   the fixed-$z$ shortcut of the authors' code, change the premetric.
# * `walk` moves particles across the seam without ever entering the ball, and the distance it
#   covers is the length of the move.
#
# Next: Langevin dynamics with this premetric and this walk, on the votes of real shapes.
