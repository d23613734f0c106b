"""`symlib.detect`: reflective symmetries of a 2D or 3D point set (paper Section 3, Algorithm 1).

The pipeline, on the shape normalized into [-1, 1]^d (paper Section 4.5):

1. votes: random point pairs, each embedded as the plane that swaps them (`ReflectionSpace`);
   in 3D half of the pairs are local (`LOCAL_PAIRS`), so that parts get votes of their own;
2. annealed Riemannian Langevin dynamics of `n_particles` particles, initialized at a random subset
   of the votes, over decreasing noise levels ending at `kernel_size` (`symlib.langevin`);
3. DBSCAN on the premetric to extract the modes (`symlib.extract`);
4. verification on the shape (`symlib.support.verify_planes`, shared with the Mitra baselines):
   each mode's plane is refined on the shape (an ICP-like refit to its mirror pairs), scored by
   mirror support, the share of the points whose reflection lands within `eps` of the shape, and
   by the largest connected region of those points; planes whose region holds less than
   `min_support` of what chance leaves (`symlib.support.chance_support`: the share that random
   planes reach at the same `eps`) are dropped, and a plane within 5 degrees and 0.05 of a
   stronger one is its duplicate;
5. the planes are ranked by verified support and mapped back to input coordinates.

Why rank by verified support and not by vote density: the embedding's volume element grows like
(k + |l|)^(d-1), which favours planes near the origin, and large flat regions vote densely for the
planes perpendicular to them. The density at each mode is kept as `Symmetry.density`.
"""

from __future__ import annotations

import math
import sys
import time
import types

import jax
import numpy as np

from symlib.extract import extract_modes, vote_density
from symlib.langevin import DetectorDefaults, _positive_int, annealed_langevin
from symlib.shapes import normalize, validate_points
from symlib.space import ReflectionSpace, check_share
from symlib.support import SIGNIFICANCE, chance_support, default_eps, verify_planes
from symlib.symmetry import Detection

#: Per-dimension defaults (paper appendix B, "Experiment Details", except where noted): kernel
#: size 0.025 / 0.08 and k = 0.3 / 0.5 as the paper; the schedule is ours (`symlib.langevin`).
Defaults = DetectorDefaults

DEFAULTS = {
    2: Defaults(kernel_size=0.025, k=0.3),
    # One level in 3D: at 1.5 x 0.08 nearly every vote is a neighbour, and that level cost three
    # quarters of a 3D run (7.9M pair evaluations per step on the library box).
    3: Defaults(kernel_size=0.08, k=0.5, n_levels=1, steps_per_level=40),
}

#: Share of the votes drawn from local pairs, per dimension (`ReflectionSpace.pair_votes`; ours,
#: the paper draws every pair uniformly). It gives the symmetries of parts their votes.
LOCAL_PAIRS = {2: 0.0, 3: 0.5}

KINDS = ("reflection", "rotation", "translation")
ENGINES = ("fast", "exact")


def _positive(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {type(value).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
    return float(value)


def make_schedule(dim, kernel_size=None, n_steps=None, step_size=None, noise=None, n_levels=None):
    """`DetectorDefaults.schedule` of the reflection defaults for dimension `dim`.

    Parameters
    ----------
    dim : int
    kernel_size, n_steps, step_size, noise, n_levels : optional
        As in `symlib.langevin.DetectorDefaults.schedule`.

    Returns
    -------
    Schedule
    """
    return DEFAULTS[dim].schedule(kernel_size, n_steps, step_size, noise, n_levels)


def _normal_consistent(pairs, normals, votes, space, max_angle):
    """Keep pairs whose normals are mirror images under the pair's plane (Mitra et al. 2006)."""
    plane_n = np.asarray(space.to_plane(votes)[0], np.float64)
    a = normals[pairs[:, 0]]
    b = normals[pairs[:, 1]]
    mirrored = a - 2.0 * np.sum(a * plane_n, axis=1, keepdims=True) * plane_n
    # Normals of sampled surfaces are often unoriented: accept the mirror image up to sign.
    return np.abs(np.sum(mirrored * b, axis=1)) >= math.cos(math.radians(max_angle))


def detect(
    points,
    *,
    kind="reflection",
    kernel_size=None,
    k=None,
    n_steps=None,
    n_particles=200,
    n_pairs=50_000,
    local_pairs=None,
    engine="fast",
    seed=0,
    step_size=None,
    noise=None,
    n_levels=None,
    eps=None,
    min_support=None,
    significance=None,
    normals=None,
    normal_angle=None,
    record_every=None,
):
    """Detect reflective symmetries of a point set (paper Algorithm 1 + Section 3.4).

    Parameters
    ----------
    points : array, shape (n, d)
        d = 2 (a sampled contour) or d = 3 (a sampled surface), any position, scale, orientation.
    kind : {"reflection", "rotation", "translation"}
        Symmetry type. Rotations and translations run the same pipeline on their own
        transformation spaces (`symlib.motions.detect_motions`, which documents their defaults);
        the reflection-only settings (`step_size`, `noise`, `n_levels`, `normal_angle`) must then
        be left unset.
    kernel_size : float, optional
        Final noise level sigma_L, normalized units (default 0.025 in 2D, 0.08 in 3D).
    k : float, optional
        Radius of the invalid region, normalized units (default 0.3 in 2D, 0.5 in 3D).
    n_steps : int, optional
        Total Langevin steps (default: the per-dimension schedule in `DEFAULTS`).
    n_particles : int
        Langevin particles (paper: 200).
    n_pairs : int
        Point pairs sampled as votes (paper: 50,000).
    local_pairs : float, optional
        Reflections: the share of those pairs drawn within neighbourhoods (the second point among
        the 10% of the points nearest to the first), in [0, 1] (default `LOCAL_PAIRS`: 0 in 2D,
        0.5 in 3D; the paper draws every pair uniformly). A part holding a share s of the points
        gets about s of the local votes but s^2 of the uniform ones, so its own symmetry can
        gather particles.
    engine : {"fast", "exact"}
        Field computation (`symlib.langevin`); both compute the same field.
    seed : int
        Seeds the pair sampling, the initialization and the Langevin noise.
    step_size, noise : float, optional
        Step fraction and temperature of the Langevin update (see `symlib.langevin`).
    n_levels : int, optional
        Noise levels of the annealing.
    eps : float, optional
        Mirror-support tolerance, normalized units (default `symlib.support.default_eps`).
    min_support : float, optional
        The paper's significance threshold tau: drop reflections whose largest connected
        supported region R (`Symmetry.strength` = |R| / n; `Symmetry.support` counts every
        supported point) holds less than this share of the shape. By default (None) every
        reflection whose region holds more than chance leaves is kept: at least
        c + 0.1 (1 - c), with c the region that random point pairs' planes reach on the same
        points (`symlib.support.chance_support`, kept in ``params["chance_support"]``), so that
        a symmetry of a small part passes where chance reaches less
        (`symlib.support.verify_planes`, which also gives each its `Symmetry.score`).
        Rotations and translations: the `symlib.motions` default (an absolute share).
    significance : float, optional
        Reflections: the share of what chance leaves that a region must hold beyond it, in
        [0, 1) (default `symlib.support.SIGNIFICANCE`, 0.1); lower it to see weaker partial
        symmetries, such as a tower's planes on a castle wall.
    normals : array, shape (n, d), optional
        Point normals (e.g. from `symlib.mesh_points`), used only with `normal_angle`.
    normal_angle : float, optional
        With normals, reject pairs whose normals are not mirror images within this angle
        (degrees) under the pair's plane, as Mitra et al. 2006 do.
    record_every : int, optional
        Record the particles every this many steps into `Detection.trajectory`.

    Returns
    -------
    Detection
        ``symmetries`` strongest first, planes in input coordinates; ``votes``, ``particles`` and
        ``trajectory`` in normalized units; ``params`` with every setting and timings.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if kind != "reflection":
        only = {"step_size": step_size, "noise": noise, "n_levels": n_levels,
                "normal_angle": normal_angle, "significance": significance,
                "local_pairs": local_pairs}
        for name, value in only.items():
            if value is not None:
                raise ValueError(f"{name}: a reflection-only setting, not used for kind={kind!r}")
        # imported here: motions builds on this module's layer (langevin, extract, support)
        from symlib.motions import detect_motions

        return detect_motions(
            points, kind, normals=normals, kernel_size=kernel_size, k=k, n_steps=n_steps,
            n_particles=n_particles, n_pairs=n_pairs, engine=engine, seed=seed, eps=eps,
            record_every=record_every,
            **({} if min_support is None else {"min_support": min_support}),
        )
    points = validate_points(points, "points", min_points=3)
    dim = points.shape[1]
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {ENGINES}, got {engine!r}")
    dflt = DEFAULTS[dim]
    kernel_size = dflt.kernel_size if kernel_size is None else _positive(kernel_size, "kernel_size")
    k = dflt.k if k is None else _positive(k, "k")
    if n_steps is not None:
        _positive_int(n_steps, "n_steps")
    n_particles = _positive_int(n_particles, "n_particles")
    n_pairs = _positive_int(n_pairs, "n_pairs")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an int, got {type(seed).__name__}")
    if step_size is not None:
        _positive(step_size, "step_size")
    if noise is not None and not (math.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: expected a non-negative number, got {noise!r}")
    if eps is not None:
        _positive(eps, "eps")
    if min_support is not None:
        check_share(min_support, "min_support")
    local_pairs = check_share(LOCAL_PAIRS[dim] if local_pairs is None else local_pairs,
                              "local_pairs")
    significance = check_share(SIGNIFICANCE if significance is None else significance,
                               "significance", below_one=True)
    if normal_angle is not None:
        _positive(normal_angle, "normal_angle")
        if normals is None:
            raise ValueError("normals: required when normal_angle is given")
    if normals is not None:
        normals = np.asarray(normals, np.float64)
        if normals.shape != points.shape or not np.all(np.isfinite(normals)):
            raise ValueError(f"normals: expected finite values of shape {points.shape}")
    schedule = make_schedule(dim, kernel_size, n_steps, step_size, noise, n_levels)

    timings = {}
    t0 = time.perf_counter()
    normalized, normalization = normalize(points)
    space = ReflectionSpace(dim, k)
    votes, pairs = space.pair_votes(normalized, n_pairs, int(seed), local_share=local_pairs)
    votes, pairs = np.asarray(votes, np.float32), np.asarray(pairs)
    if normal_angle is not None:
        keep = _normal_consistent(pairs, normals, votes, space, normal_angle)
        if keep.sum() >= 2:
            votes, pairs = votes[keep], pairs[keep]
    rng = np.random.default_rng(seed)
    init = votes[rng.choice(len(votes), size=n_particles, replace=len(votes) < n_particles)]
    timings["votes"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    run = annealed_langevin(
        space,
        votes,
        init,
        schedule,
        jax.random.PRNGKey(seed),
        engine=engine,
        record_every=record_every,
    )
    timings["langevin"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    modes = extract_modes(space, run.particles, votes, schedule.sigmas[-1], density=False)
    eps = default_eps(normalized) if eps is None else eps
    chance = chance_support(normalized, eps)
    centres = np.stack([m.point for m in modes]) if modes else np.zeros((0, dim), np.float32)
    found = verify_planes(
        normalized,
        normalization,
        [(m.normal, m.offset) for m in modes],
        # densities only for the modes that pass verification (one pass over the votes each)
        lambda idx: vote_density(space, centres[idx], votes, schedule.sigmas[-1]),
        eps,
        min_support,
        chance=chance,
        significance=significance,
    )
    timings["extract"] = time.perf_counter() - t0

    params = {
        "kind": kind,
        "dim": dim,
        "kernel_size": kernel_size,
        "k": k,
        "sigmas": list(schedule.sigmas),
        "steps_per_level": schedule.steps_per_level,
        "n_refine": schedule.n_refine,
        "n_steps": schedule.n_steps,
        "step_size": schedule.step_size,
        "noise": schedule.noise,
        "n_particles": n_particles,
        "n_pairs": n_pairs,
        "local_pairs": local_pairs,
        "n_votes": len(votes),
        "engine": engine,
        "seed": int(seed),
        "eps": float(eps),
        "min_support": None if min_support is None else float(min_support),
        "chance_support": chance,
        "significance": significance,
        "normal_angle": normal_angle,
        "n_modes": len(modes),
        "timings": timings,
        "engine_stats": run.stats,
    }
    return Detection(
        symmetries=tuple(found),
        points=points,
        votes=votes,
        particles=run.particles,
        trajectory=run.trajectory,
        params=params,
        normalization=normalization,
    )


class _CallableModule(types.ModuleType):
    """Lets ``symlib.detect(points)`` work even where ``symlib.detect`` names this module.

    Python binds a package's submodule as an attribute of the package when the submodule is
    first imported, so after ``import symlib.detect`` the name ``symlib.detect`` is this module,
    not the function; calling the module calls the function.
    """

    def __call__(self, *args, **kwargs):
        return detect(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
