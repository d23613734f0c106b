import jax
import numpy as np
import pytest

from symlib import blocks as B
from symlib import engine as E
from symlib import langevin as L
from symlib import premetric
from symlib.space import ReflectionSpace


def test_vote_blocks_hold_every_vote_once_inside_their_boxes():
    votes = np.random.default_rng(3).normal(size=(1000, 3)).astype(np.float32)
    blocks = B.vote_blocks(votes, block=16)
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
    blocks = B.vote_blocks(votes, block=block, group=group)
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
        np.testing.assert_array_equal(B._stable_argsort(key, axis=axis),
                                      np.argsort(key, axis=axis, kind="stable"))


def test_vote_blocks_groups_are_subtrees_with_disjoint_boxes():
    votes = np.random.default_rng(5).normal(size=(5000, 2)).astype(np.float32)
    blocks = B.vote_blocks(votes, block=64, group=8)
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
    assert B.vote_blocks(votes[:300], block=64, group=8)["group"] == 1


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
    monkeypatch.setattr(E, "_START_SHARE", {2: (1e-3, 1e-3)})
    exact = L.annealed_langevin(space, votes, init, sched, key, engine="exact")
    fast = L.annealed_langevin(space, votes, init, sched, key, segment=3, vote_block=32, chunk=4)
    assert fast.stats["redone_segments"] >= 1
    assert fast.stats["group"] == 8
    # both rounds overflowed: the 64 particles walk in two groups, each with room for its 32
    # particles x 8 superblocks and 32 x 64 blocks
    assert fast.stats["particle_groups"] == 2
    assert fast.stats["capacity"][0] >= 32 * 8 and fast.stats["capacity"][1] >= 32 * 64
    np.testing.assert_allclose(fast.particles, exact.particles, atol=2e-4)
    # a second run handed the grown capacity redoes nothing and gives the very same particles
    again = L.annealed_langevin(space, votes, init, sched, key, segment=3, vote_block=32, chunk=4,
                                capacity=fast.stats["capacity"])
    assert again.stats["redone_segments"] == 0
    assert again.stats["capacity"] == fast.stats["capacity"]
    np.testing.assert_array_equal(again.particles, fast.particles)


@pytest.mark.parametrize("n_particles", [64, 77])
def test_particle_groups_walk_the_particles_one_walk_walks(monkeypatch, n_particles):
    # the groups run in threads, each with its own pair lists and capacities; the particles'
    # noise is keyed by their index, so splitting them changes nothing but the order in which a
    # particle's votes are summed: the same particles and trajectory up to float rounding (77:
    # the second group pads with a copy of its last particle)
    space = ReflectionSpace(2, 0.3)
    rng = np.random.default_rng(4)
    votes = np.asarray(space.pair_votes(rng.uniform(-1, 1, size=(300, 2)), 3000, 0)[0])
    init = votes[rng.choice(len(votes), n_particles, replace=False)]
    sched = L.Schedule(sigmas=(0.1, 0.05), steps_per_level=12, step_size=0.5, n_refine=6)
    key = jax.random.PRNGKey(5)
    split = L.annealed_langevin(space, votes, init, sched, key, segment=5, record_every=1)
    assert split.stats["particle_groups"] == 2
    half = -(-n_particles // 2)
    assert [len(g) for g in E._particle_groups(n_particles)] == [half, half]
    monkeypatch.setattr(E, "SPLIT_FROM", 10**6)
    whole = L.annealed_langevin(space, votes, init, sched, key, segment=5, record_every=1)
    assert whole.stats["particle_groups"] == 1
    assert split.particles.shape == (n_particles, 2)
    assert split.trajectory.shape == whole.trajectory.shape == (30, n_particles, 2)
    # the walk moved the particles (the comparison is not of the start points)
    assert np.abs(whole.particles - init).max() > 1e-3
    np.testing.assert_allclose(split.particles, whole.particles, atol=1e-5)
    np.testing.assert_allclose(split.trajectory, whole.trajectory, atol=1e-5)
    assert split.stats["pair_steps"] >= whole.stats["pair_steps"]


def test_capacities_are_few_powers_of_two_holding_what_they_must():
    # each capacity value is a compiled program: 256 and `chunk` times a power of two
    for n in (0, 1, 255, 256, 257, 5000, 7169, 8192, 8193, 1e6):
        sup, pairs = E._round_super(n), E._round_capacity(n, 1024)
        assert sup >= n and pairs >= n
        assert sup % 256 == 0 and (sup // 256) & (sup // 256 - 1) == 0
        assert pairs % 1024 == 0 and (pairs // 1024) & (pairs // 1024 - 1) == 0
        assert sup < 2 * max(n, 256) and pairs < 2 * max(n, 1024)


def test_a_default_2d_detection_fits_its_starting_capacity():
    # the busiest letter of the measured ones at the defaults, and a second seed: no segment is
    # redone, so both run the one compiled program (a new capacity compiles for seconds)
    import symlib
    from symlib.shapes import glyph_points

    points = glyph_points("W", n=2000)
    stats = [symlib.detect(points, seed=s).params["engine_stats"] for s in (0, 1)]
    for st in stats:
        assert st["redone_segments"] == 0
        assert all(b <= c for b, c in zip(st["busiest"], st["capacity"], strict=True))
        assert 0 < st["busiest_share"][0] <= 1 and 0 < st["busiest_share"][1] <= 1
    assert stats[0]["capacity"] == stats[1]["capacity"]


def test_materialized_keeps_values_alone_and_inside_jit():
    # the identity on non-negative ints, for any count >= 0, also under jit with two consumers
    a = np.array([[0, 3, 4], [1, 2, 0]], np.int32)
    for count in (0, 1, 12345):
        got = E._materialized(jax.numpy.asarray(a), jax.numpy.int32(count))
        np.testing.assert_array_equal(np.asarray(got), a)

    def f(x, count):
        kind = E._materialized(jax.numpy.where(x * x > 0.5, 1, 0), count)
        return jax.numpy.cumsum(kind), kind[::-1] * 2

    x = np.linspace(-1, 1, 16, dtype=np.float32)
    kind = np.where(x * x > 0.5, 1, 0)
    total, mirrored = jax.jit(f)(x, jax.numpy.int32(3))
    np.testing.assert_array_equal(np.asarray(total), np.cumsum(kind))
    np.testing.assert_array_equal(np.asarray(mirrored), kind[::-1] * 2)


def test_running_count_and_pair_listing_match_numpy():
    rng = np.random.default_rng(4)
    for n in (1, 63, 64, 4095, 4097, 20000):
        flags = rng.random(n) < 0.3
        got = np.asarray(E._running_count(jax.numpy.asarray(flags)))
        np.testing.assert_array_equal(got, np.cumsum(flags))
    mask = rng.random((37, 50)) < 0.2
    rows, cols = np.nonzero(mask)
    for size in (8, len(rows), len(rows) + 40):  # overflowing, exact and roomy
        r, c, used, count = (np.asarray(a) for a in E._list_pairs(jax.numpy.asarray(mask), size))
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
    seen = np.asarray(E._sees_straight(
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
    d_out = np.asarray(premetric.outside_distance(xx[keep], yy[keep], k))
    np.testing.assert_allclose(d_out, np.linalg.norm(xx[keep] - yy[keep], axis=1), atol=2e-5)
