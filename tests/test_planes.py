import math

import numpy as np
import pytest

from symlib.planes import fit_plane, mirror_normal, plane_gap, same_plane
from symlib.symmetry import reflect_points


def _unit(angle_deg):
    a = math.radians(angle_deg)
    return np.array([math.cos(a), math.sin(a)])


def test_plane_gap_identifies_a_plane_with_its_negation():
    a = (_unit(10.0), 0.3)
    assert plane_gap(a, (-_unit(10.0), -0.3)) == pytest.approx((0.0, 0.0), abs=1e-6)
    angle, offset = plane_gap(a, (-_unit(13.0), -0.25))
    assert angle == pytest.approx(3.0) and offset == pytest.approx(0.05)
    # symmetric in its arguments, angles in [0, 90]
    assert plane_gap((-_unit(13.0), -0.25), a) == pytest.approx((angle, offset))
    assert plane_gap(a, (_unit(100.0), 0.0))[0] == pytest.approx(90.0)


def test_perpendicular_planes_take_the_smaller_offset_difference():
    angle, offset = plane_gap((np.array([1.0, 0.0]), 0.2), (np.array([0.0, 1.0]), -0.5))
    assert angle == 90.0 and offset == pytest.approx(0.3)


def test_same_plane_bounds_are_inclusive():
    a, b = (np.array([1.0, 0.0]), 0.0), (np.array([1.0, 0.0]), 0.25)
    assert same_plane(a, b, 0.0, 0.25)
    assert not same_plane(a, b, 0.0, np.nextafter(0.25, 0.0))
    assert not same_plane(a, (_unit(5.0), 0.0), 4.0, 1.0)


def test_fit_plane_and_mirror_normal_on_exact_mirror_pairs():
    rng = np.random.default_rng(0)
    normal, offset = np.array([0.6, 0.0, 0.8]), 0.3
    p = rng.standard_normal((40, 3))
    q = reflect_points(p, normal, offset)
    got_n, got_o = fit_plane(p, q, -normal)
    np.testing.assert_allclose(got_n, -normal, atol=1e-12)  # oriented like the prior
    assert got_o == pytest.approx(-offset, abs=1e-12)
    np.testing.assert_array_equal(mirror_normal(p, q, -normal), got_n)
    # pairs closer than min_gap give no direction: with fewer than d left there is none
    assert mirror_normal(p[:2], q[:2], normal) is None
    assert mirror_normal(p, q, normal, min_gap=1e9) is None
    kept_n, _ = fit_plane(p, q, [0.0, 0.0, 2.0], min_gap=1e9)
    np.testing.assert_array_equal(kept_n, [0.0, 0.0, 1.0])


def test_plane_gaps_is_plane_gap_for_every_pair():
    from symlib.planes import plane_gaps

    rng = np.random.default_rng(4)
    for d in (2, 3):
        na = rng.normal(size=(7, d))
        na /= np.linalg.norm(na, axis=1, keepdims=True)
        nb = np.concatenate([na[:2], -na[2:3], rng.normal(size=(3, d))])  # equal and flipped
        nb /= np.linalg.norm(nb, axis=1, keepdims=True)
        nb[-1] = np.eye(d)[0]  # and one perpendicular to a plane of the first set
        na[-1] = np.eye(d)[1]
        la, lb = rng.normal(size=7), rng.normal(size=6)
        angle, diff = plane_gaps(na, la, nb, lb)
        assert angle.shape == diff.shape == (7, 6)
        for i in range(7):
            for j in range(6):
                assert (angle[i, j], diff[i, j]) == pytest.approx(
                    plane_gap((na[i], la[i]), (nb[j], lb[j])), abs=1e-12)
