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
# # Chapter 7 - Scoring detections: ground truth, protocols and the benchmark
#
# **The question.** A detector returns a ranked list of planes. When is a plane "right", how do
# we count the planes it missed and the ones it made up, and what do the benchmark tables of the
# paper - and ours - actually measure?
#
# **You will learn**
#
# * where the ground truth comes from: the letters' global and partial axes
#   (`letter_ground_truth`) and the 3D library's planes by construction;
# * greedy one-to-one matching, precision, recall and F1 under the strict and the loose protocol;
# * the two point-based scores of the paper: association (a precision proxy) and compression (a
#   recall proxy), and the round trip `compress` / `decompress`;
# * how to read the benchmark tables beside the paper's numbers, and how to recompute a small
#   part of them live.
#
# **You need** Chapter 5. About 25 minutes.
#
# **Paper.** Section 4.6 (metrics), Section 5 (Tables of 2D and 3D results), appendix A.

# %%
# %matplotlib inline
import csv
import tempfile
import time
from pathlib import Path

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial import cKDTree

import symlib
from symlib import viz
from symlib.association_score import association, association_fractions
from symlib.baselines import mitra
from symlib.bench import ablation_tables, run_benchmark
from symlib.bench_scoring import metric_eps
from symlib.compression import compress, decompress
from symlib.exercises import check_association, check_greedy_matching
from symlib.groundtruth import letter_ground_truth
from symlib.metrics import PROTOCOLS, plane_distance, precision_recall_f1
from symlib.shapes import FONTS, glyph_points, normalize
from symlib.symmetry import reflect_points

SEED = 0
rng = np.random.default_rng(SEED)
plt.rcParams["figure.dpi"] = 100
RESULTS = Path("../results") if Path("../results").is_dir() else Path("results")
PREVIEW = dict(n_pairs=10_000, n_particles=64, n_steps=80, kernel_size=0.08, engine="exact")

# %% [markdown]
# ## 1. Ground truth
#
# **Letters.** The paper's letters were annotated by hand. Ours come from a reproducible rule
# (`symlib.groundtruth`): all-pairs proposals, mirror support off the axis, clustering, refit and
# a written review rule. Each glyph has its *global* axes (the whole letter maps onto itself)
# and *partial* ones (a large part of the outline maps onto the outline, but not all of it). In
# DejaVu Sans, below, the A and the H have one global, vertical axis each and no partial one; the
# E has no global axis but three partial, horizontal ones, and the X two partial ones. The axes
# are stored in em units and converted to the normalized units of a sample with its
# `Normalization`.
#
# **3D.** The library's shapes are assemblies of boxes and cylinders; their planes are known by
# construction, global or partial (a plane of some parts only).

# %%
def letter(c, font="DejaVu Sans", n=1000):
    """Normalized points of a glyph and its ground truth in the same units."""
    pts, norm = normalize(glyph_points(c, font, n=n, seed=SEED))
    return pts, letter_ground_truth(c, font, normalization=norm), norm


fig, axes = plt.subplots(1, 4, figsize=(14, 3.6))
for ax, c in zip(axes, "AEHX", strict=True):
    pts, _, norm = letter(c)
    whole = letter_ground_truth(c, normalization=norm, kind="global")
    parts = letter_ground_truth(c, normalization=norm, kind="partial")
    viz.plot_shape(pts, whole + parts, ax=ax, point_size=2,
                   labels=["global"] * len(whole) + ["partial"] * len(parts))
    ax.set_title(f"{c}: {len(whole)} global, {len(parts)} partial", fontsize="medium")
    if ax.get_legend():
        ax.get_legend().remove()
table = symlib.load_shape("table", n=2000, seed=SEED)
print("table:", [p.kind for p in table.planes])

# %% [markdown]
# ## 2. Matching, precision, recall and F1
#
# Two planes are compared by the angle between their normals and the difference of their offsets
# (with $(n, o)$ and $(-n, -o)$ the same plane), in normalized units. A protocol is a tolerance:
#
# * **strict**: angle $\le 5°$ and offset $\le 0.05$;
# * **loose**: angle $< 20°$ and offset $< 0.3$, the tolerance of the authors' evaluation code.
#
# Predictions are matched greedily in their order (strongest first), each to the closest still
# unmatched ground-truth plane within tolerance, closeness being
# $\text{angle}/\text{max\_angle} + \text{offset}/\text{max\_offset}$. Then
# $P = \mathrm{TP}/\#\text{pred}$, $R = \mathrm{TP}/\#\text{gt}$, $F_1 = 2PR/(P + R)$.

# %%
print("protocols (max angle in degrees, max offset, bounds included):", PROTOCOLS)
pts, gt, _ = letter("A")
start = time.perf_counter()
ours = symlib.detect(pts, seed=SEED, **PREVIEW)  # normalized input: planes come back normalized
theirs = mitra(pts, seed=SEED, n_pairs=PREVIEW["n_pairs"])
print(f"two detections in {time.perf_counter() - start:.1f} s")
for name, det in (("ours", ours), ("Mitra", theirs)):
    print(f"{name}: {len(det.symmetries)} planes")
    for s in det.symmetries:
        closest = min((plane_distance((s.normal, s.offset), g) for g in gt), default=(np.nan, np.nan))
        print(f"   normal {np.round(s.normal, 3)}, offset {s.offset:+.3f}: closest truth "
              f"{closest[0]:5.1f} deg, {closest[1]:.3f} away")
    for protocol in ("strict", "loose"):
        sc = precision_recall_f1(det, gt, protocol)
        print(f"   {protocol:6s}: P {sc['precision']:.2f}  R {sc['recall']:.2f}  F1 {sc['f1']:.2f} "
              f"(tp {sc['tp']}, fp {sc['fp']}, fn {sc['fn']})")

fig, axes = plt.subplots(1, 3, figsize=(13, 4))
viz.plot_shape(pts, gt, ax=axes[0], point_size=2)
axes[0].set_title("A: ground truth", fontsize="medium")
viz.plot_detection(ours, ax=axes[1], point_size=2)
viz.plot_detection(theirs, ax=axes[2], point_size=2)
axes[1].set_title("ours: " + axes[1].get_title(), fontsize="medium")
axes[2].set_title("Mitra: " + axes[2].get_title(), fontsize="medium")
for ax in axes[1:]:
    ax.get_legend().remove()

# %% [markdown]
# ### Exercise 1: greedy matching for precision and recall
#
# Write `greedy_precision_recall(pred, gt, max_angle, max_offset)` for rows
# `[*unit_normal, offset]` (arrays of shape (m, 3) and (g, 3)), returning `(precision, recall)`.
# For each prediction in order, among the unmatched ground-truth planes with angle
# $\le$ `max_angle` and offset difference $\le$ `max_offset`, take the one of least cost and mark
# it matched. Orient first: if $n_p \cdot n_g < 0$ compare $o_p$ with $-o_g$ (if it is exactly 0,
# take the smaller of the two differences). With no predictions *and* no ground truth return
# (1, 1); an empty denominator otherwise gives 0.

# %% tags=["solution"]
def greedy_precision_recall(pred, gt, max_angle, max_offset):
    """Precision and recall of greedy one-to-one matching (inclusive tolerances)."""
    d = 2
    taken, tp = np.zeros(len(gt), dtype=bool), 0
    for row in pred:
        best, best_j = np.inf, -1
        for j, g in enumerate(gt):
            cos = row[:d] @ g[:d]
            angle = np.degrees(np.arccos(min(1.0, abs(cos))))
            same, flipped = abs(row[d] - g[d]), abs(row[d] + g[d])
            offset = same if cos > 0 else flipped if cos < 0 else min(same, flipped)
            cost = angle / max_angle + offset / max_offset
            if not taken[j] and angle <= max_angle and offset <= max_offset and cost < best:
                best, best_j = cost, j
        if best_j >= 0:
            taken[best_j] = True
            tp += 1
    if len(pred) == 0 and len(gt) == 0:
        return 1.0, 1.0
    return (tp / len(pred) if len(pred) else 0.0), (tp / len(gt) if len(gt) else 0.0)


# %%
check_greedy_matching(greedy_precision_recall)

# %% [markdown]
# ## 3. Association and compression on one shape
#
# Both rate a set of planes on the *points*, without ground truth.
#
# * **Association** (higher is better, a precision proxy): for each plane $j$ the fraction $f_j$
#   of points whose mirror image lies within $\epsilon$ of *another* point; the score is the area
#   under $S(\tau) = \frac{1}{m}\#\{j : f_j > \tau\}$ for $\tau \in [0, 1]$ - about the mean of
#   the $f_j$. A spurious plane with little support pulls it down.
# * **Compression** (lower is better, a recall proxy): greedily apply the plane that removes the
#   most points (each removed point is rebuilt as the mirror image of a kept one, within
#   $\epsilon$); the score is the bytes kept over the original bytes. Missing a symmetry leaves
#   points that could have been removed.

# %%
eps = metric_eps(pts)
for name, det in (("ours", ours), ("Mitra", theirs)):
    fractions = association_fractions(pts, det, eps)
    packed = compress(pts, det, eps)
    decoded = decompress(packed)
    to_decoded = cKDTree(decoded).query(pts)[0].max()
    to_input = cKDTree(pts).query(decoded)[0].max()
    print(f"{name}: fractions {np.round(fractions, 2)}, association "
          f"{association(pts, det, eps):.3f}; compression ratio {packed.ratio:.3f} "
          f"({len(packed.retained)} of {len(pts)} points kept, {len(packed.planes)} steps); "
          f"decompress round trip within eps = {eps:.3f}: "
          f"{bool(to_decoded <= eps + 1e-9 and to_input <= eps + 1e-9)}")

fractions = association_fractions(pts, ours, eps)
tau = np.linspace(0, 1, 201)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
axes[0].plot(tau, (fractions[None] > tau[:, None]).mean(axis=1), drawstyle="steps-post")
axes[0].set_xlabel("tau")
axes[0].set_ylabel("share of planes with f > tau")
axes[0].set_title("association: area under this curve", fontsize="medium")
packed = compress(pts, ours, eps)
viz.plot_shape(packed.retained, ax=axes[1], point_size=3)
_ = axes[1].set_title(f"kept after compression: {len(packed.retained)} of {len(pts)} points",
                      fontsize="medium")

# %% [markdown]
# **Predict, then run.** Add a wrong plane to ours - the diagonal through the A's centre, normal
# $(1, 1)/\sqrt{2}$, offset 0 - and score the two planes again. Before you run the cell: roughly
# what will the association become, and will the compression ratio get worse (higher), stay the
# same, or get better (lower)?

# %%
diagonal = (np.array([1.0, 1.0]) / np.sqrt(2), 0.0)
for name, planes in (("ours", [(s.normal, s.offset) for s in ours.symmetries]),
                     ("ours + diagonal", [(s.normal, s.offset) for s in ours.symmetries]
                      + [diagonal])):
    packed = compress(pts, planes, eps)
    print(f"{name:15s}: fractions {np.round(association_fractions(pts, planes, eps), 3)}, "
          f"association {association(pts, planes, eps):.3f}; compression ratio "
          f"{packed.ratio:.3f} ({len(packed.planes)} steps, removed per step "
          f"{[int(n) for n in packed.n_removed]})")

# %% [markdown] tags=["answer"]
# The association falls from 1.000 to 0.561: it is about the mean of the planes' fractions, and
# the diagonal maps only 12% of the points (0.123) near another point, so one wrong plane halves
# the score - that is what makes it a precision proxy. The compression ratio does not get worse:
# it improves a little, from 0.507 to 0.486, because the compressor uses the diagonal as a second
# step only where it saves bytes (it removes a few more points after the axis has removed half).
# A wrong plane can never make the compression worse, so compression alone cannot tell a good
# set of planes from one padded with wrong ones; read the two scores together.

# %% [markdown]
# ### Exercise 2: the association score
#
# Write `association_score(points, planes, eps)` for a list of `(normal, offset)` planes: for each
# plane, reflect the points (you may use `reflect_points`) and find, for each image, the nearest
# point *other than the point itself* - query two neighbours with `cKDTree.query(..., k=2)` and
# skip the one whose index is the point's own. Return the mean over planes of the fractions within
# `eps` (the area under the survival curve), and 0 for no planes.

# %% tags=["solution"]
def association_score(points, planes, eps):
    """Association of a set of planes: mean share of points with a mirror partner within eps."""
    if len(planes) == 0:
        return 0.0
    tree = cKDTree(points)
    fractions = []
    for normal, offset in planes:
        dist, idx = tree.query(reflect_points(points, normal, offset), k=2)
        other = np.where(idx[:, 0] == np.arange(len(points)), dist[:, 1], dist[:, 0])
        fractions.append(np.mean(other <= eps))
    return float(np.mean(fractions))


# %%
check_association(association_score)

# %% [markdown]
# ## 4. The benchmark tables, beside the paper's
#
# `symlib bench 2d` and `symlib bench 3d` run every (method, shape, noise level) as one task and
# write `results/benchmark_2d.csv` and `benchmark_3d.csv`: one row per method and noise level,
# strict and loose scores pooled over the shapes, and the ranked measures. The 2D run is the full
# benchmark, 26 letters x 10 fonts x 4 noise levels x 3 methods (3120 tasks, about 80 minutes on
# two cores); the 3D run is the 7 library shapes and 8 composite assemblies. They take long, so
# they are commands, not notebook cells; this notebook reads what they wrote, and says so when a
# file is not there.
#
# **Our data and ground truth differ from the paper's**: our letters are 10 system fonts with a
# rule-based annotation (the paper used its own fonts and hand annotation), and our 3D set is the
# small procedural library, not the paper's meshes. The numbers are comparable in kind, not one to
# one.

# %%
PAPER_F1 = {
    2: {"noise": (0.0, 0.01, 0.03, 0.05), "Langevin (paper)": (0.576, 0.540, 0.481, 0.443),
        "Mitra (paper)": (0.602, 0.208, 0.287, 0.347),
        "Mitra + DBSCAN (paper)": (0.517, 0.182, 0.120, 0.097)},
    3: {"noise": (0.0, 0.01, 0.03), "Langevin (paper)": (0.745, 0.677, 0.440),
        "Mitra (paper)": (0.590, 0.495, 0.347), "PRS-Net (paper)": (0.249, 0.126, 0.227),
        "E3Sym (paper)": (0.322, 0.193, 0.249)},
}


def load_table(name):
    """Rows of results/<name>.csv as dicts, or None when it is not there."""
    path = RESULTS / f"{name}.csv"
    if not path.exists():
        print(f"results/{name}.csv is not there yet (run `symlib bench`); skipped.")
        return None
    with path.open() as f:
        return list(csv.DictReader(f))


fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
for ax, dim in zip(axes, (2, 3), strict=True):
    paper = PAPER_F1[dim]
    for name, values in paper.items():
        if name != "noise":
            ax.plot(paper["noise"], values, "o--", alpha=0.5, label=name)
    rows = load_table(f"benchmark_{dim}d")
    if rows is not None:
        print(f"{dim}D benchmark (results/benchmark_{dim}d.csv):")
        print(f"  {'method':14s} {'noise':>5s} {'F1 strict':>9s} {'AP':>5s} {'F1 loose':>8s} "
              f"{'P':>5s} {'R':>5s} {'shapes':>6s}")
        for r in rows:
            print(f"  {r['method']:14s} {float(r['noise']):5.2f} {float(r['f1']):9.3f} "
                  f"{float(r['ap']):5.3f} {float(r['f1_loose']):8.3f} "
                  f"{float(r['precision']):5.2f} {float(r['recall']):5.2f} {r['n_shapes']:>6s}")
        for method in dict.fromkeys(r["method"] for r in rows):
            mine = [r for r in rows if r["method"] == method]
            ax.plot([float(r["noise"]) for r in mine], [float(r["f1"]) for r in mine], "s-",
                    label=f"{method} (ours, strict)")
    ax.set_xlabel("noise (normalized units)")
    ax.set_ylabel("F1")
    ax.set_ylim(0, 1)
    ax.set_title(f"{dim}D: F1 against noise", fontsize="medium")
    ax.legend(fontsize="small", frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0))
fig.tight_layout()

# %% [markdown]
# **Held out or not.** The detector's defaults were tuned on DejaVu Sans, so the full 2D table
# mixes the tuning font with nine fonts it never saw. The per-shape rows
# (`results/benchmark_2d_shapes.csv`, one per task) let us split them ourselves: pooled F1 is
# 2 TP / (predictions + ground-truth axes), summed over the shapes of a group (in 2D no axis is
# "don't care", so `n_gt` counts them all).

# %%
per_shape = load_table("benchmark_2d_shapes")
if per_shape is not None:
    print(f"{'method':14s} {'fonts':9s}" + "".join(f"{n:>8g}" for n in (0, 0.01, 0.03, 0.05)))
    for method in ("langevin", "mitra", "mitra_dbscan"):
        for label, keep in (("tuning", lambda f: f == "DejaVu Sans"),
                            ("held out", lambda f: f != "DejaVu Sans")):
            cells = []
            for noise in (0.0, 0.01, 0.03, 0.05):
                group = [r for r in per_shape if r["method"] == method
                         and float(r["noise"]) == noise and keep(r["shape"].split("/")[-1])]
                tp = sum(int(r["tp_strict"]) for r in group)
                total = sum(int(r["n_pred"]) + int(r["n_gt"]) for r in group)
                cells.append(2 * tp / total)
            print(f"{method:14s} {label:9s}" + "".join(f"{v:8.3f}" for v in cells))

# %% [markdown]
# **Reading the tables.** The paper's key claim is robustness: in 2D its F1 falls slowly with
# noise (0.58 to 0.44) while Mitra's drops sharply from clean to 1% noise (0.60 to 0.21). The
# paper's numbers use the loose tolerance of the authors' evaluation code. In our tables the
# protocol changes little: loose F1 is within about 0.06 of strict F1 in every row but 3D
# Langevin's at 3% noise (every method refits its planes on the shape before they are scored), so
# the planes that are found are mostly within the strict 5 degrees and 0.05. 3D Langevin at 3% is
# the exception, 0.72 loose against 0.61 strict: there some found planes, most of them planes of
# a composite's small parts, are within 20 degrees and 0.3 of a ground-truth plane but not within
# 5 degrees and 0.05.
#
# Besides F1 at each detector's own threshold, the tables give the *ranked* measures of the
# symmetry-detection competitions: every detected plane has a score, the planes of all shapes are
# pooled and sorted by it, and AP is the area under the precision-recall curve swept over that
# score (`symlib.metrics.ranked_scores`). On all 260 letters our Langevin detector is above
# Mitra in AP at every level (0.76 / 0.74 / 0.78 / 0.66 against 0.65 / 0.60 / 0.75 / 0.63) and in
# F1 clean, at 1% and at 5% (0.78 / 0.77 / 0.71 against 0.74 / 0.70 / 0.71), and behind it in F1
# at 3% (0.74 against 0.76). It returns more planes, at a lower precision (0.66-0.78 against
# 0.71-0.83), and finds more of them (recall 0.76-0.86 against 0.62-0.80). On the nine held-out
# fonts the picture is the same; on the tuning font alone Langevin is ahead clean and at 1%,
# behind at 3% (0.72 against 0.76) and level at 5% (0.69 and 0.69). Two things put its clean F1
# above Mitra's (`results/README.md`, "Counters, and the mass of a mode"): a letter's counter now
# belongs to the region of a plane that maps the letter onto itself, and a line that few
# particles reached must hold more beyond chance: the dynamics' evidence weighs in the score.
# Under noise the verification, which both detectors share, refits each candidate point-to-plane
# (`results/README.md`, "The refit under noise") and measures supports on the outline smoothed
# by a moving-least-squares projection ("What decides at 5% noise (2D)"); both lifted Mitra at
# least as much as Langevin, and the smoothing raised both at 5% (Langevin's F1 from 0.66 to
# 0.71 on all 260 letters).
# Langevin verifies many more candidates (its modes, about 130 a letter, against Mitra's 7-17
# clusters), and more of its weak lines pass just above the margin. Mitra
# with DBSCAN in place of mean-shift loses most of its recall once there is noise, as in the
# paper's Table A3. Every detector is verified the same way: a plane is kept when its largest
# connected region beats what the planes of random point pairs reach on the same points
# (`symlib.chance.chance_support`), which keeps a part's symmetry and rises with the noise band;
# on a shape of separate parts each part's planes are also judged against chance on that part
# (Chapter 5).
#
# In 3D, where half of our pairs are local (Chapter 6), Langevin is above both Mitra baselines in
# F1 and AP at every level (F1 0.81 / 0.78 / 0.61 against 0.34 / 0.30 / 0.23; the paper's own
# data gave it 0.75 / 0.68 / 0.44). Three things raised it. Judging the composites' parts on their
# own took it from 0.49 / 0.35 / 0.24 to 0.62 / 0.43 / 0.29: on the whole shape, random planes
# across the largest box's faces reach more than a small box's own planes hold. Refitting each
# candidate on the shape point-to-plane (`symlib.refit.refine_planes`, where symlib departs
# from the paper, which verifies the modes as found) took it from 0.61 / 0.48 / 0.31 to 0.78 /
# 0.74 / 0.60: a mode of the votes starts several degrees off a small part's plane, and the
# point-to-point fit of Mitra et al. cannot correct a tilt where a plane swaps two parallel
# faces. Judging and refitting a part's plane on its own region in that part, not on its largest
# region anywhere, took it to the numbers above: a plane of a small box can hold more of a big
# box by chance, across its faces, than of its own box. The composites now score 0.91 / 0.85 /
# 0.66, the
# library's one-piece shapes 0.58 / 0.60 / 0.48: there random planes across the large flat faces
# of a table or a chair already hold more than a leg's plane can. Every choice behind these
# numbers was made on these 15 shapes; the held-out check is the generated assemblies
# (`results/generated50_parts.md`). Treat the numbers as findings about this implementation on
# our data.
#
# ## 5. Ablations: steps, k, kernel size, extraction, views
#
# The appendix varies one setting at a time (Tables A1-A3). `python benchmarks/run_ablations.py`
# runs the same studies on subsets small enough for 2 CPU cores (the subsets are in its
# docstring and in `results/ablations.md`) and writes one `results/ablation_<name>_<dim>d.csv`
# per study; the cell below draws every one it finds: the swept value on the x axis, the strict
# (solid) and loose (dotted) F1 on the y axis.

# %%
ABLATION_LABELS = {"steps": "Langevin steps (our schedule)", "k": "k", "kernel": "kernel size",
                   "views": "views", "extraction": "noise"}
studies = ablation_tables(RESULTS)
if not studies:
    print("no ablation results yet (run `python benchmarks/run_ablations.py`)")
else:
    ncols = min(3, len(studies))
    nrows = -(-len(studies) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.8 * ncols, 3.2 * nrows), squeeze=False)
    for ax in axes.flat[len(studies):]:
        ax.set_visible(False)
    for ax, path in zip(axes.flat, studies, strict=False):
        with path.open() as f:
            rows = list(csv.DictReader(f))
        name = path.stem.split("_")[1]
        if name == "extraction":  # one line per method, against noise
            groups = {r["method"]: [] for r in rows}
            for r in rows:
                groups[r["method"]].append((float(r["noise"]), r))
        else:  # one line per noise level, against the swept value
            groups = {f"noise {float(r['noise']):g}": [] for r in rows}
            for r in rows:
                groups[f"noise {float(r['noise']):g}"].append((float(r["value"]), r))
        for label, pts in groups.items():
            xs = [x for x, _ in pts]
            line, = ax.plot(xs, [float(r["f1"]) for _, r in pts], "o-", label=label)
            ax.plot(xs, [float(r["f1_loose"]) for _, r in pts], ":", color=line.get_color())
        if name == "steps":
            ax.set_xscale("log")
            ax.minorticks_off()
            steps = sorted({float(r["value"]) for r in rows})
            ax.set_xticks(steps, [f"{x:g}" for x in steps])
        ax.set_ylim(0, 1)
        ax.set_xlabel(ABLATION_LABELS.get(name, name))
        ax.set_title(path.stem.replace("ablation_", ""), fontsize="medium")
        ax.legend(fontsize="x-small", frameon=False)
    for row in axes:
        row[0].set_ylabel("F1 (strict solid, loose dotted)")
    fig.tight_layout()

# %% [markdown]
# **Reading the ablations.** The ablation studies run with their own settings, not those of the
# benchmark tables above, so their F1 levels are not the tables'; read them for how F1 moves
# with each setting. Each study is one run, seed 0, on 13 letters or the 7 library shapes, so a difference
# of 0.03-0.04 in F1 is one or two planes and within the spread between seeds. The studies
# and the convergence measure below were all run with the current defaults.
#
# * **Steps** (2D, 13 held-out letters, noise 0 / 3%): F1 0.50 / 0.67 after 10 steps of our
#   schedule, 0.45 / 0.61 after 20, 0.64 / 0.59 after 40, 0.73 / 0.63 after 80, 0.74 / 0.53
#   after 160 and 0.72 / 0.65 after 320 (AP clean 0.39 / 0.42 / 0.61 / 0.65 / 0.76 / 0.71). Clean,
#   F1 and AP rise up to 80-160 steps and then level off: the paper's trend, in our range of
#   steps. It appears because a line that few particles reached must now hold more beyond
#   chance (the mass of its mode is evidence in its score), and the particles gather with the
#   steps; before that weight F1 was flat (0.62-0.77 with no trend). At 3% F1 has no trend
#   (0.53-0.67) and AP moves between 0.57 and 0.77 with no order in the steps: one or two lines
#   on 13 letters. (The 3% rows were rerun after the smoothing of noisy outlines; before it F1
#   was 0.48-0.52 there. A step count given explicitly is split 5 to 1 into walking and
#   noise-free steps, the 2D default 60 to 20, so the study's 80 is not quite the default; the
#   default scores 0.80 / 0.60 in the extraction study below.)
#   A second measure of convergence, how well a shorter
#   run's top-5 planes agree with a 320-step run's (an F1 of one against the other; 13 other
#   letters, same seed, `benchmarks/bench_convergence.py`): 0.88 after 20 steps, 0.90 after 40,
#   0.91 after 80. In 3D (7 shapes, clean) F1 is 0.55 / 0.59 / 0.55 / 0.57 / 0.59 at 15 / 30 /
#   60 / 120 / 240 steps and AP 0.43 / 0.48 / 0.42 / 0.44 / 0.45: flat within about one plane,
#   no rise with more steps. (The default schedule also has 60 steps, but split as 40 walking and
#   20 noise-free; a step count given explicitly is split 5 to 1, 50 and 10, which is why the
#   default scores 0.58 in the k and kernel studies and 0.55 here.) The paper's Table A1 needs
#   1K-50K steps because its single noise level takes small steps (0.02-0.06 of a mean-shift
#   step); our annealing ends with full mean-shift steps, so it converges in tens of steps.
# * **k** (3D): F1 0.54 / 0.58 / 0.53 / 0.55 at k = 0.3 / 0.5 / 0.8 / 1 (paper 0.73 / 0.86 / 0.71 /
#   0.73): the peak is at the default 0.5, as in the paper, but ours is a plane or two high
#   where the paper's is clear.
# * **Kernel size** (3D): 0.49 / 0.56 / 0.58 / 0.59 at 0.2 / 0.1 / 0.08 / 0.05 (paper 0.70 / 0.85 /
#   0.86 / 0.56): the widest kernel is the worst, as in the paper, but our narrowest does not
#   fall, where the paper's does; the widest is also the slowest (8.4 s a shape against 5.7 at
#   the default) since every vote matters.
# * **Extraction** (2D, Table A3): with DBSCAN in place of mean-shift, our Mitra's F1 falls from
#   0.64 to 0.48 on clean letters, from 0.48 to 0.14 at 1% noise, from 0.37 to 0.10 at 3% and
#   from 0.48 to 0.24 at 5%. The paper's DBSCAN variant loses little at 1% (0.21 -> 0.18) and more
#   than half at 3% (0.29 -> 0.12); ours loses more than half at every noisy level, so the
#   collapse is a finding about our reimplementation, not a reproduction of the paper's table.
#   Our Langevin detector, which uses DBSCAN only on converged particles, scores
#   0.80 / 0.72 / 0.60 / 0.48 at 0 / 1 / 3 / 5% against Mitra's 0.64 / 0.48 / 0.37 / 0.48: above
#   it clean and at 1% and 3% and level at 5% on these 13 letters (their own noise draws, so
#   their 3% and 5% rows differ from the benchmark table's by a few lines each way).
# * **Sparse views** (3D): 0.55 / 0.52 / 0.54 F1 from 4 / 6 / 8 depth maps against 0.58 from
#   surface samples of the whole mesh (the default rows of the k and kernel studies): the global
#   planes survive partial scans (Chapter 9).
#
# ## 6. A small live recomputation
#
# `run_benchmark` on the first letter of the `--quick` subset (the A of DejaVu Sans, 500 points),
# clean and at 3% noise, for both methods with the same 5000 pairs: the whole code path of the
# benchmark in well under a minute, most of it the first call's compilation. One letter is a smoke
# test, not a measurement.

# %%
# Settings: both methods get 5000 pairs, and ours this chapter's PREVIEW settings otherwise
# (64 particles, 80 steps, kernel 0.08): under a second per letter once compiled (the first call
# also compiles). The --quick defaults (2000 votes, 32 particles) are sized for the test suite.
SMOKE = {"langevin": dict(PREVIEW, n_pairs=5000), "mitra": {"n_pairs": 5000}}
start = time.perf_counter()
summary, paths = run_benchmark(2, methods=("mitra", "langevin"), quick=True, limit=1,
                               noise=(0.0, 0.03), kwargs=SMOKE, out=tempfile.mkdtemp(),
                               progress=False)
print(f"in {time.perf_counter() - start:.1f} s, written to {paths['csv'].parent}:")
for r in summary:
    print(f"  {r['method']:9s} noise {r['noise']:.2f}: F1 strict {r['f1']:.2f} (P "
          f"{r['precision']:.2f}, R {r['recall']:.2f}), loose {r['f1_loose']:.2f}, "
          f"association {r['association']:.2f}, compression {r['compression']:.2f}, "
          f"{r['seconds']:.1f} s per shape")

# %% [markdown]
# **What to notice.** On the clean A both methods find its one vertical axis (F1 1, association
# 1, and compression 0.51: the plane removes half the points). At 3% noise Mitra still returns
# only that axis, refit so close to the A's own axis that association and compression are those
# of the clean A (1.00 and 0.51), though the plane was found on the noisy points and is scored on
# the clean A. Ours returns the axis and two false lines (precision 0.33, so F1 0.50; with the
# three planes association is 0.56 and compression 0.39): on this small A (500 points, 5000
# pairs, 64 particles) the smoothed outline that noisy shapes are verified on lets two of its
# many weak candidates pass, where Mitra hands the verification only a few. One letter is a
# smoke test of the code path; Section 2's tables are the measurement.
# Even a smoke test needs enough votes for its kernel: the paper's 2D kernel, 0.025, is sized for
# 50 000 votes, and with a few thousand a mode of so narrow a kernel holds too few of them. So
# these settings use 0.08, as do the `--quick` defaults (2000 votes).
#
# ## 7. Try it
#
# Mitra's detection (3000 pairs, under a second) on any letter and font against the ground truth,
# scored under either protocol. The first call draws the defaults, the E of DejaVu Sans: Mitra
# finds two of its three partial axes, so precision is 1 and recall 2/3. The sliders below re-run
# it.

# %%
def show_scores(c="E", font="DejaVu Sans", protocol="loose"):
    """Ground truth and Mitra's detection of a letter, with the scores under a protocol."""
    pts, gt, _ = letter(c, font)
    det = mitra(pts, seed=SEED, n_pairs=3000)
    sc = precision_recall_f1(det, gt, protocol)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    viz.plot_shape(pts, gt, ax=axes[0], point_size=2)
    axes[0].set_title(f"{c} ({font}): {len(gt)} ground-truth axes", fontsize="medium")
    viz.plot_detection(det, ax=axes[1], point_size=2)
    axes[1].set_title(f"Mitra, {protocol}: P {sc['precision']:.2f} R {sc['recall']:.2f} "
                      f"F1 {sc['f1']:.2f}", fontsize="medium")
    if axes[1].get_legend():
        axes[1].get_legend().remove()
    plt.show()


show_scores()

# %%
_ = widgets.interact(
    show_scores,
    c=widgets.Dropdown(options=list("ABCDEHIKMOTUVWXY"), value="E"),
    font=widgets.Dropdown(options=FONTS, value="DejaVu Sans"),
    protocol=widgets.ToggleButtons(options=("strict", "loose"), value="loose"),
)

# %% [markdown]
# **Questions to answer with the widget** (in the cells below):
#
# 1. Keep the E of DejaVu Sans and switch the protocol to strict. Do the scores change? What does
#    that say about the axes Mitra found, and about the one it did not?
# 2. Choose the O. What are the ground truth and the scores? Why can a detector that votes with
#    pairs of points find an almost round outline hard?

# %% [markdown] tags=["answer"]
# Nothing changes: P 1.00, R 0.67 and F1 0.80 under both protocols. The two axes Mitra found are
# within the strict 5 degrees and 0.05 of ground-truth axes, so loosening the tolerance cannot
# add matches; the third partial axis is not found roughly, it is not returned at all, and no
# tolerance recovers a plane that is not in the list.

# %% [markdown] tags=["answer"]
# The O has two ground-truth axes, the vertical and the horizontal one, and Mitra returns no plane
# at all: P 0.00, R 0.00, F1 0.00 (no predictions against a non-empty ground truth score 0). An
# almost round outline is a mirror image of itself, nearly, about a line through its centre in
# any direction, so the pairs' votes spread over all directions instead of piling up on two;
# and planes of random pairs already map more than half of this O onto itself (its
# `det.params["chance_support"]` is 0.57), so no candidate beats chance by enough to be kept.

# %% [markdown]
# ## Summary
#
# * Ground truth: the letters' global and partial axes from a written rule, the 3D library's
#   planes by construction; both in normalized units for scoring.
# * Precision, recall and F1 come from greedy one-to-one matching under a tolerance; the strict
#   protocol asks for 5 degrees and 0.05, the loose one (the paper's) for 20 degrees and 0.3. On
#   our refitted planes the two differ by at most 0.07 F1 in the benchmark tables, except for 3D
#   Langevin at 1% noise (0.13).
# * Association rates how well the found planes are supported (precision), compression how much
#   of the shape they explain (recall); `decompress` rebuilds the points within $\epsilon$.
# * The benchmark tables are computed by commands into `results/`; our data and ground truth are
#   not the paper's, so compare trends, not digits.
