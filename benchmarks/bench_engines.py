"""Do the fast and exact Langevin engines detect the same symmetries? (issue: detection, speed)

For every letter of the chosen fonts (2000 points, noise 0), run `symlib.detect` twice with the
same seed, ``engine="exact"`` (every particle against every vote) and ``engine="fast"`` (the
culled field of `symlib.langevin`), and compare their top-5 planes: the same planes when each of
the fast engine's top 5 matches a distinct one of the exact engine's top 5 within the strict
protocol of `symlib.metrics` (5 degrees, 0.05 normalized units) and both list as many. Prints the
share of letters with the same top 5 (target: at least 95%), the share with the same top 5 in the
same order, the largest particle difference between the engines, and the Langevin time of each
engine summed over the letters (their ratio is the speed-up on these inputs).

The exact engine costs p x n pair evaluations per step, so the default size is reduced
(``--pairs 10000 --particles 100``); the detector's other settings are its defaults.

Run:  python benchmarks/bench_engines.py [--fonts "DejaVu Sans,DejaVu Serif"] [--pairs 10000]
      [--particles 100] [--out results/bench_engines.txt]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import symlib
from symlib.letters import LETTERS
from symlib.metrics import match_planes, normalized_planes
from symlib.shapes import glyph_points


def _top(det, n=5):
    planes = normalized_planes(det.symmetries, det.normalization)
    return np.asarray(planes)[:n].reshape(-1, det.points.shape[1] + 1)


def compare(points, seed=0, **kw):
    """Detect with both engines; return (same set, same order, max particle diff, seconds)."""
    out = {}
    for engine in ("exact", "fast"):
        det = symlib.detect(points, engine=engine, seed=seed, **kw)
        out[engine] = det
    a, b = _top(out["fast"]), _top(out["exact"])
    pairs = match_planes(a, b, "strict") if len(a) and len(b) else []
    same_set = len(a) == len(b) and len(pairs) == len(a)
    same_order = same_set and all(i == j for i, j in pairs)
    diff = float(np.max(np.abs(out["fast"].particles - out["exact"].particles)))
    secs = {e: out[e].params["timings"]["langevin"] for e in out}
    return same_set, same_order, diff, secs


def main(argv=None):
    """Command line; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fonts", default="DejaVu Sans")
    parser.add_argument("--pairs", type=int, default=10_000)
    parser.add_argument("--particles", type=int, default=100)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    fonts = [f.strip() for f in args.fonts.split(",") if f.strip()]
    kw = {"n_pairs": args.pairs, "n_particles": args.particles}
    symlib.detect(glyph_points("A", fonts[0], n=2000, seed=0), engine="exact", **kw)  # compile
    symlib.detect(glyph_points("A", fonts[0], n=2000, seed=0), engine="fast", **kw)
    rows, start = [], time.perf_counter()
    for font in fonts:
        for letter in LETTERS:
            same_set, same_order, diff, secs = compare(glyph_points(letter, font, n=2000, seed=0),
                                                       **kw)
            rows.append((font, letter, same_set, same_order, diff, secs))
            print(f"{font:16s} {letter}  same top-5: {same_set!s:5s}  same order: "
                  f"{same_order!s:5s}  max particle diff {diff:.1e}  exact "
                  f"{secs['exact']:6.2f} s  fast {secs['fast']:5.2f} s", flush=True)
    n = len(rows)
    n_set = sum(r[2] for r in rows)
    n_order = sum(r[3] for r in rows)
    t_exact = sum(r[5]["exact"] for r in rows)
    t_fast = sum(r[5]["fast"] for r in rows)
    lines = [
        "fast against exact engine, top-5 planes (strict protocol), noise 0, 2000 points",
        f"settings: n_pairs={args.pairs}, n_particles={args.particles}, other settings the "
        f"detector's defaults; fonts: {', '.join(fonts)}; load average at end "
        f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}",
        f"letters with the same top 5:           {n_set}/{n} = {n_set / n:.1%} (target >= 95%)",
        f"letters with the same top 5, in order: {n_order}/{n} = {n_order / n:.1%}",
        f"largest particle difference: {max(r[4] for r in rows):.2e} normalized units",
        f"Langevin seconds summed: exact {t_exact:.1f}, fast {t_fast:.1f}, ratio "
        f"{t_exact / t_fast:.1f}x; wall {time.perf_counter() - start:.0f} s",
    ]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
