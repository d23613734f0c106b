import numpy as np
import pytest
from scipy.spatial import cKDTree

from symlib.regions import knn_graph, largest_region, largest_regions, region_graph
from symlib.shapes import add_noise, glyph_points, normalize
from symlib.support import mirror_support, refine_plane, refine_planes, verify_planes


@pytest.fixture(scope="module")
def letter():
    points, _ = normalize(glyph_points("A", n=600, seed=0))
    return points


def _candidates(points, m, seed):
    # planes near the true axis (x = 0) and random ones, so that refinement both moves and stops
    rng = np.random.default_rng(seed)
    normals, offsets = [], []
    for i in range(m):
        if i % 2:
            angle = rng.normal(0.0, 0.05)
            normals.append([np.cos(angle), np.sin(angle)])
            offsets.append(rng.normal(0.0, 0.02))
        else:
            angle = rng.uniform(0, np.pi)
            normals.append([np.cos(angle), np.sin(angle)])
            offsets.append(rng.uniform(-0.5, 0.5))
    return np.array(normals), np.array(offsets)


@pytest.mark.parametrize("noise", [0.0, 0.03])
def test_batched_refinement_matches_the_per_plane_reference(letter, noise):
    points = add_noise(letter, noise, seed=1) if noise else letter
    tree = cKDTree(points)
    nbr = knn_graph(points, 8, tree)
    eps = 0.02 + 2 * noise
    normals, offsets = _candidates(points, 20, seed=2)
    got_n, got_o = refine_planes(points, normals, offsets, eps, 4, tree, nbr)
    for i in range(len(normals)):
        ref_n, ref_o = refine_plane(points, normals[i], offsets[i], eps, 4, tree=tree,
                                    neighbors=nbr)
        np.testing.assert_allclose(got_n[i], ref_n, atol=1e-9)
        assert got_o[i] == pytest.approx(ref_o, abs=1e-9)
    # the near-axis candidates end on the letter's axis
    assert np.all(np.abs(got_n[1::2, 0]) > 0.99)


def test_refinement_floor_drops_only_candidates_below_it_at_the_widest_radius(letter):
    tree = cKDTree(letter)
    nbr = knn_graph(letter, 8, tree)
    eps = 0.02
    normals, offsets = _candidates(letter, 20, seed=2)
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


def test_verify_planes_keeps_supported_planes_with_lazy_densities(letter):
    _, norm = normalize(letter)
    normals, offsets = _candidates(letter, 10, seed=3)
    called = []

    def density(indices):
        called.append(list(indices))
        return [0.5] * len(indices)

    syms = verify_planes(letter, norm, list(zip(normals, offsets, strict=True)), density, 0.02,
                         0.4)
    assert len(syms) == 1 and len(called) == 1 and len(called[0]) >= 1
    s = syms[0]
    assert abs(s.normal[0]) > 0.999 and s.density == 0.5
    support = mirror_support(letter, s.normal, s.offset, 0.02)
    np.testing.assert_array_equal(s.support_mask, support)
    # the region is grown on the region graph: the A's counter is linked to its outline
    assert s.strength == pytest.approx(largest_regions(support[None], region_graph(letter)).mean())
    assert s.strength > largest_region(letter, support).mean() + 0.2


def test_verify_planes_keeps_what_beats_chance_and_scores_by_it(letter):
    _, norm = normalize(letter)
    axis = [(np.array([1.0, 0.0]), 0.0)]
    strength = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.0)[0].strength
    # kept while its region holds 10% of what chance leaves beyond it, scored by that share
    chance = (strength - 0.1) / 0.9 - 0.01
    kept = verify_planes(letter, norm, axis, [1.0], 0.02, chance=chance)
    assert kept and kept[0].score == pytest.approx((strength - chance) / (1 - chance))
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, chance=chance + 0.02)
    # the paper's absolute threshold on M(R) = |R| / |S|, on top of chance
    assert verify_planes(letter, norm, axis, [1.0], 0.02, strength - 0.01, chance=0.0)
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, strength + 0.01, chance=0.0)



def test_a_letter_and_its_counter_hold_one_region():
    # a clean O: the outline alone holds 56% of the points, below what chance reaches on it
    # (53%, so 58% were needed); its two axes map the outline and the counter onto themselves
    points, norm = normalize(glyph_points("O", "DejaVu Serif", n=2000, seed=0))
    axes = [(np.array([1.0, 0.0]), 0.0), (np.array([0.0, 1.0]), 0.0)]
    kept = verify_planes(points, norm, axes, [1.0, 1.0], 0.016)
    assert len(kept) == 2
    assert all(s.strength > 0.99 for s in kept)


def test_particle_mass_is_the_share_of_particle_planes_near_each_plane():
    from symlib.planes import same_plane
    from symlib.support import particle_mass

    rng = np.random.default_rng(3)
    planes = rng.normal(size=(4, 2))
    planes /= np.linalg.norm(planes, axis=1, keepdims=True)
    offsets = rng.uniform(-0.5, 0.5, 4)
    # particles near the first two planes (some of them on the flipped orientation), the rest
    # anywhere
    near = rng.integers(0, 2, 60)
    t = np.radians(rng.normal(0, 3.0, 60))
    turn = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]).transpose(2, 0, 1)
    p_normals = np.einsum("pij,pj->pi", turn, planes[near])
    p_offsets = offsets[near] + rng.normal(0, 0.03, 60)
    flip = rng.random(60) < 0.5
    p_normals[flip], p_offsets[flip] = -p_normals[flip], -p_offsets[flip]
    far = rng.normal(size=(40, 2))
    p_normals = np.vstack([p_normals, far / np.linalg.norm(far, axis=1, keepdims=True)])
    p_offsets = np.concatenate([p_offsets, rng.uniform(-1, 1, 40)])
    got = particle_mass(planes, offsets, p_normals, p_offsets)
    expected = [np.mean([same_plane((n, o), (pn, po), 5.0, 0.05)
                         for pn, po in zip(p_normals, p_offsets, strict=True)])
                for n, o in zip(planes, offsets, strict=True)]
    np.testing.assert_allclose(got, expected)
    assert got[0] > 0.1 and got[1] > 0.1
    assert particle_mass(planes, offsets, np.zeros((0, 2)), np.zeros(0)).tolist() == [0] * 4


def test_a_plane_few_particles_reached_needs_a_larger_region(letter):
    _, norm = normalize(letter)
    axis = [(np.array([1.0, 0.0]), 0.0)]
    plain = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5)[0]
    assert np.isnan(plain.mass)

    def mass_of(share):
        return lambda normals, offsets: np.full(len(offsets), share)

    # at or above mass_full the score is the region's; below it, scaled by mass / mass_full
    full = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.04),
                         mass_full=0.03)[0]
    assert full.score == pytest.approx(plain.score) and full.mass == pytest.approx(0.04)
    half = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                         mass_full=0.03)[0]
    assert half.score == pytest.approx(plain.score / 2)
    # the scaled score must still reach the significance
    assert verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                         mass_full=0.03, significance=0.99 * plain.score / 2)
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                             mass_full=0.03, significance=1.01 * plain.score / 2)
    with pytest.raises(ValueError, match="mass_full"):
        verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.1),
                      mass_full=-1.0)
    # checked before anything is computed, with or without candidates
    with pytest.raises(ValueError, match="mass_full"):
        verify_planes(letter, norm, [], [], 0.02, chance=0.5, mass_full=2.0)


def test_a_parts_own_symmetry_is_judged_against_chance_on_that_part(two_letters):
    from dataclasses import replace

    from symlib.chance import Chance, chance_model
    from symlib.regions import shape_parts, spacing_graph
    from symlib.shapes import add_noise
    from symlib.tolerance import default_eps

    # an H and a smaller T side by side: the T's axis holds about its share of the whole shape
    points, norm = two_letters
    labels, shares = shape_parts(points, spacing_graph(points))
    t_axis = [(np.array([1.0, 0.0]), float(points[900:, 0].mean()))]
    found = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=0.0)
    strength = found[0].strength
    r = found[0].region_mask[900:].sum() / 500
    assert strength <= shares[1] and r > 0.5
    # the whole shape's chance above the T's region: only the part's test can keep it
    c_t = (r - 0.1) / 0.9 - 0.01
    chance = Chance(strength + 0.05, labels, shares, np.array([0.0, c_t]))
    kept = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance)
    assert kept and kept[0].score == pytest.approx(shares[1] * (r - c_t) / (1 - c_t))
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02,
                             chance=replace(chance, part_chances=np.array([0.0, c_t + 0.02])))
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02, chance=strength + 0.05)
    # the paper's absolute threshold applies to both tests
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02, strength + 0.01, chance=chance)
    # at 2% noise the tolerance covers much of the strokes and chance on the whole shape rises
    # above the T's region; judged on its part, the T's axis is still kept
    noisy, norm = normalize(add_noise(points, 0.02, seed=0))
    eps = default_eps(noisy)
    t_axis = [(np.array([1.0, 0.0]), float(noisy[900:, 0].mean()))]
    model = chance_model(noisy, eps)
    strength = verify_planes(noisy, norm, t_axis, [1.0], eps, chance=0.0)[0].strength
    assert model.share + 0.1 * (1 - model.share) > strength
    assert not verify_planes(noisy, norm, t_axis, [1.0], eps, chance=model.share)
    assert verify_planes(noisy, norm, t_axis, [1.0], eps)



def test_a_parts_plane_needs_the_particles_its_part_can_draw(two_letters):
    from symlib.chance import Chance
    from symlib.regions import shape_parts, spacing_graph

    # the T's axis passes the whole-shape test (chance 0); its part holds a share s of the
    # points and casts about s^2 of the votes, so mass_full s^2 of the particles weigh it fully
    # in the whole-shape test too (mass_full alone scaled it by mass / mass_full)
    points, norm = two_letters
    labels, shares = shape_parts(points, spacing_graph(points))
    t_axis = [(np.array([1.0, 0.0]), float(points[900:, 0].mean()))]
    chance = Chance(0.0, labels, shares, np.array([1.0, 1.0]))  # no part's test can pass
    plain = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance)[0]
    s = shares[1]

    def mass_of(share):
        return lambda normals, offsets: np.full(len(offsets), share)

    full = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance,
                         mass=mass_of(0.03 * s**2), mass_full=0.03)[0]
    assert full.score == pytest.approx(plain.score)
    half = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance,
                         mass=mass_of(0.015 * s**2), mass_full=0.03)[0]
    assert half.score == pytest.approx(plain.score / 2)


def _rectangle_and_square():
    """A long rectangle's outline and, above it, a small square's, 0.01 apart along the outlines.

    The square's vertical axis x = 0 crosses the rectangle at a right angle off its centre, so
    it maps a stretch of each long edge onto itself: each stretch is a region longer than the
    whole square.
    """
    def outline(x0, x1, y0, y1, step=0.01):
        xs, ys = np.arange(x0, x1, step), np.arange(y0, y1, step)
        return np.vstack([np.c_[xs, np.full_like(xs, y0)], np.c_[np.full_like(ys, x1), ys],
                          np.c_[xs[::-1] + step, np.full_like(xs, y1)],
                          np.c_[np.full_like(ys, x0), ys[::-1] + step]])

    from symlib.regions import region_graph, shape_parts

    points = np.vstack([outline(-0.5, 1.1, -0.3, 0.0), outline(-0.1, 0.1, 0.3, 0.5)])
    tree = cKDTree(points)
    graph = region_graph(points, tree=tree)
    labels, shares = shape_parts(points, graph)
    return points, tree, graph, labels, shares


def test_each_part_is_judged_on_its_own_largest_region():
    from symlib.chance import Chance
    from symlib.support import part_regions

    points, _, graph, labels, shares = _rectangle_and_square()
    square = labels == 1
    axis = [(np.array([1.0, 0.0]), 0.0)]
    _, norm = normalize(points)
    # the largest region is a stretch of a long edge of the rectangle; the square's own region
    # is all of it
    whole = verify_planes(points, norm, axis, [1.0], 0.02, chance=0.0)[0]
    assert whole.region_mask.sum() > square.sum() and not whole.region_mask[square].any()
    regions = part_regions(whole.support_mask[None], graph, labels, 2)
    assert regions.shape == (2, 1, len(points))
    np.testing.assert_array_equal(regions[1, 0], square)
    assert not regions[0, 0, square].any() and regions[0, 0].sum() == whole.region_mask.sum()
    # chance dismisses the edge stretch on the rectangle and the whole shape; the square's
    # test keeps the axis with the square as its region
    chance = Chance(0.5, labels, shares, np.array([0.9, 0.2]))
    kept = verify_planes(points, norm, axis, [1.0], 0.02, chance=chance)
    assert len(kept) == 1
    np.testing.assert_array_equal(kept[0].region_mask, square)
    assert kept[0].score == pytest.approx(shares[1] * (1.0 - 0.2) / 0.8)


def test_a_parts_plane_is_refit_on_its_own_part():
    points, tree, graph, labels, shares = _rectangle_and_square()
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
    from symlib.support import tangent_residuals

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


def test_verify_planes_rejects_an_unknown_refit(letter):
    with pytest.raises(ValueError, match="refit"):
        verify_planes(letter, None, [(np.array([1.0, 0.0]), 0.0)], [1.0], 0.02, refit="icp")
