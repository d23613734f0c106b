import jax
import jax.numpy as jnp
import numpy as np
import pytest
from premetric_forms import K, outside_points, run, segment_clearance

from symlib import space
from symlib.space import EuclideanSpace, ReflectionSpace, TransformationSpace
from symlib.symmetry import reflect_points


def geo(through="paper"):
    return jax.jit(lambda a, b: space.geodesic(a, b, K, through))


# ----------------------------------------------------------------------------- embedding


@pytest.mark.parametrize("dim", [2, 3])
def test_embed_to_plane_reflects_p_onto_q(dim):
    rng = np.random.default_rng(0)
    sp = ReflectionSpace(dim, K)
    p, q = rng.uniform(-1, 1, (200, dim)), rng.uniform(-1, 1, (200, dim))
    t = np.asarray(sp.embed(p, q))
    assert np.all(np.linalg.norm(t, axis=1) >= K * (1 - 1e-6))
    normals, offsets = map(np.asarray, sp.to_plane(t))
    assert np.all(offsets >= 0)
    for i in range(len(p)):
        image = reflect_points(p[i][None], normals[i], offsets[i])[0]
        np.testing.assert_allclose(image, q[i], atol=2e-5)
    np.testing.assert_allclose(t, np.asarray(sp.embed(q, p)), atol=1e-6)


def test_embed_known_values_and_antipodal_identification_at_l0():
    sp = ReflectionSpace(2, 0.5)
    # the plane x = 1 (n = e_x, l = 1): T = (1 + 0.5) e_x
    np.testing.assert_allclose(sp.embed([2.0, 3.0], [0.0, 3.0]), [1.5, 0.0], atol=1e-6)
    # the plane x = -1 from the other side: n = -e_x, l = 1 -> T = -1.5 e_x
    np.testing.assert_allclose(sp.embed([-2.0, 3.0], [0.0, 3.0]), [-1.5, 0.0], atol=1e-6)
    # l = 0: on the sphere, and the swapped pair gives the antipode (the same plane)
    a, b = np.array([1.0, 0.2]), np.array([-1.0, 0.2])
    t1, t2 = np.asarray(sp.embed(a, b)), np.asarray(sp.embed(b, a))
    np.testing.assert_allclose(np.linalg.norm(t1), 0.5, atol=1e-6)
    np.testing.assert_allclose(t1, -t2, atol=1e-6)
    assert float(sp.geodesic(t1, t2)) < 1e-6


def test_embed_degenerate_pair_is_finite_and_pair_votes_drop_it():
    sp = ReflectionSpace(3, K)
    t = np.asarray(sp.embed(np.ones((4, 3)), np.ones((4, 3))))
    assert np.all(np.isfinite(t))
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), K, atol=1e-6)
    pts = np.array([[0.0, 0, 0], [0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]])
    votes, pairs = sp.pair_votes(pts, 100, seed=0)
    assert len(votes) == 5 and not np.any((pairs[:, 0] == 0) & (pairs[:, 1] == 1))


def test_pair_votes_uniform_distinct_deterministic():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(200, 2))
    sp = ReflectionSpace(2, K)
    votes, pairs = sp.pair_votes(pts, 5000, seed=7)
    votes2, pairs2 = sp.pair_votes(pts, 5000, seed=7)
    np.testing.assert_array_equal(pairs, pairs2)
    np.testing.assert_array_equal(np.asarray(votes), np.asarray(votes2))
    assert votes.dtype == jnp.float32 and votes.shape == (5000, 2) and pairs.shape == (5000, 2)
    assert np.all(pairs[:, 0] < pairs[:, 1]) and pairs.max() < 200
    assert len({tuple(p) for p in pairs}) == 5000
    np.testing.assert_allclose(votes, sp.embed(pts[pairs[:, 0]], pts[pairs[:, 1]]), atol=1e-6)
    # every index appears about equally often (5000 * 2 / 200 = 50 times; a loose 6-sigma band)
    counts = np.bincount(pairs.ravel(), minlength=200)
    assert counts.min() > 50 - 6 * 7 and counts.max() < 50 + 6 * 7
    other = sp.pair_votes(pts, 5000, seed=8)[1]
    assert not np.array_equal(pairs, other)


def test_local_pairs_stay_in_neighbourhoods_and_give_a_part_its_votes():
    # a large square and a small one far apart: the small square's own axis x = 5 holds 1/5 of
    # the points, so uniform pairs vote for it about (1/5)^2 of the time and local pairs ~1/5
    rng = np.random.default_rng(0)
    big = rng.uniform(-1, 1, size=(800, 2))
    small = rng.uniform(-0.2, 0.2, size=(200, 2)) + [5.0, 0.0]
    pts = np.concatenate([big, small])
    sp = ReflectionSpace(2, K)
    n_local = round(0.5 * 4000)
    votes, pairs = sp.pair_votes(pts, 4000, seed=1, local_share=0.5)
    assert len(pairs) == 4000 and np.all(pairs[:, 0] < pairs[:, 1])
    again = sp.pair_votes(pts, 4000, seed=1, local_share=0.5)[1]
    np.testing.assert_array_equal(pairs, again)
    # the uniform part is the first 2000 distinct pairs; each local pair lies within the
    # distance from its first point to that point's 100th nearest neighbour (10% of 1000)
    local = pairs[-n_local:]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    n_near = round(space.NEIGHBOURHOOD_SHARE * len(pts))  # ranks 0 (the point) to n_near - 1
    reach = np.sort(d, axis=1)[:, n_near - 1]
    gap = d[local[:, 0], local[:, 1]]
    assert np.all((gap <= reach[local[:, 0]] + 1e-9) | (gap <= reach[local[:, 1]] + 1e-9))
    in_small = pts[:, 0] > 4
    both_uniform = np.mean(in_small[pairs[:2000, 0]] & in_small[pairs[:2000, 1]])
    both_local = np.mean(in_small[local[:, 0]] & in_small[local[:, 1]])
    assert both_uniform < 0.08 and both_local > 0.15
    # the votes are the embeddings of the pairs
    np.testing.assert_allclose(votes, sp.embed(pts[pairs[:, 0]], pts[pairs[:, 1]]), atol=1e-6)
    # no local share: the pairs of before
    np.testing.assert_array_equal(sp.pair_votes(pts, 4000, seed=1)[1],
                                  sp.pair_votes(pts, 4000, seed=1, local_share=0.0)[1])
    for bad, error in ((-0.1, ValueError), (1.5, ValueError), (True, TypeError),
                       ("half", TypeError)):
        with pytest.raises(error, match="local_share"):
            sp.pair_votes(pts, 100, seed=0, local_share=bad)
    # fewer possible pairs than asked for: all of them
    assert len(sp.pair_votes(pts[:10], 1000, seed=0)[0]) == 45


# ----------------------------------------------------------------------------- walk


@pytest.mark.parametrize("dim", [2, 3])
def test_walk_stays_outside_and_is_a_straight_move_when_possible(dim):
    rng = np.random.default_rng(11)
    x = outside_points(rng, 3000, dim, radius=0.8)
    v = rng.normal(size=x.shape) * rng.choice([0.01, 0.3, 3.0, 30.0], size=(len(x), 1))
    out = run(lambda a, b: space.walk(a, b, K), x, v)
    assert np.all(np.isfinite(out)) and np.all(np.linalg.norm(out, axis=1) >= K)
    straight = segment_clearance(x, x + v) >= K
    assert 0.1 < straight.mean() < 0.99
    np.testing.assert_allclose(out[straight], (x + v)[straight], atol=1e-5 * (1 + 30))


def test_walk_known_answers_across_the_seam():
    sp = ReflectionSpace(2, 1.0)
    # the plane x = 1 moved by -4 along its normal becomes x = -3, i.e. T = -(1 + 3) e_x
    np.testing.assert_allclose(sp.walk([2.0, 0.0], [-4.0, 0.0]), [-4.0, 0.0], atol=1e-6)
    # entering from the sphere itself, and a move much longer than the diameter
    np.testing.assert_allclose(sp.walk([1.0, 0.0], [-0.5, 0.0]), [-1.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(sp.walk([3.0, 0.0], [-100.0, 0.0]), [-99.0, 0.0], atol=1e-4)
    # the tangential part of the remaining move flips: hit (1, 0) with 0.5 (-1, 1) left
    np.testing.assert_allclose(sp.walk([1.5, -0.5], [-1.0, 1.0]), [-1.5, -0.5], atol=1e-6)
    # any k: k = 0.25, x = 0.75 e_y, v = -e_y -> l: 0.5 -> -0.5, T = -0.75 e_y
    np.testing.assert_allclose(ReflectionSpace(2, 0.25).walk([0.0, 0.75], [0.0, -1.0]),
                               [0.0, -0.75], atol=1e-6)


def test_walk_crossing_agrees_with_the_plane_moving_through_the_origin():
    # to first order, past the seam the straight move p = x + s v continues as the plane with
    # normal p/|p| and negative offset |p| - k, whose embedding is -(2k - |p|) p/|p|
    rng = np.random.default_rng(12)
    for dim in (2, 3):
        m = rng.normal(size=(200, dim))
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        v = rng.normal(size=(200, dim))
        v -= (np.sum(v * m, axis=1) + 1.0)[:, None] * m  # radial part -1 (inwards), any tangent
        v *= 1e-3 / np.linalg.norm(v, axis=1, keepdims=True)
        x = K * m - 0.4 * v  # hits the sphere at K m after 40% of the move
        p = x + v
        rp = np.linalg.norm(p, axis=1, keepdims=True)
        expect = -(2 * K - rp) * p / rp
        out = run(lambda a, b: space.walk(a, b, K), x, v)
        assert np.all(np.linalg.norm(p, axis=1) < K)
        np.testing.assert_allclose(out, expect, atol=2e-5)


@pytest.mark.parametrize("through", ["paper", "valid"])
@pytest.mark.parametrize("dim", [2, 3])
def test_geodesic_of_a_small_walk_is_its_length(dim, through):
    rng = np.random.default_rng(13)
    x = outside_points(rng, 2000, dim, radius=0.45)
    v = rng.normal(size=x.shape) * 0.03
    out = run(lambda a, b: space.walk(a, b, K), x, v)
    crossed = segment_clearance(x, x + v) < K
    assert crossed.sum() > 30
    d = run(geo(through), x, out)
    length = np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(d, length, rtol=0.03, atol=1e-5)
    np.testing.assert_allclose(d[crossed], length[crossed], rtol=1e-3, atol=2e-6)


def test_repeated_small_walks_close_a_loop_through_the_seam():
    # radially in through the seam to the antipodal side, then half way around the circle back
    sp = ReflectionSpace(2, K)
    start = np.array([K + 0.5, 0.0], np.float32)
    walk = jax.jit(sp.walk)
    x = jnp.asarray(start)
    for _ in range(100):
        x = walk(x, jnp.array([-0.01, 0.0]))
    np.testing.assert_allclose(x, [-(K + 0.5), 0.0], atol=1e-4)
    radius = K + 0.5
    for i in range(1, 201):
        angle = np.pi + np.pi * i / 200
        target = radius * np.array([np.cos(angle), np.sin(angle)])
        x = walk(x, jnp.asarray(target, jnp.float32) - x)
    np.testing.assert_allclose(x, start, atol=1e-4)
    # and a full turn of tangent steps returns close to the start (outward drift O(step))
    n = 4000

    def step(_, x):
        tangent = jnp.array([-x[1], x[0]]) / jnp.linalg.norm(x)
        return space.walk(x, tangent * (2 * jnp.pi * radius / n), K)

    x = jax.lax.fori_loop(0, n, step, jnp.asarray(start))
    assert np.linalg.norm(np.asarray(x) - start) < 0.03


def test_walk_inside_jit_and_from_inside_the_ball():
    sp = ReflectionSpace(3, K)
    x = jnp.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    v = jnp.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    out = np.asarray(jax.jit(lambda a, b: sp.walk(a, b))(x, v))
    assert np.all(np.isfinite(out)) and np.all(np.linalg.norm(out, axis=1) >= K)
    np.testing.assert_allclose(out[1], [-(K + 1.0), 0, 0], atol=1e-6)


# ----------------------------------------------------------------------------- interface


def test_spaces_follow_the_protocol_and_are_jit_static():
    sp = ReflectionSpace(2, K)
    assert isinstance(sp, TransformationSpace)
    assert isinstance(EuclideanSpace(2), TransformationSpace)
    assert hash(sp) == hash(ReflectionSpace(2, K)) and sp != ReflectionSpace(2, K, "valid")

    @jax.jit
    def inner(a, b):
        return sp.geodesic_and_grad(a, b)

    f = jax.jit(lambda s, a, b: s.geodesic(a, b), static_argnums=0)
    a, b = np.array([[0.6, 0.1]]), np.array([[-0.2, 0.9]])
    d, g = inner(a, b)
    np.testing.assert_allclose(f(sp, a, b), d)
    np.testing.assert_allclose(space.geodesic_and_grad(a, b, K)[1], g, atol=1e-6)
    with pytest.raises(ValueError, match="x"):
        inner(np.ones((1, 3)), np.ones((1, 2)))


def test_euclidean_space():
    sp = EuclideanSpace(3)
    x, y = np.array([[1.0, 2.0, 2.0], [1.0, 1.0, 1.0]]), np.array([[0.0, 0.0, 0.0], [1.0, 1, 1]])
    d, g = sp.geodesic_and_grad(x, y)
    np.testing.assert_allclose(d, [3.0, 0.0])
    np.testing.assert_allclose(g, [[1 / 3, 2 / 3, 2 / 3], [0, 0, 0]], atol=1e-6)
    np.testing.assert_allclose(sp.grad_geodesic(x, y), g)
    np.testing.assert_allclose(sp.geodesic(x, y), d)
    np.testing.assert_allclose(sp.walk(x, y), x + y)
    np.testing.assert_allclose(sp.embed(x, y), y - x)
    votes, pairs = sp.pair_votes(np.eye(3), 10, seed=0)
    np.testing.assert_allclose(votes, np.eye(3)[pairs[:, 1]] - np.eye(3)[pairs[:, 0]])
    auto = jax.vmap(jax.grad(lambda a, b: sp.geodesic(a, b)))(jnp.asarray(x[:1]),
                                                              jnp.asarray(y[:1]))
    np.testing.assert_allclose(auto, g[:1], atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, name, error",
    [
        (dict(dim=4, k=K), "dim", ValueError),
        (dict(dim=True, k=K), "dim", ValueError),
        (dict(dim=2, k=0.0), "k", ValueError),
        (dict(dim=2, k=-1.0), "k", ValueError),
        (dict(dim=2, k=float("nan")), "k", ValueError),
        (dict(dim=2, k="0.3"), "k", TypeError),
        (dict(dim=2, k=K, through="straight"), "through", ValueError),
    ],
)
def test_bad_space_parameters(kwargs, name, error):
    with pytest.raises(error, match=name):
        ReflectionSpace(**kwargs)


def test_bad_inputs_name_the_argument():
    sp = ReflectionSpace(2, K)
    good = np.ones((3, 2))
    with pytest.raises(ValueError, match="x"):
        sp.geodesic(np.ones((3, 3)), good)
    with pytest.raises(ValueError, match="y"):
        sp.geodesic_and_grad(good, np.ones(3))
    with pytest.raises(ValueError, match="x, y"):
        sp.geodesic(np.ones((3, 2)), np.ones((4, 2)))
    with pytest.raises(ValueError, match="v"):
        sp.walk(good, np.full((3, 2), np.nan))
    with pytest.raises(ValueError, match="x"):
        sp.grad_geodesic(np.full((3, 2), np.inf), good)
    with pytest.raises(ValueError, match="q"):
        sp.embed(good, np.ones((3, 3)))
    with pytest.raises(TypeError, match="x"):
        sp.to_plane(np.array([["a", "b"]]))
    with pytest.raises(ValueError, match="points"):
        sp.pair_votes(np.ones((5, 2)), 3, seed=0)
    with pytest.raises(ValueError, match="points"):
        sp.pair_votes(np.ones((1, 2)), 3, seed=0)
    with pytest.raises(ValueError, match="points"):
        sp.pair_votes(np.ones((4, 2, 2)), 3, seed=0)
    with pytest.raises(ValueError, match="points"):
        sp.pair_votes(np.ones((4, 3)), 3, seed=0)
    with pytest.raises(ValueError, match="n_pairs"):
        sp.pair_votes(np.eye(2), 0, seed=0)
    with pytest.raises(TypeError, match="seed"):
        sp.pair_votes(np.eye(2), 1, seed=0.5)
    with pytest.raises(ValueError, match="through"):
        space.geodesic(good, good, K, through="nope")
    with pytest.raises(ValueError, match="dim"):
        EuclideanSpace(1)


