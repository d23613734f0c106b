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
# # Chapter 8 - Beyond reflections: rotations, translations, symmetrization, compression, sparse views
#
# **The question.** Everything so far found mirror planes. The paper claims the method is not
# tied to them: "extending the pipeline to other symmetry types is possible as long as a
# representative and bounded transformation space can be constructed", and "we only modify the
# transformation space we walk on". Is that true for rotations and translations? And once the
# symmetries are found, what are they good for - fixing an imperfect mesh, compressing a shape,
# reading an incomplete scan?
#
# **You will learn**
#
# * the translation and rotation spaces of `symlib.motions`: what a point pair votes for, the
#   premetric $\min(|x - y|, |x + y|)$, and why the found motions are completed to a group;
# * to detect the rotations of a star and of a hexagonal prism, and the translations of a row of
#   squares, with the same `symlib.detect`;
# * symmetrization: pull an imperfect mesh onto its detected plane, and measure the asymmetry
#   before and after;
# * compression by the first few modes: its size (the paper: 22% of the original) and its
#   reconstruction error;
# * detection on point clouds back-projected from 4, 6 and 8 views.
#
# **You need** Chapters 5 to 7. About 30 minutes.
#
# **Paper.** Section 5.2 (Applications: other symmetry types, shape fixing, shape compression)
# and the appendix on robustness to sparse reconstruction; Mitra, Guibas and Pauly 2007 for
# symmetrization.

# %%
# %matplotlib inline
import math
import time
from pathlib import Path

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import trimesh
from IPython.display import Image, Markdown, display

import symlib
from symlib import apps, viz
from symlib.exercises import check_fit_plane, check_rotation_from_pair
from symlib.kinds import KINDS
from symlib.metrics import normalized_planes, plane_distance
from symlib.motions import RotationSpace, TranslationSpace
from symlib.shapes import mesh_normalization, mesh_points, sample_polylines, sparse_view_points
from symlib.symmetry import rotation_matrix

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 72
RESULTS = Path("../results") if Path("../results").is_dir() else Path("results")
# Small settings for every live detection (the paper: 50 000 pairs, 200 particles). The exact
# engine compiles quickly, and the reflection runs share one compiled program (same vote count).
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
# are the products $R_a R_b$ of the strong rotations among them (section 1's prism needs one).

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
axes[1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
axes[0].set_title("star: " + axes[0].get_title(), fontsize="small")
axes[1].set_title("row of squares: " + axes[1].get_title(), fontsize="small")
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
library = [space2.to_motion(v) for v in votes[:200]]
print("decoded like the library:",
      np.allclose(angles[:200], [a for a, _, _ in library], atol=1e-5)
      and np.allclose(centres[:200], [c for _, c, _ in library], atol=1e-5))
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
axes[0].set_title("star: angles of the rotation votes", fontsize="small")
axes[1].scatter(*centres.T, s=1, alpha=0.2, color="0.4")
axes[1].scatter(*centre, marker="+", s=200, color="C3")
axes[1].set_xlim(-1.5, 1.5)
axes[1].set_ylim(-1.5, 1.5)
axes[1].set_aspect("equal")
axes[1].set_title("star: centres of the votes (normalized); + the detected centre",
                  fontsize="small")
t_votes = np.asarray(row_det.votes, dtype=float)
axes[2].scatter(*t_votes.T, s=1, alpha=0.2, color="0.4")
for s in row_det.symmetries[:3]:
    v = np.asarray(s.vector) / row_det.normalization.scale
    axes[2].scatter(*np.stack([v, -v]).T, marker="+", s=150, color="C3")
axes[2].set_aspect("equal")
axes[2].set_title("squares: translation votes q - p (normalized); + found, and their -t",
                  fontsize="small")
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
ax.set_title("hexagonal prism: " + ax.get_title(), fontsize="small")
ax.view_init(elev=20, azim=-60)

# %% [markdown]
# **Notice** the first eleven of the list, all with strength 0.93 or 0.94, are exactly the
# prism's eleven rotations: the five about its own axis (60.2, 120.0, 120.1, 179.3 and 60.0
# degrees: one $120°$ and one $60°$ are $240°$ and $300°$ read about $-u$) and the six half-turns
# across it. The half-turn about the axis through the centres of two opposite side faces at $150°$
# from the first vertex (rank 10) is not found by the dynamics at these small settings, and it is
# no power or root of another symmetry either: its square is the identity, and its roots ($90°$,
# $60°$, ... about the same axis) are no symmetries. Group completion finds it as a **product**:
# a half-turn across the axis followed by a rotation about it is another half-turn, turned by half
# that angle (`RotationSpace.products`, which multiplies the strongest verified rotations). At
# rank 12 comes a near miss, a rotation by $68.6°$ about the prism's axis (strength 0.83). A
# flat-faced solid offers many: a rotation by an odd angle maps most of a face onto a face, and at
# 3000 points the verification tolerance is coarse enough to let some through with a fairly high
# strength. As for reflections, the ranking carries the information, not the length of the list.
#
# ## 2. Symmetrization: fixing an imperfect mesh
#
# The paper takes a mesh from an image-to-mesh model, detects its planes and fixes it with Mitra,
# Guibas and Pauly's symmetrization (2007). `symlib.apps.symmetrize` is a simplified form:
#
# 1. pair every supported point $p$ with $q$, the shape's point nearest to its mirror image;
# 2. refit the plane to those pairs in closed form: the normal is the leading eigenvector of
#    $\sum_i (p_i - q_i)(p_i - q_i)^\top$ and the offset the mean of $n \cdot (p_i + q_i)/2$
#    (`symlib.apps.fit_plane`);
# 3. move each supported point half-way to the mirror image of its partner,
#    $p \leftarrow p + \frac{s}{2}(T(q) - p)$ with strength $s \in [0, 1]$.
#
# Unsupported points stay (Mitra et al. deform the whole shape smoothly; here they do not move).
# The **asymmetry** is the mean distance from each mirrored point to the nearest point of the
# shape (`apps.asymmetry`), in input units. Our stand-in for the generated mesh is the library
# chair, sheared and stretched on one side of its plane and noisy along its normals
# (`apps.asymmetric_mesh`), as in `benchmarks/run_apps.py`.

# %%
chair = symlib.load_shape("chair", n=2000, seed=SEED)
truth = chair.global_planes[0]
imperfect = apps.asymmetric_mesh(chair.mesh, truth, amount=0.08, noise=0.01, seed=SEED)
vertices = np.asarray(imperfect.vertices)
samples, _ = mesh_points(imperfect, n=2000, seed=SEED)
start = time.perf_counter()
chair_det = symlib.detect(samples, seed=SEED, **SMALL)
plane = chair_det.symmetries[0]
angle, offset = plane_distance(normalized_planes([plane], chair_det.normalization)[0],
                               normalized_planes([truth], chair_det.normalization)[0])
print(f"{len(vertices)} vertices; detection on 2000 surface samples in "
      f"{time.perf_counter() - start:.1f} s; the strongest plane is {angle:.1f} deg and {offset:.3f} "
      "(normalized) from the undeformed chair's plane")

scale = mesh_normalization(imperfect).scale
tol = apps.tolerance(vertices)
every = np.ones(len(vertices), dtype=bool)
print(f"\nasymmetry in normalized units (input / {scale:.3f}); tolerance {tol / scale:.4f}")
fixes = {}
print(f"{'support eps':>12s} {'passes':>6s} {'support':>7s} {'before':>7s} {'refit':>7s} {'after':>7s}"
      f" {'all before':>10s} {'all after':>9s}")
for widen, passes in ((1, 1), (1, 3), (3, 3)):
    fixed, res = apps.symmetrize_mesh(imperfect, plane, eps=widen * tol, iterations=passes,
                                      return_result=True)
    fixes[widen, passes] = res
    row = [apps.asymmetry(vertices, plane, support=res.support_mask),
           apps.asymmetry(vertices, res, support=res.support_mask),
           apps.asymmetry(res.points, res),
           apps.asymmetry(vertices, plane, support=every),
           apps.asymmetry(res.points, res, support=every)]
    print(f"{widen:>10d} x {passes:>6d} {res.support_mask.mean():7.2f} "
          + " ".join(f"{v / scale:7.4f}" for v in row[:3])
          + f" {row[3] / scale:10.4f} {row[4] / scale:9.4f}")


def show_asymmetry(ax, points, symmetry, title, vmax):
    """Points of a 3D shape coloured by their mirror asymmetry (input units) in one plane."""
    dist = apps.asymmetry(points, symmetry, support=np.ones(len(points), dtype=bool),
                          per_point=True)
    art = ax.scatter(*points.T, c=dist, s=0.5, cmap="viridis", vmin=0, vmax=vmax)
    ax.set_title(f"{title}\nmean {dist.mean() / scale:.4f} (normalized)", fontsize="small")
    ax.set_box_aspect(np.ptp(points, axis=0))
    ax.view_init(elev=15, azim=-70)
    return art


vmax = 0.05 * scale
fig = plt.figure(figsize=(13, 4.5))
show_asymmetry(fig.add_subplot(1, 3, 1, projection="3d"), vertices, plane, "imperfect", vmax)
for i, key in enumerate([(1, 3), (3, 3)]):
    art = show_asymmetry(fig.add_subplot(1, 3, i + 2, projection="3d"), fixes[key].points,
                         fixes[key], f"symmetrized ({key[0]} x tol, {key[1]} passes)", vmax)
_ = fig.colorbar(art, ax=fig.axes, shrink=0.6, label="mirror distance (input units)")

# %% [markdown]
# **Notice** re-fitting the plane alone ("refit") changes little: the deformation is not a misplaced
# plane. Moving the points does the work. With the default tolerance the most deformed parts (far
# from the plane, where the shear is largest) are not supported, so they are not moved, and the
# asymmetry over *all* vertices falls only from 0.0221 to 0.0142 (0.0121 with 3 passes); a 3 x wider
# support tolerance reaches 96% of the vertices and brings it to 0.0051. More passes settle pairs
# that were not mutual nearest neighbours: on the supported points the asymmetry is 0.0037 after one
# pass and 0.0010 after three. The committed table `results/apps.md` (Section 1) has the same study
# at the paper's detection sizes, with Mitra's detector beside ours.
#
# ### Exercise 2: the least-squares plane of mirror pairs
#
# Write `fit_mirror_plane(p, q, prior)` for paired points of shape (m, d) and a prior normal of
# shape (d,), returning `(normal, offset)`: the unit normal is the eigenvector of the largest
# eigenvalue of $D^\top D$ with $D = p - q$ (`np.linalg.eigh` sorts ascending), flipped if
# `normal @ prior < 0`; the offset is the mean of `normal @ (p_i + q_i) / 2`. Why the largest?
# A mirror pair's difference $p - q = 2(n \cdot p - o)\,n$ is parallel to the normal.

# %% tags=["solution"]
def fit_mirror_plane(p, q, prior):
    """Closed-form least-squares plane swapping each p with its q (Mitra et al. 2007)."""
    diff = np.asarray(p, dtype=float) - np.asarray(q, dtype=float)
    _, vectors = np.linalg.eigh(diff.T @ diff)
    normal = vectors[:, -1]
    if normal @ prior < 0:
        normal = -normal
    return normal, float(np.mean((p + q) @ normal) / 2)


# %%
check_fit_plane(fit_mirror_plane)

# %% [markdown]
# The library's `apps.fit_plane` is the same fit, with one refinement: pairs closer than a gap
# (they straddle the plane, where the noise sets their difference) are left out of the normal.
# Here is how the asymmetry falls with the strength $s$ of the move, on the chair's vertices
# (3 x tolerance, 3 passes):

# %%
strengths = np.linspace(0, 1, 6)
curve = [apps.asymmetry(apps.symmetrize(vertices, plane, s, eps=3 * tol, iterations=3).points,
                        fixes[3, 3], support=every) / scale for s in strengths]
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(strengths, curve, "o-")
ax.set_xlabel("strength s")
ax.set_ylabel("asymmetry, all vertices (normalized)")
ax.set_ylim(0, None)
ax.set_title("symmetrizing the chair by part of the move", fontsize="small")
fig.tight_layout()

# %% [markdown]
# ## 3. Compression by the detected modes
#
# "Using the first four significant modes, a reduction to only 22% of the original model size is
# achieved by removing redundant shape patches." `apps.compress` runs the sequential compression of
# Chapter 7 (`symlib.compression.compress`): each step applies the candidate plane that removes the most
# remaining points (a point goes when its mirror image lies within $\epsilon$ of a kept point). The
# compressed object stores the kept points, the planes in the order applied and, for each step,
# which of the points present are reflected; `apps.decompress` undoes the steps, last first,
# appending the reflections. It rebuilds the shape within $\epsilon$ as a set, not point for point:
# several removed points may share one source (a point within $\epsilon$ of each of their mirror
# images), and decoding reflects that source once, so fewer points come back than went in. The ratio
# is compressed bytes over original bytes; the error is the Hausdorff distance between decoded and
# input points (every input point within $\epsilon$ of a decoded one, and every decoded point within
# $\epsilon$ of an input one). The small planes matter here, so the detection keeps every plane
# whose region holds 2% of what chance leaves beyond it (`significance=0.02`; at these small
# settings the default, 10%, keeps the same three planes).

# %%
wall = symlib.load_shape("castle_wall", n=2000, seed=SEED)
start = time.perf_counter()
wall_det = symlib.detect(wall.points, seed=SEED, significance=0.02, **SMALL)
print(f"castle wall, 2000 points: {len(wall_det.symmetries)} planes in "
      f"{time.perf_counter() - start:.1f} s")
four = apps.compress(wall.points, wall_det, n_modes=4)
decoded = apps.decompress(four)
reflected = [int(mask.sum()) for mask in four.compressed.source_masks]
print(f"first 4 modes: ratio {four.ratio:.3f}, {len(four.compressed.retained)} of "
      f"{len(wall.points)} points kept, removed per step {list(four.compressed.n_removed)}, "
      f"error {four.error:.4f} <= eps {four.eps:.4f} (input units)")
print(f"decoded: {len(decoded)} points = {len(four.compressed.retained)} kept + reflections "
      f"per step {reflected}")
n_found = len(wall_det.symmetries)
modes = [m for m in (1, 2, 3, 4, 6, 8, 12, 16) if m < n_found] + [n_found]
ratios = [apps.compress(wall.points, wall_det, n_modes=m).ratio for m in modes]
truth_ratio = apps.compress(wall.points, wall.planes).ratio
print(f"all {len(wall_det.symmetries)} modes: ratio {ratios[-1]:.3f}; all {len(wall.planes)} "
      f"ground-truth planes: {truth_ratio:.3f}")


def show_compression(packed, ax, title):
    """The points a compression keeps, over the grey input."""
    ax.scatter(*wall.points.T, s=0.3, color="0.8")
    ax.scatter(*packed.compressed.retained.T, s=1, color="C0")
    ax.set_title(title, fontsize="small")
    ax.set_box_aspect(np.ptp(wall.points, axis=0))
    ax.view_init(elev=25, azim=-60)


fig = plt.figure(figsize=(14, 4))
ax = fig.add_subplot(1, 3, 1, projection="3d")
viz.plot_detection(wall_det, ax=ax, max_planes=4, point_size=1)
ax.get_legend().remove()
ax.set_title("the first 4 modes", fontsize="small")
ax.view_init(elev=25, azim=-60)
show_compression(four, fig.add_subplot(1, 3, 2, projection="3d"),
                 f"kept by the first 4: ratio {four.ratio:.2f}")
ax = fig.add_subplot(1, 3, 3)
ax.plot(modes, ratios, "o-", label="detected modes (this run)")
ax.axhline(truth_ratio, color="C2", ls="--", label="all ground-truth planes")
ax.axhline(0.22, color="C3", ls=":", label="paper, first 4 modes")
ax.set_xscale("log")
ax.set_xlabel("modes used")
ax.set_ylabel("compression ratio (lower is better)")
ax.set_ylim(0, 1)
ax.legend(fontsize="x-small", frameon=False)
fig.tight_layout()

# %% [markdown]
# **Notice** the first step, by the first mode (a global plane of the wall), removes 953 of the 2000
# points, close to half, the second 373 and the third 117. Only three planes pass at these small
# settings, even with the margin lowered: random pairs' planes already hold two thirds of this
# wall (`wall_det.params["chance_support"]`, 0.67), since every plane across its length slides
# the long faces onto themselves. The third is a local plane, horizontal, 0.07 from the towers'
# mid-height; the planes through the towers hold less than chance. So the curve stops at three
# modes (ratio 0.29), where the ten ground-truth planes reach 0.21. The 1443 removed points come
# back as 894 reflections, and the decoded set still lies within $\epsilon$ of the input. The ratio
# depends on the byte count and on $\epsilon$, not only on the planes, and our castle wall is a
# procedural stand-in for the paper's model: compare the shape of the curve, not the 22%. The
# committed run (`results/apps.md`, Section 2: 5000 points, the paper's detection sizes) uses a
# verification that differs from the current default and lets the towers' planes through.
#
# ## 4. Sparse views
#
# The appendix back-projects 4, 6 and 8 random depth maps of a shape and detects on the cloud:
# only the surfaces some camera saw are there. `apps.sparse_view_study` does this for a library
# shape and scores the planes against its ground truth. The full study (three shapes at the
# paper's detection sizes) takes minutes, so it is a command, `python benchmarks/run_apps.py`,
# which wrote the table and figure below.

# %%
report = (RESULTS / "apps.md").read_text()
display(Markdown(report[report.index("## 3. Sparse views"):]))
display(Image(filename=str(RESULTS / "apps_sparse.png"), width=900))

# %% [markdown]
# **Reading the table.** In the table committed with this chapter, *global recall* (the share of
# each shape's whole-shape planes among the detected ones) is 1 in every row, and the strongest
# plane is within a fraction of a degree of a true one at every view count. The weaker planes
# are less steady: the table's second plane is $0.1°$ off on the full surface but $1.4°$, $0.5°$
# (offset 0.045) and $4.6°$ off at 4, 6 and 8 views, and the chair's 4- and 6-view runs return
# planes $42°$ to $44°$ from any true one.
#
# The F1 does not fall with the views: the chair's sparse rows (0.286, 0.308) and the airplane's
# (0.500) score above their full-surface rows (0.182, 0.444). The F1 counts every returned plane
# against *all* the shape's planes, partial ones included (10 for the chair, 8 for the table, 6 for
# the airplane; strict protocol, Chapter 7), so it follows how many planes a run returns and how
# many of them match. The chair's full-surface run returns a single plane, 1 of its 10; the 4- and
# 6-view runs return 4 and 3, of which 2 match. The airplane's full-surface run returns three
# planes, and its second lies 0.078 in offset from the nearest true plane, beyond the strict 0.05
# (it counts under the loose protocol: F1 0.667); each sparse run returns two planes, both matched.
# The table matches 2 planes in every row, and its F1 falls from 0.286 to 0.200 only because the
# runs return more planes, 6 to 12. Each row is a separate detection on a separate cloud, so at
# these sizes the table shows no cost of the missing views beyond the weaker planes.
#
# What the cameras see: `sparse_view_points` casts a 64 x 64 grid of rays from each of a few
# random viewpoints and keeps the first hit of each ray.

# %%
table = symlib.load_shape("table", n=2000, seed=SEED)
fig = plt.figure(figsize=(14, 3.8))
for i, n_views in enumerate((4, 6, 8)):
    cloud = sparse_view_points(table.mesh, views=n_views, seed=SEED)
    ax = fig.add_subplot(1, 3, i + 1, projection="3d")
    ax.scatter(*cloud.T, s=0.3, color="C0")
    ax.set_box_aspect(np.ptp(cloud, axis=0))
    ax.set_title(f"table, {n_views} views: {len(cloud)} points", fontsize="small")
    ax.view_init(elev=25, azim=-60)

# %% [markdown]
# A small live recomputation: the table at 4 and 8 views with the small settings. The study
# draws its own cameras (one draw per view count, seeded from the seed and the count), so its
# clouds are not the ones drawn above but those of the committed table, with the same point
# counts; only the detection sizes differ.

# %%
start = time.perf_counter()
study = apps.sparse_view_study(table, views=(4, 8), seed=SEED, top=3, detect_kw=SMALL)
print(f"{time.perf_counter() - start:.1f} s")
for r in study:
    top = "; ".join(f"{a:.1f} deg / {o:.3f}" for a, o in r.top_error)
    print(f"table, {r.views} views: {r.n_points} points, {len(r.detection.symmetries)} planes, "
          f"global recall {r.global_recall:.2f}, F1 strict {r.strict['f1']:.3f}; top 3: {top}")
fig = plt.figure(figsize=(10, 4.3))
for i, r in enumerate(study):
    ax = fig.add_subplot(1, 2, i + 1, projection="3d")
    viz.plot_detection(r.detection, ax=ax, max_planes=3, point_size=1)
    ax.get_legend().remove()
    ax.set_title(f"table, {r.views} views: the top 3 of {len(r.detection.symmetries)}",
                 fontsize="small")
    ax.view_init(elev=25, azim=-60)

# %% [markdown]
# **Notice** with the small settings, too, the strongest plane is within a degree of a true one
# (0.7 degrees at 4 views, 0.1 at 8). At 4 views it is the only plane that passes (global recall
# 0.50), at 8 views both global planes do; every returned plane is matched, so the F1 follows the
# number of planes returned (1 and 2 of the table's 8 planes here; 7 and 12 returned in the
# committed table).
#
# ## 5. Try it
#
# **Symmetrization.** The chair's deformation and noise, and the strength of the move, as
# sliders. The mesh is rebuilt for each setting, but the plane is the one detected above, so the
# answer is immediate (a new detection would take a few seconds). The defaults are the settings
# of Section 2 (shear 0.08, noise 0.01, 3 x tolerance, 3 passes), so the first figure repeats its
# "all before" and "all after" columns.

# %%
def show_symmetrization(strength=1.0, amount=0.08, noise=0.01):
    """Symmetrize an imperfect chair by the detected plane; colour by mirror asymmetry."""
    mesh = apps.asymmetric_mesh(chair.mesh, truth, amount=amount, noise=noise, seed=SEED)
    points = np.asarray(mesh.vertices)
    out = apps.symmetrize(points, plane, strength, eps=3 * apps.tolerance(points), iterations=3)
    fig = plt.figure(figsize=(10, 4.3))
    show_asymmetry(fig.add_subplot(1, 2, 1, projection="3d"), points, plane,
                   f"shear {amount}, noise {noise}", vmax)
    art = show_asymmetry(fig.add_subplot(1, 2, 2, projection="3d"), out.points, out,
                         f"strength {strength}", vmax)
    fig.colorbar(art, ax=fig.axes, shrink=0.6, label="mirror distance (input units)")
    plt.show()


show_symmetrization()

# %%
_ = widgets.interact(
    show_symmetrization,
    strength=widgets.FloatSlider(min=0.0, max=1.0, step=0.1, value=1.0),
    amount=widgets.SelectionSlider(options=(0.0, 0.04, 0.08, 0.15), value=0.08),
    noise=widgets.SelectionSlider(options=(0.0, 0.005, 0.01, 0.02), value=0.01),
)

# %% [markdown]
# **Compression.** The castle wall by its first `n_modes` detected modes.

# %%
def show_modes(n_modes=4):
    """The castle wall compressed by its first n_modes detected planes."""
    packed = apps.compress(wall.points, wall_det, n_modes=n_modes)
    fig = plt.figure(figsize=(5.5, 4.3))
    show_compression(packed, fig.add_subplot(projection="3d"),
                     f"{n_modes} modes: ratio {packed.ratio:.3f}, {packed.n_steps} steps, "
                     f"error {packed.error:.3f}")
    plt.show()


show_modes()

# %%
_ = widgets.interact(show_modes, n_modes=widgets.IntSlider(min=1, max=len(wall_det.symmetries),
                                                           value=4))

# %% [markdown]
# ## Summary
#
# * Rotations and translations run on the same engine as reflections; only the space changes:
#   a translation vote is $q - p$, a rotation vote comes from a pair of points *with normals*,
#   both are identified with their antipode under $\min(|x - y|, |x + y|)$, and verified motions
#   are completed to their group.
# * Symmetrization pairs each point with the nearest mirror image, refits the plane in closed form
#   and moves pairs to exact mirror positions; the asymmetry drops where the support reaches.
# * Sequential compression by the first few modes removes most of a shape with many symmetries;
#   the decoded set lies within $\epsilon$ of the input, with fewer points, since one reflected
#   point can stand for several removed ones.
# * On sparse-view clouds the strongest plane survives and the global planes are found; the
#   weaker planes drift, and the strict F1 follows how many planes a run returns more than the
#   number of views.
#
# This is the last chapter: the paper's remaining experiments are the benchmark commands of
# Chapter 7 and `python benchmarks/run_apps.py`.
