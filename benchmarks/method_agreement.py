"""Where do two detectors differ? The cases where they find as many true and false planes.

Langevin and Mitra's baselines verify their candidates with the same verification
(`symlib.support.verify_planes`), so they differ only in the candidates they hand it. For each
noise level this counts the cases of a stored benchmark on which two methods return the same
number of true and of false planes (strict protocol, significant ground truth), and sums the
differences: where they agree on nearly every case, the shared verification decides and the
candidates do not. Reads the rows of ``symlib bench`` (``results/benchmark_2d_store.csv``);
runs no detector.

Run:  python benchmarks/method_agreement.py results/benchmark_2d_store.csv \
          [--methods langevin,mitra] [--only "/DejaVu Serif" --only /STIXGeneral]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from symlib.bench_runner import Store, row_from_store


def counts(row):
    """(true, false) planes of a stored row: its strict scores (a don't-care match is neither)."""
    return int(row["strict"]["tp"]), int(row["strict"]["fp"])


def agreement(rows, first, second, only=()):
    """Per noise level: (cases, cases with the same counts, sum of true and of false differences).

    `rows` are `row_from_store` rows; `only` keeps the shapes whose name ends with one of the
    suffixes. Differences are `first` minus `second`.
    """
    by_case = {}
    for row in rows:
        if only and not any(row["shape"].endswith(s) for s in only):
            continue
        by_case.setdefault((row["shape"], row["noise"]), {})[row["method"]] = counts(row)
    out = {}
    for (_, noise), found in sorted(by_case.items(), key=lambda item: item[0][1]):
        if first not in found or second not in found:
            continue
        n, same, true, false = out.get(noise, (0, 0, 0, 0))
        (ta, fa), (tb, fb) = found[first], found[second]
        out[noise] = (n + 1, same + ((ta, fa) == (tb, fb)), true + ta - tb, false + fa - fb)
    return out


def main(argv=None):
    """Print the agreement table of a store."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path, help="a benchmark store (benchmark_2d_store.csv)")
    parser.add_argument("--methods", default="langevin,mitra", help="two methods, comma-separated")
    parser.add_argument("--only", action="append", default=[],
                        help="keep shapes whose name ends with this (repeatable)")
    args = parser.parse_args(argv)
    if not args.store.is_file():
        parser.error(f"store: no such file {args.store}")
    methods = args.methods.split(",")
    if len(methods) != 2:
        parser.error("--methods: expected two methods, comma-separated")
    rows = [row_from_store(r) for r in Store(args.store).rows.values()]
    table = agreement(rows, *methods, only=tuple(args.only))
    print(f"{methods[0]} against {methods[1]}: cases with the same numbers of true and false "
          f"planes (strict), and the sums of {methods[0]}'s minus {methods[1]}'s")
    print("| noise | cases | same | true planes | false planes |")
    print("| --- | --- | --- | --- | --- |")
    for noise, (n, same, true, false) in table.items():
        print(f"| {noise:g} | {n} | {same} | {true:+d} | {false:+d} |")


if __name__ == "__main__":
    main()
