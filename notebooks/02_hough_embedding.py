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
# # Chapter 2 - Votes in a Hough-like transformation space
#
# **The question.** Chapter 1 found modes of a cloud of votes. Where do the votes of a symmetry
# detector come from, and in which space should they live so that Langevin dynamics can walk on
# them?
#
# **You will learn**
#
# * how every pair of points of a shape votes for the one reflection that swaps it;
# * the Hesse normal form $(n, l)$ of a plane, and why it is bounded for a bounded shape;
# * the paper's embedding $T = n\,(\mathrm{sign}(l)\,k + l)$: what the shift by $k$ is for, and the
#   ambiguity it leaves at $l = 0$ (the "seam" of Chapter 3);
# * what the votes of letters look like, and how noise on the shape blurs them.
#
# **You need** Chapter 1, and vectors and dot products. About 35 minutes.
#
# **Paper.** Section 2.2 (reflection across a hyperplane, voting) and Section 3.2 ("Transformation
# Space of Reflective Symmetry"), eq. (sym_emb).

# %%
# %matplotlib inline
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np

from symlib import viz
from symlib.exercises import check_embed
from symlib.exercises.foundations import check_reflect_across_vote
from symlib.library import load_shape
from symlib.shapes import add_noise, glyph_points, normalize
from symlib.space import ReflectionSpace, embed, to_plane
from symlib.symmetry import reflect_points

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100

# %% [markdown]
# ## 1. Every pair votes for a plane
#
# The reflection in the plane $\{y : n \cdot y = l\}$ (a line in 2D) with unit normal $n$ maps
# $y \mapsto y - 2 (n\cdot y - l)\, n$ (paper Section 2.2). Two distinct points $p$ and $q$ are
# swapped by exactly one reflection: the perpendicular bisector of the segment, with
#
# $$ n(p, q) = \frac{p - q}{\|p - q\|}, \qquad l(p, q) = \tfrac12 (p + q) \cdot n(p, q). $$
#
# On a symmetric shape, every pair of mirror points votes for the same plane, so that plane gets
# many votes; all other pairs scatter their votes. Below, a normalized letter A (centred at its
# centre of mass and scaled into $[-1, 1]^2$, paper Section 4.5), and the bisectors of six random
# pairs and of one mirror pair. For the mirror pair we take, among the points at least 0.4 from
# the axis $x = 0$, the one whose mirror image $(-x, y)$ has the closest sample.

# %%
letter, _ = normalize(glyph_points("A", n=600, seed=SEED))
pairs = rng.choice(len(letter), size=(6, 2), replace=False)
p, q = letter[pairs[:, 0]], letter[pairs[:, 1]]
normals = (p - q) / np.linalg.norm(p - q, axis=1, keepdims=True)
offsets = (0.5 * (p + q) * normals).sum(axis=1)

# a mirror pair: the sample whose image in the axis x = 0 has the nearest sample
images = reflect_points(letter, [1.0, 0.0], 0.0)
gaps = np.linalg.norm(letter[:, None] - images[None], axis=-1)  # gaps[i, j] = |y_i - image_j|
far = np.abs(letter[:, 0]) >= 0.4
first = np.argmin(np.where(far, gaps.min(axis=0), np.inf))
pm, qm = letter[first], letter[gaps[:, first].argmin()]
n_m = (pm - qm) / np.linalg.norm(pm - qm)
l_m = 0.5 * (pm + qm) @ n_m
planes = [(n, o) for n, o in zip(normals, offsets, strict=True)] + [(n_m, l_m)]
print(f"mirror pair {pm.round(4)} and {qm.round(4)}: normal {n_m.round(6)}, offset {l_m:.1e}, "
      f"tilt from the axis {np.degrees(np.arccos(abs(n_m[0]))):.4f} degrees")

ax = viz.plot_shape(letter, planes)
ax.scatter(*np.concatenate([p, q, [pm, qm]]).T, color="k", s=18, zorder=5)
ax.set_title("bisectors of 6 random pairs (colours)\nand of a mirror pair (pink, on x = 0)")
plt.show()

# %% [markdown]
# **Notice** the mirror pair is the two dots at the feet of the A, far apart on either side of the
# axis. Its bisector (pink, the last colour) is the vertical line $x = 0$, the A's axis: the printed normal is
# $(1, 0)$ and the offset $3 \cdot 10^{-5}$, because the two points mirror each other up to a
# mismatch of about $10^{-4}$, and since they are far apart that mismatch barely turns the normal (section 4 returns to this: the error of $n$ grows like
# mismatch / pair distance, so close mirror pairs vote less precisely). The random pairs'
# bisectors go anywhere. One pair is a poor vote; detecting symmetries means finding the planes
# that *many* pairs agree on.
#
# ## 2. The $(n, l)$ form is bounded - and ambiguous
#
# A plane has two Hesse forms, $(n, l)$ and $(-n, -l)$. Orienting the normal away from the origin
# ($l \ge 0$) fixes one of them - except when $l = 0$: a plane through the origin has two normals,
# $n$ and $-n$, and neither is "away from the origin".
#
# The form is **bounded**: for points with $\|p\|, \|q\| \le r$, $|l| = |\tfrac12 (p+q) \cdot n| \le
# r$, and $\|n\| = 1$. Since the normalized shape lies in $[-1, 1]^d$, all votes have
# $|l| \le \sqrt d$: the space Langevin walks on is compact, unlike the 7-dimensional spaces of
# earlier methods.
#
# Storing $(n, l)$ needs $d + 1$ numbers for a $d$-dimensional family. The paper instead stores the
# point $n\,l$... almost: with $T = n\,l$ every plane through the origin would map to $T = 0$, all
# the same point. The fix is to push each plane out by $k$ along its normal (paper eq. sym_emb):
#
# $$ T(p, q) = n \,\big(\mathrm{sign}(l)\, k + l\big), \qquad \|T\| = k + |l| \ge k. $$
#
# For $l < 0$ this is $(-n)(k + |l|)$: the normal flipped to point away from the origin. So every
# plane is one point outside the open ball of radius $k$ (the *invalid region*), the distance from
# the origin tells the offset and the direction the normal. Planes through the origin land on the
# sphere $\|T\| = k$, and there the ambiguity remains: $T$ and $-T$ are the same plane.

# %%
space = ReflectionSpace(2, k=0.3)
a, b = np.array([0.6, 0.2]), np.array([-0.6, -0.2])  # their bisector passes through the origin
print("T(a, b) =", np.asarray(space.embed(a, b)), "  T(b, a) =", np.asarray(space.embed(b, a)))
c, d = np.array([0.9, 0.4]), np.array([-0.3, 0.0])  # a bisector with l > 0
print("T(c, d) =", np.asarray(space.embed(c, d)), "  T(d, c) =", np.asarray(space.embed(d, c)))
print("|T(c, d)| - k = l =", float(np.linalg.norm(space.embed(c, d)) - space.k))

# %% [markdown]
# **Notice** swapping a pair does not change its vote when $l \neq 0$ (both $n$ and $l$ flip sign),
# but for the pair through the origin it gives the antipodal point: the same line, two points of
# the circle $\|T\| = k$.
#
# ### Exercise 1: embed point pairs
#
# Write `embed_pairs(p, q, k)`: for arrays `p`, `q` of shape (n, d) return the (n, d) array of
# votes $T = n\,(\mathrm{sign}(l)\,k + l)$, with $n = (p - q)/\|p - q\|$, $l = \tfrac12(p + q)\cdot n$,
# and $\mathrm{sign}(0) = +1$ (careful: `np.sign(0)` is 0). Assume $p \neq q$.

# %% tags=["solution"]
def embed_pairs(p, q, k):
    """Votes T = n (sign(l) k + l) of point pairs (paper eq. sym_emb), shape (n, d)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    normal = (p - q) / np.linalg.norm(p - q, axis=-1, keepdims=True)
    offset = (0.5 * (p + q) * normal).sum(axis=-1)
    shift = np.where(offset >= 0, k, -k)
    return normal * (shift + offset)[..., None]


# %%
_ = check_embed(embed_pairs)

# %% [markdown]
# ### Exercise 2: reflect a shape across a vote
#
# A mode of the votes is only a candidate; to test it, the detector reflects the shape across the
# plane the mode stands for and sees whether the shape lands on itself. Write
# `reflect_across_vote(points, vote, k)`: for points of shape (n, d) and one vote $T$ of shape
# (d,) with $\|T\| \ge k$, return the (n, d) array of the points reflected in the plane that $T$
# stands for. Nothing above inverts the embedding for you: work out from
# $T = n\,(\mathrm{sign}(l)\,k + l)$ which unit normal and which offset give back $T$ (any one of
# the plane's two Hesse forms will do), then apply the reflection of section 1. Check your
# inversion on the printed $T(c, d)$ above before you write code. The check also asks that a pair
# is swapped by the reflection across its own vote, including a plane through the origin.

# %% tags=["solution"]
def reflect_across_vote(points, vote, k):
    """Reflect points (n, d) in the plane that the vote (d,) stands for, with k the shift."""
    points, vote = np.asarray(points, dtype=float), np.asarray(vote, dtype=float)
    radius = np.linalg.norm(vote)
    normal, offset = vote / radius, radius - k
    return points - 2.0 * (points @ normal - offset)[:, None] * normal


# %%
_ = check_reflect_across_vote(reflect_across_vote)

# %% [markdown]
# ## 3. The votes of letters
#
# `ReflectionSpace(2, k).pair_votes(points, n_pairs, seed)` draws random pairs and embeds them. We
# draw 4000 pairs from 400 points of four letters and plot the votes, with the letters' known axes
# (from `symlib.library`) as black crosses. To place a known plane we embed a pair that it swaps:
# $p = (l + \tfrac12)\, n$ and $q = (l - \tfrac12)\, n$.

# %%
def known_axes(letter, k, n=400):
    """Known axes of a normalized letter as points of the reflection space (both T and -T)."""
    shape = load_shape(f"letter/{letter}/DejaVu Sans", n=n, seed=SEED)
    _, normalization = normalize(shape.points)
    marks = []
    for plane in shape.planes:
        normal, offset = normalization.plane_to_normalized(plane.normal, plane.offset)
        t = np.asarray(embed((offset + 0.5) * normal, (offset - 0.5) * normal, k))
        marks += [t, -t] if abs(offset) < 0.02 else [t]  # near the seam, both copies
    return np.array(marks).reshape(-1, 2)


def letter_votes(letter, k=0.3, noise=0.0, n_points=400, n_pairs=4000):
    points, _ = normalize(glyph_points(letter, n=n_points, seed=SEED))
    points = add_noise(points, noise, seed=SEED)
    votes, _ = ReflectionSpace(2, k).pair_votes(points, n_pairs, seed=SEED)
    return points, np.asarray(votes)


fig, axes = plt.subplots(2, 4, figsize=(15, 7.5))
for col, name in enumerate("AHOF"):
    points, votes = letter_votes(name)
    viz.plot_shape(points, ax=axes[0, col])
    axes[0, col].set_title(f"letter {name}")
    viz.plot_votes(votes, 0.3, ax=axes[1, col], extent=1.5, particles=known_axes(name, 0.3))

# %% [markdown]
# **Notice**
#
# * The letters' axes pass through (almost) the centre of mass, so their votes pile up on the
#   circle $\|T\| = k$, at $(\pm k, 0)$ for a vertical axis and $(0, \pm k)$ for a horizontal one.
#   Each mode appears **twice**, at $T$ and $-T$: the seam's ambiguity. A Euclidean distance would
#   call them far apart; Chapter 3's premetric treats them as one.
# * The bright rays are not symmetries: pairs on one straight edge all have their normal along
#   that edge and differ only in offset, so their votes line up on a ray from the circle. F has no
#   axis, only rays and the curves of pairs between two edges.
# * Every vote is outside the disc, and inside the circle of radius $k + \sqrt 2$.
#
# Votes map back to lines with `symlib.space.to_plane`. The densest cell of a histogram of the A's
# votes is *not* its axis:

# %%
points, votes = letter_votes("A", n_pairs=20000)
counts, xe, ye = np.histogram2d(votes[:, 0], votes[:, 1], bins=60, range=[[-1.5, 1.5]] * 2)
i, j = np.unravel_index(np.argmax(counts), counts.shape)
densest = np.array([0.5 * (xe[i] + xe[i + 1]), 0.5 * (ye[j] + ye[j + 1])])
axis = known_axes("A", 0.3)[0]
lines = [tuple(np.asarray(a) for a in to_plane(t, 0.3)) for t in (densest, axis)]
for name, t, (normal, offset) in zip(("densest cell", "known axis"), (densest, axis), lines,
                                     strict=True):
    print(f"{name:12s} T = {t.round(3)}: normal {normal.round(3)}, offset {float(offset):.3f}")
ax = viz.plot_shape(points, lines, labels=["densest histogram cell", "known axis"])
ax.set_title("two votes mapped back to lines")
plt.show()

# %% [markdown]
# **Notice** the densest cell is the foot of the ray of the left leg's straight edges (its normal
# is along the leg), and its line is no symmetry of the A. Counting votes in fixed cells is fooled
# by straight strokes and by the axis mode being split in two across the seam. This is why the
# method needs a distance that glues $T$ to $-T$ (Chapter 3), mode seeking with a kernel rather
# than bins, and a check of each mode on the shape.
#
# ### Predict, then run: an off-centre A
#
# The axis mode is split in two only because the A's axis passes through the origin. Shift the
# normalized A by 0.3 to the right, so that its axis becomes the line $x = 0.3$, and draw the
# same 20000 pairs. Predict where the axis votes go and how many copies of the mode there are,
# then run the cell: it counts the votes within 0.03 of $(\pm k, 0)$ and of $(\pm(k + 0.3), 0)$,
# before and after the shift.

# %%
centred, _ = normalize(glyph_points("A", n=400, seed=SEED))
for shift in (0.0, 0.3):
    shifted_votes, _ = ReflectionSpace(2, 0.3).pair_votes(centred + [shift, 0.0], 20000, seed=SEED)
    near = {f"({sign * r:+.1f}, 0)": int((np.linalg.norm(np.asarray(shifted_votes)
                                                         - [sign * r, 0.0], axis=1) < 0.03).sum())
            for r in (0.3, 0.6) for sign in (1, -1)}
    print(f"A shifted by {shift:.1f}: votes within 0.03 of", near)

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answer.** After the shift the axis is the plane with $n = (1, 0)$ and $l = 0.3$, so its votes
# go to $T = n\,(k + l) = (0.6, 0)$, and only there: 199 votes within 0.03 of $(0.6, 0)$ and 2 of
# $(-0.6, 0)$. Centred, the same pairs had split the mode into 126 votes at $(0.3, 0)$ and 128 at
# $(-0.3, 0)$. With $l > 0$, swapping a pair flips both $n$ and $l$ and gives the same $T$, so
# there is one copy. The few votes left near $(\pm 0.3, 0)$ after the shift come from other
# pairs whose bisectors pass near the new origin.
#
# ## 4. Noise on the shape blurs the votes
#
# The paper's robustness study perturbs the normalized points with Gaussian noise of standard
# deviation 0.01 to 0.05 (Section 4.5). A mirror pair of noisy points no longer votes exactly for
# the axis: the error of $n$ grows like (noise / pair distance), so the mode spreads, most for
# close pairs.

# %%
fig, axes = plt.subplots(1, 4, figsize=(15, 4))
for ax, level in zip(axes, (0.0, 0.01, 0.03, 0.05), strict=True):
    _, votes = letter_votes("A", noise=level, n_pairs=20000)
    viz.plot_votes(votes, 0.3, ax=ax, extent=1.5, bins=90)
    ax.set_title(f"A, noise {level:g}")

# %% [markdown]
# **Notice** at noise 0.05 the two copies of the axis mode are wide smudges, and the stroke curves
# have faded into a background. A mode-seeker with a small kernel finds many spurious bumps in
# such a density; this is where Chapter 1's annealed Langevin helps.
#
# ## 5. Try it
#
# The figure is drawn once with the defaults; then the sliders pick the letter, $k$ and the noise
# (a preview with 300 points and 3000 pairs).

# %%
def show_votes(letter="A", k=0.3, noise=0.0):
    """A letter and its votes in the 2D reflection space, with the invalid disc of radius k."""
    points, votes = letter_votes(letter, k=k, noise=noise, n_points=300, n_pairs=3000)
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4.2))
    viz.plot_shape(points, ax=left)
    viz.plot_votes(votes, k, ax=right, extent=k + 1.3)
    right.set_title(f"votes of {letter}, k = {k:g}, noise = {noise:g}")
    plt.show()


show_votes()

# %%
_ = widgets.interact(
    show_votes,
    letter=widgets.Dropdown(options=list("ABCDEHIKMOTUVWXY"), value="A"),
    k=widgets.FloatSlider(value=0.3, min=0.05, max=1.0, step=0.05),
    noise=widgets.FloatSlider(value=0.0, min=0.0, max=0.05, step=0.005, readout_format=".3f"),
)

# %% [markdown]
# **Guided questions** (move the sliders, then open our answers)
#
# 1. Keep the A and set $k$ to 0.05. Where are the two copies of the axis mode now, and what has
#    happened to the votes of the other planes through or near the origin?
# 2. Set $k$ to 1.0. The figure is zoomed out to fit; what has changed in the *shape* of the
#    vote cloud, and what does a larger $k$ buy a kernel of fixed size?

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answers.**
#
# 1. At $(\pm 0.05, 0)$, only 0.1 apart, on either side of a disc that is now a dot. Every plane
#    with a small offset has $\|T\| = k + |l|$ close to 0.05 whatever its normal, so the votes
#    of all such planes crowd into a small region around the origin: two planes through the
#    origin at an angle $\theta$ are only $k\,\theta$ apart along the circle, so at $k = 0.05$
#    the axis mode, the foot of the rays and the stroke curves run together near the centre.
# 2. The pattern is the same, pushed out radially: each vote moves by $k$ along its own
#    direction, so the axis copies sit at $(\pm 1, 0)$, the rays start on the circle of radius 1,
#    and the cloud becomes a ring between radius 1 and about $1 + \sqrt 2$. Planes through the
#    origin at an angle $\theta$ are now $k\,\theta = \theta$ apart, so a kernel of fixed size
#    separates planes of different directions much better; the price is that the votes are spread
#    over a longer circle, so each mode is less dense (fewer votes per unit area).

# %% [markdown]
# ## Summary
#
# * A pair $(p, q)$ votes for its bisector plane, $n = (p - q)/\|p - q\|$,
#   $l = \tfrac12 (p + q)\cdot n$; mirror pairs agree, other pairs scatter.
# * The Hesse form is bounded for a bounded shape. The embedding $T = n(\mathrm{sign}(l)k + l)$
#   turns each plane into one point with $\|T\| = k + |l| \ge k$: no vote falls inside the ball of
#   radius $k$.
# * The price: a plane through the origin is two points, $T$ and $-T$ on the sphere $\|T\| = k$.
#   Symmetry axes of centred shapes sit exactly there.
# * Noise on the shape blurs the modes, most for close pairs.
#
# Next, in Chapter 3: a distance on this space that knows $T$ and $-T$ on the sphere are the same
# plane, and how to walk across that seam.
