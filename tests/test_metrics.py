import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from symlib.association_score import association, association_fractions
from symlib.compression import Compressed, compress, decompress
from symlib.library import load_shape
from symlib.metrics import (
    match_planes,
    mean_scores,
    normalized_planes,
    plane_distance,
    pooled_scores,
    precision_recall_f1,
    ranked_matches,
    ranked_scores,
)
from symlib.shapes import normalize
from symlib.symmetry import Detection, Symmetry

SQUARE_AXES = [((1.0, 0.0), 0.0), ((0.0, 1.0), 0.0), ((1.0, 1.0), 0.0), ((1.0, -1.0), 0.0)]


def square_outline(n):
    """n points evenly spaced along the outline of [-1, 1]^2, symmetric under all 4 axes."""
    t = (np.arange(n) + 0.5) * 8.0 / n
    side = np.minimum((t // 2).astype(int), 3)
    corners = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
    a, b = corners[side], corners[(side + 1) % 4]
    return a + ((t - 2 * side) / 2)[:, None] * (b - a)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def tilted(angle_deg, offset):
    """A plane at `angle_deg` from the normal (1, 0)."""
    a = math.radians(angle_deg)
    return (np.array([math.cos(a), math.sin(a)]), offset)


# ---------------------------------------------------------------------------------- distance


def test_plane_distance_identifies_flipped_sign():
    angle, diff = plane_distance(((0.6, 0.8), 0.3), ((-0.6, -0.8), -0.3))
    assert angle == pytest.approx(0.0, abs=1e-6)
    assert diff == pytest.approx(0.0, abs=1e-12)


def test_plane_distance_known_values():
    angle, diff = plane_distance(((1.0, 0.0), 0.2), tilted(30.0, 0.5))
    assert angle == pytest.approx(30.0)
    assert diff == pytest.approx(0.3)
    # Non-unit normals are normalized, with the offset: 2x = 1 is the plane x = 0.5.
    angle, diff = plane_distance(((2.0, 0.0), 1.0), ((-1.0, 0.0), -0.2))
    assert angle == pytest.approx(0.0, abs=1e-6)
    assert diff == pytest.approx(0.3)
    # Angles are in [0, 90]: a normal at 150 degrees is the plane at 30 degrees, flipped.
    angle, diff = plane_distance(((1.0, 0.0), 0.0), tilted(150.0, 0.4))
    assert angle == pytest.approx(30.0)
    assert diff == pytest.approx(0.4)
    angle, _ = plane_distance(((1.0, 0.0), 0.0), ((0.0, 1.0), 0.0))
    assert angle == pytest.approx(90.0)


def test_plane_distance_accepts_symmetry_and_rows():
    sym = Symmetry(normal=np.array([0.0, 1.0]), offset=0.1, support=1.0, strength=1.0)
    assert plane_distance(sym, np.array([0.0, -1.0, -0.1])) == pytest.approx((0.0, 0.0), abs=1e-6)


@pytest.mark.parametrize(
    "a, b",
    [
        (((0.0, 0.0), 0.0), ((1.0, 0.0), 0.0)),
        (((np.nan, 1.0), 0.0), ((1.0, 0.0), 0.0)),
        (((1.0, 0.0), np.inf), ((1.0, 0.0), 0.0)),
        (((1.0, 0.0), 0.0), ((1.0, 0.0, 0.0), 0.0)),
        (np.array([1.0, 0.0]), ((1.0, 0.0), 0.0)),
    ],
)
def test_plane_distance_rejects_bad_planes(a, b):
    with pytest.raises(ValueError, match=r"^(a|b)"):
        plane_distance(a, b)


# ---------------------------------------------------------------------------- precision etc.


def test_perfect_prediction():
    gt = SQUARE_AXES
    pred = [((-1.0, 0.0), 0.0), ((0.0, 1.0), 0.0), ((-1.0, -1.0), 0.0), ((1.0, -1.0), 0.0)]
    for protocol in ("strict", "loose"):
        s = precision_recall_f1(pred, gt, protocol)
        assert s == {"precision": 1.0, "recall": 1.0, "f1": 1.0, "tp": 4, "fp": 0, "fn": 0}


def test_one_spurious_and_one_missed():
    gt = SQUARE_AXES[:2]
    spurious = precision_recall_f1(gt + [((1.0, 1.0), 0.5)], gt)
    assert (spurious["tp"], spurious["fp"], spurious["fn"]) == (2, 1, 0)
    assert spurious["precision"] == pytest.approx(2 / 3)
    assert spurious["recall"] == 1.0
    assert spurious["f1"] == pytest.approx(0.8)
    missed = precision_recall_f1(gt[:1], gt)
    assert (missed["tp"], missed["fp"], missed["fn"]) == (1, 0, 1)
    assert missed["precision"] == 1.0
    assert missed["recall"] == 0.5
    assert missed["f1"] == pytest.approx(2 / 3)


def test_matching_is_one_to_one_and_greedy_in_prediction_order():
    gt = [((1.0, 0.0), 0.0), ((1.0, 0.0), 0.06)]
    # The first prediction takes its nearest ground truth (offset 0.06, 0.025 away); the second
    # prediction is then left without a match, although an optimal assignment would pair
    # 0.035 with 0.0 and 0.055 with 0.06. Greedy in prediction order favours strong detections.
    preds = [((1.0, 0.0), 0.035), ((1.0, 0.0), 0.055)]
    assert match_planes(preds, gt) == [(0, 1)]
    s = precision_recall_f1(preds, gt)
    assert (s["tp"], s["fp"], s["fn"]) == (1, 1, 1)
    gt = gt[:1]
    # Two predictions of the same plane: the second is a false positive.
    s = precision_recall_f1([((1.0, 0.0), 0.0), ((-1.0, 0.0), 0.0)], gt)
    assert (s["tp"], s["fp"], s["fn"]) == (1, 1, 0)


def test_loose_versus_strict_protocol():
    gt = [((1.0, 0.0), 0.0)]
    ten_degrees = [tilted(10.0, 0.0)]
    assert precision_recall_f1(ten_degrees, gt, "loose")["tp"] == 1
    assert precision_recall_f1(ten_degrees, gt, "strict")["tp"] == 0
    shifted = [((1.0, 0.0), 0.2)]
    assert precision_recall_f1(shifted, gt, "loose")["tp"] == 1
    assert precision_recall_f1(shifted, gt, "strict")["tp"] == 0
    # Strict bounds are inclusive, loose ones exclusive.
    assert precision_recall_f1([((1.0, 0.0), 0.05)], gt, "strict")["tp"] == 1
    assert precision_recall_f1([((1.0, 0.0), 0.3)], gt, "loose")["tp"] == 0
    assert precision_recall_f1([tilted(25.0, 0.0)], gt, "loose")["tp"] == 0
    assert precision_recall_f1([tilted(4.0, 0.04)], gt, "strict")["tp"] == 1


def test_empty_cases():
    both = precision_recall_f1([], [])
    assert both == {"precision": 1.0, "recall": 1.0, "f1": 1.0, "tp": 0, "fp": 0, "fn": 0}
    nothing_found = precision_recall_f1([], SQUARE_AXES)
    assert nothing_found == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "tp": 0, "fp": 0, "fn": 4}
    nothing_there = precision_recall_f1(SQUARE_AXES[:1], None)
    assert nothing_there == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "tp": 0, "fp": 1, "fn": 0}


def test_pooled_and_mean_scores():
    shapes = [
        precision_recall_f1(SQUARE_AXES, SQUARE_AXES),  # 4 tp
        precision_recall_f1([((1.0, 1.0), 0.7)], SQUARE_AXES[:1]),  # 1 fp, 1 fn
    ]
    pooled = pooled_scores(shapes)
    assert (pooled["tp"], pooled["fp"], pooled["fn"]) == (4, 1, 1)
    assert pooled["precision"] == pytest.approx(0.8)
    assert pooled["recall"] == pytest.approx(0.8)
    mean = mean_scores(shapes)
    assert mean["precision"] == pytest.approx(0.5)
    assert mean["f1"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="per_shape"):
        mean_scores([])
    with pytest.raises(ValueError, match="per_shape"):
        pooled_scores([{"tp": 1}])


def test_bad_protocol_and_mismatched_dimensions():
    with pytest.raises(ValueError, match="protocol"):
        precision_recall_f1(SQUARE_AXES, SQUARE_AXES, protocol="medium")
    with pytest.raises(ValueError, match="gt_planes"):
        precision_recall_f1(SQUARE_AXES, [((1.0, 0.0, 0.0), 0.0)])
    with pytest.raises(ValueError, match=r"pred_planes\[1\]"):
        precision_recall_f1([((1.0, 0.0), 0.0), ((0.0, 0.0), 1.0)], SQUARE_AXES)


def test_normalized_planes_maps_input_planes_to_normalized_units():
    base = square_outline(400)
    scale, shift = 3.0, np.array([5.0, -2.0])
    points = base * scale + shift
    normalized, norm = normalize(points)
    # The square's vertical axis x = 5 in input coordinates is x = 0 after normalization
    # (the square is centred, max |coordinate| is 3).
    rows = normalized_planes([((1.0, 0.0), 5.0), ((0.0, -2.0), 4.0)], norm)
    np.testing.assert_allclose(rows, [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], atol=1e-12)
    # A Detection carries its own normalization; the result matches the normalized shape.
    det = Detection(
        symmetries=(Symmetry(np.array([0.0, 1.0]), 1.0, 1.0, 1.0),), points=points,
        normalization=norm)
    row = normalized_planes(det)[0]
    np.testing.assert_allclose(row, [0.0, 1.0, 1.0], atol=1e-12)
    assert np.allclose(normalized, base)
    with pytest.raises(ValueError, match="normalization"):
        normalized_planes(SQUARE_AXES, None)


# ------------------------------------------------------------------------------- association


def test_association_of_square_axes_is_near_one_and_random_plane_near_zero():
    points = square_outline(400)
    eps = 0.01  # a fifth of the spacing 0.02
    fractions = association_fractions(points, SQUARE_AXES, eps)
    assert np.all(fractions > 0.99)
    assert association(points, SQUARE_AXES, eps) > 0.99
    skew = [((0.3, 0.8), 0.37)]
    assert association_fractions(points, skew, eps)[0] < 0.05
    assert association(points, skew, eps) < 0.05


def test_association_excludes_the_trivial_self_match():
    # Points on the plane reflect onto themselves; with spacing 0.1 > eps no other point is near.
    points = np.column_stack([np.zeros(11), np.linspace(-0.5, 0.5, 11)])
    assert association_fractions(points, [((1.0, 0.0), 0.0)], 0.01)[0] == 0.0
    # Duplicated points do match each other.
    doubled = np.vstack([points, points])
    assert association_fractions(doubled, [((1.0, 0.0), 0.0)], 0.01)[0] == 1.0


def test_association_is_the_area_under_the_survival_curve_and_equals_the_mean():
    points = square_outline(400)
    rng = np.random.default_rng(3)
    planes = [(unit(rng.normal(size=2)), rng.uniform(-0.5, 0.5)) for _ in range(6)]
    planes += SQUARE_AXES[:2]
    fractions = association_fractions(points, planes, 0.03)
    assert np.ptp(fractions) > 0.5  # a spread of fractions, not a trivial case
    score = association(points, planes, 0.03, n_grid=20001)
    assert score == pytest.approx(fractions.mean(), abs=1e-3)
    assert association(points, [], 0.03) == 0.0


def test_association_rejects_bad_input():
    points = square_outline(40)
    with pytest.raises(ValueError, match="eps"):
        association(points, SQUARE_AXES, 0.0)
    with pytest.raises(ValueError, match="points"):
        association(points[:, 0], SQUARE_AXES, 0.1)
    with pytest.raises(ValueError, match="points"):
        association(np.full((5, 2), np.nan), SQUARE_AXES, 0.1)
    with pytest.raises(ValueError, match="planes"):
        association(points, [((1.0, 0.0, 0.0), 0.0)], 0.1)
    with pytest.raises(ValueError, match="n_grid"):
        association(points, SQUARE_AXES, 0.1, n_grid=1)
    # a value of the wrong type is a TypeError (symlib.validation)
    with pytest.raises(TypeError, match="n_grid"):
        association(points, SQUARE_AXES, 0.1, n_grid=2.5)
    with pytest.raises(TypeError, match="eps"):
        association(points, SQUARE_AXES, "0.1")


# ------------------------------------------------------------------------------- compression


def hausdorff(a, b):
    return max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max())


def test_compression_round_trip_and_ratio_on_a_symmetric_shape():
    rng = np.random.default_rng(0)
    # Noise breaks exact mirror pairs, so removals use the tolerance and errors could pile up.
    points = square_outline(800) + rng.normal(scale=0.002, size=(800, 2))
    eps = 0.02
    packed = compress(points, SQUARE_AXES, eps)
    assert isinstance(packed, Compressed)
    assert packed.ratio < 0.2  # 4 axes leave about an eighth of the outline
    assert len(packed.plane_indices) >= 3
    assert sum(packed.n_removed) + len(packed.retained) == len(points)
    decoded = decompress(packed)
    assert hausdorff(points, decoded) <= eps + 1e-12
    # The byte count is exactly the documented format.
    d = 2
    expected = 4 * d * len(packed.retained) + sum(
        4 * (d + 1) + 4 + math.ceil(m.size / 8) for m in packed.source_masks)
    assert packed.nbytes == expected
    assert packed.original_nbytes == 4 * d * len(points)
    # Same input, same result.
    again = compress(points, SQUARE_AXES, eps)
    np.testing.assert_array_equal(again.retained, packed.retained)
    np.testing.assert_array_equal(again.plane_indices, packed.plane_indices)


def test_compression_uses_the_best_plane_first():
    points = square_outline(400)
    # The vertical axis removes one half; the skew plane removes too little to pay for itself.
    packed = compress(points, [((0.3, 0.8), 0.37), ((1.0, 0.0), 0.0)], 0.01)
    assert packed.plane_indices.tolist() == [1]
    assert packed.n_removed == (200,)
    np.testing.assert_allclose(packed.planes[0], [1.0, 0.0, 0.0])


def test_compression_without_useful_planes_keeps_everything():
    points = square_outline(200)
    for planes in ([], [((0.3, 0.8), 0.37)]):
        packed = compress(points, planes, 0.01)
        assert packed.ratio == 1.0
        assert len(packed.plane_indices) == 0
        np.testing.assert_array_equal(decompress(packed), points)


def test_compression_rejects_bad_input():
    points = square_outline(40)
    with pytest.raises(ValueError, match="eps"):
        compress(points, SQUARE_AXES, -1.0)
    with pytest.raises(ValueError, match="planes"):
        compress(points, [((1.0, 0.0), np.nan)], 0.1)
    with pytest.raises(ValueError, match="compressed"):
        decompress(points)


def test_library_ground_truth_planes_are_accepted():
    shape = load_shape("square")
    normalized, norm = normalize(shape.points)
    gt = normalized_planes(shape.planes, norm)
    assert gt.shape == (4, 3)
    assert precision_recall_f1(gt[::-1], gt)["f1"] == 1.0
    # Ground truth maps the sampled outline onto itself: association near 1, compression < 1/4.
    assert association(normalized, gt, 0.02) > 0.9
    assert compress(normalized, gt, 0.02).ratio < 0.25


# ---------------------------------------------------------------------------------- ranking

X_AXIS, Y_AXIS, DIAGONAL = ((1.0, 0.0), 0.0), ((0.0, 1.0), 0.0), ((1.0, 1.0), 0.0)


def test_a_perfect_ranking_has_ap_one():
    # every true axis ranked above the one false positive
    preds = SQUARE_AXES[:2] + [((1.0, 0.0), 0.7)]
    result = ranked_scores([ranked_matches(preds, [0.9, 0.8, 0.1], SQUARE_AXES[:2])])
    assert result["ap"] == pytest.approx(1.0)
    assert result["best_f1"] == pytest.approx(1.0) and result["best_threshold"] == 0.8
    np.testing.assert_allclose(result["precision"], [1.0, 1.0, 2 / 3])
    np.testing.assert_allclose(result["recall"], [0.5, 1.0, 1.0])


def test_ap_of_a_false_positive_ranked_first():
    # fp, tp, tp: precision 0, 1/2, 2/3 at recall 0, 1/2, 1; the envelope is 2/3 throughout
    gt = [X_AXIS, Y_AXIS]
    matches = ranked_matches([DIAGONAL, X_AXIS, Y_AXIS], [0.9, 0.8, 0.7], gt)
    assert list(matches["flags"]) == ["fp", "tp", "tp"] and matches["n_gt"] == 2
    result = ranked_scores([matches])
    assert result["ap"] == pytest.approx(2 / 3)
    assert result["best_f1"] == pytest.approx(0.8) and result["best_threshold"] == 0.7
    np.testing.assert_array_equal(result["thresholds"], [0.9, 0.8, 0.7])
    np.testing.assert_array_equal(result["tp"], [0, 1, 2])
    np.testing.assert_array_equal(result["fp"], [1, 1, 1])


def test_ap_pools_shapes_and_uses_the_precision_envelope():
    # pooled order: tp (0.9, shape 1), fp (0.8, shape 2), tp (0.6, shape 2);
    # precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1: AP = 1/2 * 1 + 1/2 * 2/3
    first = ranked_matches([X_AXIS], [0.9], [X_AXIS])
    second = ranked_matches([DIAGONAL, Y_AXIS], [0.8, 0.6], [Y_AXIS])
    result = ranked_scores([first, second])
    assert result["ap"] == pytest.approx(5 / 6)
    assert result["n_gt"] == 2
    assert result["best_f1"] == pytest.approx(0.8) and result["best_threshold"] == 0.6


def test_ranked_matching_follows_confidence_not_list_order():
    # two predictions near the same axis: the more confident one is the true positive
    near, far = ((1.0, 0.0), 0.01), ((1.0, 0.0), 0.03)
    matches = ranked_matches([far, near], [0.2, 0.9], [X_AXIS])
    assert list(matches["flags"]) == ["fp", "tp"]
    np.testing.assert_array_equal(matches["scores"], [0.2, 0.9])


def test_tied_confidences_enter_together():
    result = ranked_scores([ranked_matches([X_AXIS, DIAGONAL], [0.5, 0.5], [X_AXIS])])
    np.testing.assert_array_equal(result["thresholds"], [0.5])
    assert result["precision"][0] == 0.5 and result["ap"] == pytest.approx(0.5)


def test_dont_care_matches_are_ignored():
    gt = [X_AXIS, Y_AXIS]
    dont_care = [False, True]
    matches = ranked_matches([Y_AXIS, DIAGONAL, X_AXIS], [0.9, 0.8, 0.7], gt, dont_care=dont_care)
    assert list(matches["flags"]) == ["ign", "fp", "tp"] and matches["n_gt"] == 1
    result = ranked_scores([matches])
    # only fp (0.8) and tp (0.7) count: precision 0 then 1/2 at recall 0 then 1
    assert result["ap"] == pytest.approx(0.5)
    np.testing.assert_array_equal(result["thresholds"], [0.8, 0.7])
    # At the default threshold: the ignored prediction is no fp, the don't-care axis no fn.
    s = precision_recall_f1([Y_AXIS, DIAGONAL, X_AXIS], gt, dont_care=dont_care)
    assert (s["tp"], s["fp"], s["fn"]) == (1, 1, 0)
    everything = precision_recall_f1([Y_AXIS, DIAGONAL, X_AXIS], gt)
    assert (everything["tp"], everything["fp"], everything["fn"]) == (2, 1, 0)
    # A missed don't-care axis is no false negative.
    missed = precision_recall_f1([X_AXIS], gt, dont_care=dont_care)
    assert missed == {"precision": 1.0, "recall": 1.0, "f1": 1.0, "tp": 1, "fp": 0, "fn": 0}
    # Matching runs against every plane: a prediction on a don't-care axis takes that axis and
    # is ignored, it does not become a false positive.
    assert list(ranked_matches([Y_AXIS], [1.0], gt, dont_care=[True, True])["flags"]) == ["ign"]


def test_ranked_empty_cases():
    no_predictions = ranked_scores([ranked_matches([], [], [X_AXIS]), ranked_matches(
        None, np.zeros(0), [Y_AXIS])])
    assert no_predictions["ap"] == 0.0 and no_predictions["best_f1"] == 0.0
    assert no_predictions["best_threshold"] == math.inf and no_predictions["n_gt"] == 2
    assert no_predictions["thresholds"].shape == (0,)
    # no counted ground truth: AP undefined, and keeping nothing is a perfect F1
    no_truth = ranked_scores([ranked_matches([X_AXIS], [0.3], None)])
    assert math.isnan(no_truth["ap"]) and no_truth["best_f1"] == 1.0
    assert no_truth["best_threshold"] == math.inf
    assert math.isnan(ranked_scores([])["ap"])
    # only false positives with ground truth: every threshold scores 0, keeping nothing first
    all_wrong = ranked_scores([ranked_matches([DIAGONAL], [0.3], [X_AXIS])])
    assert all_wrong["ap"] == 0.0 and all_wrong["best_f1"] == 0.0
    assert all_wrong["best_threshold"] == math.inf


def test_ranked_bad_arguments():
    with pytest.raises(ValueError, match="scores: expected one confidence per prediction"):
        ranked_matches([X_AXIS, Y_AXIS], [0.5], [X_AXIS])
    with pytest.raises(ValueError, match="scores: contains NaN"):
        ranked_matches([X_AXIS], [np.nan], [X_AXIS])
    with pytest.raises(ValueError, match="scores"):
        ranked_matches([X_AXIS], [[0.5]], [X_AXIS])
    with pytest.raises(ValueError, match="dont_care: expected one flag per ground-truth plane"):
        ranked_matches([X_AXIS], [0.5], [X_AXIS], dont_care=[True, False])
    with pytest.raises(ValueError, match="dont_care: expected booleans"):
        precision_recall_f1([X_AXIS], [X_AXIS], dont_care=[0.5])
    with pytest.raises(ValueError, match="protocol"):
        ranked_matches([X_AXIS], [0.5], [X_AXIS], protocol="medium")
    with pytest.raises(ValueError, match=r"per_shape\[0\]: expected a dict from ranked_matches"):
        ranked_scores([{"tp": 1}])
    with pytest.raises(ValueError, match=r"per_shape\[0\]"):
        ranked_scores([{"scores": [0.1], "flags": ["maybe"], "n_gt": 1}])


def _random_shape(rng):
    """Ground truth, don't-care mask, predictions (near-true or random) and tied scores."""
    n_gt = int(rng.integers(0, 4))
    angles = rng.uniform(0, 180, n_gt)
    gt = [tilted(a, o) for a, o in zip(angles, rng.uniform(-0.5, 0.5, n_gt), strict=True)]
    dont_care = rng.random(n_gt) < 0.3
    preds = []
    for _ in range(int(rng.integers(0, 6))):
        if gt and rng.random() < 0.6:
            normal, offset = gt[int(rng.integers(len(gt)))]
            a = math.degrees(math.atan2(normal[1], normal[0])) + rng.normal(0, 3)
            preds.append(tilted(a, offset + rng.normal(0, 0.03)))
        else:
            preds.append(tilted(rng.uniform(0, 180), rng.uniform(-0.5, 0.5)))
    scores = rng.integers(0, 5, len(preds)) / 4.0  # few values: many ties
    return gt, dont_care, preds, scores


@settings(max_examples=40)
@given(st.integers(0, 2**32 - 1))
def test_best_f1_equals_a_brute_force_sweep(seed):
    rng = np.random.default_rng(seed)
    shapes = [_random_shape(rng) for _ in range(int(rng.integers(1, 5)))]
    for protocol in ("strict", "loose"):
        result = ranked_scores([ranked_matches(p, s, g, protocol, dc) for g, dc, p, s in shapes])
        best = None
        for t in sorted({float(v) for *_, s in shapes for v in s} | {math.inf}, reverse=True):
            per_shape = []
            for gt, dc, preds, scores in shapes:
                order = np.argsort(-scores, kind="stable")
                kept = [preds[i] for i in order if scores[i] >= t]
                per_shape.append(precision_recall_f1(kept, gt, protocol, dc))
            f1 = pooled_scores(per_shape)["f1"]
            if best is None or f1 > best[0] + 1e-12:
                best = (f1, t)
            k = np.flatnonzero(result["thresholds"] == t)
            if k.size:  # the curve's point at t is the pooled F1 of the kept predictions
                assert result["f1"][k[0]] == pytest.approx(f1)
        assert result["best_f1"] == pytest.approx(best[0])
        assert result["best_threshold"] == best[1]
