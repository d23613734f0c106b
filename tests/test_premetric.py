import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from premetric_forms import (
    K,
    outside_and_grad,
    outside_points,
    run,
    segment_clearance,
    term_and_grad,
    through_and_grad,
)
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from symlib import premetric
from symlib.space import ReflectionSpace

SETTINGS = settings(max_examples=25, deadline=None)


@functools.partial(jax.jit, static_argnames="through")
def parts(a, b, through):
    """Everything a test may want, in one compilation per (through, dim, dtype)."""
    d, g = premetric.geodesic_and_grad(a, b, K, through)
    return {"d": d, "g": g, "geo": premetric.geodesic(a, b, K, through),
            "out": premetric.outside_distance(a, b, K),
            "thr": premetric.through_distance(a, b, K, through)}


def geo(through="paper"):
    return lambda a, b: parts(a, b, through)["d"]


def through_term(through="paper"):
    return lambda a, b: parts(a, b, through)["thr"]


def outside(a, b):
    return parts(a, b, "paper")["out"]


def fused(through="paper"):
    return lambda a, b: (lambda p: (p["d"], p["g"]))(parts(a, b, through))


AUTODIFF = {m: jax.jit(jax.vmap(jax.grad(lambda a, b, m=m: premetric.geodesic(a, b, K, m))))
            for m in ("paper",)}

def sphere_samples(dim, k, n):
    if dim == 2:
        th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return k * np.c_[np.cos(th), np.sin(th)]
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5**0.5) * i
    return k * np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]


def brute_through(x, y, k, z):
    return np.array([np.min(np.linalg.norm(a - z, axis=1) + np.linalg.norm(b + z, axis=1))
                     for a, b in zip(x, y, strict=True)])


def visibility_shortest_path(x, y, k, n=1500):
    """Shortest path x -> y outside the open disc: Dijkstra on a visibility graph in 2D."""
    circle = sphere_samples(2, k, n)
    nodes = np.vstack([circle, x, y])
    m = len(nodes)
    # adjacent circle points (their chord dips by k (1 - cos(pi/n)), below the visibility slack)
    rows = [np.arange(n), np.arange(n)]
    cols = [np.roll(np.arange(n), -1), np.roll(np.arange(n), 1)]
    slack = k * np.cos(np.pi / n) - 1e-12
    for src in (n, n + 1):
        vis = segment_clearance(np.repeat(nodes[src][None], m, 0), nodes) >= slack
        vis[src] = False
        rows.append(np.full(vis.sum(), src))
        cols.append(np.nonzero(vis)[0])
    r, c = np.concatenate(rows), np.concatenate(cols)
    w = np.linalg.norm(nodes[r] - nodes[c], axis=1)
    graph = coo_matrix((w, (r, c)), shape=(m, m)).tocsr()
    graph = graph.maximum(graph.T)
    return dijkstra(graph, indices=n, directed=False)[n + 1]


def random_rotation(rng, dim):
    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    return q * np.sign(np.diag(r))


# ----------------------------------------------------------------------------- premetric


@pytest.mark.parametrize("dim", [2, 3])
def test_through_term_matches_dense_sphere_sampling(dim):
    rng = np.random.default_rng(1)
    x, y = outside_points(rng, 100, dim), outside_points(rng, 100, dim)
    # include points close to the sphere, where the Alhazen problem is hardest
    x[:25] *= (K * (1 + rng.uniform(1e-4, 0.05, 25)) / np.linalg.norm(x[:25], axis=1))[:, None]
    z = sphere_samples(dim, K, 50_000 if dim == 2 else 200_000)
    brute = brute_through(x, y, K, z)
    ours = run(through_term(), x, y)
    assert np.all(ours <= brute + 1e-5)  # a true minimum is never above a sampled one
    np.testing.assert_allclose(ours, brute, atol=1e-3 if dim == 3 else 1e-4)


def test_outside_term_matches_visibility_graph_2d():
    rng = np.random.default_rng(2)
    x, y = outside_points(rng, 25, 2), outside_points(rng, 25, 2)
    ours = run(outside, x, y)
    brute = np.array([visibility_shortest_path(a, b, K) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(ours, brute, atol=1e-3)
    assert np.any(ours > np.linalg.norm(x - y, axis=1) + 1e-2)  # some paths wrap the disc


def test_outside_term_in_3d_reduces_to_the_plane_of_x_and_y():
    rng = np.random.default_rng(4)
    x2, y2 = outside_points(rng, 20, 2), outside_points(rng, 20, 2)
    brute = np.array([visibility_shortest_path(a, b, K) for a, b in zip(x2, y2, strict=True)])
    rot = random_rotation(rng, 3)
    x3, y3 = np.c_[x2, np.zeros(20)] @ rot.T, np.c_[y2, np.zeros(20)] @ rot.T
    np.testing.assert_allclose(run(outside, x3, y3), brute, atol=1e-3)
    sp = ReflectionSpace(3, K)
    np.testing.assert_allclose(sp.geodesic(x3, y3), ReflectionSpace(2, K).geodesic(x2, y2),
                               atol=1e-5)


def test_geodesic_is_euclidean_when_segment_clears_and_through_is_longer():
    rng = np.random.default_rng(5)
    x, y = outside_points(rng, 2000, 2), outside_points(rng, 2000, 2)
    clear = segment_clearance(x, y) >= K
    thr = run(through_term(), x, y)
    euclid = np.linalg.norm(x - y, axis=1)
    sel = clear & (thr > euclid)
    assert sel.sum() > 500
    np.testing.assert_allclose(run(geo(), x, y)[sel], euclid[sel], atol=2e-6)


@pytest.mark.parametrize("through", premetric.THROUGH_MODES)
def test_zero_diagonal_and_antipodes_of_the_sphere(through):
    rng = np.random.default_rng(6)
    for dim in (2, 3):
        x = outside_points(rng, 50, dim)
        assert np.all(run(geo(through), x, x) < 1e-6)
        z = rng.normal(size=(50, dim))
        z *= K / np.linalg.norm(z, axis=1, keepdims=True)
        assert np.all(run(geo(through), z, -z) < 1e-5)


@st.composite
def pair_of_points(draw, dim):
    coords = st.floats(-2.0, 2.0, allow_nan=False, width=32)
    x = np.array(draw(st.lists(coords, min_size=dim, max_size=dim)))
    y = np.array(draw(st.lists(coords, min_size=dim, max_size=dim)))
    # push points inside the ball onto or beyond the sphere
    for p in (x, y):
        r = np.linalg.norm(p)
        if r < K:
            p[:] = (p / r if r > 0 else np.eye(dim)[0]) * K * draw(st.floats(1.0, 3.0))
    return x, y


@pytest.mark.parametrize("dim", [2, 3])
def test_properties_symmetric_lower_bound_paper_le_valid_le_fixed(dim):
    @SETTINGS
    @given(pair_of_points(dim))
    def check(pair):
        x, y = pair
        d = {m: run(geo(m), x[None], y[None])[0] for m in premetric.THROUGH_MODES}
        assert np.isfinite(list(d.values())).all()
        for m in ("paper", "valid"):
            assert abs(d[m] - run(geo(m), y[None], x[None])[0]) <= 1e-5 * (1 + d[m])
        bound = min(np.linalg.norm(x - y), np.linalg.norm(x + y))
        assert d["paper"] >= bound - 1e-5
        assert d["valid"] >= d["paper"] - 1e-5
        assert d["fixed"] >= d["paper"] - 1e-5
        assert d["paper"] <= run(outside, x[None], y[None])[0] + 1e-6
        g = run(fused(), x[None], y[None])[1][0]
        # a unit vector up to float32 rounding of its normalisation (found: 1 + 1.6e-5)
        assert np.all(np.isfinite(g)) and np.linalg.norm(g) <= 1 + 1e-4

    check()


def test_paper_and_valid_differ_when_a_leg_crosses_the_ball():
    eps = 0.01
    x, y = np.array([K + eps, 0.0]), np.array([0.0, -(K + eps)])
    # the segment x -> -y passes through the ball: paper takes |x + y|, valid goes around
    assert segment_clearance(x, -y) < K
    paper = float(premetric.geodesic(x, y, K, "paper"))
    valid = float(premetric.geodesic(x, y, K, "valid"))
    assert paper == pytest.approx(np.linalg.norm(x + y), abs=1e-6)
    tangent = np.sqrt((K + eps) ** 2 - K**2)
    around = 2 * tangent + K * (np.pi / 2 - 2 * np.arccos(K / (K + eps)))
    assert valid == pytest.approx(around, abs=1e-5)
    assert valid > paper + 0.03


def test_paper_and_valid_agree_where_the_segment_to_minus_y_clears():
    rng = np.random.default_rng(7)
    for dim in (2, 3):
        x = outside_points(rng, 3000, dim, radius=0.6)
        y = outside_points(rng, 3000, dim, radius=0.6)
        paper, valid = run(geo("paper"), x, y), run(geo("valid"), x, y)
        assert np.all(valid >= paper - 1e-6)
        clear = segment_clearance(x, -y) >= K
        np.testing.assert_allclose(valid[clear], paper[clear], atol=1e-6)
        differ = valid > paper + 1e-4
        assert differ.any() and not np.any(differ & clear)


def test_fixed_z_over_estimates_for_a_sizeable_share():
    rng = np.random.default_rng(8)
    x, y = outside_points(rng, 5000, 2), outside_points(rng, 5000, 2)
    paper, fixed = run(geo("paper"), x, y), run(geo("fixed"), x, y)
    assert np.all(fixed >= paper - 1e-6)
    share = np.mean(fixed > paper + 1e-4)
    assert 0.05 < share < 0.5


DEGENERATE = [
    ([0.5, 0.1], [0.5, 0.1]),  # x = y
    ([K, 0.0], [0.2, 0.7]),  # x on the sphere
    ([0.2, 0.7], [0.0, K]),  # y on the sphere
    ([K, 0.0], [-K, 0.0]),  # antipodes of the sphere
    ([0.0, K], [0.0, K]),  # the same point of the sphere
    ([0.5, 0.0], [0.9, 0.0]),  # parallel
    ([0.5, 0.0], [-0.9, 0.0]),  # antiparallel
    ([0.05, 0.0], [0.9, 0.3]),  # x inside the ball
    ([0.0, 0.0], [0.9, 0.3]),  # x at the origin
    ([0.0, 0.0], [0.0, 0.0]),
]


@pytest.mark.parametrize("dim", [2, 3])
def test_degenerate_inputs_give_finite_values_and_gradients(dim):
    x = np.array([c[0] + [0.0] * (dim - 2) for c in DEGENERATE])
    y = np.array([c[1] + [0.0] * (dim - 2) for c in DEGENERATE])
    for through in premetric.THROUGH_MODES:
        d, g = run(fused(through), x, y)
        assert np.all(np.isfinite(d)) and np.all(np.isfinite(g)), through
        assert np.all(np.linalg.norm(g, axis=1) <= 1 + 1e-5)
        if through in AUTODIFF:
            assert np.all(np.isfinite(run(AUTODIFF[through], x, y))), through
    d = run(geo(), x, y)
    assert d[0] < 1e-6 and d[3] < 1e-6 and d[4] < 1e-6
    # x on the sphere: z = x is optimal, the through term is |x + y|
    thr = run(through_term(), x, y)
    assert thr[1] == pytest.approx(np.linalg.norm(x[1] + y[1]), abs=1e-6)
    # inside the ball: the value at the radial projection onto the sphere (the origin -> k e_0)
    np.testing.assert_allclose(d[7:9], run(geo(), np.tile(K * np.eye(dim)[0], (2, 1)), y[7:9]),
                               atol=1e-6)


def smooth_pairs(rng, n, dim, through):
    """Random pairs away from the premetric's non-smooth set."""
    x, y = outside_points(rng, 4 * n, dim), outside_points(rng, 4 * n, dim)
    d_out, d_thr = run(outside, x, y), run(through_term(through), x, y)
    r1, r2 = np.linalg.norm(x, axis=1), np.linalg.norm(y, axis=1)
    cos = np.sum(x * y, axis=1) / (r1 * r2)
    keep = ((np.abs(d_out - d_thr) > 2e-2) & (np.abs(cos) < 0.995) & (r1 > K + 0.02)
            & (r2 > K + 0.02) & (np.linalg.norm(x - y, axis=1) > 0.02)
            & (np.linalg.norm(x + y, axis=1) > 0.02))
    return x[keep][:n], y[keep][:n]


@pytest.mark.parametrize("through", premetric.THROUGH_MODES)
@pytest.mark.parametrize("dim", [2, 3])
def test_closed_form_gradient_matches_autodiff_and_finite_differences(dim, through):
    rng = np.random.default_rng(9)
    x, y = smooth_pairs(rng, 300, dim, through)
    d, g = run(fused(through), x, y)
    if through in AUTODIFF:  # the others differ only in closed-form branches: FD checks them
        np.testing.assert_allclose(g, run(AUTODIFF[through], x, y), atol=1e-3)
    with jax.enable_x64(True):
        h = 1e-6
        step = h * np.eye(dim)
        fd = np.stack([(run(geo(through), x + e, y) - run(geo(through), x - e, y)) / (2 * h)
                       for e in step], axis=-1)
        d64 = run(geo(through), x, y)
        if through == "paper":
            assert np.linalg.norm(run(fused(through), x, y)[1] - fd, axis=1).max() < 1e-5
    err = np.linalg.norm(g - fd, axis=1) / np.linalg.norm(fd, axis=1)
    assert err.max() < 1e-3
    np.testing.assert_allclose(d, d64, rtol=2e-6, atol=1e-6)  # float32 is accurate to a few ulp


def test_broadcast_shapes_and_jit_of_the_fused_function():
    rng = np.random.default_rng(10)
    x = outside_points(rng, 20, 3)[:, None, :]
    y = outside_points(rng, 30, 3)[None, :, :]
    d, g = jax.jit(premetric.geodesic_and_grad, static_argnames=("through",))(x, y, K)
    assert d.shape == (20, 30) and g.shape == (20, 30, 3) and d.dtype == jnp.float32
    p = run(lambda a, b: parts(a, b, "paper"), np.repeat(x, 30, 1).reshape(-1, 3),
            np.repeat(y, 20, 0).reshape(-1, 3))
    np.testing.assert_array_equal(p["d"], p["geo"])
    np.testing.assert_array_equal(p["d"], np.minimum(p["out"], p["thr"]))
    d_ref = p["d"]
    np.testing.assert_allclose(np.asarray(d).ravel(), d_ref, atol=1e-6)


@pytest.mark.parametrize("through", premetric.THROUGH_MODES)
@pytest.mark.parametrize("dim", [2, 3])
def test_through_term_is_at_least_the_two_heights_the_fast_engine_culls_with(dim, through):
    # ReflectionSpace.ball_radius promises d_thr(x, y) >= (|x| - k) + (|y| - k)
    rng = np.random.default_rng(dim)
    x = rng.normal(size=(4000, dim))
    y = rng.normal(size=(4000, dim))
    # radii from the sphere out to k + 1.5, many near the sphere where the bound is tight
    x *= (K + rng.exponential(0.2, size=(4000, 1))) / np.linalg.norm(x, axis=1, keepdims=True)
    y *= (K + rng.exponential(0.2, size=(4000, 1))) / np.linalg.norm(y, axis=1, keepdims=True)
    thr = run(jax.jit(functools.partial(premetric.through_distance, k=K, through=through)), x, y)
    heights = np.linalg.norm(x, axis=1) + np.linalg.norm(y, axis=1) - 2 * K
    assert (thr >= heights - 1e-5).all()
    assert ReflectionSpace(dim, K).ball_radius == K


@pytest.mark.parametrize("dim", [2, 3])
def test_parts_form_and_polar_parts_of_the_premetric(dim):
    rng = np.random.default_rng(10 + dim)
    sp = ReflectionSpace(dim, K)
    x = rng.normal(size=(300, 1, dim)).astype(np.float32)
    y = rng.normal(size=(1, 40, dim)).astype(np.float32)
    xs, ys = [x[..., i] for i in range(dim)], [y[..., i] for i in range(dim)]
    py = sp.polar_parts(ys)
    # the polar parts: direction, radius clamped to k, its inverse, tangent length, tan(alpha / 2)
    unit, r, inv_r, t, tau = py
    norm = np.linalg.norm(y, axis=-1)
    clamped = np.maximum(norm, K)
    np.testing.assert_allclose(np.stack(unit, -1), y / norm[..., None], atol=1e-6)
    np.testing.assert_allclose(r, clamped, rtol=1e-6)
    np.testing.assert_allclose(inv_r, 1 / clamped, rtol=1e-6)
    np.testing.assert_allclose(t, np.sqrt(clamped**2 - K**2), atol=1e-6)
    np.testing.assert_allclose(tau, np.tan(np.arccos(K / clamped) / 2), atol=1e-6)
    # the premetric of coordinate lists is the array form's
    d, g = (np.asarray(a) for a in sp.geodesic_and_grad(x, y))
    dp, gp = sp.geodesic_and_grad_parts(xs, ys)
    np.testing.assert_allclose(np.asarray(dp), d, atol=1e-6)
    np.testing.assert_allclose(np.stack([np.asarray(c) for c in gp], -1), g, atol=1e-6)
    # each term alone is that term's array form, and the premetric is the smaller of the two
    # with its gradient
    d_out, g_out = sp.geodesic_and_grad_parts(xs, ys, term="outside")
    d_thr, g_thr = sp.geodesic_and_grad_parts(xs, ys, term="through")
    d_out, d_thr = np.asarray(d_out), np.asarray(d_thr)
    np.testing.assert_allclose(d_out, premetric.outside_distance(x, y, K), atol=1e-6)
    np.testing.assert_allclose(d_thr, premetric.through_distance(x, y, K), atol=1e-6)
    use_out = d_out <= d_thr
    assert 0 < use_out.mean() < 1
    np.testing.assert_allclose(d, np.where(use_out, d_out, d_thr), atol=1e-6)
    np.testing.assert_allclose(g, np.where(use_out[..., None], np.stack(g_out, -1),
                                           np.stack(g_thr, -1)), atol=1e-6)
    with pytest.raises(ValueError, match="term"):
        sp.geodesic_and_grad_parts([x[..., 0]], [y[..., 0]], term="both")


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("through", ["paper", "valid", "fixed"])
def test_field_terms_give_the_displacement_of_the_array_form(dim, through):
    # -(alpha u_x + beta u_y) is the field's per-vote term -d grad / |grad|^2, for the
    # premetric and each term alone, votes near the sphere included
    rng = np.random.default_rng(20 + dim)
    sp = ReflectionSpace(dim, K, through=through)
    x = rng.normal(size=(300, 1, dim))
    x *= (K + 0.05 + rng.exponential(0.3, size=(300, 1, 1))) / np.linalg.norm(x, axis=-1,
                                                                               keepdims=True)
    y = rng.normal(size=(1, 40, dim))
    y *= (K + rng.exponential(0.3, size=(1, 40, 1))) / np.linalg.norm(y, axis=-1, keepdims=True)
    # -y along x: the frame's fallback case
    y[0, :5] = -x[:5, 0] * (1.0 + 0.01 * np.arange(5)[:, None])
    x, y = x.astype(np.float32), y.astype(np.float32)
    px = sp.polar_parts([x[..., i] for i in range(dim)])
    py = sp.polar_parts([y[..., i] for i in range(dim)])
    ux, uy = np.stack(px[0], -1), np.stack(py[0], -1)
    sin_g = np.sqrt(np.maximum(0.0, 1.0 - np.sum(ux * uy, axis=-1) ** 2))
    antipodal = np.zeros(sin_g.shape, bool)
    antipodal[np.arange(5), np.arange(5)] = True
    for term in ("min", "outside", "through"):
        d, g = (np.asarray(a, np.float64) for a in term_and_grad(x, y, K, term, through=through))
        want = -d[..., None] * g / np.sum(g * g, axis=-1, keepdims=True)
        dist, alpha, beta = (np.asarray(a) for a in sp.field_terms_polar(px, py, term=term))
        got = -(alpha[..., None] * ux + beta[..., None] * uy)
        np.testing.assert_allclose(dist, d, atol=1e-6)
        # the decomposition along u_x and u_y loses ~1e-7 / sin(gamma) where they are nearly
        # (anti)parallel, as w = (u_y - cos(gamma) u_x) / sin(gamma) does in the array form;
        # the outside term at gamma = pi has no unique gradient (it is left out there)
        keep = (sin_g > 0.05) | (antipodal & (term != "outside"))
        assert keep.sum() > 10_000
        np.testing.assert_allclose(got[keep], want[keep], atol=2e-5)
    with pytest.raises(ValueError, match="term"):
        sp.field_terms_polar(px, py, term="both")


def _float64_outside_grad(x, y, k):
    with jax.enable_x64(True):
        return np.asarray(outside_and_grad(x.astype(np.float64), y.astype(np.float64), k)[1])


@pytest.mark.parametrize("dim", [2, 3])
def test_float32_gradient_at_points_projected_onto_the_sphere(dim):
    # a point inside the ball stands for its radial projection, with |x| = k and a tangent
    # length sqrt(|x|^2 - k^2) = 0 exactly: computed as r * r - k * k (FMA-contracted) it was
    # ~3e-5, an error of 1e-4 in the outside term's gradient, which is tangent to the sphere there
    rng = np.random.default_rng(30 + dim)
    x = rng.normal(size=(400, 1, dim))
    x *= rng.uniform(0.3, 1.0, size=(400, 1, 1)) * K / np.linalg.norm(x, axis=-1, keepdims=True)
    y = rng.normal(size=(1, 40, dim))
    x, y = x.astype(np.float32), y.astype(np.float32)
    g = np.asarray(outside_and_grad(x, y, K)[1])
    ref = _float64_outside_grad(x, y, K)
    # away from the antipode of x, where the paths around either side of the ball tie and the
    # gradient jumps (its direction is ill-conditioned within a few degrees of it)
    cos = np.sum(x * y, -1) / (np.linalg.norm(x, axis=-1) * np.linalg.norm(y, axis=-1))
    smooth = (cos > -0.995)[..., None]
    assert np.abs(np.where(smooth, g - ref, 0.0)).max() < 1e-5


def test_coincident_points_have_zero_distance_and_zero_gradient():
    # below float32 resolution the difference of two equal points is rounding noise; it used to
    # give d ~ 3e-7 and a gradient of any direction (even of norm 1.13 in one fusion)
    rng = np.random.default_rng(40)
    for dim in (2, 3):
        pts = np.concatenate([outside_points(rng, 50, dim), [[1.61351526] + [0.0] * (dim - 1)],
                              0.5 * K * np.eye(dim)]).astype(np.float32)
        d, g = premetric.geodesic_and_grad(pts, pts, K)
        np.testing.assert_array_equal(np.asarray(d), 0.0)
        np.testing.assert_array_equal(np.asarray(g), 0.0)


def test_a_converged_newton_step_is_kept_at_the_edge_of_its_bracket():
    # Newton had converged here, but when the bracket was still shrunk and bisected, the
    # rounding of p differed between its sign test and its step, the step landed an ulp outside
    # the bracket and bisection threw the root away: the through term's gradient was off by
    # 1.7e-3 (in some of the shapes below, not others)
    k = 0.5
    x = np.array([-0.2351062, 0.36602145, 0.53159624], np.float32)
    y = np.array([1.1325098, -0.28140175, -1.9719763], np.float32)
    with jax.enable_x64(True):
        ref = np.asarray(through_and_grad(x.astype(np.float64), y.astype(np.float64), k,
                                                n_newton=40)[1])
    for shape in [(3,), (1, 3), (1, 1, 3), (8, 1, 3)]:
        g = np.asarray(through_and_grad(np.broadcast_to(x, shape), y, k)[1])
        assert np.abs(g - ref).max() < 1e-5, shape


@pytest.mark.parametrize("dim", [2, 3])
def test_default_newton_steps_give_float32_gradients_near_the_sphere(dim):
    # half of the points within 1e-7..1 of the sphere, a quarter of the y near -x (where the
    # through term matters); against 60 steps. Three steps in a shrinking bracket left errors up
    # to 1.3e-3 here.
    rng = np.random.default_rng(dim)
    n = 20_000

    def pts():
        u = rng.standard_normal((n, dim))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        r = K + np.where(rng.random(n) < 0.5, 10 ** rng.uniform(-7, 0, n), rng.uniform(0, 1.5, n))
        return u * r[:, None]

    x, y = pts(), pts()
    y[: n // 4] = -x[: n // 4] * rng.uniform(0.9, 1.3, (n // 4, 1)) + 0.05 * rng.standard_normal(
        (n // 4, dim))
    x, y = x.astype(np.float32), y.astype(np.float32)
    d_ref, g_ref = (np.asarray(a) for a in through_and_grad(x, y, K, n_newton=60))
    d, g = (np.asarray(a) for a in through_and_grad(x, y, K))
    assert np.abs(d - d_ref).max() < 1e-6
    assert np.abs(g - g_ref).max() < 1e-4


# x exactly on the sphere |x| = k in float32 and float64 alike: (3, 4) / 8 and (1, 2, 2) / 4 have
# exact coordinates and norms; the second point of each is another exact point of the sphere
ON_SPHERE = {2: (0.625, [[0.375, 0.5], [0.5, 0.375]]),
             3: (0.75, [[0.25, 0.5, 0.5], [0.5, 0.25, 0.5]])}


def sphere_cases(dim, through):
    """Pairs on the sphere: ``(k, x, y, x_on, y_on, smooth)``, shapes (25, dim) and (25,).

    Rows: 12 of x on the sphere and votes y whose -y it sees (the Alhazen branch of the through
    term) at several angles and radii, up to nearly grazing; the same 12 with x and y swapped (y
    on the sphere); one of both on the sphere, -y seen across the ball. ``x_on, y_on``: the rows
    where x, y are on the sphere. ``smooth``: the rows where the `through` term is
    differentiable from outside (all but three: "fixed" takes z = k x / |x|, and with y on the
    sphere and x along -y, |y + z| = 0 is a cone point).
    """
    k, (x, y_sphere) = ON_SPHERE[dim][0], np.array(ON_SPHERE[dim][1])
    u = x / k
    v = np.linalg.qr(np.c_[u, np.eye(dim)[:, :dim - 1] + 0.3])[0][:, 1]  # a unit normal to u
    seen = []
    for r2 in (1.2 * k, 2 * k, 5 * k):
        for share in (0.0, 0.3, 0.7, 0.95):  # of arccos(k / r2), where -y leaves x's sight
            phi = share * np.arccos(k / r2)
            seen.append(-r2 * (np.cos(phi) * u + np.sin(phi) * v))
    n = len(seen)
    on = np.broadcast_to(x, (n, dim))
    xs, ys = np.concatenate([on, seen, x[None]]), np.concatenate([seen, on, -y_sphere[None]])
    x_on, y_on = np.arange(2 * n + 1) % (2 * n) < n, np.arange(2 * n + 1) >= n
    smooth = np.ones(2 * n + 1, bool)
    if through == "fixed":
        smooth[n:2 * n:4] = False
    return k, xs, ys, x_on, y_on, smooth


def _limit_from_outside(x, y, x_on, y_on, k, through, t=1e-6):
    """Gradient in x of the float64 through term, the limit from outside at points of the sphere.

    Central differences with the points of the sphere moved out to 1 + t, 1 + 4 t and 1 + 16 t
    times themselves, extrapolated to t = 0 in powers of sqrt(t) (Richardson): the Alhazen
    problem's gradient varies like t there (by up to 50 t at the nearly grazing rows of
    `sphere_cases`), "valid"'s tangent + arc + tangent like sqrt(t).
    """
    def fd(t):
        a, b = (np.where(on[:, None], p * (1.0 + t), p) for p, on in ((x, x_on), (y, y_on)))
        h = 1e-3 * t  # the moved points stay outside
        with jax.enable_x64(True):
            f = jax.jit(functools.partial(premetric.through_distance, k=k, through=through))
            return np.stack([(np.asarray(f(a + e, b)) - np.asarray(f(a - e, b))) / (2 * h)
                             for e in h * np.eye(x.shape[-1])], axis=-1)

    return (8.0 * fd(t) - 6.0 * fd(4.0 * t) + fd(16.0 * t)) / 3.0


@pytest.mark.parametrize("through", premetric.THROUGH_MODES)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("dim", [2, 3])
def test_through_gradient_on_the_sphere_is_its_limit_from_outside(dim, dtype, through):
    # float32 rounds the votes of planes through the origin onto the sphere. There the optimal z
    # of the through term is x itself and (x - z) / |x - z| is 0 / 0 (the gradient used to be 0);
    # it is the limit from outside, here finite differences just off the sphere
    k, x, y, x_on, y_on, smooth = sphere_cases(dim, through)
    ref = _limit_from_outside(x, y, x_on, y_on, k, through)
    with jax.enable_x64(dtype == np.float64):
        x, y = x.astype(dtype), y.astype(dtype)
        assert np.all(np.linalg.norm(x[x_on], axis=-1) == dtype(k))
        assert np.all(np.linalg.norm(y[y_on], axis=-1) == dtype(k))
        d, g = (np.asarray(c) for c in through_and_grad(x, y, k, through))
        assert d.dtype == dtype and np.all(np.isfinite(g))
        # against the limit from outside, except for "valid" with both on the sphere: that path
        # goes around the ball, and the differences of its arc, whose arctangent is a float32
        # polynomial, are off by ~1e-4
        check = smooth & ~(x_on & y_on) if through == "valid" else smooth
        np.testing.assert_allclose(g[check], ref[check], atol=1e-5)
        if through != "fixed":  # the others' gradients are unit vectors
            np.testing.assert_allclose(np.linalg.norm(g, axis=-1), 1.0,
                                       atol=1e-6 if dtype == np.float32 else 1e-12)
        # with x on the sphere and -y in sight, the through term is the premetric's smaller
        # term: the premetric has its gradient
        d_min, g_min = (np.asarray(c) for c in premetric.geodesic_and_grad(x, y, k, through))
        seen = x_on & ~y_on
        np.testing.assert_allclose(d_min[seen], d[seen], atol=1e-6)
        np.testing.assert_allclose(g_min[seen], g[seen], atol=1e-6)


@pytest.mark.parametrize("through", premetric.THROUGH_MODES)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("dim", [2, 3])
def test_parts_and_field_forms_on_the_sphere_equal_the_array_form(dim, dtype, through):
    k, x, y, _, _, smooth = sphere_cases(dim, through)
    with jax.enable_x64(dtype == np.float64):
        x, y = x.astype(dtype), y.astype(dtype)
        xs, ys = [x[:, i] for i in range(dim)], [y[:, i] for i in range(dim)]
        polar = jax.jit(functools.partial(premetric.polar_parts, k=k))
        px, py = polar(xs), polar(ys)
        ux, uy = np.stack(px[0], -1), np.stack(py[0], -1)
        for term, fn in (("min", premetric.geodesic_and_grad), ("through", through_and_grad)):
            # jitted: one compilation per form, not one per operation of an eager call
            d, g = (np.asarray(c) for c in jax.jit(functools.partial(
                fn, k=k, through=through))(x, y))
            parts, field = (
                jax.jit(functools.partial(f, k=k, through=through, term=term))
                for f in (premetric.geodesic_and_grad_parts, premetric.field_terms_polar))
            dp, gp = parts(xs, ys)
            np.testing.assert_allclose(np.asarray(dp), d, atol=1e-6)
            np.testing.assert_allclose(np.stack([np.asarray(c) for c in gp], -1), g, atol=1e-6)
            # the field's displacement -d grad / |grad|^2
            dist, alpha, beta = (np.asarray(c) for c in field(px, py))
            want = -d[:, None] * g / np.sum(g * g, axis=-1, keepdims=True)
            np.testing.assert_allclose(dist, d, atol=1e-6)
            got = -(alpha[:, None] * ux + beta[:, None] * uy)
            np.testing.assert_allclose(got[smooth], want[smooth], atol=1e-5)
