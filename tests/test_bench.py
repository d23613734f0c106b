import argparse
import csv

import numpy as np
import pytest

from symlib import bench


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
                                  str(tmp_path), "--no-progress"]))
    assert matplotlib.get_backend() == svg_pyplot
    assert code == 0
    rows = _check_summary(tmp_path / "benchmark_2d.csv", ["mitra"], bench.QUICK_NOISE, 2)
    # Mitra finds the clean A's axis at least: some true positive at noise 0.
    assert float(rows[0]["recall_loose"]) > 0
    md = (tmp_path / "benchmark_2d.md").read_text()
    assert "pooled" in md and "mean" in md and "| mitra | 0 |" in md
    assert (tmp_path / "benchmark_2d.png").stat().st_size > 1000
    _, shapes = _read(tmp_path / "benchmark_2d_shapes.csv")
    assert len(shapes) == 2 * len(bench.QUICK_NOISE)
    assert "F1" in capsys.readouterr().out


def test_quick_2d_with_langevin(tmp_path):
    pytest.importorskip("symlib.detect")
    summary, paths = bench.run_benchmark("2d", ["langevin"], noise=[0.0], quick=True, limit=1,
                                         out=tmp_path, progress=False)
    assert len(summary) == 1 and summary[0]["n_shapes"] == 1 and summary[0]["n_errors"] == 0
    # the quick settings must let the detector find the clean A's axis (they once gave F1 0)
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
    cases = bench.benchmark_cases("2d", noise=[0.0, 0.01], shapes=["letter/H/DejaVu Sans"],
                                  n_points=300)
    assert [(c.name, c.noise) for c in cases] == [("letter/H/DejaVu Sans", 0.0),
                                                  ("letter/H/DejaVu Sans", 0.01)]
    assert cases[0].points.shape == (300, 2)
    # A letter without a reflection axis has an empty ground truth, not an error.
    (s_case,) = bench.benchmark_cases("2d", noise=[0.0], shapes=["letter/S/DejaVu Sans"],
                                      n_points=300)
    assert s_case.planes.shape == (0, 3)
    summary, paths = bench.run_benchmark("3d", ["mitra"], noise=[0.0], shapes=["box"],
                                         n_points=800, out=tmp_path, progress=False,
                                         kwargs={"mitra": {"n_pairs": 2000}},
                                         notes=["Reduced run: the box only."])
    assert summary[0]["n_shapes"] == 1
    assert "Reduced run: the box only." in paths["md"].read_text()
    with pytest.raises(ValueError, match="shapes"):
        bench.benchmark_cases("2d", shapes=[])


def test_cases_are_deterministic_and_normalized():
    a = bench.benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=3)
    b = bench.benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=3)
    c = bench.benchmark_cases("3d", noise=[0.03], quick=True, limit=1, seed=4)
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
    case = bench.benchmark_cases("3d", noise=[0.0], quick=True, limit=1)[0]
    scores = bench.score_detection(case.planes, case)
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
        bench.shape_names("2d", limit=0)
    with pytest.raises(ValueError, match="ablation"):
        bench.run_ablation("depth")
    assert not any(tmp_path.iterdir())
