"""Running the benchmark's tasks in-process or on Dask, streaming each row to a resumable store.

A task is one (method, shape, noise level): `symlib.bench_scoring.run_case` on one
`symlib.bench_cases.Case`. `run_tasks` runs every task not yet in the store and appends its row
as soon as it finishes, so an interrupted run (a killed process, a lost cluster) resumes where
it stopped: rerun the same command and only the tasks missing from the store run.

Executors
---------
* ``serial``: one after the other in this process (for debugging, and the reference);
* a ``dask.distributed.Client``: one Dask task per benchmark task, on a `LocalCluster` with one
  single-threaded worker process per core by default (`local_client`) or on an existing cluster
  (``--scheduler ADDRESS``). Tasks share nothing mutable: each receives its case and returns its
  row, and each worker process compiles its own JAX programs. Local workers share the persistent
  JAX compilation cache of the parent (``JAX_COMPILATION_CACHE_DIR``, or the cache the command
  line sets up), so only the first worker to need a program compiles it.

Dask is an optional dependency (``pip install -e ".[bench]"``); the serial executor needs none.

The store
---------
A CSV file, one row per finished task: ``task`` (``method/shape/noise``), the columns
`symlib.bench_tables.SHAPE_COLUMNS` and ``scores``, the score dicts that the summaries are built
from (`symlib.bench_scoring.summarize`), as JSON. Floats are written with ``repr``, so a row read
back is the row that was computed, and a resumed run summarizes exactly as an uninterrupted one.
A task that raises inside the method is a row like any other, with its error in ``error``; a task
that fails outside it (a lost worker) is reported and left out of the store, so the next run
retries it. The rows come back in task order, whatever order they finished in: two runs of the
same tasks, serial or on any number of workers, give the same rows, ``seconds`` aside.

One run writes a store at a time: `run_tasks` (and `open_store` when it discards a store) holds
an exclusive lock on ``<store>.lock`` (`writer_lock`), and a second run on the same store raises
`RuntimeError` instead of appending the same tasks twice. The lock is the operating system's
(``flock``, or ``msvcrt.locking`` on Windows), so a killed run releases it and the next run
resumes.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from symlib.bench_scoring import Progress, get_method, run_case
from symlib.bench_tables import SHAPE_COLUMNS

#: The store's columns: the task id, the shape table's columns and the scores as JSON.
STORE_COLUMNS = ("task", *SHAPE_COLUMNS, "scores")
_SCORE_KEYS = ("strict", "loose", "strict_all", "ranked")


def task_id(method, case, tag=None):
    """The id of one task: ``"<method>/<shape>/<noise>"`` (the noise as ``repr`` of a float).

    A `tag` (an ablation's swept value, ``"k=0.1"``) is put in front: ``"<tag>/<method>/..."``.
    """
    base = f"{method}/{case.name}/{float(case.noise)!r}"
    return base if tag is None else f"{tag}/{base}"


def _plain(value):
    """`value` with NumPy scalars and arrays turned into Python numbers, strings and lists."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _ranked_arrays(ranked):
    """A `ranked_matches` dict read from JSON, its ``scores`` and ``flags`` as arrays again."""
    return {key: {"scores": np.asarray(r["scores"], dtype=float),
                  "flags": np.asarray(r["flags"], dtype=str), "n_gt": int(r["n_gt"])}
            for key, r in ranked.items()}


def run_task(method, case, seed=0, kwargs=None, tag=None):
    """Run one task; return its store row (a dict of `STORE_COLUMNS`, plain Python values).

    A top-level function of plain arguments, so a Dask worker can run it.
    """
    row = run_case(method, case, seed, kwargs)
    out = {"task": task_id(method, case, tag)}
    out.update({key: _plain(row[key]) for key in SHAPE_COLUMNS})
    out["scores"] = json.dumps(_plain({key: row[key] for key in _SCORE_KEYS}))
    return out


def row_from_store(stored):
    """A `run_case`-style row (what `summarize` takes) from a store row."""
    row = dict(stored)
    scores = json.loads(row.pop("scores"))
    scores["ranked"] = _ranked_arrays(scores["ranked"])
    row.update(scores)
    return row


class Store:
    """The rows of finished tasks, in a CSV file that grows one line per task.

    Parameters
    ----------
    path : path
        The CSV file (created with its header if it does not exist).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.reload()

    def reload(self):
        """Read the rows on disk again (another run may have appended since this one opened)."""
        self.rows = {}
        if self.path.exists() and self.path.stat().st_size:
            self._drop_partial_line()
            with open(self.path, newline="") as f:
                for row in csv.DictReader(f):
                    self.rows[row["task"]] = self._parse(row)
        else:
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(STORE_COLUMNS)

    def _drop_partial_line(self):
        """Cut a last line that a killed run left unfinished (a row is written with its newline)."""
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):
            with open(self.path, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

    @staticmethod
    def _parse(row):
        ints = ("n_gt", "n_dont_care", "n_pred", "tp_strict", "tp_loose")
        floats = ("noise", "f1", "f1_loose", "f1_all", "association", "compression", "seconds")
        out = dict(row)
        out.update({key: int(row[key]) for key in ints})
        out.update({key: float(row[key]) for key in floats})
        return out

    def append(self, row):
        """Write one finished task's row and flush it to disk."""
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow([repr(v) if isinstance(v, float) else v
                                    for v in (row[key] for key in STORE_COLUMNS)])
            f.flush()
            os.fsync(f.fileno())
        self.rows[row["task"]] = self._parse({k: str(v) if isinstance(v, float) else v
                                              for k, v in row.items()})


def _lock_path(path):
    path = Path(path)
    return path.with_name(path.name + ".lock")


@contextmanager
def writer_lock(path):
    """Hold the exclusive lock of the store at `path` while the body writes it.

    The lock is on ``<store>.lock``, taken without waiting. The file is left in place (removing
    it would let a run that opened the old file and one that made a new file both hold "the"
    lock); it holds the process id of the last run that took it.

    Raises
    ------
    RuntimeError
        When another run holds the lock: two runs appending to one store would run every task
        twice and store it twice.
    """
    lock = _lock_path(path)
    lock.parent.mkdir(parents=True, exist_ok=True)
    f = open(lock, "a+")
    try:
        try:
            _take(f)
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "unknown"
            raise RuntimeError(f"store: another run (process {holder}) is writing {path}; wait "
                               "for it to finish or stop it, then rerun to resume") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        yield
    finally:
        f.close()  # closing the file releases the lock


def _take(f):
    """Lock the open file `f` exclusively, or raise `OSError` at once if it is held."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        f.seek(0)
        msvcrt.locking(f.fileno(), msvcrt.LK_NBLCK, 1)
    else:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


def open_store(path, settings, restart=False):
    """The `Store` at `path` for a run with `settings`, checked against the run that made it.

    The settings (a JSON-able dict) are kept in a file beside the store (``.json`` for ``.csv``).
    Resuming a store made with other settings would mix two runs' rows, so it raises
    `ValueError` unless `restart`, which discards the store first.
    """
    path = Path(path)
    meta = path.with_suffix(".json")
    settings = json.loads(json.dumps(_plain(settings)))
    if restart:
        with writer_lock(path):  # never discard a store that a running run writes
            path.unlink(missing_ok=True)
            meta.unlink(missing_ok=True)
    if path.exists() and meta.exists():
        earlier = json.loads(meta.read_text())
        if earlier != settings:
            raise ValueError(f"{path}: made by a run with other settings ({earlier}); pass "
                             "--restart (restart=True) to discard it, or another --out")
    elif path.exists():
        path.unlink()  # a store without its settings cannot be trusted
    path.parent.mkdir(parents=True, exist_ok=True)
    meta.write_text(json.dumps(settings, indent=1, sort_keys=True))
    return Store(path)


def local_client(workers=None):
    """A Dask client on a new `LocalCluster` of `workers` single-threaded processes.

    One process per core by default; the workers get this process's JAX compilation cache and
    platform settings. Prints the dashboard address.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError("the Dask executor needs dask.distributed: pip install -e \".[bench]\""
                          ", or run with --serial") from None
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    env = {key: os.environ[key] for key in ("JAX_COMPILATION_CACHE_DIR", "JAX_PLATFORMS",
                                            "MPLBACKEND") if key in os.environ}
    jax = sys.modules.get("jax")
    if "JAX_COMPILATION_CACHE_DIR" not in env and jax is not None:
        cache = jax.config.jax_compilation_cache_dir
        if cache:
            env["JAX_COMPILATION_CACHE_DIR"] = str(cache)
            env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = str(
                jax.config.jax_persistent_cache_min_compile_time_secs)
    # one thread per worker, and one for XLA and BLAS inside it: a worker per core, not every
    # worker's thread pools on every core; no memory spilling (a task holds a few MB)
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               XLA_FLAGS=" ".join(filter(None, [os.environ.get("XLA_FLAGS", ""),
                                                "--xla_cpu_multi_thread_eigen=false",
                                                "intra_op_parallelism_threads=1"])))
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           memory_limit=0, env=env, dashboard_address=":0")
    client = Client(cluster)
    print(f"dask: {workers} local workers, dashboard {cluster.dashboard_link}", file=sys.stderr)
    return client


def connect(address, timeout=20):
    """A Dask client on an existing cluster's scheduler at `address` (e.g. ``tcp://host:8786``).

    Raises
    ------
    ValueError
        When no scheduler answers at `address` within `timeout` seconds.
    """
    from distributed import Client

    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"scheduler: no Dask scheduler answered at {address!r} within "
                         f"{timeout} s ({type(exc).__name__})") from None
    print(f"dask: scheduler {address}, dashboard {client.dashboard_link}", file=sys.stderr)
    return client


def run_tasks(cases, methods, store, seed=0, kwargs=None, client=None, progress=True,
              label="bench", tag=None):
    """Run every (method, case) task missing from `store`; return all rows in task order.

    Parameters
    ----------
    cases : list of symlib.bench_cases.Case
    methods : sequence of str
    store : Store
        Finished tasks are skipped; each task run is appended as it finishes.
    seed : int
    kwargs : dict, optional
        ``{method: {keyword: value}}``.
    client : dask.distributed.Client, optional
        Run the tasks on its cluster; None runs them here, one after the other.
    progress : bool
    label : str
    tag : str, optional
        Put in front of every task id (`task_id`), so that the tasks of an ablation's values
        share one store.

    Returns
    -------
    list of dict
        `run_case`-style rows (`row_from_store`), method-major in the order of `cases`. The
        tasks run case by case (every method on the first case, then on the next), so the
        store of an interrupted run holds every method's rows for the same cases.

    Raises
    ------
    RuntimeError
        When some tasks failed outside their method (they are reported on stderr and stay out
        of the store, so a rerun retries them), or when another run is writing `store`
        (`writer_lock`).
    """
    for method in methods:
        get_method(method)  # fail before running anything
    tasks = [(method, case) for method in methods for case in cases]
    ids = [task_id(m, c, tag) for m, c in tasks]
    if len(set(ids)) != len(ids):
        raise ValueError("cases: two cases share a shape name and a noise level")
    with writer_lock(store.path):
        store.reload()  # what a run that held the lock before this one stored
        lost = _run_todo(tasks, ids, cases, store, seed, kwargs, client, progress, label, tag)
    if lost:
        raise RuntimeError(f"{len(lost)} tasks failed and were not stored (rerun to retry): "
                           + "; ".join(lost[:3]))
    return [row_from_store(store.rows[i]) for i in ids]


def _run_todo(tasks, ids, cases, store, seed, kwargs, client, progress, label, tag):
    # run case by case, every method on each, so that a partial store covers all methods
    todo = sorted(((i, m, c) for i, (m, c) in enumerate(tasks) if ids[i] not in store.rows),
                  key=lambda t: (t[0] % len(cases), t[0]))
    bar = Progress(len(todo), label, enabled=progress and bool(todo))
    run = _run_serial if client is None else _run_dask
    return run(todo, store, seed, kwargs, bar, client, tag)


def _run_serial(todo, store, seed, kwargs, bar, client, tag):
    for _, method, case in todo:
        row = run_task(method, case, seed, (kwargs or {}).get(method), tag)
        store.append(row)
        bar.step(row["task"], failed=bool(row["error"]))
    return []


def _run_dask(todo, store, seed, kwargs, bar, client, tag):
    from distributed import as_completed

    futures = {client.submit(run_task, method, case, seed, (kwargs or {}).get(method), tag,
                             key=f"bench-{task_id(method, case, tag)}-{seed}", pure=False): i
               for i, method, case in todo}
    lost = []
    for future in as_completed(futures):
        try:
            row = future.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker or an unpicklable result
            lost.append(f"{futures[future]}: {type(exc).__name__}: {exc}")
            bar.step(f"task {futures[future]} lost", failed=True)
            continue
        store.append(row)
        bar.step(row["task"], failed=bool(row["error"]))
    return lost
