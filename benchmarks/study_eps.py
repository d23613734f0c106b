"""How tight should verification be? Detections at changed support tolerances, all methods alike.

Every detector in symlib verifies its candidates on the shape at one tolerance,
`symlib.tolerance.default_eps`: the largest of a floor, a few point spacings and a few noise
estimates. This study reruns the methods with that tolerance changed, one variant at a time
(``--variants``, comma-separated; each is ``default`` or ``/``-joined ``key=value`` settings:
``scale=0.7`` multiplies the whole default; ``floor``, ``spacings`` and ``noises`` replace the
factors of `default_eps`). It prints, pooled over the shapes of a set, strict F1 at each
method's threshold, AP and the best F1 over its score (`symlib.metrics`), and for the 2D letter
pairs how many of their axes are among the first four planes. Within a variant every method
verifies at the same tolerance, so their supports stay comparable.

Sets (``--set``):

* ``tuning2d``: DejaVu Sans, the letters AHMOTUVWXY and four letter pairs of
  `symlib.composites`, noise 0, 1 and 3% (where the 2D defaults were tuned);
* ``letters2d``: all 26 letters of the tuning font, DejaVu Sans, noise 0, 1, 3 and 5% (the
  letters without a symmetry too, and the noise levels the tuning2d set leaves out);
* ``heldout2d``: all 26 letters of DejaVu Serif and STIXGeneral, noise 0, 1, 3 and 5% (never
  tuned on);
* ``library3d``: the 3D library and its composites, noise 0, 1 and 3% (the 3D defaults were
  tuned there);
* ``generated3d``: the first ``--limit`` (default 40) generated assemblies, noise 0, 1 and 3%
  (held out).

Run:  python benchmarks/study_eps.py --set tuning2d --variants default,scale=0.7,floor=0.014 \
          [--methods langevin,mitra,mitra_dbscan] [--out FILE]
"""

from __future__ import annotations

import argparse
import string

from symlib import bench_cases
from symlib.bench_scoring import pool_by_noise, predict, score_detection
from symlib.library import list_shapes
from symlib.metrics import match_planes
from symlib.shapes import normalize
from symlib.tolerance import default_eps


def cases_of(which, limit=40):
    """The benchmark cases of a set (see the module docstring)."""
    if which == "tuning2d":
        letters = [f"letter/{c}/DejaVu Sans" for c in "AHMOTUVWXY"]
        pairs = [n for n in list_shapes(2, composites=True)
                 if n.startswith("composite/letters")][:4]
        return bench_cases.benchmark_cases(2, (0.0, 0.01, 0.03), shapes=letters + pairs)
    if which == "letters2d":
        shapes = [f"letter/{c}/DejaVu Sans" for c in string.ascii_uppercase]
        return bench_cases.benchmark_cases(2, (0.0, 0.01, 0.03, 0.05), shapes=shapes)
    if which == "heldout2d":
        shapes = [f"letter/{c}/{font}" for font in ("DejaVu Serif", "STIXGeneral")
                  for c in string.ascii_uppercase]
        return bench_cases.benchmark_cases(2, (0.0, 0.01, 0.03, 0.05), shapes=shapes)
    if which == "library3d":
        return bench_cases.benchmark_cases(3, (0.0, 0.01, 0.03))
    return bench_cases.benchmark_cases(3, (0.0, 0.01, 0.03), dataset="generated", limit=limit)


def parse_variant(text):
    """``"floor=0.014/scale=0.9"`` -> ``{"floor": 0.014, "scale": 0.9}``; ``default`` -> {}."""
    if text == "default":
        return {}
    settings = dict(item.split("=") for item in text.split("/"))
    unknown = set(settings) - {"scale", "floor", "spacings", "noises"}
    if unknown:
        raise ValueError(f"--variants: unknown settings {sorted(unknown)} in {text!r}")
    return {key: float(value) for key, value in settings.items()}


def tolerance(points, variant):
    """The support tolerance of a variant for `points` (normalized as `symlib.detect` does)."""
    factors = {key: value for key, value in variant.items() if key != "scale"}
    return variant.get("scale", 1.0) * default_eps(normalize(points)[0], **factors)


def run(cases, method, variant):
    """Scores of `method` on every case at a variant's tolerance (see the module docstring)."""
    rows = []
    for case in cases:
        eps = tolerance(case.points, variant)
        pred, confidences, _, error = predict(method, case, kwargs={"eps": eps})
        if error:
            print(f"{method} on {case.name} at {case.noise:g}: {error}", flush=True)
        scores = score_detection(pred, case, confidences)
        top4 = None
        if case.name.startswith("composite/letters"):
            top4 = (len(match_planes(pred[:4], case.planes, "strict")), len(case.planes))
        rows.append({"noise": case.noise, "strict": scores["strict"],
                     "ranked": scores["ranked"]["strict"], "top4": top4})
    return rows


def main(argv=None):
    """Run the study and print (and with ``--out`` write) its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="tuning2d", choices=(
        "tuning2d", "letters2d", "heldout2d", "library3d", "generated3d"))
    parser.add_argument("--variants", default="default,scale=0.7,floor=0.014")
    parser.add_argument("--methods", default="langevin,mitra")
    parser.add_argument("--limit", type=int, default=40)
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    cases = cases_of(args.set, args.limit)
    lines = [f"# Verification tolerance, {args.set} set", "",
             f"`python benchmarks/study_eps.py --set {args.set} --variants {args.variants} "
             f"--methods {args.methods}`", "",
             "| method | variant | noise | F1 | AP | best F1 | pairs' axes in top 4 |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    print("\n".join(lines), flush=True)
    for method in args.methods.split(","):
        for name in args.variants.split(","):
            rows = run(cases, method, parse_variant(name))
            for noise, pooled, ranked, rs in pool_by_noise(rows):
                pairs = [r["top4"] for r in rs if r["top4"] is not None]
                top4 = (f"{sum(a == b for a, b in pairs)} of {len(pairs)} pairs, "
                        f"{sum(a for a, _ in pairs)} axes" if pairs else "")
                line = (f"| {method} | {name} | {noise:g} | {pooled['f1']:.3f} | "
                        f"{ranked['ap']:.3f} | {ranked['best_f1']:.3f} | {top4} |")
                lines.append(line)
                print(line, flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
