"""Convergence of the annealing: the planes after n steps against those of a long run.

For each shape and noise level, `symlib.detect` runs at the defaults (50,000 pairs, 200
particles, seed 0) with ``n_steps`` = each of ``--steps`` and with ``--reference`` steps; the
top-5 planes of each short run are matched one-to-one to the long run's top 5 (strict protocol:
5 degrees, 0.05 normalized units). Printed per shape, then pooled: the share of the long run's
planes that the short run also returns, and the agreement 2 shared / (short + long) (an F1 of
the short run against the long one). A schedule has converged when these stop growing.

Shapes: 2D, the 13 letters ACEGIKMOQSUWY of DejaVu Sans (those the verification threshold was
tuned on; this measures agreement between runs, not accuracy), noise 0 and 3%.

Run:  python benchmarks/bench_convergence.py [--steps 20,40,80] [--reference 320]
      (about 15 minutes on 2 CPU cores)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import symlib
from symlib import bench_cases
from symlib.metrics import precision_recall_f1

LETTERS = "ACEGIKMOQSUWY"


def _top(det, n=5):
    return np.array([[*s.normal, s.offset] for s in det.symmetries[:n]]).reshape(
        -1, det.points.shape[1] + 1)


def run(steps=(20, 40, 80), reference=320, letters=LETTERS, noise=(0.0, 0.03)):
    """Return the report lines (see the module docstring)."""
    shapes = [f"letter/{c}/DejaVu Sans" for c in letters]
    lines = [f"top-5 planes after n steps against {reference} steps (symlib.detect defaults, "
             f"seed 0): shared / long run's"]
    counts = {n: [] for n in steps}
    for case in bench_cases.benchmark_cases("2d", noise, shapes=shapes):
        ref = _top(symlib.detect(case.points, seed=0, n_steps=reference))
        row = []
        for n in steps:
            mine = _top(symlib.detect(case.points, seed=0, n_steps=n))
            tp = precision_recall_f1(mine, ref, "strict")["tp"]
            counts[n].append((tp, len(mine), len(ref)))
            row.append(f"{n}: {tp}/{len(ref)}")
        lines.append(f"  {case.name} noise {case.noise:g}: " + ", ".join(row))
        print(lines[-1], flush=True)
    for n in steps:
        tp, mine, ref = np.sum(counts[n], axis=0)
        lines.append(f"{n} steps: {tp}/{ref} = {tp / max(1, ref):.2f} of the {reference}-step "
                     f"run's top-5 planes, {tp}/{mine} of its own; agreement (F1) "
                     f"{2 * tp / max(1, mine + ref):.3f}")
    return lines


def main(argv=None):
    """Command line; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", default="20,40,80")
    parser.add_argument("--reference", type=int, default=320)
    parser.add_argument("--out", default=None, help="also write the report to this file")
    args = parser.parse_args(argv)
    lines = run(tuple(int(v) for v in args.steps.split(",")), args.reference)
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
