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
  k-d tree with proportional splits) with their bounding boxes, grouped by eights into
  superblocks (subtrees of that tree);
* a vote matters to a particle x while d^2 <= d_min^2 + (cutoff sigma)^2, i.e. while its weight is
  at least e^-cutoff^2 = e^-16 of the nearest vote's (cutoff = 4). The nearest block of the
  previous step gives D >= d_min, and since d(x, y) >= min(|x - y|, |x + y|) (see
  `symlib.space`), every vote that matters lies in a block whose box is within
  R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x. On the reflection space a block near -x must
  also pass d >= (|x| - k) + (|y| - k), the bound of any path through the seam;
* a block near x only, every segment to which clears the invalid ball (`_sees_straight`), is
  evaluated with the straight kernel (the premetric is |x - y| there, and the field term is
  y - x: mean-shift). The straight blocks are most of the work (84% of the pairs on a 2D
  glyph, 54% on the 3D table) at a quarter of the cost of a through-term pair. Of the others,
  a block near x only gets the outside term alone and a block near -x only the through term alone
  (the other term exceeds R there), so XLA never evaluates Alhazen's problem, or the arc
  around the ball, where it cannot matter; a block near both (rare) gets the full premetric;
* the blocks are found in two rounds, the superblocks within R first and then their blocks
  (200 x 98 + 3,300 x 8 box tests per step on a 2D glyph instead of 200 x 784); the pairs are
  listed kind after kind with one prefix count and evaluated in chunks; a step whose list
  overflows is redone with a larger capacity, so the truncation is the only approximation.

No neighbour list outlives its step, so there are no skins to tune; only a capacity overflow
costs a segment of steps twice. Arrays are kept component-major ((d, m) rather than (m, d)):
XLA vectorizes a loop per coordinate far better than a trailing axis of 2 or 3. Measured by
``python benchmarks/bench_detect.py`` (2-core CPU, defaults, 50,000 votes, 200 particles): see
`results/bench_detect.txt`; the engines' particles agree to 1e-5 after the whole schedule.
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
    vote_decay : float
        Level i walks on the first ``n (sigma_L / sigma_i) ** vote_decay`` votes (at least
        `min_votes`; see `level_votes`). With ``vote_decay = d`` every level sees about as many
        votes within its kernel's reach as the last one: a level twice as wide needs 2^d fewer
        votes to estimate its blurred density as well, and costs 2^d times less. 0 walks every
        level on all the votes.
    min_votes : int
        The fewest votes a level walks on.
    """

    sigmas: tuple
    steps_per_level: int
    step_size: float
    noise: float = 1.0
    n_refine: int = 30
    vote_decay: float = 0.0
    min_votes: int = 2000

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
        if not (math.isfinite(self.vote_decay) and self.vote_decay >= 0):
            raise ValueError(f"vote_decay: expected a non-negative number, got {self.vote_decay!r}")
        _positive_int(self.min_votes, "min_votes")

    def level_votes(self, n_votes):
        """Votes each level walks on, a tuple of len(sigmas) counts (the refinement: the last).

        Parameters
        ----------
        n_votes : int
            All the votes.

        Returns
        -------
        tuple of int
            ``min(n, max(min_votes, ceil(n (sigma_L / sigma_i) ** vote_decay)))``, non-decreasing.
        """
        last = self.sigmas[-1]
        return tuple(
            int(min(n_votes, max(self.min_votes,
                                 math.ceil(n_votes * (last / s) ** self.vote_decay))))
            for s in self.sigmas
        )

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
    vote_decay, min_votes : float, int
        The votes each level walks on (see `Schedule`).
    """

    kernel_size: float
    k: float
    step_size: float = 0.1
    noise: float = 1.0
    n_levels: int = 2
    level_ratio: float = 1.5
    steps_per_level: int = 30
    n_refine: int = 20
    vote_decay: float = 0.0
    min_votes: int = 2000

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
            vote_decay=self.vote_decay,
            min_votes=self.min_votes,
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
    counts = schedule.level_votes(len(votes_np))
    if counts[0] < len(votes_np):
        return _levels_run(space, votes_np, x, schedule, counts, key, engine, record_every,
                           segment, vote_block, chunk, cutoff, block)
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


#: Where `_pad_blocks` puts the boxes of the blocks it adds: far beyond every real vote (the
#: normalized shape lies in [-1, 1]^d, so votes lie within k + sqrt(d)), so no particle ever
#: lists them.
_PARKED = 1.0e3


def _pad_blocks(blocks, n_blocks, width):
    """`vote_blocks` output padded to `n_blocks` blocks of `width` votes, the padding invalid.

    Added blocks are whole superblocks parked at `_PARKED`; added columns repeat a block's first
    vote, flagged invalid, as `vote_blocks` pads its short blocks. Levels that walk on fewer votes
    thus hand the fast engine arrays of one shape, and share its compiled program.
    """
    m, b = blocks["valid"].shape
    if m == n_blocks and b == width:
        return blocks
    if m > n_blocks or b > width:
        raise ValueError("blocks: more blocks or a wider block than the padding allows")
    pts = np.concatenate([blocks["points"], np.repeat(blocks["points"][:, :1], width - b, 1)], 1)
    valid = np.concatenate([blocks["valid"], np.zeros((m, width - b), bool)], 1)
    index = np.concatenate([blocks["index"], np.full((m, width - b), -1, np.int32)], 1)
    extra = n_blocks - m
    dim = pts.shape[-1]
    return {
        "points": np.concatenate([pts, np.full((extra, width, dim), _PARKED, np.float32)]),
        "valid": np.concatenate([valid, np.zeros((extra, width), bool)]),
        "index": np.concatenate([index, np.full((extra, width), -1, np.int32)]),
        "lo": np.concatenate([blocks["lo"], np.full((extra, dim), _PARKED, np.float32)]),
        "hi": np.concatenate([blocks["hi"], np.full((extra, dim), _PARKED, np.float32)]),
        "group": blocks["group"],
    }


def _levels_run(space, votes, x, schedule, counts, key, engine, record_every, segment, block,
                chunk, cutoff, exact_block):
    """Annealed Langevin with level i walking on the first ``counts[i]`` votes.

    Each level (the refinement with the last) is one run of its engine; its noise is keyed by
    ``fold_in(key, level)`` and the step within the level, for both engines alike. The fast
    engine pads every level's blocks to the shape of all the votes' blocks (`_pad_blocks`), so
    that all levels share one compiled program.
    """
    sig, frac, beta = schedule.per_step()
    n_levels, per = len(schedule.sigmas), schedule.steps_per_level
    bounds = [i * per for i in range(n_levels)] + [len(sig)]
    stats = {"engine": engine, "level_votes": list(counts), "levels": []}
    full = vote_blocks(votes, block, GROUP) if engine == "fast" else None
    trajs = []
    for level in range(n_levels):
        lo, hi = bounds[level], bounds[level + 1]
        if hi <= lo:
            continue
        level_votes = votes[: counts[level]]
        sub = (sig[lo:hi], frac[lo:hi], beta[lo:hi])
        level_key = jax.random.fold_in(key, level)
        if engine == "exact":
            out, traj = _exact_run(space, x, jnp.asarray(level_votes), *map(jnp.asarray, sub),
                                   _block_size(len(level_votes), exact_block), 1 if record_every
                                   else 0, level_key)
            run = LangevinResult(np.asarray(out), None if traj is None else np.asarray(traj),
                                 {"engine": "exact"})
        else:
            run = _fast_run(space, level_votes, np.asarray(x), *sub, level_key,
                            1 if record_every else None, segment, block, chunk, cutoff,
                            pad_to=(len(full["valid"]), full["valid"].shape[1]))
        x = jnp.asarray(run.particles)
        if record_every:
            trajs.append(run.trajectory)
        stats["levels"].append(run.stats)
    traj = None
    if record_every:
        traj = np.concatenate(trajs)[record_every - 1 :: record_every]
    if engine == "fast":
        steps = [bounds[i + 1] - bounds[i] for i in range(n_levels)]
        stats["pairs_per_step"] = sum(s["pairs_per_step"] * t for s, t in
                                      zip(stats["levels"], steps, strict=True)) / len(sig)
    return LangevinResult(np.asarray(x), traj, stats)


def _stable_argsort(key, axis=-1):
    """``np.argsort(key, axis, kind="stable")`` of finite or +inf float32 keys, 3-4x faster.

    Each key's order-preserving 32-bit pattern (-0.0 taken as 0.0) goes in the high half of an
    int64 and its position in the low half, so the keys are distinct and numpy's default
    (unstable) sort gives the stable order.
    """
    bits = (np.asarray(key, np.float32) + np.float32(0.0)).view(np.uint32).astype(np.int64)
    # negative floats sort in reverse of their bit patterns; centred on 0 so the shift fits
    bits = np.where(bits >= 1 << 31, (1 << 31) - 1 - bits, bits)
    pos = np.arange(key.shape[axis], dtype=np.int64)
    pos = pos.reshape([-1 if i == axis % key.ndim else 1 for i in range(key.ndim)])
    return np.argsort(bits * (1 << 32) + pos, axis=axis)


def vote_blocks(votes, block=64, group=1):
    """Cut the votes into spatially compact blocks of equal size (a k-d tree's leaves).

    m = ceil(n / block) blocks (rounded up to a multiple of `group` when there are enough votes):
    recursive splits along the widest axis, each part getting votes in proportion to its share of
    the blocks (a median split when m is a power of two), so every block holds ceil(n / m) or
    floor(n / m) votes. Splits above `group` leaves keep whole groups on each side, so every run
    of `group` consecutive blocks is a subtree: a compact superblock. The width is rounded up to a
    multiple of 16 (XLA's CPU loops over a block run fastest then: 64 votes cost less than 49),
    and the last votes of short blocks repeat a real vote, flagged invalid, so no bounding box
    grows.

    Parameters
    ----------
    votes : array, shape (n, d)
    block : int
        Votes per block (B).
    group : int
        Blocks per superblock (G); 1 for plain blocks.

    Returns
    -------
    dict
        ``points`` (m, B, d) float32, ``valid`` (m, B) bool, ``index`` (m, B) int32 (the row of
        ``votes``, -1 for padding), ``lo``, ``hi`` (m, d): the blocks' bounding boxes, and
        ``group``: G, or 1 where the votes are too few for m to be rounded up.
    """
    votes = np.asarray(votes, np.float32)
    n, dim = votes.shape
    m = max(1, -(-n // block))
    grouped = -(-m // group) * group
    if group > 1 and m >= group and grouped <= n:
        m = grouped
    else:
        group = 1
    # the tree is built a level at a time: every segment of a level is sorted along its widest
    # axis by one argsort of a (segments, longest) array padded with +inf (a Python loop over
    # the 2m - 1 nodes took 90 ms for 50,000 votes, most of it in per-call overhead)
    order = np.arange(n)
    start, size, leaves = np.zeros(1, np.int64), np.array([n]), np.array([m])
    while (leaves > 1).any():
        pts = np.take(votes, order, axis=0)  # 4x faster than votes[order]
        width = np.maximum.reduceat(pts, start) - np.minimum.reduceat(pts, start)
        axis = np.argmax(width, axis=1)
        split = np.flatnonzero(leaves > 1)
        longest = int(size[split].max())
        cols = np.arange(longest)
        place = start[split, None] + cols  # (segments split, longest)
        inside = cols < size[split, None]
        place = np.where(inside, place, 0)
        key = np.where(inside, np.take(pts.reshape(-1), place * dim + axis[split, None]), np.inf)
        ranked = np.take_along_axis(place, _stable_argsort(key, axis=1), axis=1)
        order[place[inside]] = np.take(order, ranked[inside])  # +inf pads sort last
        lv = leaves[split]
        left = np.where(lv <= group, lv // 2, (lv // group // 2) * group)
        cut = (size[split] * left + lv // 2) // lv  # the nearest share to left / leaves
        # children replace their parent in place, left then right (the leaves' order is the
        # tree's left-to-right order)
        n_child = np.where(leaves > 1, 2, 1)
        at = np.cumsum(n_child) - n_child
        new_start = np.repeat(start, n_child)
        new_size = np.repeat(size, n_child)
        new_leaves = np.repeat(leaves, n_child)
        first = at[split]
        new_size[first], new_leaves[first] = cut, left
        new_start[first + 1] = start[split] + cut
        new_size[first + 1], new_leaves[first + 1] = size[split] - cut, lv - left
        start, size, leaves = new_start, new_size, new_leaves
    width = -(-int(size.max()) // 16) * 16  # XLA vectorizes rows of 16 best
    cols = np.arange(width)
    index = np.where(cols < size[:, None], order[np.minimum(start[:, None] + cols, n - 1)],
                     -1).astype(np.int32)
    valid = index >= 0
    # padding repeats the block's first vote (blocks are never empty: n >= m)
    filled = np.where(valid, index, index[:, :1])
    pts = np.take(votes, filled, axis=0)
    by_coord = np.moveaxis(pts, -1, 0).copy()  # (d, m, B): reductions over B 10x faster
    return {"points": pts, "valid": valid, "index": index, "lo": by_coord.min(axis=2).T,
            "hi": by_coord.max(axis=2).T, "group": group}


def _box_gap2(xs, lo, hi):
    """Squared Euclidean distance from points to boxes, broadcast between the two.

    ``xs``, ``lo`` and ``hi`` are lists of d coordinate arrays, e.g. xs of shape (p, 1) and the
    boxes' of shape (1, m): component-major, because XLA vectorizes a loop per coordinate far
    better than a reduction over a trailing axis of 2 or 3 (measured: 0.1 ms instead of 2.8 ms
    for 200 x 1024 on 2 CPU cores).
    """
    gap2 = 0.0
    for xi, lo_i, hi_i in zip(xs, lo, hi, strict=True):
        g = jnp.maximum(0.0, jnp.maximum(lo_i - xi, xi - hi_i))
        gap2 = gap2 + g * g
    return gap2


def _origin_gap(lo, hi):
    """Distance from the origin to boxes given by coordinate lists (0 for a box around it)."""
    return jnp.sqrt(sum(jnp.maximum(0.0, jnp.maximum(lo_i, -hi_i)) ** 2
                        for lo_i, hi_i in zip(lo, hi, strict=True)))


_SCAN_WIDTH = 64


def _running_count(flags):
    """Inclusive prefix sum of a flat bool array, shape (n,) int32.

    ``jnp.cumsum`` of 2 x 10^5 flags costs about a millisecond on 2 CPU cores, more than the
    field's cheapest chunk; here rows of 64 flags, and then rows of 64 row totals, are summed by
    products with a triangular matrix (exact: the sums stay below 2^12), leaving a cumsum of
    n / 4096 totals (0.5 ms).
    """
    n = flags.shape[0]
    w = _SCAN_WIDTH
    rows = -(-n // (w * w)) * w
    padded = jnp.zeros(rows * w, jnp.float32).at[:n].set(flags.astype(jnp.float32))
    tri = jnp.triu(jnp.ones((w, w), jnp.float32))
    within = (padded.reshape(rows, w) @ tri).astype(jnp.int32)  # prefix within a row
    totals = within[:, -1]
    inner = (totals.reshape(-1, w).astype(jnp.float32) @ tri).astype(jnp.int32)
    outer = jnp.cumsum(inner[:, -1]) - inner[:, -1]
    before = (inner + outer[:, None]).reshape(-1) - totals  # rows' totals before each row
    return (within + before[:, None]).reshape(-1)[:n]


def _materialized(a, count):
    """Non-negative ints `a`, computed once: XLA fuses a producer into each of its consumers.

    Neither `jax.lax.optimization_barrier` (gone before fusion on the CPU) nor a loop that
    passes `a` through unchanged (simplified away) stops that; a loop of data-dependent trip
    count (1, as ``count`` >= 0) whose body XLA cannot prove to be the identity does, since a
    loop's result is materialized.
    """
    floor = jnp.minimum(count, 0) - 1  # -1
    return jax.lax.fori_loop(0, floor + 2, lambda _, v: jnp.maximum(v, floor), a)


def _list_pairs(mask, size):
    """The first `size` true entries of a (p, m) mask in row-major order, as (row, column).

    Equivalent to ``jnp.nonzero(mask, size=size)`` at a third of its cost on the CPU (a prefix
    count by `_running_count`, then one scatter). Returns ``(rows, cols, used, count)``, each of
    the first three shape (size,): unused slots hold row p - 1 and column 0, so the rows stay
    sorted.
    """
    p, m = mask.shape
    flags = mask.reshape(-1)
    rank = _running_count(flags)
    slot = jnp.where(flags, rank - 1, size)
    index = jnp.full((size,), (p - 1) * m, jnp.int32).at[slot].set(
        jnp.arange(p * m, dtype=jnp.int32), mode="drop")
    count = rank[-1]
    used = jnp.arange(size) < count
    return index // m, jnp.where(used, index % m, 0), used, count


def _ball_radius(space):
    """The radius of the space's invalid ball, where the fast engine may use it to cull.

    A space that declares ``ball_radius`` (`symlib.space.ReflectionSpace`: k) promises two facts
    of its premetric's terms: the through term is >= (|x| - k) + (|y| - k) (each leg of a path
    through the seam runs from a point to the sphere), and the outside term is |x - y| wherever
    the segment x -> y clears the ball (`_sees_straight` tests that for whole boxes).
    """
    radius = getattr(space, "ball_radius", None)
    return None if radius is None else float(radius)


def _straight_kernel(xs, ys):
    """Squared distance and displacement y - x: the premetric where the outside term is straight.

    With d = |x - y| and grad d = (x - y) / d, the field's per-vote term -d grad / |grad|^2 is
    y - x, so no square root is needed, and a weighted sum of displacements is
    sum_i e_i y_i - x sum_i e_i.
    """
    diff = [b - a for a, b in zip(xs, ys, strict=True)]

    def reduce(e, e_sum):
        return [jnp.sum(e * b, axis=-1) - a[..., 0] * e_sum for a, b in zip(xs, ys, strict=True)]

    return sum(c * c for c in diff), reduce


def _premetric_kernel(space, term="min"):
    """``(kernel, polar)``: ``kernel(xv, yv) -> (d^2, reduce)`` of the premetric.

    ``reduce(e, e_sum)`` gives the components of sum_i e_i disp_i over the last axis (e_sum is
    sum_i e_i), where disp = -d grad / |grad|^2 is the displacement the vote asks for (as in
    `_field_terms`). Where the space has ``field_terms_polar`` (`symlib.space.ReflectionSpace`),
    ``polar`` is True and xv, yv are the points' ``polar_parts`` (the votes' computed once per
    run); disp is then -(alpha u_x + beta u_y) (`symlib.space.field_terms_polar`), and the sum
    takes one scalar sum and one of beta u_y. Otherwise xv, yv are lists of coordinate arrays,
    given to ``geodesic_and_grad_parts`` where the space has one (no (..., d) arrays). ``term``
    other than "min" asks for the outside or the through term alone.
    """
    polar = _has_polar(space)
    if polar:
        def kernel(xv, yv):
            dist, alpha, beta = space.field_terms_polar(xv, yv, term=term)

            def reduce(e, e_sum):
                a, eb = jnp.sum(e * alpha, axis=-1), e * beta
                return [-(a * ux[..., 0] + jnp.sum(eb * uy, axis=-1))
                        for ux, uy in zip(xv[0], yv[0], strict=True)]

            return dist * dist, reduce

        return kernel, True
    parts = getattr(space, "geodesic_and_grad_parts", None)
    if term != "min":
        if parts is None:  # a space that declares ball_radius must give its terms apart
            raise TypeError(f"space: {type(space).__name__} declares ball_radius but has no "
                            "geodesic_and_grad_parts(xs, ys, term=...)")
        parts = partial(parts, term=term)

    def kernel(xv, yv):
        if parts is not None:
            dist, grads = parts(xv, yv)
        else:
            dist, grad = space.geodesic_and_grad(jnp.stack(xv, axis=-1), jnp.stack(yv, axis=-1))
            grads = [grad[..., j] for j in range(len(xv))]
        gn2 = sum(gj * gj for gj in grads)
        safe = gn2 > 1e-12
        scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)

        def reduce(e, e_sum):
            return [jnp.sum(e * (-scale * gj), axis=-1) for gj in grads]

        return dist * dist, reduce

    return kernel, False


def _has_polar(space):
    """Whether the space gives its premetric of ``polar_parts``.

    `_fast_run` then stores the votes' polar parts once per run, and `_premetric_kernel`'s
    kernels take them.
    """
    return getattr(space, "field_terms_polar", None) is not None


def _antipodal(space):
    """Whether the fast engine must search around -x too.

    The fast engine needs a Euclidean lower bound of the space's premetric in the coordinates of
    its points: d(x, y) >= min(|x - y|, |x + y|) for spaces that identify antipodes (the default,
    e.g. reflections and translations), d(x, y) >= |x - y| for a space that declares
    ``antipodal = False`` (e.g. a flat space, or an angle embedded as a chord).
    """
    return getattr(space, "antipodal", True)


def _sees_straight(xs, rx, lo, hi, box_r, k):
    """Whether every segment from x to a point of the box clears the ball |z| < k.

    ``xs``, ``lo``, ``hi`` are lists of coordinate arrays and ``rx`` = |x|, ``box_r`` (the box's
    nearest distance to the origin) arrays, all broadcast against each other (e.g. (p, 1)
    against (1, m), or one box per particle).

    The segment from x to y (both outside the ball) clears it iff the angle gamma between them is
    at most alpha(x) + alpha(y), alpha(r) = arccos(k / r) (the tangent angles; the test of the
    outside term in `symlib.space`). Over a box with centre c and half-diagonal h < |c|, gamma is
    at most angle(x, c) + arcsin(h / |c|) and alpha(y) at least alpha(box_r); compared through
    cosines. Or the box lies in the half-space u . y >= k, u = x / |x|, which misses the ball
    (tighter for boxes near x).
    """
    centre = [(a + b) / 2 for a, b in zip(lo, hi, strict=True)]
    c_norm = jnp.maximum(jnp.sqrt(sum(ci * ci for ci in centre)), 1e-30)
    half = jnp.sqrt(sum(((b - a) / 2) ** 2 for a, b in zip(lo, hi, strict=True)))
    sin_d = half / c_norm
    cos_d = jnp.sqrt(jnp.maximum(0.0, 1.0 - sin_d * sin_d))
    cos_g = sum(xi * ci for xi, ci in zip(xs, centre, strict=True)) / (rx * c_norm)
    cos_g = jnp.clip(cos_g, -1.0, 1.0)
    sin_g = jnp.sqrt(1.0 - cos_g * cos_g)
    cos_gmax = cos_g * cos_d - sin_g * sin_d  # cos(angle(x, c) + arcsin(h / |c|))
    cos_1 = jnp.minimum(1.0, k / rx)
    cos_2 = jnp.minimum(1.0, k / jnp.maximum(box_r, k))
    cos_a = cos_1 * cos_2 - jnp.sqrt(1.0 - cos_1 * cos_1) * jnp.sqrt(1.0 - cos_2 * cos_2)
    by_angle = (sin_d < 1.0) & (cos_g >= -cos_d) & (cos_gmax >= cos_a)
    low = sum(jnp.minimum((xi / rx) * lo_i, (xi / rx) * hi_i)
              for xi, lo_i, hi_i in zip(xs, lo, hi, strict=True))  # min of u . y on the box
    return by_angle | (low >= k)


def _n_kinds(space):
    """How many kinds of (particle, block) pairs `_culled_field` evaluates for this space.

    Four on a space with an invalid ball (straight, outside term, through term, both terms),
    one otherwise.
    """
    return 4 if _antipodal(space) and _ball_radius(space) is not None else 1


def _culled_field(space, x, near, blocks, sigma, cutoff, capacity, chunk):
    """The field over the vote blocks that can matter, and each particle's nearest block.

    A vote matters to x while d^2 <= d_min^2 + (cutoff sigma)^2 (its weight is at least
    e^-cutoff^2 of the nearest vote's). The votes of the previous step's nearest block ``near``
    give D >= d_min, and d(x, y) >= min(|x - y|, |x + y|), so every vote that matters lies in a
    block whose bounding box is within R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x (of x alone
    for a space with ``antipodal = False``, see `_antipodal`). The nearest block is always among
    them, so no particle is left without votes.

    The (particle, block) pairs are found in two rounds: the superblocks (``blocks["slo"]``,
    ``blocks["shi"]``: the boxes of `vote_blocks`' groups of G blocks) within R of x or -x, then
    the blocks of those superblocks. A block's box lies inside its superblock's, so the second
    round finds every block the first would have missed; it tests G x (superblocks found) pairs
    instead of every particle against every block (on a 2D glyph at the defaults, 3,300 x 8
    instead of 200 x 784).

    Where the space has an invalid ball of radius k (`_ball_radius`, the reflection space) three
    more facts cut the work:

    * through the seam, d >= (|x| - k) + (|y| - k): a box near -x whose nearest point to the
      origin is farther than R + 2k - |x| holds no vote that matters through the seam (applied
      to superblocks and blocks alike);
    * a block near x only, every segment to which clears the ball (`_sees_straight`), is seen
      from x along straight segments: its outside term is |x - y|, and its through term is
      >= |x + y| > R, so the straight kernel (mean-shift's term y - x) is the premetric for
      every vote there that matters. Such blocks are most of the work (84% of the pairs on a 2D
      glyph, 54% on the 3D table, at the defaults) and cost about a quarter of a through-term
      pair, and a third of an outside-term one (0.25, 1.05 and 0.63 ms per 64K pairs with the
      softmax, on 2 CPU cores);
    * for the other blocks near x only, the through term exceeds R, and for a block near -x
      only (the seam bound passed) the outside term is >= |x - y| > R: each gets the one term
      that can matter, so XLA never evaluates the other (Alhazen's problem, or the arc around
      the ball). Blocks near both get the full premetric; on a 2D glyph and the 3D table at
      the defaults there were none.

    The pairs found are listed kind after kind, at most ``capacity[1]`` of them, by one prefix
    count (`_running_count`) over the second round's cells; each kind is evaluated `chunk`
    pairs at a time with a streaming softmax (as in the exact engine), in loops that stop after
    the last chunk holding pairs. The kernels of the reflection space take the votes' polar
    parts and return each pair's displacement in the frame of x and y
    (`symlib.space.field_terms_polar`), so a weighted sum over a block takes one scalar sum and
    one of beta u_y instead of forming the gradient's d components per pair.

    Returns ``(g (p, d), new_near (p,), hits (2,), kinds (n_kinds,))``: ``hits`` counts the
    superblocks and the pairs found, and ``hits[i] > capacity[i]`` means some were dropped and
    the caller must redo the step with a larger capacity; ``kinds`` counts the pairs of each kind
    (straight, outside term, through term, both terms) on the reflection space, (all pairs,)
    otherwise.
    """
    p, dim = x.shape
    pts, lo, hi, valid = blocks["pts"], blocks["lo"], blocks["hi"], blocks["valid"]
    slo, shi = blocks["slo"], blocks["shi"]
    group = lo.shape[1] // slo.shape[1]
    cap_super, cap_pairs = capacity
    xs = [x[:, i] for i in range(dim)]
    near_d = space.geodesic(x[:, None, :], jnp.stack([pc[near] for pc in pts], axis=-1))
    big_d = jnp.min(jnp.where(valid[near], near_d, jnp.inf), axis=-1)
    r2 = big_d * big_d + (cutoff * sigma) ** 2
    rx = jnp.sqrt(sum(xi * xi for xi in xs))
    ball = _ball_radius(space)
    anti = _antipodal(space)

    def reach(xs_, r2_, rx_, lo_, hi_):
        # (box near x, box near -x and within the seam bound), broadcast particles x boxes
        near_x = _box_gap2(xs_, lo_, hi_) <= r2_
        if not anti:
            return near_x, jnp.zeros_like(near_x)
        near_a = _box_gap2([-a for a in xs_], lo_, hi_) <= r2_
        if ball is not None:
            near_a = near_a & ((rx_ - ball) + (_origin_gap(lo_, hi_) - ball) <= jnp.sqrt(r2_))
        return near_x, near_a

    # round 1: particles x superblocks
    nx1, na1 = reach([xi[:, None] for xi in xs], r2[:, None], rx[:, None],
                     [a[None] for a in slo], [a[None] for a in shi])
    own1, sup, used1, n_super = _list_pairs(nx1 | na1, cap_super)
    # round 2: the blocks of the superblocks found, (cap_super, group)
    blk2 = sup[:, None] * group + jnp.arange(group, dtype=jnp.int32)[None]
    xs2, rx2 = [xi[own1][:, None] for xi in xs], rx[own1][:, None]
    lo2, hi2 = [a[blk2] for a in lo], [a[blk2] for a in hi]
    nx2, na2 = reach(xs2, r2[own1][:, None], rx2, lo2, hi2)
    found = (nx2 | na2) & used1[:, None]
    kernels = [_premetric_kernel(space)]
    if _n_kinds(space) == 1:
        # materialized, or XLA recomputes the box tests in the count and in the scatter
        found = _materialized(found.astype(jnp.int32), n_super) > 0
        row, col, _, n_pairs = _list_pairs(found, cap_pairs)
        owner, blk = own1[row], sup[row] * group + col
        starts, ends = [jnp.int32(0)], [jnp.minimum(n_pairs, cap_pairs)]
    else:
        # kinds 0-3 as in `kernels` below, 4 for the cells found empty; materialized, or XLA
        # recomputes the box tests in each kind's flags and in each cell's place
        straight = _sees_straight(xs2, rx2, lo2, hi2, _origin_gap(lo2, hi2), ball)
        kind = jnp.where(nx2 & ~na2, jnp.where(straight, 0, 1), jnp.where(nx2, 3, 2))
        kind = _materialized(jnp.where(found, kind, 4).astype(jnp.int32), n_super)
        kind = kind.reshape(-1)
        n_cells = kind.shape[0]
        # the pairs listed by kind, each kind in row-major order (so by particle): one prefix
        # count over the kinds' flags laid end to end gives each cell found its place, and the
        # kinds' ends; places past the capacity are dropped (and the step redone)
        rank = _running_count((kind[None] == jnp.arange(4, dtype=jnp.int32)[:, None]).reshape(-1))
        cell = jnp.arange(n_cells, dtype=jnp.int32)
        slot = jnp.where(kind < 4, rank[jnp.minimum(kind, 3) * n_cells + cell] - 1, cap_pairs)
        index = jnp.full((cap_pairs,), n_cells - 1, jnp.int32).at[slot].set(cell, mode="drop")
        owner, blk = own1[index // group], sup[index // group] * group + index % group
        n_pairs = rank[-1]
        ends = [jnp.minimum(rank[(j + 1) * n_cells - 1], cap_pairs) for j in range(4)]
        starts = [jnp.int32(0)] + ends[:-1]
        # a block near x only holds no vote within R through the seam, and one near -x only
        # none within R outside: one term is the premetric for every vote there that matters
        kernels = [(_straight_kernel, False), _premetric_kernel(space, "outside"),
                   _premetric_kernel(space, "through"), kernels[0]]
    # room for a chunk that starts at the last pair (unused entries: last particle, block 0)
    owner = jnp.concatenate([owner, jnp.full((chunk,), p - 1, jnp.int32)])
    blk = jnp.concatenate([blk, jnp.zeros((chunk,), jnp.int32)])
    sig2 = sigma * sigma

    carry = (
        jnp.full((p,), -jnp.inf, jnp.float32),
        jnp.zeros((p,), jnp.float32),
        jnp.zeros((p, dim), jnp.float32),
        jnp.full((p,), jnp.inf, jnp.float32),
        near,
    )
    # the particles' polar parts once per call, the votes' once per run (`_fast_run`)
    px = space.polar_parts(xs) if any(polar for _, polar in kernels) else None
    for (kernel, polar), start, end in zip(kernels, starts, ends, strict=True):

        def body(i, carry, kernel=kernel, polar=polar, start=start, end=end):
            m, s, v, best, arg = carry
            first = start + i * chunk
            ok_item = first + jnp.arange(chunk) < end
            # entries past the kind's end (masked) are given the last particle, so the owners
            # of a chunk stay sorted
            own = jnp.where(ok_item, jax.lax.dynamic_slice(owner, (first,), (chunk,)), p - 1)
            b = jax.lax.dynamic_slice(blk, (first,), (chunk,))
            ok = valid[b] & ok_item[:, None]
            if polar:
                dist2, reduce = kernel(jax.tree.map(lambda a: a[own][:, None], px),
                                       jax.tree.map(lambda a: a[b], blocks["polar"]))
            else:
                dist2, reduce = kernel([xi[own][:, None] for xi in xs], [pc[b] for pc in pts])
            # softmax within each (particle, block) row first, then across a particle's rows:
            # the (chunk, block) work does not wait for a reduction over particles
            logits = jnp.where(ok, -dist2 / sig2[own][:, None], -jnp.inf)
            row_m = jnp.max(logits, axis=-1)
            e = jnp.exp(logits - jnp.where(jnp.isfinite(row_m), row_m, 0.0)[:, None])
            row_s = jnp.sum(e, axis=-1)
            row_v = jnp.stack(reduce(e, row_s), axis=-1)
            new_m = jnp.maximum(m, jax.ops.segment_max(row_m, own, p, indices_are_sorted=True))
            safe_m = jnp.where(jnp.isfinite(new_m), new_m, 0.0)
            row_w = jnp.exp(jnp.where(jnp.isfinite(row_m), row_m - safe_m[own], -jnp.inf))
            corr = jnp.exp(jnp.where(jnp.isfinite(m), m - safe_m, -jnp.inf))
            s = s * corr + jax.ops.segment_sum(row_s * row_w, own, p, indices_are_sorted=True)
            v = v * corr[:, None] + jax.ops.segment_sum(row_v * row_w[:, None], own, p,
                                                        indices_are_sorted=True)
            # the block of the nearest vote seen so far, per particle (squared distances)
            item_min = jnp.min(jnp.where(ok, dist2, jnp.inf), axis=-1)
            cmin = jax.ops.segment_min(item_min, own, p, indices_are_sorted=True)
            cand = jnp.where(ok_item & (item_min <= cmin[own]), b, -1)
            carg = jax.ops.segment_max(cand, own, p, indices_are_sorted=True)
            better = cmin < best
            return new_m, s, v, jnp.where(better, cmin, best), jnp.where(better, carg, arg)

        carry = jax.lax.fori_loop(0, (end - start + chunk - 1) // chunk, body, carry)
    _, s, v, _, arg = carry
    g = jnp.where(s[:, None] > 0, v / jnp.where(s > 0, s, 1.0)[:, None], 0.0)
    kinds = jnp.stack([e - s0 for s0, e in zip(starts, ends, strict=True)])
    return g, arg, jnp.stack([n_super, n_pairs]), kinds


@partial(jax.jit, static_argnums=(0, 10, 11, 12))
def _culled_segment(space, x, near, blocks, key, sig, frac, beta_arr, start, cutoff,
                    length, capacity, chunk):
    """`length` Langevin steps from step `start` with the culled field (all particles).

    Steps past the schedule's end (the last segment's tail) are skipped by a `jax.lax.cond`, not
    computed and discarded: on the 3D defaults (60 steps, segments of 16) computing the 4 tail
    steps took the run from 2.29 to 2.46 s.
    """
    p, dim = x.shape
    ids = jnp.arange(p)
    n_steps = sig.shape[0]

    def live(carry, t):
        x, near = carry
        s = jnp.full((p,), sig[t])
        f = jnp.full((p,), frac[t])
        b = jnp.full((p,), beta_arr[t])
        eps = _noise(key, jnp.full((p,), t), ids, dim)
        found = []

        def field_fn(xx, ss):
            g, new_near, hits, kinds = _culled_field(space, xx, near, blocks, ss, cutoff,
                                                     capacity, chunk)
            found.append((new_near, hits, kinds))
            return g

        new, _ = _step(space, field_fn, x, eps, s, f, b)
        new_near, hits, kinds = found[0]
        return (new, new_near), (new, hits, kinds)

    def past_end(carry, t):
        return carry, (carry[0], jnp.zeros(2, jnp.int32), jnp.zeros(_n_kinds(space), jnp.int32))

    def body(carry, j):
        t = start + j
        return jax.lax.cond(t < n_steps, live, past_end, carry, jnp.minimum(t, n_steps - 1))

    (x, near), (traj, hits, kinds) = jax.lax.scan(body, (x, near), jnp.arange(length))
    return x, near, traj, hits, kinds


#: Blocks per superblock (`vote_blocks`' ``group``): the fast engine finds the superblocks that
#: can matter first and tests only their blocks (see `_culled_field`).
GROUP = 8

#: Starting capacities, as shares of the particle x superblock and particle x block pairs: what
#: the 26 letters of DejaVu Sans (2D) and the library table (3D) needed at the defaults, with
#: room (2D: at most 17% and 7% were found; 3D: 58% and 28%); a run that needs more grows them.
_START_SHARE = {2: (0.25, 0.1), 3: (0.7, 0.35)}

#: The largest capacities a fast run has needed, per (space, particles, blocks, block size,
#: chunk); see `_fast_run`.
_CAPACITY = {}


def _round_capacity(n, chunk):
    """A whole number of chunks, a power of two of them, holding at least n pairs."""
    return chunk * (1 << max(0, math.ceil(math.log2(max(1.0, n / chunk)))))


def _round_super(n):
    """Room for n superblock pairs: a multiple of 256 (their listing costs by the slot)."""
    return 256 * max(1, math.ceil(n / 256))


@partial(jax.jit, static_argnums=3)
def _nearest_box(x, lo, hi, antipodal):
    """Each point's nearest box, or its antipode's, shape (p,) int32 (x (p, d), boxes (m, d))."""
    boxes = [a[None] for a in lo.T], [a[None] for a in hi.T]  # (1, m) per coordinate
    gap2 = _box_gap2([a[:, None] for a in x.T], *boxes)
    if antipodal:
        gap2 = jnp.minimum(gap2, _box_gap2([-a[:, None] for a in x.T], *boxes))
    return jnp.argmin(gap2, axis=1).astype(jnp.int32)


def _fast_run(space, votes, x, sig, frac, beta, key, record_every, segment, block, chunk,
              cutoff, pad_to=None):
    n_steps = len(sig)
    p, dim = x.shape
    blocks = vote_blocks(votes, block, GROUP)
    if pad_to is not None and blocks["group"] == GROUP:
        blocks = _pad_blocks(blocks, *pad_to)
    bsize = blocks["points"].shape[1]
    n_blocks, group = len(blocks["lo"]), blocks["group"]
    # the start points' nearest blocks, by the Euclidean gap from x or -x to the blocks' boxes
    # (any block gives a valid first radius; the dynamics keep the nearest one up to date)
    lo, hi = blocks["lo"], blocks["hi"]
    near = _nearest_box(jnp.asarray(x, jnp.float32), lo, hi, _antipodal(space))
    # component-major copies for the engine (see `_box_gap2`), with the superblocks' boxes
    blocks_j = {"pts": jnp.asarray(np.moveaxis(blocks["points"], -1, 0)),
                "lo": jnp.asarray(lo.T), "hi": jnp.asarray(hi.T),
                "slo": jnp.asarray(lo.reshape(-1, group, dim).min(axis=1).T),
                "shi": jnp.asarray(hi.reshape(-1, group, dim).max(axis=1).T),
                "valid": jnp.asarray(blocks["valid"])}
    if _has_polar(space):
        blocks_j["polar"] = space.polar_parts(list(blocks_j["pts"]))
    sig_j, frac_j, beta_j = jnp.asarray(sig), jnp.asarray(frac), jnp.asarray(beta)
    share_super, share_pairs = _START_SHARE.get(dim) or max(_START_SHARE.values())
    capacity = (_round_super(share_super * p * (n_blocks // group)),
                _round_capacity(share_pairs * p * n_blocks, chunk))
    # Capacities are static (each new one compiles the segment again, ~4 s on 2 CPU cores), so a
    # capacity grown by an earlier call is reused: the result does not depend on it (unused
    # chunks are skipped), only the number of compilations and redone segments does.
    memo_key = (space, p, n_blocks, bsize, chunk)
    capacity = tuple(max(a, b) for a, b in zip(capacity, _CAPACITY.get(memo_key, capacity),
                                               strict=True))
    stats = {"engine": "fast", "block": bsize, "group": group, "redone_segments": 0,
             "pair_steps": 0}
    xs, nears, trajs = jnp.asarray(x, jnp.float32), near, []
    kind_steps = np.zeros(_n_kinds(space), np.int64)
    t = 0
    while t < n_steps:
        length = min(segment, n_steps - t)
        out = _culled_segment(space, xs, nears, blocks_j, key, sig_j, frac_j, beta_j,
                              jnp.int32(t), float(cutoff), segment, capacity, chunk)
        hits = np.asarray(out[3])[:length]
        busiest = hits.max(axis=0)
        if (busiest > np.asarray(capacity)).any():
            # redo the segment with room for its busiest step (and some margin)
            capacity = (max(capacity[0], _round_super(1.25 * busiest[0])),
                        max(capacity[1], _round_capacity(1.25 * busiest[1], chunk)))
            stats["redone_segments"] += 1
            continue
        xs, nears = out[0], out[1]
        trajs.append(np.asarray(out[2])[:length])
        kinds = np.asarray(out[4])[:length]
        stats["pair_steps"] += int(kinds.sum()) * bsize
        kind_steps += kinds.sum(axis=0) * bsize
        t += length
    _CAPACITY[memo_key] = capacity
    stats["capacity"] = list(capacity)
    stats["pairs_per_step"] = stats["pair_steps"] / n_steps
    # (straight kernel, premetric or one of its terms) for the reflection space, (premetric,)
    # otherwise; by term: (straight, outside term, through term, both) on the reflection space
    per_step = [float(k) / n_steps for k in kind_steps]
    stats["pairs_per_step_by_term"] = per_step
    stats["pairs_per_step_by_kind"] = per_step[:1] + ([sum(per_step[1:])] if len(per_step) > 1
                                                       else [])
    traj_all = np.concatenate(trajs)
    traj = traj_all[record_every - 1 :: record_every] if record_every else None
    return LangevinResult(np.asarray(xs), traj, stats)
