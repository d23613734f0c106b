import numpy as np
import pytest
from scipy.spatial import cKDTree

from symlib.regions import (
    knn_graph,
    largest_region,
    largest_regions,
    link_holes,
    nearest_within,
    region_graph,
    region_labels,
    shape_parts,
    spacing_graph,
)
from symlib.shapes import glyph_points, normalize, sample_polylines


@pytest.fixture(scope="module")
def letter():
    points, _ = normalize(glyph_points("A", n=600, seed=0))
    return points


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


def _square(center, side, n, seed=0):
    cx, cy = center
    h = side / 2
    outline = [np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h],
                         [cx - h, cy - h]])]
    return sample_polylines(outline, n, seed=seed)


def test_shape_parts_splits_pieces_apart_and_keeps_holes_with_their_outline():
    # two squares side by side, the left one with a square hole, and a speck too small to count
    big = _square((-1.0, 0.0), 1.0, 800)
    hole = _square((-1.0, 0.0), 0.4, 320, seed=1)
    small = _square((1.0, 0.0), 0.6, 480, seed=2)
    speck = _square((0.2, 1.0), 0.05, 40, seed=3)
    points = np.vstack([big, hole, small, speck])
    labels, shares = shape_parts(points, spacing_graph(points))
    n = len(points)
    # the hole is a piece of its own on the graph, but lies inside the big square's hull
    pieces = region_labels(np.ones((1, n), bool), spacing_graph(points))[0]
    assert len(np.unique(pieces)) == 4
    assert np.all(labels[:1120] == 0) and np.all(labels[1120:1600] == 1)
    assert np.all(labels[1600:] == -1)
    np.testing.assert_allclose(shares, [1120 / n, 480 / n])
    # one piece, or one part with its hole: no parts (judged as a whole)
    for whole in (big, np.vstack([big, hole])):
        labels, shares = shape_parts(whole, spacing_graph(whole))
        assert shares.size == 0 and np.all(labels == -1)


def test_shape_parts_of_a_letter_is_the_whole_letter():
    # an A's counter is a separate piece of the outline; the letter is still one part
    points, _ = normalize(glyph_points("A", n=1500, seed=0))
    pieces = region_labels(np.ones((1, len(points)), bool), spacing_graph(points))[0]
    assert len(np.unique(pieces)) == 2
    assert shape_parts(points, spacing_graph(points))[1].size == 0


def _ring(rx, ry, n, seed):
    t = np.linspace(0.0, 2 * np.pi, 257)
    return sample_polylines([np.column_stack([rx * np.cos(t), ry * np.sin(t)])], n, seed=seed)


def test_link_holes_joins_a_counter_to_its_outline_and_nothing_else():
    # an O: an outer and an inner ellipse, a stroke 0.25 wide (many sample spacings); a second
    # O beside it, which lies in nobody's hull
    outer, inner = _ring(1.0, 1.3, 700, 0), _ring(0.75, 1.05, 500, 1)
    beside = _ring(0.5, 0.5, 400, 2) + [3.0, 0.0]
    points = np.vstack([outer, inner, beside])
    n = len(points)
    plain = spacing_graph(points)
    linked = link_holes(points, plain)
    assert linked.shape == (n, plain.shape[1] + 1)
    np.testing.assert_array_equal(linked[:, :-1], plain)
    assert len(np.unique(region_labels(np.ones((1, n), bool), plain)[0])) == 3
    pieces = region_labels(np.ones((1, n), bool), linked)[0]
    assert len(np.unique(pieces[:1200])) == 1 and len(np.unique(pieces)) == 2
    # each inner point links to its nearest outer point; the others to themselves
    link = linked[:, -1]
    nearest = cKDTree(outer).query(inner)[1]
    np.testing.assert_array_equal(link[700:1200], nearest)
    np.testing.assert_array_equal(link[:700], np.arange(700))
    np.testing.assert_array_equal(link[1200:], np.arange(1200, n))
    np.testing.assert_array_equal(region_graph(points), linked)
    # without a hole (two rings side by side) the graph comes back as it is
    apart = np.vstack([outer, beside])
    np.testing.assert_array_equal(link_holes(apart, spacing_graph(apart)), spacing_graph(apart))


def test_a_linked_counter_joins_a_region_only_where_both_sides_are_supported():
    outer, inner = _ring(1.0, 1.3, 700, 0), _ring(0.75, 1.05, 500, 1)
    points = np.vstack([outer, inner])
    graph = region_graph(points)
    # the whole O is one region now; on the spacing graph alone the outline was the largest
    everything = np.ones((1, len(points)), bool)
    assert largest_regions(everything, graph).sum() == len(points)
    assert largest_regions(everything, spacing_graph(points)).sum() == 700
    # the right half of both rings is one region; the right outline with the left counter is not
    right = points[:, 0] > 0.05
    both = largest_regions(right[None], graph)[0]
    assert both.sum() == right.sum()
    first = np.arange(len(points)) < 700
    crossed = (first & (points[:, 0] > 0.3)) | (~first & (points[:, 0] < -0.3))
    region = largest_regions(crossed[None], graph)[0]
    assert region.sum() == (first & (points[:, 0] > 0.3)).sum()


def test_nearest_within_is_the_bounded_nearest_neighbour():
    rng = np.random.default_rng(0)
    points = rng.random((300, 2))
    images = rng.random((4, 50, 2))
    tree = cKDTree(points)
    dist, idx = nearest_within(tree, images, 0.03)
    full = np.linalg.norm(images[..., None, :] - points, axis=-1)
    near = full.min(axis=-1)
    assert dist.shape == idx.shape == (4, 50)
    inside = near <= 0.03
    np.testing.assert_allclose(dist[inside], near[inside])
    np.testing.assert_array_equal(idx[inside], full.argmin(axis=-1)[inside])
    assert np.all(np.isinf(dist[~inside])) and np.all(idx[~inside] == len(points))
    # the bound is inclusive: an image exactly `radius` away is found
    d0, i0 = nearest_within(cKDTree(np.zeros((1, 2))), np.array([[0.25, 0.0]]), 0.25)
    assert d0[0] == 0.25 and i0[0] == 0


def test_part_regions_are_the_largest_regions_of_the_supports_cut_to_each_part(two_letters):
    from symlib.regions import part_regions

    # the reference: the largest region of each support restricted to one part at a time
    points, _ = two_letters
    graph = region_graph(points)
    labels, shares = shape_parts(points, graph)
    rng = np.random.default_rng(4)
    masks = rng.random((12, len(points))) < np.linspace(0.2, 0.95, 12)[:, None]
    masks[3] = False
    largest, in_parts = part_regions(masks, graph, labels, len(shares))
    np.testing.assert_array_equal(largest, largest_regions(masks, graph))
    assert in_parts.shape == (len(shares), 12, len(points)) and len(shares) == 2
    for p in range(len(shares)):
        np.testing.assert_array_equal(in_parts[p],
                                      largest_regions(masks & (labels == p)[None], graph))
    assert not in_parts[:, 3].any()
    # one whole: no part regions
    whole, none = part_regions(masks, graph, np.full(len(points), -1), 0)
    np.testing.assert_array_equal(whole, largest)
    assert none.shape == (0, 12, len(points))
