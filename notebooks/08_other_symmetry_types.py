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
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Chapter 8 - Other symmetry types: rotations and translations
#
# **The question.** Everything so far found mirror planes. The paper claims the method is not
# tied to them: "extending the pipeline to other symmetry types is possible as long as a
# representative and bounded transformation space can be constructed", and "we only modify the
# transformation space we walk on". Is that true for rotations and translations, and how do
# rotations relate to the reflections of the earlier chapters?
#
# **You will learn**
#
# * the translation and rotation spaces of `symlib.motions`: what a point pair votes for, the
#   premetric $\min(|x - y|, |x + y|)$, and why the found motions are completed to a group;
# * to detect the rotations of a star and of a hexagonal prism, and the translations of a row of
#   squares, with the same `symlib.detect`;
# * how two reflections make a rotation (the Cartan-Dieudonné theorem, on which the paper builds
#   its rotation space).
#
# **You need** Chapters 3 to 5. About 30 minutes.
#
# **Paper.** Section 5.2 (Applications: other symmetry types).

# %%
# %matplotlib inline
import math
import time

import matplotlib.pyplot as plt
import numpy as np
import trimesh
from scipy.spatial import cKDTree

import symlib
from symlib import viz
from symlib.exercises import check_rotation_from_pair
from symlib.exercises.evaluation import check_rotation_from_reflections
from symlib.kinds import KINDS
from symlib.motions import RotationSpace, TranslationSpace, kabsch
from symlib.shapes import mesh_points, sample_polylines
from symlib.symmetry import reflect_points, rotation_matrix

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
# Small settings for every live detection (the paper: 50 000 pairs, 200 particles); the exact
# engine compiles quickly.
SMALL = dict(n_pairs=8000, n_particles=64, n_steps=40, engine="exact")


def describe(s):
    """One line for a detected symmetry of any kind."""
    if s.kind == "rotation":
        where = (f"centre {np.round(s.center, 3)}" if s.axis is None
                 else f"axis {np.round(s.axis, 3)} through {np.round(s.center, 2)}")
        what = f"rotation {math.degrees(s.angle):6.1f} deg, {where}"
    elif s.kind == "translation":
        what = f"translation {np.round(s.vector, 3)}"
    else:
        what = f"reflection normal {np.round(s.normal, 3)}, offset {s.offset:+.3f}"
    return f"{what}: support {s.support:.2f}, largest region {s.strength:.2f}"


# %% [markdown]
# ## 1. Other symmetry types: only the transformation space changes
#
# The reflection detector is a recipe with one shape-specific ingredient, the space:
#
# 1. sample point pairs; each votes for the transformation that maps one point onto the other,
#    embedded as a point $x$ of a space with a premetric $d$;
# 2. run annealed Langevin on the votes' kernel density (Chapters 3 and 4);
# 3. cluster the converged particles with DBSCAN on $d$, and verify each mode on the shape: the
#    share of points its transformation maps onto the shape (Chapter 5).
#
# `symlib.motions` supplies two new spaces; `symlib.detect(points, kind="translation")` or
# `kind="rotation"` runs the same steps on them, with the verification of motions in
# `symlib.motion_support`.
#
# **Translations** (`TranslationSpace`). The paper: "we directly extract vector displacement for
# every point pair". The pair $(p, q)$ votes for $t = q - p \in \mathbb{R}^d$. The pair $(q, p)$
# votes for $-t$, and the translation by $t$ and the one by $-t$ are the same symmetry (each maps
# one copy onto the other), so the premetric identifies antipodes:
#
# $$d(x, y) = \min(|x - y|,\ |x + y|).$$
#
# Pairs closer than $k$ (0.1, normalized units) are dropped: neighbours along a curve vote for
# $t \approx 0$ with a density that grows like $1/|t|$ - the analogue of the invalid ball.
#
# **Rotations** (`RotationSpace`). One pair of points does not determine a rotation (any centre on
# the bisector of $p q$ will do), but a pair of points *with normals* does. In 2D the angle is the
# angle from $n_p$ to $n_q$, and the centre sits on the bisector:
#
# $$\theta = \angle(n_p, n_q), \qquad c = \frac{p + q}{2} + \frac{1}{2}\cot\frac{\theta}{2}\, J(q - p),$$
#
# with $J$ the rotation by $+90°$. The vote is embedded in $\mathbb{R}^4$ as
# $x = (2L\cos\frac{\theta}{2},\ 2L\sin\frac{\theta}{2},\ s\,c_y,\ -s\,c_x)$ with
# $s = \operatorname{sign}\sin\frac{\theta}{2}$ and the lever arm $L = 1$ - the real part of a
# unit dual quaternion. The same rotation also appears as $-x$, so the same antipodal premetric
# is exactly right, and for rotations about one centre $|x - y| \approx L\,|\Delta\theta|$: the
# distance a point at unit distance from the centre moves, so one kernel size means the same for
# angles and centres. Near-identity rotations (below $2\arcsin(k/2L) = 14.4°$, $k = 0.25$) are
# dropped. (The paper builds its rotation space differently, from pairs of reflection planes by
# the Cartan-Dieudonné theorem; `symlib.motions`' docstring describes the embedding used here and
# why its premetric suits rotations.)
#
# **Group completion.** A verified rotation by $72°$ implies the ones by $144°$, $216°$ and
# $288°$, and a translation by $t$ the one by $2t$ where the shape continues. The powers (and, for
# rotations, the roots $\theta / j$) of the strongest verified motions are verified too, and so
# are the products $R_a R_b$ of the strong rotations among them (the prism below needs one).

# %%
for kind, space in (("translation", TranslationSpace), ("rotation", RotationSpace)):
    for dim, dflt in KINDS[kind].defaults.items():
        print(f"{kind:11s} {dim}D: kernel size {dflt.kernel_size}, k {dflt.k}, "
              f"votes in R^{space(dim).n_coords}")

star = symlib.load_shape("star", n=2000, seed=SEED)  # its centre is placed at (0.4, 0.7)
start = time.perf_counter()
star_det = symlib.detect(star.points, kind="rotation", seed=SEED, **SMALL)
print(f"\nstar: {time.perf_counter() - start:.1f} s, {star_det.params['n_votes']} votes "
      f"(PCA normals, unoriented: each pair votes twice), {len(star_det.symmetries)} rotations")
for s in star_det.symmetries[:6]:
    print("  ", describe(s))

squares = sample_polylines([np.array([[x, 0], [x + 1, 0], [x + 1, 1], [x, 1], [x, 0]])
                            for x in 1.6 * np.arange(4)], 2000, seed=SEED)
start = time.perf_counter()
row_det = symlib.detect(squares, kind="translation", seed=SEED, **SMALL)
print(f"\nfour unit squares, 1.6 apart: {time.perf_counter() - start:.1f} s, "
      f"{row_det.params['n_votes']} votes, {len(row_det.symmetries)} translations")
for s in row_det.symmetries[:4]:
    print("  ", describe(s))

fig, axes = plt.subplots(1, 2, figsize=(15, 4.2), gridspec_kw=dict(width_ratios=(1, 2.2)))
viz.plot_detection(star_det, ax=axes[0], max_planes=4, point_size=2)
viz.plot_detection(row_det, ax=axes[1], max_planes=3, point_size=2)
# All three translations start at the centroid along the same line: widen the axes to the end of
# the longest, draw the longer ones wider and underneath, and keep the end dots on top.
ends = squares.mean(axis=0)[0] + np.array([s.vector[0] for s in row_det.symmetries[:3]])
axes[1].set_xlim(right=ends.max() + 0.3)
for i, line in enumerate(axes[1].get_lines()):
    line.set_linewidth(2 + 2.5 * i)
    line.set_zorder(3 - 0.1 * i)
for dot in axes[1].collections[1:]:
    dot.set_zorder(4)
axes[1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="medium", frameon=False)
axes[0].set_title("star: " + axes[0].get_title(), fontsize="medium")
axes[1].set_title("row of squares: " + axes[1].get_title(), fontsize="medium")
fig.tight_layout()

# %% [markdown]
# **Notice** the star's four rotations by multiples of $72°$ all have support close to 1 and the
# same centre; what follows them is much weaker (an edge of one arm mapped onto an edge of
# another). For the squares, support and strength differ: the translation by the spacing maps 3
# of the 4 squares onto a neighbour (support 0.75), but its largest *connected* supported region
# is one square (drawn in red). The multiples $2t$, $3t$ are partial symmetries of 2 and 1
# square pairs. Each translation is a line from the centroid of the points to the centroid plus
# $t$ (the dot); the three lie along one line, so the longer ones are drawn wider, underneath.
# $-t$ is the same symmetry.
#
# ### The votes, decoded
#
# Where do those modes come from? Decoding each 2D rotation vote back to an angle and a centre is
# three lines of NumPy (the inverse of the embedding above); we check it against the library's
# `RotationSpace.to_motion` and then look at the space the particles walked on.

# %%
def decode_rotations(x):
    """Angles in [0, 2 pi) and centres (m, 2) of 2D rotation votes x (m, 4), normalized units."""
    s = np.where(x[:, 1] >= 0, 1.0, -1.0)
    angle = (2 * np.arctan2(s * x[:, 1], s * x[:, 0])) % (2 * np.pi)
    return angle, s[:, None] * np.stack([-x[:, 3], x[:, 2]], axis=1)


votes = np.asarray(star_det.votes, dtype=float)
angles, centres = decode_rotations(votes)
space2 = RotationSpace(2)
library = [space2.to_motion(v) for v in votes[:50]]
print("decoded like the library:",
      np.allclose(angles[:50], [a for a, _, _ in library], atol=1e-5)
      and np.allclose(centres[:50], [c for _, c, _ in library], atol=1e-5))
centre = star_det.normalization.to_normalized(np.asarray(star_det.symmetries[0].center)[None])[0]
near = np.linalg.norm(centres - centre, axis=1) < 0.05

fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
axes[0].hist(np.degrees(angles), bins=180, color="0.6", label="all votes")
axes[0].hist(np.degrees(angles[near]), bins=180, color="C3", label="centre within 0.05 of the star's")
for a in (72, 144, 216, 288):
    axes[0].axvline(a, color="k", lw=0.5, ls=":")
axes[0].set_xlabel("rotation angle of the vote (degrees)")
axes[0].set_ylabel("votes")
axes[0].set_yscale("log")
axes[0].legend(fontsize="x-small", frameon=False)
axes[0].set_title("star: angles of the rotation votes", fontsize="medium")
axes[1].scatter(*centres.T, s=1, alpha=0.2, color="0.4")
axes[1].scatter(*centre, marker="+", s=200, color="C3")
axes[1].set_xlim(-1.5, 1.5)
axes[1].set_ylim(-1.5, 1.5)
axes[1].set_aspect("equal")
axes[1].set_title("star: vote centres; + detected centre", fontsize="medium")
t_votes = np.asarray(row_det.votes, dtype=float)
axes[2].scatter(*t_votes.T, s=1, alpha=0.2, color="0.4")
for s in row_det.symmetries[:3]:
    v = np.asarray(s.vector) / row_det.normalization.scale
    axes[2].scatter(*np.stack([v, -v]).T, marker="+", s=150, color="C3")
axes[2].set_aspect("equal")
axes[2].set_title("squares: votes q - p; + found t, -t", fontsize="medium")
fig.tight_layout()

# %% [markdown]
# **Notice** the angles alone do not single out the symmetries: the star's edges have normals in
# only ten directions, $36°$ apart, so nearly every pair of points votes for a multiple of $36°$ (and an
# unoriented normal adds the candidate $180°$ away). What separates the symmetries is the centre:
# for most pairs it lies somewhere along the bisector of $p q$ (the lines in the middle panel),
# while the pairs that are images of each other under a rotation by a multiple of $72°$ all put
# it at the star's centre (red). Langevin looks for modes in the joint space of angle and centre,
# where only those votes pile up at one point. The translation votes, too, are mostly not
# symmetries: they fill a band as long as the row and as high as a square. Over it lie faint
# vertical stripes (pairs of vertical sides, which agree in $t_x$ whatever their heights) and a
# line at $t_y = 0$ (pairs on horizontal sides at the same height). The found translations (+)
# sit where that line crosses the stripes at multiples of the spacing, the only places where the
# votes pile up at a point. The band is symmetric about the origin because $t$ and $-t$ are both
# there; the hole in the middle is the dropped near-identity ball.
#
# ### Exercise 1: the rotation voted for by a pair of points with normals
#
# Write `rotation_from_pair(p, q, n_p, n_q)` for 2D arrays of shape (2,), returning
# `(angle, centre)`: the rotation that takes $p$ to $q$ and the unit normal $n_p$ to $n_q$.
# The angle is the signed angle from $n_p$ to $n_q$ (use `np.arctan2` of their cross and dot
# products), returned in $[0, 2\pi)$; the centre is
# $c = \frac{p + q}{2} + \frac{1}{2}\cot\frac{\theta}{2}\,J(q - p)$ with $J(x, y) = (-y, x)$.
# Why the bisector, and why $\cot$? The centre is equidistant from $p$ and $q$, and the chord
# $p q$ subtends the angle $\theta$ at it.

# %% tags=["solution"]
def rotation_from_pair(p, q, n_p, n_q):
    """Angle in [0, 2 pi) and centre (2,) of the rotation taking (p, n_p) to (q, n_q)."""
    theta = np.arctan2(n_p[0] * n_q[1] - n_p[1] * n_q[0], n_p @ n_q)
    chord = q - p
    centre = (p + q) / 2 + 0.5 / np.tan(theta / 2) * np.array([-chord[1], chord[0]])
    return theta % (2 * np.pi), centre


# %%
check_rotation_from_pair(rotation_from_pair)

# %% [markdown]
# ### A 3D rotation: the hexagonal prism
#
# In 3D a pure rotation moves every point and every vector perpendicularly to its axis $u$, so
# $u \perp q - p$ and $u \perp n_q - n_p$: $u \propto (q - p) \times (n_q - n_p)$. Projected on the
# plane perpendicular to $u$, the 2D construction above gives the angle and the point where the
# axis passes. A vote lives in $\mathbb{R}^7$ (a quaternion scaled by $2L$, and the moment of the
# axis line). Mesh normals are oriented, so each pair votes once.
#
# A hexagonal prism (trimesh's cylinder with 6 sections) in a generic pose has 11 rotational
# symmetries besides the identity: by $60°$, $120°$, $180°$, $240°$, $300°$ about its axis (the
# library reports angles in $[0°, 180°]$, so $240°$ about $u$ is $120°$ about $-u$), and 6
# half-turns about axes across it.

# %%
prism = trimesh.creation.cylinder(radius=1.0, height=1.5, sections=6)
pose = rotation_matrix(0.7, [1.0, 2.0, 0.5])
prism.apply_transform(np.block([[pose, np.array([[0.3], [-1.0], [2.0]])],
                                [np.zeros((1, 3)), np.ones((1, 1))]]))
prism_axis = pose[:, 2]
# The six two-fold axes across the prism, 30 deg apart: towards a vertex of the hexagon (trimesh
# puts the first at angle 0), then towards the centre of a side face, and so on.
two_fold = pose @ np.array([[math.cos(a), math.sin(a), 0.0]
                           for a in np.radians(30 * np.arange(6))]).T
prism_points, prism_normals = mesh_points(prism, n=3000, seed=SEED)
start = time.perf_counter()
prism_det = symlib.detect(prism_points, kind="rotation", normals=prism_normals, seed=SEED,
                          **dict(SMALL, n_pairs=10_000))
print(f"prism: {time.perf_counter() - start:.1f} s, {prism_det.params['n_votes']} votes, "
      f"{len(prism_det.symmetries)} rotations; the strongest 12:")
for s in prism_det.symmetries[:12]:
    across = abs(s.axis @ prism_axis)
    where = "about the prism's axis" if across > 0.99 else (
        "across the axis" if across < 0.05 else f"axis {math.degrees(math.acos(across)):.0f} deg off")
    print(f"  {math.degrees(s.angle):6.1f} deg {where:22s} strength {s.strength:.2f}")
print("the six half-turns across the axis, by their rank in the whole list:")
for j, u in enumerate(two_fold.T):
    ranks = [r + 1 for r, s in enumerate(prism_det.symmetries)
             if abs(s.angle - math.pi) < math.radians(2)
             and abs(s.axis @ u) > math.cos(math.radians(2))]
    through = "opposite side edges" if j % 2 == 0 else "opposite face centres"
    print(f"  through {through:21s} ({30 * j:3d} deg): {ranks or 'not found'}")

fig = plt.figure(figsize=(7, 5))
ax = fig.add_subplot(projection="3d")
viz.plot_detection(prism_det, ax=ax, max_planes=6, point_size=2)
ax.set_title("hexagonal prism: " + ax.get_title(), fontsize="medium")
ax.view_init(elev=20, azim=-60)

# %% [markdown]
# **Notice** the first eleven of the list, all with strength 0.94 or 0.95, are exactly the
# prism's eleven rotations: the five about its own axis (60.0, 119.5, 179.3, 119.9 and 60.1
# degrees: one $120°$ and one $60°$ are $240°$ and $300°$ read about $-u$) and the six half-turns
# across it. The half-turn about the axis through the centres of two opposite side faces at $150°$
# from the first vertex (rank 9) is not found by the dynamics at these small settings, and it is
# no power or root of another symmetry either: its square is the identity, and its roots ($90°$,
# $60°$, ... about the same axis) are no symmetries. Group completion finds it as a **product**:
# a half-turn across the axis followed by a rotation about it is another half-turn, turned by half
# that angle (`RotationSpace.products`, which multiplies the strongest verified rotations). At
# rank 12 comes a near miss, a rotation by $46.6°$ about the prism's axis (strength 0.69). A
# flat-faced solid offers many: a rotation by an odd angle maps most of a face onto a face, and at
# 3000 points the verification tolerance is coarse enough to let some through with a fairly high
# strength. As for reflections, the ranking carries the information, not the length of the list.

# %% [markdown]
# ## 2. Two reflections make a rotation
#
# The paper builds its rotation space from the reflections it already has: by the
# Cartan-Dieudonné theorem every rotation is the product of two reflections,
# $R = T_2 T_1$. The star above has five mirror axes through its centre, $36°$ apart
# (`star.planes`, in input units), and its rotations are products of pairs of them.
#
# **Predict, then run.** Reflect the star in its axis 0 and then in axis 1 (the next one, $36°$
# further counter-clockwise); then in axis 0 and then axis 2; then in axis 1 and then axis 0.
# Each result is a rigid motion that maps the star onto itself. By what angle does each turn the
# plane, about which point, and does the order of the two reflections matter? Write down your
# guesses, then run the cell: it reflects the points twice and recovers the motion with a
# least-squares fit (`symlib.motions.kabsch`).

# %%
axes_of_star = [(np.asarray(p.normal), float(p.offset)) for p in star.planes]
turns = [math.degrees(math.atan2(n[1], n[0])) % 180 for n, _ in axes_of_star]
print("directions of the star's axis normals (degrees, mod 180):", np.round(turns, 1))
tree = cKDTree(star.points)
for first, second in ((0, 1), (0, 2), (1, 0)):
    twice = reflect_points(reflect_points(star.points, *axes_of_star[first]),
                           *axes_of_star[second])
    rot, shift = kabsch(star.points, twice)
    centre = np.linalg.solve(np.eye(2) - rot, shift)
    angle = math.degrees(math.atan2(rot[1, 0], rot[0, 0])) % 360
    on_star = np.mean(tree.query(twice)[0] < 0.01)
    print(f"axis {first}, then axis {second}: rotation by {angle:5.1f} deg about "
          f"{np.round(centre, 3)}; {on_star:.0%} of the images within 0.01 of the star")

# A flag (an asymmetric mark) on one arm, reflected in axis 0 and then in axis 1.
flag = np.array([[0.0, 0.0], [0.0, 0.5], [0.25, 0.42], [0.0, 0.34]]) * 0.6 + [0.75, 0.9]
once = reflect_points(flag, *axes_of_star[0])
both = reflect_points(once, *axes_of_star[1])
fig, ax = plt.subplots(figsize=(5.5, 5))
ax.scatter(*star.points.T, s=1, color="0.75")
for (n, o), colour, name in ((axes_of_star[0], "C0", "axis 0"), (axes_of_star[1], "C1", "axis 1")):
    foot = n * o
    along = np.array([-n[1], n[0]])
    ax.plot(*np.stack([foot - 1.6 * along, foot + 1.6 * along]).T, color=colour, lw=1,
            label=name)
for shape, colour, name in ((flag, "k", "flag"), (once, "C0", "reflected in axis 0"),
                            (both, "C1", "then in axis 1")):
    ax.fill(*shape.T, color=colour, alpha=0.7, label=name)
ax.set_aspect("equal")
ax.set_xlim(-1.0, 1.8)
ax.set_ylim(-0.7, 2.1)
ax.legend(fontsize="small", frameon=False, loc="lower left")
ax.set_title("two reflections: a rotation about the centre", fontsize="medium")
fig.tight_layout()

# %% [markdown] tags=["answer"]
# Each product is a rotation about the star's centre $(0.4, 0.7)$, the one point on both axes:
# axes 0 then 1 turn the plane by $72°$, twice the $36°$ between the axes; axes 0 then 2 by
# $144°$, twice $72°$; and axes 1 then 0 by $288°$, that is $-72°$: swapping the order undoes
# the rotation instead of repeating it. All the images land on the star (100%), since each
# product of two symmetries is a symmetry. In the figure the black flag, reflected in axis 0
# (blue, now mirror-reversed), and then in axis 1 (orange, the right way round again), has
# turned by $72°$ about the centre. A product of two reflections keeps orientation, so it is a
# rotation, and the angle it turns by does not depend on where the point was: this is why the
# paper can represent rotations through pairs of its reflection planes.

# %% [markdown]
# ### Exercise 2: the rotation made by two reflections
#
# Write `rotation_from_reflections(n1, o1, n2, o2)` for two lines $n_i \cdot x = o_i$ in 2D
# (unit normals of shape (2,), scalar offsets) that are not parallel, returning
# `(angle, centre)`: the rotation $x \mapsto T_2(T_1(x))$, reflecting first in line 1; the
# angle counter-clockwise in $[0, 2\pi)$, the centre of shape (2,). The cell above measured the
# answer on the star; here you derive it for any two lines. Two things to work out: which point
# does neither reflection move, and what does the linear part
# $(I - 2 n_2 n_2^\top)(I - 2 n_1 n_1^\top)$ do to the direction at angle $\phi$? (Write
# $n_i = (\cos\alpha_i, \sin\alpha_i)$: a reflection in a line sends the direction $\phi$
# to $2\beta - \phi$, with $\beta$ the direction of the line.) The check compares your
# rotation, applied to random points, with the points reflected twice.

# %% tags=["solution"]
def rotation_from_reflections(n1, o1, n2, o2):
    """Angle in [0, 2 pi) and centre (2,) of the rotation x -> T2(T1(x)) of two 2D reflections."""
    between = np.arctan2(n1[0] * n2[1] - n1[1] * n2[0], n1 @ n2)  # from n1 to n2
    centre = np.linalg.solve(np.stack([n1, n2]), np.array([o1, o2]))
    return (2 * between) % (2 * np.pi), centre


# %%
check_rotation_from_reflections(rotation_from_reflections)

# %% [markdown]
# Two parallel lines are the limit case: their product moves every point by twice the distance
# between them, along the normal - a translation. So reflections, rotations and translations
# are one family of rigid motions, and what `symlib` changes from one to the next is only the
# space the votes live in and its premetric.
#
# ## Summary
#
# * Rotations and translations run on the same engine as reflections; only the space changes:
#   a translation vote is $q - p$, a rotation vote comes from a pair of points *with normals*,
#   both are identified with their antipode under $\min(|x - y|, |x + y|)$, and verified motions
#   are completed to their group (powers, roots and, for the prism, products).
# * The votes themselves are mostly not symmetries; the modes appear where many votes agree on
#   angle *and* centre (or on a whole vector $t$).
# * Two reflections in lines that meet make a rotation about their intersection by twice the angle
#   between them (Cartan-Dieudonné); the order sets its sign. Two parallel lines make a
#   translation.
#
# Next, Chapter 9 puts the detected planes to work: symmetrization, compression and sparse
# views.
