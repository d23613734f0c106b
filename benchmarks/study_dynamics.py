"""Do the particles gather? 2D schedules compared on what the Langevin stage leaves behind.

For each schedule variant (overrides of the 2D reflection defaults,
`symlib.kinds.Reflections.defaults[2]`, restored afterwards) and each noise level, runs
`symlib.detect` at its other defaults (50,000 pairs, 200 particles, seed 0) and prints, pooled
over the shapes:

* strict F1 at the detector's threshold, AP and the best F1 over its score (`symlib.metrics`);
* ``modes``: the mean number of DBSCAN modes the particles end in (a gathered run has few);
* ``on truth``: the share of particles whose plane is within the strict tolerance of a true
  plane;
* ``at returned``: the share of particles whose plane is within the strict tolerance of a
  plane the detector returned (the mass behind its answers);
* ``s``: the median seconds of one warm detection.

Sets (``--set``): ``tuning``, DejaVu Sans (the font the defaults were tuned on), the letters
AHMOTUVWXY and four letter pairs of `symlib.composites`, noise 0 and 3%; ``heldout``, all 26
letters of DejaVu Serif and STIXGeneral (never tuned on), noise 0, 1, 3 and 5%. Choose a
variant on ``tuning``, then report it once on ``heldout``.

Run:  python benchmarks/study_dynamics.py --set tuning [--variants default,wide3] [--out FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import string
import time

import numpy as np

import symlib
from symlib import bench_cases, kinds
from symlib.bench_scoring import pool_by_noise, score_detection
from symlib.library import list_shapes
from symlib.metrics import PROTOCOLS
from symlib.planes import plane_gaps
from symlib.space import ReflectionSpace

#: Overrides of `symlib.langevin.DetectorDefaults` for 2D reflections.
VARIANTS = {
    "default": {},
    # four levels 0.2 ... 0.025, the coarse ones on fewer votes (n (sigma_L / sigma_i)^2)
    "wide4": dict(n_levels=4, level_ratio=2.0, step_size=0.3, noise=0.3, vote_decay=2.0),
    "wide4_long": dict(n_levels=4, level_ratio=2.0, steps_per_level=60, step_size=0.3,
                       noise=0.3, vote_decay=2.0),
    "wide4_hot": dict(n_levels=4, level_ratio=2.0, step_size=0.3, noise=1.0, vote_decay=2.0),
    # three levels 0.1, 0.05, 0.025, half mean-shift steps, a cool walk
    "wide3": dict(n_levels=3, level_ratio=2.0, step_size=0.5, noise=0.1, vote_decay=2.0),
}


@contextlib.contextmanager
def schedule_defaults(**overrides):
    """Run the body with the 2D reflection defaults overridden; restore them after."""
    saved = kinds.Reflections.defaults[2]
    kinds.Reflections.defaults[2] = dataclasses.replace(saved, **overrides)
    try:
        yield
    finally:
        kinds.Reflections.defaults[2] = saved


def cases_of(which):
    """The benchmark cases of a set (see the module docstring)."""
    if which == "tuning":
        letters = [f"letter/{c}/DejaVu Sans" for c in "AHMOTUVWXY"]
        pairs = [n for n in list_shapes(2, composites=True)
                 if n.startswith("composite/letters")][:4]
        return bench_cases.benchmark_cases(2, (0.0, 0.03), shapes=letters + pairs)
    shapes = [f"letter/{c}/{font}" for font in ("DejaVu Serif", "STIXGeneral")
              for c in string.ascii_uppercase]
    return bench_cases.benchmark_cases(2, (0.0, 0.01, 0.03, 0.05), shapes=shapes)


def _near(rows, planes):
    """Which of the plane rows (m, 3) lie within the strict tolerance of one of `planes`."""
    if len(rows) == 0 or len(planes) == 0:
        return np.zeros(len(rows), dtype=bool)
    max_angle, max_offset, _ = PROTOCOLS["strict"]
    angle, gap = plane_gaps(rows[:, :2], rows[:, 2], planes[:, :2], planes[:, 2])
    return ((angle <= max_angle) & (gap <= max_offset)).any(axis=1)


def measure(case):
    """One detection of `case`: its scores and what its particles did."""
    start = time.perf_counter()
    det = symlib.detect(case.points, seed=0)
    seconds = time.perf_counter() - start
    pred = bench_cases.plane_rows(det.symmetries) if len(det) else np.zeros((0, 3))
    scores = score_detection(pred, case, np.array([s.confidence for s in det.symmetries]))
    normals, offsets = ReflectionSpace(2, det.params["k"]).to_plane(np.asarray(det.particles))
    rows = np.array([[*n, o] for n, o in
                     (det.normalization.plane_to_input(n, o)
                      for n, o in zip(np.asarray(normals), np.asarray(offsets), strict=True))])
    return {"strict": scores["strict"], "ranked": scores["ranked"]["strict"],
            "modes": det.params["n_modes"], "on_truth": _near(rows, case.planes).mean(),
            "at_returned": _near(rows, pred).mean(), "seconds": seconds}


def main(argv=None):
    """Run the study and print (and with ``--out`` write) its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=("tuning", "heldout"), default="tuning")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    cases = cases_of(args.set)
    lines = [f"# Particle gathering, 2D, {args.set} set",
             "", f"`python benchmarks/study_dynamics.py --set {args.set} --variants "
             f"{args.variants}`", "",
             "| variant | noise | F1 | AP | best F1 | modes | on truth | at returned | s |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    print("\n".join(lines), flush=True)
    for name in args.variants.split(","):
        with schedule_defaults(**VARIANTS[name]):
            symlib.detect(cases[0].points, seed=0)  # compile outside the timings
            results = [{"noise": case.noise, **measure(case)} for case in cases]
        for noise, pooled, ranked, rs in pool_by_noise(results):
            line = (f"| {name} | {noise:g} | {pooled['f1']:.3f} | {ranked['ap']:.3f} | "
                    f"{ranked['best_f1']:.3f} | {np.mean([r['modes'] for r in rs]):.1f} | "
                    f"{np.mean([r['on_truth'] for r in rs]):.3f} | "
                    f"{np.mean([r['at_returned'] for r in rs]):.3f} | "
                    f"{np.median([r['seconds'] for r in rs]):.2f} |")
            lines.append(line)
            print(line, flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
