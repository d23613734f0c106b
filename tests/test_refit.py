"""The refit of candidate planes on the shape (`symlib.refit`)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from symlib.refit import refine_plane, refine_planes, tangent_residuals
from symlib.regions import knn_graph, largest_regions
from symlib.shapes import add_noise, normalize
from symlib.support import verify_planes


@pytest.mark.parametrize("noise", [0.0, 0.03])
def test_batched_refinement_matches_the_per_plane_reference(letter, candidates, noise):
    points = add_noise(letter, noise, seed=1) if noise else letter
    tree = cKDTree(points)
    nbr = knn_graph(points, 8, tree)
    eps = 0.02 + 2 * noise
    normals, offsets = candidates(points, 20, seed=2)
    got_n, got_o = refine_planes(points, normals, offsets, eps, 4, tree, nbr)
    for i in range(len(normals)):
        ref_n, ref_o = refine_plane(points, normals[i], offsets[i], eps, 4, tree=tree,
                                    neighbors=nbr)
        np.testing.assert_allclose(got_n[i], ref_n, atol=1e-9)
        assert got_o[i] == pytest.approx(ref_o, abs=1e-9)
    # the near-axis candidates end on the letter's axis
    assert np.all(np.abs(got_n[1::2, 0]) > 0.99)


def test_refinement_floor_drops_only_candidates_below_it_at_the_widest_radius(letter, candidates):
    tree = cKDTree(letter)
    nbr = knn_graph(letter, 8, tree)
    eps = 0.02
    normals, offsets = candidates(letter, 20, seed=2)
    full_n, full_o = refine_planes(letter, normals, offsets, eps, 4, tree, nbr)
    got_n, got_o, alive = refine_planes(letter, normals, offsets, eps, 4, tree, nbr, floor=0.5,
                                        floor_steps=1)
    # the floor is judged on the largest region at the first capture radius, 8 eps
    dist, _ = tree.query(np.stack([letter - 2 * (letter @ n - o)[:, None] * n
                                   for n, o in zip(normals, offsets, strict=True)]),
                         distance_upper_bound=np.nextafter(8 * eps, np.inf))
    first = largest_regions(dist <= 8 * eps, nbr).mean(axis=1)
    np.testing.assert_array_equal(alive, first >= 0.5)
    assert alive[1::2].all() and not alive.all()  # near-axis candidates live, some random die
    # the survivors are refined exactly as without a floor
    np.testing.assert_allclose(got_n[alive], full_n[alive], atol=1e-12)
    np.testing.assert_allclose(got_o[alive], full_o[alive], atol=1e-12)
    # and verification returns the same symmetries with and without pruning
    _, norm = normalize(letter)
    cands = list(zip(normals, offsets, strict=True))
    a = verify_planes(letter, norm, cands, [0.0] * 20, eps, 0.4, prune_steps=0)
    b = verify_planes(letter, norm, cands, [0.0] * 20, eps, 0.4)
    assert len(a) == len(b) == 1
    np.testing.assert_allclose(a[0].normal, b[0].normal, atol=1e-12)


def test_a_parts_plane_is_refit_on_its_own_part(rectangle_and_square):
    points, tree, graph, labels, shares = rectangle_and_square
    start = (np.array([[1.0, 0.0]]), np.array([0.03]))
    # on the rectangle's edges any vertical line swaps the pairs: the refit that follows the
    # largest region keeps the shift; on the square's region it centres the line
    _, off = refine_planes(points, *start, 0.02, 4, tree, graph)
    _, own = refine_planes(points, *start, 0.02, 4, tree, graph, parts=(labels, shares))
    assert abs(off[0]) > 0.02
    assert abs(own[0]) < 0.005


def test_repeated_refits_are_the_schedule_then_pairs_of_radii_and_move_a_box_plane_home():
    from symlib.library import load_shape
    from symlib.planes import plane_gap
    from symlib.regions import spacing_graph

    shape = load_shape("composite/boxes_2", n=5000, seed=0)
    clean, norm = normalize(shape.points)
    points = add_noise(clean, 0.01, seed=0)
    eps = 0.028
    tree = cKDTree(points)
    nbr = spacing_graph(points, tree=tree)
    # a plane of the smallest box, tilted 10 degrees and shifted 0.05 (a mode of the votes is
    # that far off)
    smallest = sorted(shape.planes, key=lambda p: p.share)[2]
    normal, offset = norm.plane_to_normalized(smallest.normal, smallest.offset)
    side = np.cross(normal, [0.0, 0.0, 1.0] if abs(normal[2]) < 0.9 else [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    start_n = np.cos(np.radians(10)) * normal + np.sin(np.radians(10)) * side
    start = (start_n[None], np.array([offset + 0.05]))
    # the same refits as the halving schedule followed by (2 eps, eps) pairs, done one call each
    got_n, got_o = refine_planes(points, *start, eps, 4, tree, nbr, repeats=2)
    ref_n, ref_o = refine_planes(points, *start, eps, 4, tree, nbr)
    for _ in range(2):
        ref_n, ref_o = refine_planes(points, ref_n, ref_o, eps, 2, tree, nbr)
    np.testing.assert_allclose(got_n, ref_n, atol=1e-12)
    np.testing.assert_allclose(got_o, ref_o, atol=1e-12)
    # without the repeats the plane stays off; with them it is within the strict 5 degrees
    once_n, once_o = refine_planes(points, *start, eps, 4, tree, nbr)
    before = plane_gap((once_n[0], once_o[0]), (normal, offset))
    after = plane_gap((got_n[0], got_o[0]), (normal, offset))
    assert before[0] > 5.0 or before[1] > 0.05
    assert after[0] < before[0] and after[0] <= 5.0 and after[1] <= 0.05


def test_tangent_residual_derivatives_match_finite_differences():

    rng = np.random.default_rng(3)
    a, n, d = 4, 30, 3
    points, partner = rng.normal(size=(a, n, d)), rng.normal(size=(a, n, d))
    surface = rng.normal(size=(a, n, d))
    surface /= np.linalg.norm(surface, axis=-1, keepdims=True)
    normals = rng.normal(size=(a, d))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = rng.normal(size=a)
    res, jac = tangent_residuals(points, partner, surface, normals, offsets)
    # the residual by its definition, (T(p) - q) . m
    images = points - 2 * (np.einsum("and,ad->an", points, normals) - offsets[:, None])[
        ..., None] * normals[:, None]
    np.testing.assert_allclose(res, np.einsum("and,and->an", images - partner, surface))
    h = 1e-6
    up, _ = tangent_residuals(points, partner, surface, normals, offsets + h)
    down, _ = tangent_residuals(points, partner, surface, normals, offsets - h)
    np.testing.assert_allclose(jac[..., d], (up - down) / (2 * h), atol=1e-6)
    # along a direction u orthogonal to n, on the unit sphere: n(t) = (n + t u) / |n + t u|
    u = rng.normal(size=(a, d))
    u -= np.sum(u * normals, axis=1, keepdims=True) * normals
    u /= np.linalg.norm(u, axis=1, keepdims=True)

    def moved(t):
        m = normals + t * u
        return tangent_residuals(points, partner, surface,
                                 m / np.linalg.norm(m, axis=1, keepdims=True), offsets)[0]

    np.testing.assert_allclose(np.einsum("and,ad->an", jac[..., :d], u),
                               (moved(h) - moved(-h)) / (2 * h), atol=1e-6)
    # no derivative along n itself: a unit normal cannot move there
    np.testing.assert_allclose(np.einsum("and,ad->an", jac[..., :d], normals), 0, atol=1e-12)


@pytest.fixture(scope="module")
def slab():
    import trimesh

    from symlib.regions import spacing_graph
    from symlib.shapes import estimate_normals

    mesh = trimesh.creation.box(extents=(2.0, 1.4, 0.08))
    points = np.asarray(trimesh.sample.sample_surface(mesh, 4000, seed=0)[0])
    tree = cKDTree(points)
    return points, tree, spacing_graph(points, tree=tree), estimate_normals(points, 10, False)


@pytest.mark.parametrize("tilt", [0.0, 6.0])
def test_tangent_refit_finds_a_thin_slab_mid_plane_where_the_pairs_drift(slab, tilt):
    # The mid-plane z = 0 swaps the slab's two large faces. Point-to-point pairs across a tilted
    # plane lie straight across the slab and fit that tilt again; the tangent residual sees it.
    points, tree, nbr, surface = slab
    t = np.radians(tilt)
    start = (np.array([[np.sin(t), 0.0, np.cos(t)]]), np.array([0.0]))
    eps = 0.04

    def tilt_after(surface_normals):
        n, o = refine_planes(points, *start, eps, 4, tree, nbr, repeats=4,
                             surface_normals=surface_normals)
        return np.degrees(np.arccos(min(1.0, abs(n[0, 2])))), abs(o[0])

    tangent, pairs = tilt_after(surface), tilt_after(None)
    assert tangent[0] < 0.1 and tangent[1] < 1e-3
    assert pairs[0] > 5.0


def test_tangent_refit_of_many_planes_is_each_plane_refitted_alone(slab):
    points, tree, nbr, surface = slab
    rng = np.random.default_rng(4)
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    normals = normals + rng.normal(0, 0.05, size=normals.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = rng.normal(0, 0.02, size=3)
    got_n, got_o = refine_planes(points, normals, offsets, 0.04, 4, tree, nbr, repeats=1,
                                 surface_normals=surface)
    for i in range(3):
        one_n, one_o = refine_planes(points, normals[i:i + 1], offsets[i:i + 1], 0.04, 4, tree,
                                     nbr, repeats=1, surface_normals=surface)
        np.testing.assert_allclose(got_n[i], one_n[0], atol=1e-12)
        assert got_o[i] == pytest.approx(one_o[0], abs=1e-12)
    # the box's three mid-planes: each refit lands on its own one
    assert np.all(np.abs(got_n).max(axis=1) > 0.9999) and np.all(np.abs(got_o) < 1e-3)


def test_default_refit_takes_the_noisy_one_above_its_factor_and_the_parts_one_over_both():
    from symlib.refit import NOISY_REFIT, PART_REFIT, REFINE_REPEATS, REFIT, default_refit
    from symlib.tolerance import EPS_FLOOR

    factor = NOISY_REFIT[2][0]
    clean, noisy = 0.99 * factor * EPS_FLOOR[2], factor * EPS_FLOOR[2]
    assert default_refit(2, clean, False) == (REFIT[2], REFINE_REPEATS[2])
    assert default_refit(2, noisy, False) == NOISY_REFIT[2][1:]
    assert default_refit(2, clean, True) == default_refit(2, noisy, True) == PART_REFIT[2]
    assert default_refit(3, 10.0 * EPS_FLOOR[3], True) == (REFIT[3], REFINE_REPEATS[3])
