"""A reduced run of the accuracy benchmark (`symlib.bench.run_benchmark`), small enough for 2 CPUs.

The full benchmark (`symlib bench 2d|3d`: 26 letters x 10 fonts x 4 noise levels, and the 3D
library x 3 noise levels, 50,000 votes and 200 particles) takes hours on a CPU. This driver runs
a documented subset and writes the usual files (``benchmark_<dim>.csv``, ``_shapes.csv``, ``.md``,
``.png``) into ``--out``, then prepends the subset and settings to the markdown:

* 2D: the letters of the first font(s) of `symlib.shapes.FONTS` ("DejaVu Sans"), every
  ``--letter-step``-th letter (1: all 26), 2000 points, noise 0, 0.01, 0.03, 0.05;
* 3D: the shapes ``--shapes-3d`` (default the 3D library and its composites,
  `symlib.library.list_shapes(3, composites=True)`), ``--points-3d`` points, noise 0, 0.01,
  0.03;
* ``langevin`` at ``--pairs`` votes, ``--particles`` particles and ``--steps`` Langevin steps
  (defaults: the detector's, 50,000 / 200 / its schedule; fast engine); ``mitra`` and
  ``mitra_dbscan`` at ``--pairs`` votes and their other defaults;
* ``--fonts N``: the letters of the first N fonts of `symlib.shapes.FONTS` (default 1), or
  ``--font-names A,B``: those fonts.

Run:  python benchmarks/run_reduced.py 2d --out results
      python benchmarks/run_reduced.py 3d --out results
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from symlib import bench, bench_cases
from symlib.letters import LETTERS
from symlib.shapes import FONTS


def main(argv=None):
    """Run the reduced 2D or 3D benchmark; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dim", choices=("2d", "3d"))
    parser.add_argument("--out", default="results")
    parser.add_argument("--methods", default="langevin,mitra,mitra_dbscan")
    parser.add_argument("--pairs", type=int, default=50_000)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--steps", type=int, default=None,
                        help="Langevin steps (default: the detector's schedule)")
    parser.add_argument("--fonts", type=int, default=1, help="the first N fonts of FONTS")
    parser.add_argument("--font-names", default=None,
                        help="comma-separated fonts of FONTS instead of the first --fonts")
    parser.add_argument("--letter-step", type=int, default=1)
    parser.add_argument("--letters", default=None,
                        help="these letters (e.g. BDFH) instead of every --letter-step-th")
    parser.add_argument("--points-3d", type=int, default=bench_cases.N_POINTS[3])
    parser.add_argument("--shapes-3d", default=None,
                        help="comma-separated 3D shapes (default the library and composites)")
    args = parser.parse_args(argv)

    methods = args.methods.split(",")
    kwargs = {m: {"n_pairs": args.pairs} for m in methods}
    if "langevin" in kwargs:
        kwargs["langevin"].update(n_particles=args.particles, engine="fast")
        if args.steps is not None:
            kwargs["langevin"]["n_steps"] = args.steps
    start = time.perf_counter()
    if args.dim == "2d":
        letters = args.letters or LETTERS[:: args.letter_step]
        fonts = FONTS[: args.fonts]
        if args.font_names:
            fonts = tuple(args.font_names.split(","))
            unknown = sorted(set(fonts) - set(FONTS))
            if unknown:
                parser.error(f"--font-names: not in FONTS: {', '.join(unknown)}")
        names = [f"letter/{c}/{font}" for font in fonts for c in letters]
        subset = (f"{len(letters)} letters ({''.join(letters)}) of the font"
                  f"{'s' if len(fonts) > 1 else ''} {', '.join(map(repr, fonts))}, "
                  f"{bench_cases.N_POINTS[2]} points, noise {bench_cases.NOISE_LEVELS[2]}")
        n_points = bench_cases.N_POINTS[2]
    else:
        from symlib.library import list_shapes

        every = list_shapes(3, composites=True)
        names = args.shapes_3d.split(",") if args.shapes_3d else every
        missing = sorted(set(every) - set(names))
        subset = (f"{len(names)} 3D library and composite shapes ({', '.join(names)}"
                  + (f"; not run: {', '.join(missing)}" if missing else "")
                  + f"), {args.points_3d} points, noise {bench_cases.NOISE_LEVELS[3]}")
        n_points = args.points_3d

    header = [
        f"**Reduced run** (`python benchmarks/run_reduced.py {' '.join(argv or sys.argv[1:])}`), "
        f"not the full benchmark: {subset}.",
        f"Settings: langevin n_pairs={args.pairs}, n_particles={args.particles}, "
        f"n_steps={args.steps or 'the default schedule'}, engine=fast (paper: 50,000 pairs, 200 "
        "particles); mitra and "
        f"mitra_dbscan n_pairs={args.pairs}, their other settings the defaults.",
    ]
    summary, paths = bench.run_benchmark(args.dim, methods=methods, out=args.out, kwargs=kwargs,
                                         shapes=names, n_points=n_points, notes=header)
    minutes = (time.perf_counter() - start) / 60
    md = Path(paths["md"])
    md.write_text(md.read_text(encoding="utf-8")
                  + f"\nWall time of the whole run: {minutes:.1f} min on a shared 2-core CPU.\n",
                  encoding="utf-8")
    print(md.read_text(encoding="utf-8"))


if __name__ == "__main__":
    main()
