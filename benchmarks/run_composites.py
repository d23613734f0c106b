"""Composites: are both letters' axes among the first four, and the boxes' planes found?

For each 2D composite of `symlib.composites` (two letters side by side, each with its own axis)
at noise 0 and 3%, and each 3D assembly of three boxes at noise 0 and 1%: the detection at its
defaults (50,000 pairs, 200 particles), matched to the planes by construction under the strict
protocol (`symlib.metrics`). Prints, per shape, how many of its planes are among the first four
(2D) or the recall and precision of the whole list (3D, parts under 10% of the shape don't care).

Run:  python benchmarks/run_composites.py
"""

from __future__ import annotations

import numpy as np

import symlib
from symlib import bench_cases
from symlib.library import list_shapes
from symlib.metrics import match_planes, precision_recall_f1


def main():
    """Run and print the composite checks (see the module docstring)."""
    names2 = [n for n in list_shapes(2, composites=True) if n.startswith("composite/letters")]
    names3 = [n for n in list_shapes(3, composites=True) if n.startswith("composite/boxes")]
    for dim, names, levels in ((2, names2, (0.0, 0.03)), (3, names3, (0.0, 0.01))):
        for case in bench_cases.benchmark_cases(dim, levels, shapes=names):
            det = symlib.detect(case.points, seed=0)
            pred = bench_cases.plane_rows(det.symmetries) if len(det) else np.zeros((0, dim + 1))
            if dim == 2:
                top = match_planes(pred[:4], case.planes, "strict")
                print(f"{case.name:22s} noise {case.noise:.2f}: {len(top)} of {len(case.planes)} "
                      f"axes in the first 4 ({len(pred)} planes listed)")
            else:
                s = precision_recall_f1(pred, case.planes, "strict", dont_care=case.dont_care)
                print(f"{case.name:22s} noise {case.noise:.2f}: recall {s['recall']:.2f}, "
                      f"precision {s['precision']:.2f} ({len(pred)} planes, "
                      f"{len(case.planes)} true)")


if __name__ == "__main__":
    main()
