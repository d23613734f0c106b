"""Evaluation metrics for detected reflective symmetries (paper Section 4.6).

Five measures, all on planes {x : normal @ x == offset}:

* `plane_distance` -- the angle between two planes and the difference of their offsets, with
  (n, o) and (-n, -o) identified as the same plane.
* `precision_recall_f1` -- one-to-one greedy matching of predictions to ground truth under a
  `loose` protocol (the tolerance of the authors' evaluation: angle < 20 degrees, offset < 0.3)
  and a `strict` one (angle <= 5 degrees, offset <= 0.05); `pooled_scores` and `mean_scores`
  aggregate per-shape results over a benchmark.
* `ranked_matches` / `ranked_scores` -- ranked evaluation as in the symmetry-detection
  competitions (Funk et al. 2017): the predictions of many shapes pooled and sorted by
  confidence, a threshold swept over them, the precision-recall curve, its average precision
  (all-points interpolated) and the best F1 over the sweep.
* `association` -- the area under the curve "share of symmetries whose associated fraction of
  points exceeds tau", tau in [0, 1] (a precision proxy).
* `compress` / `decompress` -- greedy sequential compression of the point set by the symmetries;
  its byte ratio is a recall proxy (lower is better).

Units. The protocol tolerances are lengths in *normalized shape units* (the shape centred at its
centre of mass and scaled into [-1, 1]^d, paper Section 4.5), so planes handed to
`precision_recall_f1` must be in normalized units: `normalized_planes` converts planes given in
input coordinates (a `Detection`, `Symmetry` objects or ``(normal, offset)`` pairs) with the
shape's `symlib.shapes.Normalization`. `association` and `compress` take `eps` in the units of the
points they are given; use normalized points and planes to compare across shapes.

"Don't care" ground truth. The plane metrics take an optional `dont_care` mask over the
ground-truth planes (e.g. partial planes whose part is a small share of the shape): matching runs
against every ground-truth plane, a prediction matched to a don't-care plane is neither a true nor
a false positive, and a don't-care plane left unmatched is not a false negative.

Planes may be given as ``(normal, offset)`` pairs, rows ``[*normal, offset]`` of an array of
shape (m, d + 1), objects with ``normal`` and ``offset`` attributes (`symlib.symmetry.Symmetry`,
`symlib.library.Plane`), or a `Detection` (its symmetries).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from symlib.symmetry import Detection, Symmetry, reflect_points

#: Matching tolerances: (largest angle in degrees, largest offset difference in normalized shape
#: units, whether the bounds themselves count as a match).
PROTOCOLS = {
    "loose": (20.0, 0.3, False),
    "strict": (5.0, 0.05, True),
}

_FLOAT_BYTES = 4  # coordinates and plane parameters are counted as float32
_INDEX_BYTES = 4  # the plane index of a step is counted as int32


# --------------------------------------------------------------------------------------------
# planes
# --------------------------------------------------------------------------------------------


def as_plane(plane, name="plane"):
    """Convert one plane to a unit normal and an offset.

    Parameters
    ----------
    plane : Symmetry, symlib.library.Plane, tuple (normal, offset) or array, shape (d + 1,)
        The plane {x : normal @ x == offset}; the normal need not be unit length. Any object
        with ``normal`` and ``offset`` attributes is accepted.
    name : str
        The argument name used in error messages.

    Returns
    -------
    normal : array, shape (d,)
        Unit normal.
    offset : float
        Offset along the unit normal, in the units the plane was given in.
    """
    if isinstance(plane, Symmetry) and plane.kind != "reflection":
        raise ValueError(f"{name}: a {plane.kind} is not a plane; the plane metrics score "
                         "reflections")
    if isinstance(plane, Symmetry) or (hasattr(plane, "normal") and hasattr(plane, "offset")):
        # Symmetry, symlib.library.Plane and alike.
        normal, offset = plane.normal, plane.offset
    elif isinstance(plane, tuple) and len(plane) == 2:
        normal, offset = plane
    else:
        row = np.asarray(plane, dtype=float)
        if row.ndim != 1 or row.size < 3:
            raise ValueError(f"{name}: expected (normal, offset) or a row [*normal, offset]")
        normal, offset = row[:-1], row[-1]
    normal = np.asarray(normal, dtype=float)
    if normal.ndim != 1 or normal.size < 2:
        raise ValueError(f"{name}: the normal must be a vector of length d >= 2")
    offset = float(np.asarray(offset, dtype=float))
    norm = float(np.linalg.norm(normal))
    if not (np.isfinite(norm) and norm > 0 and np.isfinite(offset)):
        raise ValueError(f"{name}: expected a finite plane with a non-zero normal")
    return normal / norm, offset / norm


def as_planes(planes, name="planes", dims=None):
    """Convert a list of planes to an array of rows ``[*unit_normal, offset]``.

    Parameters
    ----------
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        See `as_plane` for the accepted forms of one plane. ``None`` means no planes.
    name : str
        The argument name used in error messages.
    dims : int, optional
        The required dimension d of the normals.

    Returns
    -------
    array, shape (m, d + 1)
        Unit normals and offsets, in the order given (strongest first for detections).
    """
    if planes is None:
        planes = ()
    if isinstance(planes, Detection):
        planes = planes.symmetries
    if isinstance(planes, np.ndarray):
        if planes.ndim != 2:
            raise ValueError(f"{name}: an array of planes must have shape (m, d + 1)")
        planes = list(planes)
    rows = []
    for i, plane in enumerate(planes):
        normal, offset = as_plane(plane, name=f"{name}[{i}]")
        rows.append(np.append(normal, offset))
    if not rows:
        width = 0 if dims is None else dims + 1
        return np.zeros((0, width))
    if len({row.size for row in rows}) != 1:
        raise ValueError(f"{name}: all planes must have the same dimension")
    out = np.stack(rows)
    if dims is not None and out.shape[1] != dims + 1:
        raise ValueError(f"{name}: expected planes in {dims} dimensions, got {out.shape[1] - 1}")
    return out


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
    """Angle and offset difference between two planes, identifying (n, o) with (-n, -o).

    The normal of `b` is first oriented to agree with that of `a` (the sign that makes
    ``n_a @ n_b >= 0``), so the angle lies in [0, 90] degrees and the offsets are compared on the
    same orientation. For perpendicular planes both orientations are equally aligned and the
    smaller offset difference is returned.

    Parameters
    ----------
    a, b : Symmetry, tuple (normal, offset) or array, shape (d + 1,)
        Planes in the same units; the matching protocols assume normalized shape units.

    Returns
    -------
    angle_deg : float
        Angle between the normals, in degrees, in [0, 90].
    offset_diff : float
        Absolute difference of the offsets along the aligned unit normals, in the planes' units.
    """
    na, oa = as_plane(a, "a")
    nb, ob = as_plane(b, "b")
    if na.size != nb.size:
        raise ValueError("b: planes must have the same dimension as a")
    cos = float(na @ nb)
    angle = math.degrees(math.acos(min(1.0, abs(cos))))
    if cos > 0:
        diff = abs(oa - ob)
    elif cos < 0:
        diff = abs(oa + ob)
    else:
        diff = min(abs(oa - ob), abs(oa + ob))
    return angle, diff


def _distance_matrix(pred, gt):
    """Angles (degrees) and offset differences between all pairs of plane rows."""
    d = pred.shape[1] - 1
    cos = pred[:, :d] @ gt[:, :d].T
    angle = np.degrees(np.arccos(np.clip(np.abs(cos), 0.0, 1.0)))
    same = np.abs(pred[:, d][:, None] - gt[:, d][None, :])
    flipped = np.abs(pred[:, d][:, None] + gt[:, d][None, :])
    offset = np.where(cos > 0, same, np.where(cos < 0, flipped, np.minimum(same, flipped)))
    return angle, offset


# --------------------------------------------------------------------------------------------
# precision, recall, F1
# --------------------------------------------------------------------------------------------


def _protocol(protocol):
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol: expected one of {sorted(PROTOCOLS)}, got {protocol!r}")
    return PROTOCOLS[protocol]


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
    max_angle, max_offset, inclusive = _protocol(protocol)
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


# --------------------------------------------------------------------------------------------
# association
# --------------------------------------------------------------------------------------------


def _check_points(points, name="points"):
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] < 2 or points.shape[0] < 2:
        raise ValueError(f"{name}: expected an array of shape (n, d) with n >= 2 and d >= 2")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return points


def _check_eps(eps):
    eps = float(eps)
    if not (np.isfinite(eps) and eps > 0):
        raise ValueError(f"eps: expected a positive finite tolerance, got {eps}")
    return eps


def _partner_distance(tree, points, images):
    """Distance from each image to the nearest point of the tree other than its own source."""
    dist, idx = tree.query(images, k=2)
    own = idx[:, 0] == np.arange(len(points))
    return np.where(own, dist[:, 1], dist[:, 0])


def association_fractions(points, planes, eps):
    """For each plane, the share of points whose mirror image lies within `eps` of another point.

    A point on the plane reflects onto itself; that trivial self-match does not count: the image
    of point i is compared with the nearest point other than i (the two nearest neighbours are
    queried).

    Parameters
    ----------
    points : array, shape (n, d)
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        In the units of `points`.
    eps : float
        Tolerance, in the units of `points` (normalized shape units for benchmark scores).

    Returns
    -------
    array, shape (m,)
        Fractions in [0, 1], one per plane, in the given order.
    """
    points = _check_points(points)
    eps = _check_eps(eps)
    rows = as_planes(planes, dims=points.shape[1])
    tree = cKDTree(points)
    d = points.shape[1]
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        images = reflect_points(points, row[:d], row[d])
        out[i] = np.mean(_partner_distance(tree, points, images) <= eps)
    return out


def association(points, planes, eps, n_grid=1001):
    """Association score of a set of symmetries (paper Section 4.6): higher is better.

    With f_j the `association_fractions` of the m planes, the score is the area under the curve
    S(tau) = (1/m) #{j : f_j > tau} for tau in [0, 1], integrated by the trapezoidal rule on
    `n_grid` equally spaced values. S is the survival function of the fractions, so the area
    equals their mean up to the grid step; no planes scores 0.

    Parameters
    ----------
    points : array, shape (n, d)
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        In the units of `points`.
    eps : float
        Tolerance, in the units of `points`.
    n_grid : int
        Number of tau values in [0, 1] (at least 2).

    Returns
    -------
    float
        In [0, 1].
    """
    if int(n_grid) != n_grid or n_grid < 2:
        raise ValueError(f"n_grid: expected an integer >= 2, got {n_grid}")
    fractions = association_fractions(points, planes, eps)
    if fractions.size == 0:
        return 0.0
    tau = np.linspace(0.0, 1.0, int(n_grid))
    survival = np.mean(fractions[None, :] > tau[:, None], axis=1)
    return float(np.sum((survival[1:] + survival[:-1]) * np.diff(tau)) / 2.0)


# --------------------------------------------------------------------------------------------
# compression
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Compressed:
    """A point set compressed by a sequence of reflections (see `compress`).

    Attributes
    ----------
    retained : array, shape (k, d)
        The points stored verbatim (units of the input points).
    planes : array, shape (s, d + 1)
        The planes ``[*unit_normal, offset]`` in the order they were applied when compressing.
    plane_indices : array of int, shape (s,)
        For each step, the index of its plane in the list handed to `compress`.
    source_masks : tuple of s arrays of bool
        ``source_masks[t]`` has one entry per point the decoder holds just before it undoes step
        t; the marked points are reflected in ``planes[t]`` and appended.
    n_removed : tuple of int
        How many input points each step removed.
    n_points : int
        Number of input points n.
    eps : float
        The tolerance: every input point lies within `eps` of a decoded point and vice versa.
    nbytes : int
        Size of the compressed object (see `compress`).
    original_nbytes : int
        Size of the input, ``4 * n * d`` (float32 coordinates).
    """

    retained: np.ndarray
    planes: np.ndarray
    plane_indices: np.ndarray
    source_masks: tuple
    n_removed: tuple
    n_points: int
    eps: float
    nbytes: int
    original_nbytes: int

    @property
    def ratio(self):
        """Compressed bytes / original bytes; lower is better, 1 when nothing was removed."""
        return self.nbytes / self.original_nbytes


def _step_nbytes(d, n_present):
    """Bytes one step costs: its plane, its plane index and its source bit mask."""
    return _FLOAT_BYTES * (d + 1) + _INDEX_BYTES + math.ceil(n_present / 8)


def _greedy_removal(points, alive, error, plane, eps):
    """Which alive points one reflection can remove, and from which alive sources.

    A point x is removable when an alive point s, neither removed nor itself removable in this
    step, lies within eps of its image T(x): decoding reflects s and puts T(s) within
    |T(s) - x| = |s - T(x)| of x. `error` bounds how far each alive point's dependants (points
    already reconstructed from it) are from their originals; reflections are isometries, so
    moving x by delta moves its dependants by delta too, and x is removed only if
    delta + error[x] <= eps keeps every decoded point within eps.

    Points are visited from the negative side of the plane to the positive side, so for a clean
    symmetry one half is removed and the other half becomes the sources.
    """
    d = points.shape[1]
    idx = np.flatnonzero(alive)
    local = points[idx]
    images = reflect_points(local, plane[:d], plane[d])
    tree = cKDTree(local)
    neighbours = tree.query_ball_point(images, r=eps)
    order = np.argsort(local @ plane[:d] - plane[d], kind="stable")
    removed = np.zeros(len(idx), dtype=bool)
    source = np.zeros(len(idx), dtype=bool)
    pairs = []
    for i in order:
        if source[i]:
            continue
        budget = eps - error[idx[i]]
        if budget < 0:
            continue
        best, best_dist = -1, np.inf
        for j in neighbours[i]:
            if j == i or removed[j]:
                continue
            dist = float(np.linalg.norm(images[i] - local[j]))
            if dist <= budget and dist < best_dist:
                best, best_dist = j, dist
        if best >= 0:
            removed[i] = True
            source[best] = True
            pairs.append((idx[i], idx[best], best_dist))
    return pairs


def compress(points, planes, eps):
    """Greedy sequential compression of a point set by reflections (paper Sections 4.6 and 6).

    Each step applies the plane (any of `planes`, reuse allowed) that removes the most of the
    remaining points: a point is removed when its mirror image lies within `eps` of a retained
    point, from which the decoder reconstructs it (`_greedy_removal` explains the rule and the
    error budget that keeps every decoded point within `eps` after several steps). The steps
    stop when no plane saves bytes.

    Byte count (the storage format this ratio assumes):

    * each retained point: d float32 coordinates, ``4 d`` bytes;
    * each step: its plane as d + 1 float32 values, the index of the plane in `planes` as one
      int32, and a bit mask over the points the decoder holds at that step saying which of them
      to reflect, ``ceil(n_present / 8)`` bytes;

    the original is ``4 n d`` bytes. No header is counted. With no planes, or none that helps,
    nothing is removed and the ratio is exactly 1.

    Parameters
    ----------
    points : array, shape (n, d)
    planes : Detection, sequence of planes, or array, shape (m, d + 1)
        Candidate symmetries, in the units of `points`.
    eps : float
        Reconstruction tolerance, in the units of `points`.

    Returns
    -------
    Compressed
    """
    points = _check_points(points)
    eps = _check_eps(eps)
    n, d = points.shape
    rows = as_planes(planes, dims=d)
    alive = np.ones(n, dtype=bool)
    error = np.zeros(n)
    steps = []  # (plane index, {removed point: source point})
    while rows.shape[0] and alive.sum() > 1:
        best = None
        for k, row in enumerate(rows):
            pairs = _greedy_removal(points, alive, error, row, eps)
            if best is None or len(pairs) > len(best[1]):
                best = (k, pairs)
        k, pairs = best
        n_after = int(alive.sum()) - len(pairs)
        if _FLOAT_BYTES * d * len(pairs) <= _step_nbytes(d, n_after):
            break
        for x, s, dist in pairs:
            alive[x] = False
            error[s] = max(error[s], dist + error[x])
        steps.append((k, {int(x): int(s) for x, s, _ in pairs}))

    # Decoder layout, built backwards: the decoder starts from the retained points and, undoing
    # the last step first, appends the reflections of the marked points. `position` maps each
    # input point present at a stage to the decoded point standing for it.
    kept = np.flatnonzero(alive)
    position = {int(i): p for p, i in enumerate(kept)}
    n_present = len(kept)
    masks = []
    for _, sources in reversed(steps):
        mask = np.zeros(n_present, dtype=bool)
        for s in sources.values():
            mask[position[s]] = True
        appended = {int(p): n_present + r for r, p in enumerate(np.flatnonzero(mask))}
        for x, s in sources.items():
            position[x] = appended[position[s]]
        n_present += len(appended)
        masks.append(mask)
    masks.reverse()

    nbytes = _FLOAT_BYTES * d * len(kept) + sum(_step_nbytes(d, m.size) for m in masks)
    return Compressed(
        retained=points[kept].copy(),
        planes=rows[[k for k, _ in steps]] if steps else np.zeros((0, d + 1)),
        plane_indices=np.array([k for k, _ in steps], dtype=int),
        source_masks=tuple(masks),
        n_removed=tuple(len(sources) for _, sources in steps),
        n_points=n,
        eps=eps,
        nbytes=int(nbytes),
        original_nbytes=_FLOAT_BYTES * n * d,
    )


def decompress(compressed):
    """Reconstruct the point set from a `Compressed` object.

    Parameters
    ----------
    compressed : Compressed

    Returns
    -------
    array, shape (n', d)
        The decoded points (units of the compressed input); n' <= n because one reflected point
        may stand for several removed ones. Every input point lies within ``compressed.eps`` of a
        decoded point and every decoded point within ``compressed.eps`` of an input point.
    """
    if not isinstance(compressed, Compressed):
        raise ValueError("compressed: expected a Compressed object from compress()")
    out = np.asarray(compressed.retained, dtype=float)
    d = out.shape[1]
    for plane, mask in zip(compressed.planes[::-1], compressed.source_masks[::-1], strict=True):
        if mask.size != len(out):
            raise ValueError("compressed: a source mask does not match the decoded points")
        out = np.concatenate([out, reflect_points(out[mask], plane[:d], plane[d])])
    return out
