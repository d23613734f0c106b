"""How the verification threshold was chosen: fixed shares against shares above chance.

Runs `symlib.detect` (Langevin) and `symlib.mitra` once per shape and noise level with
``min_support`` ~0, so every verified plane comes back with its strength (the share of the
shape in its largest supported region), then re-filters offline. Filtering the kept planes by
strength >= T reproduces a run at threshold T exactly: duplicates are suppressed strongest
first, so a weaker plane never removes a stronger one. Rules compared:

* ``s>=0.4``: the former absolute threshold;
* ``q:t``: share above chance, s >= c + t (1 - c), with c the quantile q (``b90``: 0.9, the
  default of `symlib.chance.chance_support`; ``bmax``: the maximum) of the shares of 64 random
  planes at the same tolerance.

Shapes: the tuning set, the 13 letters ACEGIKMOQSUWY of DejaVu Sans (noise 0, 1, 3, 5%) or the
7 library shapes (noise 0, 1, 3%); 50,000 pairs, 200 particles, seed 0. Prints pooled strict F1
(precision, recall) per rule, method and noise level.

Run:  python benchmarks/study_verification.py 2d   (about 10 min on 2 CPU cores)
      python benchmarks/study_verification.py 3d
"""

from __future__ import annotations

import argparse

import numpy as np

from symlib import bench_cases
from symlib.baselines import mitra
from symlib.chance import chance_support
from symlib.metrics import precision_recall_f1
from symlib.pipeline import detect

TUNING_LETTERS = "ACEGIKMOQSUWY"


def collect(dim):
    """Detections at min_support ~0: a list of dicts (method, noise, case, planes, strengths)."""
    if dim == 2:
        cases = bench_cases.benchmark_cases("2d", (0.0, 0.01, 0.03, 0.05),
                                      shapes=[f"letter/{c}/DejaVu Sans" for c in TUNING_LETTERS])
    else:
        cases = bench_cases.benchmark_cases("3d", (0.0, 0.01, 0.03))
    out = []
    for case in cases:
        for name, fn in (("langevin", detect), ("mitra", mitra)):
            det = fn(case.points, seed=0, min_support=1e-6)
            out.append({"method": name, "noise": case.noise, "case": case,
                        "eps": det.params["eps"],
                        "planes": np.array([[*s.normal, s.offset] for s in det.symmetries]),
                        "strengths": np.array([s.strength for s in det.symmetries])})
            print(name, case.name, case.noise, len(det.symmetries), flush=True)
    return out


def chance_levels(points, eps):
    """The 0.9 quantile and the maximum of 64 random planes' supported shares."""
    return {"b90": chance_support(points, eps, quantile=0.9),
            "bmax": chance_support(points, eps, quantile=1.0)}


def main(argv=None):
    """Collect, then print the comparison of rules."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dim", choices=("2d", "3d"))
    args = parser.parse_args(argv)
    dim = int(args.dim[0])
    runs = collect(dim)
    for r in runs:
        r.update(chance_levels(r["case"].points, r["eps"]))
    rules = {"s>=0.4": lambda r: 0.4}
    for q in ("b90", "bmax"):
        for t in (0.35, 0.4, 0.45):
            rules[f"{q}:{t}"] = (lambda qq, tt: lambda r: r[qq] + tt * (1 - r[qq]))(q, t)
    for method in ("langevin", "mitra"):
        for noise in sorted({r["noise"] for r in runs}):
            rows = [r for r in runs if r["method"] == method and r["noise"] == noise]
            cells = []
            for name, threshold in rules.items():
                tp = fp = fn = 0
                for r in rows:
                    pred = r["planes"][r["strengths"] >= threshold(r)].reshape(-1, dim + 1)
                    sc = precision_recall_f1(pred, r["case"].planes, "strict")
                    tp, fp, fn = tp + sc["tp"], fp + sc["fp"], fn + sc["fn"]
                f1 = 2 * tp / max(1, 2 * tp + fp + fn)
                cells.append(f"{name} {f1:.3f} (P {tp / max(1, tp + fp):.2f}, "
                             f"R {tp / max(1, tp + fn):.2f})")
            print(f"{method} noise {noise:g}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
