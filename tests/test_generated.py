import collections

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from symlib.generated import (
    KINDS,
    N_GENERATED,
    PREFIX,
    SYMMETRIC_EVERY,
    ExtrudedLetter,
    Primitive,
    build_assembly,
    generated_names,
    letter_pool,
    load_generated,
)
from symlib.support import mirror_support

SAMPLED = list(range(12))  # indices 0, 4 and 8 are symmetric as a whole
N_POINTS = 3000
PLANES_PER_KIND = {"box": 3, "triangular prism": 4, "hexagonal prism": 7, "cylinder": 3}


@pytest.fixture(scope="module")
def assemblies():
    return [build_assembly(i) for i in range(N_GENERATED)]


def spacing(shape):
    """sqrt(surface area / n): the sample spacing, input units."""
    return np.sqrt(shape.mesh.area / len(shape.points))


def reflect(points, normal, offset):
    return points - 2.0 * (points @ normal - offset)[:, None] * normal


def test_names_cover_the_set():
    names = generated_names()
    assert len(names) == N_GENERATED >= 200 and len(set(names)) == len(names)
    assert names[0] == f"{PREFIX}0" and names[-1] == f"{PREFIX}{N_GENERATED - 1}"
    assert generated_names(3) == ["generated/0", "generated/1", "generated/2"]
    with pytest.raises(ValueError, match="^count: "):
        generated_names(N_GENERATED + 1)


@pytest.mark.parametrize("name", [f"generated/{N_GENERATED}", "generated/-1", "generated/x",
                                  "generated/01", "generated/", "composite/boxes_0", 3])
def test_bad_names_are_refused(name):
    with pytest.raises(ValueError, match="^name: "):
        load_generated(name)


def test_every_assembly_is_built_with_consistent_planes(assemblies):
    for i, assembly in enumerate(assemblies):
        k = len(assembly.pieces)
        assert 2 <= k <= 4 and assembly.symmetric == (i % SYMMETRIC_EVERY == 0)
        rotations = assembly.rotations
        np.testing.assert_allclose(rotations @ rotations.transpose(0, 2, 1),
                                   np.broadcast_to(np.eye(3), (k, 3, 3)), atol=1e-9)
        np.testing.assert_allclose(np.linalg.det(rotations), 1.0)
        glob = [p for p in assembly.planes if len(p[2]) == k]
        assert len(glob) == assembly.symmetric
        labels = set()
        for normal, offset, part in assembly.planes:
            assert np.isclose(np.linalg.norm(normal), 1.0)
            if len(part) == 1:
                labels |= set(part)
                # A part's plane passes through its centre.
                assert abs(normal @ assembly.centres[part[0]] - offset) < 1e-9
        assert labels == set(range(k))  # every part has a plane of its own
        if assembly.symmetric:
            normal, offset, _ = glob[0]
            mirrored = reflect(assembly.centres, normal, offset)
            # The mirror maps the set of centres onto itself, each onto an identical part.
            for j, centre in enumerate(mirrored):
                match = np.argmin(np.linalg.norm(assembly.centres - centre, axis=1))
                assert np.linalg.norm(assembly.centres[match] - centre) < 1e-9
                assert assembly.pieces[match] == assembly.pieces[j]
    kinds = collections.Counter(p.kind for a in assemblies for p in a.pieces)
    assert set(kinds) == set(KINDS) and min(kinds.values()) >= 50


def test_parts_list_the_planes_of_their_kind(assemblies):
    for assembly in assemblies:
        counts = collections.Counter(p[2] for p in assembly.planes)
        for label, piece in enumerate(assembly.pieces):
            # A letter: its mid-plane and its one or two table axes.
            expected = PLANES_PER_KIND.get(piece.kind, len(piece.local_planes()))
            if assembly.symmetric:
                # A part on the global plane gives that plane up to the assembly.
                assert counts[(label,)] in (expected - 1, expected), piece.name
            else:
                assert counts[(label,)] == expected, piece.name
        if piece.kind == "letter":
            assert len(piece.local_planes()) in (2, 3)


def test_part_areas_and_sizes_are_exact():
    rng_pieces = [build_assembly(i).pieces for i in range(1, 30)]
    seen = {}
    for pieces in rng_pieces:
        for piece in pieces:
            seen.setdefault(piece.kind, piece)
    assert set(seen) == set(KINDS)
    for piece in seen.values():
        mesh = piece.mesh()
        assert np.isclose(mesh.area, piece.area(), rtol=1e-9), piece.name
        assert np.isclose(np.linalg.norm(mesh.vertices, axis=1).max(), piece.radius())
        extent = np.sort(np.ptp(mesh.vertices, axis=0))
        if piece.kind in ("box", "letter"):
            np.testing.assert_allclose(extent, piece.dimensions(), rtol=1e-9)
        else:  # a prism's nominal width is the diameter of its circumcircle
            assert np.all(extent <= piece.dimensions() + 1e-9)


def test_extruded_letter_walls_are_exactly_symmetric_about_the_mid_plane():
    letter = ExtrudedLetter("A", "DejaVu Sans", 1.5, 0.3)
    assert ("A", "DejaVu Sans") in letter_pool()
    assert all(c != "I" for c, _ in letter_pool()) and ("H", "STIXGeneral") not in letter_pool()
    mesh = letter.mesh()
    assert isinstance(mesh, trimesh.Trimesh) and np.isclose(np.ptp(mesh.vertices[:, 2]), 0.3)
    vertices = mesh.vertices
    flipped = vertices * np.array([1.0, 1.0, -1.0])
    assert cKDTree(vertices).query(flipped)[0].max() < 1e-12
    # The vertical axis of A passes through the outline centre (the origin).
    points = trimesh.sample.sample_surface(mesh, 4000, seed=0)[0]
    eps = 2 * np.sqrt(mesh.area / len(points))
    assert mirror_support(points, np.array([1.0, 0.0, 0.0]), 0.0, eps).mean() > 0.95
    assert letter.scaled(2.0).area() == pytest.approx(4.0 * letter.area())
    assert all(isinstance(p, (Primitive, ExtrudedLetter)) for p in build_assembly(1).pieces)


def test_mirror_pairs_are_exact_mirror_images(assemblies):
    for assembly in assemblies[::SYMMETRIC_EVERY]:
        normal, offset, _ = assembly.planes[0]
        meshes = assembly.meshes()
        names = assembly.part_names
        for j, (piece, mesh) in enumerate(zip(assembly.pieces, meshes, strict=True)):
            on_plane = abs(normal @ assembly.centres[j] - offset) < 1e-9
            if on_plane and piece.kind == "letter":
                continue  # a glyph axis holds to the letter table's tolerance, not exactly
            image = reflect(np.asarray(mesh.vertices), normal, offset)
            # A part on the plane maps onto itself; a pair's parts onto each other.
            partner = j if on_plane else next(
                k for k, p in enumerate(assembly.pieces) if p == piece and k != j)
            assert cKDTree(meshes[partner].vertices).query(image)[0].max() < 1e-9, names[j]
            if not on_plane:
                assert names[max(j, partner)] == f"{piece.name} (mirror)"


@pytest.mark.parametrize("index", SAMPLED)
def test_sampled_assembly_is_deterministic_and_its_planes_hold(index):
    name = f"generated/{index}"
    shape = load_generated(name, n=N_POINTS, seed=0)
    assert shape.dim == 3 and shape.points.shape == (N_POINTS, 3)
    assert set(np.unique(shape.part_labels)) == set(range(len(shape.part_names)))
    again = load_generated(name, n=N_POINTS, seed=0)
    np.testing.assert_array_equal(shape.points, again.points)
    assert [p.to_dict() for p in shape.planes] == [p.to_dict() for p in again.planes]
    other = load_generated(name, n=N_POINTS, seed=1)
    assert not np.allclose(shape.points, other.points)
    assert [p.to_dict() for p in shape.planes] == [p.to_dict() for p in other.planes]

    eps = 2 * spacing(shape)
    symmetric = index % SYMMETRIC_EVERY == 0
    assert len(shape.global_planes) == symmetric
    fraction = np.bincount(shape.part_labels) / N_POINTS
    shares = {}
    for plane in shape.planes:
        part = shape.points[shape.part_mask(plane)]
        assert mirror_support(part, plane.normal, plane.offset, eps).mean() >= 0.9, plane
        assert abs(plane.share - fraction[list(plane.part)].sum()) < 0.04
        if plane.kind == "partial":
            assert len(plane.part) == 1 and 0.1 < plane.share < 0.8
            shares.setdefault(plane.part, set()).add(plane.share)
    assert all(len(s) == 1 for s in shares.values())
    assert np.isclose(sum(s.pop() for s in shares.values()), 1.0)  # every part, once
    for plane in shape.global_planes:
        assert plane.share == 1.0 and plane.part == tuple(range(len(shape.part_names)))
        # Control: tilted by 10 degrees about a point of the plane, it fails.
        foot = plane.normal * plane.offset
        tilted = Rotation.from_rotvec(np.deg2rad(10) * np.linalg.svd(plane.normal[None])[2][1])
        normal = tilted.apply(plane.normal)
        assert mirror_support(shape.points, normal, normal @ foot, eps).mean() < 0.5
