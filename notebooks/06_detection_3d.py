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
# # Chapter 6 - Symmetry planes of 3D shapes, meshes and scans
#
# **The question.** Nothing in the pipeline is specific to the plane: votes, the premetric, the
# walk and the field work in $\mathbb{R}^3$ with a ball of radius $k$ instead of a disc. What
# does the detector find on 3D shapes - whole-shape (global) planes and planes of parts (local) -
# on your own mesh, under noise along the normals, and on an incomplete scan?
#
# **You will learn**
#
# * to run `symlib.detect` on the library's 3D shapes and on a mesh file of your own;
# * to read planes and their supports drawn in 3D, global and local (the castle wall);
# * the paper's 3D noise (displacement along the surface normals) and the sparse-view input of
#   the appendix (back-projected depth maps);
# * how a reflection acts on a mesh, and how point normals filter the votes.
#
# **You need** Chapters 4 and 5. About 25 minutes.
#
# **Paper.** Sections 4.5 and 5 (3D results, the castle-wall figure), appendix (sparse views);
# normal-consistent voting as in Mitra et al. 2006.

# %%
# %matplotlib inline
import tempfile
import time
from pathlib import Path

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import plotly.io as pio
import trimesh

import symlib
from symlib import viz, viz3d
from symlib.exercises.detection import check_pair_normals, check_plane_patch, check_plane_to_input
from symlib.shapes import add_noise, mesh_points, normalize, sparse_view_points
from symlib.space import ReflectionSpace
from symlib.symmetry import reflect_points

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
# Interactive views load plotly.js from its CDN, so that the saved notebook stays small; each
# interactive view has a static image beside it for readers without a kernel.
pio.renderers.default = "notebook_connected"
# Preview sizes for 3D (the paper: 50 000 pairs, 200 particles, kernel 0.08, k = 0.5). The fast
# engine (the default) compiles on its first call (the box below), then takes 1 to 2 s per
# shape on 2 cores; the exact engine computes the same field, more slowly.
PREVIEW = dict(n_pairs=10_000, n_particles=64, n_steps=60)
TINY = dict(n_pairs=3000, n_particles=32, n_steps=40, engine="exact")  # for the widgets
N_POINTS = 2000


def show3d(det, ax, title, max_planes=3):
    """The strongest planes of a 3D detection, with their supported regions."""
    viz.plot_detection(det, ax=ax, max_planes=max_planes, point_size=1.5)
    ax.set_title(title, fontsize="medium")
    if ax.get_legend():
        ax.get_legend().remove()
    ax.view_init(elev=25, azim=-60)


# %% [markdown]
# ## 1. Library shapes: box, table, castle wall
#
# Each is sampled with 2000 surface points (`load_shape`), in a random pose; its ground-truth
# planes are known by construction. In 3D the defaults are $k = 0.5$ and a kernel size of 0.08.

# %%
library = {name: symlib.load_shape(name, n=N_POINTS, seed=SEED) for name in ("box", "table", "castle_wall")}
detections, seconds = {}, {}
for name, shape in library.items():
    start = time.perf_counter()
    detections[name] = symlib.detect(shape.points, seed=SEED, **PREVIEW)
    seconds[name] = time.perf_counter() - start
    kinds = [p.kind for p in shape.planes]
    print(f"{name:12s} {seconds[name]:4.1f} s: {len(detections[name].symmetries)} planes found; "
          f"ground truth {kinds.count('global')} global + {kinds.count('partial')} partial")

fig = plt.figure(figsize=(15, 5.2))
for i, name in enumerate(library):
    det = detections[name]
    show3d(det, fig.add_subplot(1, 3, i + 1, projection="3d"),
           f"{name}: {len(det.symmetries)} planes\nsupports "
           + ", ".join(f"{s.support:.2f}" for s in det.symmetries[:3]))
fig.tight_layout()

# %% [markdown]
# ### Why half of the 3D votes come from nearby pairs
#
# The paper draws its 50 000 point pairs uniformly. A part that holds a share $s$ of the points
# then has both points of only about $s^2$ of the pairs, and of those only its mirror pairs vote
# for its plane: for a pair of the table's legs ($s \approx 0.13$) that is under 2% of the pairs
# before any mirror condition, and few of the 200 particles start near such a plane. In 3D
# symlib draws half of the pairs *locally* (`detect(..., local_pairs=0.5)`, the 3D default): the
# first point uniformly, its partner among the 10% of the points nearest to it
# (`ReflectionSpace.pair_votes(..., local_share=)`), so that a part holds both points of about
# $s$ of those pairs. **This is where symlib departs from the paper.** On the 3D benchmark (the
# library and the composites, `results/benchmark_3d.md`) it raised the strict F1 at 0 / 1 / 3%
# noise from 0.43 / 0.33 / 0.17 to 0.49 / 0.35 / 0.24, measured before the composites' parts were
# judged on their own and 3D candidates refitted twice more (which took it to 0.61 / 0.48 / 0.31,
# Chapter 7); in 2D it lowered the F1 of the tuning
# letters (0.69 to 0.64), so 2D keeps uniform pairs. Below: of 10 000 votes on the 2000-point
# table, those within 5 degrees and 0.05 of the mid-plane of two of its legs (it mirrors each of
# the two legs onto itself), without and with local pairs.

# %%
table_points, table_norm = normalize(library["table"].points)
part = min(library["table"].planes, key=lambda p: p.share)  # the mid-plane of two legs
part_normal, part_offset = table_norm.plane_to_normalized(part.normal, part.offset)
space = ReflectionSpace(3, 0.5)  # the 3D default k
for local_share in (0.0, 0.5):
    votes, _ = space.pair_votes(table_points, 10_000, SEED, local_share=local_share)
    normals, offsets = (np.asarray(a) for a in space.to_plane(votes))
    cos = normals @ part_normal
    near = (np.abs(cos) >= np.cos(np.radians(5.0))) & (
        np.abs(np.sign(cos) * offsets - part_offset) <= 0.05)
    print(f"local share {local_share}: {near.sum():4d} of {len(votes)} votes near the plane of a "
          f"part holding {part.share:.0%} of the table")

# %% [markdown]
# **Notice** the local pairs give that plane ten times as many votes (10 against 1 of 10 000):
# still few, but the density around it now has a mode a particle can climb to.

# %% [markdown]
# ## 2. The castle wall: global and local planes
#
# The wall (8 long, 0.4 thick) carries four towers. Two planes map the whole shape onto itself:
# the mid-plane across its length, between the two middle towers, and the mid-plane across its
# thickness. Others map a part only, *local* symmetries: a plane across the length through a
# tower's centre maps that tower, the towers at equal distances on both sides and the stretch of
# wall between them; the horizontal plane at the towers' mid-height maps the towers. The
# verification judges each plane against chance, not by its share of the whole wall, so the
# defaults keep local planes too. Below, each detected plane with the region that supports it.

# %%
det = symlib.detect(library["castle_wall"].points, seed=SEED, **PREVIEW)
for i, s in enumerate(det.symmetries[:6]):
    print(f"plane {i + 1}: normal {np.round(s.normal, 2)}, offset {s.offset:+.2f}, "
          f"support {s.support:.2f}, largest region {s.strength:.2f}, score {s.score:.2f}")
viz3d.detection_figure(det, max_planes=3, title="castle wall: drag to turn, click a legend "
                       "entry to hide a plane").show()
show = det.symmetries[:3]
fig = plt.figure(figsize=(15, 4.6))
for i, s in enumerate(show):
    ax = fig.add_subplot(1, len(show), i + 1, projection="3d")
    viz.plot_shape(det.points, [s], support=s.region_mask, ax=ax, point_size=1.5)
    ax.set_title(f"plane {i + 1}: region {s.strength:.2f}", fontsize="medium")
    ax.view_init(elev=25, azim=-60)
fig.tight_layout()

# %% [markdown]
# **Notice** the two global planes come first: the length mid-plane (region 0.96, score 0.87)
# and the thickness mid-plane (0.95, score 0.86). Third comes a local plane, the horizontal one at
# the towers' mid-height (offset 1.24; the towers are 2.5 high), which maps the towers onto
# themselves (region 0.80, score 0.39), and fourth a plane parallel to the first, one unit along
# the wall (region 0.71, score 0.10: just above the margin), which maps a tower and a stretch of
# wall onto another. The thickness mid-plane swaps the wall's two long faces, 0.4 apart: a
# point-to-point refit cannot correct a small tilt of such a plane, so verification refits 3D
# planes point-to-plane (`symlib.refit.refine_planes`, Chapter 7), and it lands on the wall's
# mid-plane. The regions are large because they map long stretches of wall, and the score says how
# far each plane clears what random pairs' planes reach on the wall. How much of the shape a
# plane explains is
# exactly what the verification measures. At preview sizes (10 000 pairs over 2000 points) a
# tower holds few votes, so the planes through the towers are not found here; the paper's 50 000
# pairs find more.
#
# The lists keep every plane whose largest supported region holds at least a tenth of what the
# planes of random point pairs leave (`chance_support`, measured in `symlib.chance`; on a shape
# of separate parts, also what they leave on each part), without
# blurred copies of stronger planes; on
# shapes made of boxes some extra planes still map one flat face onto another. The ranking, not
# the count, carries the information; Chapter 7 scores ranked lists against the ground truth.
#
# ### Exercise 1: the patch of a plane inside a box
#
# The figures draw each plane as the polygon where it cuts the shape's bounding box, so that a
# plane never sticks out of the shape. Write `plane_patch_of(normal, offset, lo, hi)`: for a
# unit normal, an offset and the corners `lo`, `hi` (shape (3,)) of an axis-aligned box, the
# vertices of that polygon *in cyclic order*, shape (m, 3), with m = 0 rows when the plane misses
# the box. How many vertices can it have, and where do they come from? (Think of the box's 12
# edges, and of the sign of $n \cdot x - o$ at their ends.) Then, how do you put them in order
# around the polygon? The check compares the number of vertices and the area of the polygon
# your order traces with `symlib.viz3d.plane_patch`.

# %% tags=["solution"]
def plane_patch_of(normal, offset, lo, hi):
    """Vertices, in cyclic order, of the polygon where the plane n.x = o cuts the box [lo, hi]."""
    corners = np.array([[(lo, hi)[b][i] for i, b in enumerate(bits)]
                        for bits in np.ndindex(2, 2, 2)], dtype=float)
    side = corners @ normal - offset
    hits = []
    for a in range(8):
        for b in range(a + 1, 8):
            if np.count_nonzero(corners[a] != corners[b]) != 1:
                continue  # not an edge of the box
            if side[a] == 0:
                hits.append(corners[a])
            elif side[a] * side[b] < 0:
                hits.append(corners[a] + side[a] / (side[a] - side[b]) * (corners[b] - corners[a]))
    if side[-1] == 0:
        hits.append(corners[-1])
    if len(hits) < 3:
        return np.zeros((0, 3))
    hits = np.unique(np.round(hits, 12), axis=0)
    centre = hits.mean(axis=0)
    e1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    e2 = np.cross(normal, e1)
    angle = np.arctan2((hits - centre) @ e2, (hits - centre) @ e1)
    return hits[np.argsort(angle)]


# %%
_ = check_plane_patch(plane_patch_of)

# %% [markdown]
# ## 3. Your own mesh
#
# Any mesh file trimesh reads works (`.obj`, `.ply`, `.stl`, `.off`, `.glb`). Here we build a
# small house - a body and a chimney off to one side - write it to a temporary `.ply` file and
# load it back with `mesh_points`, which samples points and their normals.

# %%
body = trimesh.creation.box(extents=[2.0, 1.2, 1.0])
chimney = trimesh.creation.cylinder(radius=0.15, height=0.6)
chimney.apply_translation([0.6, 0.0, 0.75])
house = trimesh.util.concatenate([body, chimney])
path = Path(tempfile.mkdtemp()) / "house.ply"
house.export(path)
house_points, house_normals = mesh_points(path, n=N_POINTS, seed=SEED)
house_det = symlib.detect(house_points, seed=SEED, **PREVIEW)
for s in house_det.symmetries[:4]:
    print(f"normal {np.round(s.normal, 2)}, offset {s.offset:+.2f}: support {s.support:.2f}, "
          f"region {s.strength:.2f}")
viz3d.detection_figure(house_det, mesh=house, max_planes=3,
                       title="the house from a .ply file: mesh, points and planes").show()
fig = plt.figure(figsize=(6.5, 5.5))
show3d(house_det, fig.add_subplot(projection="3d"), "the house from a .ply file")

# %% [markdown]
# **Notice** the plane $y = 0$ halves body and chimney: a global symmetry (support 0.95). The
# planes $z = 0$ and $x = 0$ map the body onto itself but not the chimney, so their supports are
# a little lower (0.91 and 0.91): partial symmetries of the body.
#
# ### Exercise 2: a plane back in input units
#
# `symlib.detect` works on the shape normalized into $[-1, 1]^3$, $x_{norm} = (x - c) / s$ with
# the centre of mass $c$ and a scale $s$, and reports every plane in the input's units, like the
# house's planes above. Write `plane_to_input(normal, offset, center, scale)`: the plane
# $\{x_{norm} : n \cdot x_{norm} = o\}$ (unit $n$) written in input coordinates, as a unit normal
# and an offset. Does the normal change? What do the scale and the centre each do to the offset?
# Substitute and see; the check compares with `symlib.shapes.Normalization.plane_to_input` for
# 2D and 3D planes and scales from 0.01 to 100.

# %% tags=["solution"]
def plane_to_input(normal, offset, center, scale):
    """The plane n.x_norm = o, with x_norm = (x - center) / scale, in input coordinates."""
    normal = np.asarray(normal, dtype=float)
    return normal, float(offset * scale + normal @ np.asarray(center, dtype=float))


# %%
_ = check_plane_to_input(plane_to_input)

# %% [markdown]
# A mesh is reflected by reflecting its vertices (`symlib.symmetry.reflect_points`) and reversing
# the order of each face's vertices, since a reflection reverses orientation. Below, 500 of the
# house's points are reflected in the planes $y = 0$, $x = 0$ and $z = 0$ (the three found
# above, to within 0.01), and we count how many land within 0.02 of the mesh: all of them for
# $y = 0$ (1.00), and 93% for $x = 0$ and for $z = 0$ alike. Neither of those two maps the chimney onto the house (it stands
# off-centre in $x$ and on top of the body in $z$); the 7% that miss are about the chimney's
# share of the surface. So $x = 0$ and $z = 0$ are symmetries of the body only, equally partial:

# %%
tree = trimesh.proximity.ProximityQuery(house)
for normal in ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]):
    gap = np.abs(tree.signed_distance(reflect_points(house_points[:500], normal, 0.0)))
    print(f"plane normal {normal}, offset 0: share of reflected points within 0.02 of the mesh "
          f"{np.mean(gap < 0.02):.2f}")

# %% [markdown]
# ## 4. Noise along the normals, and normal-consistent votes
#
# The paper's 3D noise moves the surface along its normals by a Gaussian amount (1%, 3% of the
# shape's half-size); `add_noise(points, level, normals=...)` does this to the samples. Normals
# also help the votes: a pair (p, q) is a plausible mirror pair only if the reflection of p's
# normal in the pair's plane is (up to sign) q's normal. `detect(..., normals=, normal_angle=)`
# drops the other pairs before Langevin, as Mitra et al. do.

# %%
box = library["box"]
box_points, box_norm = normalize(box.points)
noisy_box = add_noise(box_points, 0.03, seed=SEED, normals=box.normals)
plain = symlib.detect(noisy_box, seed=SEED, **PREVIEW)
filtered = symlib.detect(noisy_box, seed=SEED, normals=box.normals, normal_angle=20.0, **PREVIEW)
print(f"3% normal noise: {plain.params['n_votes']} votes -> {len(plain.symmetries)} planes; with "
      f"the normal test, {filtered.params['n_votes']} votes -> {len(filtered.symmetries)} planes")
box_truth = [box_norm.plane_to_normalized(p.normal, p.offset) for p in box.planes]


def error_to_truth(sym):
    """Angle (degrees) and offset gap of a plane to the nearest of the box's true planes."""
    normal, offset = max(box_truth, key=lambda t: abs(t[0] @ sym.normal))
    cos = float(normal @ sym.normal)
    return np.degrees(np.arccos(min(1.0, abs(cos)))), abs(np.sign(cos) * sym.offset - offset)


for label, result in (("all votes", plain), ("normal test", filtered)):
    print(f"{label}:")
    for s in result.symmetries:
        angle, gap = error_to_truth(s)
        print(f"    support {s.support:.2f}, region {s.strength:.2f}, score {s.score:.2f}; "
              f"{angle:.1f} degrees and {gap:.3f} from a true mid-plane")
fig = plt.figure(figsize=(12, 5.4))
show3d(plain, fig.add_subplot(1, 2, 1, projection="3d"), "box, 3% noise")
show3d(filtered, fig.add_subplot(1, 2, 2, projection="3d"), "box, 3% noise, normal-consistent votes")

# %% [markdown]
# **Notice** the normal test keeps 3031 of the 10 000 votes (30%): in seven pairs of ten, the
# mirror image of one point's normal in the pair's own plane is more than 20 degrees from the
# other point's normal and from its opposite, so the pair cannot be a mirror pair, and its vote
# is dropped before Langevin. Both runs keep three planes, the box's three mid-planes, within
# 0.6 degrees of the true ones and with supports of 0.98: verification refits every mode on the
# shape, and that refit undoes most of what the noisy votes blur. With the point-to-point refit
# of earlier versions the two runs differed: the planes of all votes ended 2.3-6.4 degrees off,
# those of the normal test 0.1-0.6, because dropping the pairs that cannot be mirror pairs leaves
# a vote density whose modes lie closer to the true planes. On this box the filter now saves
# work (the walk sees 30% of the votes) more than it improves the planes. (The colours follow
# the rank: red, blue, green.)
#
# ### Exercise 3: the normal test of a point pair
#
# `detect(..., normals=, normal_angle=)` keeps a pair $(p, q)$ only when the normals agree with
# the pair's own plane. Write `pair_normals_ok(p, q, normal_p, normal_q, max_angle)` for two
# points of shape (3,) and their unit normals: True when the mirror image of `normal_p` in the
# plane *that maps p onto q* is within `max_angle` degrees of `normal_q`, or of `-normal_q`
# (sampled normals are often unoriented). Which plane maps p onto q? Does its offset matter when
# you reflect a direction? The check builds mirror pairs of random planes, with the normals
# mirrored and then perturbed, some a little and some a lot.

# %% tags=["solution"]
def pair_normals_ok(p, q, normal_p, normal_q, max_angle):
    """True when normal_p, mirrored in the bisector plane of p and q, is +-normal_q."""
    plane = (q - p) / np.linalg.norm(q - p)  # the bisector's normal; its offset moves no direction
    mirrored = normal_p - 2.0 * (normal_p @ plane) * plane
    return bool(abs(mirrored @ normal_q) >= np.cos(np.radians(max_angle)))


# %%
_ = check_pair_normals(pair_normals_ok)

# %% [markdown]
# ## 5. Sparse views
#
# A scan sees only what its cameras see. `sparse_view_points(mesh, views=4)` casts rays from 4
# random viewpoints and back-projects the depth: surfaces facing away from every camera are
# missing, so some mirror partners are missing too.
#
# **Predict, then run.** The full table gave the planes printed in Section 1. On a 4-view scan
# of it, will the detector find fewer planes, and will their supports be lower? Remember what
# the support is a share of.

# %%
table = library["table"]
scan = sparse_view_points(table.mesh, views=4, seed=SEED)
scan = scan[np.random.default_rng(SEED).choice(len(scan), min(N_POINTS, len(scan)), replace=False)]
scan_det = symlib.detect(scan, seed=SEED, **PREVIEW)
print(f"{len(scan)} scanned points; {len(scan_det.symmetries)} planes, supports "
      + ", ".join(f"{s.support:.2f}" for s in scan_det.symmetries[:3]))
fig = plt.figure(figsize=(12, 5.4))
show3d(detections["table"], fig.add_subplot(1, 2, 1, projection="3d"), "table, full surface")
show3d(scan_det, fig.add_subplot(1, 2, 2, projection="3d"), "table, 4 views")

# %% [markdown] tags=["answer"]
# **What happened.** The two global planes survive, and their supports *rise* (0.99 and 0.98
# against 0.95 on the full surface). A point whose partner was not scanned cannot be supported,
# so missing views can only cost support per mirror pair. But support is a share of the
# *scanned* points: these four cameras saw both sides of the table alike, so most scanned points
# kept their partner, while hidden surfaces were dropped from both sides. The full surface also
# gave five more planes: the top's mid-plane (support 0.72) and four vertical planes 26 degrees
# off every true plane (0.62-0.65). Any vertical plane maps much of the large flat top onto
# itself, so on the table the planes of random pairs already reach 0.58
# (`params["chance_support"]`), and these four pass just above the threshold, 0.62. The scan
# gives neither.

# %% [markdown]
# ## 6. Try it
#
# A small live detection (800 points, 3000 pairs, 32 particles, 40 steps) on a library shape, with
# the kernel size, $k$ and the noise along the normals as sliders.

# %%
small = {name: symlib.load_shape(name, n=800, seed=SEED) for name in ("box", "table", "castle_wall", "chair")}
for warm_k in (0.5, 0.8):  # compile the tiny run once per k, so the sliders answer quickly
    symlib.detect(small["box"].points, k=warm_k, **TINY)


def show_shape(name="table", kernel_size=0.08, k=0.5, noise=0.0):
    """Live tiny detection on a library shape with noise along the normals."""
    shape = small[name]
    pts = add_noise(normalize(shape.points)[0], noise, seed=SEED, normals=shape.normals)
    start = time.perf_counter()
    result = symlib.detect(pts, kernel_size=kernel_size, k=k, seed=SEED, **TINY)
    fig = plt.figure(figsize=(6.5, 5.5))
    show3d(result, fig.add_subplot(projection="3d"),
           f"{name}: {len(result.symmetries)} planes ({time.perf_counter() - start:.1f} s)")
    plt.show()


show_shape()

# %%
_ = widgets.interact(
    show_shape,
    name=widgets.Dropdown(options=list(small), value="table"),
    kernel_size=widgets.SelectionSlider(options=(0.05, 0.08, 0.12, 0.2), value=0.08),
    k=widgets.SelectionSlider(options=(0.5, 0.8), value=0.5),
    noise=widgets.SelectionSlider(options=(0.0, 0.01, 0.03), value=0.0),
)

# %% [markdown]
# **Guided questions** (answer them with the widget, then open the answers).
#
# 1. On the table, move `kernel_size` from 0.08 to 0.05 and then to 0.2. How many planes are
#    found at each, and what does a wide kernel do to the modes of a 3D shape?
# 2. Pick the box and raise the noise from 0 to 3%. Do its three mid-planes survive, and what
#    happens to their supports?

# %% [markdown] tags=["answer"]
# 1. At this tiny size (800 points, 3000 pairs, 32 particles) the table gives its two global
#    planes at every kernel (supports 0.97 and 0.96-0.97), and at 0.12 and 0.2 a third, the
#    top's mid-plane (0.74 and 0.72). A wide kernel blurs the scattered votes of nearby planes
#    into one broad mode, which more particles reach; a narrow one keeps thin modes, and whether
#    one of 32 particles lands on a plane's mode is partly luck. The planes that come back are
#    refitted on the shape, so they are as precise at 0.2 as at 0.05: what the kernel changes is
#    which modes are found, and the price of a wide one is that nearby planes merge.
# 2. The box gives its three mid-planes with and without noise: supports 0.97, 0.96 and 0.94
#    clean, 0.99 for all three at 3%. The supports *rise* with the noise because the tolerance of
#    the verification grows with the estimated noise (twice it, `symlib.tolerance`), so more of
#    the noisy points count as supported.

# %% [markdown]
# ## Summary
#
# * The pipeline runs unchanged in 3D, on library shapes, on mesh files (`mesh_points`) and on
#   scans (`sparse_view_points`).
# * The verified support tells global planes (most of the shape: 0.95 for the castle wall's
#   length mid-plane) from local ones (a part: 0.71 for the wall's horizontal plane). At preview
#   sizes a plane can come out tilted or shifted and lose support: the wall's thickness mid-plane
#   is found a little off, with 0.80. The box's three planes are all found here (supports 0.94,
#   0.93, 0.88).
# * A reflection reverses a mesh's orientation; normals, reflected as directions, filter the
#   votes down to plausible mirror pairs.
# * On the box with 3% noise along the normals, the normal test drops seven votes in ten, and
#   the three planes it keeps are closer to the true ones (at most 1 degree off instead of 6
#   degrees); missing views remove mirror partners (on this table's scan, from both sides
#   alike). The planes persist while enough mirror pairs remain.
#
# Next, in Chapter 7: how all this is scored against ground truth, and the benchmark tables.
