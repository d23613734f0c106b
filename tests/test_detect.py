import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import symlib
from symlib.kinds import Reflections
from symlib.metrics import plane_distance

SMALL = dict(n_pairs=20_000, n_particles=100, n_steps=100)


def _matches(found, truth, angle=2.0, offset=0.02):
    """Each true plane has a found plane within the tolerance (input coordinates)."""
    hits = 0
    for t in truth:
        for s in found:
            a, o = plane_distance((s.normal, s.offset), (t.normal, t.offset))
            if a <= angle and o <= offset:
                hits += 1
                break
    return hits


@pytest.mark.parametrize("name,count", [("square", 4), ("triangle", 3), ("pentagon", 5)])
def test_regular_polygons_give_their_axes_first(name, count):
    shape = symlib.load_shape(name, n=1000)
    det = symlib.detect(shape.points, **SMALL)
    top = det.symmetries[:count]
    assert len(top) == count
    assert _matches(top, shape.planes) == count
    assert all(s.support > 0.9 for s in top)
    assert all(abs(np.linalg.norm(s.normal) - 1) < 1e-9 for s in top)


def test_detect_is_deterministic_under_a_seed():
    pts = symlib.load_shape("triangle", n=600).points
    a = symlib.detect(pts, n_pairs=5000, n_particles=40, n_steps=40, seed=3)
    b = symlib.detect(pts, n_pairs=5000, n_particles=40, n_steps=40, seed=3)
    np.testing.assert_array_equal(a.particles, b.particles)
    assert [s.offset for s in a.symmetries] == [s.offset for s in b.symmetries]


_TRIANGLE = symlib.load_shape("triangle", n=800).points
_TRIANGLE_DET = {}


@settings(max_examples=4, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    scale=st.floats(0.01, 100.0),
    shift=st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
)
def test_planes_follow_a_rotation_scaling_and_translation_of_the_input(angle, scale, shift):
    # The detector normalizes position and scale, and its votes rotate with the input, so the
    # planes it finds on a moved shape are the moved planes (up to the Langevin noise, which is
    # drawn in fixed coordinates: hence a tolerance, not equality).
    if "a" not in _TRIANGLE_DET:
        _TRIANGLE_DET["a"] = symlib.detect(_TRIANGLE, **SMALL)
    a = _TRIANGLE_DET["a"]
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    shift = np.asarray(shift)
    b = symlib.detect(scale * _TRIANGLE @ rot.T + shift, **SMALL)
    assert len(a.symmetries) >= 3 and len(b.symmetries) >= 3
    for s in a.symmetries[:3]:
        n = rot @ s.normal
        o = scale * s.offset + n @ shift
        best = min(plane_distance((n, o), (t.normal, t.offset)) for t in b.symmetries[:3])
        assert best[0] < 1.0 and best[1] < 0.05 * scale


def test_box_gives_exactly_its_three_planes_first():
    # at the defaults (50,000 pairs, 200 particles): with 20,000 pairs and 100 particles the
    # third plane lost its place to a shifted copy (support 0.60) in one measurement
    shape = symlib.load_shape("box", n=3000)
    det = symlib.detect(shape.points)
    top = det.symmetries[:3]
    assert _matches(top, shape.planes) == 3 == len(shape.planes)
    assert all(s.support > 0.85 for s in top)
    # the next one, if any, is clearly weaker than the three true planes
    if len(det.symmetries) > 3:
        assert det.symmetries[3].strength < min(s.strength for s in top) - 0.2


def test_two_part_shape_reports_each_parts_partial_symmetry():
    # at the detector's sizes: with 40% of its votes and half its particles, 4 of the 5
    # planes were among the first five for only half of the seeds
    shape = symlib.load_shape("square_and_triangle", n=2000)
    det = symlib.detect(shape.points)
    assert _matches(det.symmetries[:5], shape.planes) >= 4
    for s in det.symmetries[:4]:
        # a partial symmetry is supported by about its part's share of the points, not all
        assert 0.3 < s.support < 0.75


def test_engines_agree_on_a_small_shape():
    pts = symlib.load_shape("square", n=500).points
    kw = dict(n_pairs=3000, n_particles=32, n_steps=30, seed=1)
    fast = symlib.detect(pts, engine="fast", **kw)
    exact = symlib.detect(pts, engine="exact", **kw)
    np.testing.assert_allclose(fast.particles, exact.particles, atol=1e-3)


def test_detection_carries_votes_params_and_masks():
    pts = symlib.load_shape("triangle", n=600).points
    det = symlib.detect(pts, n_pairs=10_000, n_particles=64, n_steps=80, record_every=20)
    assert det.votes.shape[1] == 2 and det.particles.shape == (64, 2)
    assert det.trajectory.shape == (4, 64, 2)
    assert det.params["n_steps"] == 80 and det.params["kernel_size"] == 0.025
    assert det.params["local_pairs"] == Reflections.local_pairs[2]
    s = det.symmetries[0]
    assert s.support_mask.shape == (600,) and s.region_mask.sum() <= s.support_mask.sum()
    np.testing.assert_allclose(s.reflect(s.reflect(pts)), pts, atol=1e-9)
    assert set(det.to_dict()) == {"symmetries", "params"}


@pytest.mark.parametrize(
    "points,kwargs,match",
    [
        (np.zeros((0, 2)), {}, "points"),
        (np.zeros((5, 2)), {}, "points"),
        (np.array([[0.0, 0.0], [1.0, 0.0]]), {}, "points"),
        (np.array([[0.0, np.nan], [1.0, 0.0], [0.0, 1.0]]), {}, "points"),
        (np.array([[0.0, np.inf], [1.0, 0.0], [0.0, 1.0]]), {}, "points"),
        (np.ones((4, 4)), {}, "points"),
        (np.eye(3), {"kernel_size": 0.0}, "kernel_size"),
        (np.eye(3), {"k": -1.0}, "k"),
        (np.eye(3), {"n_steps": 0}, "n_steps"),
        (np.eye(3), {"engine": "gpu"}, "engine"),
        (np.eye(3), {"kind": "glide"}, "kind"),
        (np.eye(3), {"min_support": 2.0}, "min_support"),
        (np.eye(3), {"significance": 1.0}, "significance"),
        (np.eye(3), {"local_pairs": 1.5}, "local_pairs"),
    ],
)
def test_bad_input_raises_before_any_work(points, kwargs, match):
    with pytest.raises(ValueError, match=match):
        symlib.detect(points, **kwargs)


@pytest.mark.parametrize("kwargs", [{"local_pairs": "half"}, {"kernel_size": "big"},
                                    {"n_pairs": 10.0}, {"seed": 1.5}, {"noise": "hot"}])
def test_settings_of_the_wrong_type_raise_type_error_naming_them(kwargs):
    (name,) = kwargs
    with pytest.raises(TypeError, match=f"^{name}: expected"):
        symlib.detect(np.eye(3), **kwargs)


def test_detect_dispatches_rotations_and_translations_to_their_spaces():
    star = symlib.load_shape("star", n=1500).points
    det = symlib.detect(star, kind="rotation", n_pairs=8000, n_particles=64, n_steps=40)
    assert det.params["kind"] == "rotation"
    assert all(s.kind == "rotation" for s in det.symmetries)
    angles = sorted(round(np.degrees(s.angle)) for s in det.symmetries[:4])
    assert angles == [72, 144, 216, 288]
    np.testing.assert_allclose(det.symmetries[0].center, [0.4, 0.7], atol=0.01)


def test_reflection_only_settings_are_refused_for_other_kinds():
    pts = symlib.load_shape("star", n=300).points
    for name, value in [("step_size", 0.1), ("noise", 1.0), ("n_levels", 2),
                        ("local_pairs", 0.5)]:
        with pytest.raises(ValueError, match=name):
            symlib.detect(pts, kind="translation", **{name: value})
