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
# # Chapter 4 - Riemannian Langevin dynamics on the space of reflections
#
# **The question.** Chapter 1 moved particles uphill on a density of votes with Langevin dynamics,
# in flat space. Chapter 3 gave the reflection space its premetric and a walk across the seam.
# How do we put the two together - what vector field pushes a particle towards the votes on a
# curved space with a seam, and how many steps does it take to reach the modes?
#
# **You will learn**
#
# * the field $g_\sigma$ of Chen & Lipman, built from the premetric and its gradient, and why it
#   reduces to the mean-shift vector in flat space;
# * annealed Langevin (Algorithm 1): our schedule of noise levels, the noise and field moves,
#   and the noise-free refinement at the end;
# * what particle trajectories look like on a real shape's votes, with jumps across the seam
#   (the paper's trajectory figure);
# * how the share of converged particles grows with the number of steps;
# * why the library's default engine evaluates only the votes that matter, and still computes
#   the same field.
#
# **You need** Chapters 1 to 3. About 30 minutes.
#
# **Paper.** Section 3.3 ("Langevin Dynamics in Riemannian Geometry"), Algorithm 1 in the
# appendix, the trajectory figure; our schedule is described in the docstring of
# `symlib.langevin`.

# %%
# %matplotlib inline
import time

import ipywidgets as widgets
import jax
import matplotlib.pyplot as plt
import numpy as np

import symlib
from symlib import langevin, viz
from symlib.exercises import check_annealed_level, check_field
from symlib.extract import extract_modes
from symlib.pipeline import make_schedule
from symlib.shapes import normalize
from symlib.space import ReflectionSpace, geodesic_and_grad

SEED = 0
rng = np.random.default_rng(SEED)
key = jax.random.PRNGKey(SEED)
plt.rcParams["figure.dpi"] = 72
K = 0.3  # the paper's 2D radius of the invalid disc

# %% [markdown]
# ## 1. The votes of a square
#
# We take the library's square (rotated, 300 points), normalize it into $[-1, 1]^2$ and embed
# 3000 random point pairs (Chapter 2) - a preview size, so that every run of this chapter takes a
# fraction of a second. Its four axes all pass through the centre, so their
# votes lie on the seam $\|T\| = k$ - each axis appears twice, at $T$ and $-T$.

# %%
square = symlib.load_shape("square", n=300, seed=SEED)
points, normalization = normalize(square.points)
space = ReflectionSpace(2, K)
votes = np.asarray(space.pair_votes(points, 3000, SEED)[0])
truth = [normalization.plane_to_normalized(p.normal, p.offset) for p in square.planes]
print(f"{len(votes)} votes; the {len(truth)} axes in normalized units:")
for normal, offset in truth:
    print(f"  normal {np.round(normal, 3)}, offset {offset:+.3f}")

fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
viz.plot_shape(points, truth, ax=axes[0])
axes[0].set_title("the square and its axes")
viz.plot_votes(votes, K, ax=axes[1], bins=120)
_ = axes[1].set_title("its votes (2D histogram)")

# %% [markdown]
# ## 2. The field on a curved space (Chen & Lipman, Section 3.3)
#
# In flat space the score of the blurred density is the mean-shift vector divided by
# $\sigma^2$: $\sum_i w_i (y_i - x)$ points from $x$ to the weighted mean of the votes. On a
# space with a premetric $d$ there is no "$y_i - x$", but there is a tangent vector that does
# the same job: $-d(x, y_i)\,\nabla_x d(x, y_i) / \|\nabla_x d(x, y_i)\|^2$, the first-order
# move that would bring $d(x, y_i)$ to zero. Weighting them with the kernel gives
#
# $$ g_\sigma(x) = -\sum_i w_i(x)\, d(x, y_i)\,
# \frac{\nabla_x d(x, y_i)}{\|\nabla_x d(x, y_i)\|^2}, \qquad
# w_i(x) = \frac{\exp(-d(x, y_i)^2/\sigma^2)}{\sum_j \exp(-d(x, y_j)^2/\sigma^2)}. $$
#
# With the Euclidean distance $\nabla_x d = (x - y_i)/\|x - y_i\|$ and the contribution is
# exactly $y_i - x$: $g_\sigma$ *is* the mean-shift vector. Here $d$ is the premetric of
# Chapter 3, so a vote at $-x$ across the seam pulls as hard as one at $x$.
#
# `symlib.field.field` evaluates it (also reachable as `symlib.langevin.field`);
# `symlib.viz.plot_field` draws it on a grid (arrows a third of the move), at a large and at the
# kernel's noise level.

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
for ax, sigma in zip(axes, (0.15, 0.04), strict=True):
    viz.plot_field(votes, K, sigma, ax=ax, extent=1.0, resolution=19, shrink=3.0)

# %% [markdown]
# **Notice** at $\sigma = 0.15$ the arrows sweep whole regions towards a few broad basins; at
# $\sigma = 0.04$ each arrow points to a nearby cluster of votes, many of them small clutter.
# Near the disc, arrows point *into* the circle where the nearest votes are across the seam: the
# walk will carry the particle through to the other side.
#
# ### Exercise 1: the field at one point
#
# Write `field_at(x, votes, sigma, k)` for one point `x` of shape (2,) and votes of shape (n, 2):
# the vector $g_\sigma(x)$ above. Get $d(x, y_i)$ and $\nabla_x d(x, y_i)$ for all votes at
# once from `geodesic_and_grad(x[None], votes, k)` (arrays of shape (n,) and (n, 2)). Subtract
# the largest logit before `np.exp`.

# %% tags=["solution"]
def field_at(x, votes, sigma, k):
    """The Riemannian Langevin field g_sigma at one point x of the 2D reflection space."""
    dist, grad = geodesic_and_grad(np.asarray(x, np.float32)[None], np.asarray(votes, np.float32), k)
    dist, grad = np.asarray(dist, dtype=float), np.asarray(grad, dtype=float)
    logits = -dist**2 / sigma**2
    w = np.exp(logits - logits.max())
    w /= w.sum()
    grad_sq = np.maximum((grad**2).sum(axis=1), 1e-12)
    return -(w * dist / grad_sq) @ grad


# %%
check_field(field_at)

# %% [markdown]
# ## 3. Annealed Langevin (Algorithm 1) and our schedule
#
# Each step, at noise level $\sigma_i$ with $\alpha_i = \text{step\_size}\cdot\sigma_i^2$, makes
# a noise move and then a field move, both with the seam-crossing walk:
#
# $$ x' = \mathrm{walk}\big(x,\ \sqrt{2\alpha_i}\,\beta\,\epsilon\big),\quad
# \epsilon \sim \mathcal N(0, I), \qquad
# x \leftarrow \mathrm{walk}\big(x',\ \tfrac{\alpha_i}{\sigma_i^2}\, g_{\sigma_i}(x')\big). $$
#
# So `step_size` is the fraction of a full mean-shift step and $\beta$ (`noise`) the temperature.
# `symlib.detect` anneals over a few geometric levels ending at the kernel size, then runs
# noise-free mean-shift steps ($\beta = 0$, step size 1) at the kernel size: Langevin leaves
# each cloud of particles spread by about $\sigma$ around its mode, the refinement collapses it
# onto the mode, so that DBSCAN (Chapter 5) sees tight clusters.

# %%
shown = make_schedule(2, kernel_size=0.05, n_steps=120)
print(shown)
sig, frac, beta = shown.per_step()
fig, ax = plt.subplots(figsize=(8, 2.8))
ax.step(np.arange(len(sig)), sig, where="post", label="noise level $\\sigma_i$")
ax.step(np.arange(len(sig)), beta * sig.max(), where="post", label="$\\beta$ (scaled)")
ax.step(np.arange(len(sig)), frac * sig.max(), where="post", ls=":", label="step size (scaled)")
ax.set_xlabel("step")
ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
_ = ax.set_title("the schedule of symlib.detect: annealed levels, then refinement")

# %% [markdown]
# ### Exercise 2: one annealed level
#
# Write `annealed_level(x, votes, sigma, step_size, beta, eps, k)`: the $T$ steps of one level,
# for particles `x` of shape (p, 2), with the noise given as `eps` of shape (T, p, 2). Use
# `ReflectionSpace(2, k).walk(x, v)` for both moves and `langevin.field(space, x, votes, sigma)`
# for $g_\sigma$ (your Exercise 1, vectorized). The check hands you the very noise the library
# draws, so your particles must match `symlib.langevin.annealed_langevin` step for step.

# %% tags=["solution"]
def annealed_level(x, votes, sigma, step_size, beta, eps, k):
    """T Langevin steps at noise level sigma: noise move, then field move, both by walk."""
    level_space = ReflectionSpace(2, k)
    alpha = step_size * sigma**2
    for e in eps:
        x = level_space.walk(x, np.sqrt(2.0 * alpha) * beta * e)
        x = level_space.walk(x, step_size * langevin.field(level_space, x, votes, sigma))
    return np.asarray(x)


# %%
check_annealed_level(annealed_level)

# %% [markdown]
# ## 4. Trajectories and the modes they reach (the paper's trajectory figure)
#
# 32 particles start at random votes and run the schedule; `record_every=1` keeps every step.
# We run a small grid of settings once - kernel size, $k$, noise and number of steps - because
# the widgets at the end re-plot these runs (the exact engine compiles once per $k$ and number of
# steps, then each run takes a fraction of a second). With only 3000 votes we use a kernel size
# of 0.05, twice the paper's: fewer votes need a wider kernel to form a mode.

# %%
KERNELS, KS, NOISES, STEPS = (0.025, 0.05), (0.3, 0.5), (0.0, 1.0), (40, 120)
runs = {}
start = time.perf_counter()
for k_ in KS:
    k_space = ReflectionSpace(2, k_)
    k_votes = np.asarray(k_space.pair_votes(points, 3000, SEED)[0])
    k_init = k_votes[np.random.default_rng(SEED).choice(len(k_votes), 32, replace=False)]
    for n_steps in STEPS:
        for kernel in KERNELS:
            for noise in NOISES:
                sched = make_schedule(2, kernel_size=kernel, n_steps=n_steps, noise=noise)
                result = langevin.annealed_langevin(k_space, k_votes, k_init, sched, key,
                                                    engine="exact", record_every=1)
                found = extract_modes(k_space, result.particles, k_votes, kernel)
                runs[kernel, k_, noise, n_steps] = (k_votes, k_init, sched, result, found)
print(f"{len(runs)} runs in {time.perf_counter() - start:.1f} s")

# %%
votes, init, schedule, run, modes = runs[0.05, K, 1.0, 120]
jumps = np.linalg.norm(np.diff(run.trajectory, axis=0), axis=-1) > 1.5 * K
print(f"{jumps.sum()} seam crossings by {jumps.any(axis=0).sum()} of 32 particles; "
      f"{len(modes)} modes:")
for m in modes:
    print(f"  {m.count:2d} particles at normal {np.round(m.normal, 3)}, offset {m.offset:.3f}")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
viz.plot_trajectories(run.trajectory, votes=votes, k=K, ax=axes[0], start=init, line_alpha=0.3)
axes[0].set_xlim(-1.1, 1.1)
axes[0].set_ylim(-1.1, 1.1)
axes[0].set_title("32 particles, 120 steps, kernel 0.05")
strong = [m for m in modes if m.count >= 3]
viz.plot_shape(points, [(m.normal, m.offset) for m in strong], ax=axes[1],
               labels=[f"{m.count} particles" for m in strong])
_ = axes[1].set_title(f"the {len(strong)} modes of 3 particles or more, as lines")

# %% [markdown]
# **Notice**
#
# * The paths are noisy during the annealed levels and straight at the end, during the
#   refinement. Many particles jump across the seam: the square's axes pass through its centre,
#   so their votes sit on the circle, half of them on each side.
# * The largest groups end at the square's axes; smaller groups may end at clutter (planes that
#   map a few edge points onto others). Chapter 5 verifies each mode on the shape and ranks the
#   modes by their support.
#
# ## 5. How many steps?
#
# At every step of the run, the share of particles within premetric distance 0.01 of one of the
# final modes, and of one of the square's four true axes (their votes $T = n\,(k + o)$). Beside
# it, the share that ends on a true axis after the 40- and the 120-step runs, for each kernel
# size.

# %%
def share_near(particles, centres, k_, tol=0.01):
    """Share of particles within premetric distance tol of one of the centres (points of the space)."""
    if len(centres) == 0:
        return 0.0
    d = np.asarray(ReflectionSpace(2, k_).geodesic(particles[:, None], np.asarray(centres)[None]))
    return float((d.min(axis=1) < tol).mean())


def axis_votes(planes, k_):
    """The points T = n (k + o) of the reflection space that stand for planes (n, o), o >= 0."""
    rows = [(n, o) if o >= 0 else (-n, -o) for n, o in planes]
    return np.array([n * (k_ + o) for n, o in rows], np.float32)


mode_share = np.array([share_near(x, [m.point for m in modes], K) for x in run.trajectory])
axis_share = np.array([share_near(x, axis_votes(truth, K), K) for x in run.trajectory])
levels_end = np.cumsum([schedule.steps_per_level] * len(schedule.sigmas))
print(f"at the end of each level: near a mode {np.round(mode_share[levels_end - 1], 2)}, near an "
      f"axis {np.round(axis_share[levels_end - 1], 2)}; after the refinement {mode_share[-1]:.2f} "
      f"and {axis_share[-1]:.2f}")

fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
axes[0].plot(np.arange(1, len(mode_share) + 1), mode_share, label="near a final mode")
axes[0].plot(np.arange(1, len(axis_share) + 1), axis_share, label="near a true axis")
for end in levels_end:
    axes[0].axvline(end, color="0.6", ls=":")
axes[0].set_xlabel("step")
axes[0].set_ylabel("share within 0.01")
axes[0].set_title("the 120-step run, step by step (dotted: level ends)", fontsize="small")
axes[0].legend(frameon=False)
for kernel in KERNELS:
    axes[1].plot(STEPS, [share_near(runs[kernel, K, 1.0, s][3].particles, axis_votes(truth, K), K)
                         for s in STEPS], "o-", label=f"kernel {kernel:g}")
axes[1].set_xlabel("total steps")
axes[1].set_ylim(0, 1.05)
axes[1].set_title("share of particles ending on a true axis", fontsize="small")
_ = axes[1].legend(frameon=False)

# %% [markdown]
# **Notice** both shares stay low while the noise is on - particles wander around their modes by
# about $\sigma$ - and jump during the refinement, which collapses each cloud within a few
# steps. Nearly every particle ends at *some* mode; the share that ends on a true axis is what
# the kernel size and the number of steps change: with only 3000 votes the wider kernel (0.05)
# puts about three times as many particles on the axes as the paper's 0.025, and 120 steps do
# better than 40 for both. Which modes are symmetries is the next chapter's question.
#
# ## 6. Only the votes that matter: the fast engine
#
# The runs above use `engine="exact"`: every particle against every vote, one premetric per
# pair and step - at the paper's size 200 x 50,000 = 10^7 per step. Most of that work is
# wasted. A vote at premetric distance $d$ from $x$ gets the weight $e^{-d^2/\sigma^2}$, so a
# vote farther than $\sqrt{d_{\min}^2 + 16\sigma^2}$ weighs less than $e^{-16}$ of the nearest
# one. The default engine of `symlib.detect` (`engine="fast"`, in `symlib.engine`) finds the
# others without evaluating the premetric, with three facts from Chapter 3:
#
# * $d(x, y) \ge \min(\|x - y\|, \|x + y\|)$: the votes are cut into blocks of 64 with
#   bounding boxes (`symlib.blocks.vote_blocks`), and only the blocks whose box comes that close
#   to $x$ or to $-x$ are evaluated;
# * through the seam, $d \ge (\|x\| - k) + (\|y\| - k)$: a block near $-x$ is needed only when
#   $x$ and the block are both close to the circle;
# * where every segment from $x$ to a block clears the invalid disc, the premetric is the
#   straight distance $\|x - y\|$ and the field term is mean-shift's $y - x$, at a quarter of
#   the cost of a pair that needs the through term.
#
# The first two prune, the third cheapens, none approximates beyond the $e^{-16}$ truncation.
# The first two also say which term of the premetric a block needs: near $x$ only, the path
# through the seam is longer than the radius, and near $-x$ only, the path outside is; such a
# block gets that one term, and Alhazen's problem (or the arc around the disc) is solved only
# where it can matter.
# Below, at the end of the last annealed level of the 120-step run: the bound checked on every
# pair, how many votes matter, and the fast engine on the same run.

# %%
x_late = run.trajectory[levels_end[-1] - 1]
sigma = schedule.sigmas[-1]
d = np.asarray(space.geodesic(x_late[:, None], votes[None]))
bound = np.minimum(np.linalg.norm(x_late[:, None] - votes[None], axis=-1),
                   np.linalg.norm(x_late[:, None] + votes[None], axis=-1))
matters = d**2 <= d.min(axis=1, keepdims=True) ** 2 + (langevin.CUTOFF * sigma) ** 2
print(f"min(|x - y|, |x + y|) <= d on all {d.size} pairs: {bool((bound <= d + 1e-5).all())}")
print(f"votes above e^-16 of the nearest one's weight: {matters.sum(axis=1).mean():.0f} of "
      f"{len(votes)} per particle, on average")

start = time.perf_counter()
fast = langevin.annealed_langevin(space, votes, init, schedule, key, engine="fast")
fast_seconds = time.perf_counter() - start
straight, premetric = fast.stats["pairs_per_step_by_kind"]
print(f"fast engine: {straight + premetric:.0f} pairs per step instead of "
      f"{len(init) * len(votes)}, {straight / (straight + premetric):.0%} of them straight; "
      f"{fast_seconds:.1f} s with its compilation")
print(f"largest difference to the exact run's particles: "
      f"{np.abs(fast.particles - run.particles).max():.1e} normalized units")

# %% [markdown]
# **Notice** the fast run lands where the exact one does, to $4 \cdot 10^{-6}$ (float32 rounding
# over 120 steps). Fewer than half of the pairs it evaluates are straight here (38%): the square's
# axes pass through its centre, so its votes sit on the seam, where paths bend around the disc or
# pass through the seam and a term of the premetric is needed. At this preview size (3000 votes,
# a wide kernel) a large share of the votes still matters (527 of 3000 per particle) and the
# blocks are coarse, so the saving is modest (39 294 pairs per step instead of 96 000) and the
# compilation dominates; that is why this chapter uses the exact engine. At the paper's size
# (50,000 votes, 200 particles) the fast engine evaluates about 2400 votes per 2D particle and
# step, and a step is about 117 times faster than the exact engine's in 2D and 29 times in 3D
# (6 warm steps; `python benchmarks/bench_detect.py`, `results/bench_detect.txt`).
#
# ## 7. Try it
#
# Trajectories and modes of the square's votes; the sliders pick among the runs of Section 4.

# %%
def show_run(kernel_size=0.05, k=0.3, noise=1.0, steps=120):
    """Trajectories of a precomputed run on the square's votes, and its modes on the shape."""
    k_votes, k_init, _, result, found = runs[kernel_size, k, noise, steps]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.3))
    viz.plot_trajectories(result.trajectory, votes=k_votes, k=k, ax=axes[0], start=k_init,
                          line_alpha=0.3)
    axes[0].set_xlim(-1.3, 1.3)
    axes[0].set_ylim(-1.3, 1.3)
    axes[0].set_title(f"sigma {kernel_size:g}, k {k:g}, beta {noise:g}, {steps} steps", fontsize="small")
    viz.plot_shape(points, [(m.normal, m.offset) for m in found][:6], ax=axes[1])
    axes[1].set_title(f"{len(found)} modes (6 drawn); on a true axis: "
                      f"{share_near(result.particles, axis_votes(truth, k), k):.2f}", fontsize="small")
    plt.show()


show_run()

# %%
_ = widgets.interact(
    show_run,
    kernel_size=widgets.SelectionSlider(options=KERNELS, value=0.05),
    k=widgets.SelectionSlider(options=KS, value=0.3),
    noise=widgets.SelectionSlider(options=NOISES, value=1.0),
    steps=widgets.SelectionSlider(options=STEPS, value=120),
)

# %% [markdown]
# ## Summary
#
# * The field $g_\sigma$ replaces "$y_i - x$" of mean-shift by the first-order move that brings
#   the premetric to zero; in flat space the two are the same.
# * Annealed Langevin alternates a noise move and a field move, both through the seam-crossing
#   walk, over decreasing noise levels; a noise-free refinement collapses each cloud on its mode.
# * On a shape's votes the particles gather at the strong modes - the symmetries - and cross the
#   seam freely; some end at clutter, which the next chapter removes by verification.
# * Only the votes within the $e^{-16}$ truncation radius matter; a Euclidean lower bound of the
#   premetric finds them, and where segments clear the disc the field is plain mean-shift.
#
# Next, in Chapter 5: the whole detection pipeline on letters, against the Mitra baseline.
