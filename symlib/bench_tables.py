"""The files the benchmark writes (`symlib.bench`): CSV tables, a markdown table and a plot.

`SUMMARY_COLUMNS` are the columns of ``benchmark_<dim>.csv`` (one row per method and noise level,
`symlib.bench_scoring.summarize`), `SHAPE_COLUMNS` those of ``benchmark_<dim>_shapes.csv`` (one
row per method, noise level and shape, `symlib.bench_scoring.run_case`).
"""

from __future__ import annotations

import csv
from pathlib import Path

from symlib.bench_cases import SIGNIFICANT_SHARE, parse_dataset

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


def write_csv(path, rows, columns):
    """Write the `columns` of `rows` to a CSV file, floats to 6 significant digits."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in row.items() if k in columns})


def write_markdown(path, rows, title, notes):
    """Write summary rows as a markdown table under `title` and the paragraphs `notes`."""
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


def plot_f1(path, rows, x_key, x_label, title):
    """Plot strict and loose F1 against `x_key`, one colour per method, into a PNG file."""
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
    "generated": "the generated 3D assemblies of `symlib.generated` (boxes, prisms, cylinders "
                 "and extruded letters placed and posed from a seed), planes by construction",
}


def protocol_notes(dim, quick, kwargs, seed, dataset=None):
    """The paragraphs of a benchmark's markdown that state its data and scoring protocol."""
    dataset = _DATASET_NOTES[parse_dataset(dim, dataset)]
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
