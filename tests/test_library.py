import dataclasses
import json
import string
from importlib import resources

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import symlib
from symlib.letters import LETTERS, glyph_normalization, letter_axes, letter_axis_support
from symlib.library import list_shapes, load_shape
from symlib.parts import Plane, Shape
from symlib.shapes import FONTS, glyph_points, normalize
from symlib.support import mirror_support

SHAPES_2D = ["triangle", "square", "pentagon", "hexagon", "star", "rectangle"]
PARTIAL_2D = ["square_and_triangle", "twin_squares"]
SHAPES_3D = ["box", "table", "chair", "torii", "castle_wall", "mug", "airplane"]


def tilted(normal, angle, axis):
    """The normal turned by `angle` radians (2D) or about `axis` (3D)."""
    if len(normal) == 2:
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s], [s, c]]) @ normal
    return Rotation.from_rotvec(angle * axis).apply(normal)


def test_list_shapes():
    assert list_shapes(2) == SHAPES_2D + PARTIAL_2D
    assert list_shapes(3) == SHAPES_3D
    assert list_shapes() == SHAPES_2D + PARTIAL_2D + SHAPES_3D
    letters = list_shapes(2, letters=True)
    assert len(letters) == len(SHAPES_2D + PARTIAL_2D) + 26 * len(FONTS)
    assert "letter/A/DejaVu Sans:bold" in letters
    assert symlib.list_shapes is list_shapes and symlib.load_shape is load_shape
    # Composites only when asked for, after the other shapes of their dimension.
    assert not any(n.startswith("composite/") for n in list_shapes(letters=True))
    composites = list_shapes(2, composites=True)[len(list_shapes(2)) :]
    assert composites and all(n.startswith("composite/letters_") for n in composites)
    assert "composite/boxes_0" in list_shapes(3, composites=True)
    with pytest.raises(ValueError, match="^dim: "):
        list_shapes(4)


@pytest.mark.parametrize("name", list_shapes())
def test_shape_fields_and_determinism(name):
    shape = load_shape(name, seed=1)
    assert isinstance(shape, Shape) and shape.name == name
    n = 2000 if shape.dim == 2 else 5000
    assert shape.points.shape == (n, shape.dim)
    assert shape.part_labels.shape == (n,)
    assert set(np.unique(shape.part_labels)) == set(range(len(shape.part_names)))
    if shape.dim == 2:
        assert shape.normals is None and shape.mesh is None
    else:
        assert shape.normals.shape == (n, 3)
        np.testing.assert_allclose(np.linalg.norm(shape.normals, axis=1), 1.0)
        assert isinstance(shape.mesh, trimesh.Trimesh)
        # Samples lie on the mesh they claim to come from.
        assert (
            np.abs(trimesh.proximity.signed_distance(shape.mesh, shape.points[:200])).max() < 1e-6
        )
    again = load_shape(name, seed=1)
    np.testing.assert_array_equal(shape.points, again.points)
    np.testing.assert_array_equal(shape.part_labels, again.part_labels)
    assert not np.allclose(shape.points, load_shape(name, seed=2).points)
    assert load_shape(name, n=321).points.shape == (321, shape.dim)
    for plane in shape.planes:
        assert isinstance(plane, Plane)
        assert np.isclose(np.linalg.norm(plane.normal), 1.0) and plane.normal.shape == (shape.dim,)
        assert plane.kind == ("global" if len(plane.part) == len(shape.part_names) else "partial")
        assert json.loads(json.dumps(plane.to_dict()))["kind"] == plane.kind
        assert json.loads(json.dumps(plane.to_dict()))["share"] == plane.share
    kinds = [p.kind for p in shape.planes]
    assert kinds == sorted(kinds, key=lambda k: k != "global")
    with pytest.raises(dataclasses.FrozenInstanceError):
        shape.points = None


@pytest.mark.parametrize("name", list_shapes())
def test_every_listed_plane_is_a_mirror_symmetry_of_its_part(name):
    # Dense samples so that the nearest-neighbour gap is well below eps; normalized units.
    shape = load_shape(name, n=20000 if name in SHAPES_3D else 4000, seed=0)
    points, transform = normalize(shape.points)
    rng = np.random.default_rng(0)
    for plane in shape.planes:
        part = points[shape.part_mask(plane)]
        normal, offset = transform.plane_to_normalized(plane.normal, plane.offset)
        assert mirror_support(part, normal, offset, eps=0.03).mean() >= 0.9, plane.to_dict()
        # Control: the same plane tilted by 20 degrees about the part's foot point fails
        # (for 3D, at least one of two tilt axes: a cylinder survives a turn about its axis).
        centre = part.mean(axis=0)
        foot = centre - (normal @ centre - offset) * normal
        axes = np.linalg.svd(normal[None])[2][1:] if shape.dim == 3 else [None]
        tilted_support = []
        for axis in axes:
            wrong = tilted(normal, np.deg2rad(20) * rng.choice([-1, 1]), axis)
            tilted_support.append(mirror_support(part, wrong, wrong @ foot, eps=0.03).mean())
        assert min(tilted_support) < 0.8


def test_plane_counts_by_construction():
    counts = {"triangle": 3, "square": 4, "pentagon": 5, "hexagon": 6, "star": 5, "rectangle": 2}
    for name, count in counts.items():
        shape = load_shape(name)
        assert len(shape.planes) == count and all(p.kind == "global" for p in shape.planes)
        # Axes of a regular figure pass through its centre and are pi/count apart.
        _, transform = normalize(load_shape(name, n=20000).points)
        for p in shape.planes:
            assert abs(p.normal @ transform.center - p.offset) < 2e-3
        angles = np.sort(np.mod(np.arctan2(*np.array([p.normal for p in shape.planes]).T), np.pi))
        np.testing.assert_allclose(np.diff(angles), np.pi / count, atol=1e-9)
    box = load_shape("box")
    assert len(box.planes) == 3 and all(p.kind == "global" for p in box.planes)
    normals = np.array([p.normal for p in box.planes])
    np.testing.assert_allclose(normals @ normals.T, np.eye(3), atol=1e-12)


def test_box_planes_in_input_coordinates():
    box = load_shape("box", n=4000)
    extents = []
    for plane in box.planes:
        distance = box.points @ plane.normal - plane.offset
        assert abs(distance.mean()) < 0.02  # the planes pass through the box's centre
        extents.append(2 * np.abs(distance).max())
    np.testing.assert_allclose(sorted(extents), [0.25, 0.5, 1.0], atol=1e-9)
    assert not np.allclose(box.points.mean(axis=0), 0, atol=0.05)  # it is not at the origin


def test_partial_shapes_are_off_centre_and_have_the_expected_structure():
    mixed = load_shape("square_and_triangle")
    assert not mixed.global_planes and len(mixed.partial_planes) == 5
    assert sorted(len(p.part) for p in mixed.planes) == [1] * 5
    assert np.linalg.norm(mixed.points.mean(axis=0)) > 0.1
    twins = load_shape("twin_squares")
    assert len(twins.global_planes) == 2 and len(twins.partial_planes) == 6
    castle = load_shape("castle_wall")
    globals_ = castle.global_planes
    assert len(globals_) == 2
    towers = [i for i, name in enumerate(castle.part_names) if name == "tower"]
    # One plane through each tower (2 of them shared with its neighbours' swap) and one between
    # each adjacent pair of towers, all normal to the wall's long axis.
    long_axis = next(p.normal for p in globals_ if len(p.part) == len(castle.part_names))
    across = [
        p
        for p in castle.partial_planes
        if set(p.part) <= set(towers) and abs(abs(p.normal @ long_axis) - 1) < 1e-9
    ]
    assert len(across) >= 2 * len(towers) - 2
    for name in ("table", "chair", "torii", "mug", "airplane"):
        assert load_shape(name).partial_planes, name


@pytest.mark.parametrize("name", list_shapes() + ["letter/O/DejaVu Sans"])
def test_plane_shares_are_their_parts_share_of_the_shape(name):
    shape = load_shape(name, seed=0)
    fraction = np.bincount(shape.part_labels, minlength=len(shape.part_names)) / len(shape.points)
    for plane in shape.planes:
        assert 0.0 < plane.share <= 1.0
        assert (plane.share == 1.0) == (plane.kind == "global")
        # Points are spread by length or area, so the share is the part's fraction of points.
        assert abs(plane.share - fraction[list(plane.part)].sum()) < 0.03, plane.to_dict()


def test_plane_share_defaults_to_the_whole_shape():
    plane = Plane(np.array([1.0, 0.0]), 0.5, (0,), "global")
    assert plane.share == 1.0 and plane.to_dict()["share"] == 1.0
    twins = load_shape("twin_squares")
    assert sorted(p.share for p in twins.partial_planes) == pytest.approx([0.5] * 6)
    table = load_shape("table")
    legs = [i for i, name in enumerate(table.part_names) if name == "leg"]
    per_leg = [p.share / len(p.part) for p in table.partial_planes if set(p.part) <= set(legs)]
    assert len(per_leg) >= 2 and np.allclose(per_leg, per_leg[0])


def test_a_partial_plane_is_not_a_global_one():
    shape = load_shape("square_and_triangle", n=20000)
    points, transform = normalize(shape.points)
    for plane in shape.planes:
        normal, offset = transform.plane_to_normalized(plane.normal, plane.offset)
        assert mirror_support(points, normal, offset, eps=0.02).mean() < 0.8


# ---------------------------------------------------------------------------- letters


def test_letter_table_covers_every_font():
    text = resources.files("symlib").joinpath("data/letter_axes.json").read_text("utf-8")
    table = json.loads(text)
    assert set(table["fonts"]) == set(FONTS)
    assert "rule" in table and table["eps"] == 0.01
    for entry in table["fonts"].values():
        assert set(entry["vertical"]) <= set(string.ascii_uppercase)
        assert set(entry["horizontal"]) <= set(string.ascii_uppercase)


@pytest.mark.parametrize("font", FONTS)
def test_every_listed_letter_axis_maps_its_outline_onto_itself(font):
    listed = 0
    for letter in LETTERS:
        points, transform = normalize(glyph_points(letter, font, n=2000, seed=0))
        for normal, offset in letter_axes(letter, font, normalization=transform):
            listed += 1
            support = mirror_support(points, normal, offset, eps=0.01).mean()
            assert support >= 0.9, (letter, font, normal, support)
    assert listed >= 5  # H, I, O, T at least: the test is not vacuous


@pytest.mark.parametrize("font", FONTS)
def test_asymmetric_letters_have_no_vertical_axis(font):
    # F, G, J, P, R have no mirror axis at all; N, S, Z only a half-turn symmetry.
    for letter in "FGJPRNSZ":
        assert letter_axes(letter, font) == [], letter


def test_known_symmetric_letters():
    assert len(letter_axes("O", "DejaVu Sans")) == 2
    assert len(letter_axes("I", "cmr10")) == 2
    for font in FONTS:
        assert any(abs(n[0]) > 0.5 for n, _ in letter_axes("T", font))
        assert any(abs(n[0]) > 0.5 for n, _ in letter_axes("H", font))
    vertical, offset = letter_axes("A", "DejaVu Sans")[0]
    np.testing.assert_allclose(vertical, [1.0, 0.0])
    assert offset == 0.0
    # Thick/thin serif strokes break the A's mirror symmetry.
    assert letter_axes("A", "DejaVu Serif") == []


def test_unlisted_letter_axes_fail_the_tables_rule():
    # The table is the rule applied: every candidate left out measures below the threshold.
    for font in FONTS[:4]:
        listed = {
            ("vertical" if abs(n[0]) > 0.5 else "horizontal")
            for letter in LETTERS
            for n, _ in letter_axes(letter, font)
        }
        assert listed
        for letter in LETTERS:
            names = {
                "vertical" if abs(n[0]) > 0.5 else "horizontal"
                for n, _ in letter_axes(letter, font)
            }
            for axis, share in letter_axis_support(letter, font).items():
                assert (share >= 0.95) == (axis in names), (letter, font, axis, share)


def test_letter_shapes_carry_the_axes_in_input_units():
    shape = load_shape("letter/T/STIXGeneral:bold", n=3000)
    assert shape.dim == 2 and len(shape.planes) == 1 and shape.planes[0].kind == "global"
    plane = shape.planes[0]
    center = glyph_normalization("T", "STIXGeneral:bold").center
    np.testing.assert_allclose(plane.normal, [1.0, 0.0])
    assert np.isclose(plane.offset, center[0])
    scale = normalize(shape.points)[1].scale
    assert mirror_support(shape.points, plane.normal, plane.offset, 0.01 * scale).mean() > 0.9
    np.testing.assert_array_equal(shape.points, glyph_points("T", "STIXGeneral:bold", 3000))


@pytest.mark.parametrize(
    "name",
    ["nope", "letter/a/DejaVu Sans", "letter/A/Comic Sans", "letter/A", "letter/", 5, None],
)
def test_load_shape_rejects_unknown_names(name):
    with pytest.raises(ValueError, match=r"^(name|letter|font): "):
        load_shape(name)


@pytest.mark.parametrize("n,exc", [(0, ValueError), (-3, ValueError), (1.5, TypeError)])
def test_load_shape_rejects_bad_n(n, exc):
    with pytest.raises(exc, match="^n: "):
        load_shape("square", n=n)


def test_letter_axes_rejects_bad_input():
    with pytest.raises(ValueError, match="^letter: "):
        letter_axes("a")
    with pytest.raises(ValueError, match="^letter: "):
        letter_axes("AB")
    with pytest.raises(ValueError, match="^font: "):
        letter_axes("A", "Arial")
