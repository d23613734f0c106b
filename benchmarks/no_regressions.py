"""Issue 18's no-regression checks on a stored 2D benchmark: global axes first, few extra planes.

For every letter whose ground truth is a single axis holding at least 90% of the clean letter
(its mirror support at `symlib.tolerance.default_eps`), is that axis ranked first at every
noise level? And for every letter, does a method list more planes at 5% noise than clean plus
two? Reads the rows of ``symlib bench 2d`` (``results/benchmark_2d_store.csv``); runs no
detector.

Run:  python benchmarks/no_regressions.py results/benchmark_2d_store.csv
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from symlib import bench_cases
from symlib.bench_runner import Store, row_from_store
from symlib.support import mirror_support
from symlib.tolerance import default_eps

LEVELS = (0.0, 0.01, 0.03, 0.05)
GLOBAL_SUPPORT = 0.9


def single_global_axis_letters():
    """Names of the benchmark's letters whose ground truth is one axis holding >= 90% of them."""
    names = []
    for case in bench_cases.benchmark_cases(2, (0.0,)):
        if len(case.planes) == 1:
            normal, offset = case.planes[0][:2], case.planes[0][2]
            support = mirror_support(case.clean, normal, offset, default_eps(case.clean))
            if support.mean() >= GLOBAL_SUPPORT:
                names.append(case.name)
    return names


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path, help="a 2D benchmark store (benchmark_2d_store.csv)")
    args = parser.parse_args()
    if not args.store.is_file():
        parser.error(f"store: no such file {args.store}")
    rows = {(r["method"], r["shape"], r["noise"]): r
            for r in map(row_from_store, Store(args.store).rows.values())}
    single = single_global_axis_letters()
    print(f"{len(single)} letters whose ground truth is one axis holding >= "
          f"{GLOBAL_SUPPORT:.0%} of the clean letter")
    for method in sorted({key[0] for key in rows}):
        first, missed = Counter(), []
        for name in single:
            for level in LEVELS:
                row = rows.get((method, name, level))
                if row is None:
                    continue
                flags = row["ranked"]["strict"]["flags"]
                if len(flags) and flags[0] == "tp":
                    first[level] += 1
                else:
                    missed.append(f"{name} at {level:g}")
        more = [name for (m, name, level) in rows if m == method and level == 0.0
                and (m, name, 0.05) in rows
                and rows[m, name, 0.05]["n_pred"] > rows[m, name, 0.0]["n_pred"] + 2]
        cells = ", ".join(f"{level:g}: {first[level]}/{len(single)}" for level in LEVELS)
        print(f"{method}: the axis first at {cells}; letters with more planes at 5% than clean "
              f"+ 2: {len(more)}")
        if missed:
            more_missed = f"; and {len(missed) - 8} more" if len(missed) > 8 else ""
            print(f"  not first: {'; '.join(missed[:8])}{more_missed}")


if __name__ == "__main__":
    main()
