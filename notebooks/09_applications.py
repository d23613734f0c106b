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
# # Chapter 9 - Applications: symmetrization, compression, sparse views
#
# **The question.** Once the symmetries of a shape are found, what are they good for? The paper
# shows three uses: fixing an imperfect mesh, compressing a shape, and reading an incomplete
# scan. How well does each work with the planes `symlib.detect` returns?
#
# **You will learn**
#
# * symmetrization: pull an imperfect mesh onto its detected plane, and measure the asymmetry
#   before and after;
# * compression by the first few modes: its size (the paper: 22% of the original), its
#   reconstruction error, and how the decoder rebuilds the shape;
# * detection on point clouds back-projected from 4, 6 and 8 views.
#
# **You need** Chapters 5 and 7. About 30 minutes.
#
# **Paper.** Section 5.2 (Applications: shape fixing, shape compression) and the appendix on
# robustness to sparse reconstruction; Mitra, Guibas and Pauly 2007 for symmetrization.

# %%
# %matplotlib inline
import time
from pathlib import Path

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import symlib
from symlib import apps, viz
from symlib.exercises import check_fit_plane
from symlib.exercises.evaluation import check_decompress
from symlib.metrics import normalized_planes, plane_distance
from symlib.shapes import mesh_normalization, mesh_points, sparse_view_points
from symlib.symmetry import reflect_points

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
RESULTS = Path("../results") if Path("../results").is_dir() else Path("results")
# Small settings for every live detection (the paper: 50 000 pairs, 200 particles). The exact
# engine compiles quickly, and the runs share one compiled program (same vote count).
SMALL = dict(n_pairs=8000, n_particles=64, n_steps=40, engine="exact")

# %% [markdown]
# ## 1. Symmetrization: fixing an imperfect mesh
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
    ax.set_title(f"{title}\nmean {dist.mean() / scale:.4f} (normalized)", fontsize="medium")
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
# asymmetry over *all* vertices falls only from 0.0173 to 0.0090 (0.0068 with 3 passes); a 3 x wider
# support tolerance reaches all of the vertices and brings it to 0.0020. More passes settle pairs
# that were not mutual nearest neighbours: on the supported points the asymmetry is 0.0037 after one
# pass and 0.0010 after three. The committed table `results/apps.md` (Section 1) has the same study
# at the paper's detection sizes, with Mitra's detector beside ours.
#
# ### Exercise 1: the plane that best swaps the pairs
#
# Step 2 above needs a plane from pairs $(p_i, q_i)$ that are only nearly mirror images of each
# other. Write `fit_mirror_plane(p, q, prior)` for paired points of shape (m, d) and a prior
# normal of shape (d,), returning `(normal, offset)`: the plane in which the pairs are closest
# to mirror images, with the unit normal oriented so that `normal @ prior >= 0`. Work it out from
# an exact pair first. In which direction does $p - q$ point, and where does the midpoint
# $(p + q)/2$ lie? For noisy pairs, take the unit $n$ that agrees best with all the differences
# at once, in the sense of the largest $\sum_i (n \cdot (p_i - q_i))^2$: what is that maximum,
# over unit vectors, of a quadratic form? (`np.linalg.eigh` may help.) The check compares your
# plane with `apps.fit_plane` on noisy pairs in 2D and 3D.

# %% tags=["solution"]
def fit_mirror_plane(p, q, prior):
    """Closed-form least-squares plane swapping each p with its q (Mitra et al. 2007)."""
    diff = np.asarray(p, dtype=float) - np.asarray(q, dtype=float)
    _, vectors = np.linalg.eigh(diff.T @ diff)  # ascending: the last is the leading one
    normal = vectors[:, -1]
    if normal @ prior < 0:
        normal = -normal
    return normal, float(np.mean((p + q) @ normal) / 2)


# %%
check_fit_plane(fit_mirror_plane)

# %% [markdown]
# The leading eigenvector of $D^\top D$ ($D = p - q$, one difference a row) is the answer: an exact
# pair's difference $p - q = 2(n \cdot p - o)\,n$ is parallel to the normal, and the midpoint
# lies on the plane, so the offset is the mean of $n \cdot (p_i + q_i)/2$. The library's
# `apps.fit_plane` is the same fit, with one refinement: pairs closer than a gap (they straddle
# the plane, where the noise sets their difference) are left out of the normal.
#
# **Predict, then run.** The move of step 3 with strength $s$ takes each supported point a
# fraction $s/2$ of the way to the mirror image of its partner. For an exact mutual pair, the
# mirror distance after the move is $(1 - s)$ times the one before. The cell below symmetrizes
# the chair's vertices (3 x tolerance, 3 passes) at $s = 0, 0.2, \ldots, 1$ and prints the
# asymmetry over all vertices. Before you run it: will the asymmetry fall along a straight line
# from $s = 0$ to $s = 1$, faster at first, or slower at first - and will it reach 0 at $s = 1$?

# %%
strengths = np.linspace(0, 1, 6)
curve = [apps.asymmetry(apps.symmetrize(vertices, plane, s, eps=3 * tol, iterations=3).points,
                        fixes[3, 3], support=every) / scale for s in strengths]
print("strength:  ", "  ".join(f"{s:6.1f}" for s in strengths))
print("asymmetry: ", "  ".join(f"{a:6.4f}" for a in curve))
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(strengths, curve, "o-", label="symmetrized")
ax.plot(strengths[[0, -1]], np.array(curve)[[0, -1]], ":", color="0.5", label="straight line")
ax.set_xlabel("strength s")
ax.set_ylabel("asymmetry, all vertices (normalized)")
ax.set_ylim(0, None)
ax.legend(fontsize="medium", frameon=False)
ax.set_title("symmetrizing the chair by part of the move", fontsize="medium")
fig.tight_layout()

# %% [markdown] tags=["answer"]
# Very nearly a straight line: from 0.0172 at $s = 0$ to 0.0020 at $s = 1$, each step of 0.2
# removing 0.0026 to 0.0032, the first a little less than the others (0.0146 at $s = 0.2$, just
# above the dotted line). Most moved pairs follow the $(1 - s)$ law of a mutual pair; the curve
# bends slightly because a point's nearest mirror partner is not always the point that pairs
# with it, and that is also why it stops short of 0: at 3 x the tolerance every vertex is
# supported (the table above: support 1.00), yet the supported vertices keep 0.0017 after the
# full move (the table's last row).

# %% [markdown]
# ## 2. Compression by the detected modes
#
# "Using the first four significant modes, a reduction to only 22% of the original model size is
# achieved by removing redundant shape patches." `apps.compress` runs the sequential compression of
# Chapter 7 (`symlib.compression.compress`): each step applies the candidate plane that removes the most
# remaining points (a point goes when its mirror image lies within $\epsilon$ of a kept point). The
# compressed object stores the kept points, the planes in the order applied and, for each step,
# which of the points present are reflected; `apps.decompress` undoes the steps, appending the
# reflections (Exercise 2 below asks how). It rebuilds the shape within $\epsilon$ as a set, not point for point:
# several removed points may share one source (a point within $\epsilon$ of each of their mirror
# images), and decoding reflects that source once, so fewer points come back than went in. The ratio
# is compressed bytes over original bytes; the error is the Hausdorff distance between decoded and
# input points (every input point within $\epsilon$ of a decoded one, and every decoded point within
# $\epsilon$ of an input one). The small planes matter here, so the detection keeps every plane
# whose region holds 2% of what chance leaves beyond it (`significance=0.02`; at these small
# settings the default, 10%, also keeps four).

# %%
wall = symlib.load_shape("castle_wall", n=2000, seed=SEED)
start = time.perf_counter()
wall_det = symlib.detect(wall.points, seed=SEED, significance=0.02, **SMALL)
print(f"castle wall, 2000 points: {len(wall_det.symmetries)} planes in "
      f"{time.perf_counter() - start:.1f} s")
print(f"chance support {wall_det.params['chance_support']:.2f}; the planes: "
      + "; ".join(f"normal {np.round(s.normal, 2)}, offset {s.offset:.2f}, support {s.support:.2f}"
                  for s in wall_det.symmetries))
n_found = len(wall_det.symmetries)
four = apps.compress(wall.points, wall_det, n_modes=4)  # the paper's four, or all there are
decoded = apps.decompress(four)
reflected = [int(mask.sum()) for mask in four.compressed.source_masks]
print(f"first {min(4, n_found)} modes: ratio {four.ratio:.3f}, {len(four.compressed.retained)} of "
      f"{len(wall.points)} points kept, removed per step {list(four.compressed.n_removed)}, "
      f"error {four.error:.4f} <= eps {four.eps:.4f} (input units)")
print(f"decoded: {len(decoded)} points = {len(four.compressed.retained)} kept + reflections "
      f"per step {reflected}")
modes = [m for m in (1, 2, 3, 4, 6, 8, 12, 16) if m < n_found] + [n_found]
ratios = [apps.compress(wall.points, wall_det, n_modes=m).ratio for m in modes]
truth_ratio = apps.compress(wall.points, wall.planes).ratio
print(f"all {len(wall_det.symmetries)} modes: ratio {ratios[-1]:.3f}; all {len(wall.planes)} "
      f"ground-truth planes: {truth_ratio:.3f}")


def show_compression(packed, ax, title):
    """The points a compression keeps, over the grey input."""
    ax.scatter(*wall.points.T, s=0.3, color="0.8")
    ax.scatter(*packed.compressed.retained.T, s=1, color="C0")
    ax.set_title(title, fontsize="medium")
    ax.set_box_aspect(np.ptp(wall.points, axis=0))
    ax.view_init(elev=25, azim=-60)


fig = plt.figure(figsize=(14, 4))
ax = fig.add_subplot(1, 3, 1, projection="3d")
viz.plot_detection(wall_det, ax=ax, max_planes=4, point_size=1)
ax.get_legend().remove()
ax.set_title(f"the first {min(4, n_found)} modes", fontsize="medium")
ax.view_init(elev=25, azim=-60)
show_compression(four, fig.add_subplot(1, 3, 2, projection="3d"),
                 f"kept by them: ratio {four.ratio:.2f}")
ax = fig.add_subplot(1, 3, 3)
ax.plot(modes, ratios, "o-", label="detected modes (this run)")
ax.axhline(truth_ratio, color="C2", ls="--", label="all ground-truth planes")
ax.axhline(0.22, color="C3", ls=":", label="paper, first 4 modes")
ax.set_xticks(modes)
ax.set_xlabel("modes used")
ax.set_ylabel("compression ratio (lower is better)")
ax.set_ylim(0, 1)
ax.legend(fontsize="small", frameon=False)
fig.tight_layout()

# %% [markdown]
# **Notice** the first step, by a global plane of the wall (its thickness mid-plane), removes 976
# of the 2000 points, close to half, the second 432, the third 73 and the fourth 32. Only four
# planes pass at these small settings, even with the margin lowered: random pairs' planes already
# hold two thirds of this wall (`wall_det.params["chance_support"]`, 0.67), since every plane
# across its length slides the long faces onto themselves. The third is horizontal (normal
# $(0, 0, 1)$, at height 1.24, the towers' mid-height) and maps 80% of the points, the fourth is
# parallel to the length mid-plane through a tower (71%); the other planes through the towers
# hold less than chance. So the curve stops at four modes (ratio 0.26), where the ten
# ground-truth planes reach 0.21. The 1513 removed points come back as 951 reflections, and the
# decoded set still lies within $\epsilon$ of the input. The ratio
# depends on the byte count and on $\epsilon$, not only on the planes, and our castle wall is a
# procedural stand-in for the paper's model: compare the shape of the curve, not the 22%.
# `results/apps.md` (Section 2) has the same study on 5000 points at the paper's detection
# sizes.
#
# ### Exercise 2: decoding a compression
#
# Write `decode(retained, planes, source_masks)` that rebuilds the points from the three arrays
# a compression stores (`four.compressed.retained`, `.planes` and `.source_masks` above): the
# points kept verbatim, shape (k, d); the planes `[*unit_normal, offset]` in the order the
# compressor applied them, shape (s, d + 1); and for each step a boolean mask that says which
# points to reflect. Each mask has one entry per point the *decoder* holds at the moment it
# undoes that step, so first work out in which order the steps must be undone, and what the
# decoder holds at each of them (print the mask lengths of `four.compressed` to test your idea).
# Return the decoded points in the library's order: the retained ones, then the reflections in
# the order you append them. The check compares your function with `symlib.compression.decompress`
# on compressions of 2D and 3D point sets with one to three planes.

# %% tags=["solution"]
def decode(retained, planes, source_masks):
    """The points (n', d) rebuilt from a sequential compression, undoing its last step first."""
    out = np.asarray(retained, dtype=float)
    d = out.shape[1]
    for plane, mask in zip(planes[::-1], source_masks[::-1], strict=True):
        out = np.concatenate([out, reflect_points(out[mask], plane[:d], plane[d])])
    return out


# %%
check_decompress(decode)

# %% [markdown]
# The compressor removes points step by step, so the last step's sources are among the points
# that survive every step; the decoder starts from those (the retained ones), undoes the last
# step first, and each earlier step's mask is as long as the retained points plus all the
# reflections appended so far.
#
# ## 3. Sparse views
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
# plane is within 0.3 degrees of a true one at every view count but one (the chair from 6 views,
# 0.8 degrees). The weaker planes are less steady: the table's third plane, found at 4 and 6
# views only, is $0.2°$ and $2.9°$ off, and every chair run returns one plane about $45°$ from
# any true one.
#
# The F1 does not fall with the views: the chair's 4-view row (0.375), the table's 4- and 6-view
# rows (0.545) and the airplane's sparse rows (0.667) score above their full-surface rows (0.267,
# 0.400, 0.600). The F1 counts every returned plane against *all* the shape's planes, partial ones
# included (10 for the chair, 8 for the table, 6 for the airplane; strict protocol, Chapter 7), so
# it follows how many planes a run returns and how many of them match: the chair's full-surface
# run returns 5 planes, its sparse runs 6, 5 and 2. The table returns and matches its 2 global
# planes in every row, and a third, matched, at 4 and 6 views. Each row is a separate detection
# on a separate cloud, so at these sizes the table shows no cost of the missing views.
#
# What the cameras see: `sparse_view_points` casts a 64 x 64 grid of rays from each of a few
# random viewpoints and keeps the first hit of each ray.

# %%
table = symlib.load_shape("table", n=2000, seed=SEED)
cloud = sparse_view_points(table.mesh, views=4, seed=SEED)
fig = plt.figure(figsize=(10, 4))
for i, (pts, title) in enumerate(((table.points, f"table: {len(table.points)} surface samples"),
                                  (cloud, f"table, 4 views: {len(cloud)} points"))):
    ax = fig.add_subplot(1, 2, i + 1, projection="3d")
    ax.scatter(*pts.T, s=0.3, color="C0")
    ax.set_box_aspect(np.ptp(pts, axis=0))
    ax.set_title(title, fontsize="medium")
    ax.view_init(elev=25, azim=-60)

# %% [markdown]
# **Notice** the 4-view cloud is not a uniform sample: its points lie on the scan lines of the
# depth maps, and only on the faces some camera saw.
#
# A small live recomputation: the table at 4 views with the small settings. The study draws its
# own cameras (one draw per view count, seeded from the seed and the count), so its cloud is not
# the one drawn above but that of the committed table's 4-view row, with the same point count;
# only the detection sizes differ.

# %%
start = time.perf_counter()
study = apps.sparse_view_study(table, views=(4,), seed=SEED, top=3, detect_kw=SMALL)
print(f"{time.perf_counter() - start:.1f} s")
for r in study:
    top = "; ".join(f"{a:.1f} deg / {o:.3f}" for a, o in r.top_error)
    print(f"table, {r.views} views: {r.n_points} points, {len(r.detection.symmetries)} planes, "
          f"global recall {r.global_recall:.2f}, F1 strict {r.strict['f1']:.3f}; top 3: {top}")
fig = plt.figure(figsize=(5.5 * len(study), 4.3))
for i, r in enumerate(study):
    ax = fig.add_subplot(1, len(study), i + 1, projection="3d")
    viz.plot_detection(r.detection, ax=ax, max_planes=3, point_size=1)
    ax.get_legend().remove()
    ax.set_title(f"table, {r.views} views: the top 3 of {len(r.detection.symmetries)}",
                 fontsize="medium")
    ax.view_init(elev=25, azim=-60)

# %% [markdown]
# **Notice** with the small settings, too, both global planes are found, and a third plane; all
# three are within 0.2 degrees of true ones (offsets up to 0.019): global recall 1.00, and F1
# 0.545, three of the table's 8 planes matched, as in the committed 4-view row at the paper's
# detection sizes.
#
# ## 4. Try it
#
# **Symmetrization.** The chair's deformation and noise, and the strength of the move, as
# sliders. The mesh is rebuilt for each setting, but the plane is the one detected above, so the
# answer is immediate (a new detection would take a few seconds). The defaults are the settings
# of Section 1 (shear 0.08, noise 0.01, 3 x tolerance, 3 passes), so the first figure repeats its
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
# **Questions to answer with the widget** (in the cells below):
#
# 1. Set the strength to 0. No point moves, yet the means of the two panels differ slightly. Why?
# 2. Set the shear and the noise to 0: the chair as built, perfectly symmetric. What asymmetry
#    does the left panel show, compared with the deformed chair's, and why? What does the
#    symmetrization then do to this perfect chair?

# %% [markdown] tags=["answer"]
# The left panel measures the asymmetry in the detected plane (0.0173), the right one in the plane
# that the symmetrization refits to the mirror pairs (step 2) - and at strength 0 that refit is
# all that happens: 0.0172, the "refit" effect of the table in Section 1. The refit plane fits
# the deformed chair a little better than the detected one, but only a little: the deformation
# is not a misplaced plane.

# %% [markdown] tags=["answer"]
# The perfect chair scores *worse* than the deformed one: 0.0211 against 0.0173. The plane is
# still the one detected on the deformed chair, 2.1 degrees and 0.027 from the chair's true
# plane (the first line printed in Section 1), and a perfect chair is not symmetric about a
# wrong plane (in its true plane its asymmetry is 0.0002). At strength 1 the symmetrization
# pulls the perfect chair onto that wrong plane (0.0039 after): it makes a shape symmetric about
# whatever plane it is given, so the plane must come from the shape being fixed.

# %% [markdown]
# **Compression.** The castle wall by its first `n_modes` detected modes.

# %%
def show_modes(n_modes=n_found):
    """The castle wall compressed by its first n_modes detected planes."""
    packed = apps.compress(wall.points, wall_det, n_modes=n_modes)
    fig = plt.figure(figsize=(5.5, 4.3))
    show_compression(packed, fig.add_subplot(projection="3d"),
                     f"{n_modes} modes: ratio {packed.ratio:.3f}, {packed.n_steps} steps, "
                     f"error {packed.error:.3f}")
    plt.show()


show_modes()

# %%
_ = widgets.interact(show_modes, n_modes=widgets.IntSlider(min=1, max=n_found, value=n_found))

# %% [markdown]
# **Questions to answer with the widget** (in the cells below):
#
# 1. Slide `n_modes` from 1 to 4. How much does each added mode lower the ratio, and why does
#    each save less than the one before?
# 2. Watch the error in the title as the steps add up. Does it grow with each reflection? What
#    bounds it?

# %% [markdown] tags=["answer"]
# The ratio falls from 0.529 (one mode) to 0.305 (two), 0.272 (three) and 0.260 (four): with
# all four the steps remove 976, 432, 73 and 32 points (printed in Section 2). The compressor is
# greedy: it applies first the plane that removes the most points (with one mode it has only the
# first, which removes 954; from two on it starts with the second, the thickness mid-plane, which
# removes 976), and each later plane works on what is left and can only remove points whose
# mirror partner is still there.

# %% [markdown] tags=["answer"]
# It does not grow: 0.170 with one mode, 0.169 with two, three and four, always below
# $\epsilon$ = 0.1706 (input units, printed in Section 2). A point decoded by a later step is
# the image of a point that may itself be decoded, so the errors could add up; the compressor
# removes a point only if its error plus that of the points already rebuilt from it stays
# within $\epsilon$, so every decoded point is within $\epsilon$ of the input whatever the
# number of steps.


# %% [markdown]
# ## Summary
#
# * Symmetrization pairs each point with the nearest mirror image, refits the plane in closed form
#   (the leading eigenvector of the pairs' differences) and moves pairs to exact mirror positions;
#   the asymmetry drops where the support reaches.
# * Sequential compression by the first few modes removes most of a shape with many symmetries;
#   the decoder undoes the steps last first, and the decoded set lies within $\epsilon$ of the
#   input, with fewer points, since one reflected point can stand for several removed ones.
# * On sparse-view clouds the strongest plane survives and the global planes are found; the
#   weaker planes drift, and the strict F1 follows how many planes a run returns more than the
#   number of views.
#
# This is the last chapter: the paper's remaining experiments are the benchmark commands of
# Chapter 7 and `python benchmarks/run_apps.py`.
