"""Riemannian annealed Langevin dynamics on a transformation space (Sections 3.1, 3.3, Alg. 1).

The field g_sigma and one step are in `symlib.field`; this module holds the annealing schedule
and the runs of Algorithm 1.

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
streaming softmax, so memory stays bounded for 10^6 votes). ``engine="fast"`` (`symlib.engine`)
evaluates the same field over the votes whose weight is at least e^-16 of the nearest vote's,
found anew at every step; the particles of the two agree to float32 precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from symlib.blocks import vote_blocks
from symlib.engine import GROUP, fast_run
from symlib.field import (  # noqa: F401 (the public face)
    CUTOFF,
    _block_size,
    _exact_field,
    _noise,
    _step,
    field,
    langevin_step,
    mean_shift_step,
)
from symlib.validation import check_choice, check_count, check_nonnegative, check_positive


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
        check_count(self.steps_per_level, "steps_per_level", minimum=0)
        check_count(self.n_refine, "n_refine", minimum=0)
        check_positive(self.step_size, "step_size")
        check_nonnegative(self.noise, "noise")
        if self.n_steps == 0:
            raise ValueError("n_steps: the schedule has no steps")
        check_nonnegative(self.vote_decay, "vote_decay")
        check_count(self.min_votes, "min_votes")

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

    Each kind of symmetry has its own per dimension (`symlib.kinds`: ``Reflections.defaults``,
    ``Rotations.defaults``, ``Translations.defaults``).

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
        n_levels = self.n_levels if n_levels is None else check_count(n_levels, "n_levels")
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
    capacity=None,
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
    capacity : (int, int), optional
        Fast engine: start capacities of its pair lists (`symlib.engine.fast_run`), e.g.
        ``stats["capacity"]`` of an earlier run; they never change the result.

    Returns
    -------
    LangevinResult
    """
    check_choice(engine, "engine", ("fast", "exact"))
    if record_every is not None:
        check_count(record_every, "record_every")
    check_count(segment, "segment")
    check_count(vote_block, "vote_block")
    check_count(chunk, "chunk")
    votes_np = np.asarray(votes, np.float32)
    x = jnp.asarray(init, jnp.float32)
    sig, frac, beta = schedule.per_step()
    counts = schedule.level_votes(len(votes_np))
    if counts[0] < len(votes_np):
        return _levels_run(space, votes_np, x, schedule, counts, key, engine, record_every,
                           segment, vote_block, chunk, cutoff, block, capacity)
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
    return LangevinResult(*fast_run(space, votes_np, np.asarray(x), sig, frac, beta, key,
                                    record_every, segment, vote_block, chunk, cutoff,
                                    capacity=capacity))


def _levels_run(space, votes, x, schedule, counts, key, engine, record_every, segment, block,
                chunk, cutoff, exact_block, capacity):
    """Annealed Langevin with level i walking on the first ``counts[i]`` votes.

    Each level (the refinement with the last) is one run of its engine; its noise is keyed by
    ``fold_in(key, level)`` and the step within the level, for both engines alike. The fast
    engine pads every level's blocks to the shape of all the votes' blocks (`pad_blocks`), so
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
            run = LangevinResult(*fast_run(
                space, level_votes, np.asarray(x), *sub, level_key, 1 if record_every else None,
                segment, block, chunk, cutoff, pad_to=(len(full["valid"]), full["valid"].shape[1]),
                capacity=capacity))
            if full["group"] == GROUP:  # every level padded to one shape: one program
                capacity = run.stats["capacity"]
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
