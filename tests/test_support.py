import numpy as np
import pytest
from scipy.spatial import cKDTree

from symlib.shapes import add_noise, glyph_points, normalize
from symlib.support import (
    chance_regions,
    chance_support,
    knn_graph,
    largest_region,
    largest_regions,
    mirror_support,
    refine_plane,
    refine_planes,
    region_labels,
    spacing_graph,
    verify_planes,
)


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


def test_largest_regions_match_one_mask_at_a_time(letter):
    tree = cKDTree(letter)
    nbr = knn_graph(letter, 8, tree)
    rng = np.random.default_rng(0)
    masks = rng.random((12, len(letter))) < np.linspace(0.05, 0.95, 12)[:, None]
    masks[3] = False          # empty
    masks[4] = False
    masks[4, 17] = True       # a single point
    got = largest_regions(masks, nbr)
    for mask, region in zip(masks, got, strict=True):
        np.testing.assert_array_equal(region, largest_region(letter, mask, neighbors=nbr))


def test_region_labels_are_the_components_of_the_masked_knn_graph(letter):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nbr = knn_graph(letter, 8)
    rng = np.random.default_rng(1)
    masks = rng.random((3, len(letter))) < np.array([[0.2], [0.6], [0.9]])
    labels = region_labels(masks, nbr)
    assert np.all((labels >= 0) == masks)
    for mask, lab in zip(masks, labels, strict=True):
        # brute force: edges between supported points only, one mask at a time
        rows = np.repeat(np.arange(len(letter)), nbr.shape[1])
        cols = nbr.reshape(-1)
        keep = mask[rows] & mask[cols]
        graph = coo_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])),
                           shape=(len(letter),) * 2)
        _, ref = connected_components(graph, directed=False)
        # the same partition of the supported points
        pairs = set(zip(lab[mask].tolist(), ref[mask].tolist(), strict=True))
        assert len(pairs) == len(set(lab[mask])) == len(set(ref[mask]))
    # labels are unique across masks
    assert not set(labels[0][masks[0]]) & set(labels[1][masks[1]])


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
    assert s.strength == pytest.approx(largest_region(letter, support).mean())


def test_chance_support_grows_with_noise_and_is_deterministic(letter):
    clean = chance_support(letter, 0.02)
    noisy_points = add_noise(letter, 0.05, seed=3)
    noisy = chance_support(noisy_points, 0.1)
    assert 0.0 < clean < 1.0 and noisy > clean
    assert chance_support(noisy_points, 0.1) == noisy
    # brute force: the same random pairs' bisector planes, one at a time
    rng = np.random.default_rng(0)
    n = len(letter)
    first = rng.integers(n, size=256)
    second = rng.integers(n - 1, size=256)
    second += second >= first
    graph = spacing_graph(letter)
    shares = []
    for i, j in zip(first, second, strict=True):
        normal = (letter[i] - letter[j]) / np.linalg.norm(letter[i] - letter[j])
        offset = normal @ (letter[i] + letter[j]) / 2
        mask = mirror_support(letter, normal, offset, 0.02)
        shares.append(largest_region(letter, mask, neighbors=graph).mean())
    np.testing.assert_allclose(np.sort(chance_regions(letter, 0.02)), np.sort(shares))
    assert clean == pytest.approx(np.quantile(shares, 0.98))


def test_spacing_graph_reaches_by_the_local_spacing():
    # a curve sampled 10x more densely on its left half: every point reaches its own side's
    # neighbours along the curve, never the far side
    left = np.c_[np.linspace(-1, 0, 200, endpoint=False), np.zeros(200)]
    right = np.c_[np.linspace(0, 1, 20), np.zeros(20)]
    points = np.vstack([left, right])
    graph = spacing_graph(points)
    gaps = np.abs(points[graph, 0] - points[:, :1])
    # away from the seam a point reaches 2.5 x its 4th neighbour's distance: 5 spacings
    assert gaps[10:190].max() == pytest.approx(5 / 200)
    assert gaps[205:215].max() == pytest.approx(5 / 19)
    assert np.all(graph[:, 0] == np.arange(len(points)))
    # the sparse side is still connected: a mask of all of it is one region
    region = largest_region(points, np.arange(len(points)) >= 200, neighbors=graph)
    assert region.sum() == 20
    # a fixed 8 nearest neighbours break a thin strip with gaps apart; the spacing graph does not
    strip = np.array([(x, y) for x in np.arange(0, 2, 0.02) for y in (0.0, 0.02)])
    gappy = np.ones(len(strip), bool)
    gappy[(np.arange(len(strip)) // 2) % 5 == 0] = False  # every fifth rung unsupported
    assert largest_region(strip, gappy, neighbors=spacing_graph(strip)).sum() == gappy.sum()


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
