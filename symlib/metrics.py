"""Detected planes scored against ground truth (paper Section 4.6).

All measures are on planes {x : normal @ x == offset}:

* `plane_distance` -- the angle between two planes and the difference of their offsets, with
  (n, o) and (-n, -o) identified as the same plane (`symlib.planes.plane_gap`).
* `precision_recall_f1` -- one-to-one greedy matching of predictions to ground truth under a
  `loose` protocol (the tolerance of the authors' evaluation: angle < 20 degrees, offset < 0.3)
  and a `strict` one (angle <= 5 degrees, offset <= 0.05); `pooled_scores` and `mean_scores`
  aggregate per-shape results over a benchmark.
* `ranked_matches` / `ranked_scores` -- ranked evaluation as in the symmetry-detection
  competitions (Funk et al. 2017): the predictions of many shapes pooled and sorted by
  confidence, a threshold swept over them, the precision-recall curve, its average precision
  (all-points interpolated) and the best F1 over the sweep.

The measures that need no ground truth are `symlib.association_score` (a precision proxy) and
`symlib.compression` (a recall proxy).

Units. The protocol tolerances are lengths in *normalized shape units* (the shape centred at its
centre of mass and scaled into [-1, 1]^d, paper Section 4.5), so planes handed to
`precision_recall_f1` must be in normalized units: `normalized_planes` converts planes given in
input coordinates (a `Detection`, `Symmetry` objects or ``(normal, offset)`` pairs) with the
shape's `symlib.shapes.Normalization`.

"Don't care" ground truth. The plane metrics take an optional `dont_care` mask over the
ground-truth planes (e.g. partial planes whose part is a small share of the shape): matching runs
against every ground-truth plane, a prediction matched to a don't-care plane is neither a true nor
a false positive, and a don't-care plane left unmatched is not a false negative.

Planes may be given in any form `symlib.planes.as_planes` accepts: ``(normal, offset)``
pairs, rows ``[*normal, offset]`` of an array of shape (m, d + 1), objects with ``normal`` and
``offset`` attributes (`symlib.symmetry.Symmetry`, `symlib.parts.Plane`), or a `Detection` (its
symmetries).
"""

from __future__ import annotations

import numpy as np

# association and compression moved to their own modules; imported here only so that
# ``from symlib.metrics import compress`` keeps working until every importer is updated.
from symlib.planes import as_plane, as_planes, plane_gap, plane_gaps
from symlib.symmetry import Detection
from symlib.validation import check_choice

#: Matching tolerances: (largest angle in degrees, largest offset difference in normalized shape
#: units, whether the bounds themselves count as a match).
PROTOCOLS = {
    "loose": (20.0, 0.3, False),
    "strict": (5.0, 0.05, True),
}


# --------------------------------------------------------------------------------------------
# planes
# --------------------------------------------------------------------------------------------


def normalized_planes(planes, normalization=None):
    """Map planes from input coordinates to normalized shape units.

    Parameters
    ----------
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Planes in input coordinates (as `symlib.detect` and `symlib.baselines` return them, or
        ground truth annotated on the raw shape).
    normalization : symlib.shapes.Normalization
        The normalization of the shape (``Detection.normalization``, or the second value of
        `symlib.shapes.normalize`); its ``plane_to_normalized`` is applied to every plane.
        Optional when `planes` is a `Detection`: its own ``normalization`` is used.

    Returns
    -------
    array, shape (m, d + 1)
        Rows ``[*unit_normal, offset]`` with the offset in normalized shape units.
    """
    if normalization is None and isinstance(planes, Detection):
        normalization = planes.normalization
    rows = as_planes(planes)
    if normalization is None or not hasattr(normalization, "plane_to_normalized"):
        raise ValueError("normalization: expected a symlib.shapes.Normalization")
    if rows.shape[0] == 0:
        return rows
    d = rows.shape[1] - 1
    return as_planes([normalization.plane_to_normalized(r[:d], r[d]) for r in rows])


def plane_distance(a, b):
    """Angle and offset difference between two planes given in any form, (n, o) ~ (-n, -o).

    `symlib.planes.plane_gap` on the planes converted by `symlib.planes.as_plane`: the
    normal of `b` is oriented to agree with that of `a`, so the angle lies in [0, 90] degrees.

    Parameters
    ----------
    a, b : Symmetry, tuple (normal, offset) or array, shape (d + 1,)
        Planes of the same dimension in the same units; the matching protocols assume
        normalized shape units.

    Returns
    -------
    angle_deg, offset_diff : float
        Degrees, and the units of the planes (see `symlib.planes.plane_gap`).
    """
    a, b = as_plane(a, "a"), as_plane(b, "b")
    if a[0].size != b[0].size:
        raise ValueError("b: planes must have the same dimension as a")
    return plane_gap(a, b)


def _distance_matrix(pred, gt):
    """Angles (degrees) and offset differences between all pairs of plane rows."""
    d = pred.shape[1] - 1
    return plane_gaps(pred[:, :d], pred[:, d], gt[:, :d], gt[:, d])


# --------------------------------------------------------------------------------------------
# precision, recall, F1
# --------------------------------------------------------------------------------------------


def match_planes(pred_planes, gt_planes, protocol="strict"):
    """One-to-one greedy matching of predicted planes to ground-truth planes.

    Predictions are taken in the given order (strongest first); each is matched to the closest
    still unmatched ground-truth plane within the protocol's tolerances, closeness being
    ``angle / max_angle + offset / max_offset``.

    Parameters
    ----------
    pred_planes, gt_planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Planes in normalized shape units (see `normalized_planes`).
    protocol : {"strict", "loose"}
        ``"loose"``: angle < 20 degrees and offset < 0.3 (the authors' evaluation);
        ``"strict"``: angle <= 5 degrees and offset <= 0.05.

    Returns
    -------
    list of (int, int)
        Pairs ``(prediction index, ground-truth index)``, in prediction order.
    """
    max_angle, max_offset, inclusive = PROTOCOLS[check_choice(protocol, "protocol", PROTOCOLS)]
    pred = as_planes(pred_planes, "pred_planes")
    gt = as_planes(gt_planes, "gt_planes")
    if len(pred) == 0 or len(gt) == 0:
        return []
    if pred.shape[1] != gt.shape[1]:
        raise ValueError("gt_planes: planes must have the same dimension as pred_planes")
    angle, offset = _distance_matrix(pred, gt)
    if inclusive:
        ok = (angle <= max_angle) & (offset <= max_offset)
    else:
        ok = (angle < max_angle) & (offset < max_offset)
    cost = np.where(ok, angle / max_angle + offset / max_offset, np.inf)
    taken = np.zeros(len(gt), dtype=bool)
    pairs = []
    for i in range(len(pred)):
        row = np.where(taken, np.inf, cost[i])
        j = int(np.argmin(row))
        if np.isfinite(row[j]):
            taken[j] = True
            pairs.append((i, j))
    return pairs


def _dont_care(dont_care, n_gt):
    """The don't-care mask as bool array, shape (n_gt,), checked; None means none."""
    if dont_care is None:
        return np.zeros(n_gt, dtype=bool)
    mask = np.asarray(dont_care)
    if mask.ndim != 1 or mask.size != n_gt:
        raise ValueError(f"dont_care: expected one flag per ground-truth plane ({n_gt}), got "
                         f"shape {mask.shape}")
    if mask.size and not (mask.dtype == bool or np.all((mask == 0) | (mask == 1))):
        raise ValueError("dont_care: expected booleans (True marks a don't-care plane)")
    return mask.astype(bool)


def _match_flags(pred, gt, protocol, dont_care):
    """Flags of predictions (rows, in matching order) against ground-truth rows.

    Returns an array of str, shape (m,), with "tp", "fp" or "ign" (matched to a don't-care
    plane), and the number of counted (not don't-care) ground-truth planes.
    """
    care = ~_dont_care(dont_care, len(gt))
    flags = np.full(len(pred), "fp", dtype="<U3")
    for i, j in match_planes(pred, gt, protocol):
        flags[i] = "tp" if care[j] else "ign"
    return flags, int(care.sum())


def _scores(tp, fp, fn):
    """Precision, recall and F1 from counts, with the documented empty-set conventions."""
    n_pred, n_gt = tp + fp, tp + fn
    if n_pred == 0 and n_gt == 0:
        precision = recall = 1.0
    else:
        # An empty denominator with a non-empty other set scores 0: predicting nothing for a
        # shape with symmetries, or anything for a shape without, earns no credit.
        precision = tp / n_pred if n_pred else 0.0
        recall = tp / n_gt if n_gt else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return {"precision": precision, "recall": recall, "f1": f1, "tp": tp, "fp": fp, "fn": fn}


def precision_recall_f1(pred_planes, gt_planes, protocol="strict", dont_care=None):
    """Precision, recall and F1 of predicted planes against ground truth (paper Section 4.6).

    Matching is one-to-one and greedy in prediction order (`match_planes`): a prediction that
    finds no unmatched ground-truth plane within tolerance is a false positive, and every
    ground-truth plane left unmatched is a false negative. With `dont_care`, matching still runs
    against every ground-truth plane, but a prediction matched to a don't-care plane is counted
    neither as a true nor as a false positive, and an unmatched don't-care plane is not a false
    negative.

    Empty cases: with no predictions and no ground truth all three scores are 1 (nothing to find
    and nothing wrongly found). Otherwise a ratio with an empty denominator is 0 by convention:
    no predictions on a shape with ground truth gives precision 0 (and recall 0), and predictions
    on a shape without ground truth give recall 0 (and precision 0). F1 is 0 when precision and
    recall are both 0.

    Parameters
    ----------
    pred_planes, gt_planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Planes in normalized shape units (see `normalized_planes`); predictions strongest first.
    protocol : {"strict", "loose"}
        See `match_planes`.
    dont_care : array of bool, shape (g,), optional
        True for the ground-truth planes that do not count; None: every plane counts.

    Returns
    -------
    dict
        ``precision``, ``recall``, ``f1`` (floats in [0, 1]) and the counts ``tp``, ``fp``, ``fn``
        (predictions matched to don't-care planes are in none of them).
    """
    pred = as_planes(pred_planes, "pred_planes")
    gt = as_planes(gt_planes, "gt_planes")
    flags, n_gt = _match_flags(pred, gt, protocol, dont_care)
    tp = int(np.sum(flags == "tp"))
    return _scores(tp, int(np.sum(flags == "fp")), n_gt - tp)


def pooled_scores(per_shape):
    """Benchmark scores pooled over shapes: counts summed, then precision, recall and F1.

    Parameters
    ----------
    per_shape : sequence of dict
        Results of `precision_recall_f1`, one per shape.

    Returns
    -------
    dict
        Same keys as `precision_recall_f1`, from the summed ``tp``, ``fp``, ``fn``; shapes with
        many symmetries weigh more. The empty-set conventions of `precision_recall_f1` apply to
        the totals.
    """
    per_shape = list(per_shape)
    try:
        tp, fp, fn = (int(sum(s[key] for s in per_shape)) for key in ("tp", "fp", "fn"))
    except (KeyError, TypeError) as err:
        raise ValueError("per_shape: expected dicts from precision_recall_f1") from err
    return _scores(tp, fp, fn)


def mean_scores(per_shape):
    """Benchmark scores averaged per shape: the mean of each shape's precision, recall and F1.

    Parameters
    ----------
    per_shape : sequence of dict
        Results of `precision_recall_f1`, one per shape (at least one).

    Returns
    -------
    dict
        ``precision``, ``recall``, ``f1`` (means over shapes; every shape weighs the same) and the
        summed counts ``tp``, ``fp``, ``fn``.
    """
    per_shape = list(per_shape)
    if not per_shape:
        raise ValueError("per_shape: expected at least one shape")
    try:
        out = {k: float(np.mean([s[k] for s in per_shape])) for k in ("precision", "recall", "f1")}
        out.update({k: int(sum(s[k] for s in per_shape)) for k in ("tp", "fp", "fn")})
    except (KeyError, TypeError) as err:
        raise ValueError("per_shape: expected dicts from precision_recall_f1") from err
    return out


# --------------------------------------------------------------------------------------------
# ranked evaluation
# --------------------------------------------------------------------------------------------

#: Flags of `ranked_matches`: true positive, false positive, matched to a don't-care plane.
RANKED_FLAGS = ("tp", "fp", "ign")


def _check_scores(scores, n_pred):
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 1 or scores.size != n_pred:
        raise ValueError(f"scores: expected one confidence per prediction ({n_pred}), got shape "
                         f"{scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise ValueError("scores: contains NaN or infinite values")
    return scores


def ranked_matches(pred_planes, scores, gt_planes, protocol="strict", dont_care=None):
    """Flag each prediction of one shape as true positive, false positive or ignored, for ranking.

    The predictions are matched one-to-one and greedily in decreasing confidence (`match_planes`
    on the predictions sorted by `scores`; ties keep the given order). A threshold t keeps the
    predictions with confidence >= t, a prefix of that order, and greedy matching of a prefix is
    the prefix of the greedy matching, so a prediction's flag does not depend on the threshold:
    it is computed once here, and `ranked_scores` sweeps the threshold over the flags.

    Parameters
    ----------
    pred_planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Predictions in normalized shape units (see `normalized_planes`).
    scores : array, shape (m,)
        Their confidences (finite; higher is more confident), e.g. ``Symmetry.confidence``.
    gt_planes : Detection, sequence of planes, or array, shape (g, d + 1)
        Ground truth in normalized shape units.
    protocol : {"strict", "loose"}
        See `match_planes`.
    dont_care : array of bool, shape (g,), optional
        True for the ground-truth planes that do not count (see the module docstring); None:
        every plane counts.

    Returns
    -------
    dict
        ``scores`` (array, shape (m,)): the confidences; ``flags`` (array of str, shape (m,)):
        ``"tp"``, ``"fp"`` or ``"ign"`` (matched to a don't-care plane), both in the order the
        predictions were given; ``n_gt`` (int): the number of counted ground-truth planes.
    """
    pred = as_planes(pred_planes, "pred_planes")
    gt = as_planes(gt_planes, "gt_planes")
    scores = _check_scores(scores, len(pred))
    order = np.argsort(-scores, kind="stable")
    sorted_flags, n_gt = _match_flags(pred[order], gt, protocol, dont_care)
    flags = np.empty_like(sorted_flags)
    flags[order] = sorted_flags
    return {"scores": scores, "flags": flags, "n_gt": n_gt}


def _pool_ranked(per_shape):
    """Counted predictions of all shapes (scores, is-tp), sorted by decreasing score; n_gt."""
    scores, hits, n_gt = [], [], 0
    for k, shape in enumerate(per_shape):
        try:
            s = np.asarray(shape["scores"], dtype=float).reshape(-1)
            f = np.asarray(shape["flags"]).reshape(-1)
            n = int(shape["n_gt"])
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"per_shape[{k}]: expected a dict from ranked_matches") from err
        if s.size != f.size or not np.all(np.isin(f, RANKED_FLAGS)) or n < 0:
            raise ValueError(f"per_shape[{k}]: expected a dict from ranked_matches")
        if not np.all(np.isfinite(s)):
            raise ValueError(f"per_shape[{k}]: scores contain NaN or infinite values")
        counted = f != "ign"
        scores.append(s[counted])
        hits.append(f[counted] == "tp")
        n_gt += n
    scores = np.concatenate(scores) if scores else np.zeros(0)
    hits = np.concatenate(hits) if hits else np.zeros(0, dtype=bool)
    order = np.argsort(-scores, kind="stable")
    return scores[order], hits[order], n_gt


def ranked_scores(per_shape):
    """Precision-recall curve, average precision and best F1 of predictions pooled over shapes.

    The counted predictions of every shape (those not matched to a don't-care plane) are pooled
    and sorted by decreasing confidence; the threshold t is swept over their distinct values,
    keeping the predictions with confidence >= t, and true and false positives are summed over
    the shapes, as `pooled_scores` does at one threshold (Funk et al. 2017). The flags come from
    `ranked_matches` and do not depend on the threshold.

    Average precision is the *all-points interpolated* AP of PASCAL VOC 2010 and later: the area
    under the monotone precision envelope p_interp(r) = max_{r' >= r} p(r'), i.e.
    AP = sum_k (r_k - r_{k-1}) p_interp(r_k) over the curve's points with r_0 = 0 (no 11-point
    sampling). The best F1 is the largest pooled F1 over the sweep, including the threshold that
    keeps nothing; ties go to the highest threshold.

    Empty cases: with counted ground truth but no counted predictions, AP and the best F1 are 0.
    Without any counted ground-truth plane recall is undefined: AP is NaN, and the best F1 is 1,
    reached by keeping nothing (the empty-set convention of `precision_recall_f1`).

    Parameters
    ----------
    per_shape : sequence of dict
        Results of `ranked_matches`, one per shape (all with the same protocol and ground-truth
        rule).

    Returns
    -------
    dict
        ``ap`` (float); ``best_f1`` (float) and ``best_threshold`` (float: the confidence t
        that keeps the predictions reaching it, ``inf`` when keeping nothing is best);
        ``n_gt`` (int, counted ground-truth planes) and the curve, one entry per distinct
        confidence in decreasing order: ``thresholds``, ``precision``, ``recall``, ``f1``
        (arrays of float, shape (k,)) and ``tp``, ``fp`` (arrays of int, shape (k,)).
    """
    scores, hits, n_gt = _pool_ranked(list(per_shape))
    tp_cum, fp_cum = np.cumsum(hits), np.cumsum(~hits)
    # A threshold keeps whole groups of tied confidences: the curve has a point at the last
    # prediction of each group.
    last = np.flatnonzero(np.append(scores[1:] != scores[:-1], scores.size > 0))
    tp, fp = tp_cum[last].astype(int), fp_cum[last].astype(int)
    thresholds = scores[last]
    precision = tp / np.maximum(tp + fp, 1)
    recall = tp / n_gt if n_gt else np.zeros(len(tp))
    f1 = 2 * tp / np.maximum(2 * tp + fp + (n_gt - tp), 1)
    if n_gt:
        envelope = np.maximum.accumulate(precision[::-1])[::-1]
        ap = float(np.sum(np.diff(np.concatenate([[0.0], recall])) * envelope))
    else:
        ap = float("nan")
    # keeping nothing: F1 0 with ground truth, 1 without
    best_f1, best_threshold = (0.0 if n_gt else 1.0), float("inf")
    if len(f1) and f1.max() > best_f1:
        k = int(np.argmax(f1))
        best_f1, best_threshold = float(f1[k]), float(thresholds[k])
    return {"ap": ap, "best_f1": best_f1, "best_threshold": best_threshold, "n_gt": n_gt,
            "thresholds": thresholds, "precision": precision, "recall": recall, "f1": f1,
            "tp": tp, "fp": fp}
