"""Riemannian annealed Langevin dynamics on a transformation space (Sections 3.1, 3.3, Alg. 1).

The vector field
----------------
Given votes y_i in a transformation space with premetric d, the field of Chen & Lipman (paper
Section 3.3, "Langevin Dynamics in Riemannian Geometry") at the noise level sigma is

    g_sigma(x) = - sum_i w_i(x) d(x, y_i) grad_x d(x, y_i) / |grad_x d(x, y_i)|^2,
    w_i(x)     = softmax_i( -d(x, y_i)^2 / sigma^2 ),

a tangent vector at x that points toward the votes. With the Euclidean distance,
grad_x d = (x - y_i) / |x - y_i| and g_sigma(x) = sum_i w_i y_i - x: the Gaussian mean-shift
vector, and g / sigma^2 is the score of the sigma-blurred vote density (paper eq. for
grad log P_sigma). One Langevin step with beta = 0 and alpha = sigma^2 is therefore exactly one
Gaussian mean-shift step (paper Section 3.1); `tests/test_langevin.py` checks it to float32
precision.

The update
----------
Algorithm 1 of the paper, written in the notation of its Section 3.1. At level i (noise level
sigma_i, decreasing, the last one being the kernel size sigma_L) the Langevin step is
alpha_i = alpha * sigma_i^2 / sigma_L^2 with alpha = step_size * sigma_L^2, and each step makes

    x' = walk(x,  sqrt(2 alpha_i) * beta * eps)           eps ~ N(0, I)      (noise move)
    x  = walk(x', alpha_i / sigma_i^2 * g_sigma_i(x'))                         (field move)

so `step_size` is the fraction of a full mean-shift step taken per iteration and `noise` (beta)
is the temperature: beta = 1 samples the blurred density, beta = 0 is mean-shift. Both moves go
through `space.walk`, which carries a point across the seam of the transformation space instead
of letting it enter the invalid ball (paper Section 3.3, "Stepping in the transformation space").

Differences from the paper, on purpose
--------------------------------------
* The paper anneals the noise level as in Song & Ermon 2019; the authors' released code uses a
  single sigma and a 1/sqrt(t+1) decay of the noise instead. We follow the paper.
* After the annealed levels we run `n_refine` noise-free mean-shift steps (beta = 0,
  step_size = 1) at the kernel size. Langevin with beta > 0 leaves each particle cloud spread by
  about sigma around its mode; the refinement collapses every cloud onto its mode, which is what
  the paper's "very high density, small distance" DBSCAN setting (Section 3.4) presumes.

Two engines, one field
----------------------
``engine="exact"`` evaluates every particle against every vote (in blocks of votes, with a
streaming softmax, so memory stays bounded for 10^6 votes). ``engine="fast"`` evaluates the same
field over the votes that can matter, found anew at every step:

* the votes are cut once into spatially compact blocks of 64 (`vote_blocks`: the leaves of a
  median-split k-d tree) with their bounding boxes;
* a vote matters to a particle x while d^2 <= d_min^2 + (cutoff sigma)^2, i.e. while its weight is
  at least e^-cutoff^2 = e^-16 of the nearest vote's (cutoff = 4). The nearest vote of the
  previous step gives D >= d_min, and since d(x, y) >= min(|x - y|, |x + y|) (see
  `symlib.space`), every vote that matters lies in a block whose box is within
  R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x. Those (particle, block) pairs are listed with a
  fixed-size ``jnp.nonzero`` and evaluated in chunks; a step whose list overflows is redone with a
  larger capacity, so the truncation is the only approximation;
* a block near x only is evaluated with the outside term of the premetric, a block near -x only
  with the through term (the other term is provably longer there), a block near both with both.

No neighbour list outlives its step, so there are no skins to tune; only a capacity overflow
(0 or 1 per run at the defaults) costs a segment of steps twice. Measured
by ``python benchmarks/bench_detect.py`` (idle 2-core CPU, defaults, 50,000 votes, 200
particles): 0.74M pair evaluations per step on a 2D glyph instead of 10M, 2.3M instead of 10M on
a 3D table; the engines' particles agree to 1e-6 after 6 steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

#: Neighbour radius in units of sigma: votes farther than this carry weight < e^-16.
CUTOFF = 4.0


# --------------------------------------------------------------------------------------------
# The field
# --------------------------------------------------------------------------------------------
def _field_terms(space, x, y, sigma, mask=None):
    """Logits and per-vote field contributions for particles x (..., 1, d) and votes y (..., n, d).

    Returns ``(logits (..., n), contrib (..., n, d))`` with
    contrib = -d * grad / |grad|^2 (the displacement that vote alone asks for).
    """
    dist, grad = space.geodesic_and_grad(x, y)
    gn2 = jnp.sum(grad * grad, axis=-1)
    safe = gn2 > 1e-12
    scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)
    contrib = -scale[..., None] * grad
    logits = -(dist * dist) / (sigma * sigma)
    if mask is not None:
        logits = jnp.where(mask, logits, -jnp.inf)
    return logits, contrib


def field(space, x, votes, sigma, block=None):
    """The field g_sigma at particles `x`, against every vote (the exact engine).

    Parameters
    ----------
    space : transformation space
        Provides ``geodesic_and_grad`` and ``walk`` (e.g. `symlib.space.ReflectionSpace`).
    x : array, shape (p, d)
        Particles, normalized units.
    votes : array, shape (n, d)
        Votes, normalized units.
    sigma : float
        Noise level (kernel size), normalized units.
    block : int, optional
        Votes per block of the streaming softmax; bounds memory at p * block * d floats.

    Returns
    -------
    array, shape (p, d)
        g_sigma(x), a tangent vector at each particle (paper Section 3.3).
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    return _exact_field(space, x, votes, jnp.float32(sigma), _block_size(votes.shape[0], block))


def _block_size(n, block):
    if block is None:
        block = 8192
    return int(min(max(1, block), n))


@partial(jax.jit, static_argnums=(0, 4))
def _exact_field(space, x, votes, sigma, block):
    n, dim = votes.shape
    n_blocks = -(-n // block)
    pad = n_blocks * block - n
    vp = jnp.concatenate([votes, jnp.zeros((pad, dim), votes.dtype)]) if pad else votes
    valid = jnp.arange(n_blocks * block) < n
    vp = vp.reshape(n_blocks, block, dim)
    valid = valid.reshape(n_blocks, block)
    p = x.shape[0]

    def body(carry, blk):
        m, s, v = carry
        yb, ok = blk
        logits, contrib = _field_terms(space, x[:, None, :], yb[None], sigma, ok[None])
        bm = jnp.max(logits, axis=-1)
        new_m = jnp.maximum(m, bm)
        safe_m = jnp.where(jnp.isfinite(new_m), new_m, 0.0)
        e = jnp.exp(logits - safe_m[:, None])
        corr = jnp.exp(jnp.where(jnp.isfinite(m), m - safe_m, -jnp.inf))
        s = s * corr + jnp.sum(e, axis=-1)
        v = v * corr[:, None] + jnp.einsum("pn,pnd->pd", e, contrib)
        return (new_m, s, v), None

    init = (
        jnp.full((p,), -jnp.inf, jnp.float32),
        jnp.zeros((p,), jnp.float32),
        jnp.zeros((p, dim), jnp.float32),
    )
    (m, s, v), _ = jax.lax.scan(body, init, (vp, valid))
    return v / jnp.maximum(s, 1e-30)[:, None]


def mean_shift_step(x, votes, bandwidth):
    """One Gaussian mean-shift step in Euclidean space (paper eq. meanshift, Gaussian kernel).

    Parameters
    ----------
    x : array, shape (p, d)
    votes : array, shape (n, d)
    bandwidth : float
        h in K(x, y) = exp(-|x - y|^2 / h^2), the kernel of paper eq. langevin-dynamic.

    Returns
    -------
    array, shape (p, d)
        The kernel-weighted mean of the votes around each x.
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    d2 = jnp.sum((x[:, None, :] - votes[None]) ** 2, axis=-1)
    w = jax.nn.softmax(-d2 / bandwidth**2, axis=-1)
    return w @ votes


# --------------------------------------------------------------------------------------------
# The schedule
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Schedule:
    """Noise levels and step counts of annealed Langevin (paper Algorithm 1).

    Attributes
    ----------
    sigmas : tuple of float
        Decreasing noise levels sigma_1 > ... > sigma_L, the last the kernel size (normalized
        units).
    steps_per_level : int
        T, Langevin steps at each level.
    step_size : float
        Fraction of a mean-shift step per iteration: alpha_i = step_size * sigma_i^2.
    noise : float
        beta, the temperature of the noise move (0: deterministic mean-shift-like ascent).
    n_refine : int
        Noise-free mean-shift steps at the kernel size after the last level.
    """

    sigmas: tuple
    steps_per_level: int
    step_size: float
    noise: float = 1.0
    n_refine: int = 30

    @classmethod
    def geometric(cls, kernel_size, n_levels=3, ratio=2.0, **kw):
        """Levels kernel_size * ratio^(L-1), ..., kernel_size * ratio, kernel_size."""
        sigmas = tuple(float(kernel_size * ratio ** (n_levels - 1 - i)) for i in range(n_levels))
        return cls(sigmas=sigmas, **kw)

    def __post_init__(self):
        sig = tuple(float(s) for s in np.atleast_1d(self.sigmas))
        if not sig or not all(math.isfinite(s) and s > 0 for s in sig):
            raise ValueError(f"sigmas: expected positive finite noise levels, got {self.sigmas!r}")
        if any(b > a for a, b in zip(sig, sig[1:], strict=False)):
            raise ValueError(f"sigmas: expected a non-increasing sequence, got {sig!r}")
        object.__setattr__(self, "sigmas", sig)
        _positive_int(self.steps_per_level, "steps_per_level", allow_zero=True)
        _positive_int(self.n_refine, "n_refine", allow_zero=True)
        if not (math.isfinite(self.step_size) and self.step_size > 0):
            raise ValueError(f"step_size: expected a positive number, got {self.step_size!r}")
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise: expected a non-negative number, got {self.noise!r}")
        if self.n_steps == 0:
            raise ValueError("n_steps: the schedule has no steps")

    @property
    def n_steps(self):
        """Total number of steps, refinement included."""
        return len(self.sigmas) * self.steps_per_level + self.n_refine

    def per_step(self):
        """Arrays (sigma, step fraction, beta) of length n_steps, one entry per step."""
        sig = np.repeat(np.asarray(self.sigmas, np.float32), self.steps_per_level)
        frac = np.full(sig.shape, self.step_size, np.float32)
        beta = np.full(sig.shape, self.noise, np.float32)
        if self.n_refine:
            sig = np.concatenate([sig, np.full(self.n_refine, self.sigmas[-1], np.float32)])
            frac = np.concatenate([frac, np.ones(self.n_refine, np.float32)])
            beta = np.concatenate([beta, np.zeros(self.n_refine, np.float32)])
        return sig, frac, beta


@dataclass(frozen=True)
class DetectorDefaults:
    """Default settings of a detector on one space: its kernel, its k and its annealing schedule.

    Shared by the reflection detector (`symlib.detect.DEFAULTS`, per dimension) and the rotation
    and translation detectors (`symlib.motions.DEFAULTS`, per kind and dimension).

    Attributes
    ----------
    kernel_size : float
        Final noise level sigma_L, normalized units.
    k : float
        The space's radius parameter, normalized units (the invalid ball of `ReflectionSpace`,
        the near-identity radius of the motion spaces).
    step_size : float
        Fraction of a mean-shift step per Langevin iteration (see `Schedule`).
    noise : float
        Temperature beta of the noise move.
    n_levels, level_ratio : int, float
        Noise levels kernel_size * level_ratio^j, j = n_levels-1 ... 0.
    steps_per_level, n_refine : int
        Langevin steps per level and noise-free refinement steps.
    """

    kernel_size: float
    k: float
    step_size: float = 0.1
    noise: float = 1.0
    n_levels: int = 2
    level_ratio: float = 1.5
    steps_per_level: int = 30
    n_refine: int = 20

    def schedule(self, kernel_size=None, n_steps=None, step_size=None, noise=None,
                 n_levels=None):
        """The default annealing schedule with any field overridden.

        Parameters
        ----------
        kernel_size : float, optional
        n_steps : int, optional
            Total steps; split as 1/6 refinement and the rest evenly over the levels.
        step_size, noise : float, optional
        n_levels : int, optional

        Returns
        -------
        Schedule
        """
        kernel_size = self.kernel_size if kernel_size is None else kernel_size
        n_levels = self.n_levels if n_levels is None else _positive_int(n_levels, "n_levels")
        if n_steps is None:
            per_level, refine = self.steps_per_level, self.n_refine
        else:
            refine = n_steps // 6
            per_level = max(1, (n_steps - refine) // n_levels)
            refine = max(0, n_steps - per_level * n_levels)
        return Schedule.geometric(
            kernel_size,
            n_levels=n_levels,
            ratio=self.level_ratio,
            steps_per_level=per_level,
            step_size=self.step_size if step_size is None else step_size,
            noise=self.noise if noise is None else noise,
            n_refine=refine,
        )


def _positive_int(value, name, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {type(value).__name__}")
    if value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name}: expected a {'non-negative' if allow_zero else 'positive'} int")
    return int(value)


# --------------------------------------------------------------------------------------------
# One step, and the two engines' runs
# --------------------------------------------------------------------------------------------
def _noise(key, step, ids, dim):
    """Eps for particles `ids` at step `step`: N(0, I) from fold_in(fold_in(key, step), id).

    Keying the noise by (step, particle) makes every particle's path independent of how the
    particles are batched, so the fast engine may run groups of particles at different steps and
    still reproduce the exact engine's noise.
    """
    return jax.vmap(
        lambda s, i: jax.random.normal(jax.random.fold_in(jax.random.fold_in(key, s), i), (dim,))
    )(step, ids)


def _step(space, field_fn, x, eps, sigma, frac, beta):
    """One Langevin step (noise move then field move), both through `space.walk`.

    ``sigma``, ``frac`` and ``beta`` have shape (p,) or broadcast to it.
    """
    alpha = frac * sigma * sigma
    x_noisy = space.walk(x, (jnp.sqrt(2.0 * alpha) * beta)[..., None] * eps)
    g = field_fn(x_noisy, sigma)
    return space.walk(x_noisy, frac[..., None] * g), x_noisy


def langevin_step(space, x, votes, sigma, alpha, beta, key):
    """One Riemannian Langevin step at noise level sigma with step alpha (paper Section 3.1).

    x <- walk(walk(x, sqrt(2 alpha) beta eps), alpha / sigma^2 * g_sigma(.)). With
    beta = 0 and alpha = sigma^2 on the Euclidean space this is one Gaussian mean-shift step.

    Parameters
    ----------
    space : transformation space
    x : array, shape (p, d)
    votes : array, shape (n, d)
    sigma, alpha, beta : float
    key : jax.random.PRNGKey

    Returns
    -------
    array, shape (p, d)
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    p, dim = x.shape
    sigma = jnp.full((p,), sigma, jnp.float32)
    frac = jnp.full((p,), alpha, jnp.float32) / (sigma * sigma)
    block = _block_size(votes.shape[0], None)
    eps = _noise(key, jnp.zeros(p, jnp.int32), jnp.arange(p), dim)
    new, _ = _step(
        space,
        lambda xx, s: _exact_field(space, xx, votes, s[0], block),
        x,
        eps,
        sigma,
        frac,
        jnp.full((p,), beta, jnp.float32),
    )
    return new


@partial(jax.jit, static_argnums=(0, 6, 7))
def _exact_run(space, x, votes, sig, frac, beta_arr, block, record_every, key):
    p, dim = x.shape
    ids = jnp.arange(p)

    def body(x, inp):
        t, s, f, b = inp
        eps = _noise(key, jnp.full((p,), t), ids, dim)
        new, _ = _step(
            space,
            lambda xx, ss: _exact_field(space, xx, votes, ss[0], block),
            x,
            eps,
            jnp.full((p,), s),
            jnp.full((p,), f),
            jnp.full((p,), b),
        )
        return new, new

    steps = jnp.arange(sig.shape[0])
    x, traj = jax.lax.scan(body, x, (steps, sig, frac, beta_arr))
    return x, traj[record_every - 1 :: record_every] if record_every else None


@dataclass(frozen=True)
class LangevinResult:
    """Output of `annealed_langevin`.

    Attributes
    ----------
    particles : array, shape (p, d)
        Final particles (normalized units).
    trajectory : array, shape (s, p, d) or None
        Particles after every `record_every`-th step.
    stats : dict
        Engine statistics (neighbour-list rebuilds, pairs evaluated per step, wasted steps).
    """

    particles: np.ndarray
    trajectory: np.ndarray | None
    stats: dict


def annealed_langevin(
    space,
    votes,
    init,
    schedule,
    key,
    *,
    engine="fast",
    record_every=None,
    segment=16,
    vote_block=64,
    chunk=1024,
    cutoff=CUTOFF,
    block=None,
):
    """Run annealed Riemannian Langevin dynamics (paper Algorithm 1) from `init`.

    Parameters
    ----------
    space : transformation space
        A hashable space with ``geodesic_and_grad`` and ``walk`` (e.g. `ReflectionSpace`).
    votes : array, shape (n, d)
        The votes (normalized units).
    init : array, shape (p, d)
        Initial particles (normalized units), e.g. a random subset of the votes.
    schedule : Schedule
    key : jax.random.PRNGKey
        The noise of particle i at step t is drawn from ``fold_in(fold_in(key, t), i)``, so both
        engines see the same noise.
    engine : {"fast", "exact"}
    record_every : int, optional
        Record the particles after every `record_every`-th step (off by default).
    segment : int
        Fast engine: steps per compiled call; a call whose busiest step found more
        (particle, block) pairs than the current capacity is redone with a larger one.
    vote_block : int
        Fast engine: votes per spatial block (`vote_blocks`).
    chunk : int
        Fast engine: (particle, block) pairs evaluated at once (bounds memory at
        chunk * vote_block pairs).
    cutoff : float
        Fast engine: votes whose weight is below e^-cutoff^2 of the nearest vote's may be dropped.
    block : int, optional
        Exact engine: votes per block of the streaming softmax.

    Returns
    -------
    LangevinResult
    """
    if engine not in ("fast", "exact"):
        raise ValueError(f"engine: expected 'fast' or 'exact', got {engine!r}")
    if record_every is not None:
        _positive_int(record_every, "record_every")
    _positive_int(segment, "segment")
    _positive_int(vote_block, "vote_block")
    _positive_int(chunk, "chunk")
    votes_np = np.asarray(votes, np.float32)
    x = jnp.asarray(init, jnp.float32)
    sig, frac, beta = schedule.per_step()
    if engine == "exact":
        out, traj = _exact_run(
            space,
            x,
            jnp.asarray(votes_np),
            jnp.asarray(sig),
            jnp.asarray(frac),
            jnp.asarray(beta),
            _block_size(len(votes_np), block),
            record_every or 0,
            key,
        )
        traj = None if traj is None else np.asarray(traj)
        return LangevinResult(np.asarray(out), traj, {"engine": "exact"})
    return _fast_run(space, votes_np, np.asarray(x), sig, frac, beta, key, record_every, segment,
                     vote_block, chunk, cutoff)


def vote_blocks(votes, block=64):
    """Cut the votes into spatially compact blocks of equal size (a k-d tree's leaves).

    Recursive median splits along the widest axis, until a block holds at most `block` votes;
    the block count is a power of two and the last votes of short blocks repeat a real vote,
    flagged invalid, so no bounding box grows.

    Parameters
    ----------
    votes : array, shape (n, d)
    block : int
        Votes per block (B).

    Returns
    -------
    dict
        ``points`` (m, B, d) float32, ``valid`` (m, B) bool, ``index`` (m, B) int32 (the row of
        ``votes``, -1 for padding), ``lo``, ``hi`` (m, d): the blocks' bounding boxes.
    """
    votes = np.asarray(votes, np.float32)
    n = len(votes)
    m = 1 << max(0, math.ceil(math.log2(max(1.0, n / block))))
    segments = [np.arange(n)]
    while len(segments) < m:
        halves = []
        for seg in segments:
            pts = votes[seg]
            axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0))) if len(seg) else 0
            seg = seg[np.argsort(pts[:, axis], kind="stable")]
            halves += [seg[: len(seg) // 2], seg[len(seg) // 2 :]]
        segments = halves
    width = max(len(s) for s in segments)
    index = np.full((m, width), -1, np.int32)
    for i, seg in enumerate(segments):
        index[i, : len(seg)] = seg
    valid = index >= 0
    # padding repeats the block's first vote (blocks are never empty: n >= m)
    filled = np.where(valid, index, index[:, :1])
    pts = votes[filled]
    return {"points": pts, "valid": valid, "index": index, "lo": pts.min(axis=1),
            "hi": pts.max(axis=1)}


def _box_gap(x, lo, hi):
    """Euclidean distance from points x (p, d) to boxes [lo, hi] (m, d), shape (p, m)."""
    gap = jnp.maximum(0.0, jnp.maximum(lo[None] - x[:, None], x[:, None] - hi[None]))
    return jnp.sqrt(jnp.sum(gap * gap, axis=-1))


def _split_terms(space):
    """Whether the space offers its premetric's two terms separately (see `_culled_field`)."""
    return hasattr(space, "outside_and_grad") and hasattr(space, "through_and_grad")


def _antipodal(space):
    """Whether the fast engine must search around -x too.

    The fast engine needs a Euclidean lower bound of the space's premetric in the coordinates of
    its points: d(x, y) >= min(|x - y|, |x + y|) for spaces that identify antipodes (the default,
    e.g. reflections and translations), d(x, y) >= |x - y| for a space that declares
    ``antipodal = False`` (e.g. a flat space, or an angle embedded as a chord).
    """
    return getattr(space, "antipodal", True)


def _culled_field(space, x, near, flat, blocks, sigma, cutoff, capacity, chunk):
    """The field over the vote blocks that can matter, and each particle's nearest vote.

    A vote matters to x while d^2 <= d_min^2 + (cutoff sigma)^2 (its weight is at least
    e^-cutoff^2 of the nearest vote's). The previous nearest vote ``flat[near]`` gives
    D >= d_min, and d(x, y) >= min(|x - y|, |x + y|), so every vote that matters lies in a block
    whose bounding box is within R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x (of x alone for
    a space with ``antipodal = False``, see `_antipodal`). The block of
    the nearest vote is always among them, so no particle is left without votes.

    Where the space offers its two terms separately (`symlib.space.ReflectionSpace`), a block
    found only near x is evaluated with the outside term alone (the through term is
    >= |x + y| > R there, so it cannot be the minimum of a vote that matters), a block found only
    near -x with the through term alone, and a block near both with the full premetric. The three
    kinds of (particle, block) pairs, at most ``capacity[i]`` of each, are evaluated `chunk`
    pairs at a time with a streaming softmax (as in the exact engine), in loops that stop after
    the last chunk holding pairs.

    Returns ``(g (p, d), new_near (p,), hits (3,))``; ``hits[i] > capacity[i]`` means pairs were
    dropped and the caller must redo the step with a larger capacity.
    """
    p, dim = x.shape
    bsize = blocks["points"].shape[1]
    big_d = space.geodesic(x, flat[near])
    radius = jnp.sqrt(big_d * big_d + (cutoff * sigma) ** 2)
    hit_x = _box_gap(x, blocks["lo"], blocks["hi"]) <= radius[:, None]
    hit_anti = None
    if _antipodal(space):
        hit_anti = _box_gap(-x, blocks["lo"], blocks["hi"]) <= radius[:, None]
    if hit_anti is None:
        kinds = [(hit_x, space.geodesic_and_grad)]
    elif _split_terms(space):
        kinds = [
            (hit_x & ~hit_anti, space.outside_and_grad),
            (hit_anti & ~hit_x, space.through_and_grad),
            (hit_x & hit_anti, space.geodesic_and_grad),
        ]
    else:
        kinds = [(hit_x | hit_anti, space.geodesic_and_grad)]
    sig2 = sigma * sigma

    carry = (
        jnp.full((p,), -jnp.inf, jnp.float32),
        jnp.zeros((p,), jnp.float32),
        jnp.zeros((p, dim), jnp.float32),
        jnp.full((p,), jnp.inf, jnp.float32),
        near,
    )
    all_hits = []
    for (mask, kernel), cap in zip(kinds, capacity, strict=False):
        hits = jnp.sum(mask)
        all_hits.append(hits)
        owner, blk = jnp.nonzero(mask, size=cap, fill_value=(p - 1, 0))
        used = jnp.arange(cap) < hits
        owner, blk, used = (a.reshape(cap // chunk, chunk) for a in (owner, blk, used))

        def body(i, carry, owner=owner, blk=blk, used=used, kernel=kernel):
            m, s, v, best, arg = carry
            own, b, ok_item = owner[i], blk[i], used[i]
            ok = blocks["valid"][b] & ok_item[:, None]
            dist, grad = kernel(x[own][:, None, :], blocks["points"][b])
            gn2 = jnp.sum(grad * grad, axis=-1)
            safe = gn2 > 1e-12
            scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)
            logits = jnp.where(ok, -(dist * dist) / sig2[own][:, None], -jnp.inf)
            cm = jax.ops.segment_max(jnp.max(logits, axis=-1), own, p, indices_are_sorted=True)
            new_m = jnp.maximum(m, cm)
            safe_m = jnp.where(jnp.isfinite(new_m), new_m, 0.0)
            e = jnp.exp(logits - safe_m[own][:, None])
            corr = jnp.exp(jnp.where(jnp.isfinite(m), m - safe_m, -jnp.inf))
            s = s * corr + jax.ops.segment_sum(jnp.sum(e, axis=-1), own, p,
                                               indices_are_sorted=True)
            contrib = jnp.einsum("rn,rnd->rd", e * scale, grad)
            v = v * corr[:, None] - jax.ops.segment_sum(contrib, own, p, indices_are_sorted=True)
            # the nearest vote seen so far, per particle
            dm = jnp.where(ok, dist, jnp.inf)
            item_min = jnp.min(dm, axis=-1)
            item_arg = b * bsize + jnp.argmin(dm, axis=-1)
            cmin = jax.ops.segment_min(item_min, own, p, indices_are_sorted=True)
            cand = jnp.where(ok_item & (item_min <= cmin[own]), item_arg, -1)
            carg = jax.ops.segment_max(cand, own, p, indices_are_sorted=True)
            better = cmin < best
            return new_m, s, v, jnp.where(better, cmin, best), jnp.where(better, carg, arg)

        n_used = jnp.minimum(cap // chunk, (hits + chunk - 1) // chunk)
        carry = jax.lax.fori_loop(0, n_used, body, carry)
    _, s, v, _, arg = carry
    g = jnp.where(s[:, None] > 0, v / jnp.where(s > 0, s, 1.0)[:, None], 0.0)
    return g, arg, jnp.stack(all_hits)


@partial(jax.jit, static_argnums=(0, 11, 12, 13))
def _culled_segment(space, x, near, flat, blocks, key, sig, frac, beta_arr, start, cutoff,
                    length, capacity, chunk):
    """`length` Langevin steps from step `start` with the culled field (all particles)."""
    p, dim = x.shape
    ids = jnp.arange(p)
    n_steps = sig.shape[0]

    def body(carry, j):
        x, near = carry
        t = start + j
        live = t < n_steps
        tc = jnp.minimum(t, n_steps - 1)
        s = jnp.full((p,), sig[tc])
        f = jnp.full((p,), jnp.where(live, frac[tc], 0.0))
        b = jnp.full((p,), jnp.where(live, beta_arr[tc], 0.0))
        eps = _noise(key, jnp.full((p,), tc), ids, dim)
        hits = []

        def field_fn(xx, ss):
            g, new_near, h = _culled_field(space, xx, near, flat, blocks, ss, cutoff, capacity,
                                           chunk)
            hits.append((new_near, h))
            return g

        new, _ = _step(space, field_fn, x, eps, s, f, b)
        new_near, h = hits[0]
        return (new, new_near), (new, h)

    (x, near), (traj, hits) = jax.lax.scan(body, (x, near), jnp.arange(length))
    return x, near, traj, hits


#: The largest pair capacities a fast run has needed, per (space, particles, blocks, block size,
#: chunk, kinds); see `_fast_run`.
_CAPACITY = {}


def _round_capacity(n, chunk):
    """A whole number of chunks, a power of two of them, holding at least n pairs."""
    return chunk * (1 << max(0, math.ceil(math.log2(max(1.0, n / chunk)))))


def _fast_run(space, votes, x, sig, frac, beta, key, record_every, segment, block, chunk,
              cutoff):
    n_steps = len(sig)
    p, dim = x.shape
    blocks = vote_blocks(votes, block)
    bsize = blocks["points"].shape[1]
    flat = blocks["points"].reshape(-1, dim)
    # nearest vote of each start point, by one dense pass (the dynamics keep it up to date)
    x = np.asarray(x, np.float32)
    near = np.empty(p, np.int32)
    xsq = np.einsum("ij,ij->i", x, x)
    fsq = np.einsum("ij,ij->i", flat, flat)
    group = max(1, (1 << 23) // len(flat))
    for a in range(0, p, group):
        e2 = xsq[a : a + group, None] + fsq[None] - 2.0 * np.abs(x[a : a + group] @ flat.T)
        near[a : a + group] = np.argmin(e2, axis=1)
    blocks_j = {kk: jnp.asarray(vv) for kk, vv in blocks.items() if kk != "index"}
    flat_j = jnp.asarray(flat)
    sig_j, frac_j, beta_j = jnp.asarray(sig), jnp.asarray(frac), jnp.asarray(beta)
    # start with room for every particle to hit an eighth of the blocks (a thirty-second near
    # both x and -x), which covered the 26 letters of DejaVu Sans at the defaults; grow on
    # overflow
    n_kinds = 3 if _split_terms(space) and _antipodal(space) else 1
    start = _round_capacity(p * len(blocks["lo"]) / 8, chunk)
    capacity = ((start, start, _round_capacity(p * len(blocks["lo"]) / 32, chunk))
                if n_kinds == 3 else (start,))
    # Capacities are static (each new one compiles the segment again, ~4 s on 2 CPU cores), so a
    # capacity grown by an earlier call is reused: the result does not depend on it (unused
    # chunks are skipped), only the number of compilations and redone segments does.
    memo_key = (space, p, len(blocks["lo"]), bsize, chunk, n_kinds)
    capacity = tuple(max(a, b) for a, b in zip(capacity, _CAPACITY.get(memo_key, capacity),
                                               strict=True))
    stats = {"engine": "fast", "block": bsize, "redone_segments": 0, "pair_steps": 0}
    xs, nears, trajs = jnp.asarray(x), jnp.asarray(near), []
    t = 0
    while t < n_steps:
        length = min(segment, n_steps - t)
        out = _culled_segment(space, xs, nears, flat_j, blocks_j, key, sig_j, frac_j, beta_j,
                              jnp.int32(t), float(cutoff), segment, capacity, chunk)
        hits = np.asarray(out[3])[:length]
        busiest = hits.max(axis=0)
        if (busiest > np.asarray(capacity)).any():
            # redo the segment with room for its busiest step (and some margin)
            capacity = tuple(max(c, _round_capacity(1.25 * h, chunk))
                             for c, h in zip(capacity, busiest, strict=True))
            stats["redone_segments"] += 1
            continue
        xs, nears = out[0], out[1]
        trajs.append(np.asarray(out[2])[:length])
        stats["pair_steps"] += int(hits.sum()) * bsize
        t += length
    _CAPACITY[memo_key] = capacity
    stats["capacity"] = list(capacity)
    stats["pairs_per_step"] = stats["pair_steps"] / n_steps
    traj_all = np.concatenate(trajs)
    traj = traj_all[record_every - 1 :: record_every] if record_every else None
    return LangevinResult(np.asarray(xs), traj, stats)
