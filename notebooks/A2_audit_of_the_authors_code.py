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
# # Appendix A2 - Audit of the authors' code: three through terms
#
# *A maintainer's appendix, outside the numbered chapters: it documents a choice `symlib` made
# and the measurements behind it. Read Chapter 3 first.*
#
# **The question.** The premetric of Chapter 3 is the minimum of an *outside* term and a
# *through* term. The paper writes the through term as a minimum over the seam,
# $\min_{\|z\| = k} \|x - z\| + \|y + z\|$. That formula has a flaw, and the authors' released
# code computes something else again. How much do the variants differ, and where?
#
# `symlib.space` offers the three versions (`through=`):
#
# * `"paper"`: $\min_z \|x - z\| + \|y + z\|$, as written. When the segment from $x$ to $-y$
#   passes through the disc, the minimum is $\|x + y\|$ (take $z$ on that segment): the length of
#   a path that partly runs *inside* the invalid disc.
# * `"valid"`: both legs must stay outside, $\min_z d_{out}(x, z) + d_{out}(-z, y)$. Always
#   $\ge$ paper, and equal wherever the segment $x \to -y$ clears the disc.
# * `"fixed"`: the released code does not minimise over $z$; it uses the radial projection
#   $z = k\,x/\|x\|$. Any fixed $z$ gives an upper bound of the minimum, so fixed $\ge$ paper.
#
# `symlib` uses `"paper"` by default (the formula of the paper, and the cheapest exact one).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from symlib import viz
from symlib.space import geodesic, outside_distance, through_distance

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
K = 0.3  # radius of the invalid disc, the paper's 2D value
MODES = ("paper", "valid", "fixed")

# %% [markdown]
# ## 1. Measured on random pairs
#
# 20000 random pairs with $k \le \|x\|, \|y\| \le k + 1.5$, uniform in angle and radius. For each
# variant, the through term alone and the premetric $d$ (the minimum with the outside term).

# %%
def random_votes(n, k, spread=1.5):
    """n random points of the space with k <= |x| <= k + spread, uniform in angle and radius."""
    direction = rng.normal(size=(n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return (direction * rng.uniform(k, k + spread, (n, 1))).astype(np.float32)


x, y = random_votes(20000, K), random_votes(20000, K)
terms = {mode: np.asarray(through_distance(x, y, K, through=mode)) for mode in MODES}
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
fig, ax = plt.subplots(figsize=(6.5, 4))
shorter = terms["paper"] < outside
ax.hist((full["fixed"] - full["paper"])[shorter], bins=50, color="tab:red", alpha=0.7,
        label="fixed - paper")
ax.hist((full["valid"] - full["paper"])[shorter], bins=50, color="tab:blue", alpha=0.7,
        label="valid - paper")
ax.set_yscale("log")
ax.set_xlabel("difference of the premetric d")
ax.set_ylabel("pairs")
ax.set_title("where the through term is the shorter one")
_ = ax.legend()

# %% [markdown]
# **Notice**
#
# * The fixed-$z$ shortcut over-estimates the through term on 99.3% of the pairs, by 0.055 on
#   average (3.4%) and at most 0.131. The error reaches the premetric on 43.0% of the pairs:
#   nearly all of the 43.4% where the through path is the shorter one. In the histogram those
#   differences have a peak near zero and then spread out fairly evenly up to about 0.13.
# * Paper and valid through terms differ on 24.5% of the pairs, but hardly ever where it matters:
#   when the segment $x \to -y$ crosses the disc, the outside path is usually shorter anyway, so
#   the premetric differs on only 0.23% of the pairs, by at most 0.029; in the histogram almost
#   all of the valid - paper differences are in the first bin.
#
# ## 2. Where on the map
#
# The premetric to one reference point $x = (0.45, 0.2)$ over the space, for the three variants.
# Side by side, the maps look alike:

# %%
REF = np.array([0.45, 0.2], np.float32)
fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
for ax, mode in zip(axes, MODES, strict=True):
    viz.plot_geodesic(REF, K, through=mode, ax=ax, extent=1.0)

# %% [markdown]
# **Notice** the three panels show the same two basins, around $x$ and against the disc opposite
# it, and look alike: the differences (a few hundredths) are smaller than the spacing of the
# contours, and each panel has its own colour scale (the `"fixed"` one reaches a little
# higher), so shades cannot be compared across panels.
#
# The differences from the paper's variant, each on its own colour scale centred at zero (red:
# the variant is longer than the paper's; neither is ever shorter). Mind the two scales:

# %%
g = np.linspace(-1.0, 1.0, 200, dtype=np.float32)
grid = np.stack(np.meshgrid(g, g), axis=-1)
maps = {mode: np.asarray(geodesic(grid, REF, K, through=mode), dtype=float) for mode in MODES}
inside = np.linalg.norm(grid, axis=-1) < K
diffs = {mode: np.where(inside, np.nan, maps[mode] - maps["paper"]) for mode in ("valid", "fixed")}
fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
for ax, (mode, diff) in zip(axes, diffs.items(), strict=True):
    limit = float(np.nanmax(np.abs(diff)))
    image = ax.imshow(diff, origin="lower", extent=(-1, 1, -1, 1), cmap="RdBu_r",
                      vmin=-limit, vmax=limit)
    fig.colorbar(image, ax=ax, label="difference of the premetric")
    ax.scatter(*REF, color="k", s=40, zorder=5)
    ax.add_patch(plt.Circle((0, 0), K, fill=False, color="k"))
    ax.set_title(f"d('{mode}') - d('paper'): at most {np.nanmax(diff):.3f}")
    print(f"{mode:5s} - paper on the map: largest {np.nanmax(diff):.3f}, mean {np.nanmean(diff):.4f}, "
          f"non-zero (> 1e-4) on {(np.nan_to_num(diff) > 1e-4).mean() / (~inside).mean():.1%} "
          "of the cells")

# %% [markdown]
# **Notice**
#
# * `"valid"` differs from `"paper"` on only 0.2% of the cells, two small spots against the
#   disc (up to 0.009), where the paper's through path would cut through the disc and the
#   outside path is not much longer.
# * `"fixed"` is longer than `"paper"` on 48% of the cells, by 0.026 on average and up to 0.121,
#   in two lobes on the far side of the disc: the region where the through path is the shorter
#   one. It agrees with `"paper"` on the near side (the outside path wins there, and both
#   variants share it) and along a narrow white band in the direction of $-x$, where the
#   radial projection $z = k\,x/\|x\|$ happens to be the best seam point.
#
# ## 3. A cross-section
#
# Along the circle of radius 0.9 around the origin, which crosses both red lobes of the
# `"fixed"` map, the three premetrics as curves of the angle of the point $y$:

# %%
angle = np.linspace(-180.0, 180.0, 721)
ring = (0.9 * np.stack([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))], axis=1)
        ).astype(np.float32)
curves = {mode: np.asarray(geodesic(ring, REF, K, through=mode)) for mode in MODES}
fig, ax = plt.subplots(figsize=(8, 4))
for mode, style in zip(MODES, ("-", "--", ":"), strict=True):
    ax.plot(angle, curves[mode], style, lw=2, label=mode)
ax.axvline(np.degrees(np.arctan2(REF[1], REF[0])), color="k", lw=0.8)
ax.set_xlabel("angle of y on the circle |y| = 0.9 (degrees; the black line is x's direction)")
ax.set_ylabel("d(x, y)")
ax.set_title("premetric to x = (0.45, 0.2) along the circle |y| = 0.9")
_ = ax.legend()
for mode in ("valid", "fixed"):
    gap = curves[mode] - curves["paper"]
    print(f"{mode:5s} - paper on the circle: largest {gap.max():.3f} at {angle[gap.argmax()]:.0f} "
          "degrees")

# %% [markdown]
# **Notice** on this circle `"valid"` and `"paper"` coincide (the largest gap prints as 0.000),
# while `"fixed"` runs above them on the far side of the disc, by up to 0.110 at -79 degrees. All
# three agree near the direction of $x$ (the black line), where the outside path is the shorter
# one, and at about -156 degrees, the direction of $-x$.
#
# ## 4. What symlib does
#
# `symlib` keeps `through="paper"` as the default: it is the paper's formula, it has a closed form
# (the minimum over the seam is Alhazen's reflection problem, Chapter 3's Exercise 2), and a
# strictly valid path would change the premetric on a fraction of a percent of pairs. `"valid"`
# is there for readers who want only paths outside the invalid region, and `"fixed"` to
# reproduce the released code, whose distances are too long wherever the seam path is the
# short one. `tests/test_premetric.py` checks that paper <= valid <= fixed, and that paper and
# valid differ where a leg crosses the ball.
