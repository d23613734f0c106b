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
# # Chapter 5 - Detecting the symmetries of letters
#
# **The question.** Chapters 1 to 4 built every piece: votes in the reflection space, the
# premetric, the walk, annealed Langevin. How do we go from particles to a list of symmetry lines
# of a letter, and how does the result hold up against the classic mean-shift voting of Mitra et
# al. when the outline gets noisy?
#
# **You will learn**
#
# * the last two stages of the pipeline: DBSCAN on the premetric to extract the modes, then
#   verification on the shape by mirror support, and ranking by verified support;
# * how the lines and their supports look on letters (`plot_detection`);
# * how our detector and the Mitra baseline behave at 0, 1, 3 and 5% noise (the paper's 2D
#   qualitative figure).
#
# **You need** Chapters 2 to 4. About 25 minutes.
#
# **Paper.** Section 3.4 (extraction), Sections 4.5-4.6 (setup), Section 5 and the 2D qualitative
# figure; the baseline is Mitra, Guibas and Pauly 2006 (Section 2.2).

# %%
# %matplotlib inline
import time

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

import symlib
from symlib import viz
from symlib.baselines import mitra
from symlib.chance import chance_model
from symlib.exercises import check_mirror_support
from symlib.exercises.detection import check_largest_region
from symlib.regions import largest_region
from symlib.shapes import FONTS, add_noise, glyph_points, normalize
from symlib.support import mirror_support, verify_planes
from symlib.tolerance import default_eps

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
# Preview sizes (the paper: 2000 points, 50 000 pairs, 200 particles, kernel 0.025). With a fifth
# of the votes a mode holds fewer of them, so we widen the kernel to 0.05 (as Chapter 4 does);
# at 0.08 the modes blur and the clean H lost its axis. The fast engine (the default) compiles
# on its first call (5 to 10 s) and then takes one to two seconds per letter on 2 cores (the
# mean per call printed below includes the first call); the exact one 3 to 4 s.
PREVIEW = dict(n_pairs=10_000, n_particles=64, n_steps=80, kernel_size=0.05)
TINY = dict(n_pairs=3000, n_particles=32, n_steps=40, engine="exact")  # for the widgets

# %% [markdown]
# ## 1. The pipeline on one letter
#
# `symlib.detect` runs, on the shape normalized into $[-1, 1]^2$:
#
# 1. votes of random point pairs (Chapter 2), 2. annealed Riemannian Langevin (Chapter 4),
# 3. **extraction**: DBSCAN with the premetric as its distance (so $T$ and $-T$ are one
#    cluster) and a small radius ($0.5\sigma$) - after the refinement the particles of a mode are
#    far closer than that (the paper's "very high density, small distance"); a single particle
#    makes a cluster, since a weak partial symmetry may attract only a few; the centroid of each
#    cluster is a plane;
# 4. **verification**: the mirror support of a plane $P$ with reflection $R_P$,
#    $$ S(P) = \frac{1}{n}\,\#\{x_j : \min_i \|R_P x_j - x_i\| \le \epsilon\}, $$
#    and the largest connected region of supported points (neighbours within a reach set by
#    the local sample spacing, and each point of a letter's counter linked to the nearest point
#    of its outline, since the counter is part of the letter), its *strength* $s = |R| / n$. Some support comes by chance: a
#    line across a straight stroke maps the stroke onto itself, and on a noisy outline the
#    tolerance $\epsilon$ grows and any line maps part of the band into it. So a plane is judged
#    against what the lines of random point pairs reach on the same points: $c$, the 0.98
#    quantile of their strengths (`symlib.chance.chance_support`). It is kept when
#    $s \ge c + 0.1\,(1 - c)$, and its *score* is $(s - c) / (1 - c)$, the share of what chance
#    leaves that it holds. A symmetry of a part is judged by that, not by its share of the whole
#    letter; the paper's threshold $M(R) = |R| / |S| \ge \tau$ is there as `min_support` for
#    whoever wants it. A plane within 15 degrees and 0.15 of a stronger one whose region lies
#    mostly inside the stronger plane's support is dropped too (a blurred copy of it). One more
#    piece of evidence comes from the dynamics: the *mass* of a line, the share $m$ of the
#    particles that ended within 5 degrees and 0.05 of it, or in its mode's own cluster where
#    those are more (the refit below can move a line away from the particles that found it). A
#    line that $m < 3\%$ of them reached has its score scaled by $m / 3\%$ and must still reach
#    0.1 with it, so a weak line that few particles found needs a larger region
#    (`Symmetry.mass`, `symlib.support.MASS_FULL`). Before any of this each mode is *refit* on
#    the shape, since a mode of the votes is blurred by the kernel: its supported points are
#    paired with the points nearest their mirror images and the line that best swaps the pairs
#    is fit, at capture radii halving from $8\epsilon$ to $\epsilon$ (Mitra et al.'s ICP step,
#    `symlib.refit`). Where the noise sets $\epsilon$ (at least 1.3 times its clean floor) the
#    fit moves each image onto the outline's tangent at its partner instead, with two more
#    refits (`symlib.refit.NOISY_REFIT`): on the tuning font that raised F1 at 3% and 5% noise
#    and lowered it clean, where the pairs' fit stays. There, too, supports, regions, refits
#    and chance are all measured on a smoothed copy of the outline (each point projected onto
#    the line fitted to its 64 neighbours with Gaussian weights of width 3 noise estimates,
#    `symlib.smoothing`), at the raw points' $\epsilon$: a mirror pair's images then land
#    closer than chance's. Ours, not the paper's; chosen on the tuning font, where it raised
#    F1 at 5% from 0.667 to 0.688 for ours and Mitra alike and left 3% about where it was;
# 5. **ranking** by score. (The vote density is kept as `density`; it is a poor ranking, since
#    the embedding's volume grows with the offset and long straight strokes vote densely for the
#    lines perpendicular to them.)

# %%
letters, levels = ("A", "H"), (0.0, 0.01, 0.03, 0.05)
shapes = {c: normalize(glyph_points(c, "DejaVu Sans", n=1000, seed=SEED))[0] for c in letters}
noisy = {(c, lv): add_noise(shapes[c], lv, seed=SEED) for c in letters for lv in levels}
ours, theirs, seconds = {}, {}, {"ours": [], "mitra": []}
for case, pts in noisy.items():
    start = time.perf_counter()
    ours[case] = symlib.detect(pts, seed=SEED, **PREVIEW)
    seconds["ours"].append(time.perf_counter() - start)
    start = time.perf_counter()
    theirs[case] = mitra(pts, seed=SEED, n_pairs=PREVIEW["n_pairs"])
    seconds["mitra"].append(time.perf_counter() - start)
print(f"{len(noisy)} letters x noise levels; mean seconds per call: ours "
      f"{np.mean(seconds['ours']):.1f}, Mitra {np.mean(seconds['mitra']):.1f}")

det = ours["A", 0.0]
print(f"A: {det.params['n_votes']} votes, {det.params['n_modes']} modes after DBSCAN, "
      f"{len(det.symmetries)} kept; timings {({k: round(v, 2) for k, v in det.params['timings'].items()})}")
for s in det.symmetries:
    print(f"  normal {np.round(s.normal, 3)}, offset {s.offset:+.3f}: support {s.support:.2f}, "
          f"strength {s.strength:.2f}, score {s.score:.2f}, mass {s.mass:.3f} "
          f"({round(s.mass * det.params['n_particles'])} particles), density {s.density:.3f}")

fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.5))
viz.plot_votes(det.votes, det.params["k"], ax=axes[0], bins=120, particles=det.particles)
axes[0].set_title("votes and final particles (x)")
_ = viz.plot_detection(det, ax=axes[1])

# %% [markdown]
# **Notice** the final particles (x, left) do not gather in a few tight groups. At these preview
# settings (10 000 votes, 64 particles, 80 steps) the Langevin stage leaves them scattered over
# the vote cloud, several of them on the bright rays of the straight strokes, and DBSCAN makes
# 58 modes of the 64 particles, almost one per particle. (More steps or a wider kernel merge
# some of these modes, but at this size they still leave dozens.) So in this library the
# Langevin stage proposes candidates and the verification does the choosing, with one piece of
# evidence from the particles. It keeps one line: the vertical axis, which 2 of the 64 particles
# reached (mass 0.031, just above the 3% at which a line keeps its whole score), with a score of
# 1.00. Every point of the A has a mirror partner (support 1.00), and its strength, the largest
# *connected* supported region, is 1.00 too. That needs a word: the inner triangle is a piece of
# its own on the neighbour graph, many sample spacings inside the outline, so grown on that graph
# alone the region would be the outer outline, 0.71 of the points. A counter is part of its
# letter, though, so the region graph that symlib verifies on (`symlib.regions.region_graph`)
# links each point of the triangle to the nearest point of the outline, and the whole letter is
# one region (red, right). The other 57 modes do not clear the margin above what random pairs'
# lines reach on the same points.
#
# ### Exercise 1: mirror support of a plane
#
# Write `mirror_support_of(points, normal, offset, eps)`: a boolean array saying, for each point,
# whether its reflection $x - 2(n\cdot x - \text{offset})\,n$ (unit $n$) lies within `eps` of some
# point of the shape. Use `scipy.spatial.cKDTree(points).query(...)`.

# %% tags=["solution"]
def mirror_support_of(points, normal, offset, eps):
    """True where the mirror image of a point lies within eps of the shape."""
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    images = points - 2.0 * (points @ normal - offset)[:, None] * normal
    dist, _ = cKDTree(points).query(images)
    return dist <= eps


# %%
_ = check_mirror_support(mirror_support_of)

# %% [markdown]
# ### Support share and largest region
#
# The raw share and the largest connected region differ when the supported points fall apart into
# pieces: the region keeps only the largest contiguous one. On the plain neighbour graph the A
# above shows it (share 1.00, region 0.71: its inner triangle is a piece of its own); the region
# graph joins a counter to its outline, and a letter's strokes are what remains to fall apart.
# `largest_region` below grows on the 8-nearest-neighbour graph, as Mitra et al. do. On the H we
# compare three lines: its
# vertical axis (the detection), its horizontal mid-line (half-way between the lowest and the
# highest point) and a diagonal through the centre, a wrong line.
#
# **Predict, then run.** For each line, guess the support share and the largest region before
# running the cell. Think of what each part of the H becomes under the reflection: the stems, the
# crossbar (which sits a little above the middle of this font's H), the ends of the stems.

# %%
pts = shapes["H"]
eps = default_eps(pts)
mid = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
candidates = {"vertical axis (detected)": (ours["H", 0.0].symmetries[0].normal,
                                           ours["H", 0.0].symmetries[0].offset),
              "horizontal mid-line": (np.array([0.0, 1.0]), mid),
              "diagonal (wrong)": (np.array([1.0, 1.0]) / np.sqrt(2.0), 0.0)}
masks = {}
for name, (n, o) in candidates.items():
    masks[name] = mirror_support(pts, n, o, eps)
    region = largest_region(pts, masks[name])
    print(f"{name:25s} support share {masks[name].mean():.2f}, largest region {region.mean():.2f}")
fig, axes = plt.subplots(1, 3, figsize=(12, 4.2))
for ax, (name, plane) in zip(axes, candidates.items(), strict=True):
    viz.plot_shape(pts, [plane], support=largest_region(pts, masks[name]), ax=ax, point_size=3)
    ax.set_title(name, fontsize="medium")
fig.tight_layout()

# %% [markdown] tags=["answer"]
# **What happened.** The vertical axis maps every point onto the outline: share 1.00, and the H's
# outline is one connected curve, so the region is 1.00 too. The horizontal mid-line maps the
# stems onto themselves, so most points are supported (share 0.80), but the crossbar sits above
# the middle: its edges and the stretches of the inner stem edges next to it map onto empty
# space. Those unsupported points are exactly where the outline joins its left and right halves,
# so the supported points fall into two pieces, and the largest region holds only 0.40 (red: the
# left stem; the right stem is supported too, grey, a separate piece). The diagonal is wrong: it
# supports only scattered points whose images happen to land on the outline (share 0.06), and
# they connect into almost nothing (region 0.00). The region is what tells the horizontal line's
# "mostly supported" from a symmetry.

# %% [markdown]
# ### Exercise 2: the largest connected region
#
# The strength of a plane is the share of the shape in the largest *connected* piece of its
# supported points. Write `largest_connected(points, mask, n_neighbors)`: two supported points
# are connected when one is among the other's `n_neighbors` nearest neighbours; return the
# boolean mask of the largest connected set of supported points. Decide: are the neighbours
# taken among all the points or only among the supported ones (what happens to a gap of
# unsupported points between two supported pieces)? Is "one is among the other's neighbours" a
# symmetric relation? `scipy.spatial.cKDTree(points).query(points, k=n_neighbors + 1)` gives each
# point and its neighbours; `scipy.sparse.csgraph.connected_components` labels the pieces of a
# graph (both are imported in the first cell, as `coo_matrix` and `connected_components`).

# %% tags=["solution"]
def largest_connected(points, mask, n_neighbors):
    """The largest set of supported points connected through k-nearest-neighbour edges."""
    mask = np.asarray(mask, dtype=bool)
    _, nbr = cKDTree(points).query(points, k=n_neighbors + 1)
    rows = np.repeat(np.arange(len(points)), n_neighbors + 1)
    cols = nbr.reshape(-1)
    both = mask[rows] & mask[cols]  # an edge counts only between two supported points
    graph = coo_matrix((np.ones(both.sum()), (rows[both], cols[both])), shape=(len(points),) * 2)
    _, labels = connected_components(graph, directed=True, connection="weak")
    if not mask.any():
        return mask
    return labels == np.bincount(labels[mask]).argmax()


# %%
_ = check_largest_region(largest_connected)

# %% [markdown]
# ## 2. Against Mitra et al. across noise levels (the paper's 2D qualitative figure)
#
# One figure per letter: the columns are the noise levels (standard deviation in normalized
# units, 1% = 0.01), ours above, Mitra's mean-shift voting below, the strongest three lines
# drawn. Each title says how many lines were kept and whether the first one is the letter's
# vertical axis (within 5 degrees and 0.05).

# %%
def on_axis(sym):
    """Whether a line is the letter's vertical axis x = 0 (the letters are normalized)."""
    return abs(sym.normal[0]) >= np.cos(np.radians(5.0)) and abs(sym.offset) <= 0.05


for c in letters:
    fig, axes = plt.subplots(2, len(levels), figsize=(3.3 * len(levels), 7.4))
    for j, lv in enumerate(levels):
        for row, (name, result) in enumerate((("ours", ours), ("Mitra", theirs))):
            det_ = result[c, lv]
            ax = axes[row, j]
            viz.plot_detection(det_, ax=ax, max_planes=3, point_size=2)
            first = ("axis first" if det_.symmetries and on_axis(det_.symmetries[0])
                     else "axis not first")
            ax.set_title(f"{name}, {lv:.0%} noise\n{len(det_.symmetries)} kept, {first}",
                         fontsize="medium")
            ax.set_xticks([])
            ax.set_yticks([])
            if ax.get_legend():
                ax.get_legend().remove()
    fig.suptitle(f"the letter {c}", fontsize="large")
    fig.tight_layout()

# %% [markdown]
# **Notice**
#
# * On the A, both detectors keep the vertical axis first at every noise level; at 3% ours also
#   keeps a tilted line second, which maps parts of the counter onto each other (its points in
#   blue). At 3% the A's counter is grey under the axis for both: verification measures noisy
#   outlines smoothed (`symlib.smoothing`), and on the smoothed A the counter joins the outline
#   through too few supported points to share the axis's region. On the H, both keep the axis
#   alone clean and at 1% noise. At 3% and 5% both also keep a horizontal line across the H,
#   second after the axis. That line is not a
#   symmetry of this font's H: it maps the stems onto themselves, but the crossbar sits above the
#   middle, so on the clean H the supported points fall apart into pieces (the figure above
#   Exercise 2).
# * Under noise the H's outline is a band that random pairs' lines map largely into itself, so
#   the chance level (`det.params["chance_support"]`) is high and little separates a symmetry
#   from chance, and the noisy band hides the crossbar's offset. This is where the verification
#   is weakest: the tolerance grows with the noise until the region of a wrong line rivals that
#   of the symmetry. Here the axis still comes first in all eight panels.
# * A handful of letters at preview sizes shows the behaviour, not the statistics: the paper
#   measures F1 on 260 letters at full size (Chapter 7).
#
# ### Two letters side by side: chance on each part
#
# A shape made of separate pieces poses a harder question. Take two letters side by side, each
# with its own axis, at 3% noise. The chance level $c$ of the whole shape is set by the letter
# whose strokes random lines map most easily into the noisy band, and the smaller letter's axis,
# whose region is at most that letter's share of the points, may not beat it. So symlib finds
# the shape's separate parts first (`symlib.regions.shape_parts`: the connected pieces of the
# region graph, a letter's counter kept with its letter because it lies inside the letter's
# hull) and judges a line whose region lies in part $P$ also against $c_P$, what random pairs
# *of that part* reach on it (`symlib.chance.part_chances`): with $r = |R| / |P|$, the line is
# kept when $r \ge c_P + 0.1\,(1 - c_P)$ and scored $\frac{|P|}{n}\,\frac{r - c_P}{1 - c_P}$
# where that beats its whole-shape score. The test judges the line's own largest region within
# $P$, and the refit follows the region that is the largest share of its part, since a line of
# the small letter can hold more of the large one by chance than of its own letter; on such a
# shape the refit is point-to-plane with two more steps, as in 3D (`symlib.refit.PART_REFIT`).
# The paper has no such test: its threshold is a share of the whole shape. Below, the two axes
# by construction, verified on the noisy pair (the region and $r$ printed first are measured
# with no chance model, so with the single letter's refit; the score with the part test comes
# from the default verification).

# %%
pair = symlib.load_shape("composite/letters_2", n=2000, seed=SEED)
clean_pair, pair_norm = normalize(pair.points)
noisy_pair = normalize(add_noise(clean_pair, 0.03, seed=SEED))[0]
pair_eps = default_eps(noisy_pair)
model = chance_model(noisy_pair, pair_eps)
print(f"eps = {pair_eps:.3f}; whole shape: c = {model.share:.2f}, "
      f"threshold {model.share + 0.1 * (1 - model.share):.2f} of the points")
for p, (share, c) in enumerate(zip(model.part_shares, model.part_chances, strict=True)):
    print(f"part {p}: {share:.0%} of the points, c_P = {c:.2f}, threshold {c + 0.1 * (1 - c):.2f}"
          " of the part")
fig, ax = plt.subplots(figsize=(5.5, 5))
ax.scatter(*noisy_pair.T, s=2, c=np.where(model.labels == 0, "0.6", "tab:blue"))
for plane in pair.planes:
    normal, offset = pair_norm.plane_to_normalized(plane.normal, plane.offset)
    axis = [(normal, offset)]
    region = verify_planes(noisy_pair, pair_norm, axis, [1.0], pair_eps, chance=0.0)[0]
    part = np.bincount(model.labels[region.region_mask]).argmax()
    r = region.region_mask[model.labels == part].mean()
    whole = verify_planes(noisy_pair, pair_norm, axis, [1.0], pair_eps, chance=model.share)
    kept = verify_planes(noisy_pair, pair_norm, axis, [1.0], pair_eps)
    print(f"axis of part {part}: region {region.strength:.2f} of the points, r = {r:.3f} of its "
          f"part; whole-shape test: {'kept' if whole else 'dropped'}; with the part test: "
          f"{f'kept, score {kept[0].score:.2f}' if kept else 'dropped'}")
    along = np.array([-normal[1], normal[0]])
    ends = normal * offset + np.outer([-0.6, 0.6], along)
    ax.plot(*ends.T, color="tab:red")
ax.set_aspect("equal")
_ = ax.set_title("two letters at 3% noise, their parts (grey, blue) and axes (red)")

# %% [markdown]
# **Notice** the whole shape's threshold (0.44 of the points) sits above the smaller letter's
# region (0.41), so the whole-shape test drops its axis; judged on its own part, the axis is
# kept. The margin is thin: at 3% noise random lines through a letter this small already hold
# most of it ($c_P$ 0.95), and the axis holds a little more ($r$ 0.986). The same test lets some wrong lines through on such parts
# (Chapter 7 measures both sides on the benchmark's composites).
#
# ## 3. Try it
#
# A small live detection (3000 pairs, 32 particles, 40 steps: about a second) on any letter and
# font, with the kernel size, $k$ and the noise as sliders; Mitra with the same number of pairs
# on the right.

# %%
for warm_k in (0.3, 0.5):  # compile the tiny run once per k, so the sliders answer quickly
    symlib.detect(shapes["A"], k=warm_k, kernel_size=0.08, **TINY)


def show_letter(letter="A", font="DejaVu Sans", kernel_size=0.08, k=0.3, noise=0.0):
    """Our detection and Mitra's on a letter, at preview sizes."""
    pts = add_noise(normalize(glyph_points(letter, font, n=1000, seed=SEED))[0], noise, seed=SEED)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    start = time.perf_counter()
    viz.plot_detection(symlib.detect(pts, kernel_size=kernel_size, k=k, seed=SEED, **TINY),
                       ax=axes[0], max_planes=4)
    axes[0].set_title(f"ours ({time.perf_counter() - start:.1f} s): " + axes[0].get_title(), fontsize="medium")
    viz.plot_detection(mitra(pts, seed=SEED, n_pairs=TINY["n_pairs"]), ax=axes[1], max_planes=4)
    axes[1].set_title("Mitra: " + axes[1].get_title(), fontsize="medium")
    for ax in axes:
        if ax.get_legend():
            ax.get_legend().remove()
    plt.show()


show_letter()

# %%
_ = widgets.interact(
    show_letter,
    letter=widgets.Dropdown(options=list("ABCDEHIMOTUVWXY"), value="A"),
    font=widgets.Dropdown(options=FONTS, value="DejaVu Sans"),
    kernel_size=widgets.SelectionSlider(options=(0.025, 0.05, 0.08, 0.12), value=0.08),
    k=widgets.SelectionSlider(options=(0.3, 0.5), value=0.3),
    noise=widgets.SelectionSlider(options=levels, value=0.0),
)

# %% [markdown]
# **Guided questions** (answer them with the widget, then open the answers).
#
# 1. On the A, move `kernel_size` from 0.08 down to the paper's 0.025. What happens to our
#    detector's lines at this tiny size (3000 pairs, 32 particles), and why?
# 2. Pick the H and set the noise to 5%. Which lines do ours and Mitra keep, and how does that
#    compare with the larger runs of Section 2?

# %% [markdown] tags=["answer"]
# 1. At kernel 0.025 our detector keeps no line on the clean A (the title says "no symmetry
#    found"), while Mitra keeps the axis. With 3000 pairs and 32 particles a kernel that narrow
#    leaves the axis's votes too thin to form a mode that a particle climbs to and holds, so no
#    candidate lies close enough to the axis to pass the verification; the paper's 0.025 goes
#    with 50 000 pairs and 200 particles. From 0.08 up the axis is back. (At 5% noise this run
#    does keep the axis at 0.025 too: one seed of a tiny run, not a rule.)
# 2. On the H at 5% noise (kernel 0.08) both keep two lines, the vertical axis first and then
#    the horizontal line, as in the larger runs of Section 2: at 5% noise the horizontal line
#    passes the verification whichever detector proposes it.

# %% [markdown]
# ## Summary
#
# * After Langevin, DBSCAN on the premetric groups the particles into modes; each mode is a
#   plane, verified on the shape by its largest connected supported region (a letter's counter
#   linked to its outline) and ranked by how far that region beats what random pairs' lines
#   reach on the same points, scaled down where fewer than 3% of the particles reached it.
# * Judged against chance and not by its share of the letter, a line that maps only a part of
#   the shape can pass; the paper's share threshold is `min_support`. A shape made of separate
#   parts has each part's lines judged against chance on that part as well.
# * Noise raises every line's support and the chance level with it; at 5% little separates the
#   two. The quantitative comparison is Chapter 7's.
#
# Next, in Chapter 6: the same pipeline on 3D shapes, meshes and incomplete scans.
