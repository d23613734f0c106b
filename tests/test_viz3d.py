import builtins

import numpy as np
import pytest

from symlib import viz3d
from symlib.symmetry import Detection, Symmetry

LO, HI = np.array([-1.0, -0.5, 0.0]), np.array([1.0, 0.5, 2.0])


def _inside(points, lo, hi, tol=1e-9):
    return np.all((points >= lo - tol) & (points <= hi + tol), axis=1)


def _brute_force_area(normal, offset, lo, hi, n=200_000, seed=0):
    """Area of plane n.x = o inside the box, by Monte Carlo over a square of the plane."""
    rng = np.random.default_rng(seed)
    normal = normal / np.linalg.norm(normal)
    e1 = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    half = np.linalg.norm(hi - lo)
    centre = offset * normal
    uv = rng.uniform(-half, half, (n, 2))
    pts = centre + uv[:, :1] * e1 + uv[:, 1:] * e2
    return _inside(pts, lo, hi, 0).mean() * (2 * half) ** 2


@pytest.mark.parametrize("seed", range(6))
def test_patch_lies_on_the_plane_inside_the_box_with_the_brute_force_area(seed):
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    centre = rng.uniform(LO, HI)
    offset = float(normal @ centre)
    poly = viz3d.plane_patch(normal, offset, LO, HI)
    assert 3 <= len(poly) <= 6
    np.testing.assert_allclose(poly @ normal, offset, atol=1e-9)
    assert _inside(poly, LO, HI).all()
    # cyclic order: a convex polygon's consecutive edge cross products all point the same way
    edges = np.roll(poly, -1, axis=0) - poly
    turns = np.cross(edges, np.roll(edges, -1, axis=0)) @ normal
    assert np.all(turns > 0) or np.all(turns < 0)
    area = viz3d.polygon_area(poly)
    assert area == pytest.approx(_brute_force_area(normal, offset, LO, HI), rel=0.03)


def test_patch_areas_of_known_cases():
    unit = np.zeros(3), np.ones(3)
    square = viz3d.plane_patch([0, 0, 2.0], 1.0, *unit)  # z = 0.5, normal not unit
    assert viz3d.polygon_area(square) == pytest.approx(1.0)
    hexagon = viz3d.plane_patch(np.ones(3), 1.5, *unit)  # regular hexagon, side sqrt(2)/2
    assert len(hexagon) == 6
    assert viz3d.polygon_area(hexagon) == pytest.approx(3 * np.sqrt(3) / 2 * 0.5)
    diagonal = viz3d.plane_patch([1.0, -1.0, 0.0], 0.0, *unit)  # a sqrt(2) x 1 rectangle
    assert viz3d.polygon_area(diagonal) == pytest.approx(np.sqrt(2))
    assert len(viz3d.plane_patch([0, 0, 1.0], 3.0, *unit)) == 0


def test_patch_validates_its_arguments():
    with pytest.raises(ValueError, match="normal"):
        viz3d.plane_patch([0, 0, 0], 0.0, LO, HI)
    with pytest.raises(ValueError, match="normal"):
        viz3d.plane_patch([0, 1.0], 0.0, LO, HI)
    with pytest.raises(TypeError, match="offset"):
        viz3d.plane_patch([0, 0, 1.0], "0", LO, HI)
    with pytest.raises(ValueError, match="lo, hi"):
        viz3d.plane_patch([0, 0, 1.0], 0.0, HI, LO)


def _shape(n=5000, seed=0):
    return np.random.default_rng(seed).uniform(LO, HI, (n, 3))


def test_shape_figure_subsamples_and_draws_one_patch_per_plane():
    pts = _shape()
    planes = [(np.array([1.0, 0, 0]), 0.0), (np.array([0, 0, 1.0]), 1.0), ([0, 0, 1.0], 9.0)]
    fig = viz3d.shape_figure(pts, planes, support=pts[:, 0] > 0, max_points=1000, title="t")
    kinds = [t.type for t in fig.data]
    assert kinds == ["scatter3d", "mesh3d", "mesh3d"]  # the third plane misses the box
    assert len(fig.data[0].x) == 1000
    patch = fig.data[1]
    np.testing.assert_allclose(patch.x, 0.0, atol=1e-12)
    assert patch.opacity == pytest.approx(0.35)
    ratio = fig.layout.scene.aspectratio
    assert (ratio.x, ratio.y, ratio.z) == pytest.approx((1.0, 0.5, 1.0), rel=0.01)
    assert fig.layout.title.text == "t"


def test_shape_figure_draws_a_mesh_and_validates():
    pts = _shape(200)
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    fig = viz3d.shape_figure(pts, mesh=(vertices, np.array([[0, 1, 2]])))
    assert fig.data[0].type == "mesh3d" and fig.data[1].type == "scatter3d"
    with pytest.raises(ValueError, match="points"):
        viz3d.shape_figure(pts[:, :2])
    with pytest.raises(ValueError, match="opacity"):
        viz3d.shape_figure(pts, opacity=2.0)
    with pytest.raises(TypeError, match="max_points"):
        viz3d.shape_figure(pts, max_points=10.5)
    with pytest.raises(ValueError, match="support"):
        viz3d.shape_figure(pts, [([1.0, 0, 0], 0.0)], support=np.ones(5, bool))
    with pytest.raises(ValueError, match="mesh faces"):
        viz3d.shape_figure(pts, mesh=(vertices, np.array([[0, 1, 7]])))
    with pytest.raises(TypeError, match="mesh"):
        viz3d.shape_figure(pts, mesh=3)


def _detection(pts, n_planes):
    syms = tuple(Symmetry(normal=np.array([1.0, 0, 0]), offset=0.0, support=0.9, strength=0.8,
                          density=1.0, score=0.7, support_mask=pts[:, 0] > 0,
                          region_mask=pts[:, 0] > 0) for _ in range(n_planes))
    return Detection(points=pts, symmetries=syms)


def test_detection_figure_titles():
    pts = _shape(300)
    empty, full = _detection(pts, 0), _detection(pts, 2)
    assert viz3d.detection_figure(empty).layout.title.text == "no symmetry found"
    fig = viz3d.detection_figure(full, max_planes=1)
    assert fig.layout.title.text == "2 planes, the strongest 1 drawn"
    assert fig.data[1].name.startswith("1: support 0.90")


def test_missing_plotly_names_the_extra(monkeypatch):
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name.startswith("plotly"):
            raise ImportError("no plotly")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(ImportError, match=r'pip install -e "\.\[viewer\]"'):
        viz3d.shape_figure(_shape(50))
