"""The benchmark harness behind ``symlib bench`` (paper Sections 4.5-4.6, 5.1, appendix A).

``symlib bench 2d|3d`` runs each method of `METHODS` on every shape of a dataset at every noise
level and writes, into ``results/`` by default:

* ``benchmark_<dim>.csv`` -- one row per (method, noise): the columns `SUMMARY_COLUMNS`;
* ``benchmark_<dim>_shapes.csv`` -- one row per (method, noise, shape), for inspection, with the
  predictions' confidences and strict flags in ``predictions`` (``"0.91:tp;0.4:fp;0.2:ign"``);
* ``benchmark_<dim>.md`` -- a markdown table with the protocol written out;
* ``benchmark_<dim>.png`` -- F1 against noise, one line per method.

``<dim>`` is ``2d`` or ``3d`` for the default set of a dimension and ``2d_composites`` or
``3d_library`` for the other one (``--set``).

Datasets (`benchmark_cases`, `DATASETS`)
----------------------------------------
* ``2d`` ``letters`` (the default): the 26 capital letters in each of the 10 fonts of
  `symlib.shapes.FONTS` (260 shapes), 2000 arc-length samples each (`symlib.shapes.glyph_points`,
  seed 0). Ground truth: `symlib.groundtruth.letter_ground_truth` (global and partial axes), all
  significant.
* ``2d`` ``composites``: the 2D composites of `symlib.library` (``list_shapes(2,
  composites=True)`` less the plain 2D shapes), 2000 samples each.
* ``3d`` ``all`` (the default): the 3D shapes of `symlib.library` and its 3D composites
  (``list_shapes(3, composites=True)``; the shapes of ``list_shapes(3)`` where the library has no
  composites), 5000 surface samples each; ``3d`` ``library``: the plain 3D shapes only.

2D noise levels are 0, 0.01, 0.03, 0.05; 3D ones 0, 0.01, 0.03. Library and composite ground
truth: the planes by construction (`load_shape(name).planes`), each with the share of the shape
its part holds (``Plane.share``; 1 where the library gives none). A plane whose share is below
`SIGNIFICANT_SHARE` (10%) is *don't care*: a prediction matched to it is neither a true nor a
false positive, and missing it is no false negative (`symlib.metrics`).

Every shape is first normalized (`symlib.shapes.normalize`: centre of mass at the origin, inside
[-1, 1]^d); Gaussian noise of standard deviation ``noise`` (normalized units) is then added,
isotropically in 2D and along the surface normals in 3D (`symlib.shapes.add_noise`; the paper
displaces the mesh vertices along their normals, and the library's boxes have too few vertices for
that, so the samples are displaced instead). The noisy normalized points are what a method gets;
its planes come back in those coordinates, which are the clean shape's normalized units, where the
ground truth is expressed too.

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
* ``association`` (higher is better) and ``compression`` (the byte ratio, lower is better) are
  measured for the predicted planes on the *clean* normalized shape, so that they rate the planes,
  not the noise, with the tolerance `metric_eps`: max(0.02, twice the median nearest-neighbour
  spacing) in normalized units (0.02 for the 2D letters). Both are per-shape means.
* ``seconds``: mean wall-clock time of one method call; ``n_shapes``: shapes in the row;
  ``n_errors``: calls that raised (scored as no predictions).

``--quick`` runs `QUICK_SHAPES` (the first two shapes of a ``--set`` that lacks them) at
`QUICK_NOISE` with `QUICK_KWARGS` (few votes) and fewer points (`QUICK_POINTS`): a smoke test of
the whole path in seconds, not a measurement.

Ablations (`run_ablation`, ``--ablation``) write ``ablation_<name>_<dim>d.csv`` and ``.png``:
Langevin steps, k and kernel size (`symlib.detect.detect` keyword arguments ``n_steps``, ``k``,
``kernel_size``; paper Tables A1-A2, 3D), mean-shift against DBSCAN extraction (``mitra`` against
``mitra_dbscan``, Table A3, 2D), and sparse views (4, 6, 8 back-projected depth maps,
`symlib.shapes.sparse_view_points`, 3D), on the paper's sets (the 3D ``library``, the 2D
``letters``) unless ``--set`` says otherwise.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from symlib.metrics import (
    association,
    compress,
    mean_scores,
    pooled_scores,
    precision_recall_f1,
    ranked_matches,
    ranked_scores,
)

#: Methods by name, as ``"module:function"``, imported when first used (so the harness works
#: before every method exists). Each takes ``(points, *, seed, **kwargs)`` and returns a
#: `symlib.symmetry.Detection` with planes in the coordinates of the points it was given.
METHODS = {
    "langevin": "symlib.detect:detect",
    "mitra": "symlib.baselines:mitra",
    "mitra_dbscan": "symlib.baselines:mitra_dbscan",
}

NOISE_LEVELS = {2: (0.0, 0.01, 0.03, 0.05), 3: (0.0, 0.01, 0.03)}
N_POINTS = {2: 2000, 3: 5000}

#: The shape sets of each dimension (``--set``), the default first.
DATASETS = {2: ("letters", "composites"), 3: ("all", "library")}

#: A ground-truth plane counts (is significant) when its part holds at least this share of the
#: shape (``Plane.share``); smaller ones are "don't care" (see the module docstring).
SIGNIFICANT_SHARE = 0.1

#: The ``--quick`` subset: two shapes per dimension, two noise levels, few points and votes.
QUICK_SHAPES = {2: ("letter/A/DejaVu Sans", "letter/E/DejaVu Sans"), 3: ("box", "table")}
QUICK_NOISE = (0.0, 0.03)
QUICK_POINTS = {2: 500, 3: 1000}
QUICK_KWARGS = {
    # The "exact" field engine compiles in a few seconds on a CPU; the "fast" one's compilation
    # (about 20 s) would dominate a run this small. 2000 votes are too sparse for the 2D default
    # kernel (0.025): on the clean A the 32 particles ended in 28 modes and F1 was 0; at 0.08 (the
    # 3D default) the clean A's axis was found at all of seeds 0-5.
    "langevin": {"n_pairs": 2000, "n_particles": 32, "n_steps": 100, "engine": "exact",
                 "kernel_size": 0.08},
    "mitra": {"n_pairs": 3000},
    "mitra_dbscan": {"n_pairs": 3000},
}

SUMMARY_COLUMNS = (
    "method", "noise", "f1", "precision", "recall", "association", "compression", "seconds",
    "n_shapes", "f1_loose", "precision_loose", "recall_loose", "f1_mean", "precision_mean",
    "recall_mean", "f1_loose_mean", "n_errors", "ap", "best_f1", "best_threshold", "ap_loose",
    "f1_all", "ap_all",
)
SHAPE_COLUMNS = (
    "method", "noise", "shape", "n_gt", "n_dont_care", "n_pred", "tp_strict", "tp_loose", "f1",
    "f1_loose", "f1_all", "association", "compression", "seconds", "error", "predictions",
)

ABLATIONS = {
    # name: (dimension, detect keyword or None, values, default methods)
    "steps": (3, "n_steps", (1000, 5000, 10000, 50000), ("langevin",)),
    "k": (3, "k", (0.3, 0.5, 0.8, 1.0), ("langevin",)),
    "kernel": (3, "kernel_size", (0.2, 0.1, 0.08, 0.05), ("langevin",)),
    "extraction": (2, None, None, ("mitra", "mitra_dbscan")),
    "views": (3, None, (4, 6, 8), ("langevin",)),
}
QUICK_ABLATION_VALUES = {"steps": (20, 60), "views": (4,)}


@dataclass(frozen=True, eq=False)
class Case:
    """One benchmark input.

    Attributes
    ----------
    name : str
        Shape name (`symlib.library` naming, e.g. ``"letter/A/DejaVu Sans"``).
    noise : float
        Noise standard deviation, normalized units.
    points : array, shape (n, d)
        The noisy normalized points handed to a method.
    clean : array, shape (m, d)
        The clean normalized points, for association and compression.
    planes : array, shape (g, d + 1)
        Ground truth rows ``[*unit_normal, offset]``, normalized units.
    shares : array, shape (g,), optional
        Share of the shape held by each plane's part, in [0, 1]; None: 1 for every plane.
    """

    name: str
    noise: float
    points: np.ndarray
    clean: np.ndarray
    planes: np.ndarray
    shares: np.ndarray | None = None

    @property
    def dont_care(self):
        """Bool array, shape (g,): the planes whose share is below `SIGNIFICANT_SHARE`."""
        if self.shares is None:
            return np.zeros(len(self.planes), dtype=bool)
        return np.asarray(self.shares, dtype=float) < SIGNIFICANT_SHARE


# --------------------------------------------------------------------------------------------
# methods and inputs
# --------------------------------------------------------------------------------------------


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


def _parse_dim(dim):
    text = str(dim).strip().lower()
    if text in ("2", "2d"):
        return 2
    if text in ("3", "3d"):
        return 3
    raise ValueError(f"dim: expected '2d' or '3d', got {dim!r}")


def _parse_list(value, name, convert=str):
    if value is None:
        return None
    items = value.split(",") if isinstance(value, str) else list(value)
    out = []
    for item in items:
        item = item.strip() if isinstance(item, str) else item
        if item == "":
            continue
        try:
            out.append(convert(item))
        except (TypeError, ValueError):
            raise ValueError(f"{name}: could not read {item!r}") from None
    if not out:
        raise ValueError(f"{name}: expected at least one value")
    return out


def _check_noise(levels):
    for level in levels:
        if not (math.isfinite(level) and level >= 0):
            raise ValueError(f"noise: expected non-negative numbers, got {level}")
    return tuple(float(v) for v in levels)


def _parse_dataset(dim, dataset):
    if dataset is None:
        return DATASETS[dim][0]
    if dataset not in DATASETS[dim]:
        raise ValueError(f"dataset: expected one of {list(DATASETS[dim])} in {dim}D, "
                         f"got {dataset!r}")
    return dataset


def _composite_names(dim):
    """`symlib.library`'s shapes of `dim` with its composites; None where it has none."""
    from symlib.library import list_shapes

    try:
        return list_shapes(dim, composites=True)
    except TypeError:  # a library without composites
        return None


def _dataset_names(dim, dataset):
    from symlib.library import LETTERS, list_shapes
    from symlib.shapes import FONTS

    if dataset == "letters":
        return [f"letter/{c}/{font}" for font in FONTS for c in LETTERS]
    if dataset == "library":
        return list_shapes(3)
    names = _composite_names(dim)
    if dataset == "all":
        return list_shapes(3) if names is None else names
    plain = set(list_shapes(2))
    names = [n for n in names or () if n not in plain]
    if not names:
        raise ValueError("dataset: symlib.library has no 2D composites")
    return names


def shape_names(dim, quick=False, limit=None, dataset=None):
    """Names of the shapes of a benchmark, in run order.

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    quick : bool
        The `QUICK_SHAPES` subset where the `dataset` holds it, else as many of its first shapes.
    limit : int, optional
        Keep the first `limit` names.
    dataset : str, optional
        One of ``DATASETS[dim]`` (see the module docstring); default the first.

    Returns
    -------
    list of str
    """
    dim = _parse_dim(dim)
    names = _dataset_names(dim, _parse_dataset(dim, dataset))
    if quick:
        subset = QUICK_SHAPES[dim]
        names = list(subset) if set(subset) <= set(names) else names[: len(subset)]
    if limit is not None:
        if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 1:
            raise ValueError(f"limit: expected a positive integer, got {limit!r}")
        names = names[: int(limit)]
    return names


def _case_seed(seed, *keys):
    return int(np.random.SeedSequence([int(seed), *keys]).generate_state(1)[0])


def _rows(planes):
    return np.array([np.append(p.normal if hasattr(p, "normal") else p[0],
                               p.offset if hasattr(p, "offset") else p[1]) for p in planes],
                    dtype=float).reshape(len(planes), -1)


def _shares(planes):
    """Share of the shape held by each ground-truth plane's part, array of shape (g,)."""
    return np.array([float(getattr(p, "share", 1.0)) for p in planes], dtype=float)


def load_clean(name, dim, n_points, seed=0):
    """Clean normalized points and normalized ground truth of one benchmark shape.

    Parameters
    ----------
    name : str
        A letter ``"letter/<A-Z>/<font>"`` (2D; ground truth from `symlib.groundtruth`) or any
        other shape `symlib.library.load_shape` knows, composites included (2D or 3D).
    dim : int
    n_points : int
    seed : int
        Sampling seed.

    Returns
    -------
    points : array, shape (n_points, d)
        Normalized units.
    normals : array, shape (n_points, d) or None
        Unit surface normals (3D).
    planes : array, shape (g, d + 1)
        Ground truth ``[*unit_normal, offset]`` in the same normalized units.
    shares : array, shape (g,)
        Share of the shape held by each plane's part (``Plane.share``; 1 for letters and where
        the library gives none).
    """
    from symlib.library import load_shape
    from symlib.shapes import glyph_points, normalize

    if dim == 2 and name.startswith("letter/"):
        from symlib.groundtruth import letter_ground_truth

        parts = name.split("/")
        if len(parts) != 3:
            raise ValueError(f"name: expected 'letter/<A-Z>/<font>', got {name!r}")
        raw = glyph_points(parts[1], parts[2], n=n_points, seed=seed)
        points, norm = normalize(raw)
        planes = letter_ground_truth(parts[1], parts[2], normalization=norm)
        # Letters without a reflection axis (F, G, ...) have an empty ground truth.
        rows = _rows(planes) if len(planes) else np.zeros((0, 3))
        return points, None, rows, np.ones(len(rows))
    shape = load_shape(name, n=n_points, seed=seed)
    if shape.dim != dim:
        raise ValueError(f"name: {name!r} is a {shape.dim}D shape, not {dim}D")
    points, norm = normalize(shape.points)
    planes = [norm.plane_to_normalized(p.normal, p.offset) for p in shape.planes]
    rows = _rows(planes) if planes else np.zeros((0, dim + 1))
    return points, shape.normals, rows, _shares(shape.planes)


def benchmark_cases(dim, noise=None, quick=False, limit=None, seed=0, n_points=None, shapes=None,
                    dataset=None):
    """Build the benchmark inputs (see the module docstring), deterministic under `seed`.

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    noise : sequence of float, optional
        Noise standard deviations in normalized units; default `NOISE_LEVELS` (or `QUICK_NOISE`).
    quick : bool
    limit : int, optional
        First `limit` shapes only.
    seed : int
        Seeds the noise (one stream per shape and level).
    n_points : int, optional
        Samples per shape; default `N_POINTS` (or `QUICK_POINTS`).
    shapes : sequence of str, optional
        These shape names (see `load_clean`) instead of the dataset's; `limit` still applies.
    dataset : str, optional
        One of ``DATASETS[dim]`` (default the first); see `shape_names`.

    Returns
    -------
    list of Case
        Shape-major order: every noise level of the first shape, then of the next.
    """
    from symlib.shapes import add_noise

    dim = _parse_dim(dim)
    if noise is None:
        noise = QUICK_NOISE if quick else NOISE_LEVELS[dim]
    noise = _check_noise(noise)
    if n_points is None:
        n_points = (QUICK_POINTS if quick else N_POINTS)[dim]
    if shapes is None:
        names = shape_names(dim, quick, limit, dataset)
    else:
        _parse_dataset(dim, dataset)
        names = _parse_list(shapes, "shapes")
        if limit is not None:
            shape_names(dim, limit=limit)  # the same check of `limit`
            names = names[: int(limit)]
    cases = []
    for i, name in enumerate(names):
        clean, normals, planes, shares = load_clean(name, dim, n_points)
        for j, level in enumerate(noise):
            noisy = add_noise(clean, level, seed=_case_seed(seed, i, j), normals=normals)
            cases.append(Case(name, level, noisy, clean, planes, shares))
    return cases


# --------------------------------------------------------------------------------------------
# scoring
# --------------------------------------------------------------------------------------------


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
    dist, _ = cKDTree(points).query(points, k=2)
    return max(0.02, 2.0 * float(np.median(dist[:, 1])))


def score_detection(pred_planes, case, confidences=None):
    """Score one prediction against a case's ground truth.

    Parameters
    ----------
    pred_planes : array, shape (m, d + 1)
        Predicted ``[*normal, offset]`` rows, normalized units, most confident first.
    case : Case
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


def run_case(method, case, seed=0, kwargs=None):
    """Run one method on one case and score it.

    Parameters
    ----------
    method : str
        A key of `METHODS`.
    case : Case
    seed : int
        Passed to the method.
    kwargs : dict, optional
        Further keyword arguments of the method.

    Returns
    -------
    dict
        The `SHAPE_COLUMNS` (``n_gt`` counts every ground-truth plane, ``n_dont_care`` the
        don't-care ones) plus the score dicts ``strict``, ``loose``, ``strict_all`` and
        ``ranked`` of `score_detection`. A method that raises is recorded with no predictions
        and its message in ``error``.
    """
    function = get_method(method)
    d = case.points.shape[1]
    start = time.perf_counter()
    error = ""
    try:
        detection = function(case.points, seed=int(seed), **(kwargs or {}))
        symmetries = tuple(detection.symmetries)
        pred = _rows(symmetries) if symmetries else np.zeros((0, d + 1))
        confidences = np.array([s.confidence for s in symmetries], dtype=float)
    except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as exc:
        pred, error = np.zeros((0, d + 1)), f"{type(exc).__name__}: {exc}"
        confidences = np.zeros(0)
    seconds = time.perf_counter() - start
    # Detections list their symmetries by decreasing score already; sorting makes F1 at the
    # default threshold the last point of the ranked sweep for any method.
    order = np.argsort(-confidences, kind="stable")
    pred, confidences = pred[order], confidences[order]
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


def summarize(shape_rows):
    """Aggregate per-shape rows into one summary row per (method, noise).

    Parameters
    ----------
    shape_rows : list of dict
        `run_case` results.

    Returns
    -------
    list of dict
        Rows with the `SUMMARY_COLUMNS` (module docstring), in first-seen (method, noise) order.
        ``ap`` and ``ap_all`` are NaN for a row without counted ground truth.
    """
    groups = {}
    for row in shape_rows:
        groups.setdefault((row["method"], row["noise"]), []).append(row)
    out = []
    for (method, noise), rows in groups.items():
        strict = [r["strict"] for r in rows]
        loose = [r["loose"] for r in rows]
        pooled, pooled_loose = pooled_scores(strict), pooled_scores(loose)
        mean, mean_loose = mean_scores(strict), mean_scores(loose)
        ranked = {key: ranked_scores([r["ranked"][key] for r in rows])
                  for key in ("strict", "loose", "strict_all")}
        out.append({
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
        })
    return out


# --------------------------------------------------------------------------------------------
# running and writing
# --------------------------------------------------------------------------------------------


class _Progress:
    """A one-line progress report on stderr: ``[label] done/total (eta) what``."""

    def __init__(self, total, label, enabled=True, stream=None):
        self.total, self.label, self.enabled = total, label, enabled
        self.stream = sys.stderr if stream is None else stream
        self.done, self.start = 0, time.perf_counter()

    def step(self, what):
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        end = "\n" if self.done == self.total else ""
        print(f"\r[{self.label}] {self.done}/{self.total} eta {eta:5.0f}s {what[:60]:<60}",
              end=end, file=self.stream, flush=True)


def run_methods(cases, methods, seed=0, kwargs=None, progress=True, label="bench"):
    """Run every method on every case.

    Parameters
    ----------
    cases : list of Case
    methods : sequence of str
    seed : int
    kwargs : dict, optional
        ``{method: {keyword: value}}`` passed to the methods.
    progress : bool
        Write a progress line to stderr.
    label : str

    Returns
    -------
    list of dict
        `run_case` rows, method-major.
    """
    for method in methods:
        get_method(method)  # fail before running anything
    bar = _Progress(len(cases) * len(methods), label, enabled=progress)
    rows = []
    for method in methods:
        for case in cases:
            rows.append(run_case(method, case, seed, (kwargs or {}).get(method)))
            bar.step(f"{method} {case.name} noise={case.noise:g}")
    return rows


def _write_csv(path, rows, columns):
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in row.items() if k in columns})


def _write_markdown(path, rows, dim, title, notes):
    header = ("method", "noise", "F1 (strict, pooled)", "AP (strict)", "best F1 (strict)",
              "F1 all planes (strict)", "F1 (strict, mean)", "P", "R", "F1 (loose, pooled)",
              "association", "compression", "s / shape", "shapes")
    lines = [f"# {title}", "", *notes, "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['noise']:g} | {r['f1']:.3f} | {r['ap']:.3f} | "
            f"{r['best_f1']:.3f} | {r['f1_all']:.3f} | {r['f1_mean']:.3f} | "
            f"{r['precision']:.3f} | {r['recall']:.3f} | {r['f1_loose']:.3f} | "
            f"{r['association']:.3f} | {r['compression']:.3f} | {r['seconds']:.2f} | "
            f"{r['n_shapes']} |")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _plot(path, rows, x_key, x_label, title):
    # a Figure of its own, outside pyplot: switching pyplot's backend here would silence every
    # later plt.show() of a notebook that runs a benchmark
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.5, 3.2))
    ax = fig.subplots()
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        x = [r[x_key] for r in mine]
        line, = ax.plot(x, [r["f1"] for r in mine], marker="o", label=f"{method} (strict)")
        ax.plot(x, [r["f1_loose"] for r in mine], marker="s", ls="--", color=line.get_color(),
                alpha=0.6, label=f"{method} (loose)")
    ax.set_xlabel(x_label)
    ax.set_ylabel("F1 (pooled)")
    ax.set_ylim(0, 1.02)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


_DATASET_NOTES = {
    "letters": "26 letters x 10 fonts, ground truth `symlib.groundtruth` (global + partial axes)",
    "composites": "the 2D composites of `symlib.library`, planes by construction",
    "all": "the 3D shape library and its composites, planes by construction",
    "library": "the 3D shape library, planes by construction",
}


def _notes(dim, quick, kwargs, seed, dataset=None):
    dataset = _DATASET_NOTES[_parse_dataset(dim, dataset)]
    return [
        f"Dataset: {'the --quick subset of ' if quick else ''}{dataset}. Noise: Gaussian, "
        "standard deviation in normalized units (shape in [-1, 1]^d), "
        f"{'isotropic' if dim == 2 else 'along the surface normals'}. Seed {seed}.",
        "Precision / recall / F1 are **pooled** over shapes (TP, FP, FN summed, then the "
        "ratios) at each method's default threshold (every symmetry it returned); the "
        "per-shape **mean** F1 is the `F1 (strict, mean)` column (and `*_mean` in the CSV). "
        "Strict protocol: angle <= 5 deg and offset <= 0.05; loose: angle < 20 deg and "
        "offset < 0.3 (normalized units).",
        "Ranked (Funk et al. 2017): the predictions of all shapes of a row are sorted by the "
        "method's confidence and a threshold is swept over them. `AP (strict)` is the "
        "all-points interpolated average precision (area under the monotone precision "
        "envelope, PASCAL VOC 2010+); `best F1 (strict)` is the best pooled F1 over the sweep "
        "(`best_threshold` in the CSV; `ap_loose` there too). Confidences are comparable "
        "within a method, not across methods.",
        f"Don't care: a ground-truth plane whose part holds less than {SIGNIFICANT_SHARE:.0%} "
        "of the shape does not count: a prediction matched to it is neither a true nor a "
        "false positive, and missing it is no false negative. Every column except `F1 all "
        "planes (strict)` (`f1_all`, and `ap_all` in the CSV), where every ground-truth plane "
        "counts, uses this rule.",
        "Association (higher is better) and compression ratio (lower is better) are per-shape "
        "means of the predicted planes on the clean normalized shape, eps = max(0.02, 2 x "
        "median point spacing) normalized units. Seconds: mean wall time per method call.",
        "Method arguments: " + (str(kwargs) if kwargs else "the methods' defaults") + ".",
    ]


def run_benchmark(dim, methods=("mitra",), noise=None, quick=False, out="results", limit=None,
                  seed=0, kwargs=None, progress=True, shapes=None, n_points=None, notes=(),
                  dataset=None):
    """Run the benchmark and write its CSV, markdown and PNG files (see the module docstring).

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    methods : sequence of str
        Keys of `METHODS`.
    noise : sequence of float, optional
        Normalized units; default `NOISE_LEVELS` (`QUICK_NOISE` with `quick`).
    quick : bool
        The `QUICK_SHAPES` subset with `QUICK_KWARGS`.
    out : path
        Output folder (created).
    limit : int, optional
        First `limit` shapes only.
    seed : int
        Seeds the noise and the methods.
    kwargs : dict, optional
        ``{method: {keyword: value}}``; updates `QUICK_KWARGS` in quick mode.
    progress : bool
    shapes : sequence of str, optional
        Run these shapes instead of the dataset (a documented subset, `benchmark_cases`).
    n_points : int, optional
        Samples per shape (default `N_POINTS`, `QUICK_POINTS` with `quick`).
    notes : sequence of str
        Extra lines for the markdown, before the protocol (e.g. the subset that was run).
    dataset : str, optional
        One of ``DATASETS[dim]`` (default the first); the file stem gains ``_<dataset>`` for the
        others.

    Returns
    -------
    summary : list of dict
        Rows with the `SUMMARY_COLUMNS`.
    paths : dict
        ``{"csv", "shapes_csv", "md", "png"}`` -> Path.
    """
    dim = _parse_dim(dim)
    methods = _parse_list(methods, "methods")
    if noise is not None:
        noise = _check_noise(noise)
    for method in methods:
        get_method(method)
    merged = {m: dict(QUICK_KWARGS.get(m, {})) if quick else {} for m in methods}
    for method, extra in (kwargs or {}).items():
        merged.setdefault(method, {}).update(extra)
    dataset = _parse_dataset(dim, dataset)
    cases = benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset)
    shape_rows = run_methods(cases, methods, seed, merged, progress, label=f"bench {dim}d")
    summary = summarize(shape_rows)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"benchmark_{dim}d" + ("" if dataset == DATASETS[dim][0] else f"_{dataset}")
    paths = {"csv": out / f"{stem}.csv", "shapes_csv": out / f"{stem}_shapes.csv",
             "md": out / f"{stem}.md", "png": out / f"{stem}.png"}
    _write_csv(paths["csv"], summary, SUMMARY_COLUMNS)
    _write_csv(paths["shapes_csv"], shape_rows, SHAPE_COLUMNS)
    used = {m: merged[m] for m in methods if merged.get(m)}
    _write_markdown(paths["md"], summary, dim, f"{dim}D benchmark",
                    [*notes, *_notes(dim, quick, used, seed, dataset)])
    _plot(paths["png"], summary, "noise", "noise (normalized units)", f"{dim}D benchmark")
    return summary, paths


def sparse_view_cases(views, quick=False, limit=None, seed=0, dataset="library"):
    """Benchmark cases from back-projected depth maps of the 3D library (appendix, sparse views).

    Parameters
    ----------
    views : int
        Number of random viewpoints (`symlib.shapes.sparse_view_points`).
    quick, limit, seed
        As in `benchmark_cases`.
    dataset : {"library", "all"}
        The 3D shape set (`DATASETS`).

    Returns
    -------
    list of Case
        ``noise`` is 0; ``points`` and ``clean`` are both the normalized view cloud.
    """
    from symlib.library import load_shape
    from symlib.shapes import normalize, sparse_view_points

    cases = []
    for i, name in enumerate(shape_names(3, quick, limit, dataset)):
        shape = load_shape(name, n=QUICK_POINTS[3] if quick else N_POINTS[3])
        cloud = sparse_view_points(shape.mesh, views=views, seed=_case_seed(seed, i, views),
                                   resolution=32 if quick else 64)
        points, norm = normalize(cloud)
        planes = _rows([norm.plane_to_normalized(p.normal, p.offset) for p in shape.planes])
        cases.append(Case(name, 0.0, points, points, planes, _shares(shape.planes)))
    return cases


def run_ablation(name, dim=None, methods=None, values=None, noise=None, quick=False,
                 out="results", limit=None, seed=0, kwargs=None, progress=True, shapes=None,
                 n_points=None, stem=None, dataset=None):
    """Run one ablation and write ``ablation_<name>_<dim>d.csv`` and ``.png``.

    Parameters
    ----------
    name : {"steps", "k", "kernel", "extraction", "views"}
        See `ABLATIONS`: a `symlib.detect.detect` keyword swept over values (``steps``: n_steps,
        ``k``, ``kernel``: kernel_size), methods compared over noise (``extraction``), or the
        number of sparse views (``views``).
    dim : {2, 3, "2d", "3d"}, optional
        Default: the ablation's (3D, except ``extraction`` in 2D as in Table A3).
    methods : sequence of str, optional
        Default: the ablation's (``langevin``; ``mitra, mitra_dbscan`` for extraction).
    values : sequence, optional
        The swept values; default the paper's (`QUICK_ABLATION_VALUES` in quick mode).
    noise : sequence of float, optional
        Noise levels (default 0 for the sweeps, the benchmark's for ``extraction``).
    quick, out, limit, seed, kwargs, progress, shapes, n_points
        As in `run_benchmark` (``shapes`` and ``n_points`` are not used by ``views``, which
        renders the 3D library itself).
    stem : str, optional
        File name stem (default ``ablation_<name>_<dim>d``).
    dataset : str, optional
        One of ``DATASETS[dim]``; default the paper's sets, ``library`` in 3D and ``letters`` in
        2D.

    Returns
    -------
    rows : list of dict
        Summary rows with an extra ``value`` column.
    paths : dict
        ``{"csv", "png"}`` -> Path.
    """
    if name not in ABLATIONS:
        raise ValueError(f"ablation: expected one of {sorted(ABLATIONS)}, got {name!r}")
    default_dim, keyword, default_values, default_methods = ABLATIONS[name]
    dim = default_dim if dim is None else _parse_dim(dim)
    if name == "views" and dim != 3:
        raise ValueError("dim: the views ablation is 3D only")
    methods = list(default_methods) if methods is None else _parse_list(methods, "methods")
    for method in methods:
        get_method(method)
    if values is None:
        values = QUICK_ABLATION_VALUES.get(name, default_values) if quick else default_values
    base = {m: dict(QUICK_KWARGS.get(m, {})) if quick else {} for m in methods}
    for method, extra in (kwargs or {}).items():
        base.setdefault(method, {}).update(extra)
    dataset = _parse_dataset(dim, dataset or {2: "letters", 3: "library"}[dim])
    rows = []
    if name == "extraction":
        cases = benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset)
        shape_rows = run_methods(cases, methods, seed, base, progress, label="ablation extraction")
        for row in summarize(shape_rows):
            rows.append({"value": row["method"], **row})
        x_key, x_label = "noise", "noise (normalized units)"
    else:
        if noise is None:
            noise = (0.0,)
        plain = (None if name == "views"
                 else benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset))
        for value in _parse_list(values, "values", float if name != "views" else int):
            if name == "views":
                cases = sparse_view_cases(int(value), quick, limit, seed, dataset)
                per = base
            else:
                cast = int(value) if keyword == "n_steps" else float(value)
                per = {m: {**base[m], keyword: cast} for m in methods}
                cases = plain
            shape_rows = run_methods(cases, methods, seed, per, progress,
                                     label=f"ablation {name}={value:g}")
            for row in summarize(shape_rows):
                rows.append({"value": value, **row})
        x_key, x_label = "value", {"steps": "Langevin steps", "k": "k",
                                   "kernel": "kernel size (normalized units)",
                                   "views": "views"}[name]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"ablation_{name}_{dim}d" if stem is None else stem
    paths = {"csv": out / f"{stem}.csv", "png": out / f"{stem}.png"}
    _write_csv(paths["csv"], rows, ("value",) + SUMMARY_COLUMNS)
    if name == "extraction":
        _plot(paths["png"], rows, x_key, x_label, f"ablation: {name} ({dim}D)")
    else:
        # One line per (method, noise) against the swept value.
        keyed = [{**r, "method": f"{r['method']} noise={r['noise']:g}"} for r in rows]
        _plot(paths["png"], keyed, x_key, x_label, f"ablation: {name} ({dim}D)")
    return rows, paths


# --------------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------------


def add_bench_parser(subparsers):
    """Add the ``bench`` subcommand to an argparse subparsers object; returns its parser.

    The parser's default ``func`` is `run_bench`.
    """
    parser = subparsers.add_parser(
        "bench", help="run the 2D or 3D benchmark and write tables into results/",
        description="Run methods on the 2D letters or the 3D shape library at several noise "
                    "levels; write benchmark_<dim>.csv/.md/.png (or ablation_<name>.csv/.png).")
    parser.add_argument("dim", nargs="?", default=None,
                        help="2d or 3d (optional with --ablation, which has its own default)")
    parser.add_argument("--quick", action="store_true",
                        help="a fixed small subset (2 shapes x 2 noise levels, few votes)")
    parser.add_argument("--out", default="results", help="output folder (default results/)")
    parser.add_argument("--methods", default=None,
                        help=f"comma-separated, from {','.join(METHODS)} "
                             "(default langevin,mitra; the ablation's for --ablation)")
    parser.add_argument("--noise", default=None,
                        help="comma-separated noise levels in normalized units "
                             "(default 0,0.01,0.03,0.05 in 2D; 0,0.01,0.03 in 3D)")
    parser.add_argument("--limit", type=int, default=None, help="first N shapes only")
    parser.add_argument("--set", dest="dataset", default=None,
                        help="the shape set: letters (default) or composites in 2D; all "
                             "(library + composites, default) or library in 3D")
    parser.add_argument("--shapes", default=None,
                        help="comma-separated shape names instead of the dataset's "
                             "(e.g. 'letter/A/DejaVu Sans,letter/H/DejaVu Sans' or 'box,table')")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise and the methods")
    parser.add_argument("--ablation", default=None, choices=sorted(ABLATIONS),
                        help="run an ablation instead of the benchmark")
    parser.add_argument("--values", default=None, help="comma-separated ablation values")
    parser.add_argument("--n-pairs", type=int, default=None,
                        help="number of vote pairs for every method")
    parser.add_argument("--no-progress", action="store_true", help="no progress line")
    parser.set_defaults(func=run_bench)
    return parser


def run_bench(args):
    """Run ``symlib bench`` from parsed arguments (`add_bench_parser`); return the exit code.

    Raises
    ------
    ValueError
        For an unknown dimension, method, ablation or a malformed list.
    """
    noise = _parse_list(args.noise, "noise", float)
    kwargs = None
    methods = _parse_list(args.methods, "methods")
    if args.n_pairs is not None:
        if args.n_pairs < 1:
            raise ValueError(f"n_pairs: expected a positive integer, got {args.n_pairs}")
        kwargs = {m: {"n_pairs": args.n_pairs} for m in (methods or METHODS)}
    progress = not args.no_progress
    if args.ablation is not None:
        rows, paths = run_ablation(args.ablation, args.dim, methods, args.values, noise,
                                   args.quick, args.out, args.limit, args.seed, kwargs, progress,
                                   shapes=args.shapes, dataset=getattr(args, "dataset", None))
    else:
        if args.dim is None:
            raise ValueError("dim: expected '2d' or '3d'")
        rows, paths = run_benchmark(args.dim, methods or ("langevin", "mitra"), noise,
                                    args.quick, args.out, args.limit, args.seed, kwargs,
                                    progress, shapes=args.shapes,
                                    dataset=getattr(args, "dataset", None))
    for row in rows:
        value = f" {row['value']}" if "value" in row else ""
        print(f"{row['method']}{value} noise={row['noise']:g}: F1 {row['f1']:.3f} "
              f"(loose {row['f1_loose']:.3f}, mean {row['f1_mean']:.3f}; AP {row['ap']:.3f}, "
              f"best F1 {row['best_f1']:.3f}) n={row['n_shapes']}")
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def main(argv=None):
    """``python -m symlib.bench ...``: the same as ``symlib bench ...``."""
    parser = argparse.ArgumentParser(prog="symlib")
    sub = parser.add_subparsers(dest="command")
    add_bench_parser(sub)
    args = parser.parse_args(["bench", *(sys.argv[1:] if argv is None else argv)])
    try:
        return run_bench(args)
    except ValueError as exc:
        parser.error(str(exc))


if __name__ == "__main__":
    sys.exit(main())
