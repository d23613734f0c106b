"""Score a subset of a benchmark store: held-out fonts, one font, some shapes.

`symlib bench` writes every (method, shape, noise) task's row into a store
(``results/benchmark_<dim>_store.csv``) and its summary table from all of them. The 2D defaults
were tuned on DejaVu Sans, so the full table is not a held-out result; this script scores the
rows whose shape name does (``--only``) or does not (``--exclude``) contain a string, with the
same pooled, ranked and per-shape measures as the benchmark table (`symlib.bench_scoring`), and
prints a markdown table (and writes it with ``--out``). No task is run.

Run:  python benchmarks/summarize_store.py results/benchmark_2d_store.csv --exclude "/DejaVu Sans" \
          --exact-suffix --out results/benchmark_2d_heldout.md

``--only`` may be repeated to keep the shapes that match any of its strings (the two fonts of
the 2D held-out target: ``--only "/DejaVu Serif" --only "/STIXGeneral" --exact-suffix``).
``--shapes-of OTHER_STORE`` keeps the (method, shape) pairs that another store holds: the same
tasks of a committed store beside a partial rerun of them.
``--exact-suffix`` makes the string match the end of the name (``letter/A/DejaVu Sans`` but not
``letter/A/DejaVu Sans:bold``). ``--complete-only`` keeps the shapes that have as many tasks as
the best-covered shape, so a store an interrupted run left behind compares every method on the
same shapes:

      python benchmarks/summarize_store.py results/benchmark_3d_generated_store.csv \
          --complete-only --out partial.md
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from symlib.bench_runner import Store, row_from_store
from symlib.bench_scoring import summarize

COLUMNS = (("f1", "F1 (strict, pooled)"), ("ap", "AP (strict)"), ("best_f1", "best F1 (strict)"),
           ("precision", "P"), ("recall", "R"), ("f1_mean", "F1 (strict, mean)"),
           ("f1_loose", "F1 (loose, pooled)"), ("n_shapes", "shapes"))


def select(rows, only=None, exclude=None, exact_suffix=False):
    """The store rows whose shape name matches one of ``only`` and does not match ``exclude``.

    ``only`` is a string or a list of strings (any of them matches), or None for every row.
    """
    def hit(name, text):
        return name.endswith(text) if exact_suffix else text in name
    only = [only] if isinstance(only, str) else only
    return [row for row in rows
            if (not only or any(hit(row["shape"], text) for text in only))
            and (exclude is None or not hit(row["shape"], exclude))]


def table(summary, title):
    """A markdown table of summary rows, sorted by method and noise."""
    lines = [f"# {title}", "", "| method | noise | " + " | ".join(c[1] for c in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    for row in sorted(summary, key=lambda r: (r["method"], r["noise"])):
        cells = [f"{row[key]}" if key == "n_shapes" else f"{row[key]:.3f}" for key, _ in COLUMNS]
        lines.append(f"| {row['method']} | {row['noise']:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    """Parse the arguments, score the selected rows and print (and write) the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path, help="a benchmark_<dim>_store.csv")
    parser.add_argument("--only", action="append",
                        help="keep shapes whose name contains this (repeat: any of them)")
    parser.add_argument("--exclude", help="drop shapes whose name contains this")
    parser.add_argument("--exact-suffix", action="store_true",
                        help="match the end of the shape name instead of any part")
    parser.add_argument("--complete-only", action="store_true",
                        help="only shapes with as many tasks as the best-covered shape")
    parser.add_argument("--shapes-of", type=Path, metavar="STORE",
                        help="only the (method, shape) pairs that this other store holds (the "
                             "same tasks before and after a partial rerun)")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args(argv)
    if not args.store.is_file():
        parser.error(f"store: no such file {args.store}")
    rows = [row_from_store(r) for r in Store(args.store).rows.values()]
    chosen = select(rows, args.only, args.exclude, args.exact_suffix)
    if args.shapes_of is not None:
        if not args.shapes_of.is_file():
            parser.error(f"--shapes-of: no such file {args.shapes_of}")
        other = {(r["method"], r["shape"]) for r in
                 (row_from_store(v) for v in Store(args.shapes_of).rows.values())}
        chosen = [row for row in chosen if (row["method"], row["shape"]) in other]
        what_of = f"the tasks of {args.shapes_of.name}"
    else:
        what_of = ""
    if args.complete_only and chosen:
        count = Counter(row["shape"] for row in chosen)
        full = max(count.values())
        chosen = [row for row in chosen if count[row["shape"]] == full]
    if not chosen:
        parser.error("no rows left after --only/--exclude")
    what = ", ".join(f"{flag} {value!r}" for flag, value in
                     (("only", " or ".join(args.only or [])), ("excluding", args.exclude))
                     if value)
    what = ", ".join(filter(None, [what, what_of]))
    if args.complete_only:
        what = ", ".join(filter(None, [what, f"the {len(set(r['shape'] for r in chosen))} "
                                       "shapes with every task"]))
    text = table(summarize(chosen), f"{args.store.name}: {len(chosen)} of {len(rows)} rows"
                 + (f" ({what}{', name endings' if args.exact_suffix else ''})" if what else ""))
    print(text, end="")
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
