import math

import numpy as np
import pytest

from symlib.baselines import (
    bin_seeds,
    embed_planes,
    knee_distance,
    mitra,
    mitra_dbscan,
    unembed_plane,
)
from symlib.chance import chance_model
from symlib.metrics import normalized_planes, plane_distance, precision_recall_f1
from symlib.regions import knn_graph
from symlib.shapes import normalize
from symlib.symmetry import Detection

ANGLE = 0.7
ROTATION = np.array([[math.cos(ANGLE), -math.sin(ANGLE)], [math.sin(ANGLE), math.cos(ANGLE)]])
SCALE = 3.7
SHIFT = np.array([5.0, -2.0])


def square_outline(t):
    """Points of the outline of [-1, 1]^2 at arc-length parameters t in [0, 8)."""
    t = np.asarray(t) % 8.0
    side = np.minimum((t // 2).astype(int), 3)
    corners = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
    a, b = corners[side], corners[(side + 1) % 4]
    return a + ((t - 2 * side) / 2)[:, None] * (b - a)


def moved_square(n=2000, seed=1):
    """A randomly sampled square outline, rotated, scaled and translated, and its 4 axes."""
    base = square_outline(np.random.default_rng(seed).uniform(0.0, 8.0, n))
    points = base @ ROTATION.T * SCALE + SHIFT
    axes = []
    for normal in ([1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]):
        n_in = ROTATION @ (np.array(normal) / np.linalg.norm(normal))
        axes.append((n_in, float(n_in @ SHIFT)))  # through the centre, which maps to SHIFT
    return points, axes


@pytest.fixture(scope="module")
def square():
    return moved_square()


@pytest.fixture(scope="module")
def detection(square):
    return mitra(square[0], seed=0)


def assert_finds_axes(det, points, axes):
    assert isinstance(det, Detection)
    assert len(det) >= 4
    # Planes are in input coordinates: each axis is matched within 1 degree and 1% of the size.
    top = det.symmetries[:4]
    for normal, offset in axes:
        best = min(plane_distance((normal, offset), (s.normal, s.offset)) for s in top)
        assert best[0] < 1.0 and best[1] < 0.01 * SCALE
    # The same in normalized units, with the strict protocol.
    found = normalized_planes(top, det.normalization)
    scores = precision_recall_f1(found, normalized_planes(axes, det.normalization))
    assert scores["precision"] == 1.0 and scores["recall"] == 1.0
    for s in top:
        assert s.strength > 0.9
    assert_well_formed(det, points)


def assert_well_formed(det, points):
    for s in det:
        assert s.support_mask.shape == (len(points),) and s.region_mask.shape == (len(points),)
        assert not np.any(s.region_mask & ~s.support_mask)
        assert s.strength == pytest.approx(s.region_mask.mean())
        assert s.strength >= (det.params["min_support"] or 0.0)
        c = det.params["chance_support"]
        assert s.strength >= c + 0.1 * (1 - c) - 1e-12
        assert s.score == pytest.approx((s.strength - c) / (1 - c))
        assert np.linalg.norm(s.normal) == pytest.approx(1.0)
    scores = [s.score for s in det]
    assert scores == sorted(scores, reverse=True)
    np.testing.assert_array_equal(det.points, points)


def test_mitra_finds_the_four_axes_of_a_moved_square(square, detection):
    points, axes = square
    assert_finds_axes(detection, points, axes)
    assert detection.params["method"] == "mitra"
    assert detection.params["bandwidth"] > 0
    # Pairs of a point with itself cast no vote: about n_pairs / n of them.
    assert detection.votes.shape[1] == 5 and 49_900 < len(detection.votes) < 50_000


def test_mitra_dbscan_finds_the_four_axes_of_a_moved_square(square):
    points, axes = square
    det = mitra_dbscan(points, seed=0)
    assert_well_formed(det, points)
    # DBSCAN's cluster means are blurrier than mean-shift modes: one axis is found as a shifted
    # partial symmetry. All four are still within the strict protocol among the first five.
    gt = normalized_planes(axes, det.normalization)
    found = normalized_planes(det.symmetries[:5], det.normalization)
    scores = precision_recall_f1(found, gt, "strict")
    assert scores["recall"] == 1.0
    assert sum(s.strength > 0.9 for s in det) >= 3
    assert det.params["min_samples"] == 10
    assert det.params["dbscan_eps"] > 0


def test_refinement_sharpens_the_mean_shift_modes(square, detection):
    points, axes = square
    raw = mitra(points, seed=0, refine_steps=0)
    gt = normalized_planes(axes, detection.normalization)

    def worst_errors(det):
        rows = normalized_planes(det.symmetries[:4], det.normalization)
        errors = [min(plane_distance(g, r) for r in rows) for g in gt]  # nearest by angle
        return max(a for a, _ in errors), max(o for _, o in errors)

    refined_angle, refined_offset = worst_errors(detection)
    raw_angle, raw_offset = worst_errors(raw)
    # Measured: raw modes up to 0.30 degrees and 0.0048 units off, refined 0.13 and 0.0006.
    assert refined_angle < 0.2 and refined_offset < 0.002
    assert refined_angle < raw_angle and 2 * refined_offset < raw_offset


def test_mitra_finds_the_three_planes_of_a_box_surface():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1.0, 1.0, size=(3000, 3))
    face = rng.integers(0, 3, size=3000)
    points[np.arange(3000), face] = np.where(rng.uniform(size=3000) < 0.5, -1.0, 1.0)
    points = points * [1.0, 0.6, 0.3] + [2.0, 0.0, -1.0]
    det = mitra(points, seed=0, n_pairs=30_000)
    assert_well_formed(det, points)
    # Median nearest-neighbour spacing here is ~0.023: the default tolerance widens to ~0.046.
    assert 0.03 < det.params["eps"] < 0.07
    planes = [(axis, float(axis @ [2.0, 0.0, -1.0])) for axis in np.eye(3)]
    found = normalized_planes(det.symmetries[:3], det.normalization)
    scores = precision_recall_f1(found, normalized_planes(planes, det.normalization), "strict")
    assert scores["recall"] == 1.0
    assert all(s.strength > 0.8 for s in det.symmetries[:3])


def test_mitra_judges_chance_on_the_graph_it_grows_regions_on(square):
    # with n_neighbors the candidates' regions grow on the k-NN graph, and so must the chance
    # regions they are judged against: the chance region of a sparse 4-NN graph is recomputed
    # independently here and must be what the detection recorded
    points = square[0][::4]
    det = mitra(points, seed=0, n_neighbors=4)
    normalized = normalize(points)[0]
    graph = knn_graph(normalized, 4)
    expected = chance_model(normalized, det.params["eps"], neighbors=graph).share
    assert det.params["chance_support"] == pytest.approx(expected)
    default = chance_model(normalized, det.params["eps"]).share
    assert expected != pytest.approx(default)  # the two graphs differ on this shape


def test_mitra_is_deterministic_under_a_seed(square, detection):
    again = mitra(square[0], seed=0)
    assert len(again) == len(detection)
    for a, b in zip(again, detection, strict=True):
        np.testing.assert_array_equal(a.normal, b.normal)
        assert a.offset == b.offset and a.strength == b.strength
    np.testing.assert_array_equal(again.votes, detection.votes)
    other = mitra(square[0], seed=1, n_pairs=5000)
    assert not np.array_equal(other.votes[:10], detection.votes[:10])


def test_embedding_identifies_flipped_planes_and_inverts():
    rng = np.random.default_rng(0)
    for d in (2, 3):
        normals = rng.normal(size=(50, d))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        offsets = rng.uniform(-1, 1, 50)
        rows = embed_planes(normals, offsets, 2.0)
        assert rows.shape == (50, d * (d + 1) // 2 + d)
        np.testing.assert_allclose(rows, embed_planes(-normals, -offsets, 2.0), atol=1e-15)
        for row, n, o in zip(rows, normals, offsets, strict=True):
            back = unembed_plane(row, d, 2.0)
            assert plane_distance(back, (n, o)) == pytest.approx((0.0, 0.0), abs=1e-6)
    # No seam at l = 0: the plane x = 0 written with n and with -n is one point.
    flipped = embed_planes([[-1.0, 0.0]], [0.0])
    np.testing.assert_allclose(embed_planes([[1.0, 0.0]], [0.0]), flipped)
    # Nearby planes are nearby: 1 degree apart is sqrt(2) x 1 degree in radians.
    a, b = embed_planes([[1.0, 0.0], [math.cos(0.01745), math.sin(0.01745)]], [0.0, 0.0])
    assert np.linalg.norm(a - b) == pytest.approx(math.sqrt(2) * 0.01745, rel=1e-3)


def test_knee_distance_separates_dense_clusters_from_background():
    rng = np.random.default_rng(0)
    blobs = np.vstack([rng.normal(c, 0.001, size=(2000, 2)) for c in ([0, 0], [1, 1])])
    background = rng.uniform(-2, 3, size=(6000, 2))
    votes = np.vstack([blobs, background])
    radius = knee_distance(votes, 4, rng=np.random.default_rng(1))
    # Inside a blob the 3rd neighbour is ~1e-4 away; in the background ~0.05.
    assert 1e-4 < radius < 0.05


def test_bin_seeds_keeps_the_fullest_bins():
    votes = np.array([[0.0, 0.0]] * 5 + [[1.0, 1.0]] * 3 + [[2.0, 0.0]])
    np.testing.assert_allclose(bin_seeds(votes, 0.5, 2), [[0.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(bin_seeds(votes, 0.5, 10, min_bin_freq=4), [[0.0, 0.0]])


@pytest.mark.parametrize("detector", [mitra, mitra_dbscan])
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_pairs": 0}, "n_pairs"),
        ({"eps": -0.1}, "eps"),
        ({"min_support": 1.5}, "min_support"),
        ({"offset_weight": 0.0}, "offset_weight"),
        ({"max_candidates": 0}, "max_candidates"),
    ],
)
def test_bad_parameters_raise(detector, kwargs, name):
    points = square_outline(np.linspace(0, 8, 100, endpoint=False))
    with pytest.raises(ValueError, match=name):
        detector(points, **kwargs)


@pytest.mark.parametrize("detector", [mitra, mitra_dbscan])
def test_parameters_of_the_wrong_type_raise_type_error(detector):
    points = square_outline(np.linspace(0, 8, 100, endpoint=False))
    with pytest.raises(TypeError, match="^seed: expected an int"):
        detector(points, seed=0.5)


@pytest.mark.parametrize("detector", [mitra, mitra_dbscan])
def test_bad_points_raise(detector):
    with pytest.raises(ValueError, match="points"):
        detector(np.zeros(10))
    with pytest.raises(ValueError, match="points"):
        detector(np.full((10, 2), np.nan))
    with pytest.raises(ValueError, match="points"):
        detector(np.zeros((10, 4)))


def test_method_specific_bad_parameters_raise():
    points = square_outline(np.linspace(0, 8, 100, endpoint=False))
    with pytest.raises(ValueError, match="quantile"):
        mitra(points, quantile=0.0)
    with pytest.raises(ValueError, match="max_seeds"):
        mitra(points, max_seeds=0, n_pairs=500)
    with pytest.raises(ValueError, match="min_samples"):
        mitra_dbscan(points, min_samples=1)
    with pytest.raises(ValueError, match="dbscan_eps"):
        mitra_dbscan(points, dbscan_eps=-1.0, n_pairs=500)
