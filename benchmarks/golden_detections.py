"""Detections of a fixed set of shapes, saved once and compared later: proof that a restructure
changed nothing that `symlib.detect` returns.

The set covers every path of the detector: 2D and 3D reflections (library shapes, glyphs,
composites, a noisy glyph, the paper's ``min_support`` and the Mitra-style normal test), the
exact engine on a small input, and rotations and translations in 2D and 3D. Each case runs at
reduced sizes (fewer points, pairs and particles than the defaults) so the whole set takes about
a minute on 2 cores; the code paths are the defaults' own.

``--save FILE`` writes every detection's symmetries (kind, plane or motion, support, strength,
density, score) and mode count as JSON; ``--check FILE`` recomputes them and compares: the same
number of symmetries in the same order, each value within ``--atol`` (default 1e-5, normalized
or input units as stored). It prints one line per case and exits with status 1 on any difference.

Run:  python benchmarks/golden_detections.py --save results/golden_detections.json
      python benchmarks/golden_detections.py --check results/golden_detections.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import trimesh

import symlib
from symlib.library import load_shape
from symlib.shapes import add_noise, glyph_points, mesh_points, sample_polylines

SMALL = dict(n_pairs=10_000, n_particles=64)


def _squares(n=1000):
    lines = [np.array([[x, 0], [x + 1, 0], [x + 1, 1], [x, 1], [x, 0]]) for x in 1.6 * np.arange(4)]
    return sample_polylines(lines, n, seed=0)


def _prism():
    mesh = trimesh.creation.cylinder(radius=1.0, height=1.5, sections=6)
    return mesh_points(mesh, n=2000, seed=0)


def cases():
    """(name, points, detect keyword arguments) for every case of the set."""
    glyph_a = glyph_points("A", "DejaVu Sans", n=1000, seed=0)
    out = [
        ("2d/A", glyph_a, SMALL),
        ("2d/A noise 3%", add_noise(glyph_a, 0.03, seed=1), SMALL),
        ("2d/H serif", glyph_points("H", "DejaVu Serif", n=1000, seed=0), SMALL),
        ("2d/M min_support 0.4", glyph_points("M", "DejaVu Sans", n=1000, seed=0),
         dict(SMALL, min_support=0.4)),
        ("2d/A exact engine", glyph_points("A", "DejaVu Sans", n=300, seed=0),
         dict(n_pairs=2000, n_particles=32, n_steps=20, engine="exact")),
    ]
    for name in ("star", "hexagon", "square_and_triangle", "twin_squares"):
        out.append((f"2d/{name}", load_shape(name, n=1000).points, SMALL))
    out.append(("2d/letters_0", load_shape("composite/letters_0", n=1500).points, SMALL))
    for name in ("table", "chair", "mug", "airplane"):
        out.append((f"3d/{name}", load_shape(name, n=2000).points, SMALL))
    out.append(("3d/boxes_0", load_shape("composite/boxes_0", n=2000).points, SMALL))
    prism, normals = _prism()
    out.append(("3d/prism normals", prism, dict(SMALL, normals=normals, normal_angle=10.0)))
    out += [
        ("2d/star rotation", load_shape("star", n=1000).points, dict(SMALL, kind="rotation")),
        ("2d/squares translation", _squares(), dict(SMALL, kind="translation")),
        ("3d/prism rotation", prism, dict(SMALL, kind="rotation", normals=normals)),
        ("3d/castle translation", load_shape("castle_wall", n=2000).points,
         dict(SMALL, kind="translation")),
    ]
    return out


def _value(v):
    if v is None:
        return None
    a = np.asarray(v, dtype=float)
    return a.tolist() if a.ndim else float(a)


def record(det):
    """A detection as JSON-ready data."""
    fields = ("kind", "normal", "offset", "angle", "center", "axis", "vector", "support",
              "strength", "density", "score")
    return {
        "n_modes": int(det.params["n_modes"]),
        "symmetries": [{f: (getattr(s, f) if f == "kind" else _value(getattr(s, f, None)))
                        for f in fields} for s in det.symmetries],
    }


def _differences(old, new, atol):
    if old["n_modes"] != new["n_modes"]:
        yield f"modes {old['n_modes']} -> {new['n_modes']}"
    if len(old["symmetries"]) != len(new["symmetries"]):
        yield f"symmetries {len(old['symmetries'])} -> {len(new['symmetries'])}"
        return
    for i, (a, b) in enumerate(zip(old["symmetries"], new["symmetries"], strict=True)):
        for f in a:
            x, y = a[f], b[f]
            if f == "kind" or x is None or y is None:
                if x != y:
                    yield f"#{i} {f}: {x} -> {y}"
                continue
            x, y = np.asarray(x, float), np.asarray(y, float)
            if x.shape != y.shape or not np.allclose(x, y, atol=atol, rtol=0, equal_nan=True):
                yield f"#{i} {f}: {x.tolist()} -> {y.tolist()}"


def main(argv=None):
    """Save or check the detections of the fixed set."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--save", metavar="FILE")
    what.add_argument("--check", metavar="FILE")
    parser.add_argument("--atol", type=float, default=1e-5)
    args = parser.parse_args(argv)
    saved = json.loads(open(args.check).read()) if args.check else None
    results, failed = {}, 0
    for name, points, kwargs in cases():
        start = time.perf_counter()
        results[name] = record(symlib.detect(points, seed=0, **kwargs))
        line = f"{name:28s} {len(results[name]['symmetries']):3d} symmetries " \
               f"{results[name]['n_modes']:4d} modes  {time.perf_counter() - start:5.1f} s"
        if saved is not None:
            diffs = (["not in the saved file"] if name not in saved
                     else list(_differences(saved[name], results[name], args.atol)))
            failed += bool(diffs)
            line += "  same" if not diffs else "  DIFFERENT: " + "; ".join(diffs[:4])
        print(line, flush=True)
    if args.save:
        with open(args.save, "w") as f:
            json.dump(results, f, indent=1)
        print(f"saved {len(results)} cases to {args.save}")
    else:
        print(f"{len(results) - failed} of {len(results)} cases the same (atol {args.atol})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
