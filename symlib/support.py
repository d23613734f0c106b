"""Verification of a candidate plane on the shape: its support and its significance.

A reflection T is supported at a point p when T(p) lands within `eps` of some point of the shape
(paper Section 2.1: D(T(R), R) <= eps for the region R). `verify_planes`, shared by every
detector, refits each candidate on the shape (`symlib.refit`), grows its largest connected
supported region (`symlib.regions`), keeps it when that region holds more than chance leaves
(`symlib.chance`) and merges duplicates. Lengths are in the units of `points`.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from symlib.chance import Chance, chance_model
from symlib.planes import plane_gap, plane_gaps
from symlib.refit import PRUNE_STEPS, REFIT_NORMAL_NEIGHBORS, default_refit, refine_planes
from symlib.regions import knn_graph, nearest_within, part_regions, region_graph
from symlib.shapes import estimate_normals
from symlib.smoothing import verification_points
from symlib.symmetry import Symmetry, reflect_many, reflect_points
from symlib.validation import check_choice, check_share


def mirror_support(points, normal, offset, eps, tree=None):
    """Which points the reflection in {x : normal @ x == offset} maps within `eps` of the shape.

    Parameters
    ----------
    points : array, shape (n, d)
    normal : array, shape (d,)
    offset : float
    eps : float
        Tolerance, in the units of `points`.
    tree : scipy.spatial.cKDTree, optional
        A tree built on `points`, reused across calls.

    Returns
    -------
    array of bool, shape (n,)
    """
    points = np.asarray(points, dtype=float)
    tree = cKDTree(points) if tree is None else tree
    dist, _ = nearest_within(tree, reflect_points(points, normal, offset), eps)
    return dist <= eps


#: A value of the paper's absolute threshold tau on M(R) = |R| / n (`verify_planes`'
#: ``min_support``); the detectors apply none by default and judge a region against chance
#: instead (`SIGNIFICANCE`), because on a noisy shape random planes alone reach such shares.
MIN_SUPPORT = 0.4

#: A parallel plane within this offset (normalized units) whose region lies at least this much
#: inside a stronger plane's support is a shifted copy of it (see `verify_planes`).
SHIFTED_OFFSET = 0.25
SHIFTED_OVERLAP = 0.8
#: A plane within this angle (degrees) and offset of a stronger one whose region lies at least
#: this much inside the stronger plane's support is a blurred copy of it (see `verify_planes`).
BLURRED_ANGLE = 15.0
BLURRED_OFFSET = 0.15
BLURRED_OVERLAP = 0.5


#: The share of what chance leaves above it that `verify_planes` asks of a region.
SIGNIFICANCE = 0.1

#: `verify_planes`' weight of the dynamics' evidence, by dimension: a plane that at least this
#: share of the particles reached (its mode's mass, `symlib.symmetry.Symmetry.mass`) keeps its
#: score, one that fewer reached has it scaled by their share over this value, both for the
#: ranking and for the significance test. 2D: 0.03 (6 of the default 200 particles), chosen on
#: the tuning font (results/README.md, "The mass of a mode"). 3D: None, the mass is recorded but
#: not weighed: there the refits move a plane away from its mode, and as many of the true planes
#: found as of the false ones (38%) had no particle within 5 degrees and 0.05.
MASS_FULL = {2: 0.03, 3: None}


def particle_mass(normals, offsets, particle_normals, particle_offsets, max_angle=5.0,
                  max_offset=0.05):
    """Share of the particles whose plane lies within `max_angle` and `max_offset` of each plane.

    The mass of a mode: how many of the Langevin particles ended at the symmetry (paper
    Section 3.4: particles gather at the dense modes of the votes).

    Parameters
    ----------
    normals : array, shape (m, d)
    offsets : array, shape (m,)
        The planes, normalized units.
    particle_normals : array, shape (p, d)
    particle_offsets : array, shape (p,)
        The particles' planes (`symlib.extract.particle_planes`), normalized units.
    max_angle : float
        Degrees (the default is `verify_planes`' merging tolerance).
    max_offset : float
        Normalized units.

    Returns
    -------
    array, shape (m,)
        Shares in [0, 1]; zeros when there are no particles.
    """
    normals = np.asarray(normals, dtype=float).reshape(len(offsets), -1)
    if len(particle_offsets) == 0:
        return np.zeros(len(normals))
    angle, diff = plane_gaps(normals, offsets, particle_normals, particle_offsets)
    return np.mean((angle <= max_angle) & (diff <= max_offset), axis=1)


def verify_planes(points, normalization, candidates, votes_share, eps, min_support=None,
                  n_neighbors=None, merge_angle=5.0, merge_offset=0.05, max_candidates=None,
                  refine_steps=4, chance=None, prune_steps=PRUNE_STEPS, refine_repeats=None,
                  significance=SIGNIFICANCE, tree=None, neighbors=None, refit=None, mass=None,
                  mass_full=None):
    """Refine and region-grow each candidate plane; keep the significant ones, merge duplicates.

    Shared by every detector in symlib (the Langevin method and the Mitra baselines), so their
    planes are verified, scored, ranked and deduplicated the same way; the detectors hand it
    `prepare_verification`'s points (a noisy 2D outline smoothed, `symlib.smoothing`) with
    their tree, graph and chance model, at the raw points' tolerance. A candidate is kept when
    its largest connected supported region R holds more than chance leaves,
    |R| / n >= c + significance (1 - c), with c what random pairs' planes reach on the same
    points (`symlib.chance.chance_support`), and, where the user asks for it, the paper's share
    M(R) = |R| / n >= `min_support`. Its score is (|R| / n - c) / (1 - c), the share of what
    chance leaves that its region holds. A part's symmetry is judged against chance, not by
    its share of the whole shape: a symmetry of a tenth of a clean shape passes where chance
    reaches a few percent.

    A shape that falls into separate parts (`symlib.regions.shape_parts`: two letters side by
    side, boxes posed apart) is judged part by part as well. R lies in one part P (regions are
    connected, parts are not connected to each other); with r = |R| / |P| and c_P the chance
    region of P (`symlib.chance.part_chances`), R is also kept when r >= c_P + significance
    (1 - c_P), and scored s_P (r - c_P) / (1 - c_P), s_P = |P| / n, where that is higher: the
    share of the whole shape that the symmetric part holds, times how far it is beyond chance
    on that part. On the whole shape, chance is set by its largest flat faces or widest strokes,
    which a small part's own symmetry cannot beat.

    A detector with particles can pass their evidence (`mass`): a plane that a share m of
    them reached, m < `mass_full`, has its score scaled by m / `mass_full` and must still reach
    `significance` with it; a plane whose region lies in a part P holding a share s_P of the
    points is weighed by m / (s_P^2 `mass_full`) in both tests, since the part casts about
    s_P^2 of the votes and so draws about that share of the particles. A region beyond chance
    says the shape allows the symmetry; the particles say the votes gather there. On the
    letters of the tuning font, at 0-5% noise, 6 or more of the 200 particles were at 75% of the
    true planes found and at 23% of the false ones (at none of the 17 false ones on the clean
    letters).

    Parameters
    ----------
    points : array, shape (n, d)
        The shape in normalized units.
    normalization : symlib.shapes.Normalization
        Maps the kept planes back to input coordinates.
    candidates : sequence of (normal (d,), offset)
        Candidate planes in normalized units, in order of preference.
    votes_share : sequence of float, or callable
        A density for each candidate (kept as `Symmetry.density`, and breaks ties); or a
        function from an array of candidate indices to their densities, called once, for the
        candidates that pass only (a density costs a pass over all votes).
    eps : float
        Mirror-support tolerance, normalized units.
    min_support : float, optional
        The paper's significance threshold tau on M(R) = |R| / n, a share in [0, 1]; None (the
        default) keeps every plane above chance.
    n_neighbors : int, optional
        Grow regions on the k-nearest-neighbour graph with this k instead of the region graph
        (`symlib.regions.region_graph`, the default: the local-spacing graph with holes linked
        to their outlines).
    merge_angle, merge_offset : float
        A plane within this angle (degrees) and offset (normalized units) of a stronger kept one
        is its duplicate; so is a parallel one within `SHIFTED_OFFSET` whose region lies mostly
        (`SHIFTED_OVERLAP`) inside the stronger one's support, and one within `BLURRED_ANGLE` and
        `BLURRED_OFFSET` whose region lies at least `BLURRED_OVERLAP` inside it.
    max_candidates : int, optional
        Verify at most this many candidates.
    refine_steps : int
        Refits on the shape before verification (`symlib.refit.refine_plane`).
    refine_repeats : int, optional
        Extra refits at 2 eps and eps after them (`symlib.refit.refine_planes`' ``repeats``;
        default `symlib.refit.default_refit`'s for the dimension, `eps` and parts).
    refit : {"tangent", "pairs"}, optional
        The refit (default `symlib.refit.default_refit`'s: by dimension, point-to-plane where the
        noise sets `eps` and on a shape of separate parts): "tangent" on PCA normals of
        the points (`symlib.shapes.estimate_normals`, `symlib.refit.REFIT_NORMAL_NEIGHBORS`
        neighbours, unoriented), "pairs" the point-to-point fit. On separate parts each
        candidate is refit on its largest region in the part where that region is the largest
        share of the part (`symlib.refit.refine_planes`' ``parts``).
    mass : callable, optional
        The dynamics' evidence: a function from refined planes (normals (m, d), offsets (m,),
        normalized units) to the share of the particles at each (`particle_mass`, or the
        mode's own cluster where that is more), kept as `Symmetry.mass`.
    mass_full : float, optional
        With `mass`: the share of the particles at which a plane keeps its score (default
        `MASS_FULL` of the dimension; None weighs nothing). A plane that a share m < mass_full
        reached has its score scaled by m / mass_full, and passes only when the scaled value
        still reaches `significance`: a plane that few particles reached needs a larger region
        beyond chance. A plane whose region lies in a part holding a share s_P of the points
        is weighed by m / (s_P^2 mass_full) instead, in the whole-shape test and in its part's,
        since the part casts about s_P^2 of the votes.
    chance : symlib.chance.Chance or float, optional
        The chance regions (default `symlib.chance.chance_model` of the points at `eps`); a
        float is the whole shape's chance region c alone, and judges no part on its own.
    prune_steps : int
        After each of the first `prune_steps` refits (the widest capture radius, 8 eps, by default),
        drop the candidates whose largest region is already below the share they must reach at eps
        (`symlib.refit.refine_planes`' ``floor``); 0 verifies every candidate to the end.
    significance : float
        The share of what chance leaves that a region must hold beyond it.
    tree, neighbors : optional
        The points' `cKDTree` and region graph when the caller has them already (as for
        `chance_support`), so that they are built once; `neighbors` must be the graph that
        `n_neighbors` asks for.

    Returns
    -------
    tuple of Symmetry
        By decreasing score, in input coordinates.
    """
    points = np.asarray(points, dtype=float)
    dim = points.shape[1]
    if refit is not None:
        check_choice(refit, "refit", ("tangent", "pairs"))
    full = MASS_FULL.get(dim) if mass_full is None else check_share(mass_full, "mass_full")
    tree = cKDTree(points) if tree is None else tree
    neighbors = _graph(points, tree, n_neighbors) if neighbors is None else neighbors
    candidates = list(candidates)[:max_candidates]
    lazy = callable(votes_share)
    shares = (np.zeros(len(candidates)) if lazy
              else np.asarray(list(votes_share)[:max_candidates], dtype=float))
    if len(shares) != len(candidates):
        raise ValueError("votes_share: expected one value per candidate")
    if chance is None:
        chance = chance_model(points, eps, tree=tree, neighbors=neighbors)
    elif not isinstance(chance, Chance):
        chance = Chance(float(chance), np.full(len(points), -1), np.zeros(0), np.zeros(0))
    min_support = 0.0 if min_support is None else float(min_support)
    rule = _Rule(chance, significance, min_support)
    chosen_refit, chosen_repeats = default_refit(dim, eps, bool(chance.part_shares.size))
    refit = chosen_refit if refit is None else refit
    found = []
    if candidates:
        surface = (estimate_normals(points, k=REFIT_NORMAL_NEIGHBORS, orient=False)
                   if refit == "tangent" else None)
        normals, offsets, supports, regions, in_parts = _refine_and_measure(
            points, candidates, eps, refine_steps, tree, neighbors, rule.floor, prune_steps,
            chosen_repeats if refine_repeats is None else refine_repeats, surface,
            (chance.labels, chance.part_shares))
        masses = (np.full(len(normals), np.nan) if mass is None
                  else np.asarray(mass(normals, offsets), dtype=float))
        found = _significant(normals, offsets, supports, regions, in_parts, rule,
                             votes_share if lazy else shares, masses, full)
    kept = _deduplicate(found, merge_angle, merge_offset)
    return tuple(_to_symmetry(v, normalization) for v in kept)


class Prepared(NamedTuple):
    """What `verify_planes` needs of the shape alone (`prepare_verification`)."""

    points: np.ndarray
    tree: cKDTree
    neighbors: np.ndarray
    chance: Chance


def prepare_verification(points, eps, n_neighbors=None):
    """What `verify_planes` needs of the shape alone: its points, tree, region graph and chance.

    The points are those supports are measured on: `symlib.smoothing.verification_points`, which
    smooths a noisy 2D outline where the noise sets `eps` and leaves every other shape as it is
    (in the same order, so supports and regions index the input points). A detector that builds
    them once (and, in `symlib.detect`, while the particles walk) passes the points to
    `verify_planes` and the rest as ``tree``, ``neighbors`` and ``chance``, so that the chance
    regions grow on the same points and graph as the candidates' regions.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    eps : float
        Mirror-support tolerance of the raw points, normalized units.
    n_neighbors : int, optional
        The k-nearest-neighbour graph with this k instead of the region graph (as
        `verify_planes`' ``n_neighbors``).

    Returns
    -------
    Prepared
        ``(points (n, d), tree, neighbors (n, kk), chance)``.
    """
    points = verification_points(np.asarray(points, dtype=float))
    tree = cKDTree(points)
    neighbors = _graph(points, tree, n_neighbors)
    return Prepared(points, tree, neighbors,
                    chance_model(points, eps, tree=tree, neighbors=neighbors))


def _graph(points, tree, n_neighbors):
    """The graph regions grow on: the region graph, or with `n_neighbors` the k-NN graph."""
    return (region_graph(points, tree=tree) if n_neighbors is None
            else knn_graph(points, n_neighbors, tree))


class _Verified(NamedTuple):
    """A candidate plane that passed verification, in normalized units."""

    score: float
    density: float
    normal: np.ndarray
    offset: float
    support: np.ndarray
    region: np.ndarray
    strength: float
    mass: float


#: `verify_planes` refines its candidates in this many groups, each in its own thread: numpy
#: and scipy release the interpreter in the long loops, so the groups keep both cores of a small
#: machine busy. Each candidate is refined on its own, so the groups change no result.
REFINE_GROUPS = 2


def _refine_and_measure(points, candidates, *args):
    """`_refine_group` of the candidates in `REFINE_GROUPS` groups, in threads (same returns)."""
    if len(candidates) < 2 * REFINE_GROUPS:
        return _refine_group(points, candidates, *args)
    size = -(-len(candidates) // REFINE_GROUPS)
    groups = [candidates[i : i + size] for i in range(0, len(candidates), size)]
    with ThreadPoolExecutor(max_workers=len(groups)) as pool:
        outs = list(pool.map(lambda group: _refine_group(points, group, *args), groups))
    *rows, in_parts = zip(*outs, strict=True)
    return (*(np.concatenate(r) for r in rows), np.concatenate(in_parts, axis=1))


def _refine_group(points, candidates, eps, steps, tree, neighbors, threshold, prune_steps,
                  repeats, surface_normals, parts):
    """Refine every candidate and grow its largest supported region at `eps`, all at once.

    The same computation as `symlib.refit.refine_plane` + `mirror_support` + `largest_region` per
    candidate (`symlib.refit.refine_planes`, `largest_regions`), without a Python loop over
    candidates; a candidate pruned during refinement keeps an empty support. `parts` is
    (labels (n,), shares (p,)) of the shape's separate parts (p = 0 for one whole), as
    `refine_planes` takes it.

    Returns
    -------
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    supports, regions : array of bool, shape (m, n)
    in_parts : array of bool, shape (p, m, n)
        Each candidate's largest region within each part (`symlib.regions.part_regions`).
    """
    normals = np.stack([np.asarray(c[0], dtype=float) for c in candidates])
    offsets = np.array([float(c[1]) for c in candidates])
    normals, offsets, alive = refine_planes(points, normals, offsets, eps, steps, tree,
                                            neighbors, floor=threshold, floor_steps=prune_steps,
                                            repeats=repeats, surface_normals=surface_normals,
                                            parts=parts)
    supports = np.zeros((len(normals), len(points)), dtype=bool)
    live = np.flatnonzero(alive)
    dist, _ = nearest_within(tree, reflect_many(points, normals[live], offsets[live]), eps)
    supports[live] = dist <= eps
    return (normals, offsets, supports,
            *part_regions(supports, neighbors, parts[0], len(parts[1])))


class _Rule:
    """The significance test of `verify_planes`: thresholds and scores, whole and per part."""

    def __init__(self, chance, significance, min_support):
        self.chance, self.min_support, self.significance = chance, min_support, significance
        self.threshold = max(chance.share + significance * (1.0 - chance.share), min_support)
        self.part_thresholds = chance.part_chances + significance * (1.0 - chance.part_chances)
        # the least share of the whole shape that passes one test or the other
        self.floor = min([self.threshold, *(chance.part_shares * self.part_thresholds)])
        self.floor = max(self.floor, min_support)

    def judge(self, strengths, part_sizes, masses, mass_full):
        """Which candidates pass, the score of each (the best of the tests it passes), and where.

        `strengths` (m,) are the shares of the candidates' largest regions and `part_sizes`
        (m, p) the number of points of each candidate's largest region within each part
        (`part_regions`; p = 0 for one whole). The whole-shape test judges the largest region;
        each part's test judges the candidate's own largest region in that part, not only the
        largest one, since a plane of a small part can hold a larger chance region on a bigger
        part (across a big box's flat face) than its own symmetric region. With `mass_full`,
        the `masses` (m,) weigh each test's score (`verify_planes`), and a weighed test passes
        when its score reaches the significance; a part holding a share s of the points gets
        about s^2 of the votes, so the tests of a region in it ask s^2 `mass_full` of the
        particles.

        Returns
        -------
        passed : array of bool, shape (m,)
        scores : array, shape (m,)
            -inf where nothing passed.
        part : array of int, shape (m,)
            The part whose own region gave the score, or -1 for the largest region.
        """
        chance = self.chance
        n = chance.labels.size
        m, n_parts = part_sizes.shape
        share = np.ones(m)
        if n_parts:
            # the part of the largest region: the part whose own largest region is largest
            share = chance.part_shares[part_sizes.argmax(axis=1)]
        passed, scores = self._test(strengths, (strengths - chance.share)
                                    / max(1.0 - chance.share, 1.0 / n), self.threshold,
                                    _weights(masses, _scaled(mass_full, share)))
        part = np.full(m, -1)
        for p in range(n_parts):
            s = chance.part_shares[p]
            r = part_sizes[:, p] / (s * n)
            c = chance.part_chances[p]
            ok, judged = self._test(part_sizes[:, p] / n, (r - c) / max(1.0 - c, 1.0 / n),
                                    self.part_thresholds[p], _weights(masses, _scaled(
                                        mass_full, np.full(m, s))), r)
            better = ok & (s * judged > scores)
            scores = np.where(better, s * judged, scores)
            part = np.where(better, p, part)
            passed = passed | ok
        return passed, scores, part

    def _test(self, strengths, margin, threshold, weights, shares=None):
        """One test: passes where the (weighed) region clears it; its score, -inf elsewhere.

        `margin` is (share - c) / (1 - c) of the region judged, `shares` that share (the
        region's share of the whole shape, `strengths`, by default) and `threshold` the share
        it must reach unweighed; `strengths` (shares of the whole shape) meet `min_support`.
        """
        shares = strengths if shares is None else shares
        scores = weights * margin
        passed = np.where(weights >= 1.0, shares >= threshold, scores >= self.significance)
        passed &= strengths >= self.min_support
        return passed, np.where(passed, scores, -np.inf)


def _scaled(mass_full, shares):
    """mass_full s^2 per candidate (None stays None): the particles a part of share s draws."""
    return None if mass_full is None else mass_full * np.asarray(shares) ** 2


def _weights(masses, mass_full):
    """min(1, mass / mass_full) per candidate: ones without a `mass_full` or where mass is NaN."""
    if mass_full is None:
        return np.ones(len(masses))
    ratio = masses / np.maximum(mass_full, 1e-12)
    return np.where(np.isnan(masses), 1.0, np.minimum(1.0, ratio))


def _significant(normals, offsets, supports, regions, in_parts, rule, densities, masses,
                 mass_full):
    """The candidates that pass `rule` (a `_Rule`), with their scores.

    `in_parts` (p, m, n) are the candidates' largest regions in each part (`part_regions`);
    a candidate kept by a part's test keeps that region. `densities` is one value per
    candidate, or a function of the passing candidates' indices (called once, only when some
    pass); `masses` is one value per candidate (NaN: none), and `mass_full` weighs them
    (`verify_planes`).
    """
    ok, scores, part = rule.judge(regions.mean(axis=1), in_parts.sum(axis=2).T, masses,
                                  mass_full)
    regions = np.where((part >= 0)[:, None], in_parts[np.maximum(part, 0), np.arange(len(part))]
                       if len(in_parts) else regions, regions)
    strengths = regions.mean(axis=1)
    passed = np.flatnonzero(ok)
    if callable(densities):
        if not passed.size:
            return []
        dens = [float(v) for v in np.asarray(densities(passed), dtype=float)]
    else:
        dens = [densities[i] for i in passed]
    return [_Verified(float(scores[i]), share, normals[i], float(offsets[i]), supports[i],
                      regions[i], float(strengths[i]), float(masses[i]))
            for i, share in zip(passed, dens, strict=True)]


def _duplicate(weaker, stronger, merge_angle, merge_offset):
    """Whether a verified plane is a copy of a stronger kept one (see `verify_planes`)."""
    angle, offset = plane_gap((weaker.normal, weaker.offset), (stronger.normal, stronger.offset))
    if angle <= merge_angle and offset <= merge_offset:
        return True
    inside = (np.count_nonzero(weaker.region & stronger.support)
              / max(1, np.count_nonzero(weaker.region)))
    shifted = angle <= merge_angle and offset <= SHIFTED_OFFSET and inside >= SHIFTED_OVERLAP
    blurred = angle <= BLURRED_ANGLE and offset <= BLURRED_OFFSET and inside >= BLURRED_OVERLAP
    return shifted or blurred


def _deduplicate(found, merge_angle, merge_offset):
    """Strongest first (ties by density), each plane dropped when it copies a kept stronger one.

    A copy is a plane within the merging tolerance; a parallel plane shifted by less than
    `SHIFTED_OFFSET` whose region the stronger plane's support already holds (on extruded parts,
    such as a box, a shifted plane still maps the side faces onto themselves); or a plane tilted
    and shifted within `BLURRED_ANGLE` and `BLURRED_OFFSET` whose region lies mostly inside the
    stronger one's support (on a noisy shape the tolerance grows with the noise and lets such
    copies pass verification).
    """
    kept = []
    for f in sorted(found, key=lambda f: (-f.score, -f.density)):
        if not any(_duplicate(f, k, merge_angle, merge_offset) for k in kept):
            kept.append(f)
    return kept


def _to_symmetry(verified, normalization):
    """A `Symmetry` in input coordinates."""
    normal_in, offset_in = normalization.plane_to_input(verified.normal, verified.offset)
    return Symmetry(
        normal=np.asarray(normal_in, dtype=float),
        offset=float(offset_in),
        support=float(verified.support.mean()),
        strength=verified.strength,
        density=float(verified.density),
        score=verified.score,
        mass=verified.mass,
        support_mask=verified.support,
        region_mask=verified.region,
    )
