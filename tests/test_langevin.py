import jax
import numpy as np
import pytest

from symlib import blocks as B
from symlib import engine as E
from symlib import langevin as L
from symlib.space import EuclideanSpace, ReflectionSpace


def _blobs(seed=0, n=600):
    rng = np.random.default_rng(seed)
    a = rng.normal(0.0, 0.05, (n, 2)) + [0.6, 0.4]
    b = rng.normal(0.0, 0.05, (n // 2, 2)) - [0.5, 0.3]
    return np.concatenate([a, b]).astype(np.float32)


def test_field_is_the_gaussian_mean_shift_vector_in_euclidean_space():
    votes = _blobs()
    x = votes[:7] + 0.03
    sigma = 0.08
    d2 = ((x[:, None, :] - votes[None]) ** 2).sum(-1).astype(np.float64)
    w = np.exp(-(d2 - d2.min(1, keepdims=True)) / sigma**2)
    w /= w.sum(1, keepdims=True)
    expected = w @ votes - x
    got = np.asarray(L.field(EuclideanSpace(2), x, votes, sigma, block=100))
    np.testing.assert_allclose(got, expected, atol=2e-6)


def test_langevin_step_with_beta_zero_and_alpha_sigma_squared_is_mean_shift():
    votes = _blobs(1)
    x = votes[::37]
    h = 0.07
    ms = np.asarray(L.mean_shift_step(x, votes, h))
    step = np.asarray(L.langevin_step(EuclideanSpace(2), x, votes, h, h**2, 0.0,
                                      jax.random.PRNGKey(3)))
    np.testing.assert_allclose(step, ms, atol=1e-6)
    # And noise makes a difference, so the test above is not vacuous.
    noisy = np.asarray(L.langevin_step(EuclideanSpace(2), x, votes, h, h**2, 1.0,
                                       jax.random.PRNGKey(3)))
    assert np.abs(noisy - ms).max() > 1e-3


def test_schedule_levels_and_validation():
    s = L.Schedule.geometric(0.02, n_levels=3, ratio=2.0, steps_per_level=5, step_size=0.1,
                             n_refine=4)
    assert s.sigmas == pytest.approx((0.08, 0.04, 0.02))
    sig, frac, beta = s.per_step()
    assert len(sig) == s.n_steps == 19
    assert (frac[-4:] == 1).all() and (beta[-4:] == 0).all() and (beta[:-4] == 1).all()
    with pytest.raises(ValueError, match="sigmas"):
        L.Schedule(sigmas=(0.01, 0.02), steps_per_level=3, step_size=0.1)
    with pytest.raises(ValueError, match="step_size"):
        L.Schedule(sigmas=(0.02,), steps_per_level=3, step_size=0.0)
    with pytest.raises(ValueError, match="noise"):
        L.Schedule(sigmas=(0.02,), steps_per_level=3, step_size=0.1, noise=-1.0)
    with pytest.raises(ValueError, match="n_steps"):
        L.Schedule(sigmas=(0.02,), steps_per_level=0, step_size=0.1, n_refine=0)


@pytest.mark.parametrize("space", [EuclideanSpace(2), ReflectionSpace(2, 0.3),
                                   ReflectionSpace(3, 0.5)])
def test_fast_engine_reproduces_exact_engine(space):
    rng = np.random.default_rng(0)
    if isinstance(space, ReflectionSpace):
        pts = rng.normal(size=(300, space.dim))
        mirror = np.ones(space.dim)
        mirror[0] = -1.0
        pts = np.concatenate([pts, pts * mirror])  # mirror symmetric about x = 0
        votes, _ = space.pair_votes(pts / np.abs(pts).max(), 3000, 0)
        votes = np.asarray(votes)
    else:
        votes = _blobs()
    init = votes[rng.choice(len(votes), 24, replace=False)]
    dim = votes.shape[1]
    sched = L.Schedule.geometric(0.05, n_levels=2, steps_per_level=10, step_size=0.3,
                                 noise=1.0, n_refine=6)
    key = jax.random.PRNGKey(7)
    exact = L.annealed_langevin(space, votes, init, sched, key, engine="exact", record_every=5)
    fast = L.annealed_langevin(space, votes, init, sched, key, engine="fast", record_every=5,
                               segment=7, vote_block=16, chunk=8)
    np.testing.assert_allclose(fast.particles, exact.particles, atol=2e-4)
    np.testing.assert_allclose(fast.trajectory, exact.trajectory, atol=2e-4)
    assert exact.trajectory.shape == (sched.n_steps // 5, 24, dim)
    if isinstance(space, ReflectionSpace):
        assert (np.linalg.norm(fast.particles, axis=1) >= space.k - 1e-5).all()
        # both kinds of pairs were evaluated: the straight kernel and the premetric, here by
        # the outside term alone and the through term alone too
        assert min(fast.stats["pairs_per_step_by_kind"]) > 0
        by_term = fast.stats["pairs_per_step_by_term"]
        assert min(by_term[:3]) > 0
        assert sum(by_term) == pytest.approx(fast.stats["pairs_per_step"])


def test_runs_are_deterministic_and_seed_dependent():
    votes = _blobs()
    init = votes[:16]
    sched = L.Schedule(sigmas=(0.05,), steps_per_level=8, step_size=0.3, n_refine=0)
    a = L.annealed_langevin(EuclideanSpace(2), votes, init, sched, jax.random.PRNGKey(1))
    b = L.annealed_langevin(EuclideanSpace(2), votes, init, sched, jax.random.PRNGKey(1))
    c = L.annealed_langevin(EuclideanSpace(2), votes, init, sched, jax.random.PRNGKey(2))
    np.testing.assert_array_equal(a.particles, b.particles)
    assert np.abs(a.particles - c.particles).max() > 1e-3


def test_mean_shift_refinement_converges_to_the_modes():
    votes = _blobs()
    init = votes[np.random.default_rng(0).choice(len(votes), 30, replace=False)]
    sched = L.Schedule(sigmas=(0.05,), steps_per_level=20, step_size=0.3, n_refine=40)
    out = L.annealed_langevin(EuclideanSpace(2), votes, init, sched, jax.random.PRNGKey(0))
    centres = np.array([[0.6, 0.4], [-0.5, -0.3]])
    nearest = np.min(np.linalg.norm(out.particles[:, None] - centres[None], axis=-1), axis=1)
    assert nearest.max() < 0.02


def test_bad_engine_and_counts():
    votes = _blobs()
    sched = L.Schedule(sigmas=(0.05,), steps_per_level=2, step_size=0.3)
    with pytest.raises(ValueError, match="engine"):
        L.annealed_langevin(EuclideanSpace(2), votes, votes[:4], sched, jax.random.PRNGKey(0),
                            engine="slow")
    with pytest.raises(ValueError, match="record_every"):
        L.annealed_langevin(EuclideanSpace(2), votes, votes[:4], sched, jax.random.PRNGKey(0),
                            record_every=0)


def test_level_votes_shrink_with_the_kernel_and_respect_the_floor():
    sched = L.Schedule.geometric(0.025, n_levels=4, ratio=2.0, steps_per_level=2, step_size=0.5,
                                 vote_decay=2.0, min_votes=2000)
    # sigma 0.2, 0.1, 0.05, 0.025: 50,000 x (1/8)^2 = 781 -> the floor, then 1/16, 1/4, all
    assert sched.level_votes(50_000) == (2000, 3125, 12500, 50000)
    assert sched.level_votes(1000) == (1000,) * 4
    assert L.Schedule.geometric(0.025, n_levels=3, steps_per_level=2,
                                step_size=0.5).level_votes(50_000) == (50_000,) * 3
    with pytest.raises(ValueError, match="vote_decay"):
        L.Schedule(sigmas=(0.1,), steps_per_level=2, step_size=0.5, vote_decay=-1.0)


def test_levels_on_fewer_votes_agree_across_engines_and_pad_to_one_shape():
    # levels that walk on a prefix of the votes: both engines run level by level on the same
    # prefixes, the fast one on blocks padded to the full vote set's shape
    space = ReflectionSpace(2, 0.3)
    rng = np.random.default_rng(5)
    votes = np.asarray(space.pair_votes(rng.uniform(-1, 1, size=(300, 2)), 6000, 0)[0])
    init = votes[:32]
    sched = L.Schedule.geometric(0.05, n_levels=3, ratio=2.0, steps_per_level=3, step_size=0.5,
                                 noise=0.5, n_refine=2, vote_decay=2.0, min_votes=600)
    assert sched.level_votes(len(votes)) == (600, 1500, 6000)
    key = jax.random.PRNGKey(3)
    exact = L.annealed_langevin(space, votes, init, sched, key, engine="exact")
    fast = L.annealed_langevin(space, votes, init, sched, key)
    np.testing.assert_allclose(fast.particles, exact.particles, atol=2e-4)
    assert fast.stats["level_votes"] == [600, 1500, 6000]
    # the first level really walks on its 600 votes: with all of them it ends elsewhere
    full = L.Schedule.geometric(0.05, n_levels=3, ratio=2.0, steps_per_level=3, step_size=0.5,
                                noise=0.5, n_refine=2)
    other = L.annealed_langevin(space, votes, init, full, key, engine="exact")
    assert np.abs(other.particles - exact.particles).max() > 1e-3
    # padded blocks: the same shape as all the votes' blocks, the added ones parked and invalid
    small, big = B.vote_blocks(votes[:600], 64, E.GROUP), B.vote_blocks(votes, 64, E.GROUP)
    padded = B.pad_blocks(small, len(big["valid"]), big["valid"].shape[1])
    assert padded["points"].shape == big["points"].shape
    assert padded["valid"].sum() == 600
    assert np.all(padded["lo"][len(small["valid"]):] == B._PARKED)
