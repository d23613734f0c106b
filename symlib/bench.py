"""The benchmark harness behind ``symlib bench`` (paper Sections 4.5-4.6, 5.1, appendix A).

``symlib bench 2d|3d`` runs each method of `symlib.bench_scoring.METHODS` on every shape of a
dataset at every noise level and writes, into ``results/`` by default:

* ``benchmark_<dim>.csv`` -- one row per (method, noise): the columns
  `symlib.bench_tables.SUMMARY_COLUMNS`;
* ``benchmark_<dim>_shapes.csv`` -- one row per (method, noise, shape), for inspection, with the
  predictions' confidences and strict flags in ``predictions`` (``"0.91:tp;0.4:fp;0.2:ign"``);
* ``benchmark_<dim>.md`` -- a markdown table with the protocol written out;
* ``benchmark_<dim>.png`` -- F1 against noise, one line per method.

``<dim>`` is ``2d`` or ``3d`` for the default set of a dimension and ``2d_composites``,
``3d_library`` or ``3d_generated`` for the others (``--set``). The datasets, noise and ground
truth are described in `symlib.bench_cases`, the scores in `symlib.bench_scoring`.

Each (method, shape, noise) is a task (`symlib.bench_runner`): by default the command line runs
them on a Dask `LocalCluster` with one worker process per core (``--workers N``), or on an
existing cluster (``--scheduler ADDRESS``), or in-process (``--serial``, and the default of
`run_benchmark` from Python). Rows stream into ``benchmark_<dim>_store.csv`` as tasks finish;
rerunning an interrupted command runs only the tasks missing there.

``--quick`` runs ``QUICK_SHAPES`` (the first two shapes of a ``--set`` that lacks them) at
``QUICK_NOISE`` with `QUICK_KWARGS` (few votes) and fewer points (``QUICK_POINTS``; those three
in `symlib.bench_cases`): a smoke test of the whole path in seconds, not a measurement.

Ablations (`run_ablation`, ``--ablation``) write ``ablation_<name>_<dim>d.csv`` and ``.png``:
Langevin steps, k and kernel size (`symlib.detect` keyword arguments ``n_steps``, ``k``,
``kernel_size``; paper Tables A1-A2, 3D), mean-shift against DBSCAN extraction (``mitra`` against
``mitra_dbscan``, Table A3, 2D), and sparse views (4, 6, 8 back-projected depth maps,
`symlib.shapes.sparse_view_points`, 3D), on the paper's sets (the 3D ``library``, the 2D
``letters``) unless ``--set`` says otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from symlib.bench_cases import (
    DATASETS,
    benchmark_cases,
    check_noise,
    parse_dataset,
    parse_dim,
    parse_list,
    sparse_view_cases,
)
from symlib.bench_runner import connect, local_client, open_store, run_tasks
from symlib.bench_scoring import METHODS, get_method, summarize
from symlib.bench_tables import (
    SHAPE_COLUMNS,
    SUMMARY_COLUMNS,
    plot_f1,
    protocol_notes,
    write_csv,
    write_markdown,
)
from symlib.validation import check_choice, check_count

QUICK_KWARGS = {
    # The "exact" field engine compiles in seconds on a CPU, while the "fast" one's compilation
    # would dominate a run this small. 2000 votes are too sparse for the 2D default kernel
    # (0.025), so the quick run uses the 3D default kernel size, 0.08.
    "langevin": {"n_pairs": 2000, "n_particles": 32, "n_steps": 100, "engine": "exact",
                 "kernel_size": 0.08},
    "mitra": {"n_pairs": 3000},
    "mitra_dbscan": {"n_pairs": 3000},
}

ABLATIONS = {
    # name: (dimension, detect keyword or None, values, default methods)
    "steps": (3, "n_steps", (1000, 5000, 10000, 50000), ("langevin",)),
    "k": (3, "k", (0.3, 0.5, 0.8, 1.0), ("langevin",)),
    "kernel": (3, "kernel_size", (0.2, 0.1, 0.08, 0.05), ("langevin",)),
    "extraction": (2, None, None, ("mitra", "mitra_dbscan")),
    "views": (3, None, (4, 6, 8), ("langevin",)),
}
QUICK_ABLATION_VALUES = {"steps": (20, 60), "views": (4,)}


def _method_kwargs(methods, quick, kwargs):
    """``{method: {keyword: value}}``: `QUICK_KWARGS` in quick mode, updated by `kwargs`."""
    merged = {m: dict(QUICK_KWARGS.get(m, {})) if quick else {} for m in methods}
    for method, extra in (kwargs or {}).items():
        merged.setdefault(method, {}).update(extra)
    return merged


def _output_paths(out, stem, suffixes):
    """``{key: out / (stem + suffix)}``, creating the folder `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return {key: out / f"{stem}{suffix}" for key, suffix in suffixes.items()}


def run_benchmark(dim, methods=("mitra",), noise=None, quick=False, out="results", limit=None,
                  seed=0, kwargs=None, progress=True, shapes=None, n_points=None, notes=(),
                  dataset=None, client=None, restart=False):
    """Run the benchmark and write its CSV, markdown and PNG files (see the module docstring).

    Every (method, shape, noise) task streams its row into the store
    ``<out>/benchmark_<dim>_store.csv`` as it finishes (`symlib.bench_runner`); tasks already
    in the store are not run again, so an interrupted run resumes. The store's settings
    (methods' keywords, seed, points, quick) are kept beside it in ``_store.json``; a run with
    other settings refuses to resume unless `restart`.

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    methods : sequence of str
        Keys of `METHODS`.
    noise : sequence of float, optional
        Normalized units; default `symlib.bench_cases.NOISE_LEVELS` (``QUICK_NOISE`` with
        `quick`).
    quick : bool
        The `symlib.bench_cases.QUICK_SHAPES` subset with `QUICK_KWARGS`.
    out : path
        Output folder (created).
    limit : int, optional
        First `limit` shapes only.
    seed : int
        Seeds the noise and the methods.
    kwargs : dict, optional
        ``{method: {keyword: value}}``; updates `QUICK_KWARGS` in quick mode.
    progress : bool
    shapes : sequence of str, optional
        Run these shapes instead of the dataset (a documented subset,
        `symlib.bench_cases.benchmark_cases`).
    n_points : int, optional
        Samples per shape (default `symlib.bench_cases.N_POINTS`, ``QUICK_POINTS`` with `quick`, of
        `symlib.bench_cases`).
    notes : sequence of str
        Extra lines for the markdown, before the protocol (e.g. the subset that was run).
    dataset : str, optional
        One of ``DATASETS[dim]`` (default the first); the file stem gains ``_<dataset>`` for the
        others.
    client : dask.distributed.Client, optional
        Run the tasks on this Dask cluster (`symlib.bench_runner.local_client`); None runs them
        in this process.
    restart : bool
        Discard the store of an earlier run and start afresh.

    Returns
    -------
    summary : list of dict
        Rows with the `symlib.bench_tables.SUMMARY_COLUMNS`.
    paths : dict
        ``{"csv", "shapes_csv", "md", "png", "store"}`` -> Path.
    """
    dim = parse_dim(dim)
    methods = parse_list(methods, "methods")
    if noise is not None:
        noise = check_noise(noise)
    for method in methods:
        get_method(method)
    merged = _method_kwargs(methods, quick, kwargs)
    dataset = parse_dataset(dim, dataset)
    cases = benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset)
    stem = f"benchmark_{dim}d" + ("" if dataset == DATASETS[dim][0] else f"_{dataset}")
    paths = _output_paths(out, stem, {"csv": ".csv", "shapes_csv": "_shapes.csv", "md": ".md",
                                      "png": ".png", "store": STORE_SUFFIX})
    settings = {"methods": {m: merged.get(m, {}) for m in methods}, "seed": int(seed),
                "quick": bool(quick), "n_points": n_points, "dataset": dataset}
    store = open_store(paths["store"], settings, restart)
    shape_rows = run_tasks(cases, methods, store, seed, merged, client, progress,
                           label=f"bench {dim}d")
    summary = summarize(shape_rows)
    write_csv(paths["csv"], summary, SUMMARY_COLUMNS)
    write_csv(paths["shapes_csv"], shape_rows, SHAPE_COLUMNS)
    used = {m: merged[m] for m in methods if merged.get(m)}
    write_markdown(paths["md"], summary, f"{dim}D benchmark",
                   [*notes, *protocol_notes(dim, quick, used, seed, dataset)])
    plot_f1(paths["png"], summary, "noise", "noise (normalized units)", f"{dim}D benchmark")
    return summary, paths


def _sweep_rows(name, dim, methods, values, noise, quick, limit, seed, base, progress, shapes,
                n_points, dataset, store, client):
    """Summary rows, with a ``value`` column, of a swept ablation (every one but extraction)."""
    keyword = ABLATIONS[name][1]
    if noise is None:
        noise = (0.0,)
    plain = (None if name == "views"
             else benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset))
    rows = []
    for value in parse_list(values, "values", float if name != "views" else int):
        if name == "views":
            cases = sparse_view_cases(int(value), quick, limit, seed, dataset)
            per = base
        else:
            cast = int(value) if keyword == "n_steps" else float(value)
            per = {m: {**base[m], keyword: cast} for m in methods}
            cases = plain
        shape_rows = run_tasks(cases, methods, store, seed, per, client, progress,
                               label=f"ablation {name}={value:g}", tag=f"{name}={value!r}")
        for row in summarize(shape_rows):
            rows.append({"value": value, **row})
    return rows


_SWEEP_LABELS = {"steps": "Langevin steps", "k": "k", "kernel": "kernel size (normalized units)",
                 "views": "views"}


#: The end of a task store's file name (``<stem>_store.csv``, `symlib.bench_runner.Store`).
STORE_SUFFIX = "_store.csv"


def ablation_tables(folder):
    """The ablation tables ``ablation_<name>_<dim>d.csv`` in `folder`, sorted.

    The task stores that `run_ablation` keeps beside them (``..._store.csv``) are left out.

    Returns
    -------
    list of Path
    """
    return sorted(p for p in Path(folder).glob("ablation_*.csv")
                  if not p.name.endswith(STORE_SUFFIX))


def run_ablation(name, dim=None, methods=None, values=None, noise=None, quick=False,
                 out="results", limit=None, seed=0, kwargs=None, progress=True, shapes=None,
                 n_points=None, stem=None, dataset=None, client=None, restart=False):
    """Run one ablation and write ``ablation_<name>_<dim>d.csv`` and ``.png``.

    Its tasks (method, shape, noise, swept value) run and are stored as the benchmark's are
    (`run_benchmark`): in ``<stem>_store.csv``, resumed when rerun, on `client` when given.

    Parameters
    ----------
    name : {"steps", "k", "kernel", "extraction", "views"}
        See `ABLATIONS`: a `symlib.detect` keyword swept over values (``steps``: n_steps,
        ``k``, ``kernel``: kernel_size), methods compared over noise (``extraction``), or the
        number of sparse views (``views``).
    dim : {2, 3, "2d", "3d"}, optional
        Default: the ablation's (3D, except ``extraction`` in 2D as in Table A3).
    methods : sequence of str, optional
        Default: the ablation's (``langevin``; ``mitra, mitra_dbscan`` for extraction).
    values : sequence, optional
        The swept values; default the paper's (`QUICK_ABLATION_VALUES` in quick mode).
    noise : sequence of float, optional
        Noise levels (default 0 for the sweeps, the benchmark's for ``extraction``).
    quick, out, limit, seed, kwargs, progress, shapes, n_points
        As in `run_benchmark` (``shapes`` and ``n_points`` are not used by ``views``, which
        renders the 3D library itself).
    stem : str, optional
        File name stem (default ``ablation_<name>_<dim>d``).
    dataset : str, optional
        One of ``DATASETS[dim]``; default the paper's sets, ``library`` in 3D and ``letters`` in
        2D.
    client, restart
        As in `run_benchmark`.

    Returns
    -------
    rows : list of dict
        Summary rows with an extra ``value`` column.
    paths : dict
        ``{"csv", "png", "store"}`` -> Path.
    """
    check_choice(name, "ablation", ABLATIONS)
    default_dim, _, default_values, default_methods = ABLATIONS[name]
    dim = default_dim if dim is None else parse_dim(dim)
    if name == "views" and dim != 3:
        raise ValueError("dim: the views ablation is 3D only")
    methods = list(default_methods) if methods is None else parse_list(methods, "methods")
    for method in methods:
        get_method(method)
    if values is None:
        values = QUICK_ABLATION_VALUES.get(name, default_values) if quick else default_values
    base = _method_kwargs(methods, quick, kwargs)
    dataset = parse_dataset(dim, dataset or {2: "letters", 3: "library"}[dim])
    stem = f"ablation_{name}_{dim}d" if stem is None else stem
    paths = _output_paths(out, stem, {"csv": ".csv", "png": ".png", "store": STORE_SUFFIX})
    settings = {"ablation": name, "methods": {m: base.get(m, {}) for m in methods},
                "seed": int(seed), "quick": bool(quick), "n_points": n_points,
                "dataset": dataset}
    store = open_store(paths["store"], settings, restart)
    if name == "extraction":
        cases = benchmark_cases(dim, noise, quick, limit, seed, n_points, shapes, dataset)
        shape_rows = run_tasks(cases, methods, store, seed, base, client, progress,
                               label="ablation extraction")
        rows = [{"value": row["method"], **row} for row in summarize(shape_rows)]
        plotted, x_key, x_label = rows, "noise", "noise (normalized units)"
    else:
        rows = _sweep_rows(name, dim, methods, values, noise, quick, limit, seed, base, progress,
                           shapes, n_points, dataset, store, client)
        # One line per (method, noise) against the swept value.
        plotted = [{**r, "method": f"{r['method']} noise={r['noise']:g}"} for r in rows]
        x_key, x_label = "value", _SWEEP_LABELS[name]
    write_csv(paths["csv"], rows, ("value",) + SUMMARY_COLUMNS)
    plot_f1(paths["png"], plotted, x_key, x_label, f"ablation: {name} ({dim}D)")
    return rows, paths


# --------------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------------


def add_bench_parser(subparsers):
    """Add the ``bench`` subcommand to an argparse subparsers object; returns its parser.

    The parser's default ``func`` is `run_bench`.
    """
    parser = subparsers.add_parser(
        "bench", help="run the 2D or 3D benchmark and write tables into results/",
        description="Run methods on the 2D letters or the 3D shape library at several noise "
                    "levels; write benchmark_<dim>.csv/.md/.png (or ablation_<name>.csv/.png).")
    parser.add_argument("dim", nargs="?", default=None,
                        help="2d or 3d (optional with --ablation, which has its own default)")
    parser.add_argument("--quick", action="store_true",
                        help="a fixed small subset (2 shapes x 2 noise levels, few votes)")
    parser.add_argument("--out", default="results", help="output folder (default results/)")
    parser.add_argument("--methods", default=None,
                        help=f"comma-separated, from {','.join(METHODS)} "
                             "(default langevin,mitra; the ablation's for --ablation)")
    parser.add_argument("--noise", default=None,
                        help="comma-separated noise levels in normalized units "
                             "(default 0,0.01,0.03,0.05 in 2D; 0,0.01,0.03 in 3D)")
    parser.add_argument("--limit", type=int, default=None, help="first N shapes only")
    parser.add_argument("--set", dest="dataset", default=None,
                        help="the shape set: letters (default) or composites in 2D; all "
                             "(library + composites, default), library or generated in 3D")
    parser.add_argument("--shapes", default=None,
                        help="comma-separated shape names instead of the dataset's "
                             "(e.g. 'letter/A/DejaVu Sans,letter/H/DejaVu Sans' or 'box,table')")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise and the methods")
    parser.add_argument("--ablation", default=None, choices=sorted(ABLATIONS),
                        help="run an ablation instead of the benchmark")
    parser.add_argument("--values", default=None, help="comma-separated ablation values")
    parser.add_argument("--n-pairs", type=int, default=None,
                        help="number of vote pairs for every method")
    parser.add_argument("--no-progress", action="store_true", help="no progress line")
    run = parser.add_argument_group(
        "where the tasks run (each method x shape x noise is a task; see symlib.bench_runner)")
    where = run.add_mutually_exclusive_group()
    where.add_argument("--serial", action="store_true",
                       help="run the tasks in this process, one after the other")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on an existing Dask cluster (e.g. tcp://host:8786)")
    run.add_argument("--workers", type=int, default=None,
                     help="local Dask workers (default: one per core)")
    run.add_argument("--restart", action="store_true",
                     help="discard the finished tasks of an earlier run (its _store.csv)")
    parser.set_defaults(func=run_bench)
    return parser


def _client(args):
    """The Dask client the arguments ask for: None with --serial, else a cluster's."""
    if getattr(args, "serial", False):
        return None
    if getattr(args, "scheduler", None):
        return connect(args.scheduler)
    workers = getattr(args, "workers", None)
    return local_client(None if workers is None else check_count(workers, "workers"))


def run_bench(args):
    """Run ``symlib bench`` from parsed arguments (`add_bench_parser`); return the exit code.

    Raises
    ------
    ValueError
        For an unknown dimension, method, ablation or a malformed list.
    """
    noise = parse_list(args.noise, "noise", float)
    kwargs = None
    methods = parse_list(args.methods, "methods")
    if args.n_pairs is not None:
        n_pairs = check_count(args.n_pairs, "n_pairs")
        kwargs = {m: {"n_pairs": n_pairs} for m in (methods or METHODS)}
    progress = not args.no_progress
    if args.ablation is None:
        if args.dim is None:
            raise ValueError("dim: expected '2d' or '3d'")
        parse_dim(args.dim)
    else:
        check_choice(args.ablation, "ablation", ABLATIONS)
    # every argument checked before a cluster is started for it
    for method in methods or ():
        get_method(method)
    if noise is not None:
        check_noise(noise)
    client = _client(args)
    dataset, restart = getattr(args, "dataset", None), getattr(args, "restart", False)
    try:
        if args.ablation is not None:
            rows, paths = run_ablation(args.ablation, args.dim, methods, args.values, noise,
                                       args.quick, args.out, args.limit, args.seed, kwargs,
                                       progress, shapes=args.shapes, dataset=dataset,
                                       client=client, restart=restart)
        else:
            rows, paths = run_benchmark(args.dim, methods or ("langevin", "mitra"), noise,
                                        args.quick, args.out, args.limit, args.seed, kwargs,
                                        progress, shapes=args.shapes, dataset=dataset,
                                        client=client, restart=restart)
    finally:
        if client is not None:
            client.close()
    for row in rows:
        value = f" {row['value']}" if "value" in row else ""
        print(f"{row['method']}{value} noise={row['noise']:g}: F1 {row['f1']:.3f} "
              f"(loose {row['f1_loose']:.3f}, mean {row['f1_mean']:.3f}; AP {row['ap']:.3f}, "
              f"best F1 {row['best_f1']:.3f}) n={row['n_shapes']}")
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def main(argv=None):
    """``python -m symlib.bench ...``: the same as ``symlib bench ...``."""
    parser = argparse.ArgumentParser(prog="symlib")
    sub = parser.add_subparsers(dest="command")
    add_bench_parser(sub)
    args = parser.parse_args(["bench", *(sys.argv[1:] if argv is None else argv)])
    try:
        return run_bench(args)
    except ValueError as exc:
        parser.error(str(exc))


if __name__ == "__main__":
    sys.exit(main())
