"""The appendix's ablations (Tables A1-A3, sparse views) on subsets small enough for 2 CPU cores.

Each study calls `symlib.bench.run_ablation` (the same code as ``symlib bench --ablation``) on a
documented subset and writes ``ablation_<name>_<dim>d.csv`` and ``.png`` into ``--out``; then
``ablations.md`` is rewritten from every ablation CSV found there. The detector runs at the paper's
sizes (50,000 pairs, 200 particles, fast engine) with our defaults except the swept value.

Studies (``python benchmarks/run_ablations.py STUDY ...``; default all, in this order):

* ``steps2d``: F1 against the total number of Langevin steps of our annealed schedule (10 ... 320;
  the default is 80), 2D, the 13 letters BDFHJLNPRTVXZ of DejaVu Sans (held out when the default
  ``min_support`` was chosen), noise 0 and 3%;
* ``steps3d``: the same in 3D (15 ... 240; default 60), the 7 shapes of the 3D library, noise 0;
* ``k``: k in {0.3, 0.5, 0.8, 1.0} (Table A2), 3D library, noise 0;
* ``kernel``: kernel size in {0.2, 0.1, 0.08, 0.05} (Table A2), 3D library, noise 0;
* ``extraction``: Mitra's mean-shift against DBSCAN extraction, with our Langevin detector beside
  them (Table A3), the 13 letters, noise 0, 1, 3, 5%;
* ``views``: 4, 6 and 8 back-projected depth maps of the 3D library (sparse-view experiment).

The paper's step counts (1K-50K steps, Table A1) are for its single-noise-level walk with step
size 0.02-0.06 on a GPU; at 0.03-0.1 s per step on 2 CPU cores those would take hours per study
here, and our annealed schedule takes mean-shift-sized steps, so we sweep its own range instead.

Run:  python benchmarks/run_ablations.py            # all studies, about 45 min on 2 cores
      python benchmarks/run_ablations.py steps2d k  # some
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

from symlib import bench

LETTERS_HELD_OUT = "BDFHJLNPRTVXZ"
FONT = "DejaVu Sans"
LETTER_SHAPES = [f"letter/{c}/{FONT}" for c in LETTERS_HELD_OUT]

#: study -> (ablation name, dim, values, noise levels, methods, shapes or None for the dataset's)
STUDIES = {
    "steps2d": ("steps", 2, (10, 20, 40, 80, 160, 320), (0.0, 0.03), ("langevin",), LETTER_SHAPES),
    "steps3d": ("steps", 3, (15, 30, 60, 120, 240), (0.0,), ("langevin",), None),
    "k": ("k", 3, (0.3, 0.5, 0.8, 1.0), (0.0,), ("langevin",), None),
    "kernel": ("kernel", 3, (0.2, 0.1, 0.08, 0.05), (0.0,), ("langevin",), None),
    "extraction": ("extraction", 2, None, (0.0, 0.01, 0.03, 0.05),
                   ("langevin", "mitra", "mitra_dbscan"), LETTER_SHAPES),
    "views": ("views", 3, (4, 6, 8), (0.0,), ("langevin",), None),
}

TABLE_COLUMNS = ("value", "method", "noise", "f1", "precision", "recall", "f1_loose",
                 "association", "compression", "seconds", "n_shapes")


def run_study(study, out, progress=True):
    """Run one study of `STUDIES`; return the summary rows and the written paths."""
    name, dim, values, noise, methods, shapes = STUDIES[study]
    kwargs = {m: {"n_pairs": 50_000} for m in methods}
    if "langevin" in kwargs:
        kwargs["langevin"].update(n_particles=200, engine="fast")
    return bench.run_ablation(name, dim, methods, values, noise, out=out, kwargs=kwargs,
                              progress=progress, shapes=shapes)


def _fmt(value):
    try:
        number = float(value)
    except ValueError:
        return value
    return f"{number:.3f}" if not number.is_integer() else f"{int(number)}"


def write_summary(out):
    """Rewrite ``ablations.md`` in `out` from every ``ablation_*.csv`` there."""
    out = Path(out)
    lines = ["# Ablations", "",
             "Written by `python benchmarks/run_ablations.py` (subsets and settings in its "
             "docstring). Strict protocol, pooled over shapes; `f1_loose` is the authors' "
             "tolerance; `seconds` is the mean time of one detection on 2 CPU cores.", ""]
    for path in bench.ablation_tables(out):
        with path.open() as fh:
            rows = list(csv.DictReader(fh))
        lines += [f"## {path.stem}", "", "| " + " | ".join(TABLE_COLUMNS) + " |",
                  "|" + " --- |" * len(TABLE_COLUMNS)]
        lines += ["| " + " | ".join(_fmt(r[c]) for c in TABLE_COLUMNS) + " |" for r in rows]
        lines.append("")
    (out / "ablations.md").write_text("\n".join(lines))
    return out / "ablations.md"


def main(argv=None):
    """Run the chosen studies (default all) and rewrite ``ablations.md``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="*", default=list(STUDIES), choices=list(STUDIES))
    parser.add_argument("--out", default="results")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    for study in args.studies:
        start = time.perf_counter()
        rows, paths = run_study(study, args.out, not args.no_progress)
        for r in rows:
            print(f"{study} value={r['value']} {r['method']} noise={r['noise']:g}: "
                  f"F1 {r['f1']:.3f} (loose {r['f1_loose']:.3f}) {r['seconds']:.1f} s/shape",
                  flush=True)
        print(f"{study}: {time.perf_counter() - start:.0f} s, wrote {paths['csv']}", flush=True)
    print("wrote", write_summary(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
