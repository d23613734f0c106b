"""The detector: one pipeline for reflections, rotations and translations (paper Algorithm 1).

`detect` runs, on the shape normalized into [-1, 1]^d (paper Section 4.5):

1. votes: random point pairs, each embedded as the transformation that swaps or moves them
   (a plane on `symlib.space.ReflectionSpace`; a rotation or a translation on the spaces of
   `symlib.motions`);
2. annealed Riemannian Langevin dynamics of `n_particles` particles, initialized at a random subset
   of the votes, over decreasing noise levels ending at `kernel_size` (`symlib.langevin`);
3. DBSCAN on the premetric to extract the modes (`symlib.extract`, `symlib.motion_support`);
4. verification on the shape: each mode is refined on the shape (an ICP-like refit to the points
   it maps onto each other: in 3D it moves each mirror image onto the surface's tangent plane at
   its partner, in 2D it swaps the pairs), its support is the share of the points whose image
   lands within `eps` of the shape, and its strength the share of its largest connected
   supported region (a letter's counter linked to its outline, `symlib.regions.region_graph`);
   a noisy 2D outline is measured smoothed (`symlib.smoothing`). Reflections are kept when
   that region holds more than chance leaves, on the whole shape or on the separate part it
   lies in (`symlib.support`, `symlib.chance`); in 2D a plane that
   fewer than 3% of the particles reached (its mode's mass, `Symmetry.mass`) has that margin
   scaled by their share over 3% (`symlib.support.MASS_FULL`); motions are kept when their
   region holds `min_support` of the shape (`symlib.motion_support`);
5. the symmetries are ranked by score and mapped back to input coordinates.

What differs between the kinds (defaults, settings, space, votes, verification) is in
`symlib.kinds`; this module does the rest once. Why rank reflections by verified support and not
by vote density: the embedding's volume element grows like (k + |l|)^(d-1), which favours planes
near the origin, and large flat regions vote densely for the planes perpendicular to them. The
density at each mode is kept as `Symmetry.density`.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import jax
import numpy as np

from symlib.kinds import KINDS, OPTIONS, Reflections
from symlib.langevin import annealed_langevin
from symlib.shapes import normalize
from symlib.symmetry import Detection
from symlib.tolerance import default_eps
from symlib.validation import (
    check_choice,
    check_count,
    check_points,
    check_positive,
    check_seed,
    check_share,
)

ENGINES = ("fast", "exact")


def make_schedule(dim, kernel_size=None, n_steps=None, step_size=None, noise=None, n_levels=None):
    """The reflection detector's default annealing schedule in dimension `dim`, with overrides.

    Parameters
    ----------
    dim : int
    kernel_size, n_steps, step_size, noise, n_levels : optional
        As in `symlib.langevin.DetectorDefaults.schedule`.

    Returns
    -------
    Schedule
    """
    return Reflections.defaults[dim].schedule(kernel_size, n_steps, step_size, noise, n_levels)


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
    oriented=None,
    max_center=None,
    close_group=None,
    record_every=None,
):
    """Detect the symmetries of one kind in a 2D or 3D point set (paper Algorithm 1).

    Parameters
    ----------
    points : array, shape (n, d)
        d = 2 (a sampled contour) or d = 3 (a sampled surface), any position, scale, orientation.
    kind : {"reflection", "rotation", "translation"}
        Symmetry type; each runs this pipeline on its own transformation space
        (`symlib.kinds`). A setting of another kind (below) must be left unset.
    kernel_size : float, optional
        Final noise level sigma_L, normalized units (default per kind and dimension, in
        `symlib.kinds`: for reflections 0.025 in 2D and 0.08 in 3D, as the paper).
    k : float, optional
        The space's radius, normalized units: the invalid ball of reflections (default 0.3 in 2D,
        0.5 in 3D, as the paper), the near-identity radius of rotations (0.25: angles below
        14.4 degrees cast no vote) and translations (0.1: shorter displacements cast none).
    n_steps : int, optional
        Total Langevin steps (default: the kind's schedule).
    n_particles : int
        Langevin particles (paper: 200).
    n_pairs : int
        Point pairs sampled as votes (paper: 50,000).
    engine : {"fast", "exact"}
        Field computation (`symlib.langevin`); both compute the same field.
    seed : int
        Seeds the pair sampling, the initialization and the Langevin noise.
    eps : float, optional
        Support tolerance, normalized units (default `symlib.tolerance.default_eps`).
    min_support : float, optional
        The paper's significance threshold tau: drop symmetries whose largest connected
        supported region R (`Symmetry.strength` = |R| / n; `Symmetry.support` counts every
        supported point) holds less than this share of the shape. Reflections, by default
        (None): every plane whose region holds more than chance leaves is kept, at least
        c + `significance` (1 - c), with c the region that random point pairs' planes reach on
        the same points (`symlib.chance.chance_support`, kept in ``params["chance_support"]``),
        so that a symmetry of a small part passes where chance reaches less. A shape made of
        separate parts (`symlib.regions.shape_parts`: letters side by side, boxes posed apart)
        also has each part's plane judged against chance on that part
        (`symlib.support.verify_planes`; ``params["part_shares"]``, ``params["part_chances"]``).
        In 2D the margin beyond chance is also weighed by the mode's mass: a plane that a share
        m of the particles reached, m below `symlib.support.MASS_FULL` (3%), must hold
        m / 3% of the margin (`Symmetry.mass`; 3D records the mass and weighs nothing); on a part
        holding a share s of the points, which casts about s^2 of the votes, 3% s^2 of the
        particles count in full.
        Rotations and translations: 0.1 by default.
    record_every : int, optional
        Record the particles every this many steps into `Detection.trajectory`.
    local_pairs : float, optional
        Reflections: the share of the pairs drawn within neighbourhoods (the second point among
        the 10% of the points nearest to the first), in [0, 1] (default
        `symlib.kinds.Reflections.local_pairs`: 0 in 2D, 0.5 in 3D; the paper draws every pair
        uniformly). A part holding a share s of the points gets about s of the local votes but
        s^2 of the uniform ones, so its own symmetry can gather particles.
    step_size, noise : float, optional
        Reflections: step fraction and temperature of the Langevin update (`symlib.langevin`).
    n_levels : int, optional
        Reflections: noise levels of the annealing.
    significance : float, optional
        Reflections: the share of what chance leaves that a region must hold beyond it, in
        [0, 1) (default `symlib.support.SIGNIFICANCE`, 0.1); lower it to see weaker partial
        symmetries, such as a tower's planes on a castle wall.
    normals : array, shape (n, d), optional
        Point normals (e.g. from `symlib.mesh_points`). Reflections use them only with
        `normal_angle`; rotations vote with them (default: PCA estimates from 10 neighbours,
        unoriented).
    normal_angle : float, optional
        Reflections, with normals: reject pairs whose normals are not mirror images within this
        angle (degrees) under the pair's plane, as Mitra et al. 2006 do.
    oriented : bool, optional
        Rotations: whether `normals` are consistently oriented (default: True when given, False
        when estimated); unoriented normals vote twice per pair.
    max_center : float, optional
        Rotations: votes with a centre or axis farther than this from the centre of mass are
        dropped, normalized units (default 1.5).
    close_group : bool, optional
        Rotations and translations: also verify the powers, roots and products of every
        verified motion (R^2, R^3, ...; 2t, 3t, ...; default True).

    Returns
    -------
    Detection
        ``symmetries`` strongest first, in input coordinates (planes for reflections; `center`,
        `angle`, `axis` for rotations; `vector` for translations); ``votes``, ``particles`` and
        ``trajectory`` in normalized units; ``params`` with every setting and timings.
    """
    kind = KINDS[check_choice(kind, "kind", tuple(KINDS))]
    options = dict(local_pairs=local_pairs, step_size=step_size, noise=noise, n_levels=n_levels,
                   significance=significance, normals=normals, normal_angle=normal_angle,
                   oriented=oriented, max_center=max_center, close_group=close_group)
    for name in OPTIONS:
        if options[name] is not None and name not in kind.options:
            raise ValueError(f"{name}: not a setting of kind={kind.name!r} (its settings: "
                             f"{', '.join(kind.options)})")
    points = check_points(points, "points", min_points=3)
    dim = points.shape[1]
    settings = dict(
        kind=kind.name, dim=dim,
        kernel_size=(kind.defaults[dim].kernel_size if kernel_size is None
                     else check_positive(kernel_size, "kernel_size")),
        k=kind.defaults[dim].k if k is None else check_positive(k, "k"),
        n_particles=check_count(n_particles, "n_particles"),
        n_pairs=check_count(n_pairs, "n_pairs"),
        engine=check_choice(engine, "engine", ENGINES),
        seed=check_seed(seed),
        min_support=(kind.min_support if min_support is None
                     else check_share(min_support, "min_support")),
    )
    if n_steps is not None:
        check_count(n_steps, "n_steps")
    if eps is not None:
        eps = check_positive(eps, "eps")
    if record_every is not None:
        check_count(record_every, "record_every")
    opts = kind.check(points, options)
    schedule = kind.schedule(dim, settings["kernel_size"], n_steps, opts)
    return _run(kind, points, settings, opts, schedule, eps, record_every)


def _run(kind, points, settings, opts, schedule, eps, record_every):
    """The pipeline on checked settings: votes, Langevin, extraction and verification."""
    timings = {}
    t0 = time.perf_counter()
    normalized, normalization = normalize(points)
    space = kind.space(settings["dim"], settings["k"], opts)
    seed = settings["seed"]
    votes, _ = kind.votes(space, normalized, settings["n_pairs"], seed, opts)
    params = dict(settings, sigmas=list(schedule.sigmas),
                  steps_per_level=schedule.steps_per_level, n_refine=schedule.n_refine,
                  n_steps=schedule.n_steps, step_size=schedule.step_size, noise=schedule.noise,
                  n_votes=len(votes))
    if len(votes) == 0:
        timings["votes"] = time.perf_counter() - t0
        params.update(kind.params(opts), eps=eps, n_modes=0, timings=timings)
        return Detection(symmetries=(), points=points, votes=votes, params=params,
                         normalization=normalization)
    rng = np.random.default_rng(seed)
    init = votes[rng.choice(len(votes), size=settings["n_particles"],
                            replace=len(votes) < settings["n_particles"])]
    eps = default_eps(normalized) if eps is None else eps
    timings["votes"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # what verification needs of the shape alone is computed in a thread while the particles
    # walk: on two cores, where the engine's two particle groups keep both busy, this is about
    # as fast as computing it after them (2D glyph: 1.02-1.07 s against 1.04-1.09 s); with more
    # cores it runs beside them
    with ThreadPoolExecutor(max_workers=1) as pool:
        prepared = pool.submit(_timed, kind.prepare, normalized, eps)
        run = annealed_langevin(space, votes, init, schedule, jax.random.PRNGKey(seed),
                                engine=settings["engine"], record_every=record_every)
        timings["langevin"] = time.perf_counter() - t0
        prepared, timings["prepare"] = prepared.result()

    t0 = time.perf_counter()
    symmetries, n_modes, found = kind.verify(space, (normalized, normalization), run.particles,
                                             votes, schedule.sigmas[-1], eps,
                                             settings["min_support"], opts, prepared)
    timings["extract"] = time.perf_counter() - t0
    params.update(kind.params(opts), eps=float(eps), **found, n_modes=n_modes, timings=timings,
                  engine_stats=run.stats)
    return Detection(symmetries=tuple(symmetries), points=points, votes=votes,
                     particles=run.particles, trajectory=run.trajectory, params=params,
                     normalization=normalization)


def _timed(function, *args):
    """``(function(*args), seconds it took)``."""
    t0 = time.perf_counter()
    return function(*args), time.perf_counter() - t0
