"""Tests of the ``symlib`` command line (`symlib.cli`).

Real detections use tiny settings (the same ones everywhere, so JAX compiles once per process);
at these settings the detector may well find nothing, so the exact values of the output are
checked with a stand-in detector that returns the true planes of a box.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import symlib.pipeline
from symlib import cli
from symlib.shapes import glyph_points, mesh_points, normalize
from symlib.support import mirror_support
from symlib.symmetry import Detection, Symmetry

TINY = ["--pairs", "2000", "--particles", "24", "--steps", "12", "--points", "600"]
ROOT = Path(__file__).resolve().parents[1]
BOX_CENTRE = np.array([3.0, -1.0, 2.0])
BOX_EXTENTS = (2.0, 1.0, 0.5)


@pytest.fixture(autouse=True)
def cache_in_tmp(tmp_path, monkeypatch):
    """Keep the compilation cache out of the home folder; restore JAX's setting afterwards."""
    monkeypatch.setenv(cli.CACHE_ENV, str(tmp_path / "jax-cache"))
    import jax

    before = jax.config.jax_compilation_cache_dir
    yield
    jax.config.update("jax_compilation_cache_dir", before)


@pytest.fixture
def box_path(tmp_path):
    import trimesh

    mesh = trimesh.creation.box(extents=BOX_EXTENTS)
    mesh.apply_translation(BOX_CENTRE)
    path = tmp_path / "box.ply"
    mesh.export(path)
    return path


def _check_record(record, dim):
    assert set(record) >= {"symmetries", "params", "input"}
    for sym in record["symmetries"]:
        assert set(sym) >= {"normal", "offset", "support", "strength", "density", "score",
                            "mass"}
        assert 0.0 <= sym["mass"] <= 1.0
        assert len(sym["normal"]) == dim
        assert np.linalg.norm(sym["normal"]) == pytest.approx(1.0, abs=1e-6)
        assert 0.0 <= sym["support"] <= 1.0
        assert 0.0 <= sym["strength"] <= 1.0
        assert np.isfinite(sym["offset"])
    params = record["params"]
    assert params["dim"] == dim
    assert (params["n_pairs"], params["n_particles"], params["n_steps"]) == (2000, 24, 12)
    assert params["engine"] == "fast" and params["seed"] == 0
    assert record["input"]["n_points"] == 600


def _error_line(capsys, argv):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("symlib: error: ")
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------------------------
# the entry point and the real detector
# --------------------------------------------------------------------------------------------


def test_module_entry_point_writes_json_and_fills_the_cache(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, cli.CACHE_ENV: str(cache), "JAX_PLATFORMS": "cpu"}
    proc = subprocess.run(
        [sys.executable, "-m", "symlib.cli", "detect", "--glyph", "H", *TINY, "--json", "-"],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)  # stdout holds the JSON and nothing else
    _check_record(record, dim=2)
    assert record["input"] == {"source": "glyph", "glyph": "H", "font": "DejaVu Sans",
                               "n_points": 600, "noise": 0.0}
    # The Langevin chunks take seconds to compile, well above the 0.5 s threshold.
    assert any(p.is_file() for p in cache.rglob("*"))


def test_detect_on_a_mesh_file_writes_json_table_and_png(box_path, tmp_path, capsys):
    out, png = tmp_path / "box.json", tmp_path / "box.png"
    argv = ["detect", str(box_path), *TINY, "--json", str(out), "--plot", str(png)]
    assert cli.main(argv) == 0
    stdout = capsys.readouterr().out
    assert stdout.startswith(f"{box_path}: 600 points;")
    assert f"wrote json: {out}" in stdout and f"wrote plot: {png}" in stdout
    _check_record(json.loads(out.read_text()), dim=3)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import jax

    assert jax.config.jax_compilation_cache_dir == os.environ[cli.CACHE_ENV]
    assert jax.config.jax_persistent_cache_min_compile_time_secs == cli.CACHE_MIN_COMPILE_SECS


# --------------------------------------------------------------------------------------------
# output, with a stand-in detector that knows the box's planes
# --------------------------------------------------------------------------------------------


@pytest.fixture
def box_detector(monkeypatch):
    """Replace `symlib.pipeline.detect` with one returning the three mirror planes of the box."""
    calls = []

    def fake_detect(points, **kw):
        calls.append(kw)
        syms = []
        for axis, density in zip(range(3), (2.0, 1.0, float("nan")), strict=True):
            normal = np.eye(3)[axis]
            offset = float(BOX_CENTRE[axis])
            mask = mirror_support(points, normal, offset, eps=0.3)
            syms.append(Symmetry(normal=normal, offset=offset, support=float(mask.mean()),
                                 strength=1.0 - 0.1 * axis, density=density, support_mask=mask,
                                 region_mask=mask))
        return Detection(symmetries=tuple(syms), points=points, params={"dim": 3, **kw},
                         normalization=normalize(points)[1])

    monkeypatch.setattr(symlib.pipeline, "detect", fake_detect)
    return calls


def test_json_planes_are_in_input_coordinates_and_top_limits(box_path, box_detector, capsys):
    argv = ["detect", str(box_path), "--points", "500", "--top", "2", "-k", "0.4",
            "--kernel-size", "0.1", "--engine", "exact", "--seed", "3", "--min-support", "0.2",
            "--json", "-"]
    assert cli.main(argv) == 0
    (kw,) = box_detector
    assert kw == {"kind": "reflection", "kernel_size": 0.1, "k": 0.4, "n_steps": None,
                  "n_particles": 200,
                  "n_pairs": 50_000, "engine": "exact", "seed": 3, "min_support": 0.2}
    out = capsys.readouterr().out
    record = json.loads(out)
    assert [s["normal"] for s in record["symmetries"]] == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    assert [s["offset"] for s in record["symmetries"]] == [3.0, -1.0]
    assert all(s["support"] > 0.9 for s in record["symmetries"])
    assert "rank" not in out  # no table with --json -


def test_table_lists_every_symmetry_and_nan_density_is_null(box_path, box_detector, tmp_path,
                                                             capsys):
    out = tmp_path / "d.json"
    assert cli.main(["detect", str(box_path), "--points", "500", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "; 3 symmetries in " in lines[0]
    assert lines[1].split() == ["rank", "normal", "offset", "score", "support", "strength",
                                "density", "mass"]
    assert lines[2].split()[0] == "1" and "(+1.0000, +0.0000, +0.0000)" in lines[2]
    assert "-1" in lines[3].split() and lines[4].split()[-2] == "nan"
    record = json.loads(out.read_text())  # strict JSON: no NaN literal
    assert record["symmetries"][2]["density"] is None
    assert "NaN" not in out.read_text()


def test_plot_writes_a_png_in_2d(monkeypatch, tmp_path, capsys):
    def fake_detect(points, **kw):
        centre = points.mean(axis=0)
        sym = Symmetry(normal=np.array([1.0, 0.0]), offset=float(centre[0]), support=0.9,
                       strength=0.9, support_mask=np.ones(len(points), bool))
        return Detection(symmetries=(sym,), points=points, params={})

    monkeypatch.setattr(symlib.pipeline, "detect", fake_detect)
    png = tmp_path / "a.png"
    assert cli.main(["detect", "--glyph", "A", "--points", "300", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    import matplotlib.image

    image = matplotlib.image.imread(png)
    assert image.ndim == 3 and image.shape[0] > 100
    assert "1 symmetry in" in capsys.readouterr().out


@pytest.mark.parametrize("found", [0, 2])
def test_plot_of_a_mesh_has_equal_axes_planes_and_says_when_nothing_is_found(
        found, monkeypatch, box_path, tmp_path, capsys):
    def fake_detect(points, **kw):
        centre = points.mean(axis=0)
        syms = tuple(Symmetry(normal=np.eye(3)[i], offset=float(centre[i]), support=0.9,
                              strength=0.9, support_mask=np.ones(len(points), bool))
                     for i in range(found))
        return Detection(symmetries=syms, points=points, params={})

    drawn = []

    def recording_plot(det, ax=None, **kw):
        drawn.append(real_plot(det, ax=ax, **kw))
        return drawn[-1]

    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    import symlib.viz

    real_plot = symlib.viz.plot_detection
    monkeypatch.setattr(symlib.pipeline, "detect", fake_detect)
    monkeypatch.setattr(symlib.viz, "plot_detection", recording_plot)
    png = tmp_path / "box.png"
    assert cli.main(["detect", str(box_path), "--points", "600", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    (ax,) = drawn
    assert ax.get_title() == ("no symmetry found" if found == 0 else "2 symmetries")
    patches = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert len(patches) == found
    # equal axes: the box aspect is the extent of the data on each axis
    extents = np.array([np.ptp(getattr(ax, f"get_{a}lim")()) for a in "xyz"])
    np.testing.assert_allclose(ax.get_box_aspect() / ax.get_box_aspect().max(),
                               extents / extents.max(), rtol=1e-6)
    # ticks: at most one per quarter of the longest side on each axis, so labels do not pile up
    for axis, extent in zip((ax.xaxis, ax.yaxis, ax.zaxis), extents, strict=True):
        ticks = [t for t in axis.get_majorticklocs()
                 if axis.get_view_interval().min() <= t <= axis.get_view_interval().max()]
        assert 1 <= len(ticks) <= max(2, 1 + int(5 * extent / extents.max()))


# --------------------------------------------------------------------------------------------
# input and noise
# --------------------------------------------------------------------------------------------


def _args(argv):
    return cli.build_parser().parse_args(["detect", *argv])


def test_glyph_noise_is_isotropic_in_normalized_units():
    clean, _ = cli.load_input(_args(["--glyph", "A", "--points", "4000"]))
    np.testing.assert_array_equal(clean, glyph_points("A", n=4000, seed=0))
    noisy, info = cli.load_input(_args(["--glyph", "A", "--points", "4000", "--noise", "0.02"]))
    assert info["noise"] == 0.02
    shift = (noisy - clean) / normalize(clean)[1].scale
    assert np.std(shift, axis=0) == pytest.approx([0.02, 0.02], rel=0.05)


def test_mesh_noise_moves_points_along_the_normals(box_path):
    clean, normals = mesh_points(box_path, n=2000, seed=0)
    noisy, info = cli.load_input(_args([str(box_path), "--points", "2000", "--noise", "0.01"]))
    assert info == {"source": "file", "path": str(box_path), "n_points": 2000, "noise": 0.01}
    shift = noisy - clean
    along = np.sum(shift * normals, axis=1)
    np.testing.assert_allclose(shift, along[:, None] * normals, atol=1e-12)
    scale = normalize(clean)[1].scale
    assert np.std(along) / scale == pytest.approx(0.01, rel=0.1)


# --------------------------------------------------------------------------------------------
# errors: exit status 2, one line on stderr
# --------------------------------------------------------------------------------------------


def test_missing_file(tmp_path, capsys):
    line = _error_line(capsys, ["detect", str(tmp_path / "nope.obj")])
    assert "no such file" in line and "nope.obj" in line


def test_unreadable_mesh(tmp_path, capsys):
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nnot a header\n\x00\x01\x02")
    line = _error_line(capsys, ["detect", str(bad)])
    assert line.startswith("symlib: error: INPUT:") and "bad.ply" in line


@pytest.mark.parametrize("argv, expected", [
    (["--glyph", "AB"], "--glyph: expected a single character"),
    (["--glyph", "\u4e00"], "--glyph:"),
    (["--glyph", "A", "--font", "No Such Font"], "--font: unknown font family"),
    ([], "give either INPUT"),
])
def test_unknown_glyph_font_or_no_input(argv, expected, capsys):
    assert expected in _error_line(capsys, ["detect", *argv])


def test_usage_errors_exit_2(capsys):
    for argv in (["detect", "--glyph", "A", "--pairs", "0"], ["detect", "a.obj", "--bogus"],
                 ["frobnicate"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_unwritable_cache_is_skipped(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert cli.enable_compilation_cache(blocker / "cache") is None


def test_cache_dir_defaults_to_home(monkeypatch):
    monkeypatch.delenv(cli.CACHE_ENV)
    assert cli.cache_dir() == Path("~/.cache/symlib/jax").expanduser()


# --------------------------------------------------------------------------------------------
# the other commands
# --------------------------------------------------------------------------------------------


def test_help_lists_the_commands(capsys):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for command in ("detect", "bench", "teaser"):
        assert command in out


def test_bench_is_parsed_by_symlib_bench(capsys):
    import importlib.util

    if importlib.util.find_spec("symlib.bench") is None:
        assert cli.main(["bench"]) == 2
        assert capsys.readouterr().err.strip() == "symlib bench: not available in this version"
        return
    with pytest.raises(SystemExit) as exc:
        cli.main(["bench", "--help"])
    assert exc.value.code == 0
    assert "--quick" in capsys.readouterr().out
    line = _error_line(capsys, ["bench", "5d"])
    assert "dim" in line


def test_rotation_table_and_json_on_a_star(tmp_path, capsys):
    # --kind rotation on the five-pointed star glyph (U+2605): the table names centres and
    # angles, the JSON carries the rotation fields
    out_json = tmp_path / "star.json"
    argv = ["detect", "--glyph", "\u2605", "--kind", "rotation", "--pairs", "6000",
            "--particles", "48", "--steps", "40", "--top", "4", "--json", str(out_json)]
    assert cli.main(argv) == 0
    table = capsys.readouterr().out
    assert "centre" in table and "angle" in table and " deg" in table
    record = json.loads(out_json.read_text())
    angles = sorted(round(s["angle"] * 180 / np.pi) for s in record["symmetries"])
    assert angles == [72, 144, 216, 288]
    assert all(s["kind"] == "rotation" for s in record["symmetries"])
