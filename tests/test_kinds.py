"""The kinds of symmetry (`symlib.kinds`): what reflections take from the particles."""

import numpy as np

from symlib.kinds import Reflections
from symlib.shapes import normalize
from symlib.space import ReflectionSpace
from symlib.tolerance import default_eps

#: The reflection options `verify` reads, at their 2D defaults.
OPTS = {"significance": 0.1, "local_pairs": 0.0, "normal_angle": None}


def test_a_mode_keeps_the_mass_of_its_own_particles_when_the_refit_moves_its_plane(letter):
    # 12 of 200 particles gather at a line 3 degrees and 0.06 off the A's axis x = 0; the refit
    # brings it onto the axis, where no particle lies within 5 degrees and 0.05. The mode's mass
    # is still the share of its own cluster, so the axis keeps its full score (2D weighs the
    # mass below 3%: without the cluster's share it would count 0 particles and be dropped).
    rng = np.random.default_rng(0)
    angle = np.deg2rad(3.0)
    normal = np.array([np.cos(angle), np.sin(angle)])
    cluster = (1.06 + rng.uniform(0.0, 0.002, (12, 1))) * normal
    scattered = rng.uniform(-3.0, 3.0, (188, 2))
    particles = np.vstack([cluster, scattered]).astype(np.float32)
    space = ReflectionSpace(2, 1.0)
    kind = Reflections()
    votes, _ = kind.votes(space, letter, 5000, 0, OPTS)
    found, n_modes, _ = kind.verify(space, normalize(letter), particles, votes, 0.025,
                                    default_eps(letter), None, OPTS)
    assert n_modes > 1
    assert len(found) == 1
    axis = found[0]
    assert abs(axis.normal[1]) < np.sin(np.deg2rad(1.0)) and abs(axis.offset) < 0.01
    assert axis.mass == 12 / 200
    assert axis.score > 0.5


def test_verification_prepared_in_advance_is_the_same_verification(letter):
    # `symlib.detect` prepares the points, tree, region graph and chance model while the
    # particles walk; handing them to `verify` must change nothing
    space, kind = ReflectionSpace(2, 1.0), Reflections()
    votes, _ = kind.votes(space, letter, 5000, 0, OPTS)
    particles = votes[np.random.default_rng(1).choice(len(votes), 200, replace=False)]
    eps = default_eps(letter)
    shape = normalize(letter)
    args = (space, shape, particles, votes, 0.025, eps, None, OPTS)
    alone, n_alone, params_alone = kind.verify(*args)
    prepared, n_prepared, params_prepared = kind.verify(*args, kind.prepare(shape[0], eps))
    assert alone and n_alone == n_prepared and params_alone == params_prepared
    assert [s.to_dict() for s in alone] == [s.to_dict() for s in prepared]
