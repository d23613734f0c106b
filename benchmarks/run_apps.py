"""The applications of paper Section 5.2 and the sparse-view appendix, measured.

Writes ``results/apps.md`` (tables, settings, the command) and two figures:

* ``results/apps_symmetrize.png``: an imperfect chair mesh (the library chair, refined, sheared
  and stretched on one side of its plane, with noise along the normals: a stand-in for the
  paper's image-to-mesh output) before and after `symlib.apps.symmetrize_mesh`, vertices
  coloured by their mirror asymmetry;
* ``results/apps_sparse.png``: the 8-view reconstruction of each sparse-view shape with its
  three strongest detected planes.

Sections:

1. symmetrization: detect on surface samples of the imperfect mesh (`symlib.detect`, and the
   `symlib.mitra` baseline for comparison), symmetrize the vertices by the strongest plane,
   report the mirror asymmetry (`symlib.apps.asymmetry`) before and after;
2. compression: the castle wall (`load_shape("castle_wall")`, 5000 points) by its first four
   detected modes (`symlib.apps.compress`), ratio and reconstruction error (paper: 22%);
3. sparse views: `symlib.apps.sparse_view_study` on 4, 6 and 8 views, with the full surface
   sampling (5000 points) as a reference row.

Every detection runs at `symlib.detect`'s defaults (50,000 pairs, 200 particles) with seed 0.
Takes a few minutes on 2 CPU cores.

Run:  python benchmarks/run_apps.py [--out results] [--sparse-shapes chair,table,airplane]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import symlib
from symlib import apps
from symlib.library import load_shape
from symlib.metrics import normalized_planes, plane_distance, precision_recall_f1
from symlib.shapes import mesh_normalization, mesh_points

SYM_SHAPE = "chair"
DEFORM = {"amount": 0.08, "noise": 0.01, "seed": 0, "max_edge": 0.05}
SPARSE_SHAPES = ("chair", "table", "airplane")
VIEWS = (4, 6, 8)


def _fmt(x, digits=4):
    return f"{x:.{digits}f}"


def symmetrization_section():
    shape = load_shape(SYM_SHAPE)
    truth = shape.global_planes[0]
    mesh = apps.asymmetric_mesh(shape.mesh, truth, **DEFORM)
    scale = mesh_normalization(mesh).scale
    vertices = np.asarray(mesh.vertices)
    samples, _ = mesh_points(mesh, n=5000, seed=0)
    detectors = {
        "langevin (symlib.detect)": lambda: symlib.detect(samples, seed=0),
        "mitra (symlib.mitra)": lambda: symlib.mitra(samples, seed=0),
    }
    every = np.ones(len(vertices), dtype=bool)
    rows, figure_data = [], None
    for label, run in detectors.items():
        start = time.perf_counter()
        det = run()
        seconds = time.perf_counter() - start
        plane = det.symmetries[0]
        angle, offset = plane_distance(normalized_planes([plane], det.normalization)[0],
                                       normalized_planes([truth], det.normalization)[0])
        for widen, iterations in ((1, 1), (1, 3), (3, 3)):
            _, res = apps.symmetrize_mesh(mesh, plane, iterations=iterations,
                                              eps=widen * apps.tolerance(vertices),
                                              return_result=True)
            before = apps.asymmetry(vertices, plane, support=res.support_mask)
            refit = apps.asymmetry(vertices, res, support=res.support_mask)
            after = apps.asymmetry(res.points, res)
            rows.append({
                "detector": label, "iterations": iterations, "eps": widen, "seconds": seconds,
                "angle": angle, "offset": offset, "support": float(res.support_mask.mean()),
                "before": before / scale, "refit": refit / scale, "after": after / scale,
                "before_all": apps.asymmetry(vertices, plane, support=every) / scale,
                "after_all": apps.asymmetry(res.points, res, support=every) / scale,
            })
            if figure_data is None and widen == 3:
                figure_data = (vertices, plane, res, scale)
    return rows, figure_data, {"vertices": len(vertices), "faces": len(mesh.faces),
                               "scale": scale, "tol": apps.tolerance(vertices)}


def plot_symmetrization(path, data):
    import matplotlib.pyplot as plt

    vertices, plane, res, scale = data
    every = np.ones(len(vertices), dtype=bool)
    before = apps.asymmetry(vertices, plane, support=every, per_point=True) / scale
    after = apps.asymmetry(res.points, res, support=every, per_point=True) / scale
    top = float(np.quantile(before, 0.98))
    fig = plt.figure(figsize=(9, 4.2))
    for i, (pts, dist, title) in enumerate([
        (vertices, before, f"imperfect chair: mean {before.mean():.4f}"),
        (res.points, after, f"symmetrized (3 x tolerance, 3 passes): mean {after.mean():.4f}"),
    ]):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        art = ax.scatter(*pts.T, c=dist, s=1.5, cmap="magma", vmin=0, vmax=top, linewidths=0)
        ax.set_title(title, fontsize=9)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        ax.set_box_aspect(hi - lo)
        ax.set_axis_off()
    fig.colorbar(art, ax=fig.axes, shrink=0.6,
                 label="distance of mirrored vertex to the mesh (normalized units)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def compression_section():
    shape = load_shape("castle_wall")
    start = time.perf_counter()
    # the towers' local planes hold less than the default min_support (0.4) of the wall
    det = symlib.detect(shape.points, seed=0, min_support=0.05)
    seconds = time.perf_counter() - start
    rows = []
    for label, planes, n_modes in [
        ("first 4 detected modes", det, 4),
        (f"all {len(det.symmetries)} detected modes", det, None),
        ("first 4 ground-truth planes", shape.planes, 4),
        (f"all {len(shape.planes)} ground-truth planes", shape.planes, None),
    ]:
        result = apps.compress(shape.points, planes, n_modes=n_modes)
        rows.append({"planes": label, "ratio": result.ratio, "error": result.error,
                     "mean_error": result.mean_error, "eps": result.eps,
                     "steps": result.n_steps, "removed": result.compressed.n_removed})
    norm = det.normalization
    truth = normalized_planes(shape.planes, norm)
    first4 = []
    for sym in det.symmetries[:4]:
        row = normalized_planes([sym], norm)[0]
        first4.append(_nearest(row, truth))
    return rows, {"seconds": seconds, "n_modes": len(det.symmetries), "first4": first4,
                  "scale": norm.scale}


def _nearest(plane, truth):
    gaps = [plane_distance(plane, t) for t in truth]
    return min(gaps, key=lambda g: g[0] / 5.0 + g[1] / 0.05)


def sparse_section(shapes):
    rows, detections = [], {}
    for name in shapes:
        shape = load_shape(name)
        start = time.perf_counter()
        full = symlib.detect(shape.points, seed=0)
        seconds = time.perf_counter() - start
        pred = normalized_planes(full)
        truth = normalized_planes(shape.planes, full.normalization)
        glob = normalized_planes(shape.global_planes, full.normalization)
        rows.append({"shape": name, "views": "full (5000 surface samples)",
                     "n_points": len(shape.points), "n_pred": len(full.symmetries),
                     "f1": precision_recall_f1(pred, truth, "strict")["f1"],
                     "f1_loose": precision_recall_f1(pred, truth, "loose")["f1"],
                     "global_recall": precision_recall_f1(pred, glob, "strict")["tp"] / len(glob),
                     "top": "; ".join(f"{a:.1f} deg / {o:.3f}" for a, o in (
                         _nearest(p, truth) for p in pred[:3])),
                     "seconds": seconds})
        for result in apps.sparse_view_study(shape, views=VIEWS, seed=0):
            row = result.to_row()
            row["top"] = "; ".join(f"{a:.1f} deg / {o:.3f}" for a, o in result.top_error)
            rows.append(row)
            detections[(name, result.views)] = result.detection
    return rows, detections


def plot_sparse(path, shapes, detections):
    import matplotlib.pyplot as plt

    from symlib.viz import plot_shape

    fig = plt.figure(figsize=(4 * len(shapes), 4))
    for i, name in enumerate(shapes):
        det = detections[(name, max(VIEWS))]
        ax = fig.add_subplot(1, len(shapes), i + 1, projection="3d")
        plot_shape(det.points, planes=det.symmetries[:3], ax=ax, point_size=1.0)
        ax.set_title(f"{name}, {max(VIEWS)} views: top 3 planes", fontsize=9)
        ax.set_axis_off()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def write_markdown(path, command, sym, sym_meta, comp, comp_meta, sparse, wall):
    lines = [
        "# Applications: symmetrization, compression, sparse views",
        "",
        f"Command: `{command}` (wall time {wall / 60:.1f} min on a shared 2-core CPU, "
        f"{platform.machine()}, {os.cpu_count()} CPUs visible). Every detection: "
        "`symlib.detect` at its defaults (50,000 pairs, 200 particles, seed 0). Lengths in "
        "normalized units (the shape's half-size is 1) unless stated.",
        "",
        "## 1. Symmetrization (`symlib.apps.symmetrize_mesh`)",
        "",
        f"Imperfect mesh: the library `{SYM_SHAPE}` refined to edges <= "
        f"{DEFORM['max_edge']} ({sym_meta['vertices']} vertices, {sym_meta['faces']} faces), "
        f"sheared along its plane and stretched on one side by {DEFORM['amount']} per unit "
        f"distance from its global plane, then {DEFORM['noise']} Gaussian noise along the "
        "vertex normals (`symlib.apps.asymmetric_mesh`, seed 0). Detection on 5000 surface "
        "samples of it; the strongest plane symmetrizes the vertices (strength 1, support "
        "recomputed on the vertices at 1 or 3 times the default tolerance "
        f"`symlib.apps.tolerance` = {sym_meta['tol'] / sym_meta['scale']:.4f} normalized: at "
        "1 x the most deformed parts fall outside the support and stay as they are).",
        "",
        "Asymmetry = mean distance from each mirrored vertex to the nearest vertex "
        "(`symlib.apps.asymmetry`). *before*: the detected plane, input vertices; *refit*: "
        "the least-squares plane of the correspondences, input vertices (what re-fitting the "
        "plane alone gains); *after*: the refitted plane, symmetrized vertices. The first three "
        "use the support (the vertices that moved); *all* columns use every vertex.",
        "",
        "| detector | eps | passes | plane vs truth (deg / offset) | support | before | refit | "
        "after | before (all) | after (all) | detect s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sym:
        lines.append(
            f"| {r['detector']} | {r['eps']} x tol | {r['iterations']} | "
            f"{r['angle']:.2f} / {r['offset']:.3f} | "
            f"{r['support']:.3f} | {_fmt(r['before'])} | {_fmt(r['refit'])} | "
            f"{_fmt(r['after'])} | {_fmt(r['before_all'])} | {_fmt(r['after_all'])} | "
            f"{r['seconds']:.1f} |")
    lines += [
        "",
        "The plane's angle to the chair's construction plane is not an error of the detector "
        "alone: the shear tilts the plane the deformed mesh is most symmetric about. Figure: "
        "`results/apps_symmetrize.png` (langevin plane, 3 x tolerance, 3 passes; colour = "
        "per-vertex asymmetry over all vertices).",
        "",
        "## 2. Compression (`symlib.apps.compress`, castle wall)",
        "",
        f"`load_shape(\"castle_wall\")`, 5000 points; detection (`min_support=0.05`, so that "
        "the towers' local planes are kept) "
        f"{comp_meta['seconds']:.1f} s, "
        f"{comp_meta['n_modes']} modes kept. Ratio = compressed bytes / original bytes "
        "(`symlib.compression.compress`'s byte count: float32 coordinates, per step its plane, an "
        "int32 index and a bit mask). Tolerance eps = the detector's verification tolerance "
        f"(`symlib.apps.tolerance`) = {comp[0]['eps']:.4f} input units = "
        f"{comp[0]['eps'] / comp_meta['scale']:.4f} normalized. Error: symmetric Hausdorff "
        "distance between decoded and input points (input units; <= eps by construction). "
        "Paper (Section 5.2): 22% of the original size with the first four modes.",
        "",
        "| planes | ratio | max error | mean error | steps | points removed per step |",
        "|---|---|---|---|---|---|",
    ]
    for r in comp:
        removed = ", ".join(str(k) for k in r["removed"][:8])
        if len(r["removed"]) > 8:
            removed += ", ..."
        lines.append(f"| {r['planes']} | {r['ratio']:.3f} | {r['error']:.4f} | "
                     f"{r['mean_error']:.4f} | {r['steps']} | {removed} |")
    gaps = "; ".join(f"{a:.1f} deg / {o:.3f}" for a, o in comp_meta["first4"])
    lines += [
        "",
        f"The first four detected modes, each against its nearest ground-truth plane (angle / "
        f"offset, normalized): {gaps}.",
        "",
        "## 3. Sparse views (`symlib.apps.sparse_view_study`)",
        "",
        "Clouds back-projected from 4, 6 and 8 random 64 x 64 depth maps "
        "(`symlib.shapes.sparse_view_points`; camera seed from (0, views)). F1 against all the "
        "shape's planes (global and partial) in the cloud's normalized units: strict (<= 5 deg, "
        "<= 0.05) and loose (< 20 deg, < 0.3). *top 3*: angle / offset of each of the three "
        "strongest planes to its nearest ground-truth plane. Figure: `results/apps_sparse.png` "
        "(8 views).",
        "",
        "| shape | views | points | planes found | F1 strict | F1 loose | global recall | "
        "top 3 (deg / offset) | detect s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sparse:
        lines.append(f"| {r['shape']} | {r['views']} | {r['n_points']} | {r['n_pred']} | "
                     f"{r['f1']:.3f} | {r['f1_loose']:.3f} | {r['global_recall']:.2f} | "
                     f"{r['top']} | "
                     f"{r['seconds']:.1f} |")
    Path(path).write_text("\n".join(lines) + "\n")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results")
    parser.add_argument("--sparse-shapes", default=",".join(SPARSE_SHAPES))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    shapes = [s for s in args.sparse_shapes.split(",") if s]
    command = "python benchmarks/run_apps.py" + (
        "" if args.out == "results" else f" --out {args.out}") + (
        "" if tuple(shapes) == SPARSE_SHAPES else f" --sparse-shapes {args.sparse_shapes}")
    start = time.perf_counter()
    sym, figure_data, sym_meta = symmetrization_section()
    plot_symmetrization(out / "apps_symmetrize.png", figure_data)
    print("symmetrization done", flush=True)
    comp, comp_meta = compression_section()
    print("compression done", flush=True)
    sparse, detections = sparse_section(shapes)
    plot_sparse(out / "apps_sparse.png", shapes, detections)
    wall = time.perf_counter() - start
    write_markdown(out / "apps.md", command, sym, sym_meta, comp, comp_meta, sparse, wall)
    print((out / "apps.md").read_text())


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    main()
