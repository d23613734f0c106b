# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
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
# * how the paper's through term compares with a strictly valid one and with the fixed-$z$
#   shortcut of the authors' code - measured on random pairs;
# * the walk across the seam (the paper's stepping figure, Algorithm 3).
#
# **You need** Chapter 2, and plane geometry (tangents to a circle). About 30 minutes.
#
# **Paper.** Section 3.3 ("Distance of Reflective Symmetry", "Stepping in the Transformation
# space"), Figures geodesic and step, Algorithms 2 and 3 in the appendix.

# %%
# %matplotlib inline
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np

from symlib import viz
from symlib.exercises import check_outside_distance, check_through_distance
from symlib.space import ReflectionSpace, geodesic, outside_distance, through_distance, walk

SEED = 0
rng = np.random.default_rng(SEED)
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
check_outside_distance(outside_path_length)

# %% [markdown]
# ## 2. The distance to one point (the paper's geodesic figure)
#
# `symlib.viz.plot_geodesic` colours every point of the space by its premetric distance to a
# reference point $x$ (black): blue is close, red is far; the disc is blank. The white dot is $-x$.

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
for ax, ref in zip(axes, ([0.7, 0.35], [0.32, 0.05], [0.0, 0.9]), strict=True):
    viz.plot_geodesic(ref, K, ax=ax, extent=1.2)

# %% [markdown]
# **Notice**
#
# * Far from the disc, the distance grows like the Euclidean one, except behind the disc, where
#   paths must bend around it.
# * A second blue basin opens against the disc on the side opposite $x$, around the seam point
#   $-k\,x/\|x\|$: from there the path through the seam is the short one, of length only
#   $\|x\| - k$ at that point. It is not a basin around $-x$: the white dot is at distance
#   $2(\|x\| - k)$, in the yellow region for the references off the circle (left, right). Only
#   for a reference near the circle (middle, $\|x\| \approx 1.08\,k$) is $-x$ as close as that
#   basin, deep blue like $x$, and the map nearly symmetric under $T \mapsto -T$ close to the
#   disc.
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
check_through_distance(through_brute_force)

# %% [markdown]
# ## 3. Three through terms, measured
#
# The paper's through term has a flaw: when the segment from $x$ to $-y$ passes through the disc,
# the minimum is $\|x + y\|$ (take $z$ on that segment), the length of a path that partly runs
# *inside* the invalid disc. `symlib.space` offers three versions (`through=`):
#
# * `"paper"`: $\min_z \|x - z\| + \|y + z\|$, as written;
# * `"valid"`: both legs must stay outside, $\min_z d_{out}(x, z) + d_{out}(-z, y)$; always
#   $\ge$ paper, equal wherever the segment $x \to -y$ clears the disc;
# * `"fixed"`: the authors' released code does not minimise over $z$; it uses the radial projection
#   $z = k\,x/\|x\|$. Any fixed $z$ gives an upper bound of the minimum.
#
# On 20000 random pairs with $k \le \|x\|, \|y\| \le k + 1.5$:

# %%
def random_votes(n, k, spread=1.5):
    direction = rng.normal(size=(n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return (direction * rng.uniform(k, k + spread, (n, 1))).astype(np.float32)


x, y = random_votes(20000, K), random_votes(20000, K)
terms = {mode: np.asarray(through_distance(x, y, K, through=mode)) for mode in ("paper", "valid", "fixed")}
outside = np.asarray(outside_distance(x, y, K))
full = {mode: np.minimum(t, outside) for mode, t in terms.items()}
tol = 1e-5

over = terms["fixed"] > terms["paper"] + tol
excess = terms["fixed"] - terms["paper"]
print(f"fixed z over-estimates the through term on {over.mean():.1%} of pairs, "
      f"by {excess[over].mean():.3f} on average ({(excess / terms['paper'])[over].mean():.1%}), "
      f"at most {excess.max():.3f}")
print(f"... and changes the premetric d itself on {(full['fixed'] > full['paper'] + tol).mean():.1%}"
      f" of pairs (where the through term is the shorter one)")
differ = terms["valid"] > terms["paper"] + tol
print(f"paper != valid through term on {differ.mean():.1%} of pairs; the premetric d differs on "
      f"{(full['valid'] > full['paper'] + tol).mean():.2%}, by at most "
      f"{(full['valid'] - full['paper']).max():.3f}")
print(f"the through term is the shorter one on {(terms['paper'] < outside).mean():.1%} of pairs")

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
for ax, mode in zip(axes, ("paper", "valid", "fixed"), strict=True):
    viz.plot_geodesic([0.45, 0.2], K, through=mode, ax=ax, extent=1.0)

# %% [markdown]
# **Notice**
#
# * The fixed-$z$ shortcut over-estimates the through term on almost every pair, by a few percent
#   on average, and that error reaches the premetric wherever the seam path is the shorter one.
#   The heat maps above do not show it: the three panels look alike, since the differences (a few
#   hundredths on average, at most 0.13) are smaller than the spacing of the contours, and each
#   panel has its own colour scale (the `"fixed"` one reaches a little higher), so shades cannot
#   be compared across panels. The printed numbers are the evidence; the maps show that the three
#   variants give the same two basins.
# * Paper and valid through terms differ on about a quarter of the pairs, but hardly ever where it
#   matters: when the segment $x \to -y$ crosses the disc, the outside path is usually shorter
#   anyway, so the premetric differs on a fraction of a percent of pairs.
#
# ## 4. Walking across the seam (the paper's stepping figure)
#
# A Langevin step moves a particle $x$ by a displacement $v$. If the straight move $x + v$ enters
# the disc, `symlib.space.walk` (Algorithm 3) stops it at the first seam point $Y$ ($\|Y\| = k$)
# and continues the rest of the move $r$ from the glued point $-Y$, with its tangential part
# flipped: $r' = 2 (r\cdot m) m - r$, $m = Y / k$. A plane that turns through the origin keeps
# turning the same way, so seen from $-Y$ the tangential motion is mirrored.

# %%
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
# ## Summary
#
# * The premetric is the shorter of a path around the invalid ball (straight, or tangent + arc +
#   tangent) and a path through the seam, which treats $z$ and $-z$ on the sphere as one point.
#   $d(z, -z) = 0$: the two votes of a plane through the origin are the same.
# * The distance to a point has two basins: around $x$, and against the disc at the seam point
#   opposite it, $-k\,x/\|x\|$. Only for a point near the seam is the second one around $-x$.
# * The paper's through term may cut through the ball; a strictly valid version changes the
#   premetric on only a fraction of a percent of random pairs. The fixed-$z$ shortcut
#   over-estimates the through term on almost every pair.
# * `walk` moves particles across the seam without ever entering the ball, and the distance it
#   covers is the length of the move.
#
# Next: Langevin dynamics with this premetric and this walk, on the votes of real shapes.
