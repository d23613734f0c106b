import math

import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

import symlib
from symlib.motions import RotationSpace, TranslationSpace
from symlib.shapes import estimate_normals, mesh_points, sample_polylines
from symlib.symmetry import Symmetry, rotation_matrix

SMALL = dict(n_pairs=8000, n_particles=64, n_steps=40)


def _star():
    shape = symlib.load_shape("star", n=2000)
    return shape.points, np.array([0.4, 0.7])  # the library places the star's centre there


def _squares(n_squares=4, side=1.0, spacing=1.6, n=2000):
    lines = [np.array([[x, 0], [x + side, 0], [x + side, side], [x, side], [x, 0]])
             for x in spacing * np.arange(n_squares)]
    return sample_polylines(lines, n, seed=0)


_STAR_DET = {}


def _star_det():
    if not _STAR_DET:
        _STAR_DET["det"] = symlib.detect(_star()[0], kind="rotation", **SMALL)
    return _STAR_DET["det"]


# --------------------------------------------------------------------------------------------
# known answers
# --------------------------------------------------------------------------------------------
def test_star_has_the_four_rotations_by_multiples_of_72_degrees_about_its_centre():
    det = _star_det()
    top = det.symmetries[:4]
    angles = sorted(round(math.degrees(s.angle)) for s in top)
    assert angles == [72, 144, 216, 288]
    for s in top:
        assert s.kind == "rotation"
        assert abs(math.degrees(s.angle) - round(math.degrees(s.angle) / 72) * 72) < 0.5
        np.testing.assert_allclose(s.center, _star()[1], atol=5e-3)
        assert s.support > 0.95 and s.strength > 0.95
    # everything else is much weaker (stray edge-onto-edge matches)
    assert all(s.strength < 0.5 for s in det.symmetries[4:])


def test_a_power_replaces_a_weaker_refit_of_the_same_rotation():
    # With the exact engine at these sizes one mode lands a little off the 288-degree rotation
    # and ICP keeps it there (centre 0.017 off, strength 0.2); the fourth power of the verified
    # 72-degree rotation is the same symmetry, exact, and must take its place.
    det = symlib.detect(_star()[0], kind="rotation", seed=0, engine="exact", **SMALL)
    turns = [s for s in det.symmetries if abs(math.degrees(s.angle) - 288.0) < 1.0
             and np.linalg.norm(s.center - _star()[1]) < 0.05]
    assert len(turns) == 1
    np.testing.assert_allclose(turns[0].center, _star()[1], atol=5e-3)
    assert turns[0].strength > 0.95


def test_row_of_squares_gives_its_spacing_first():
    det = symlib.detect(_squares(), kind="translation", **SMALL)
    first = det.symmetries[0]
    assert first.kind == "translation"
    np.testing.assert_allclose(first.vector, [1.6, 0.0], atol=5e-3)
    # the multiples are partial symmetries of 2 and 1 of the 3 square pairs
    vectors = [s.vector for s in det.symmetries[:3]]
    np.testing.assert_allclose(vectors, [[1.6, 0], [3.2, 0], [4.8, 0]], atol=1e-2)
    assert [round(s.support, 2) for s in det.symmetries[:3]] == [0.75, 0.5, 0.25]


def test_hexagonal_prism_gives_its_six_fold_axis():
    mesh = trimesh.creation.cylinder(radius=1.0, height=1.5, sections=6)
    rot = rotation_matrix(0.7, [1.0, 2.0, 0.5])
    mesh.apply_transform(np.block([[rot, np.array([[0.3], [-1.0], [2.0]])],
                                   [np.zeros((1, 3)), np.ones((1, 1))]]))
    pts, normals = mesh_points(mesh, n=3000, seed=0)
    det = symlib.detect(pts, kind="rotation", normals=normals, n_pairs=10_000, n_particles=64,
                         n_steps=40)
    axis = rot[:, 2]
    on_axis = [s for s in det.symmetries if s.strength > 0.85
               and abs(abs(s.axis @ axis) - 1) < 1e-3]
    sixty = [s for s in on_axis if abs(math.degrees(s.angle) - 60) < 1.0]
    assert sixty, [(math.degrees(s.angle), s.axis, s.strength) for s in det.symmetries]
    # the axis passes through the prism's centre
    offset = sixty[0].center - np.array([0.3, -1.0, 2.0])
    assert np.linalg.norm(offset - (offset @ axis) * axis) < 0.02
    # the image of the shape under the detected rotation lies on the shape
    moved = sixty[0].apply(pts)
    dist = trimesh.proximity.ProximityQuery(mesh).signed_distance(moved[:300])
    assert np.median(np.abs(dist)) < 0.02
    # all six half-turns across the axis, 30 degrees apart; the one through two opposite face
    # centres at 150 degrees is no power or root of another symmetry, only a product (group
    # completion's products found it)
    two_fold = rot @ np.array([[math.cos(a), math.sin(a), 0.0]
                               for a in np.radians(30 * np.arange(6))]).T
    for u in two_fold.T:
        assert any(abs(s.angle - math.pi) < math.radians(2) and abs(s.axis @ u) > math.cos(
            math.radians(2)) and s.strength > 0.85 for s in det.symmetries), u


def test_products_compose_rotations():
    space = RotationSpace(3)
    a = space.from_motion(math.pi, np.zeros(3), np.array([1.0, 0.0, 0.0]))
    b = space.from_motion(math.pi / 3, np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]))
    out = space.products(np.stack([a, b]))
    assert out.shape == (2, space.n_coords)
    for x, (first, second) in zip(out, [(a, b), (b, a)], strict=True):
        rot, shift = space.rigid(x)
        r1, t1 = space.rigid(first)
        r2, t2 = space.rigid(second)
        np.testing.assert_allclose(rot, r1 @ r2, atol=1e-6)
        # the same map on points (the product's slide along its axis is 0 here)
        pts = np.random.default_rng(0).normal(size=(5, 3))
        np.testing.assert_allclose(pts @ rot.T + shift, (pts @ r2.T + t2) @ r1.T + t1,
                                   atol=1e-6)
        angle = space.to_motion(x)[0]
        assert abs(angle - math.pi) < 1e-6  # a half-turn times a rotation about a perpendicular
    # a rotation and its inverse compose to the identity, which is left out
    inv = space.from_motion(2 * math.pi - math.pi / 3, np.array([0.0, 0.0, 0.5]),
                            np.array([0.0, 0.0, 1.0]))
    assert space.products(np.stack([b, inv])).shape == (0, space.n_coords)


def test_listed_rotations_are_distinct():
    det = _star_det()
    space = RotationSpace(2)
    xs = np.stack([space.from_motion(s.angle, s.center) for s in det.symmetries])
    d = np.array(space.geodesic(jnp.asarray(xs[:, None], jnp.float32),
                                  jnp.asarray(xs[None], jnp.float32)))
    np.fill_diagonal(d, np.inf)
    assert d.min() > 0.05


# --------------------------------------------------------------------------------------------
# the spaces
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("space", [TranslationSpace(2), TranslationSpace(3), RotationSpace(2),
                                   RotationSpace(3)])
def test_premetric_is_the_antipodal_chord_computed_by_brute_force(space):
    rng = np.random.default_rng(0)
    x = np.asarray(space.project(rng.normal(size=(200, space.n_coords))), np.float64)
    y = np.asarray(space.project(rng.normal(size=(200, space.n_coords))), np.float64)
    brute = np.minimum(np.linalg.norm(x - y, axis=1), np.linalg.norm(x + y, axis=1))
    d = np.asarray(space.geodesic(x, y))
    np.testing.assert_allclose(d, brute, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(space.geodesic(x, x)), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.asarray(space.geodesic(x, -x)), 0.0, atol=1e-6)
    np.testing.assert_allclose(d, np.asarray(space.geodesic(y, x)), atol=1e-6)


@pytest.mark.parametrize("space", [TranslationSpace(2), RotationSpace(3)])
def test_gradient_matches_finite_differences(space):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(20, space.n_coords))
    y = rng.normal(size=(20, space.n_coords))
    _, grad = space.geodesic_and_grad(x, y)
    h = 1e-3
    for i in range(space.n_coords):
        step = np.zeros(space.n_coords)
        step[i] = h
        fd = (np.asarray(space.geodesic(x + step, y)) - np.asarray(space.geodesic(x - step, y)))
        np.testing.assert_allclose(fd / (2 * h), np.asarray(grad)[:, i], atol=2e-2)


@pytest.mark.parametrize("dim", [2, 3])
def test_rotation_embedding_round_trip_and_identifications(dim):
    space = RotationSpace(dim)
    rng = np.random.default_rng(2)
    for _ in range(20):
        angle = rng.uniform(0.3, 2 * math.pi - 0.3)
        center = rng.uniform(-1, 1, dim)
        axis = None if dim == 2 else rng.normal(size=3) / 1.0
        x = space.from_motion(angle, center, axis)
        rot, shift = space.rigid(x)
        want = rotation_matrix(angle, axis)
        np.testing.assert_allclose(rot, want, atol=1e-9)
        np.testing.assert_allclose(shift, center - want @ center, atol=1e-9)
        # x and -x are the same rotation
        back = space.from_rigid(rot, shift)
        assert min(np.abs(back - x).max(), np.abs(back + x).max()) < 1e-9
        if dim == 3:
            # the rotation by 2 pi - theta about -u is the same point
            same = space.from_motion(2 * math.pi - angle, center, -axis)
            assert min(np.abs(same - x).max(), np.abs(same + x).max()) < 1e-9


@pytest.mark.parametrize("dim", [2, 3])
def test_a_pair_with_normals_votes_for_the_rotation_that_maps_it(dim):
    space = RotationSpace(dim)
    rng = np.random.default_rng(3)
    angle, center = 1.1, rng.uniform(-0.5, 0.5, dim)
    axis = None if dim == 2 else np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    rot = rotation_matrix(angle, axis)
    p = rng.uniform(-1, 1, (50, dim))
    n_p = rng.normal(size=(50, dim))
    n_p /= np.linalg.norm(n_p, axis=1, keepdims=True)
    q = (p - center) @ rot.T + center
    votes, valid = space.embed(p, q, n_p, n_p @ rot.T)
    want = space.from_motion(angle, center, axis)
    good = np.asarray(votes)[np.asarray(valid)]
    assert len(good) > 25
    err = np.minimum(np.linalg.norm(good - want, axis=1), np.linalg.norm(good + want, axis=1))
    assert np.median(err) < 1e-3


def test_near_identity_and_far_centre_votes_are_dropped():
    space = RotationSpace(2)
    p, q = np.array([[0.5, 0.0]]), np.array([[0.5, 0.05]])
    n = np.array([[1.0, 0.0]])
    small = np.array([[math.cos(0.1), math.sin(0.1)]])  # 5.7 degrees < 14.4
    assert not np.asarray(space.embed(p, q, n, small)[1])[0]
    turned = (rotation_matrix(1.0) @ n[0])[None]
    # a 1 rad rotation taking p 0.05 away has its centre 0.05 / (2 sin 0.5) from p: kept;
    # taking it 5 away puts the centre beyond max_center: dropped
    assert np.asarray(space.embed(p, p + [[0.0, 0.05]], n, turned)[1])[0]
    assert not np.asarray(space.embed(p, p + [[0.0, 5.0]], n, turned)[1])[0]
    votes, _ = TranslationSpace(2).pair_votes(_squares(n=300), 5000, 0)
    assert np.linalg.norm(votes, axis=1).min() >= TranslationSpace(2).k


def test_walk_stays_on_the_embedded_rotations():
    space = RotationSpace(3)
    x = space.from_motion(1.0, [0.2, 0.1, 0.0], [0.0, 0.0, 1.0])
    moved = np.asarray(space.walk(x[None], np.full((1, 7), 0.05)))[0]
    assert abs(np.linalg.norm(moved[:4]) - 2 * space.lever) < 1e-5
    assert abs(moved[4:] @ (moved[1:4] / np.linalg.norm(moved[1:4]))) < 1e-5


def test_unoriented_pca_normals_are_perpendicular_to_a_circle():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    pts = np.c_[np.cos(t), np.sin(t)]
    normals = estimate_normals(pts, k=10, orient=False)
    assert np.min(np.abs(np.sum(normals * pts, axis=1))) > 0.999


# --------------------------------------------------------------------------------------------
# the detector's contract
# --------------------------------------------------------------------------------------------
def test_same_seed_same_result():
    pts = _squares(n=600)
    a = symlib.detect(pts, kind="translation", n_pairs=3000, n_particles=32, n_steps=20, seed=5)
    b = symlib.detect(pts, kind="translation", n_pairs=3000, n_particles=32, n_steps=20, seed=5)
    np.testing.assert_array_equal(a.particles, b.particles)
    assert [tuple(s.vector) for s in a] == [tuple(s.vector) for s in b]


def test_answers_follow_a_moved_input():
    pts, centre = _star()
    angle, scale, shift = 0.9, 37.0, np.array([-120.0, 45.0])
    rot = rotation_matrix(angle)
    moved = scale * pts @ rot.T + shift
    det = symlib.detect(moved, kind="rotation", **SMALL)
    top = det.symmetries[:4]
    assert sorted(round(math.degrees(s.angle)) for s in top) == [72, 144, 216, 288]
    want = scale * rot @ centre + shift
    for s in top:
        np.testing.assert_allclose(s.center, want, atol=5e-3 * scale)
        # apply works in input coordinates: the shape maps onto itself
        images = s.apply(moved[:200])
        gaps = np.min(np.linalg.norm(images[:, None] - moved[None], axis=-1), axis=1)
        assert np.median(gaps) < 0.01 * scale

    squares = _squares()
    det = symlib.detect(3.0 * squares @ rot.T + shift, kind="translation", **SMALL)
    np.testing.assert_allclose(np.abs(det.symmetries[0].vector @ rot[:, 0]), 4.8, atol=0.02)


@pytest.mark.parametrize("kwargs,exc,name", [
    (dict(kind="scaling"), ValueError, "kind"),
    (dict(kind="rotation", engine="gpu"), ValueError, "engine"),
    (dict(kind="rotation", kernel_size=-1.0), ValueError, "kernel_size"),
    (dict(kind="rotation", kernel_size="big"), TypeError, "kernel_size"),
    (dict(kind="rotation", k=0.0), ValueError, "k"),
    (dict(kind="rotation", n_pairs=0), ValueError, "n_pairs"),
    (dict(kind="rotation", seed=1.5), TypeError, "seed"),
    (dict(kind="rotation", min_support=2.0), ValueError, "min_support"),
    (dict(kind="rotation", normals=np.ones((5, 2))), ValueError, "normals"),
    (dict(kind="translation", normals=np.ones((50, 2))), ValueError, "normals"),
    (dict(kind="rotation", oriented="yes"), TypeError, "oriented"),
    (dict(kind="rotation", max_center=0.0), ValueError, "max_center"),
    (dict(kind="translation", close_group=1), TypeError, "close_group"),
    (dict(kind="translation", max_center=1.0), ValueError, "max_center"),
    (dict(kind="reflection", oriented=True), ValueError, "oriented"),
    (dict(kind="reflection", close_group=False), ValueError, "close_group"),
])
def test_bad_input_names_the_argument(kwargs, exc, name):
    pts = _squares(n=50)
    with pytest.raises(exc, match=name):
        symlib.detect(pts, **kwargs)


def test_bad_points_are_rejected():
    with pytest.raises(ValueError, match="points"):
        symlib.detect(np.zeros((10, 4)), kind="rotation")
    with pytest.raises(ValueError, match="points"):
        symlib.detect([[0.0, np.nan], [1.0, 0.0], [0.0, 1.0]], kind="translation")


def test_spaces_are_hashable_and_validate():
    assert hash(RotationSpace(2)) == hash(RotationSpace(2))
    assert TranslationSpace(3) == TranslationSpace(3)
    with pytest.raises(ValueError, match="dim"):
        RotationSpace(4)
    with pytest.raises(ValueError, match="k"):
        RotationSpace(2, k=3.0)


# --------------------------------------------------------------------------------------------
# Symmetry, the new kinds
# --------------------------------------------------------------------------------------------
def test_symmetry_rotation_and_translation_apply_and_serialise():
    rot = Symmetry(normal=None, offset=float("nan"), support=1.0, strength=1.0, kind="rotation",
                   center=np.array([1.0, 0.0]), angle=math.pi / 2)
    np.testing.assert_allclose(rot.apply(np.array([[2.0, 0.0]])), [[1.0, 1.0]], atol=1e-12)
    assert rot.to_dict()["angle"] == pytest.approx(math.pi / 2)
    assert rot.to_dict()["axis"] is None
    with pytest.raises(TypeError, match="reflect"):
        rot.reflect(np.zeros((1, 2)))
    rot3 = Symmetry(normal=None, offset=float("nan"), support=1.0, strength=1.0, kind="rotation",
                    center=np.zeros(3), angle=math.pi, axis=[0.0, 0.0, 2.0])
    np.testing.assert_allclose(rot3.apply(np.array([[1.0, 0.0, 1.0]])), [[-1.0, 0.0, 1.0]],
                               atol=1e-12)
    assert rot3.to_dict()["axis"] == [0.0, 0.0, 1.0]
    tr = Symmetry(normal=None, offset=float("nan"), support=0.5, strength=0.5,
                  kind="translation", vector=[1.0, 2.0])
    np.testing.assert_allclose(tr.apply(np.zeros((1, 2))), [[1.0, 2.0]])
    assert tr.to_dict()["vector"] == [1.0, 2.0]
    with pytest.raises(ValueError, match="kind"):
        Symmetry(normal=None, offset=0.0, support=1.0, strength=1.0, kind="glide")
    with pytest.raises(ValueError, match="vector"):
        Symmetry(normal=None, offset=0.0, support=1.0, strength=1.0, kind="translation")


def test_symmetry_reflections_keep_their_old_behaviour():
    s = Symmetry(np.array([0.0, 1.0]), 0.5, 1.0, 1.0)
    np.testing.assert_allclose(s.apply(np.array([[1.0, 0.0]])), s.reflect(np.array([[1.0, 0.0]])))
    assert s.to_dict() == {"kind": "reflection", "normal": [0.0, 1.0], "offset": 0.5,
                           "support": 1.0, "strength": 1.0, "density": s.to_dict()["density"],
                           "score": 1.0, "mass": s.to_dict()["mass"]}
    # no score given: the strength stands in for it
    assert s.center is None and s.vector is None


def test_rotation_votes_are_oriented_only_with_given_normals():
    # estimated PCA normals have no sign, so the votes are unoriented whatever was asked
    points = _star()[0]
    assert _star_det().params["oriented"] is False
    normals = estimate_normals(points, k=10, orient=True)
    options = dict(kind="rotation", n_pairs=3000, n_particles=32, seed=0)
    assert symlib.detect(points, normals=normals, **options).params["oriented"] is True
    unoriented = symlib.detect(points, normals=normals, oriented=False, **options)
    assert unoriented.params["oriented"] is False
