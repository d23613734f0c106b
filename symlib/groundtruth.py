"""Ground-truth reflection axes of the 2D letter dataset: global axes plus partial symmetries.

The paper annotates its datasets semi-automatically (Section 4.5): brute-force proposals from point
pairs, each scored by how many points support it, a low threshold, clustering, then a human
annotator keeps or rejects each proposal. This module reproduces that pipeline with a written
*review rule* in place of the annotator, applied uniformly to every letter of every font in
`symlib.shapes.FONTS`. It uses no detector of symlib (no voting in a transformation space, no
Langevin dynamics): every step below is a direct measurement on the clean outline.

Pipeline (`annotate_letter`)
----------------------------
All lengths are in the outline's *exact normalized units*: the glyph outline (em units) centred at
its arc-length centre of mass and divided by its largest |coordinate|
(`symlib.shapes.outline_normalization`, the limit of `symlib.shapes.normalize` on dense samples).

1. **Proposals.** ``N_CANDIDATES`` = 256 stratified arc-length samples (seed 0); every pair of them
   proposes its perpendicular bisector (32,640 proposals).
2. **Scoring.** Each proposal is scored by its *off-axis mirror support* on those 256 points: the
   share of points farther than ``PROPOSAL_EPS`` from the axis whose mirror image lies within
   ``PROPOSAL_EPS`` = 0.02 of the outline (the outline's ``PROPOSAL_EPS``-neighbourhood is
   rasterized once with a Euclidean distance transform on a 0.005 grid, so a score costs a table
   look-up). Points on the axis are excluded because they trivially reflect onto themselves: any
   line along a straight edge would otherwise "support" that edge. Proposals scoring at least
   ``PROPOSAL_MIN`` = 0.1 are kept (deliberately low, as in the paper: more proposals than
   symmetries).
3. **Clustering.** Greedy non-maximum suppression: proposals in decreasing score; each one not
   within ``CLUSTER_ANGLE`` = 4 degrees and ``CLUSTER_OFFSET`` = 0.04 of an earlier cluster centre
   starts a cluster. The ``MAX_CLUSTERS`` = 24 strongest centres go on.
4. **Refinement.** Each centre is refined on a dense sample (8,000 points, seed 1) by an ICP-style
   refit (`refine_axis`): pair each point with the sample point nearest its mirror image within a
   capture radius shrinking 0.04, 0.02, 0.01 (then twice more at 0.01), and refit the
   axis to the pairs (the line through their midpoints).
5. **Review** (the rule standing in for the annotator, `REVIEW_RULE`). On a separate review sample
   (4,000 points, seed 2) measure, at ``REVIEW_EPS`` = 0.01 (the tolerance of the global-axis table
   `symlib.letters.letter_axes`), the off-axis mirror support ``support`` and its largest
   connected part ``region`` (`symlib.regions.region_labels`, 8-neighbour graph). Then

   * every global axis of the letter table is included (kind ``"global"``);
   * a refined proposal is a *partial* axis when ``support >= MIN_SUPPORT`` (0.5: half of the
     outline's length is mirrored onto the outline), ``pinned >= MIN_PINNED`` (0.2: mirrored
     points where the outline does not cross the axis at nearly right angles, `review_measure`)
     and ``region >= MIN_REGION`` (0.1: one connected piece of at least a tenth of the outline,
     so that scattered coincidences do not count);
   * *distinctness*: proposals are taken in decreasing ``support``, and one within
     ``DISTINCT_ANGLE`` = 10 degrees and ``DISTINCT_OFFSET`` = 0.1 (twice the strict matching
     protocol of `symlib.metrics`) of a global axis or of an already kept axis is dropped, so that
     no two ground-truth axes can be matched by the same prediction;
   * at most ``MAX_PARTIAL`` = 4 partial axes per glyph, strongest first.

The stored result is `symlib/data/letters_ground_truth.json` (written by
``python -m symlib.groundtruth``; see `main`). Its format:

``{"description": ..., "rule": {parameters above}, "fonts": {font: {letter: {"center": [cx, cy],
"scale": s, "planes": [{"normal": [nx, ny], "offset": o_em, "offset_normalized": o_norm,
"kind": "global" | "partial", "support": f, "region": r}, ...]}}}}``

``normal`` is a unit vector (the same in em and normalized units), ``offset`` is in em units (font
size 1, as `symlib.shapes.glyph_points` returns points), ``offset_normalized`` in the exact
normalized units, where normalized = (em - center) / scale. The planes are independent of any
particular sampling of the glyph. Global axes come first, then partial ones by decreasing support.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from symlib.letters import LETTERS, check_letter_font, letter_axes
from symlib.planes import mirror_normal, same_plane
from symlib.regions import knn_graph, region_labels
from symlib.shapes import FONTS, glyph_outline, outline_normalization, sample_polylines
from symlib.validation import check_choice

N_CANDIDATES = 256
PROPOSAL_EPS = 0.02
PROPOSAL_MIN = 0.1
CLUSTER_ANGLE = 4.0
CLUSTER_OFFSET = 0.04
MAX_CLUSTERS = 24
N_DENSE = 8000
REFINE_RADII = (0.04, 0.02, 0.01, 0.01, 0.01)
N_REVIEW = 4000
REVIEW_EPS = 0.01
MIN_SUPPORT = 0.5
MIN_PINNED = 0.2
TANGENT_ANGLE = 20.0
MIN_REGION = 0.1
DISTINCT_ANGLE = 10.0
DISTINCT_OFFSET = 0.1
MAX_PARTIAL = 4
_GRID_CELL = 0.005
_GRID_LO = -1.6  # normalized outlines lie in [-1, 1]^2; reflected points may fall a bit outside

#: The review rule, as stored in the data file.
REVIEW_RULE = (
    "Global axes of the letter table (symlib.letters.letter_axes) are always included. A refined "
    f"proposal is a partial axis when, on a {N_REVIEW}-point review sample at eps = {REVIEW_EPS} "
    "(normalized units), the share of points farther than eps from the axis whose mirror image "
    f"lies within eps of the outline is >= {MIN_SUPPORT} and its largest connected part (8-NN "
    f"graph) holds >= {MIN_REGION} of the points; proposals are taken by decreasing support and "
    f"one within {DISTINCT_ANGLE} degrees and {DISTINCT_OFFSET} offset of a global or already "
    f"kept axis is dropped; at most {MAX_PARTIAL} partial axes per glyph."
)

_DATA_FILE = "data/letters_ground_truth.json"


# --------------------------------------------------------------------------------------------
# measurements
# --------------------------------------------------------------------------------------------


def _reflect(points, normal, offset):
    signed = points @ normal - offset
    return points - 2.0 * signed[:, None] * normal[None, :], signed


def off_axis_support(points, normal, offset, eps, tree=None):
    """Which points are mirrored within `eps` of the shape by an axis, self-matches excluded.

    Like `symlib.support.mirror_support`, except that points within `eps` of the axis are never
    supported: their image is within `eps` of themselves whatever the shape.

    Parameters
    ----------
    points : array, shape (n, 2)
        Normalized units.
    normal : array, shape (2,)
        Unit normal of the axis {x : normal @ x == offset}.
    offset : float
        Normalized units.
    eps : float
        Tolerance, normalized units.
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.

    Returns
    -------
    array of bool, shape (n,)
    """
    tree = cKDTree(points) if tree is None else tree
    images, signed = _reflect(points, np.asarray(normal, dtype=float), float(offset))
    dist, _ = tree.query(images)
    return (dist <= eps) & (np.abs(signed) > eps)


def _near_grid(points, eps):
    """Boolean raster of the `eps`-neighbourhood of `points` on a `_GRID_CELL` grid."""
    size = int(math.ceil(-2 * _GRID_LO / _GRID_CELL)) + 1
    empty = np.ones((size, size), dtype=bool)
    ij = np.round((points - _GRID_LO) / _GRID_CELL).astype(int)
    empty[ij[:, 0], ij[:, 1]] = False
    return distance_transform_edt(empty) * _GRID_CELL <= eps


def proposal_scores(candidates, dense, normals, offsets, eps=PROPOSAL_EPS, chunk=4000):
    """Off-axis mirror support of many axes on the candidate points (pipeline step 2).

    Parameters
    ----------
    candidates : array, shape (m, 2)
        Points whose images are tested, normalized units.
    dense : array, shape (n, 2)
        A dense sample of the outline (spacing well below the grid cell of 0.005) whose
        `eps`-neighbourhood is rasterized.
    normals : array, shape (k, 2)
        Unit normals of the axes.
    offsets : array, shape (k,)
        Normalized units.
    eps : float
        Normalized units.
    chunk : int
        Axes scored at once (memory: m x chunk).

    Returns
    -------
    array, shape (k,)
        Share of `candidates` farther than `eps` from the axis with an image within `eps` of
        the outline (up to the grid's quantization, half a cell).
    """
    near = _near_grid(dense, eps)
    size = near.shape[0]
    scores = np.empty(len(normals))
    for start in range(0, len(normals), chunk):
        n = normals[start : start + chunk]
        signed = candidates @ n.T - offsets[start : start + chunk]
        cols = []
        for axis in range(2):
            image = candidates[:, axis : axis + 1] - 2.0 * signed * n[:, axis]
            cols.append(np.round((image - _GRID_LO) / _GRID_CELL).astype(int))
        inside = (cols[0] >= 0) & (cols[0] < size) & (cols[1] >= 0) & (cols[1] < size)
        hit = near[np.clip(cols[0], 0, size - 1), np.clip(cols[1], 0, size - 1)]
        scores[start : start + chunk] = (hit & inside & (np.abs(signed) > eps)).mean(axis=0)
    return scores


def cluster_proposals(normals, offsets, scores, max_angle=CLUSTER_ANGLE,
                      max_offset=CLUSTER_OFFSET, max_clusters=MAX_CLUSTERS):
    """Greedy non-maximum suppression of scored axes (pipeline step 3).

    Parameters
    ----------
    normals : array, shape (k, 2)
    offsets : array, shape (k,)
        Normalized units.
    scores : array, shape (k,)
    max_angle : float
        Degrees.
    max_offset : float
        Normalized units.
    max_clusters : int

    Returns
    -------
    list of (normal, offset, score)
        Cluster centres, highest score first; ties broken by proposal order.
    """
    order = np.argsort(-scores, kind="stable")
    centres = []
    for i in order:
        axis = (normals[i], float(offsets[i]))
        if any(same_plane(axis, (c[0], c[1]), max_angle, max_offset) for c in centres):
            continue
        centres.append((normals[i].copy(), float(offsets[i]), float(scores[i])))
        if len(centres) == max_clusters:
            break
    return centres


def refine_axis(points, normal, offset, radii=REFINE_RADII, tree=None, tangents=None):
    """Refit an axis to the mirror pairs it captures (pipeline step 4).

    For each radius r in turn, every point p farther than r from the axis whose image lies
    within r of the sample is paired with the point q nearest its image, except points where
    the outline is nearly perpendicular to the axis (see `review_measure`): they slide along
    their own stroke, pair up under any nearby axis and would hold on to a wrong tilt. The midpoints
    (p + q) / 2 of true mirror pairs lie on the axis, so the new axis is the total-least-squares
    line through them; when they do not spread along a line (less than ``0.05`` standard
    deviation, e.g. one short stroke), the normal is instead the leading eigenvector of
    sum (p - q)(p - q)^T (`symlib.planes.mirror_normal`) and the offset the mean of
    normal @ (p + q) / 2.

    Parameters
    ----------
    points : array, shape (n, 2)
        Dense sample, normalized units.
    normal : array, shape (2,)
    offset : float
        Normalized units.
    radii : sequence of float
        Capture radii, normalized units, normally shrinking.
    tree : scipy.spatial.cKDTree, optional
    tangents : array, shape (n, 2), optional
        `outline_tangents` of `points`.

    Returns
    -------
    normal : array, shape (2,)
        Unit normal, oriented like the input.
    offset : float
    """
    tree = cKDTree(points) if tree is None else tree
    tangents = outline_tangents(points, tree=tree) if tangents is None else tangents
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    offset = float(offset)
    cos_slide = math.cos(math.radians(TANGENT_ANGLE))
    for radius in radii:
        images, signed = _reflect(points, normal, offset)
        dist, idx = tree.query(images)
        sliding = np.abs(tangents @ normal) > cos_slide
        pair = (dist <= radius) & (np.abs(signed) > radius) & ~sliding
        if pair.sum() < 4:
            break
        p, q = points[pair], points[idx[pair]]
        mids = (p + q) / 2.0
        centre = mids.mean(axis=0)
        spread, vectors = np.linalg.eigh((mids - centre).T @ (mids - centre) / len(mids))
        if spread[-1] >= 0.05**2:
            new = vectors[:, 0] if vectors[:, 0] @ normal >= 0 else -vectors[:, 0]
        else:
            new = mirror_normal(p, q, normal)
        normal, offset = new, float(np.mean(mids @ new))
    return normal, offset


# --------------------------------------------------------------------------------------------
# the pipeline
# --------------------------------------------------------------------------------------------


def outline_tangents(points, n_neighbors=8, tree=None):
    """Estimate unit tangents of a sampled outline by PCA of each point's nearest neighbours.

    Parameters
    ----------
    points : array, shape (n, 2)
    n_neighbors : int
    tree : scipy.spatial.cKDTree, optional

    Returns
    -------
    array, shape (n, 2)
        Direction of largest local variance (sign arbitrary).
    """
    tree = cKDTree(points) if tree is None else tree
    _, nbr = tree.query(points, k=min(n_neighbors + 1, len(points)))
    local = points[nbr] - points[nbr].mean(axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("mki,mkj->mij", local, local))
    return vectors[:, :, -1]


def review_measure(points, normal, offset, eps=REVIEW_EPS, tree=None, tangents=None,
                   neighbors=None):
    """Off-axis support, pinned support and largest connected part of an axis (step 5).

    A point is *supported* when it is farther than `eps` from the axis and its mirror image
    lies within `eps` of the sample. It is *pinned* when, besides, the outline there is not
    nearly perpendicular to the axis (tangent more than ``TANGENT_ANGLE`` degrees from the
    normal): a point on a straight stroke crossing the axis at right angles slides along its
    own stroke, and every line across a long straight edge achieves that, so such points cannot
    tell one offset from another. Connectivity uses the plain mirror support (on-axis points
    included, so that an axis does not cut its own region in two) on the 8-nearest-neighbour
    graph (`symlib.regions.region_labels`); ``region`` is the largest number of supported
    points in one component.

    Parameters
    ----------
    points, normal, offset, tree, tangents
        As in `refine_axis`, with `points` the review sample (normalized units).
    eps : float
        Normalized units.
    neighbors : array of int, shape (n, 9), optional
        ``symlib.regions.knn_graph(points, 8)``, reused across axes.

    Returns
    -------
    support : float
        Share of supported points, in [0, 1].
    pinned : float
        Share of pinned points, in [0, support].
    region : float
        Share of supported points in the best connected component, in [0, support].
    """
    tree = cKDTree(points) if tree is None else tree
    tangents = outline_tangents(points, tree=tree) if tangents is None else tangents
    normal = np.asarray(normal, dtype=float)
    images, signed = _reflect(points, normal, float(offset))
    dist, _ = tree.query(images)
    mirrored = dist <= eps
    supported = mirrored & (np.abs(signed) > eps)
    sliding = np.abs(tangents @ normal) > math.cos(math.radians(TANGENT_ANGLE))
    if not supported.any():
        return 0.0, 0.0, 0.0
    neighbors = knn_graph(points, 8, tree) if neighbors is None else neighbors
    labels = region_labels(mirrored[None], neighbors)[0][mirrored]
    per_component = np.bincount(labels, weights=supported[mirrored].astype(float))
    return (float(supported.mean()), float((supported & ~sliding).mean()),
            float(per_component.max() / len(points)))


def annotate_letter(letter, font, return_proposals=False):
    """Run the annotation pipeline of the module docstring on one glyph.

    Parameters
    ----------
    letter : str
        ``"A"`` to ``"Z"``.
    font : str
        An entry of `symlib.shapes.FONTS`.
    return_proposals : bool
        Also return every refined proposal with its review measurements (for inspection).

    Returns
    -------
    dict
        ``{"center": [cx, cy], "scale": s, "planes": [...]}`` in the data file's format (see the
        module docstring); planes deterministic (fixed seeds, stable sorts).
    proposals : list of dict
        Only if `return_proposals`: ``normal``, ``offset_normalized``, ``support``, ``region``
        and ``status`` (``"partial"``, ``"weak"``, ``"duplicate"`` or ``"excess"``).
    """
    check_letter_font(letter, font)
    outline = glyph_outline(letter, font)
    norm = outline_normalization(outline)
    candidates = norm.to_normalized(sample_polylines(outline, N_CANDIDATES, seed=0))
    dense = norm.to_normalized(sample_polylines(outline, N_DENSE, seed=1))
    review = norm.to_normalized(sample_polylines(outline, N_REVIEW, seed=2))

    i, j = np.triu_indices(len(candidates), k=1)
    diff = candidates[i] - candidates[j]
    length = np.linalg.norm(diff, axis=1)
    keep = length > 1e-9
    normals = diff[keep] / length[keep, None]
    offsets = np.einsum("ij,ij->i", normals, (candidates[i][keep] + candidates[j][keep]) / 2.0)
    scores = proposal_scores(candidates, dense, normals, offsets)
    strong = scores >= PROPOSAL_MIN
    centres = cluster_proposals(normals[strong], offsets[strong], scores[strong])

    dense_tree, review_tree = cKDTree(dense), cKDTree(review)
    dense_tangents = outline_tangents(dense, tree=dense_tree)
    review_kw = {"tree": review_tree, "tangents": outline_tangents(review, tree=review_tree),
                 "neighbors": knn_graph(review, 8, review_tree)}
    refined = []
    for normal, offset, _score in centres:
        normal, offset = refine_axis(dense, normal, offset, tree=dense_tree,
                                     tangents=dense_tangents)
        refined.append((normal, offset, *review_measure(review, normal, offset, **review_kw)))
    refined.sort(key=lambda r: -r[2])

    planes = []
    for normal, offset in letter_axes(letter, font):
        measures = review_measure(review, normal, offset, **review_kw)
        planes.append(_entry(norm, normal, offset, "global", *measures))
    proposals = []
    n_partial = 0
    for normal, offset, support, pinned, region in refined:
        if support < MIN_SUPPORT or pinned < MIN_PINNED or region < MIN_REGION:
            status = "weak"
        elif any(same_plane((normal, offset), (np.array(p["normal"]), p["offset_normalized"]),
                            DISTINCT_ANGLE, DISTINCT_OFFSET) for p in planes):
            status = "duplicate"
        elif n_partial >= MAX_PARTIAL:
            status = "excess"
        else:
            status = "partial"
            n_partial += 1
            planes.append(_entry(norm, normal, offset, "partial", support, pinned, region))
        proposals.append({"normal": [float(v) for v in normal], "offset_normalized": offset,
                          "support": support, "pinned": pinned, "region": region,
                          "status": status})
    result = {"center": [float(v) for v in norm.center], "scale": float(norm.scale),
              "planes": planes}
    return (result, proposals) if return_proposals else result


def _entry(norm, normal, offset, kind, support, pinned, region):
    # A canonical sign (largest component positive) makes the file independent of pair order.
    normal = np.asarray(normal, dtype=float)
    if normal[np.argmax(np.abs(normal))] < 0:
        normal, offset = -normal, -offset
    unit, offset_em = norm.plane_to_input(normal, offset)
    return {"normal": [round(float(v), 6) for v in unit], "offset": round(offset_em, 6),
            "offset_normalized": round(float(offset), 6), "kind": kind,
            "support": round(support, 4), "pinned": round(pinned, 4),
            "region": round(region, 4)}


def _annotate_font(args):
    font, letters = args
    return font, {letter: annotate_letter(letter, font) for letter in letters}


def build_ground_truth(fonts=FONTS, letters=LETTERS, progress=None, jobs=1):
    """Annotate every glyph and return the data file's content (see the module docstring).

    Parameters
    ----------
    fonts : sequence of str
    letters : sequence of str
    progress : file, optional
        If given, one line per font is written to it.
    jobs : int
        Worker processes (one font each); the result does not depend on it.

    Returns
    -------
    dict
    """
    tasks = [(font, tuple(letters)) for font in fonts]
    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            done = list(pool.map(_annotate_font, tasks))
    else:
        done = [_annotate_font(task) for task in tasks]
    table = {}
    for font, entries in done:
        table[font] = entries
        if progress is not None:
            print(f"annotated {font}", file=progress, flush=True)
    rule = {name: globals()[name] for name in (
        "N_CANDIDATES", "PROPOSAL_EPS", "PROPOSAL_MIN", "CLUSTER_ANGLE", "CLUSTER_OFFSET",
        "MAX_CLUSTERS", "N_DENSE", "REFINE_RADII", "N_REVIEW", "REVIEW_EPS", "MIN_SUPPORT",
        "MIN_PINNED", "MIN_REGION", "TANGENT_ANGLE", "DISTINCT_ANGLE", "DISTINCT_OFFSET",
        "MAX_PARTIAL")}
    rule["REFINE_RADII"] = list(REFINE_RADII)
    return {
        "description": (
            "Ground-truth reflection axes of the capital letters in symlib.shapes.FONTS: the "
            "global axes of symlib/data/letter_axes.json plus partial axes found by the "
            "semi-automatic pipeline of symlib.groundtruth (paper Section 4.5) with a written "
            "review rule in place of the human annotator. normal: unit vector; offset: em units "
            "(glyph_points coordinates); offset_normalized: exact normalized units, "
            "normalized = (em - center) / scale. Made by `python -m symlib.groundtruth`."
        ),
        "review_rule": REVIEW_RULE,
        "rule": rule,
        "fonts": table,
    }


# --------------------------------------------------------------------------------------------
# loader
# --------------------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _table():
    text = resources.files("symlib").joinpath(_DATA_FILE).read_text("utf-8")
    return json.loads(text)


def letter_ground_truth(letter, font="DejaVu Sans", normalization=None, kind=None):
    """Ground-truth reflection axes of a letter (global and partial), from the stored table.

    Parameters
    ----------
    letter, font : str
        As in `annotate_letter`.
    normalization : symlib.shapes.Normalization, optional
        Report the axes in these normalized coordinates (e.g. the one `symlib.shapes.normalize`
        returned for ``glyph_points(letter, font)``); by default in input (em) units.
    kind : {None, "global", "partial"}
        Only axes of this kind; None gives all, global axes first.

    Returns
    -------
    list of (normal, offset)
        normal : array, shape (2,), unit; offset : float, em units (or the units of
        `normalization`).
    """
    check_letter_font(letter, font)
    check_choice(kind, "kind", (None, "global", "partial"))
    entry = _table()["fonts"][font][letter]
    out = []
    for plane in entry["planes"]:
        if kind is not None and plane["kind"] != kind:
            continue
        normal, offset = np.array(plane["normal"], dtype=float), float(plane["offset"])
        if normalization is not None:
            normal, offset = normalization.plane_to_normalized(normal, offset)
        out.append((normal, offset))
    return out


def letter_ground_truth_entry(letter, font="DejaVu Sans"):
    """Return the stored entry of a glyph: ``center``, ``scale``, ``planes`` (module doc)."""
    check_letter_font(letter, font)
    return _table()["fonts"][font][letter]


def summary_markdown(data):
    """Markdown table of the ground truth: global and partial axes per font.

    Parameters
    ----------
    data : dict
        The data file's content (`build_ground_truth`).

    Returns
    -------
    str
    """
    lines = ["# 2D letter ground truth", "", data["review_rule"], "",
             "| font | glyphs | global axes | partial axes | axes per glyph | glyphs with none |",
             "|---|---|---|---|---|---|"]
    totals = np.zeros(4)
    for font, letters in data["fonts"].items():
        kinds = [[p["kind"] for p in entry["planes"]] for entry in letters.values()]
        n_global = sum(k.count("global") for k in kinds)
        n_partial = sum(k.count("partial") for k in kinds)
        empty = sum(not k for k in kinds)
        totals += (len(kinds), n_global, n_partial, empty)
        lines.append(f"| {font} | {len(kinds)} | {n_global} | {n_partial} | "
                     f"{(n_global + n_partial) / len(kinds):.2f} | {empty} |")
    n, g, p, e = totals
    lines.append(f"| all | {n:.0f} | {g:.0f} | {p:.0f} | {(g + p) / n:.2f} | {e:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    """Write the ground-truth table: ``python -m symlib.groundtruth [--out FILE] [--jobs N]``.

    ``--plots DIR`` also draws a PNG per glyph of the given ``--letters`` (default none) with
    the proposals and the kept axes, for reviewing the rule by eye.
    """
    parser = argparse.ArgumentParser(prog="python -m symlib.groundtruth",
                                     description="Annotate the 2D letter dataset.")
    default_out = Path(__file__).parent / _DATA_FILE
    parser.add_argument("--out", type=Path, default=default_out)
    parser.add_argument("--plots", type=Path, default=None)
    parser.add_argument("--letters", default="", help="letters to plot, e.g. AEHK")
    parser.add_argument("--fonts", default=None, help="comma-separated subset of FONTS to plot")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--summary", type=Path, default=None,
                        help="also write a markdown summary (e.g. results/groundtruth_2d.md)")
    parser.add_argument("--plots-only", action="store_true", help="skip writing the table")
    args = parser.parse_args(argv)
    if args.plots_only:
        if args.plots is None:
            parser.error("--plots-only needs --plots DIR")
        fonts = FONTS if args.fonts is None else [f.strip() for f in args.fonts.split(",")]
        plot_review(args.letters, fonts, args.plots)
        return 0
    data = build_ground_truth(progress=sys.stderr, jobs=args.jobs)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}", file=sys.stderr)
    if args.summary is not None:
        args.summary.parent.mkdir(parents=True, exist_ok=True)
        args.summary.write_text(summary_markdown(data), encoding="utf-8")
    if args.plots is not None and args.letters:
        fonts = FONTS if args.fonts is None else [f.strip() for f in args.fonts.split(",")]
        plot_review(args.letters, fonts, args.plots)
    return 0


def plot_review(letters, fonts, out_dir):
    """Draw, per glyph, the outline, every refined proposal (grey) and the kept axes (colour).

    Parameters
    ----------
    letters : str or sequence of str
    fonts : sequence of str
    out_dir : path
        One PNG per glyph, ``<letter>_<font>.png``.

    Returns
    -------
    list of Path
    """
    # Figures of their own, outside pyplot, so a notebook's backend is left alone
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for font in fonts:
        for letter in letters:
            result, proposals = annotate_letter(letter, font, return_proposals=True)
            outline = glyph_outline(letter, font)
            norm = outline_normalization(outline)
            fig = Figure(figsize=(4, 4))
            ax = fig.subplots()
            for contour in outline:
                c = norm.to_normalized(contour)
                ax.plot(c[:, 0], c[:, 1], color="black", lw=1)
            for p in proposals:
                if p["status"] != "partial":
                    _draw_axis(ax, p["normal"], p["offset_normalized"], color="0.8", lw=0.6)
            for p in result["planes"]:
                color = "tab:red" if p["kind"] == "global" else "tab:blue"
                _draw_axis(ax, p["normal"], p["offset_normalized"], color=color, lw=1.5)
            ax.set_xlim(-1.3, 1.3)
            ax.set_ylim(-1.3, 1.3)
            ax.set_aspect("equal")
            n_global = sum(p["kind"] == "global" for p in result["planes"])
            ax.set_title(f"{letter} {font}: {n_global} global, "
                         f"{len(result['planes']) - n_global} partial", fontsize=8)
            path = out_dir / f"{letter}_{font.replace(' ', '_').replace(':', '_')}.png"
            fig.savefig(path, dpi=80)
            written.append(path)
    return written


def _draw_axis(ax, normal, offset, **kw):
    normal = np.asarray(normal, dtype=float)
    direction = np.array([-normal[1], normal[0]])
    base = normal * offset
    ends = np.array([base - 2 * direction, base + 2 * direction])
    ax.plot(ends[:, 0], ends[:, 1], **kw)


if __name__ == "__main__":
    sys.exit(main())
