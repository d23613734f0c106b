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
# # Appendix A1 - The fast engine: only the votes that matter
#
# *For maintainers; outside the numbered course.* Chapter 4 runs annealed Langevin with
# `engine="exact"`: every particle against every vote, one premetric per pair and step - at the
# paper's size 200 x 50,000 = 10^7 per step. The default engine of `symlib.detect`
# (`engine="fast"`, in `symlib.engine`) computes the same field while evaluating only the votes
# whose weight can matter. This appendix shows the three facts it rests on, on the votes of
# Chapter 4's square, and checks that both engines land on the same particles.

# %%
# %matplotlib inline
import time

import jax
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

import symlib
from symlib import langevin, viz
from symlib.blocks import vote_blocks
from symlib.pipeline import make_schedule
from symlib.shapes import normalize
from symlib.space import ReflectionSpace

SEED = 0
rng = np.random.default_rng(SEED)
key = jax.random.PRNGKey(SEED)
plt.rcParams["figure.dpi"] = 100
K = 0.3

# %% [markdown]
# ## 1. The truncation radius
#
# A vote at premetric distance $d$ from $x$ gets the weight $e^{-d^2/\sigma^2}$, so a vote
# farther than $\sqrt{d_{\min}^2 + 16\sigma^2}$ weighs less than $e^{-16}$ of the nearest one
# (`symlib.langevin.CUTOFF` = 4 noise levels). We run Chapter 4's 120-step schedule on the
# square's 3000 votes with the exact engine, and look at the particles at the end of the last
# annealed level, where $\sigma$ is the kernel size.

# %%
square = symlib.load_shape("square", n=300, seed=SEED)
points, _ = normalize(square.points)
space = ReflectionSpace(2, K)
votes = np.asarray(space.pair_votes(points, 3000, SEED)[0])
init = votes[np.random.default_rng(SEED).choice(len(votes), 32, replace=False)]
schedule = make_schedule(2, kernel_size=0.05, n_steps=120)
run = langevin.annealed_langevin(space, votes, init, schedule, key, engine="exact",
                                 record_every=1)
x_late = run.trajectory[schedule.steps_per_level * len(schedule.sigmas) - 1]
sigma = schedule.sigmas[-1]
d = np.asarray(space.geodesic(x_late[:, None], votes[None]))
matters = d**2 <= d.min(axis=1, keepdims=True) ** 2 + (langevin.CUTOFF * sigma) ** 2
print(f"sigma {sigma:g}: votes above e^-16 of the nearest one's weight: "
      f"{matters.sum(axis=1).mean():.0f} of {len(votes)} per particle on average "
      f"(from {matters.sum(axis=1).min()} to {matters.sum(axis=1).max()})")

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.hist(matters.sum(axis=1), bins=16, color="tab:blue")
ax.set_xlabel("votes that matter, per particle")
ax.set_ylabel("particles")
_ = ax.set_title("within the e^-16 radius, at the end of the last level", fontsize="medium")

# %% [markdown]
# ## 2. A Euclidean lower bound, and blocks of 64
#
# From Chapter 3, $d(x, y) \ge \min(\|x - y\|, \|x + y\|)$: the path outside the disc is at
# least the straight segment, and the path through the seam at least the distance to $-y$. So
# the votes are cut into blocks of 64 with bounding boxes (`symlib.blocks.vote_blocks`), and a
# particle evaluates only the blocks whose box comes within the truncation radius of $x$ or of
# $-x$. Below, the bound checked on every pair, and the blocks one particle keeps.

# %%
bound = np.minimum(np.linalg.norm(x_late[:, None] - votes[None], axis=-1),
                   np.linalg.norm(x_late[:, None] + votes[None], axis=-1))
print(f"min(|x - y|, |x + y|) <= d on all {d.size} pairs: {bool((bound <= d + 1e-5).all())}")
blocks = vote_blocks(votes, block=64)
lo, hi = blocks["lo"], blocks["hi"]
x0 = x_late[0]
radius = np.sqrt(d[0].min() ** 2 + (langevin.CUTOFF * sigma) ** 2)


def box_gap(x, lo_, hi_):
    """Euclidean distance from x to each box [lo, hi]."""
    return np.linalg.norm(np.maximum(0.0, np.maximum(lo_ - x, x - hi_)), axis=-1)


kept = np.minimum(box_gap(x0, lo, hi), box_gap(-x0, lo, hi)) <= radius
print(f"{len(lo)} blocks of up to 64 votes; particle 1 keeps {kept.sum()} of them "
      f"(radius {radius:.3f})")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
sample = np.random.default_rng(SEED).choice(d.size, 4000, replace=False)
axes[0].scatter(bound.ravel()[sample], d.ravel()[sample], s=2, alpha=0.4)
top = float(d.max())
axes[0].plot([0, top], [0, top], color="k", lw=1, label="d = bound")
axes[0].set_xlabel("min(|x - y|, |x + y|)")
axes[0].set_ylabel("premetric d(x, y)")
axes[0].legend(frameon=False)
axes[0].set_title("the bound never exceeds d (4000 pairs)", fontsize="medium")
viz.plot_votes(votes, K, ax=axes[1], point_size=1.0)
for i in range(len(lo)):
    axes[1].add_patch(Rectangle(lo[i], *(hi[i] - lo[i]), fill=False, lw=0.8 if kept[i] else 0.3,
                                color="tab:red" if kept[i] else "0.6"))
axes[1].plot(*x0, "k*", ms=12, label="particle 1")
axes[1].plot(*-x0, "k+", ms=12, label="its antipode -x")
axes[1].legend(loc="lower left", fontsize="small")
_ = axes[1].set_title(f"the {kept.sum()} blocks particle 1 evaluates (red)", fontsize="medium")

# %% [markdown]
# ## 3. Which term a block needs, and the straight shortcut
#
# Through the seam, $d \ge (\|x\| - k) + (\|y\| - k)$: a block near $-x$ is needed only when $x$
# and the block are both close to the circle. Near $x$ only, the path through the seam is longer
# than the truncation radius, and near $-x$ only, the path outside is; such a block gets that
# one term, and Alhazen's problem (or the arc around the disc) is solved only where it can
# matter. Where every segment from $x$ to a block clears the invalid disc, the premetric is the
# straight distance $\|x - y\|$ and the field term is mean-shift's $y - x$, at a quarter of the
# cost of a pair that needs the through term. The pruning and the shortcut are exact; only the
# $e^{-16}$ truncation approximates. Below, the fast engine on the same run.

# %%
start = time.perf_counter()
fast = langevin.annealed_langevin(space, votes, init, schedule, key, engine="fast")
fast_seconds = time.perf_counter() - start
straight, premetric = fast.stats["pairs_per_step_by_kind"]
gap = np.abs(fast.particles - run.particles).max()
print(f"fast engine: {straight + premetric:.0f} pairs per step instead of "
      f"{len(init) * len(votes)}, {straight / (straight + premetric):.0%} of them straight; "
      f"{fast_seconds:.1f} s with its compilation")
print(f"largest difference to the exact run's particles: {gap:.1e} normalized units")

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.bar(["exact", "fast: straight", "fast: premetric"],
       [len(init) * len(votes), straight, premetric], color=["0.5", "tab:green", "tab:orange"])
ax.set_ylabel("pairs evaluated per step")
_ = ax.set_title("work per step on the square's 3000 votes", fontsize="medium")

# %% [markdown]
# **Notice** the fast run lands where the exact one does, to within float32 rounding over 120
# steps (the difference printed above). Fewer than half of the pairs it evaluates are straight
# here: the square's axes pass through its centre, so its votes sit on the seam, where paths
# bend around the disc or pass through the seam and a term of the premetric is needed. At this
# preview size (3000 votes, a wide kernel) hundreds of votes per particle still matter and the
# blocks are coarse, so the saving is modest and the compilation dominates; that is why Chapter
# 4 uses the exact engine. At the paper's size (50,000 votes, 200 particles) the fast engine
# evaluates about 2400 votes per 2D particle and step, and a step is 50 to 117 times faster than
# the exact engine's in 2D and 13 to 27 times in 3D, as the VM runs fast or slow (6 warm
# steps in runs of `python benchmarks/bench_detect.py` on 2 CPU cores; the latest is in
# `results/bench_detect.txt`).
