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
field over the votes that can matter: since d(x, y) >= min(|x - y|, |x + y|) (see
`symlib.space`), every vote within premetric distance r of x lies within Euclidean distance r of
x or of -x. We take r = `cutoff` * sigma (cutoff = 4: a dropped vote has a weight below e^-16 of
the nearest vote's) and keep Verlet neighbour lists: a k-d tree query around x and -x with
radius r + skin, rebuilt every few steps; a chunk of steps is recomputed with fresh lists if any
particle moved more than the skin, so the truncation is the only approximation.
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


def _block_field(space, x, votes, owner, nbr, sigma):
    """The field over neighbour lists cut into fixed-width blocks.

    Row r of ``nbr`` (rows, width), padded with -1, holds votes of particle ``owner[r]``; a
    particle's list may span several rows. The softmax is shifted by each particle's largest logit
    (a segment max over its rows), so it stays exact however far the nearest vote is.
    """
    g = x.shape[0]
    ok = nbr >= 0
    y = votes[jnp.where(ok, nbr, 0)]
    dist, grad = space.geodesic_and_grad(x[owner][:, None, :], y)
    gn2 = jnp.sum(grad * grad, axis=-1)
    safe = gn2 > 1e-12
    scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)
    logits = jnp.where(ok, -(dist * dist) / (sigma * sigma)[owner][:, None], -jnp.inf)
    top = jax.ops.segment_max(jnp.max(logits, axis=-1), owner, num_segments=g)
    top = jnp.where(jnp.isfinite(top), top, 0.0)
    e = jnp.exp(logits - top[owner][:, None])
    total = jax.ops.segment_sum(jnp.sum(e, axis=-1), owner, num_segments=g)
    vec = -jax.ops.segment_sum(jnp.einsum("rn,rnd->rd", e * scale, grad), owner, num_segments=g)
    return jnp.where(total[:, None] > 0, vec / jnp.where(total > 0, total, 1.0)[:, None], 0.0)


@partial(jax.jit, static_argnums=(0, 11))
def _fast_chunk(space, x, ids, start, votes, owner, nbr, key, sig, frac, beta_arr, length):
    """`length` steps of a batch of particles, each from its own step index `start`."""
    x0 = x
    n_steps = sig.shape[0]
    dim = x.shape[1]

    def body(x, j):
        t = start + j
        live = t < n_steps
        tc = jnp.minimum(t, n_steps - 1)
        s, f, b = sig[tc], jnp.where(live, frac[tc], 0.0), jnp.where(live, beta_arr[tc], 0.0)
        eps = _noise(key, tc, ids, dim)
        new, noisy = _step(
            space,
            lambda xx, ss: _block_field(space, xx, votes, owner, nbr, ss),
            x, eps, s, f, b,
        )
        # How far the field-evaluation point is from the list centre, up to the antipodal
        # identification (a particle that crossed the seam sits near -x0, which the list covers).
        moved = jnp.minimum(
            jnp.linalg.norm(noisy - x0, axis=-1), jnp.linalg.norm(noisy + x0, axis=-1)
        )
        return new, (new, moved)

    _, (traj, disp) = jax.lax.scan(body, x, jnp.arange(length))
    return traj, disp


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
    chunk=6,
    rows=128,
    width=512,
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
    chunk : int
        Fast engine: steps between neighbour-list rebuilds.
    rows, width : int
        Fast engine: neighbour lists are cut into blocks of `width` votes and packed `rows` blocks
        per batch, so the step function has one shape (it compiles once) and padding wastes
        little work.
    cutoff : float
        Fast engine: neighbour radius in units of sigma.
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
    _positive_int(chunk, "chunk")
    _positive_int(rows, "rows")
    _positive_int(width, "width")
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
    return _fast_run(space, votes_np, np.asarray(x), sig, frac, beta, key, record_every, chunk,
                     rows, width, cutoff)


def _candidates(space, votes, vsq, x, sigma, skin, cutoff):
    """The votes each particle's field needs for a chunk of steps, as sorted (row, col) pairs.

    For particle i at x_i, a vote matters while d^2 <= d_min^2 + (cutoff sigma_i)^2, with d_min
    the premetric distance to its nearest vote. D, the premetric distance to the vote that is
    Euclidean-nearest to x_i or -x_i, bounds d_min from above; during the chunk the particle moves
    by at most `skin` (checked by the caller), which raises d_min by at most as much; and since
    d(x, y) >= min(|x - y|, |x + y|), every such vote has min(|x_i - y|, |x_i + y|) <= radius_i
    with radius_i = sqrt((D + skin)^2 + (cutoff sigma_i)^2) + skin.

    The Euclidean distances to x and -x at once are min(|x - y|, |x + y|)^2 = |x|^2 + |y|^2 -
    2 |x . y|: one matrix product per group of particles, so the search costs a few dense passes
    over p x n numbers, with no tree and no sort. Float32 rounding of that expansion is covered by
    a margin of 1e-5 on the squared radius (distances are O(1) in normalized units).

    Returns
    -------
    rows, cols : int arrays
        Particle index (non-decreasing) and vote index of every candidate pair.
    """
    p, n = len(x), len(votes)
    group = max(1, (1 << 23) // max(n, 1))
    xsq = np.einsum("ij,ij->i", x, x)
    rows, cols = [], []
    for a in range(0, p, group):
        b = min(p, a + group)
        e2 = xsq[a:b, None] + vsq[None, :] - 2.0 * np.abs(x[a:b] @ votes.T)
        nearest = np.argmin(e2, axis=1)
        big_d = np.asarray(space.geodesic(x[a:b], votes[nearest]), np.float64)
        radius = np.sqrt((big_d + skin[a:b]) ** 2 + (cutoff * sigma[a:b]) ** 2) + skin[a:b]
        r_idx, c_idx = np.nonzero(e2 <= (radius * radius + 1e-5)[:, None])
        rows.append(r_idx + a)
        cols.append(c_idx)
    return np.concatenate(rows), np.concatenate(cols).astype(np.int32)


def _pack(counts, rows, width):
    """Batches of particles whose lists, cut into blocks of `width`, fill at most `rows` blocks.

    Largest lists first, so that a batch holds particles of similar list length.
    """
    blocks = np.maximum(1, -(-counts // width))
    order = np.argsort(-blocks, kind="stable")
    batches, current, used = [], [], 0
    for i in order:
        if current and used + blocks[i] > rows:
            batches.append(current)
            current, used = [], 0
        current.append(int(i))
        used += int(blocks[i])
    if current:
        batches.append(current)
    return batches, blocks


def _block_tables(batches, blocks, rows, cols, counts, batch_rows, width):
    """The (owner, nbr) tables of every batch: row r of a batch holds `width` votes of its slot.

    Built with array operations: each particle gets a contiguous run of blocks in its batch and
    its j-th vote goes to block j // width, column j % width of that run. Unused cells hold -1
    and unused rows belong to slot 0 (they add nothing to any sum).
    """
    p = len(counts)
    batch_of = np.empty(p, np.int64)
    slot_of = np.empty(p, np.int64)
    first_block = np.empty(p, np.int64)
    for bi, members in enumerate(batches):
        members = np.asarray(members)
        batch_of[members] = bi
        slot_of[members] = np.arange(len(members))
        first_block[members] = np.cumsum(blocks[members]) - blocks[members]
    owner = np.zeros((len(batches), batch_rows), np.int32)
    nbr = np.full((len(batches), batch_rows, width), -1, np.int32)
    for bi, members in enumerate(batches):
        members = np.asarray(members)
        owner[bi, : blocks[members].sum()] = np.repeat(np.arange(len(members)), blocks[members])
    start = np.cumsum(counts) - counts
    pos = np.arange(len(rows)) - start[rows]
    nbr[batch_of[rows], first_block[rows] + pos // width, pos % width] = cols
    return owner, nbr, slot_of


def _fast_run(space, votes, x, sig, frac, beta, key, record_every, chunk, rows, width, cutoff):
    vsq = np.einsum("ij,ij->i", votes, votes)
    votes_j = jnp.asarray(votes)
    sig_j, frac_j, beta_j = jnp.asarray(sig), jnp.asarray(frac), jnp.asarray(beta)
    n_steps = len(sig)
    p, dim = x.shape
    x = np.array(x, np.float32)
    step = np.zeros(p, np.int64)
    skin = sig[0] * np.ones(p)
    n_rec = n_steps // record_every if record_every else 0
    traj = np.zeros((n_rec, p, dim), np.float32) if record_every else None
    stats = {"engine": "fast", "rebuilds": 0, "batches": 0, "pair_steps": 0, "wasted_steps": 0,
             "list_max": 0}
    while (step < n_steps).any():
        live = np.flatnonzero(step < n_steps)
        r_idx, c_idx = _candidates(space, votes, vsq, x[live], sig[step[live]], skin[live], cutoff)
        counts = np.bincount(r_idx, minlength=len(live))
        stats["rebuilds"] += 1
        stats["list_max"] = max(stats["list_max"], int(counts.max(initial=0)))
        batch_rows = max(rows, int(-(-counts.max(initial=1) // width)))
        batches, blocks = _pack(counts, batch_rows, width)
        owner, nbr, _ = _block_tables(batches, blocks, r_idx, c_idx, counts, batch_rows, width)
        for bi, members in enumerate(batches):
            stats["batches"] += 1
            # One shape for every batch: `batch_rows` particle slots; unused slots repeat the
            # last member.
            slots = np.concatenate([members, np.full(batch_rows - len(members), members[-1])])
            ids = live[slots]
            traj_g, disp_g = _fast_chunk(
                space,
                jnp.asarray(x[ids]),
                jnp.asarray(ids),
                jnp.asarray(step[ids]),
                votes_j,
                jnp.asarray(owner[bi]),
                jnp.asarray(nbr[bi]),
                key,
                sig_j,
                frac_j,
                beta_j,
                chunk,
            )
            traj_g, disp_g = np.asarray(traj_g), np.asarray(disp_g)
            for slot, m in enumerate(members):
                i = live[m]
                length = min(chunk, n_steps - step[i])
                # Steps are exact up to the first one whose evaluation point left the list's reach.
                bad = np.flatnonzero(disp_g[:length, slot] > skin[i])
                good = int(bad[0]) if bad.size else length
                stats["pair_steps"] += int(counts[m]) * length
                stats["wasted_steps"] += length - good
                if good < length:
                    # Widen the skin after a miss; if even the first step missed, widen it to
                    # cover that step's move (the noise move depends only on the key, so the
                    # redo is guaranteed to pass).
                    level = sig[step[i]]
                    skin[i] = max(min(skin[i] * 1.5, 2.0 * level), float(disp_g[0, slot]) * 1.01)
                elif disp_g[:length, slot].max(initial=0.0) < 0.5 * skin[i]:
                    skin[i] = max(skin[i] * 0.8, 0.25 * sig[min(step[i] + length, n_steps - 1)])
                if good == 0:
                    continue
                if record_every:
                    for j in range(good):
                        t = step[i] + j + 1
                        if t % record_every == 0:
                            traj[t // record_every - 1, i] = traj_g[j, slot]
                x[i] = traj_g[good - 1, slot]
                step[i] += good
    stats["pairs_per_step"] = stats["pair_steps"] / max(1, n_steps)
    return LangevinResult(x, traj, stats)
