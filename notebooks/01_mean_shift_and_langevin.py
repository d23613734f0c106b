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
# # Chapter 1 - Mean-shift and Langevin dynamics
#
# **The question.** Symmetry detection by voting (Mitra et al. 2006) looks for the *modes* of a
# density of votes with mean-shift. Diffusion models move samples towards high density with
# Langevin dynamics. How are the two related, and what does the extra noise of Langevin buy?
#
# **You will learn**
#
# * what a kernel density estimate is, and how Gaussian mean-shift climbs it;
# * what the *score* of a blurred density is, and how Langevin dynamics follows it with noise;
# * that one Langevin step with no noise (beta = 0) and step alpha = sigma^2 *is* one Gaussian
#   mean-shift step - checked numerically, step by step;
# * why the noise matters: annealed Langevin finds weak modes that noise-free ascent loses.
#
# **You need** NumPy, a little probability (the normal density) and gradients. About 30 minutes.
#
# **Paper.** Je, Liu, Yang et al., *Robust Symmetry Detection via Riemannian Langevin Dynamics*,
# SIGGRAPH Asia 2024: Section 2.2 (mean-shift voting) and Section 3.1 ("Connecting Mean-shift and
# Langevin Dynamics"); Algorithm 1 in the paper's appendix.

# %%
# %matplotlib inline
import ipywidgets as widgets
import jax
import matplotlib.pyplot as plt
import numpy as np

from symlib import langevin, viz
from symlib.exercises import check_langevin_step, check_mean_shift_step, mean_shift_vs_langevin
from symlib.space import EuclideanSpace

SEED = 0
rng = np.random.default_rng(SEED)
key = jax.random.PRNGKey(SEED)
plt.rcParams["figure.dpi"] = 100

# %% [markdown]
# ## 1. A density from samples
#
# Votes are just points. Here is a 2D cloud with one **strong** cluster (1700 points), one
# **weak** cluster (300 points) - later, the weak one will play the part of a weaker symmetry.
#
# A kernel density estimate puts a small bump on every sample. With the Gaussian kernel of the
# paper's eq. (langevin-dynamic), $K(x, y) = \exp(-\|x - y\|^2 / \sigma^2)$,
#
# $$ P_\sigma(x) \propto \sum_{i} \exp\left(-\frac{\|x - y_i\|^2}{\sigma^2}\right). $$
#
# The kernel size $\sigma$ (the mean-shift *bandwidth* $h$) sets how blurred the density is.

# %%
STRONG, WEAK = np.array([-0.45, 0.0]), np.array([0.55, 0.25])
cloud = np.concatenate([
    STRONG + 0.12 * rng.standard_normal((1700, 2)),
    WEAK + 0.08 * rng.standard_normal((300, 2)),
]).astype(np.float32)

sparse = np.concatenate([cloud[:60], cloud[1700:1712]])  # 60 strong and 12 weak votes

fig, axes = plt.subplots(2, 3, figsize=(13, 7.6), layout="constrained")
for row, (votes, label) in enumerate(((cloud, "all 2000 votes"), (sparse, "72 of the votes"))):
    for ax, size in zip(axes[row], (0.05, 0.15, 0.6), strict=True):
        viz.plot_density(votes, size, ax=ax, extent=(-1.2, 1.2, -0.9, 1.0), resolution=100)
        ax.set_title(f"{label}, $\\sigma$ = {size:g}")

# %% [markdown]
# **Notice**
#
# * With all 2000 votes (top), $\sigma = 0.05$ and $0.15$ both show two smooth hills, a bright
#   one at the strong cluster and a faint one at the weak cluster: the votes are so dense that
#   even a small kernel's bumps overlap into one surface. At $\sigma = 0.6$ the clusters merge
#   into a single hill centred near the strong cluster; the weak cluster has no hill of its own.
# * With only 72 votes (bottom), $\sigma = 0.05$ breaks each cluster into a patchwork of small
#   bumps, about one per vote or per few votes: these are the **ripples**, small modes that
#   belong to no cluster. At $\sigma = 0.15$ the same 72 votes give two smooth hills again, and
#   at $0.6$ one.
#
# So the kernel size trades two failures: too small, and sparse votes give spurious ripples; too
# large, and the weak cluster is swallowed by the strong one.
#
# ## 2. Gaussian mean-shift
#
# Mean-shift (paper eq. meanshift) moves a point $x$ to the kernel-weighted mean of the samples
# around it and repeats:
#
# $$ x \leftarrow m(x) = \frac{\sum_i K(x, y_i)\, y_i}{\sum_i K(x, y_i)}. $$
#
# Each step goes uphill on $P_\sigma$, and the point stops at a mode, where $m(x) = x$.
#
# ### Exercise 1: a Gaussian mean-shift step
#
# Write `gaussian_mean_shift_step(x, votes, bandwidth)`: for particles `x` of shape (p, d) and
# votes of shape (n, d), return the (p, d) array of the weighted means $m(x)$ with weights
# $\exp(-\|x - y_i\|^2 / h^2)$. Use NumPy broadcasting (no Python loop over points). Hint:
# subtract the largest exponent of each row before `np.exp`, or small bandwidths underflow.

# %% tags=["solution"]
def gaussian_mean_shift_step(x, votes, bandwidth):
    """One Gaussian mean-shift step: the kernel-weighted mean of the votes around each x."""
    x, votes = np.asarray(x, dtype=float), np.asarray(votes, dtype=float)
    sq_dist = ((x[:, None, :] - votes[None, :, :]) ** 2).sum(axis=-1)  # (p, n)
    logits = -sq_dist / bandwidth**2
    weights = np.exp(logits - logits.max(axis=1, keepdims=True))
    weights /= weights.sum(axis=1, keepdims=True)
    return weights @ votes


# %%
check_mean_shift_step(gaussian_mean_shift_step)
# the same comparison as section 4 below, with your function in place of the library's
print("gap per step:", mean_shift_vs_langevin(gaussian_mean_shift_step, cloud, cloud[:20], 0.15)[0])

# %% [markdown]
# ## 3. The score of a blurred density, and Langevin dynamics
#
# Diffusion models learn the **score** $\nabla_x \log P_\sigma(x)$ of a blurred data density. For
# samples $y_i$ it has a closed form (paper Section 3.1):
#
# $$ \nabla_x \log P_\sigma(x) \approx \frac{m(x) - x}{\sigma^2}, $$
#
# the mean-shift vector divided by $\sigma^2$. Langevin dynamics follows the score with a step
# $\alpha$ and adds Gaussian noise of temperature $\beta$:
#
# $$ x \leftarrow x + \alpha\, \nabla_x \log P_\sigma(x) + \sqrt{2\alpha}\, \beta\, \epsilon,
# \qquad \epsilon \sim \mathcal N(0, I). $$
#
# *A note on conventions.* The paper writes the score with $\mathcal N(x; y, \sigma^2 I)$, whose
# kernel is $\exp(-\|x-y\|^2 / 2\sigma^2)$, and the mean-shift kernel as
# $\exp(-\|x-y\|^2/\sigma^2)$. symlib uses the second everywhere. With that kernel the exact
# gradient of $\log P_\sigma$ is $2 (m(x) - x) / \sigma^2$; the factor 2 only rescales the step,
# and the cell below measures it with finite differences.

# %%
def log_density(x, samples, size):
    """log of sum_i exp(-|x - y_i|^2 / size^2), up to a constant."""
    d2 = ((x[None, :] - samples) ** 2).sum(axis=1)
    return np.log(np.exp(-d2 / size**2).sum())


size, point, step = 0.15, np.array([0.1, 0.1]), 1e-5
finite_diff = np.array([
    (log_density(point + step * e, cloud, size) - log_density(point - step * e, cloud, size))
    / (2 * step) for e in np.eye(2)
])
m = np.asarray(langevin.mean_shift_step(point[None], cloud, size))[0]
print("finite-difference gradient of log P :", finite_diff)
print("(m(x) - x) / sigma^2                :", (m - point) / size**2)
print("ratio                               :", finite_diff / ((m - point) / size**2))

# %% [markdown]
# ## 4. Beta = 0 and alpha = sigma^2: Langevin is mean-shift
#
# Put $\beta = 0$ (no noise) and $\alpha = \sigma^2$ in the update:
#
# $$ x + \sigma^2 \frac{m(x) - x}{\sigma^2} = m(x), $$
#
# exactly one mean-shift step (paper eq. langevin-dynamic). Let us check it numerically, step by
# step: from the same 20 particles, one `symlib.langevin.mean_shift_step` and one
# `symlib.langevin.langevin_step` (both defined in `symlib.field`, beside the field $g_\sigma$,
# and re-exported by `symlib.langevin`) on the flat space `EuclideanSpace(2)` with beta = 0,
# alpha = sigma^2; then both continue from the Langevin result.

# %%
start = cloud[rng.choice(len(cloud), 20, replace=False)]
gaps, moves = mean_shift_vs_langevin(langevin.mean_shift_step, cloud, start, bandwidth=0.15,
                                     n_steps=6)
for t, (gap, move) in enumerate(zip(gaps, moves, strict=True)):
    print(f"step {t}: largest move {move:.4f}   |mean-shift - Langevin| = {gap:.2e}")

# %% [markdown]
# **Notice** the gap is at the level of float32 rounding (below 1e-6) while the particles move
# by tenths and then hundredths: the two updates are the same computation.
#
# ### Exercise 2: one Langevin step
#
# Write `euclidean_langevin_step(x, votes, sigma, alpha, beta, eps)` for the flat space, in the
# order of the paper's Algorithm 1 (which symlib follows): first the noise move
# $x' = x + \sqrt{2\alpha}\,\beta\,\epsilon$ with the given `eps` (same shape as `x`), then the
# score move evaluated at the moved point, $x' + \alpha\,(m(x') - x')/\sigma^2$, with the weights
# $\exp(-\|x' - y_i\|^2/\sigma^2)$. You may reuse the weighted mean from Exercise 1, but write it
# again here so that the cell stands alone.

# %% tags=["solution"]
def euclidean_langevin_step(x, votes, sigma, alpha, beta, eps):
    """One Langevin step on R^d: noise move, then alpha times the score at the moved point."""
    x = np.asarray(x, dtype=float) + np.sqrt(2.0 * alpha) * beta * np.asarray(eps, dtype=float)
    votes = np.asarray(votes, dtype=float)
    logits = -((x[:, None, :] - votes[None]) ** 2).sum(axis=-1) / sigma**2
    weights = np.exp(logits - logits.max(axis=1, keepdims=True))
    mean = (weights / weights.sum(axis=1, keepdims=True)) @ votes
    return x + alpha * (mean - x) / sigma**2


# %%
_ = check_langevin_step(euclidean_langevin_step)

# %% [markdown]
# ### Predict, then run: how many modes?
#
# Start a mean-shift particle at every one of the 72 votes of the sparse cloud (the bottom row of
# the first figure), iterate 150 mean-shift steps, and count the distinct places where they stop
# (end points closer than 0.01 count as one). Predict the count for $\sigma = 0.05$, for
# $\sigma = 0.15$ and for $\sigma = 0.6$ before you run the cell. Think of what the density
# looked like in each panel.

# %%
def mean_shift_modes(votes, bandwidth, n_steps=150):
    """Distinct end points of mean-shift started at every vote."""
    step = jax.jit(langevin.mean_shift_step)
    x = votes
    for _ in range(n_steps):
        x = step(x, votes, bandwidth)
    ends = []
    for end in np.asarray(x):
        if all(np.linalg.norm(end - e) >= 0.01 for e in ends):
            ends.append(end)
    return np.array(ends)


for size in (0.05, 0.15, 0.6):
    print(f"sigma = {size:4g}: modes found {len(mean_shift_modes(sparse, size)):2d}")

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answer.** 16 modes at $\sigma = 0.05$, 2 at $0.15$ and 1 at $0.6$. Each mode is one hill of
# the panel with the same $\sigma$: at 0.05 the kernel is about as wide as the gaps between the
# 72 votes, so isolated votes and small groups of votes keep a bump of their own, and mean-shift
# started there stops on it: with two clusters, at least 14 of the 16 modes are ripples. At 0.15
# the bumps merge into the two clusters' hills, and at 0.6 the weak cluster's hill is gone too.
#
# ## 5. What the noise buys: weaker modes
#
# Langevin is usually run **annealed** (Algorithm 1): a few noise levels
# $\sigma_1 > \dots > \sigma_L$, from very blurred to the kernel size, a number of steps at each.
# At the first level the blurred density has a single hill. Without noise every particle climbs it
# and, as the levels sharpen, stays with the strong cluster. With noise ($\beta = 1$) Langevin
# *samples* each blurred density instead of climbing it, so particles keep visiting the weak
# cluster and some settle there. (symlib ends every run with a few noise-free mean-shift steps at
# the kernel size, so that each particle lands exactly on a mode.)
#
# We run `symlib.langevin.annealed_langevin` on `EuclideanSpace(2)` with 40 particles started at
# random samples, levels 0.8, 0.4, 0.2, 0.1, and count where they end, over five seeds. As a
# third row: plain mean-shift at the kernel size (one level, beta = 0).

# %%
plane = EuclideanSpace(2)
init = cloud[rng.choice(len(cloud), 40, replace=False)]


def run(noise, n_levels=4, kernel_size=0.1, step_size=0.5, seed=SEED, record_every=None):
    schedule = langevin.Schedule.geometric(kernel_size, n_levels=n_levels, steps_per_level=30,
                                           step_size=step_size, noise=noise, n_refine=20)
    return langevin.annealed_langevin(plane, cloud, init, schedule, jax.random.PRNGKey(seed),
                                      engine="exact", record_every=record_every)


def count(particles, centre, radius=0.15):
    return int((np.linalg.norm(particles - centre, axis=1) < radius).sum())


rows = {"annealed, beta = 0": dict(noise=0.0), "annealed, beta = 1": dict(noise=1.0),
        "mean-shift (1 level, beta = 0)": dict(noise=0.0, n_levels=1)}
for name, kw in rows.items():
    counts = [(count(r.particles, STRONG), count(r.particles, WEAK))
              for r in (run(seed=s, **kw) for s in range(5))]
    print(f"{name:32s} strong / weak per seed: {counts}")

# %%
LIMITS = (-1.2, 1.2, -0.9, 1.0)
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
for ax, noise in zip(axes, (0.0, 1.0), strict=True):
    result = run(noise, record_every=1)
    viz.plot_trajectories(result.trajectory, votes=cloud, ax=ax, start=init,
                          line_alpha=0.7 if noise == 0 else 0.12)
    ax.set_xlim(*LIMITS[:2])
    ax.set_ylim(*LIMITS[2:])
    ax.set_title(f"beta = {noise:g}: {count(result.particles, WEAK)} of 40 end at the weak mode")

# %% [markdown]
# **Notice**
#
# * With beta = 0 the annealed run sends every particle to the strong mode: the first, blurred
#   level erases the weak one, and nothing brings the particles back.
# * With beta = 1 particles end at the weak mode in every seed: several of the 40, the same order
#   as the weak cluster's share of the samples (300 of 2000, 15%).
# * Plain mean-shift at the kernel size also finds the weak mode here, from the starts in its
#   basin (4 of the 40 in every seed; the other 36 end at the strong one, so on this dense cloud
#   every particle ends within 0.15 of one of the two centres). It has no blurred levels, though,
#   so on sparse votes it stops at the ripples, as it did 14 times on the 72 votes above.
#   Annealing removes the ripples; noise keeps the weak modes. This is the trade the paper makes
#   for noisy shapes.
#
# ## 6. Try it
#
# The plot below is the beta = 1 run with the default settings. Move the sliders: the kernel size
# (the last noise level), the noise beta, and the step size (the fraction of a mean-shift step per
# iteration, alpha = step_size * sigma^2).

# %%
def show_langevin(kernel_size=0.1, noise=1.0, step_size=0.5):
    """Annealed Langevin on the two-cluster cloud; trajectories over the kernel density."""
    result = run(noise, kernel_size=kernel_size, step_size=step_size, record_every=1)
    fig, ax = plt.subplots(figsize=(5, 4.5))
    viz.plot_density(cloud, kernel_size, ax=ax, extent=LIMITS, resolution=60)
    viz.plot_trajectories(result.trajectory, ax=ax, start=init, line_alpha=0.7 if noise == 0 else 0.15)
    ax.set_xlim(*LIMITS[:2])
    ax.set_ylim(*LIMITS[2:])
    ax.set_title(f"sigma = {kernel_size:g}, beta = {noise:g}, step = {step_size:g}\n"
                 f"weak mode {count(result.particles, WEAK)} / 40", fontsize="medium")
    plt.show()


show_langevin()

# %%
_ = widgets.interact(
    show_langevin,
    kernel_size=widgets.FloatSlider(value=0.1, min=0.03, max=0.3, step=0.01),
    noise=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=0.1),
    step_size=widgets.FloatSlider(value=0.5, min=0.05, max=1.0, step=0.05),
)

# %% [markdown]
# **Guided questions** (move the sliders, then open our answers)
#
# 1. Set the noise to 0 (keep the other defaults). How many particles end at the weak mode, and
#    why does the title agree with the first row of the table in section 5?
# 2. Put the noise back to 1 and set the kernel size to 0.03. The title counts fewer than 40
#    particles at the two clusters. Where are the others, and why?

# %% [markdown] jupyter={"source_hidden": true} tags=["answer"]
# **Answers.**
#
# 1. None: all 40 end at the strong mode ("weak mode 0 / 40"). With beta = 0 the run is the
#    noise-free annealed ascent of the table's first row: at the first, most blurred level there
#    is one hill, every particle climbs it, and the sharper levels only refine where they already
#    are.
# 2. With the default seed, 13 end at the weak mode, 13 at the strong one and 14 elsewhere.
#    Those 14 sit on ripples: at a kernel size of 0.03, smaller than the gaps between the outer
#    votes, isolated votes at the edges of the clusters (farther than 0.15 from both centres)
#    have bumps of their own, and the final noise-free mean-shift steps at the kernel size stop
#    each particle on the nearest bump. The noise helps the particles move between the levels,
#    but the last level decides where they stop.

# %% [markdown]
# ## Summary
#
# * A kernel density estimate of the votes has modes; Gaussian mean-shift climbs to them by
#   repeatedly taking the kernel-weighted mean.
# * The score of the blurred density is the mean-shift vector over sigma^2, so Langevin dynamics
#   with beta = 0 and alpha = sigma^2 is exactly Gaussian mean-shift (checked to float32
#   rounding above).
# * Annealed Langevin with noise samples the blurred densities on its way down, so particles
#   reach weak modes that noise-free ascent loses, without stopping at every ripple.
#
# Next, in Chapter 2: where the votes of a symmetry detector come from, and the space they live in.
