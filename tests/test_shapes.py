import dataclasses
from pathlib import Path

import matplotlib
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.textpath import TextPath

import symlib
from symlib.shapes import (
    FONTS,
    Normalization,
    add_noise,
    estimate_normals,
    font_properties,
    glyph_outline,
    glyph_points,
    mesh_normalization,
    mesh_points,
    noisy_mesh,
    normalize,
    outline_normalization,
    sample_polylines,
    sparse_view_points,
)
from symlib.symmetry import reflect_points

BOX = (1.0, 0.5, 0.25)


def distance_to_polylines(points, polylines):
    """Distance from each point to the nearest segment (brute force, independent of symlib)."""
    a = np.concatenate([c[:-1] for c in polylines])
    b = np.concatenate([c[1:] for c in polylines])
    ab = b - a
    t = np.einsum("psd,sd->ps", points[:, None] - a[None], ab) / np.maximum(
        np.einsum("sd,sd->s", ab, ab), 1e-300
    )
    foot = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - foot, axis=2).min(axis=1)


# ---------------------------------------------------------------------------- glyphs


def test_fonts_are_ten_distinct_faces_that_resolve():
    assert len(FONTS) == 10 and len(set(FONTS)) == 10
    files = {font: font_properties(font).get_file() for font in FONTS}
    assert len(set(files.values())) == 10
    assert files["DejaVu Sans:bold"].endswith("DejaVuSans-Bold.ttf")
    assert files["STIXGeneral:bold"] != files["STIXGeneral"]


def test_glyph_points_shape_and_determinism():
    a = glyph_points("R", n=500, seed=3)
    assert a.shape == (500, 2) and a.dtype == np.float64
    np.testing.assert_array_equal(a, glyph_points("R", n=500, seed=3))
    assert not np.allclose(a, glyph_points("R", n=500, seed=4))
    assert symlib.glyph_points is glyph_points


@pytest.mark.parametrize("letter, font", [("B", "DejaVu Sans"), ("g", "cmr10"), ("Q", FONTS[7])])
def test_glyph_points_lie_on_matplotlibs_own_flattening(letter, font):
    # Independent reference: matplotlib's to_polygons flattens the same Bezier outline, to a
    # fixed absolute tolerance, so render 1000 times larger and scale back to em units.
    path = TextPath((0, 0), letter, size=1000, prop=font_properties(font))
    reference = [np.asarray(p) / 1000 for p in path.to_polygons(closed_only=True)]
    points = glyph_points(letter, font, n=400, seed=0)
    assert distance_to_polylines(points, reference).max() < 1e-3
    # ... and cover all of it: every reference vertex has a sample nearby.
    vertices = np.concatenate(reference)
    gaps = np.linalg.norm(vertices[:, None] - points[None], axis=2).min(axis=1)
    total = sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in reference)
    assert gaps.max() < 2 * total / 400


def test_glyph_points_include_holes_in_proportion_to_length():
    outline = glyph_outline("O")
    assert len(outline) == 2
    lengths = [np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in outline]
    points = glyph_points("O", n=3000)
    dist = np.stack([distance_to_polylines(points, [c]) for c in outline])
    share = np.bincount(dist.argmin(axis=0), minlength=2) / 3000
    np.testing.assert_allclose(share, np.array(lengths) / sum(lengths), atol=2e-3)


def test_font_file_path_is_the_same_face_as_the_family():
    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSerif-Bold.ttf"
    np.testing.assert_allclose(
        glyph_points("K", path, n=300), glyph_points("K", "DejaVu Serif:bold", n=300)
    )
    np.testing.assert_allclose(
        glyph_points("K", str(path), n=300), glyph_points("K", "DejaVu Serif:bold", n=300)
    )


@pytest.mark.parametrize("letter", ["", "AB", 5, None, " ", "\n", "\t", "\u4e2d"])
def test_glyph_points_rejects_bad_letters(letter):
    with pytest.raises(ValueError, match="^letter: "):
        glyph_points(letter)


@pytest.mark.parametrize(
    "font", ["No Such Font", "cmr10:bold", "DejaVu Sans:heavy", "/no/such/font.ttf", "", 3]
)
def test_glyph_points_rejects_bad_fonts(font):
    with pytest.raises(ValueError, match="^font: "):
        glyph_points("A", font)


def test_glyph_points_rejects_a_file_that_is_not_a_font(tmp_path):
    fake = tmp_path / "fake.ttf"
    fake.write_bytes(b"not a font at all" * 20)
    with pytest.raises(ValueError, match="^font: could not read"):
        glyph_points("A", fake)


@pytest.mark.parametrize("n,exc", [(0, ValueError), (-5, ValueError), (2.5, TypeError),
                                   ("100", TypeError), (True, TypeError)])
def test_glyph_points_rejects_bad_n(n, exc):
    with pytest.raises(exc, match="^n: "):
        glyph_points("A", n=n)


def test_arc_length_density_is_uniform_on_a_2_by_1_rectangle():
    rect = np.array([[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5], [-1, -0.5]])
    points = sample_polylines([rect], 3000, seed=7)
    long_sides = np.isclose(np.abs(points[:, 1]), 0.5).sum()
    short_sides = np.isclose(np.abs(points[:, 0]), 1.0).sum()
    # Lengths 4 and 2 of a total 6: stratified sampling is exact up to one point per corner.
    assert abs(long_sides - 2000) <= 4 and abs(short_sides - 1000) <= 4
    assert abs(long_sides / short_sides - 2.0) < 0.01


def test_stratified_sampling_matches_edge_lengths_and_order_is_shuffled():
    rng = np.random.default_rng(1)
    poly = np.vstack([rng.random((7, 2)) * 3, np.zeros((1, 2))])
    poly = np.vstack([poly, poly[:1]])
    n = 2000
    points = sample_polylines([poly], n, seed=2)
    seg = distance_to_polylines(points, [poly])
    assert seg.max() < 1e-9
    lengths = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    owners = np.stack(
        [distance_to_polylines(points, [poly[i : i + 2]]) for i in range(len(poly) - 1)]
    ).argmin(axis=0)
    counts = np.bincount(owners, minlength=len(lengths))
    np.testing.assert_allclose(counts, n * lengths / lengths.sum(), atol=2.0)
    # A prefix is spread over the outline, not one stretch of it.
    assert np.unique(owners[:50]).size >= 5


def test_outline_normalization_is_the_limit_of_normalize():
    outline = glyph_outline("G", "cmss10")
    exact = outline_normalization(outline)
    _, sampled = normalize(sample_polylines(outline, 20000, seed=0))
    np.testing.assert_allclose(sampled.center, exact.center, atol=1e-4)
    assert abs(sampled.scale - exact.scale) < 1e-3


# ---------------------------------------------------------------------------- normalize


def test_normalize_bounds_and_centre():
    rng = np.random.default_rng(0)
    for d in (2, 3):
        points = rng.normal(size=(300, d)) * [3.0, 0.5, 1.0][:d] + 7.0
        q, transform = normalize(points)
        assert isinstance(transform, Normalization)
        np.testing.assert_allclose(q.mean(axis=0), 0, atol=1e-12)
        assert np.isclose(np.abs(q).max(), 1.0) and np.all(np.abs(q) <= 1 + 1e-12)
        np.testing.assert_allclose(transform.center, points.mean(axis=0))
        np.testing.assert_allclose(transform.to_input(q), points)
        np.testing.assert_allclose(transform.to_normalized(points), q)
        assert np.isclose(transform.length_to_input(0.01), 0.01 * transform.scale)
        assert np.isclose(transform.length_to_normalized(transform.length_to_input(0.3)), 0.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        transform.scale = 2.0


@settings(max_examples=40, deadline=None)
@given(
    d=st.sampled_from([2, 3]),
    seed=st.integers(0, 10_000),
    scale=st.floats(0.01, 100.0),
    normal_scale=st.floats(0.1, 10.0),
)
def test_plane_round_trip_reflects_the_same(d, seed, scale, normal_scale):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(50, d)) * scale + rng.normal(size=d) * 10
    q, transform = normalize(points)
    normal = rng.normal(size=d) * normal_scale
    offset = rng.normal() * normal_scale
    n_in, c_in = transform.plane_to_input(normal, offset)
    assert np.isclose(np.linalg.norm(n_in), 1.0)
    # Reflect in the normalized plane and map back == reflect the input in the mapped plane.
    via_normalized = transform.to_input(reflect_points(q, normal, offset))
    np.testing.assert_allclose(
        via_normalized, reflect_points(points, n_in, c_in), atol=1e-9 * (1 + scale)
    )
    n_back, c_back = transform.plane_to_normalized(n_in, c_in)
    np.testing.assert_allclose(n_back, normal / np.linalg.norm(normal))
    assert np.isclose(c_back, offset / np.linalg.norm(normal), atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.001, 1000.0))
def test_normalize_is_invariant_to_translation_and_scale(seed, scale):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(40, 3))
    q, _ = normalize(points)
    q2, _ = normalize(points * scale + rng.normal(size=3) * 100)
    np.testing.assert_allclose(q, q2, atol=1e-7)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((0, 2)),
        np.ones((1, 2)),
        np.ones((5, 3)),
        [[0, 0], [np.nan, 1], [1, 1]],
        np.ones(4),
        np.random.default_rng(0).random((6, 5)),
    ],
)
def test_normalize_rejects_bad_points(bad):
    with pytest.raises(ValueError, match="^points: "):
        normalize(bad)


def test_normalization_rejects_bad_planes():
    _, transform = normalize(np.random.default_rng(0).random((10, 2)))
    with pytest.raises(ValueError, match="^normal: "):
        transform.plane_to_input([0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="^normal: "):
        transform.plane_to_input([1.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="^offset: "):
        transform.plane_to_normalized([1.0, 0.0], np.nan)
    with pytest.raises(ValueError, match="dimension"):
        transform.to_input(np.zeros((4, 3)))


# ---------------------------------------------------------------------------- noise


def test_add_noise_isotropic_statistics_and_determinism():
    points, _ = normalize(glyph_points("A", n=20000))
    noisy = add_noise(points, 0.03, seed=5)
    np.testing.assert_array_equal(noisy, add_noise(points, 0.03, seed=5))
    delta = noisy - points
    assert np.allclose(delta.std(axis=0), 0.03, rtol=0.03)
    assert np.allclose(delta.mean(axis=0), 0, atol=0.001)
    np.testing.assert_array_equal(add_noise(points, 0.0), points)


def test_add_noise_along_normals():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(20000, 3))
    normals = rng.normal(size=(20000, 3)) * 3  # not unit: add_noise normalizes them
    noisy = add_noise(points, 0.02, seed=1, normals=normals)
    delta = noisy - points
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    assert np.abs(np.cross(delta, unit)).max() < 1e-12
    assert abs(np.einsum("ij,ij->i", delta, unit).std() - 0.02) < 0.0006


@pytest.mark.parametrize("level,exc", [(-0.01, ValueError), (np.nan, ValueError),
                                       (np.inf, ValueError), ("high", TypeError),
                                       (None, TypeError)])
def test_add_noise_rejects_bad_level(level, exc):
    with pytest.raises(exc, match="^level: "):
        add_noise(np.eye(3), level)


def test_add_noise_rejects_bad_normals():
    with pytest.raises(ValueError, match="^normals: "):
        add_noise(np.eye(3), 0.1, normals=np.ones((2, 3)))
    with pytest.raises(ValueError, match="^normals: "):
        add_noise(np.eye(3), 0.1, normals=np.zeros((3, 3)))


def test_noisy_mesh_moves_vertices_along_vertex_normals():
    mesh = trimesh.creation.icosphere(subdivisions=3)
    before = mesh.vertices.copy()
    noisy = noisy_mesh(mesh, 0.03, seed=2)
    np.testing.assert_array_equal(mesh.vertices, before)
    np.testing.assert_array_equal(noisy.faces, mesh.faces)
    delta = noisy.vertices - mesh.vertices
    assert np.abs(np.cross(delta, mesh.vertex_normals)).max() < 1e-12
    along = np.einsum("ij,ij->i", delta, mesh.vertex_normals)
    scale = mesh_normalization(mesh).scale
    assert abs(along.std() / scale - 0.03) < 0.003
    np.testing.assert_array_equal(noisy.vertices, noisy_mesh(mesh, 0.03, seed=2).vertices)
    with pytest.raises(ValueError, match="^level: "):
        noisy_mesh(mesh, -1)


# ---------------------------------------------------------------------------- meshes


def test_mesh_points_on_a_box_are_area_weighted_with_face_normals():
    mesh = trimesh.creation.box(extents=BOX)
    points, normals = mesh_points(mesh, n=8000, seed=0)
    assert points.shape == normals.shape == (8000, 3)
    half = np.array(BOX) / 2
    on_face = np.isclose(np.abs(points), half, atol=1e-9)
    assert on_face.any(axis=1).all() and np.all(np.abs(points) <= half + 1e-9)
    # The normal of each sample is the axis of the face it lies on, pointing outward.
    axis = np.abs(normals).argmax(axis=1)
    assert np.all(on_face[np.arange(8000), axis])
    assert np.all(np.sign(points[np.arange(8000), axis]) == np.sign(normals[np.arange(8000), axis]))
    areas = 2 * np.array([BOX[1] * BOX[2], BOX[0] * BOX[2], BOX[0] * BOX[1]])
    np.testing.assert_allclose(np.bincount(axis) / 8000, areas / areas.sum(), atol=0.015)
    again, _ = mesh_points(mesh, n=8000, seed=0)
    np.testing.assert_array_equal(points, again)


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".off", ".glb"])
def test_mesh_file_round_trip(tmp_path, suffix):
    mesh = trimesh.creation.box(extents=BOX)
    mesh.apply_translation([0.3, -0.2, 1.0])
    path = tmp_path / f"box{suffix}"
    mesh.export(path)
    points, normals = mesh_points(path, n=2000, seed=1)
    assert points.shape == (2000, 3)
    np.testing.assert_allclose(points.min(axis=0), mesh.bounds[0], atol=0.02)
    np.testing.assert_allclose(points.max(axis=0), mesh.bounds[1], atol=0.02)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    # Same surface: every sample is on the original box.
    assert np.abs(trimesh.proximity.signed_distance(mesh, points[:300])).max() < 1e-6
    np.testing.assert_array_equal(points, mesh_points(str(path), n=2000, seed=1)[0])


def sphere_cloud(m=600, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(m, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True) * 2.0 + [1.0, 2.0, 3.0]


@pytest.mark.parametrize("suffix", [".xyz", ".npy", ".csv"])
def test_point_cloud_round_trip_with_estimated_normals(tmp_path, suffix):
    cloud = sphere_cloud()
    path = tmp_path / f"cloud{suffix}"
    if suffix == ".npy":
        np.save(path, cloud)
    elif suffix == ".csv":
        np.savetxt(path, cloud, delimiter=",", header="x,y,z", comments="")
    else:
        np.savetxt(path, cloud)
    points, normals = mesh_points(path, n=400, seed=3)
    assert points.shape == normals.shape == (400, 3)
    # Each returned point is one of the file's points, without repeats.
    dist = np.linalg.norm(points[:, None] - cloud[None], axis=2).min(axis=1)
    assert dist.max() < 1e-9 and len(np.unique(points, axis=0)) == 400
    radial = (points - [1.0, 2.0, 3.0]) / 2.0
    assert np.einsum("ij,ij->i", normals, radial).min() > 0.9
    everything, _ = mesh_points(path, n=10_000)
    assert len(everything) == len(cloud)


def test_point_cloud_with_stored_normals(tmp_path):
    cloud = sphere_cloud()
    stored = -(cloud - [1.0, 2.0, 3.0])  # deliberately inward: stored normals are kept
    path = tmp_path / "cloud.xyz"
    np.savetxt(path, np.hstack([cloud, stored]))
    points, normals = mesh_points(path, n=100, seed=0)
    radial = (points - [1.0, 2.0, 3.0]) / 2.0
    np.testing.assert_allclose(normals, -radial, atol=1e-6)


def test_estimate_normals_on_a_plane_patch():
    rng = np.random.default_rng(0)
    xy = rng.random((500, 2))
    points = np.c_[xy, np.full(500, 0.5)] + [0, 0, 0]
    points = np.vstack([points, [[0.5, 0.5, -3.0]]])  # moves the centroid below the patch
    normals = estimate_normals(points)[:500]
    assert np.abs(normals[:, 2]).min() > 0.999 and normals[:, 2].min() > 0


def test_mesh_points_bad_inputs(tmp_path):
    with pytest.raises(ValueError, match="^mesh_or_path: .*does not exist"):
        mesh_points(tmp_path / "missing.obj")
    with pytest.raises(ValueError, match="^mesh_or_path: .*does not exist"):
        mesh_points(tmp_path / "missing.npy")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"\x00\x01 this is not a mesh \xff" * 10)
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(garbage)
    text = tmp_path / "words.obj"
    text.write_text("hello world\n")
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(text)
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(flat)
    with pytest.raises(ValueError, match="^mesh_or_path: .*no faces"):
        mesh_points(trimesh.Trimesh(vertices=np.eye(3), faces=np.zeros((0, 3), dtype=int)))
    with pytest.raises(ValueError, match="^mesh_or_path: .*unsupported"):
        mesh_points(tmp_path / "thing.foo")
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(np.ones((10, 4)))
    bad_cloud = sphere_cloud()
    bad_cloud[3, 1] = np.nan
    with pytest.raises(ValueError, match="^mesh_or_path: .*NaN"):
        mesh_points(bad_cloud)
    csv = tmp_path / "broken.csv"
    csv.write_text("x,y,z\n1,2\n3,4,5,6\n")
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(csv)
    with pytest.raises(ValueError, match="^mesh_or_path: "):
        mesh_points(42)
    with pytest.raises(ValueError, match="^n: "):
        mesh_points(trimesh.creation.box(), n=0)


# ---------------------------------------------------------------------------- sparse views


def test_sparse_views_lie_on_the_surface_and_grow_with_views():
    mesh = trimesh.creation.box(extents=BOX)
    mesh.apply_translation([2.0, 0.0, -1.0])
    few = sparse_view_points(mesh, views=4, seed=0, resolution=32)
    many = sparse_view_points(mesh, views=8, seed=0, resolution=32)
    assert few.ndim == 2 and few.shape[1] == 3 and len(few) > 500
    assert np.abs(trimesh.proximity.signed_distance(mesh, few)).max() < 1e-6
    np.testing.assert_array_equal(few, sparse_view_points(mesh, views=4, seed=0, resolution=32))
    # The first four cameras are the same, so eight views contain the four-view cloud.
    np.testing.assert_array_equal(many[: len(few)], few)
    # A camera sees only the faces turned towards it: at most 3 of a box's 6 from one view.
    half = np.array(BOX) / 2

    def faces_seen(cloud):
        local = cloud - [2.0, 0.0, -1.0]
        return {
            (axis, side)
            for axis in range(3)
            for side in (-1, 1)
            if np.isclose(local[:, axis], side * half[axis]).sum() > 5
        }

    one = sparse_view_points(mesh, views=1, seed=0, resolution=32)
    assert 1 <= len(faces_seen(one)) <= 3
    assert faces_seen(one) <= faces_seen(many) and len(faces_seen(many)) > 3


@pytest.mark.parametrize("views,exc", [(0, ValueError), (-1, ValueError), (2.5, TypeError)])
def test_sparse_views_rejects_bad_views(views, exc):
    with pytest.raises(exc, match="^views: "):
        sparse_view_points(trimesh.creation.box(), views=views)


def test_sparse_views_rejects_missing_mesh(tmp_path):
    with pytest.raises(ValueError, match="^mesh: .*does not exist"):
        sparse_view_points(tmp_path / "nothing.stl")


def test_point_cloud_objects_and_vertex_only_ply(tmp_path):
    cloud = sphere_cloud(300)
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(cloud).export(path)
    for source in (trimesh.PointCloud(cloud), path, cloud):
        points, normals = mesh_points(source, n=100, seed=4)
        assert points.shape == (100, 3)
        assert np.linalg.norm(points[:, None] - cloud[None], axis=2).min(axis=1).max() < 1e-6
        radial = (points - [1.0, 2.0, 3.0]) / 2.0
        assert np.einsum("ij,ij->i", normals, radial).min() > 0.9
