import subprocess
import sys

import numpy as np
import pytest

import symlib
from symlib.regions import largest_region
from symlib.support import mirror_support
from symlib.symmetry import Symmetry, reflect_points


def test_version_and_lazy_attribute_error():
    assert symlib.__version__
    with pytest.raises(AttributeError):
        symlib.does_not_exist  # noqa: B018


def test_cli_help_lists_commands():
    out = subprocess.run(
        [sys.executable, "-m", "symlib.cli", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for command in ("detect", "bench", "teaser"):
        assert command in out


def test_reflect_points_is_an_involution_and_fixes_the_plane():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 3))
    normal, offset = np.array([1.0, 2.0, -2.0]), 0.7
    back = reflect_points(reflect_points(pts, normal, offset), normal, offset)
    np.testing.assert_allclose(back, pts, atol=1e-12)
    unit = normal / 3.0
    on_plane = pts - (pts @ unit - offset / 3.0)[:, None] * unit
    np.testing.assert_allclose(reflect_points(on_plane, normal, offset), on_plane, atol=1e-12)


def test_reflect_rejects_zero_normal():
    with pytest.raises(ValueError, match="normal"):
        reflect_points(np.zeros((2, 2)), [0.0, 0.0], 0.0)


def test_symmetry_reflect_matches_function():
    s = Symmetry(normal=np.array([0.0, 1.0]), offset=0.5, support=1.0, strength=1.0)
    np.testing.assert_allclose(s.reflect(np.array([[1.0, 0.0]])), [[1.0, 1.0]])
    assert s.to_dict()["offset"] == 0.5


def test_mirror_support_and_largest_region_on_two_segments():
    # Two horizontal segments, symmetric about x = 0 only on the left one's span.
    x = np.linspace(-1, 1, 201)
    left = np.c_[x, np.zeros_like(x)]
    right = np.c_[np.linspace(3, 4, 51), np.zeros(51)]
    pts = np.vstack([left, right])
    mask = mirror_support(pts, [1.0, 0.0], 0.0, eps=1e-6)
    assert mask[:201].all() and not mask[201:].any()
    region = largest_region(pts, mask | (np.arange(len(pts)) == 230))
    assert region[:201].all() and region.sum() == 201


def test_every_public_name_resolves_to_its_module():
    for name, module in symlib._EXPORTS.items():
        value = getattr(symlib, name)
        if callable(value):  # functions and classes (FONTS is data)
            assert value.__module__ == module, name
        assert name in dir(symlib)
    assert symlib.symmetrize.__module__ == "symlib.apps"
    assert symlib.compress.__module__ == "symlib.compression"
