import jax
import numpy as np
import pytest

from symlib import langevin as L
from symlib import space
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


def test_vote_blocks_hold_every_vote_once_inside_their_boxes():
    votes = np.random.default_rng(3).normal(size=(1000, 3)).astype(np.float32)
    blocks = L.vote_blocks(votes, block=16)
    m, width = blocks["index"].shape
    assert m == -(-1000 // 16) and width <= 16  # ceil(n / block) blocks, none over-full
    idx = blocks["index"][blocks["valid"]]
    np.testing.assert_array_equal(np.sort(idx), np.arange(1000))
    pts = blocks["points"]
    assert (pts >= blocks["lo"][:, None] - 1e-7).all()
    assert (pts <= blocks["hi"][:, None] + 1e-7).all()
    np.testing.assert_array_equal(pts[blocks["valid"]], votes[idx])


def _kd_leaves(votes, m, group):
    """The k-d tree of `vote_blocks`, node by node: the leaves' vote rows, left to right."""
    todo, leaves = [(np.arange(len(votes)), m)], []
    while todo:
        seg, n_leaves = todo.pop()
        if n_leaves == 1:
            leaves.append(seg)
            continue
        pts = votes[seg]
        axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0)))
        seg = seg[np.argsort(pts[:, axis], kind="stable")]
        left = n_leaves // 2 if n_leaves <= group else (n_leaves // group // 2) * group
        cut = (len(seg) * left + n_leaves // 2) // n_leaves
        todo += [(seg[cut:], n_leaves - left), (seg[:cut], left)]
    return leaves


@pytest.mark.parametrize("n, dim, block, group", [(65, 2, 64, 8), (777, 2, 16, 8),
                                                  (3001, 3, 32, 1), (5000, 3, 64, 8)])
def test_vote_blocks_are_the_leaves_of_the_tree_built_node_by_node(n, dim, block, group):
    # rounded coordinates, so that ties (kept in their order by the stable sorts) occur
    votes = np.round(np.random.default_rng(n).standard_normal((n, dim)), 1).astype(np.float32)
    blocks = L.vote_blocks(votes, block=block, group=group)
    leaves = _kd_leaves(votes, len(blocks["index"]), blocks["group"])
    assert len(leaves) == len(blocks["index"])
    for row, leaf in zip(blocks["index"], leaves, strict=True):
        np.testing.assert_array_equal(row[row >= 0], leaf)


def test_stable_argsort_of_float_keys():
    rng = np.random.default_rng(3)
    key = np.round(rng.standard_normal((5, 300)), 1).astype(np.float32)
    key[0, :4] = [0.0, -0.0, np.inf, -1e-30]
    key[1, 10:] = np.inf
    for axis in (0, 1, -1):
        np.testing.assert_array_equal(L._stable_argsort(key, axis=axis),
                                      np.argsort(key, axis=axis, kind="stable"))


def test_vote_blocks_groups_are_subtrees_with_disjoint_boxes():
    votes = np.random.default_rng(5).normal(size=(5000, 2)).astype(np.float32)
    blocks = L.vote_blocks(votes, block=64, group=8)
    m, group = len(blocks["lo"]), blocks["group"]
    assert group == 8 and m % 8 == 0 and m >= -(-5000 // 64)
    np.testing.assert_array_equal(np.sort(blocks["index"][blocks["valid"]]), np.arange(5000))
    # every run of 8 blocks is a subtree of the k-d tree, so the superblocks' boxes (of points in
    # disjoint cells) do not overlap; groups that straddled subtrees would
    lo = blocks["lo"].reshape(-1, 8, 2).min(axis=1)
    hi = blocks["hi"].reshape(-1, 8, 2).max(axis=1)
    apart = (hi[:, None] <= lo[None]) | (hi[None] <= lo[:, None])  # separated along an axis
    overlap = ~apart.any(axis=-1) & ~np.eye(len(lo), dtype=bool)
    assert not overlap.any()
    # too few votes to round m up: plain blocks
    assert L.vote_blocks(votes[:300], block=64, group=8)["group"] == 1


def test_fast_engine_grows_its_capacity_and_stays_exact_with_a_wide_kernel(monkeypatch):
    # sigma of the order of the whole space: every particle needs every superblock and block,
    # far beyond the (here tiny) starting capacities, so segments are redone with larger ones
    # and must give the same result
    space = ReflectionSpace(2, 0.3)
    rng = np.random.default_rng(1)
    votes = np.asarray(space.pair_votes(rng.uniform(-1, 1, size=(200, 2)), 2000, 0)[0])
    init = votes[:64]
    sched = L.Schedule(sigmas=(0.6, 0.4), steps_per_level=4, step_size=0.3, n_refine=2)
    key = jax.random.PRNGKey(2)
    L._CAPACITY.clear()
    monkeypatch.setattr(L, "_START_SHARE", {2: (1e-3, 1e-3)})
    exact = L.annealed_langevin(space, votes, init, sched, key, engine="exact")
    fast = L.annealed_langevin(space, votes, init, sched, key, segment=3, vote_block=32, chunk=4)
    assert fast.stats["redone_segments"] >= 1
    assert fast.stats["group"] == 8
    # both rounds overflowed: 64 particles x 8 superblocks, 64 x 64 blocks
    assert fast.stats["capacity"][0] >= 64 * 8 and fast.stats["capacity"][1] >= 64 * 64
    np.testing.assert_allclose(fast.particles, exact.particles, atol=2e-4)
    # a second run starts from the grown capacity (no redo) and gives the very same particles
    again = L.annealed_langevin(space, votes, init, sched, key, segment=3, vote_block=32, chunk=4)
    assert again.stats["redone_segments"] == 0
    assert again.stats["capacity"] == fast.stats["capacity"]
    np.testing.assert_array_equal(again.particles, fast.particles)


def test_materialized_keeps_values_and_its_loop():
    # the identity on non-negative ints, for any count >= 0, and a loop XLA keeps (the point of
    # it: consumers read one buffer instead of each recomputing the producer)
    a = np.array([[0, 3, 4], [1, 2, 0]], np.int32)
    for count in (0, 1, 12345):
        got = L._materialized(jax.numpy.asarray(a), jax.numpy.int32(count))
        np.testing.assert_array_equal(np.asarray(got), a)

    def f(x, count):
        kind = L._materialized(jax.numpy.where(x * x > 0.5, 1, 0), count)
        return jax.numpy.cumsum(kind), kind[::-1] * 2

    hlo = jax.jit(f).lower(jax.numpy.ones(16), jax.numpy.int32(3)).compile().as_text()
    assert " while(" in hlo


def test_running_count_and_pair_listing_match_numpy():
    rng = np.random.default_rng(4)
    for n in (1, 63, 64, 4095, 4097, 20000):
        flags = rng.random(n) < 0.3
        got = np.asarray(L._running_count(jax.numpy.asarray(flags)))
        np.testing.assert_array_equal(got, np.cumsum(flags))
    mask = rng.random((37, 50)) < 0.2
    rows, cols = np.nonzero(mask)
    for size in (8, len(rows), len(rows) + 40):  # overflowing, exact and roomy
        r, c, used, count = (np.asarray(a) for a in L._list_pairs(jax.numpy.asarray(mask), size))
        assert count == len(rows)
        k = min(size, len(rows))
        np.testing.assert_array_equal(r[:k], rows[:k])
        np.testing.assert_array_equal(c[:k], cols[:k])
        assert used[:k].all() and not used[k:].any()
        assert (np.diff(r) >= 0).all() and (r[k:] == 36).all() and (c[k:] == 0).all()


@pytest.mark.parametrize("dim", [2, 3])
def test_straight_test_only_passes_boxes_every_segment_to_which_clears_the_ball(dim):
    # where `_sees_straight` says so, the outside term of every point of the box is |x - y|
    k = 0.4
    rng = np.random.default_rng(dim)
    x = rng.normal(size=(60, dim))
    x *= (k + rng.exponential(0.2, size=(60, 1))) / np.linalg.norm(x, axis=1, keepdims=True)
    centre = rng.normal(size=(80, dim))
    centre *= (k + rng.exponential(0.3, size=(80, 1))) / np.linalg.norm(centre, axis=1,
                                                                          keepdims=True)
    half = rng.uniform(0.005, 0.15, size=(80, dim))
    lo, hi = (centre - half).astype(np.float32), (centre + half).astype(np.float32)
    box_r = np.linalg.norm(np.maximum(0, np.maximum(lo, -hi)), axis=1)
    xs = [jax.numpy.asarray(x[:, i, None], jax.numpy.float32) for i in range(dim)]
    seen = np.asarray(L._sees_straight(
        xs, np.linalg.norm(x, axis=1, keepdims=True).astype(np.float32),
        list(lo.T[:, None]), list(hi.T[:, None]), box_r[None].astype(np.float32), k))
    assert 0.05 < seen.mean() < 0.95  # both answers occur, so the check below means something
    # points of each box (corners and random points), projected out of the ball like votes
    u = rng.uniform(size=(80, 30, dim))
    u[:, : 2**dim] = np.array(np.meshgrid(*[[0, 1]] * dim)).reshape(dim, -1).T[: 30]
    pts = lo[:, None] + u * (hi - lo)[:, None]
    r = np.linalg.norm(pts, axis=-1, keepdims=True)
    inside_ok = (r >= k).squeeze(-1)
    i, j = np.nonzero(seen)
    xx = np.repeat(x[i][:, None], 30, axis=1).reshape(-1, dim)
    yy = pts[j].reshape(-1, dim)
    keep = inside_ok[j].reshape(-1)
    d_out = np.asarray(space.outside_distance(xx[keep], yy[keep], k))
    np.testing.assert_allclose(d_out, np.linalg.norm(xx[keep] - yy[keep], axis=1), atol=2e-5)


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
    small, big = L.vote_blocks(votes[:600], 64, L.GROUP), L.vote_blocks(votes, 64, L.GROUP)
    padded = L._pad_blocks(small, len(big["valid"]), big["valid"].shape[1])
    assert padded["points"].shape == big["points"].shape
    assert padded["valid"].sum() == 600
    assert np.all(padded["lo"][len(small["valid"]):] == L._PARKED)
