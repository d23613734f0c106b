import argparse
import csv
import math
import sys
import types

import numpy as np
import pytest

from symlib import bench, bench_scoring
from symlib.bench_cases import QUICK_NOISE, Case, benchmark_cases, shape_names
from symlib.bench_scoring import run_case, score_detection, summarize
from symlib.bench_tables import SUMMARY_COLUMNS, protocol_notes, write_csv, write_markdown
from symlib.metrics import ranked_scores
from symlib.symmetry import Detection, Symmetry


def _args(argv):
    parser = argparse.ArgumentParser(prog="symlib")
    sub = parser.add_subparsers(dest="command")
    bench.add_bench_parser(sub)
    return parser.parse_args(["bench", *argv])


def _read(path):
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        return reader.fieldnames, list(reader)


def _check_summary(path, methods, noise, n_shapes):
    columns, rows = _read(path)
    assert columns[:9] == ["method", "noise", "f1", "precision", "recall", "association",
                           "compression", "seconds", "n_shapes"]
    assert {"f1_loose", "precision_loose", "recall_loose", "f1_mean"} <= set(columns)
    assert [(r["method"], float(r["noise"])) for r in rows] == [
        (m, v) for m in methods for v in noise]
    for r in rows:
        for key in ("f1", "precision", "recall", "f1_loose", "f1_mean", "association"):
            assert 0.0 <= float(r[key]) <= 1.0, (key, r)
        assert 0.0 < float(r["compression"]) <= 1.0
        assert float(r["seconds"]) > 0
        assert int(r["n_shapes"]) == n_shapes
        # Loose tolerances contain strict ones, so loose matches are never fewer.
        assert float(r["recall_loose"]) >= float(r["recall"])
    return rows


def test_quick_2d_writes_csv_markdown_and_plot(tmp_path, capsys, svg_pyplot):
    import matplotlib

    code = bench.run_bench(_args(["2d", "--quick", "--methods", "mitra", "--out",
                                  str(tmp_path), "--no-progress", "--serial"]))
    assert matplotlib.get_backend() == svg_pyplot
    assert code == 0
    rows = _check_summary(tmp_path / "benchmark_2d.csv", ["mitra"], QUICK_NOISE, 2)
    # Mitra finds the clean A's axis at least: some true positive at noise 0.
    assert float(rows[0]["recall_loose"]) > 0
    md = (tmp_path / "benchmark_2d.md").read_text()
    assert "pooled" in md and "mean" in md and "| mitra | 0 |" in md
    assert (tmp_path / "benchmark_2d.png").stat().st_size > 1000
    _, shapes = _read(tmp_path / "benchmark_2d_shapes.csv")
    assert len(shapes) == 2 * len(QUICK_NOISE)
    assert "F1" in capsys.readouterr().out


def test_quick_2d_with_langevin(tmp_path):
    pytest.importorskip("symlib.pipeline")
    summary, paths = bench.run_benchmark("2d", ["langevin"], noise=[0.0], quick=True, limit=1,
                                         out=tmp_path, progress=False)
    assert len(summary) == 1 and summary[0]["n_shapes"] == 1 and summary[0]["n_errors"] == 0
    # the quick settings must let the detector find the clean A's axis
    assert summary[0]["f1"] >= 0.5
    assert paths["csv"].exists()


def test_quick_3d_and_an_ablation(tmp_path):
    summary, _ = bench.run_benchmark("3d", ["mitra"], noise=[0.01], quick=True, limit=1,
                                     out=tmp_path, progress=False)
    assert summary[0]["n_shapes"] == 1
    _check_summary(tmp_path / "benchmark_3d.csv", ["mitra"], [0.01], 1)
    rows, paths = bench.run_ablation("extraction", methods=["mitra", "mitra_dbscan"],
                                     noise=[0.0], quick=True, limit=1, out=tmp_path,
                                     progress=False)
    assert [r["value"] for r in rows] == ["mitra", "mitra_dbscan"]
    assert paths["csv"].exists() and paths["png"].exists()


def test_an_explicit_subset_of_shapes_and_notes(tmp_path):
    cases = benchmark_cases("2d", noise=[0.0, 0.01], shapes=["letter/H/DejaVu Sans"],
                                  n_points=300)
    assert [(c.name, c.noise) for c in cases] == [("letter/H/DejaVu Sans", 0.0),
                                                  ("letter/H/DejaVu Sans", 0.01)]
    assert cases[0].points.shape == (300, 2)
    # A letter without a reflection axis has an empty ground truth, not an error.
    (s_case,) = benchmark_cases("2d", noise=[0.0], shapes=["letter/S/DejaVu Sans"],
                                      n_points=300)
    assert s_case.planes.shape == (0, 3)
    summary, paths = bench.run_benchmark("3d", ["mitra"], noise=[0.0], shapes=["box"],
                                         n_points=800, out=tmp_path, progress=False,
                                         kwargs={"mitra": {"n_pairs": 2000}},
                                         notes=["Reduced run: the box only."])
    assert summary[0]["n_shapes"] == 1
    assert "Reduced run: the box only." in paths["md"].read_text()
    with pytest.raises(ValueError, match="shapes"):
        benchmark_cases("2d", shapes=[])


def test_cases_are_deterministic_and_normalized():
    a = benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=3)
    b = benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=3)
    c = benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=4)
    np.testing.assert_array_equal(a[0].points, b[0].points)
    assert not np.allclose(a[0].points, c[0].points)
    clean = a[0].clean
    assert abs(np.abs(clean).max() - 1.0) < 1e-12 and np.abs(clean.mean(axis=0)).max() < 1e-12
    # Noise along normals: the displacement has the requested size, in normalized units.
    rms = np.sqrt(np.mean(np.sum((a[0].points - clean) ** 2, axis=1)))
    assert 0.027 < rms < 0.033
    # Ground truth planes are symmetries of the clean normalized points.
    from symlib.support import mirror_support

    for row in a[0].planes:
        assert mirror_support(clean, row[:3], row[3], 0.05).mean() > 0.1


def test_scoring_a_perfect_prediction():
    case = benchmark_cases("3d", noise=[0.0], quick=True, limit=1)[0]
    scores = score_detection(case.planes, case)
    assert scores["strict"]["f1"] == 1.0 and scores["loose"]["f1"] == 1.0
    assert scores["compression"] < 1.0 and scores["association"] > 0.0


def test_bad_arguments_give_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="methods: unknown method 'nope'"):
        bench.run_bench(_args(["2d", "--quick", "--methods", "nope", "--out", str(tmp_path)]))
    with pytest.raises(ValueError, match="dim: expected '2d' or '3d'"):
        bench.run_bench(_args(["4d", "--quick", "--methods", "mitra", "--out", str(tmp_path)]))
    with pytest.raises(ValueError, match="dim"):
        bench.run_bench(_args(["--quick", "--out", str(tmp_path)]))
    with pytest.raises(ValueError, match="noise"):
        bench.run_bench(_args(["2d", "--quick", "--noise", "0,-1", "--out", str(tmp_path)]))
    with pytest.raises(ValueError, match="limit"):
        shape_names("2d", limit=0)
    with pytest.raises(TypeError, match="limit"):
        shape_names("2d", limit=True)
    with pytest.raises(ValueError, match="ablation"):
        bench.run_ablation("depth")
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------------- ranked and don't care


def _fake_detect(points, *, seed=0):
    """Fixed predictions, listed out of confidence order; the diagonal has no score."""
    def sym(normal, score, strength=0.5):
        return Symmetry(np.asarray(normal, dtype=float), 0.0, 0.5, strength, score=score)

    return Detection((sym((0.0, 1.0), 0.5), sym((1.0, 0.0), 0.9), sym((1.0, 1.0), np.nan, 0.7)),
                     points)


@pytest.fixture
def fake_method(monkeypatch):
    module = types.ModuleType("_symlib_fake_methods")
    module.detect = _fake_detect
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(bench_scoring.METHODS, "fake", f"{module.__name__}:detect")
    return "fake"


def _square_case(shares):
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    points = np.stack([np.cos(t), np.sin(t)], axis=1)
    planes = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return Case("fake/disc", 0.0, points, points, planes, np.asarray(shares, dtype=float))


def test_summary_has_ranked_and_all_planes_columns(fake_method, tmp_path):
    # ground truth x = 0 (share 1) and y = 0 (share 5%: don't care); predictions by confidence:
    # x = 0 (0.9, tp), the diagonal (strength 0.7, fp), y = 0 (0.5, ignored)
    case = _square_case([1.0, 0.05])
    assert list(case.dont_care) == [False, True]
    row = run_case(fake_method, case)
    assert row["predictions"] == "0.9:tp;0.7:fp;0.5:ign"
    assert row["n_gt"] == 2 and row["n_dont_care"] == 1 and row["n_pred"] == 3
    (summary,) = summarize([row])
    assert set(SUMMARY_COLUMNS) <= set(summary)
    # default threshold: tp 1, fp 1, fn 0 with don't care; tp 2, fp 1 with every plane
    assert summary["f1"] == pytest.approx(2 / 3)
    assert summary["f1_all"] == pytest.approx(0.8)
    # ranked: tp then fp -> AP 1, best F1 1 at 0.9; every plane: tp, fp, tp -> AP 5/6
    assert summary["ap"] == pytest.approx(1.0) and summary["ap_loose"] == pytest.approx(1.0)
    assert summary["best_f1"] == pytest.approx(1.0) and summary["best_threshold"] == 0.9
    assert summary["ap_all"] == pytest.approx(5 / 6)
    # F1 at the default threshold is the last point of the sweep
    assert ranked_scores([row["ranked"]["strict"]])["f1"][-1] == pytest.approx(
        summary["f1"])
    # Every plane significant: the don't-care protocol is what lowered F1.
    (plain,) = summarize([run_case(fake_method, _square_case([1.0, 1.0]))])
    assert plain["f1"] == pytest.approx(0.8) and plain["f1_all"] == pytest.approx(0.8)
    # the writers take the new columns
    write_csv(tmp_path / "s.csv", [summary], SUMMARY_COLUMNS)
    columns, rows = _read(tmp_path / "s.csv")
    assert columns == list(SUMMARY_COLUMNS) and float(rows[0]["ap_all"]) == pytest.approx(
        5 / 6, abs=1e-5)
    write_markdown(tmp_path / "s.md", [summary], "t", protocol_notes(2, False, {}, 0))
    md = (tmp_path / "s.md").read_text()
    assert "AP (strict)" in md and "best F1 (strict)" in md and "F1 all planes" in md
    assert "| fake | 0 | 0.667 | 1.000 | 1.000 | 0.800 |" in md


def test_a_fake_run_writes_the_new_columns(fake_method, tmp_path):
    summary, paths = bench.run_benchmark("2d", [fake_method], noise=[0.0],
                                         shapes=["letter/S/DejaVu Sans", "letter/H/DejaVu Sans"],
                                         n_points=300, out=tmp_path, progress=False)
    assert summary[0]["n_shapes"] == 2
    columns, rows = _read(paths["csv"])
    assert {"ap", "best_f1", "best_threshold", "ap_loose", "f1_all", "ap_all"} <= set(columns)
    assert 0.0 <= float(rows[0]["ap"]) <= 1.0
    columns, shapes = _read(paths["shapes_csv"])
    assert {"predictions", "n_dont_care", "f1_all"} <= set(columns)
    # S has no axis: its three predictions are false positives
    assert shapes[0]["predictions"] == "0.9:fp;0.7:fp;0.5:fp"
    assert "AP (strict)" in paths["md"].read_text()


def test_no_counted_ground_truth_gives_nan_ap(fake_method):
    (summary,) = summarize([run_case(fake_method, _square_case([0.01, 0.01]))])
    assert math.isnan(summary["ap"]) and summary["best_f1"] == 1.0
    assert summary["f1"] == 0.0 and summary["f1_all"] == pytest.approx(0.8)


def test_datasets_and_the_set_option(monkeypatch):
    from symlib import library

    assert shape_names("3d", dataset="library") == library.list_shapes(3)
    with pytest.raises(ValueError, match="dataset: expected one of"):
        shape_names("2d", dataset="library")
    assert _args(["2d", "--set", "composites"]).dataset == "composites"
    assert _args(["3d"]).dataset is None
    plain = library.list_shapes

    def without_composites(dim=None, letters=False):
        return plain(dim, letters)

    monkeypatch.setattr(library, "list_shapes", without_composites)
    # a library without composites: the 3D set falls back to the plain shapes
    assert shape_names("3d") == plain(3)
    with pytest.raises(ValueError, match="dataset: symlib.library has no 2D composites"):
        shape_names("2d", dataset="composites")


def test_composites_load_with_shares():
    from symlib import library

    try:
        names = shape_names("2d", dataset="composites")
    except ValueError:
        pytest.skip("symlib.library has no composites yet")
    assert all(name not in library.list_shapes(2) for name in names)
    (case,) = benchmark_cases("2d", noise=[0.0], shapes=names[:1], n_points=300)
    assert case.points.shape == (300, 2) and case.shares.shape == (len(case.planes),)
    assert np.all((case.shares >= 0) & (case.shares <= 1))
    assert set(shape_names("3d", dataset="library")) < set(shape_names("3d"))


def test_the_generated_3d_set_is_a_dataset_of_200_shapes():
    from symlib.bench_cases import shape_names

    names = shape_names(3, dataset="generated")
    assert len(names) == 200 and names[0] == "generated/0" and len(set(names)) == 200
    assert shape_names(3, dataset="generated", limit=3) == names[:3]
    from symlib.library import load_shape

    shape = load_shape("generated/4", n=500)
    assert shape.dim == 3 and len(shape.points) == 500 and shape.planes


@pytest.mark.parametrize("dim", [2, 3])
def test_every_dataset_has_a_protocol_note(dim):
    from symlib.bench_cases import DATASETS

    for dataset in DATASETS[dim]:
        notes = protocol_notes(dim, False, {}, 0, dataset)
        assert notes[0].startswith("Dataset: ") and len(notes[0]) > 40


def test_a_swept_ablation_stores_each_value_and_a_rerun_reuses_them(tmp_path, monkeypatch):
    from symlib import bench_runner

    args = dict(methods=["langevin"], values=[0.5, 1.0], noise=[0.0], quick=True, limit=1,
                out=tmp_path, progress=False)
    rows, paths = bench.run_ablation("k", "2d", **args)
    assert [r["value"] for r in rows] == [0.5, 1.0]
    with open(paths["store"], newline="") as f:
        tasks = [row["task"] for row in csv.DictReader(f)]
    assert len(tasks) == 2 and tasks[0].startswith("k=0.5/langevin/")
    assert tasks[1].startswith("k=1.0/langevin/")
    monkeypatch.setattr(bench_runner, "run_task", lambda *a: pytest.fail("ran a finished task"))
    again, _ = bench.run_ablation("k", "2d", **args)
    assert [r["f1"] for r in again] == [r["f1"] for r in rows]


def test_ablation_tables_are_the_tables_without_their_task_stores(tmp_path):
    from symlib.bench import ablation_tables

    for name in ("ablation_steps_2d.csv", "ablation_steps_2d_store.csv", "ablation_k_3d.csv",
                 "benchmark_2d.csv", "ablation_k_3d_store.json"):
        (tmp_path / name).write_text("x\n")
    assert [p.name for p in ablation_tables(tmp_path)] == ["ablation_k_3d.csv",
                                                          "ablation_steps_2d.csv"]


def test_pool_by_noise_pools_each_level_by_counts_in_noise_order():
    from symlib.metrics import precision_recall_f1, ranked_matches

    truth = np.array([[1.0, 0.0, 0.0]])
    right, wrong = np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.5]])

    def row(noise, pred, confidence):
        return {"noise": noise, "strict": precision_recall_f1(pred, truth, "strict"),
                "ranked": ranked_matches(pred, np.full(len(pred), confidence), truth, "strict")}

    rows = [row(0.03, wrong, 0.5), row(0.0, right, 0.9), row(0.0, wrong, 0.4),
            row(0.03, wrong, 0.5)]
    out = bench_scoring.pool_by_noise(rows)
    assert [noise for noise, *_ in out] == [0.0, 0.03]
    (_, clean, clean_ranked, group), (_, noisy, _, _) = out
    assert len(group) == 2
    # clean: 1 TP, 1 FP, 1 FN summed over the two shapes -> F1 = 2 / (2 + 1 + 1)
    assert clean["f1"] == pytest.approx(0.5)
    assert noisy["f1"] == 0.0
    # ranked over both shapes: the TP first (precision 1 up to recall 1/2), then the FP
    assert clean_ranked["ap"] == pytest.approx(0.5)
