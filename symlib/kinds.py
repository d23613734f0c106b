"""What differs between the kinds of symmetry that `symlib.pipeline.detect` finds.

The detector is one pipeline (`symlib.pipeline`): votes from point pairs, annealed Langevin
dynamics on a transformation space, mode extraction, verification on the shape, ranking. A kind
supplies the steps that depend on its space: its defaults, its own settings and their checks, the
space, the votes, and the extraction and verification of candidates. Reflections use
`symlib.space.ReflectionSpace` and `symlib.support`; rotations and translations use
`symlib.motions` and `symlib.motion_support`.
"""

from __future__ import annotations

import math

import numpy as np

from symlib.extract import extract_modes, particle_planes, vote_density
from symlib.langevin import DetectorDefaults
from symlib.motion_support import extract_motions, motion_density, verify_motions
from symlib.motions import RotationSpace, TranslationSpace
from symlib.shapes import estimate_normals
from symlib.space import ReflectionSpace
from symlib.support import SIGNIFICANCE, particle_mass, prepare_verification, verify_planes
from symlib.validation import (
    check_bool,
    check_count,
    check_nonnegative,
    check_normals,
    check_positive,
    check_share,
)


def _normal_consistent(pairs, normals, votes, space, max_angle):
    """Keep pairs whose normals are mirror images under the pair's plane (Mitra et al. 2006)."""
    plane_n = np.asarray(space.to_plane(votes)[0], np.float64)
    a = normals[pairs[:, 0]]
    b = normals[pairs[:, 1]]
    mirrored = a - 2.0 * np.sum(a * plane_n, axis=1, keepdims=True) * plane_n
    # Normals of sampled surfaces are often unoriented: accept the mirror image up to sign.
    return np.abs(np.sum(mirrored * b, axis=1)) >= math.cos(math.radians(max_angle))


class Reflections:
    """Reflective symmetries: planes (lines in 2D) on `ReflectionSpace` (paper Section 3).

    Settings of this kind only: ``step_size``, ``noise``, ``n_levels`` (the annealing schedule),
    ``local_pairs``, ``significance``, ``normals`` with ``normal_angle``.
    """

    name = "reflection"
    options = ("step_size", "noise", "n_levels", "local_pairs", "significance", "normals",
               "normal_angle")
    #: Per-dimension defaults (paper appendix B, "Experiment Details", except where noted):
    #: kernel size 0.025 / 0.08 and k = 0.3 / 0.5 as the paper; the schedule is ours
    #: (`symlib.langevin`). One level in 3D: at 1.5 x 0.08 nearly every vote of a 3D shape is a
    #: neighbour of every particle, and that level would cost most of the run.
    defaults = {
        2: DetectorDefaults(kernel_size=0.025, k=0.3),
        3: DetectorDefaults(kernel_size=0.08, k=0.5, n_levels=1, steps_per_level=40),
    }
    #: Share of the votes drawn from local pairs, per dimension (`ReflectionSpace.pair_votes`;
    #: ours, the paper draws every pair uniformly). It gives the symmetries of parts their votes.
    local_pairs = {2: 0.0, 3: 0.5}
    #: The paper's M(R) >= tau is off unless asked for: planes are judged against chance.
    min_support = None

    def check(self, points, options):
        """Validate this kind's settings; return them with their defaults filled in."""
        dim = points.shape[1]
        opts = dict(options)
        if opts["step_size"] is not None:
            check_positive(opts["step_size"], "step_size")
        if opts["noise"] is not None:
            check_nonnegative(opts["noise"], "noise")
        if opts["n_levels"] is not None:
            check_count(opts["n_levels"], "n_levels")
        opts["local_pairs"] = check_share(
            self.local_pairs[dim] if opts["local_pairs"] is None else opts["local_pairs"],
            "local_pairs")
        opts["significance"] = check_share(
            SIGNIFICANCE if opts["significance"] is None else opts["significance"],
            "significance", below_one=True)
        if opts["normal_angle"] is not None:
            check_positive(opts["normal_angle"], "normal_angle")
            if opts["normals"] is None:
                raise ValueError("normals: required when normal_angle is given")
        if opts["normals"] is not None:
            opts["normals"] = check_normals(opts["normals"], points)
        return opts

    def schedule(self, dim, kernel_size, n_steps, opts):
        """The annealing schedule (`DetectorDefaults.schedule`) with the user's overrides."""
        return self.defaults[dim].schedule(kernel_size, n_steps, opts["step_size"],
                                           opts["noise"], opts["n_levels"])

    def space(self, dim, k, opts):
        """The transformation space: `ReflectionSpace` with invalid-ball radius `k`."""
        return ReflectionSpace(dim, k)

    def votes(self, space, normalized, n_pairs, seed, opts):
        """Pair votes (a share of them local), filtered by the normal test when asked."""
        votes, pairs = space.pair_votes(normalized, n_pairs, seed, local_share=opts["local_pairs"])
        votes, pairs = np.asarray(votes, np.float32), np.asarray(pairs)
        if opts["normal_angle"] is not None:
            keep = _normal_consistent(pairs, opts["normals"], votes, space, opts["normal_angle"])
            if keep.sum() >= 2:
                votes, pairs = votes[keep], pairs[keep]
        return votes, pairs

    def prepare(self, normalized, eps):
        """What verification needs of the shape alone (`symlib.support.prepare_verification`).

        None of it depends on the particles, so `symlib.detect` computes it while they walk.
        """
        return prepare_verification(normalized, eps)

    def verify(self, space, shape, particles, votes, sigma, eps, min_support, opts,
               prepared=None):
        """Modes of the particles, verified on the shape (`symlib.support.verify_planes`).

        `prepared` is `prepare`'s result for the same shape and `eps` (computed here if None).
        Returns the symmetries, the number of modes and the settings to record (the chance
        regions each plane was judged against, `symlib.chance.Chance.params`).
        """
        normalized, normalization = shape
        modes = extract_modes(space, particles, votes, sigma, density=False)
        # supports are measured on the prepared points (a noisy outline smoothed)
        points, tree, neighbors, chance = (self.prepare(normalized, eps) if prepared is None
                                           else prepared)
        ends = particle_planes(space, particles)
        centres = (np.stack([m.point for m in modes]) if modes
                   else np.zeros((0, space.dim), np.float32))
        # the share of the particles in each mode's own cluster: the refit can move a plane
        # away from the particles that found it, and they still count for it
        own = np.array([m.count for m in modes], dtype=float) / max(1, len(particles))
        found = verify_planes(
            points,
            normalization,
            [(m.normal, m.offset) for m in modes],
            # densities only for the modes that pass (one pass over the votes each)
            lambda idx: vote_density(space, centres[idx], votes, sigma),
            eps,
            min_support,
            chance=chance,
            significance=opts["significance"],
            tree=tree,
            neighbors=neighbors,
            # the mass of each mode: the share of the particles at its refined plane, or in
            # its own cluster where that is more
            mass=lambda normals, offsets: np.maximum(particle_mass(normals, offsets, *ends), own),
        )
        return found, len(modes), chance.params()

    def params(self, opts):
        """The kind's settings as ``Detection.params`` records them."""
        return {"local_pairs": opts["local_pairs"], "significance": opts["significance"],
                "normal_angle": opts["normal_angle"]}


class _Motions:
    """What rotations and translations share: their verification (`symlib.motion_support`)."""

    #: The least share of the shape a motion's largest connected supported region must hold.
    min_support = 0.1

    def check(self, points, options):
        """Validate this kind's settings; return them with their defaults filled in."""
        opts = dict(options)
        if opts["max_center"] is not None:
            opts["max_center"] = check_positive(opts["max_center"], "max_center")
        if opts["oriented"] is not None:
            check_bool(opts["oriented"], "oriented")
        opts["close_group"] = (True if opts["close_group"] is None
                               else check_bool(opts["close_group"], "close_group"))
        return opts

    def schedule(self, dim, kernel_size, n_steps, opts):
        """The annealing schedule (`DetectorDefaults.schedule`) with the user's overrides."""
        return self.defaults[dim].schedule(kernel_size, n_steps)

    def prepare(self, normalized, eps):
        """Nothing: motions' verification builds what it needs from the modes."""
        return None

    def verify(self, space, shape, particles, votes, sigma, eps, min_support, opts,
               prepared=None):
        """Modes of the particles, refined and verified on the shape, with group completion."""
        normalized, normalization = shape
        centres, _ = extract_motions(space, particles, sigma)
        densities = motion_density(centres, votes, sigma)
        found = verify_motions(space, normalized, centres, densities, votes, sigma, eps,
                               min_support, close_group=opts["close_group"])
        symmetries = tuple(
            space.to_symmetry(x, normalization, support=support, strength=strength,
                              density=density, support_mask=mask, region_mask=region)
            for x, support, strength, density, mask, region in found)
        return symmetries, len(centres), {}

    def params(self, opts):
        """The kind's settings as ``Detection.params`` records them."""
        return {"oriented": opts["oriented"], "max_center": opts["max_center"],
                "close_group": opts["close_group"]}


class Translations(_Motions):
    """Translational symmetries on `TranslationSpace` (paper Section 5.2)."""

    name = "translation"
    options = ("close_group",)
    #: k is the near-identity radius: pairs closer than k cast no vote.
    defaults = {
        2: DetectorDefaults(kernel_size=0.025, k=0.1),
        3: DetectorDefaults(kernel_size=0.05, k=0.1),
    }

    def space(self, dim, k, opts):
        """The transformation space: `TranslationSpace` with near-identity radius `k`."""
        return TranslationSpace(dim, k)

    def votes(self, space, normalized, n_pairs, seed, opts):
        """Displacements of point pairs at least k apart."""
        return space.pair_votes(normalized, n_pairs, seed)


class Rotations(_Motions):
    """Rotational symmetries on `RotationSpace` (paper Section 5.2), voted by pairs with normals."""

    name = "rotation"
    options = ("normals", "oriented", "max_center", "close_group")
    defaults = {
        2: DetectorDefaults(kernel_size=0.025, k=0.25),
        # the votes cover a 5-dimensional manifold thinly: at a kernel of 0.05 nearly every vote
        # is its own mode; verification's ICP refit restores the accuracy
        3: DetectorDefaults(kernel_size=0.2, k=0.25),
    }
    #: Votes whose centre or axis lies farther than this from the centre of mass are dropped.
    max_center = 1.5
    #: Neighbours of the PCA normals estimated when none are given.
    normal_neighbors = 10

    def check(self, points, options):
        """Validate this kind's settings; normals (if given) one unit vector per point."""
        opts = super().check(points, options)
        if opts["normals"] is not None:
            opts["normals"] = check_normals(opts["normals"], points)
            opts["oriented"] = True if opts["oriented"] is None else bool(opts["oriented"])
        else:
            opts["oriented"] = False  # the estimated PCA normals have no sign
        if opts["max_center"] is None:
            opts["max_center"] = self.max_center
        return opts

    def space(self, dim, k, opts):
        """The transformation space: `RotationSpace` with near-identity radius `k`."""
        return RotationSpace(dim, k, max_center=opts["max_center"])

    def votes(self, space, normalized, n_pairs, seed, opts):
        """Rotations taking one point and its normal onto another's (unoriented: two votes)."""
        normals = opts["normals"]
        if normals is None:
            normals = estimate_normals(normalized, k=self.normal_neighbors, orient=False)
        return space.pair_votes(normalized, normals, n_pairs, seed, opts["oriented"])


#: The kinds `symlib.pipeline.detect` knows, by name.
KINDS = {kind.name: kind for kind in (Reflections(), Rotations(), Translations())}
#: Every kind-specific setting, for the check that a kind is given only its own.
OPTIONS = ("step_size", "noise", "n_levels", "local_pairs", "significance", "normals",
           "normal_angle", "oriented", "max_center", "close_group")
