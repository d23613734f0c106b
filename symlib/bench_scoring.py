"""Running the benchmark's methods on its cases and scoring them (`symlib.bench`).

Scores (`score_detection`, `summarize`)
---------------------------------------
A method's predictions are scored in decreasing confidence (``Symmetry.confidence``: its score,
or its strength where it has none; detections already list them so).

* Precision, recall and F1 at the method's default threshold (every prediction it returned),
  against the significant ground truth, under the *strict* protocol of `symlib.metrics`
  (angle <= 5 degrees, offset <= 0.05 normalized units) in ``f1, precision, recall``, and under
  the *loose* protocol (angle < 20 degrees, offset < 0.3, the authors' tolerance) in ``f1_loose,
  precision_loose, recall_loose``. These are **pooled**: true and false positives and negatives
  summed over the shapes of a row, then the ratios (`symlib.metrics.pooled_scores`). The
  **per-shape means** (`symlib.metrics.mean_scores`) are in the ``*_mean`` columns.
* Ranked (`symlib.metrics.ranked_scores`): the predictions of the row's shapes pooled and a
  threshold swept over their confidences. ``ap`` (strict) and ``ap_loose`` are the all-points
  interpolated average precision; ``best_f1`` (strict) is the best pooled F1 over the sweep and
  ``best_threshold`` the confidence reaching it.
* Every ground-truth plane counting (no don't care), strict: ``f1_all`` (default threshold,
  pooled) and ``ap_all``.
* ``association`` (higher is better, `symlib.association_score`) and ``compression`` (the byte
  ratio, lower is better, `symlib.compression`) are measured for the predicted planes on the
  *clean* normalized shape, so that they rate the planes, not the noise, with the tolerance
  `metric_eps`: max(0.02, twice the median nearest-neighbour spacing) in normalized units. Both
  are per-shape means.
* ``seconds``: mean wall-clock time of one method call; ``n_shapes``: shapes in the row;
  ``n_errors``: calls that raised (scored as no predictions).
"""

from __future__ import annotations

import importlib
import sys
import time

import numpy as np

from symlib.association_score import association
from symlib.bench_cases import plane_rows
from symlib.compression import compress
from symlib.metrics import (
    mean_scores,
    pooled_scores,
    precision_recall_f1,
    ranked_matches,
    ranked_scores,
)
from symlib.tolerance import default_eps

#: Methods by name, as ``"module:function"``, imported when first used (so the harness works
#: before every method exists). Each takes ``(points, *, seed, **kwargs)`` and returns a
#: `symlib.symmetry.Detection` with planes in the coordinates of the points it was given.
METHODS = {
    "langevin": "symlib.pipeline:detect",
    "mitra": "symlib.baselines:mitra",
    "mitra_dbscan": "symlib.baselines:mitra_dbscan",
}

def get_method(name):
    """Import and return the method registered under `name` in `METHODS`.

    Raises
    ------
    ValueError
        For a name not in `METHODS`, or a method whose module cannot be imported yet.
    """
    if name not in METHODS:
        raise ValueError(f"methods: unknown method {name!r}; expected some of {sorted(METHODS)}")
    module, _, attr = METHODS[name].partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"methods: method {name!r} is not available ({exc})") from None


def metric_eps(points):
    """Tolerance of association and compression: max(0.02, 2 x median nearest-neighbour spacing).

    Parameters
    ----------
    points : array, shape (n, d)
        Clean normalized points.

    Returns
    -------
    float
        Normalized units.
    """
    # the support tolerance's floor and spacing terms with fixed factors and no noise term:
    # the measures are taken on the clean shape, alike in 2D and 3D and for every method
    return default_eps(points, floor=0.02, spacings=2.0, noises=0.0)


def score_detection(pred_planes, case, confidences=None):
    """Score one prediction against a case's ground truth.

    Parameters
    ----------
    pred_planes : array, shape (m, d + 1)
        Predicted ``[*normal, offset]`` rows, normalized units, most confident first.
    case : symlib.bench_cases.Case
    confidences : array, shape (m,), optional
        The predictions' confidences; default m, m - 1, ..., 1 (the given order).

    Returns
    -------
    dict
        ``strict`` and ``loose`` (`symlib.metrics.precision_recall_f1` results against the
        significant ground truth), ``strict_all`` (strict, every ground-truth plane counting);
        ``ranked``: `symlib.metrics.ranked_matches` results under the same three keys;
        ``association``, ``compression``.
    """
    n = len(pred_planes)
    confidences = np.arange(n, 0, -1.0) if confidences is None else confidences
    rules = {"strict": ("strict", case.dont_care), "loose": ("loose", case.dont_care),
             "strict_all": ("strict", None)}
    out = {key: precision_recall_f1(pred_planes, case.planes, protocol, dont_care)
           for key, (protocol, dont_care) in rules.items()}
    out["ranked"] = {key: ranked_matches(pred_planes, confidences, case.planes, protocol,
                                         dont_care)
                     for key, (protocol, dont_care) in rules.items()}
    eps = metric_eps(case.clean)
    out["association"] = association(case.clean, pred_planes, eps)
    out["compression"] = compress(case.clean, pred_planes, eps).ratio
    return out


def _predictions_text(ranked):
    """The compact ``"0.91:tp;0.4:fp;0.2:ign"`` form of a `ranked_matches` result."""
    return ";".join(f"{score:.3g}:{flag}"
                    for score, flag in zip(ranked["scores"], ranked["flags"], strict=True))


def predict(method, case, seed=0, kwargs=None):
    """Run one method on one case: its planes, most confident first.

    Parameters
    ----------
    method, case, seed, kwargs
        As in `run_case`.

    Returns
    -------
    pred : array, shape (m, d + 1)
        ``[*normal, offset]`` rows, normalized units, by decreasing confidence.
    confidences : array, shape (m,)
    seconds : float
        Wall time of the method's call.
    error : str
        The message of an exception the method raised (then no predictions), else "".
    """
    d = case.points.shape[1]
    start = time.perf_counter()
    error = ""
    try:
        detection = get_method(method)(case.points, seed=int(seed), **(kwargs or {}))
        symmetries = tuple(detection.symmetries)
        pred = plane_rows(symmetries) if symmetries else np.zeros((0, d + 1))
        confidences = np.array([s.confidence for s in symmetries], dtype=float)
    except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as exc:
        pred, error = np.zeros((0, d + 1)), f"{type(exc).__name__}: {exc}"
        confidences = np.zeros(0)
    seconds = time.perf_counter() - start
    # Detections list their symmetries by decreasing score already; sorting makes F1 at the
    # default threshold the last point of the ranked sweep for any method.
    order = np.argsort(-confidences, kind="stable")
    return pred[order], confidences[order], seconds, error


def run_case(method, case, seed=0, kwargs=None):
    """Run one method on one case and score it.

    Parameters
    ----------
    method : str
        A key of `METHODS`.
    case : symlib.bench_cases.Case
    seed : int
        Passed to the method.
    kwargs : dict, optional
        Further keyword arguments of the method.

    Returns
    -------
    dict
        The `symlib.bench_tables.SHAPE_COLUMNS` (``n_gt`` counts every ground-truth plane,
        ``n_dont_care`` the don't-care ones) plus the score dicts ``strict``, ``loose``,
        ``strict_all`` and ``ranked`` of `score_detection`. A method that raises is recorded with
        no predictions and its message in ``error``.
    """
    pred, confidences, seconds, error = predict(method, case, seed, kwargs)
    scores = score_detection(pred, case, confidences)
    return {
        "method": method, "noise": case.noise, "shape": case.name, "n_gt": len(case.planes),
        "n_dont_care": int(case.dont_care.sum()), "n_pred": len(pred),
        "tp_strict": scores["strict"]["tp"], "tp_loose": scores["loose"]["tp"],
        "f1": scores["strict"]["f1"], "f1_loose": scores["loose"]["f1"],
        "f1_all": scores["strict_all"]["f1"], "association": scores["association"],
        "compression": scores["compression"], "seconds": seconds, "error": error,
        "predictions": _predictions_text(scores["ranked"]["strict"]),
        **{key: scores[key] for key in ("strict", "loose", "strict_all", "ranked")},
    }


def _summary_row(method, noise, rows):
    """The summary row of one (method, noise) group of `run_case` rows."""
    strict = [r["strict"] for r in rows]
    loose = [r["loose"] for r in rows]
    pooled, pooled_loose = pooled_scores(strict), pooled_scores(loose)
    mean, mean_loose = mean_scores(strict), mean_scores(loose)
    ranked = {key: ranked_scores([r["ranked"][key] for r in rows])
              for key in ("strict", "loose", "strict_all")}
    return {
        "method": method, "noise": noise,
        "f1": pooled["f1"], "precision": pooled["precision"], "recall": pooled["recall"],
        "association": float(np.mean([r["association"] for r in rows])),
        "compression": float(np.mean([r["compression"] for r in rows])),
        "seconds": float(np.mean([r["seconds"] for r in rows])),
        "n_shapes": len(rows),
        "f1_loose": pooled_loose["f1"], "precision_loose": pooled_loose["precision"],
        "recall_loose": pooled_loose["recall"],
        "f1_mean": mean["f1"], "precision_mean": mean["precision"],
        "recall_mean": mean["recall"], "f1_loose_mean": mean_loose["f1"],
        "n_errors": sum(bool(r["error"]) for r in rows),
        "ap": ranked["strict"]["ap"], "best_f1": ranked["strict"]["best_f1"],
        "best_threshold": ranked["strict"]["best_threshold"],
        "ap_loose": ranked["loose"]["ap"],
        "f1_all": pooled_scores([r["strict_all"] for r in rows])["f1"],
        "ap_all": ranked["strict_all"]["ap"],
    }


def summarize(shape_rows):
    """Aggregate per-shape rows into one summary row per (method, noise).

    Parameters
    ----------
    shape_rows : list of dict
        `run_case` results.

    Returns
    -------
    list of dict
        Rows with the `symlib.bench_tables.SUMMARY_COLUMNS` (module docstring), in first-seen
        (method, noise) order. ``ap`` and ``ap_all`` are NaN for a row without counted ground
        truth.
    """
    groups = {}
    for row in shape_rows:
        groups.setdefault((row["method"], row["noise"]), []).append(row)
    return [_summary_row(method, noise, rows) for (method, noise), rows in groups.items()]


def pool_by_noise(rows):
    """Pooled strict scores and ranked measures of scored rows, one group per noise level.

    Parameters
    ----------
    rows : list of dict
        Each with ``noise``, ``strict`` (a `symlib.metrics.precision_recall_f1` result) and
        ``ranked`` (a `symlib.metrics.ranked_matches` result under the same protocol).

    Returns
    -------
    list of tuple
        ``(noise, pooled, ranked, group)`` by increasing noise: `pooled_scores` of the group's
        ``strict``, `ranked_scores` of its ``ranked``, and the group's rows.
    """
    out = []
    for noise in sorted({row["noise"] for row in rows}):
        group = [row for row in rows if row["noise"] == noise]
        out.append((noise, pooled_scores([row["strict"] for row in group]),
                    ranked_scores([row["ranked"] for row in group]), group))
    return out


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------


class Progress:
    """A one-line progress report on stderr: tasks done and left, failures, and the time left."""

    def __init__(self, total, label, enabled=True, stream=None):
        self.total, self.label, self.enabled = total, label, enabled
        self.stream = sys.stderr if stream is None else stream
        self.done = self.failed = 0
        self.start = time.perf_counter()

    def step(self, what, failed=False):
        """Count one finished task (`failed`: it raised)."""
        self.done += 1
        self.failed += bool(failed)
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        fails = f", {self.failed} failed" if self.failed else ""
        end = "\n" if self.done == self.total else ""
        print(f"\r[{self.label}] {self.done}/{self.total} done, {self.total - self.done} left"
              f"{fails}, eta {eta:5.0f}s  {what[:50]:<50}", end=end, file=self.stream,
              flush=True)
