import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from symlib import bench_runner
from symlib.bench import run_benchmark
from symlib.bench_cases import benchmark_cases
from symlib.bench_runner import Store, open_store, row_from_store, run_task, run_tasks
from symlib.bench_scoring import run_case, summarize

SMALL = {"mitra": {"n_pairs": 2000}}


def _cases():
    return benchmark_cases(2, noise=(0.0, 0.03), quick=True)


def _without_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def _assert_same_rows(a_rows, b_rows):
    """Two lists of `run_case`-style rows equal in every field but the seconds."""
    assert len(a_rows) == len(b_rows)
    for a, b in zip(a_rows, b_rows, strict=True):
        assert set(a) == set(b)
        for key in a:
            if key == "seconds":
                continue
            if key == "ranked":
                for protocol in a[key]:
                    np.testing.assert_array_equal(a[key][protocol]["scores"],
                                                  b[key][protocol]["scores"])
                    assert list(a[key][protocol]["flags"]) == list(b[key][protocol]["flags"])
            else:
                assert a[key] == b[key], key


def test_a_stored_row_reads_back_as_the_row_that_was_computed(tmp_path):
    case = _cases()[1]
    direct = run_case("mitra", case, 0, SMALL["mitra"])
    store = Store(tmp_path / "store.csv")
    store.append(run_task("mitra", case, 0, SMALL["mitra"]))
    again = row_from_store(Store(tmp_path / "store.csv").rows[bench_runner.task_id("mitra", case)])
    for key in ("n_gt", "n_pred", "tp_strict", "f1", "f1_all", "association", "compression",
                "predictions", "strict", "loose", "strict_all"):
        assert again[key] == direct[key], key
    for key in ("strict", "loose", "strict_all"):
        np.testing.assert_array_equal(again["ranked"][key]["scores"],
                                      direct["ranked"][key]["scores"])
        assert list(again["ranked"][key]["flags"]) == list(direct["ranked"][key]["flags"])
    # and the summaries built from the two agree to the last bit (seconds aside)
    a, b = summarize([direct]), summarize([again])
    assert _without_seconds(a) == _without_seconds(b)


def test_a_resumed_run_runs_only_the_missing_tasks_and_gives_the_same_rows(tmp_path,
                                                                            monkeypatch):
    cases = _cases()
    full = run_tasks(cases, ["mitra"], Store(tmp_path / "full.csv"), 0, SMALL, progress=False)
    # a run that stopped after two tasks: its store holds their rows only
    partial = Store(tmp_path / "part.csv")
    for case in cases[:2]:
        partial.append(run_task("mitra", case, 0, SMALL["mitra"]))
    ran = []
    monkeypatch.setattr(bench_runner, "run_task",
                        lambda m, c, *a: ran.append(c) or run_task(m, c, *a))
    resumed = run_tasks(cases, ["mitra"], Store(tmp_path / "part.csv"), 0, SMALL,
                        progress=False)
    assert [(c.name, c.noise) for c in ran] == [(c.name, c.noise) for c in cases[2:]]
    _assert_same_rows(resumed, full)
    # every task once in the store
    with open(tmp_path / "part.csv", newline="") as f:
        tasks = [row["task"] for row in csv.DictReader(f)]
    assert sorted(tasks) == sorted(bench_runner.task_id("mitra", c) for c in cases)


def test_an_error_inside_a_method_is_a_stored_row_and_does_not_stop_the_run(tmp_path):
    rows = run_tasks(_cases(), ["mitra"], Store(tmp_path / "s.csv"), 0,
                     {"mitra": {"n_pairs": 2000, "eps": -1.0}}, progress=False)
    assert len(rows) == 4
    assert all(r["error"].startswith("ValueError: eps") and r["n_pred"] == 0 for r in rows)


def test_a_store_of_other_settings_is_not_resumed(tmp_path):
    path = tmp_path / "s.csv"
    open_store(path, {"seed": 0}).append(run_task("mitra", _cases()[0], 0, SMALL["mitra"]))
    with pytest.raises(ValueError, match="other settings"):
        open_store(path, {"seed": 1})
    assert len(open_store(path, {"seed": 0}).rows) == 1
    assert len(open_store(path, {"seed": 1}, restart=True).rows) == 0


def test_run_benchmark_writes_the_store_and_a_rerun_reuses_it(tmp_path, monkeypatch):
    summary, paths = run_benchmark(2, ("mitra",), quick=True, out=tmp_path, progress=False,
                                   kwargs=SMALL)
    assert paths["store"].exists()
    monkeypatch.setattr(bench_runner, "run_task", lambda *a: pytest.fail("ran a finished task"))
    again, _ = run_benchmark(2, ("mitra",), quick=True, out=tmp_path, progress=False,
                             kwargs=SMALL)
    assert _without_seconds(again) == _without_seconds(summary)
    assert [r["seconds"] for r in again] == [r["seconds"] for r in summary]


def test_two_dask_workers_give_the_rows_of_a_serial_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    cases = _cases()
    serial = run_tasks(cases, ["mitra"], Store(tmp_path / "serial.csv"), 0, SMALL,
                       progress=False)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    try:
        with distributed.Client(cluster) as client:
            parallel = run_tasks(cases, ["mitra"], Store(tmp_path / "dask.csv"), 0, SMALL,
                                 client=client, progress=False)
            ran_on = set(client.run(os.getpid).values())
    finally:
        cluster.close()
    assert len(ran_on) == 2 and os.getpid() not in ran_on
    _assert_same_rows(serial, parallel)


def test_killing_the_command_and_rerunning_it_finishes_the_remaining_tasks(tmp_path):
    out = tmp_path / "out"
    store = out / "benchmark_2d_store.csv"
    command = [sys.executable, "-m", "symlib.bench", "2d", "--quick", "--methods", "mitra",
               "--n-pairs", "2000", "--serial", "--no-progress", "--out", str(out)]
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if store.exists() and len(store.read_text().splitlines()) >= 2:  # header + one task
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with open(store, newline="") as f:
        before = [row["task"] for row in csv.DictReader(f)]
    assert 1 <= len(before) < 4
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with open(store, newline="") as f:
        after = [row["task"] for row in csv.DictReader(f)]
    assert after[: len(before)] == before and len(after) == 4 and len(set(after)) == 4


def test_a_row_cut_short_by_a_kill_is_dropped_and_the_store_stays_readable(tmp_path):
    path = tmp_path / "s.csv"
    store = Store(path)
    store.append(run_task("mitra", _cases()[0], 0, SMALL["mitra"]))
    with open(path, "a") as f:
        f.write("mitra/letter/E/DejaVu Sans/0.0,mitra,0.0,letter/E")  # no newline: killed
    again = Store(path)
    assert list(again.rows) == [bench_runner.task_id("mitra", _cases()[0])]
    again.append(run_task("mitra", _cases()[2], 0, SMALL["mitra"]))
    assert len(Store(path).rows) == 2


def test_scheduler_runs_the_command_on_an_existing_cluster(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    from symlib.bench import main

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    try:
        main(["2d", "--quick", "--methods", "mitra", "--n-pairs", "2000", "--no-progress",
              "--scheduler", cluster.scheduler_address, "--out", str(tmp_path)])
        with distributed.Client(cluster) as client:
            executed = client.run(lambda dask_worker: dask_worker.state.executed_count)
    finally:
        cluster.close()
    assert cluster.scheduler_address in capsys.readouterr().err
    with open(tmp_path / "benchmark_2d_store.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 4
    assert sum(executed.values()) == 4  # the 4 tasks ran on the cluster's worker


def test_a_scheduler_that_does_not_answer_is_a_clear_error():
    pytest.importorskip("distributed")
    import socket

    with socket.socket() as s:  # a port with nothing listening once closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ValueError, match="scheduler: no Dask scheduler answered"):
        bench_runner.connect(f"tcp://127.0.0.1:{port}", timeout=2)


_HOLD_LOCK = """
import sys, time
from symlib.bench_runner import writer_lock
with writer_lock(sys.argv[1]):
    print("held", flush=True)
    time.sleep(120)
"""


def test_a_second_run_on_a_store_being_written_is_refused_and_a_killed_run_frees_it(tmp_path):
    path = tmp_path / "s.csv"
    proc = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK, str(path)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(RuntimeError, match=f"another run \\(process {proc.pid}\\)"):
            run_tasks(_cases()[:1], ["mitra"], Store(path), 0, SMALL, progress=False)
        with pytest.raises(RuntimeError, match="another run"):
            open_store(path, {"seed": 0}, restart=True)  # nor may it discard the store
        assert len(Store(path).rows) == 0  # nothing was run or written
    finally:
        proc.send_signal(signal.SIGKILL)  # a killed holder: the OS releases its lock
        proc.wait()
    rows = run_tasks(_cases()[:1], ["mitra"], Store(path), 0, SMALL, progress=False)
    assert len(rows) == 1 and len(Store(path).rows) == 1


def test_a_run_picks_up_rows_another_run_stored_after_this_store_was_opened(tmp_path):
    path = tmp_path / "s.csv"
    cases = _cases()[:2]
    mine = Store(path)
    other = Store(path)
    other.append(run_task("mitra", cases[0], 0, SMALL["mitra"]))
    stored = other.rows[bench_runner.task_id("mitra", cases[0])]
    rows = run_tasks(cases, ["mitra"], mine, 0, SMALL, progress=False)
    assert len(rows) == 2 and len(Store(path).rows) == 2  # the first task did not run twice
    assert mine.rows[bench_runner.task_id("mitra", cases[0])]["seconds"] == stored["seconds"]
