"""Speed of `symlib.detect`, and the fast Langevin engine against the exact one.

Prints, measured in one run on the same inputs (a 2D glyph 'A', 2000 points, and the 3D
library table, 5000 points, at the detector's defaults: 50,000 pairs, 200 particles):

* cold time of `detect` (the first call of the process for that dimension, so it includes JAX
  compilation) and warm time (the median of ``--repeats`` further calls, with their min and
  max: single runs on a 2-core VM vary by 20-30%), with the split into votes / Langevin /
  extraction (medians) from ``params["timings"]``;
* Langevin steps per second of the fast engine at the defaults, and that rate scaled to 1,000
  steps at the paper's scale (50,000 pairs, 200 particles; the paper reports 29.3 s per 1K steps
  on an RTX 2080, appendix runtime table). The scaling is linear in steps: the fast engine's cost
  per step depends on the neighbour lists, which shrink as the annealing lowers sigma, so this is
  an estimate, not a 1,000-step run;
* the fast engine against the exact one (every particle against every vote) on a short run of
  ``--engine-steps`` steps (the exact engine is slow at 50,000 votes): time per Langevin step of
  each, measured warm on the same inputs and steps in 3 interleaved rounds (medians: this VM
  has bursts of a few seconds at half speed), their ratio, and the largest difference
  between the particles the two engines return (normalized units; both see the same noise, the
  fast engine only drops votes of weight < e^-16); these 6 steps also carry the run's setup (the
  votes' k-d tree and the start blocks, about 30 ms in 3D);
* with ``--full-exact``, the exact engine over the whole default schedule too (about 75 s per
  dimension at the defaults; its time includes its compilation, a few seconds): the Langevin time
  of the whole run, exact against fast, and whether the two detections return the same top-5
  planes (strict protocol). The whole-run ratio is the fairer one: it spreads the setup over
  the whole schedule;
* scikit-learn's `MeanShift` (bandwidth the kernel size, every vote a seed, one job) on the
  first 10,000 of the detection's own votes, timed in the same run, and the warm detection's
  time as a share of it: a yardstick that moves with the machine, since these VMs differ in
  speed by 2x from one session to the next;
* the issue's targets (2D <= 1 s warm, 3D <= 5 s warm, fast >= 50x exact), met or missed.

This is a benchmark, not a test: the CPU (or GPU) and its load set the numbers, so compare
ratios within one run. ``--quick`` uses small inputs (a smoke test of the script, not a
measurement).

Run:  python benchmarks/bench_detect.py [--quick] [--full-exact] [--out results/bench_detect.txt]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import jax
import numpy as np

import symlib
from symlib.library import load_shape
from symlib.metrics import precision_recall_f1
from symlib.shapes import glyph_points

PAPER_SECONDS_PER_1K = 29.3
TARGETS = {"2D warm (s)": 1.0, "3D warm (s)": 5.0, "fast / exact per step": 50.0}


def _timed(points, **kw):
    start = time.perf_counter()
    det = symlib.detect(points, seed=0, **kw)
    return time.perf_counter() - start, det


def _inputs(quick, shape3d):
    n2, n3 = (500, 1000) if quick else (2000, 5000)
    glyph = glyph_points("A", "DejaVu Sans", n=n2, seed=0)
    mesh = load_shape(shape3d, n=n3, seed=0).points
    return {"2D": (f"glyph 'A' (DejaVu Sans), {n2} points", glyph),
            "3D": (f"library '{shape3d}', {n3} points", mesh)}


def _top_planes(det, n=5):
    return np.array([[*s.normal, s.offset] for s in det.symmetries[:n]]).reshape(
        -1, det.points.shape[1] + 1)


def run(quick=False, shape3d="table", engine_steps=6, full_exact=False, repeats=5):
    """Run the measurements; return the report as a list of lines."""
    settings = ({"n_pairs": 5000, "n_particles": 50} if quick else {})
    pairs = settings.get("n_pairs", 50_000)
    particles = settings.get("n_particles", 200)
    lines = [
        "symlib.detect speed" + (" (--quick: small inputs, not a measurement)" if quick else ""),
        f"machine: {platform.machine()}, {os.cpu_count()} CPU cores, JAX {jax.__version__} "
        f"backend {jax.default_backend()} ({jax.devices()[0].device_kind}); load average at "
        f"start {', '.join(f'{v:.1f}' for v in os.getloadavg())}",
        f"detect settings: n_pairs={pairs}, n_particles={particles}, other settings the "
        "defaults (n_steps: the per-dimension schedule)",
        "",
    ]
    out = {}
    for dim, (label, points) in _inputs(quick, shape3d).items():
        cold, _ = _timed(points, **settings)
        # warm: the median of `repeats` runs (single runs on a shared 2-core VM vary by 20-30%)
        runs = sorted((_timed(points, **settings) for _ in range(repeats)), key=lambda r: r[0])
        warm, det = runs[len(runs) // 2]
        warm_det = det
        t = dict(det.params["timings"])
        t["langevin"] = float(np.median([r[1].params["timings"]["langevin"] for r in runs]))
        t["extract"] = float(np.median([r[1].params["timings"]["extract"] for r in runs]))
        steps = det.params["n_steps"]
        rate = steps / t["langevin"]
        from sklearn.cluster import MeanShift

        start = time.perf_counter()
        MeanShift(bandwidth=det.params["kernel_size"], n_jobs=1).fit(det.votes[:10_000])
        shift = time.perf_counter() - start
        out[dim] = warm
        lines += [
            f"{dim}: {label}",
            f"  cold detect (first {dim} call, includes JIT): {cold:8.2f} s",
            f"  warm detect, median of {repeats}:                {warm:8.2f} s  (min "
            f"{runs[0][0]:.2f}, max {runs[-1][0]:.2f}; medians: votes {t['votes']:.2f}, "
            f"langevin {t['langevin']:.2f}, extract {t['extract']:.2f}); "
            f"{len(det.symmetries)} symmetries",
            f"  scikit-learn MeanShift on 10,000 of its votes: {shift:8.2f} s; warm detect is "
            f"{warm / shift:.2f} of it",
            f"  fast engine: {steps} steps, {rate:8.1f} steps/s; engine stats "
            f"pairs/step={det.params['engine_stats'].get('pairs_per_step', 0):.0f}, "
            f"redone segments={det.params['engine_stats'].get('redone_segments')}",
            f"  at {pairs} pairs x {particles} particles: {1000 / rate:8.1f} s per 1K steps "
            f"(linear estimate; paper, RTX 2080, 50K pairs x 200 particles: "
            f"{PAPER_SECONDS_PER_1K} s)",
        ]
        # the two engines in 3 interleaved rounds, the median of each and of the rounds' ratios:
        # this VM has bursts of a few seconds at half speed, which one pair of runs can straddle
        per_step = {"fast": [], "exact": []}
        result = {}
        for engine in ("fast", "exact"):
            _timed(points, engine=engine, n_steps=engine_steps, **settings)  # compile
        for _ in range(3):
            for engine in ("fast", "exact"):
                _, det = _timed(points, engine=engine, n_steps=engine_steps, **settings)
                per_step[engine].append(det.params["timings"]["langevin"] / det.params["n_steps"])
                result[engine] = np.asarray(det.particles, np.float64)
        diff = float(np.max(np.abs(result["fast"] - result["exact"])))
        ratio = float(np.median(np.divide(per_step["exact"], per_step["fast"])))
        per_step = {engine: float(np.median(v)) for engine, v in per_step.items()}
        out.setdefault("ratio", []).append(ratio)
        if full_exact:
            _, exact_det = _timed(points, engine="exact", **settings)
            whole = exact_det.params["timings"]["langevin"] / t["langevin"]
            shared = precision_recall_f1(_top_planes(warm_det), _top_planes(exact_det), "strict")
            out.setdefault("whole", []).append(whole)
            lines.append(
                f"  whole schedule ({steps} steps): exact langevin "
                f"{exact_det.params['timings']['langevin']:.1f} s (incl. compile), fast "
                f"{t['langevin']:.2f} s, fast is {whole:6.1f}x faster; top-5 planes shared "
                f"{shared['tp']}/{len(_top_planes(exact_det))}; max |particles_fast - "
                f"particles_exact| "
                f"{np.max(np.abs(warm_det.particles - exact_det.particles)):.2e}")
        lines += [
            f"  engines on {engine_steps} steps (warm, medians of 3 interleaved rounds): exact "
            f"{per_step['exact'] * 1e3:9.1f} "
            f"ms/step, fast {per_step['fast'] * 1e3:8.1f} ms/step, fast is {ratio:6.1f}x "
            "faster",
            f"  max |particles_fast - particles_exact| after {engine_steps} steps: {diff:.2e} "
            f"normalized units ({'same within 1e-3' if diff <= 1e-3 else 'DIFFER by > 1e-3'})",
            "",
        ]
    checks = [("2D warm (s)", out["2D"], out["2D"] <= TARGETS["2D warm (s)"]),
              ("3D warm (s)", out["3D"], out["3D"] <= TARGETS["3D warm (s)"]),
              ("fast / exact per step", min(out["ratio"]),
               min(out["ratio"]) >= TARGETS["fast / exact per step"])]
    if "whole" in out:
        checks.append(("fast / exact whole run", min(out["whole"]),
                       min(out["whole"]) >= TARGETS["fast / exact per step"]))
    lines.append("targets (issue):")
    for name, value, ok in checks:
        sign = ">=" if name.startswith("fast") else "<="
        target = TARGETS.get(name, TARGETS["fast / exact per step"])
        lines.append(f"  {name:24s} {value:8.2f}  target {sign} {target:g}: "
                     f"{'met' if ok else 'MISSED'}")
    return lines


def main(argv=None):
    """Command line; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small inputs (a smoke test)")
    parser.add_argument("--out", default=None, help="also write the report to this file")
    parser.add_argument("--shape", default="table", help="3D library shape (default table)")
    parser.add_argument("--engine-steps", type=int, default=6,
                        help="steps of the fast-against-exact comparison (default 6)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="warm detections per dimension; the median is reported (default 5)")
    parser.add_argument("--full-exact", action="store_true",
                        help="also run the exact engine over the whole schedule (minutes)")
    args = parser.parse_args(argv)
    lines = run(args.quick, args.shape, args.engine_steps, args.full_exact, args.repeats)
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
