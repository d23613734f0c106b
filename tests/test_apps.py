import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from symlib import apps
from symlib.compression import Compressed
from symlib.library import load_shape
from symlib.metrics import plane_distance
from symlib.support import mirror_support
from symlib.symmetry import Detection, Symmetry, reflect_points

NORMAL = np.array([0.6, 0.0, 0.8])
OFFSET = 0.3


def plane_symmetry(normal, offset, mask=None):
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    share = 1.0 if mask is None else float(np.mean(mask))
    return Symmetry(normal=normal, offset=float(offset), support=share, strength=share,
                    support_mask=mask)


def mirrored_cloud(n=300, seed=0, normal=NORMAL, offset=OFFSET, on_plane=20):
    """Points on a closed surface, their exact mirror images, and points on the plane."""
    rng = np.random.default_rng(seed)
    half = rng.standard_normal((n, 3))
    half /= np.linalg.norm(half, axis=1, keepdims=True)
    half = half * [1.0, 0.7, 0.5] + [1.0, 0.2, 0.0]
    mirror = reflect_points(half, normal, offset)
    unit = np.asarray(normal) / np.linalg.norm(normal)
    flat = rng.standard_normal((on_plane, 3))
    flat -= np.outer(flat @ unit - offset, unit)
    return np.concatenate([half, mirror, flat])


def square_outline(n):
    """n points evenly spaced along the outline of [-1, 1]^2 (symmetric in x = 0)."""
    t = (np.arange(n) + 0.5) * 8.0 / n
    side = np.minimum((t // 2).astype(int), 3)
    corners = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
    a, b = corners[side], corners[(side + 1) % 4]
    return a + ((t - 2 * side) / 2)[:, None] * (b - a)


# --------------------------------------------------------------------------------------------
# symmetrize
# --------------------------------------------------------------------------------------------


def test_exactly_symmetric_shape_is_unchanged():
    points = mirrored_cloud()
    sym = plane_symmetry(NORMAL, OFFSET, np.ones(len(points), dtype=bool))
    result = apps.symmetrize(points, sym)
    np.testing.assert_allclose(result.points, points, rtol=0, atol=1e-12)
    angle, offset = plane_distance(result, sym)
    assert angle < 1e-6 and offset < 1e-12
    assert apps.asymmetry(points, sym) < 1e-12
    assert result.normal @ sym.normal > 0  # oriented like the input


def test_symmetrize_at_least_halves_the_asymmetry_of_a_noisy_shape():
    clean = square_outline(1600)
    noisy = clean + 0.01 * np.random.default_rng(3).standard_normal(clean.shape)
    # A slightly wrong plane, as a detector's mode would be before refinement.
    sym = plane_symmetry([1.0, 0.02], 0.01, np.ones(len(noisy), dtype=bool))
    before = apps.asymmetry(noisy, sym)
    result = apps.symmetrize(noisy, sym)
    after = apps.asymmetry(result.points, result)
    assert after <= 0.5 * before
    # More passes undo the residual of non-mutual nearest-neighbour pairs.
    again = apps.symmetrize(noisy, sym, iterations=3)
    assert apps.asymmetry(again.points, again) < after
    # One least-squares refit moves the plane toward the true axis x = 0 (part of the way:
    # pairs slide along the sides, as in one ICP step).
    true_axis = ((1.0, 0.0), 0.0)
    angle, offset = plane_distance(result, true_axis)
    angle_in, offset_in = plane_distance(sym, true_axis)
    assert angle < angle_in and offset < offset_in


def test_strength_scales_the_move():
    clean = square_outline(800)
    noisy = clean + 0.01 * np.random.default_rng(1).standard_normal(clean.shape)
    sym = plane_symmetry([1.0, 0.0], 0.0, np.ones(len(noisy), dtype=bool))
    full = apps.symmetrize(noisy, sym, strength=1.0)
    half = apps.symmetrize(noisy, sym, strength=0.5)
    none = apps.symmetrize(noisy, sym, strength=0)
    np.testing.assert_array_equal(none.points, noisy)
    np.testing.assert_allclose(half.points, (noisy + full.points) / 2, atol=1e-12)
    values = [apps.asymmetry(r.points, full) for r in (none, half, full)]
    assert values[0] > values[1] > values[2]


def test_only_the_support_moves_and_on_plane_points_are_projected():
    rng = np.random.default_rng(2)
    points = rng.uniform(-1, 1, (200, 2))
    mask = np.zeros(len(points), dtype=bool)
    mask[:50] = True
    result = apps.symmetrize(points, ((1.0, 0.0), 0.0), support=mask)
    np.testing.assert_array_equal(result.points[~mask], points[~mask])
    assert np.all(result.partners[~mask] == -1) and np.all(result.partners[mask] >= 0)
    np.testing.assert_array_equal(result.support_mask, mask)
    # A point alone near the plane has itself as partner: it moves onto the plane.
    lonely = np.array([[0.01, 0.0], [3.0, 3.0], [-3.0, 3.0], [3.0, -3.0], [-3.0, -3.0]])
    out = apps.symmetrize(lonely, ((1.0, 0.0), 0.0), support=np.array([True] + [False] * 4))
    assert out.partners[0] == 0 and abs(out.points[0, 0] - out.offset) < 1e-12


def test_support_is_recomputed_when_the_symmetry_has_no_fitting_mask():
    points = mirrored_cloud()
    # Push a few points far from their mirror partners: they drop out of the support.
    points[:10] += 0.5 * NORMAL
    expected = mirror_support(points, NORMAL, OFFSET, 0.05)
    assert not expected[:10].any() and expected[10:300].all()
    recomputed = apps.symmetrize(points, plane_symmetry(NORMAL, OFFSET), eps=0.05)
    stale = apps.symmetrize(points, plane_symmetry(NORMAL, OFFSET, np.ones(5, dtype=bool)),
                            eps=0.05)
    np.testing.assert_array_equal(recomputed.support_mask, expected)
    np.testing.assert_array_equal(stale.support_mask, recomputed.support_mask)
    np.testing.assert_array_equal(recomputed.points[:10], points[:10])


def test_fit_plane_recovers_the_plane_of_mirror_pairs():
    rng = np.random.default_rng(4)
    p = rng.standard_normal((50, 3))
    q = reflect_points(p, NORMAL, OFFSET)
    unit = NORMAL / np.linalg.norm(NORMAL)
    normal, offset = apps.fit_plane(p, q, -unit)
    np.testing.assert_allclose(normal, -unit, atol=1e-12)  # oriented like the prior
    assert abs(offset + OFFSET) < 1e-12
    # Too few wide pairs: the prior normal is kept, only the offset is fitted.
    normal, offset = apps.fit_plane(p[:1], q[:1], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(normal, [0.0, 0.0, 1.0])


def test_symmetrize_mesh_returns_a_new_mesh():
    shape = load_shape("box", n=200)
    plane = shape.global_planes[0]
    mesh = apps.asymmetric_mesh(shape.mesh, plane, amount=0.05, noise=0.01, seed=0,
                                max_edge=0.15)
    vertices = np.array(mesh.vertices)
    fixed, result = apps.symmetrize_mesh(mesh, plane, eps=0.2, return_result=True)
    assert isinstance(fixed, trimesh.Trimesh) and fixed is not mesh
    np.testing.assert_array_equal(mesh.vertices, vertices)  # input untouched
    np.testing.assert_array_equal(fixed.faces, mesh.faces)
    np.testing.assert_array_equal(fixed.vertices, result.points)
    before = apps.asymmetry(vertices, plane, support=result.support_mask)
    assert apps.asymmetry(result.points, result) < 0.5 * before
    only_mesh = apps.symmetrize_mesh(mesh, plane, eps=0.2)
    np.testing.assert_array_equal(only_mesh.vertices, fixed.vertices)


def test_asymmetric_mesh_breaks_the_symmetry():
    shape = load_shape("box", n=200)
    plane = shape.global_planes[0]
    mesh = apps.asymmetric_mesh(shape.mesh, plane, amount=0.1, noise=0.0, max_edge=0.2)
    assert len(mesh.vertices) > 3 * len(shape.mesh.vertices)
    every = np.ones(len(mesh.vertices), dtype=bool)
    clean = apps.asymmetric_mesh(shape.mesh, plane, amount=0.0, noise=0.0, max_edge=0.2)
    assert apps.asymmetry(clean.vertices, plane, support=every) < 1e-9
    assert apps.asymmetry(mesh.vertices, plane, support=every) > 0.01


@hsettings(max_examples=8)
@given(st.integers(0, 10_000))
def test_symmetrize_commutes_with_rigid_motions(seed):
    rng = np.random.default_rng(seed)
    points = mirrored_cloud(n=120, seed=seed) + 0.02 * rng.standard_normal((260, 3))
    rot = Rotation.random(random_state=seed).as_matrix()
    shift = rng.uniform(-5, 5, 3)
    unit = NORMAL / np.linalg.norm(NORMAL)
    moved_normal = rot @ unit
    moved_offset = OFFSET + moved_normal @ shift
    here = apps.symmetrize(points, (unit, OFFSET))
    there = apps.symmetrize(points @ rot.T + shift, (moved_normal, moved_offset))
    np.testing.assert_allclose(there.points, here.points @ rot.T + shift, atol=1e-9)
    np.testing.assert_allclose(there.normal, rot @ here.normal, atol=1e-9)


def test_symmetrize_is_deterministic():
    clean = square_outline(600)
    noisy = clean + 0.01 * np.random.default_rng(5).standard_normal(clean.shape)
    sym = plane_symmetry([1.0, 0.0], 0.0)
    a = apps.symmetrize(noisy, sym, iterations=2)
    b = apps.symmetrize(noisy, sym, iterations=2)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.normal, b.normal)


# --------------------------------------------------------------------------------------------
# asymmetry
# --------------------------------------------------------------------------------------------


def test_asymmetry_known_answer():
    # Two points 0.1 and 0.3 from their mirror partners' images.
    points = np.array([[1.0, 0.0], [-1.1, 0.0], [2.0, 5.0], [-2.3, 5.0]])
    mask = np.array([True, False, True, False])
    dist = apps.asymmetry(points, ((1.0, 0.0), 0.0), support=mask, per_point=True)
    np.testing.assert_allclose(dist, [0.1, 0.3])
    assert apps.asymmetry(points, ((1.0, 0.0), 0.0), support=mask) == pytest.approx(0.2)


# --------------------------------------------------------------------------------------------
# compression
# --------------------------------------------------------------------------------------------


def test_compress_round_trip_within_eps():
    points = mirrored_cloud(n=400, on_plane=0)
    sym = plane_symmetry(NORMAL, OFFSET)
    eps = 0.01
    result = apps.compress(points, [sym], eps=eps)
    assert result.ratio < 0.6 and result.n_steps == 1
    assert result.error <= eps and result.eps == eps
    decoded = apps.decompress(result)
    assert cKDTree(decoded).query(points)[0].max() <= eps
    assert cKDTree(points).query(decoded)[0].max() <= eps
    np.testing.assert_array_equal(decoded, apps.decompress(result.compressed))
    assert isinstance(result.compressed, Compressed)


def test_compress_accepts_a_detection_and_picks_a_default_eps():
    points = mirrored_cloud(n=400, on_plane=0)
    noise = 0.002 * np.random.default_rng(6).standard_normal(points.shape)
    points = points + noise
    syms = (plane_symmetry(NORMAL, OFFSET), plane_symmetry([0.0, 1.0, 0.0], 4.0))
    det = Detection(symmetries=syms, points=points)
    result = apps.compress(points, det)
    assert result.eps == pytest.approx(apps.tolerance(points))
    assert result.ratio < 0.6 and result.error <= result.eps
    assert result.planes.shape == (2, 4)
    first = apps.compress(points, det, n_modes=1)
    assert first.planes.shape == (1, 4)
    np.testing.assert_array_equal(first.planes[0, :3], syms[0].normal)


def test_compress_without_symmetry_keeps_everything():
    points = np.random.default_rng(7).uniform(-1, 1, (300, 3))
    result = apps.compress(points, [], eps=0.01)
    assert result.ratio == 1.0 and result.error == 0.0 and result.n_steps == 0


def test_compress_is_deterministic():
    points = mirrored_cloud(n=300) + 0.003 * np.random.default_rng(8).standard_normal((620, 3))
    a = apps.compress(points, [plane_symmetry(NORMAL, OFFSET)])
    b = apps.compress(points, [plane_symmetry(NORMAL, OFFSET)])
    assert a.ratio == b.ratio and a.error == b.error
    np.testing.assert_array_equal(apps.decompress(a), apps.decompress(b))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------

GOOD = mirrored_cloud(n=50, on_plane=0)
PLANE = ((1.0, 0.0, 0.0), 0.0)


@pytest.mark.parametrize(
    "call, error, name",
    [
        (lambda: apps.symmetrize(np.zeros((0, 3)), PLANE), ValueError, "points"),
        (lambda: apps.symmetrize(np.full((10, 3), np.nan), PLANE), ValueError, "points"),
        (lambda: apps.symmetrize(np.ones((10, 4)), PLANE), ValueError, "points"),
        (lambda: apps.symmetrize(np.ones(10), PLANE), ValueError, "points"),
        (lambda: apps.symmetrize(GOOD, PLANE, strength=-0.1), ValueError, "strength"),
        (lambda: apps.symmetrize(GOOD, PLANE, strength=1.5), ValueError, "strength"),
        (lambda: apps.symmetrize(GOOD, PLANE, strength=np.nan), ValueError, "strength"),
        (lambda: apps.symmetrize(GOOD, PLANE, strength="1"), TypeError, "strength"),
        (lambda: apps.symmetrize(GOOD, ((1.0, 0.0), 0.0)), ValueError, "symmetry"),
        (lambda: apps.symmetrize(GOOD, plane_symmetry([1.0, 0.0], 0.0)), ValueError, "symmetry"),
        (lambda: apps.symmetrize(GOOD, "x = 0"), TypeError, "symmetry"),
        (lambda: apps.symmetrize(GOOD, ((0.0, 0.0, 0.0), 0.0)), ValueError, "symmetry"),
        (lambda: apps.symmetrize(GOOD, PLANE, support=np.ones(3, bool)), ValueError, "support"),
        (lambda: apps.symmetrize(GOOD, PLANE, eps=0.0), ValueError, "eps"),
        (lambda: apps.symmetrize(GOOD, PLANE, iterations=0), ValueError, "iterations"),
        (lambda: apps.symmetrize(GOOD, PLANE, support=np.zeros(100, bool)), ValueError,
         "symmetry"),
        (lambda: apps.symmetrize_mesh(GOOD, PLANE), TypeError, "mesh"),
        (lambda: apps.asymmetry(GOOD, ((1.0, 0.0), 0.0)), ValueError, "symmetry_or_plane"),
        (lambda: apps.asymmetry(np.zeros((0, 2)), PLANE), ValueError, "points"),
        (lambda: apps.compress(np.zeros((0, 3)), [PLANE]), ValueError, "points"),
        (lambda: apps.compress(GOOD, [((1.0, 0.0), 0.0)]), ValueError, "symmetries"),
        (lambda: apps.compress(GOOD, [PLANE], eps=-1.0), ValueError, "eps"),
        (lambda: apps.compress(GOOD, [PLANE], n_modes=0), ValueError, "n_modes"),
        (lambda: apps.decompress(GOOD), TypeError, "compression"),
        (lambda: apps.sparse_view_study("square"), ValueError, "shape"),
        (lambda: apps.sparse_view_study("box", views=(0,)), ValueError, "views"),
    ],
)
def test_bad_input_names_the_argument(call, error, name):
    with pytest.raises(error, match=name):
        call()


# --------------------------------------------------------------------------------------------
# sparse views (the one test that runs the detector)
# --------------------------------------------------------------------------------------------

SMALL = {"n_pairs": 5000, "n_particles": 32, "n_steps": 24}


def test_sparse_view_study_rows_and_determinism():
    shape = load_shape("box", n=500)
    rows = apps.sparse_view_study(shape, views=(4, 6), resolution=24, detect_kw=SMALL)
    assert [r.views for r in rows] == [4, 6]
    again = apps.sparse_view_study(shape, views=(4,), resolution=24, detect_kw=SMALL)[0]
    for row in rows:
        assert row.n_points == len(row.detection.points) > 100
        for scores in (row.strict, row.loose):
            assert 0.0 <= scores["f1"] <= 1.0
            assert scores["tp"] + scores["fn"] == len(shape.planes)
        assert row.top.shape[0] <= 3 and row.top_error.shape == (row.top.shape[0], 2)
        assert 0.0 <= row.global_recall <= 1.0
        table = row.to_row()
        assert table["views"] == row.views and table["f1"] == row.strict["f1"]
    # The box is symmetric in three planes: its strongest prediction is one of them.
    assert rows[0].top_error[0, 0] < 5.0 and rows[0].top_error[0, 1] < 0.05
    np.testing.assert_array_equal(again.detection.points, rows[0].detection.points)
    np.testing.assert_array_equal(again.top, rows[0].top)
