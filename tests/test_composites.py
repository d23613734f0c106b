import json

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from symlib.composites import FAMILIES, composite_names, load_composite
from symlib.library import list_shapes, load_shape
from symlib.support import mirror_support

NAMES = composite_names()
DENSE = {2: 4000, 3: 20000}  # samples for the geometric checks
PLANES_PER_PART = {"box": 3, "cylinder": 3, "triangular prism": 4, "hexagonal prism": 7}


def spacing(shape):
    """Sample spacing: outline length / n in 2D, sqrt(surface area / n) in 3D; input units."""
    n = len(shape.points)
    if shape.dim == 3:
        return np.sqrt(shape.mesh.area / n)
    # Stratified arc-length samples: the two nearest neighbours are the ones along the outline,
    # so the mean of their distances is the mean gap, length / n.
    dist, _ = cKDTree(shape.points).query(shape.points, k=3)
    return dist[:, 1:].mean()


def parts(shape):
    return [shape.points[shape.part_labels == i] for i in range(len(shape.part_names))]


def test_composites_are_listed_only_when_asked():
    assert not any(name.startswith("composite/") for name in list_shapes(letters=True))
    with_composites = list_shapes(composites=True)
    assert with_composites[: len(list_shapes(2))] == list_shapes(2)
    assert set(with_composites) - set(list_shapes()) == set(NAMES)
    assert list_shapes(2, composites=True) == list_shapes(2) + composite_names(2)
    assert list_shapes(3, composites=True) == list_shapes(3) + composite_names(3)
    assert composite_names(2) == [f"composite/letters_{i}" for i in range(8)]
    assert len(composite_names(3)) == 8 and "composite/boxes_0" in NAMES
    assert "composite/mixed_3" in NAMES and sum(c for _, c in FAMILIES.values()) == len(NAMES)


@pytest.mark.parametrize("name", ["composite/letters_8", "composite/nope", "composite/"])
def test_unknown_composites_are_refused(name):
    with pytest.raises(ValueError, match="^name: "):
        load_shape(name)


@pytest.mark.parametrize("name", NAMES)
def test_composite_loads_deterministically_with_partial_planes_and_shares(name):
    shape = load_shape(name, seed=1)
    dim = 2 if "letters" in name else 3
    n = 2000 if dim == 2 else 5000
    assert shape.dim == dim and shape.points.shape == (n, dim) and shape.part_labels.shape == (n,)
    assert set(np.unique(shape.part_labels)) == set(range(len(shape.part_names)))
    if dim == 3:
        assert isinstance(shape.mesh, trimesh.Trimesh) and shape.normals.shape == (n, 3)
        np.testing.assert_allclose(np.linalg.norm(shape.normals, axis=1), 1.0)
        distance = trimesh.proximity.signed_distance(shape.mesh, shape.points[:200])
        assert np.abs(distance).max() < 1e-6
    again = load_shape(name, seed=1)
    np.testing.assert_array_equal(shape.points, again.points)
    np.testing.assert_array_equal(shape.part_labels, again.part_labels)
    assert [p.to_dict() for p in shape.planes] == [p.to_dict() for p in again.planes]
    other = load_shape(name, seed=2)
    assert not np.allclose(shape.points, other.points)
    # The construction does not depend on the sampling seed.
    assert [p.to_dict() for p in shape.planes] == [p.to_dict() for p in other.planes]
    assert load_shape(name, n=321).points.shape == (321, dim)

    assert shape.planes and not shape.global_planes
    fraction = np.bincount(shape.part_labels) / n
    shares = {}
    for plane in shape.planes:
        assert plane.kind == "partial" and len(plane.part) == 1
        assert 0.0 < plane.share < 1.0
        assert abs(plane.share - fraction[list(plane.part)].sum()) < 0.03, plane.to_dict()
        assert json.loads(json.dumps(plane.to_dict()))["share"] == plane.share
        shares.setdefault(plane.part, set()).add(plane.share)
    # Every part has a plane, each part one share, and the shares add up to the whole.
    assert sorted(shares) == [(i,) for i in range(len(shape.part_names))]
    assert all(len(s) == 1 for s in shares.values())
    assert np.isclose(sum(s.pop() for s in shares.values()), 1.0)
    bounds = (0.35, 0.65) if dim == 2 else (0.15, 0.45)
    assert all(bounds[0] - 0.01 <= p.share <= bounds[1] + 0.01 for p in shape.planes)
    shares_in_order = [p.share for p in shape.planes]
    assert shares_in_order == sorted(shares_in_order, reverse=True)


@pytest.mark.parametrize("name", NAMES)
def test_every_listed_plane_maps_its_part_onto_itself_and_nothing_else(name):
    shape = load_shape(name, n=DENSE[2 if "letters" in name else 3], seed=0)
    eps = 2 * spacing(shape)
    tree = cKDTree(shape.points)
    rng = np.random.default_rng(0)
    for plane in shape.planes:
        part = shape.points[shape.part_mask(plane)]
        assert mirror_support(part, plane.normal, plane.offset, eps).mean() >= 0.95, plane
        # It is no symmetry of another part: what it holds there is points near the plane and
        # faces or strokes it crosses at a right angle (about a third of a part at most).
        support = mirror_support(shape.points, plane.normal, plane.offset, eps, tree=tree)
        others = set(range(len(shape.part_names))) - set(plane.part)
        assert max(support[shape.part_labels == j].mean() for j in others) < 0.5, plane
        # Control: tilted by 20 degrees about the part's foot point, the plane fails (in 3D, for
        # one of two tilt axes at least: a cylinder survives a turn about its own axis).
        centre = part.mean(axis=0)
        foot = centre - (plane.normal @ centre - plane.offset) * plane.normal
        if shape.dim == 2:
            angle = np.deg2rad(20) * rng.choice([-1, 1])
            tilted = [np.array([[np.cos(angle), -np.sin(angle)],
                                [np.sin(angle), np.cos(angle)]]) @ plane.normal]
        else:
            axes = np.linalg.svd(plane.normal[None])[2][1:]
            tilted = [Rotation.from_rotvec(np.deg2rad(20) * a).apply(plane.normal) for a in axes]
        assert min(mirror_support(part, t, t @ foot, eps).mean() for t in tilted) < 0.8


@pytest.mark.parametrize("name", NAMES)
def test_parts_are_apart_distinct_and_no_mirror_pair(name):
    shape = load_shape(name, n=DENSE[2 if "letters" in name else 3], seed=0)
    eps = 2 * spacing(shape)
    pieces = parts(shape)
    # Pose-invariant fingerprint: principal standard deviations and share of the points.
    prints = []
    for piece in pieces:
        stds = np.sqrt(np.linalg.eigvalsh(np.cov(piece.T)))
        prints.append(np.append(stds, len(piece) / len(shape.points)))
    diameters = [np.ptp(piece, axis=0).max() for piece in pieces]
    for i in range(len(pieces)):
        for j in range(i + 1, len(pieces)):
            a, b = prints[i], prints[j]
            assert np.max(np.abs(a - b) / np.maximum(a, b)) > 0.05, (i, j)  # not congruent
            gap = cKDTree(pieces[i]).query(pieces[j])[0].min()
            assert gap > 0.1 * max(diameters[i], diameters[j]), (i, j)
            # The only plane that could swap parts i and j bisects their centres of mass.
            ci, cj = pieces[i].mean(axis=0), pieces[j].mean(axis=0)
            normal = (cj - ci) / np.linalg.norm(cj - ci)
            pair = np.vstack([pieces[i], pieces[j]])
            # What it holds is where the mirrored surface crosses the other part's, within eps.
            assert mirror_support(pair, normal, normal @ (ci + cj) / 2, eps).mean() < 0.5
    # Two parts never share a plane: normals 5 degrees or offsets 5% of the size apart.
    size = np.ptp(shape.points, axis=0).max()
    for k, p in enumerate(shape.planes):
        for q in shape.planes[k + 1 :]:
            if p.part != q.part and abs(p.normal @ q.normal) > np.cos(np.deg2rad(5)):
                assert abs(p.offset - np.sign(p.normal @ q.normal) * q.offset) > 0.05 * size


@pytest.mark.parametrize("name", composite_names(3))
def test_3d_parts_list_the_planes_of_their_kind_and_boxes_have_distinct_sides(name):
    shape = load_shape(name)
    counts = np.bincount([p.part[0] for p in shape.planes], minlength=len(shape.part_names))
    for label, part_name in enumerate(shape.part_names):
        kind = next(k for k in PLANES_PER_PART if part_name.startswith(k))
        assert counts[label] == PLANES_PER_PART[kind], part_name
        normals = np.array([p.normal for p in shape.planes if p.part == (label,)])
        if kind == "box":
            np.testing.assert_allclose(normals @ normals.T, np.eye(3), atol=1e-9)
            sides = sorted(float(s) for s in part_name.split()[1::2])
            assert sides[1] / sides[0] > 1.2 and sides[2] / sides[1] > 1.2
    if "boxes" in name:
        assert all(p.startswith("box ") for p in shape.part_names) and len(shape.part_names) == 3


@pytest.mark.parametrize("name", composite_names(2))
def test_letter_pairs_have_different_sizes_and_their_own_axes(name):
    shape = load_shape(name)
    assert len(shape.part_names) == 2
    scales = sorted(float(p.rsplit("x", 1)[1].rstrip(")")) for p in shape.part_names)
    assert scales[0] == 1.0 and 1.2 <= scales[1] <= 1.6
    assert shape.part_names[0][0] != shape.part_names[1][0]  # two different letters
    for plane in shape.planes:
        # Each axis passes through its letter's centre of mass.
        centre = shape.points[shape.part_mask(plane)].mean(axis=0)
        assert abs(plane.normal @ centre - plane.offset) < 0.01 * scales[1]


def test_composite_parts_come_from_load_composite():
    shape = load_composite("composite/mixed_2", n=1000, seed=4)
    same = load_shape("composite/mixed_2", n=1000, seed=4)
    np.testing.assert_array_equal(shape.points, same.points)
    assert len(shape.part_names) == 4
