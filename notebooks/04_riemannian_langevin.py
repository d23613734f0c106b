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
# * to tell, from the reflection space alone, whether a particle sits on a given plane.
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
from symlib.exercises import check_field
from symlib.exercises.detection import check_share_on_planes
from symlib.extract import extract_modes
from symlib.pipeline import make_schedule
from symlib.shapes import normalize
from symlib.space import ReflectionSpace, geodesic_and_grad

SEED = 0
rng = np.random.default_rng(SEED)
key = jax.random.PRNGKey(SEED)
plt.rcParams["figure.dpi"] = 100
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
    ax.set_title(f"the field at sigma = {sigma:g}", fontsize="medium")
fig.tight_layout()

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
_ = check_field(field_at)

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
_ = ax.set_title("the schedule of symlib.detect: annealed levels, then refinement", fontsize="medium")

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
# ### Exercise 2: which particles sit on a plane?
#
# To score a run we need to know whether a particle has reached a *given* plane, say a true
# axis. Write `share_on_planes(particles, planes, k, tol)`: for particles of shape (p, 2) in the
# reflection space and a list of planes `(normal, offset)` in normalized units, the share of
# particles within premetric distance `tol` of the point that stands for one of the planes.
# Two things need thought. A plane has two descriptions, $(n, o)$ and $(-n, -o)$, but only one
# point $T = n\,(k + o)$ with $o \ge 0$. And for a plane through the centre $T$ lies on the seam
# $\|T\| = k$, where $T$ and $-T$ are the same plane: a particle that ended at $-T$ has found it.
# Which distance counts both? (`ReflectionSpace(2, k).geodesic(a[:, None], b[None])` gives the
# premetric between all rows of `a` and of `b`.) The check builds particles on both sides of the
# seam and planes with negative offsets.

# %% tags=["solution"]
def share_on_planes(particles, planes, k, tol):
    """Share of particles within premetric distance tol of the point of one of the planes."""
    rows = [(np.asarray(n, float), o) if o >= 0 else (-np.asarray(n, float), -o) for n, o in planes]
    centres = np.array([n * (k + o) for n, o in rows], np.float32)
    d = ReflectionSpace(2, k).geodesic(np.asarray(particles, np.float32)[:, None], centres[None])
    return float((np.asarray(d).min(axis=1) < tol).mean())


# %%
_ = check_share_on_planes(share_on_planes)

# %% [markdown]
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
axes[0].set_title("the 120-step run, step by step (dotted: level ends)", fontsize="medium")
axes[0].legend(frameon=False)
for kernel in KERNELS:
    axes[1].plot(STEPS, [share_near(runs[kernel, K, 1.0, s][3].particles, axis_votes(truth, K), K)
                         for s in STEPS], "o-", label=f"kernel {kernel:g}")
axes[1].set_xlabel("total steps")
axes[1].set_ylim(0, 1.05)
axes[1].set_title("share of particles ending on a true axis", fontsize="medium")
_ = axes[1].legend(frameon=False)

# %% [markdown]
# **Notice** both shares stay low while the noise is on - particles wander around their modes by
# about $\sigma$ - and jump during the refinement, which collapses each cloud within a few
# steps. Nearly every particle ends at *some* mode; the share that ends on a true axis is what
# the kernel size and the number of steps change: with only 3000 votes the wider kernel (0.05)
# puts three to four times as many particles on the axes as the paper's 0.025, and 120 steps do
# better than 40 for both. Which modes are symmetries is the next chapter's question.
#
# **Predict, then run.** The noise move is there to shake particles out of small local modes.
# Take the 120-step runs with kernel 0.05 and compare $\beta = 1$ (the default) with
# $\beta = 0$ (pure mean-shift steps along the field, then the same refinement): which ends with
# more particles on a true axis, which with more modes, and which crosses the seam more often?
# Decide before running the cell, and say why.

# %%
for noise in NOISES:
    _, _, _, result, found = runs[0.05, K, noise, 120]
    crossings = np.linalg.norm(np.diff(result.trajectory, axis=0), axis=-1) > 1.5 * K
    print(f"beta {noise:g}: {share_near(result.particles, axis_votes(truth, K), K):.2f} of the "
          f"particles on a true axis, {len(found)} modes, {crossings.sum()} seam crossings")

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **What happened.** Here the noise costs more than it gains: without it, 0.88 of the particles end
# on a true axis, in 7 modes, against 0.62 in 11 modes with $\beta = 1$, and the noise-free
# particles cross the seam 33 times instead of 184. Each noise move shifts a particle by about
# $\sqrt{2 \cdot 0.1}\,\sigma \approx 0.45\,\sigma$, so over a level of 50 steps it wanders a few
# $\sigma$; near the seam that carries it across (harmless, the same plane), elsewhere into the
# basin of a clutter mode, where the refinement then freezes it. Without noise each particle
# climbs the mode of the basin it starts in, and the particles start at votes, which on this
# clean square lie mostly in the axes' basins. The noise pays off when a start sits in the basin
# of a small spurious mode next to a large one; on this shape and at this size that is rare.
#
# ## 6. Only the votes that matter
#
# The runs above use `engine="exact"`: every particle against every vote, at every step. A vote
# far from a particle gets a weight so small that it cannot change the field, so the default
# engine of `symlib.detect` (`engine="fast"`) evaluates only the votes within a fixed multiple
# of $\sigma$ and lands on the same particles to within float32 rounding. How it finds them
# without computing every premetric, and what it saves at the paper's size, is the subject of
# the maintainer's appendix [A1, the fast engine](A1_fast_engine.ipynb).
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
    axes[0].set_title(f"sigma {kernel_size:g}, k {k:g}, beta {noise:g}, {steps} steps", fontsize="medium")
    viz.plot_shape(points, [(m.normal, m.offset) for m in found][:6], ax=axes[1])
    axes[1].set_title(f"{len(found)} modes (6 drawn); on a true axis: "
                      f"{share_near(result.particles, axis_votes(truth, k), k):.2f}", fontsize="medium")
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
# **Guided questions** (answer them with the sliders, then open the answers).
#
# 1. Set `kernel_size` to the paper's 0.025 (120 steps, $\beta = 1$). How do the number of modes
#    and the share on a true axis change, and why, with only 3000 votes?
# 2. Back at kernel 0.05, set `steps` to 40. What changes in the trajectories and in the share on
#    a true axis?

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# 1. At kernel 0.025 the run ends in 24 modes with 0.22 of the particles on a true axis, against
#    11 modes and 0.62 at 0.05. A kernel that narrow covers only a few of the 3000 votes, so the
#    blurred density has many small bumps made by clutter, and each particle settles on the
#    nearest one; the paper's 0.025 goes with 50,000 votes, whose modes are dense enough.
# 2. With 40 steps the levels are shorter (the noisy wandering lasts less) and the share on a
#    true axis drops to 0.47, in 18 modes: particles have less time to reach a large mode before
#    the refinement collapses them where they are.

# %% [markdown]
# ## Summary
#
# * The field $g_\sigma$ replaces "$y_i - x$" of mean-shift by the first-order move that brings
#   the premetric to zero; in flat space the two are the same.
# * Annealed Langevin alternates a noise move and a field move, both through the seam-crossing
#   walk, over decreasing noise levels; a noise-free refinement collapses each cloud on its mode.
# * On a shape's votes the particles gather at the strong modes - the symmetries - and cross the
#   seam freely; some end at clutter, which the next chapter removes by verification.
# * Whether a particle sits on a plane is a premetric question: $T$ and $-T$ on the seam are the
#   same plane.
# * Far votes weigh nothing; the default engine skips them and computes the same field
#   (appendix A1).
#
# Next, in Chapter 5: the whole detection pipeline on letters, against the Mitra baseline.
