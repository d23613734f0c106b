import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from symlib import viz  # noqa: E402
from symlib.space import geodesic, walk  # noqa: E402
from symlib.symmetry import Detection, Symmetry  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _square(n=200, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, n)
    side = rng.integers(0, 4, n)
    pts = np.stack([t, np.ones(n)], axis=1)
    pts[side == 1] = np.stack([t, -np.ones(n)], axis=1)[side == 1]
    pts[side == 2] = np.stack([np.ones(n), t], axis=1)[side == 2]
    pts[side == 3] = np.stack([-np.ones(n), t], axis=1)[side == 3]
    return pts


def test_clip_plane_2d_gives_the_chord_of_the_box():
    seg = viz.clip_plane_to_box(np.array([1.0, 0.0]), 0.25, [-1, -1], [1, 1])
    np.testing.assert_allclose(sorted(seg[:, 1]), [-1, 1])
    np.testing.assert_allclose(seg[:, 0], [0.25, 0.25])
    diag = viz.clip_plane_to_box(np.array([1.0, 1.0]) / np.sqrt(2), 0.0, [-1, -1], [1, 1])
    np.testing.assert_allclose(np.abs(diag), 1.0)
    assert len(viz.clip_plane_to_box(np.array([1.0, 0.0]), 3.0, [-1, -1], [1, 1])) == 0


def test_clip_plane_3d_square_and_hexagon():
    square = viz.clip_plane_to_box(np.array([0.0, 0.0, 1.0]), 0.5, [0, 0, 0], [1, 1, 1])
    assert square.shape == (4, 3)
    np.testing.assert_allclose(square[:, 2], 0.5)
    normal = np.ones(3) / np.sqrt(3)
    hexagon = viz.clip_plane_to_box(normal, 1.5 / np.sqrt(3), [0, 0, 0], [1, 1, 1])
    assert hexagon.shape == (6, 3)
    np.testing.assert_allclose(hexagon @ normal, 1.5 / np.sqrt(3), atol=1e-12)
    # cyclic order: consecutive vertices are joined by box-face edges of equal length
    edges = np.linalg.norm(np.roll(hexagon, -1, axis=0) - hexagon, axis=1)
    np.testing.assert_allclose(edges, edges[0])
    assert len(viz.clip_plane_to_box(normal, 5.0, [0, 0, 0], [1, 1, 1])) == 0


def test_plot_shape_2d_draws_one_line_per_plane_on_the_plane():
    pts = _square()
    planes = [(np.array([1.0, 0.0]), 0.0), (np.array([1.0, 1.0]), 0.0)]
    ax = viz.plot_shape(pts, planes)
    lines = ax.get_lines()
    assert len(lines) == 2
    for line, (normal, offset) in zip(lines, planes, strict=True):
        xy = np.stack(line.get_data(), axis=1)
        np.testing.assert_allclose(xy @ (normal / np.linalg.norm(normal)), offset, atol=1e-9)
    assert len(ax.collections[0].get_offsets()) == len(pts)


def test_plot_shape_colours_supported_points():
    pts = _square()
    support = pts[:, 0] > 0
    ax = viz.plot_shape(pts, [(np.array([1.0, 0.0]), 0.0)], support=support)
    colours = ax.collections[0].get_facecolors()
    red = np.array(to_rgba(viz.PLANE_COLORS[0]))
    is_red = np.all(np.isclose(colours, red), axis=1)
    np.testing.assert_array_equal(is_red, support)
    with pytest.raises(ValueError, match="support"):
        viz.plot_shape(pts, [(np.array([1.0, 0.0]), 0.0)], support=np.ones(3, bool))


def test_plot_shape_3d_draws_translucent_quads_in_the_box():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (300, 3))
    planes = [(np.array([0.0, 0.0, 1.0]), 0.2), (np.array([1.0, 1.0, 0.0]), 0.0)]
    ax = viz.plot_shape(pts, planes)
    quads = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert len(quads) == 2
    assert all(0 < q.get_alpha() < 1 for q in quads)


def test_plot_votes_draws_the_invalid_disc_and_every_vote():
    votes = np.array([[0.5, 0.1], [-0.4, 0.3], [0.0, -0.9]])
    ax = viz.plot_votes(votes, 0.3)
    discs = [p for p in ax.patches if isinstance(p, Circle)]
    assert len(discs) == 1 and discs[0].get_radius() == pytest.approx(0.3)
    np.testing.assert_allclose(ax.collections[0].get_offsets(), votes)
    ax = viz.plot_votes(np.random.default_rng(0).normal(size=(500, 2)), 0.3, bins=20)
    assert ax.images or ax.collections  # hist2d draws a QuadMesh
    with pytest.raises(ValueError, match="votes"):
        viz.plot_votes(np.zeros((4, 3)), 0.3)


def test_plot_density_peaks_at_the_cluster():
    samples = np.random.default_rng(0).normal(loc=(0.5, -0.2), scale=0.05, size=(400, 2))
    ax = viz.plot_density(samples, 0.1, extent=(-1, 1, -1, 1), resolution=81)
    image = ax.images[0].get_array()
    i, j = np.unravel_index(np.argmax(image), image.shape)
    grid = np.linspace(-1, 1, 81)
    assert abs(grid[j] - 0.5) < 0.05 and abs(grid[i] + 0.2) < 0.05
    # a normalized density: it integrates to about 1 over the square
    assert image.sum() * (2 / 80) ** 2 == pytest.approx(1.0, rel=0.05)


def test_plot_geodesic_matches_the_library_and_blanks_the_disc():
    ref = np.array([0.5, 0.2])
    ax = viz.plot_geodesic(ref, 0.3, extent=1.0, resolution=41, colorbar=False)
    image = np.ma.filled(ax.images[0].get_array(), np.nan)
    grid = np.linspace(-1, 1, 41, dtype=np.float32)
    assert np.isnan(image[20, 20])  # the origin
    i, j = 25, 33  # some cell outside the disc
    expected = float(geodesic(np.array([grid[j], grid[i]]), ref.astype(np.float32), 0.3))
    assert image[i, j] == pytest.approx(expected, rel=1e-5)
    # a reference on the circle: -ref is at distance 0 too, so the map has two minima
    on_seam = np.array([0.3, 0.0])
    ax = viz.plot_geodesic(on_seam, 0.3, extent=1.0, resolution=41, colorbar=False)
    image = np.ma.filled(ax.images[0].get_array(), np.nan)
    assert np.nanmin(image[:, :20]) < 0.1 and np.nanmin(image[:, 21:]) < 0.1


def test_seam_point_is_the_first_hit_of_the_sphere():
    x, v = np.array([0.6, 0.25]), np.array([-0.9, -0.2])
    y = viz.seam_point(x, v, 0.3)
    assert np.linalg.norm(y) == pytest.approx(0.3)
    s = (y - x) @ v / (v @ v)
    assert 0 < s < 1 and np.allclose(x + s * v, y)
    assert viz.seam_point(x, np.array([0.1, 0.0]), 0.3) is None  # moving away
    assert viz.seam_point(x, np.array([-0.1, -0.04]), 0.3) is None  # too short to reach it


def test_plot_walk_ends_where_the_library_walk_ends():
    x, v = np.array([0.6, 0.25], np.float32), np.array([-0.9, -0.2], np.float32)
    ax = viz.plot_walk(x, v, 0.3)
    labels = [c.get_label() for c in ax.collections]
    end = ax.collections[labels.index("walk(x, v)")].get_offsets()[0]
    np.testing.assert_allclose(end, np.asarray(walk(x, v, 0.3)), atol=1e-6)
    seam = ax.collections[labels.index("seam point Y")].get_offsets()[0]
    anti = ax.collections[labels.index("-Y (same plane)")].get_offsets()[0]
    np.testing.assert_allclose(anti, -seam)
    assert np.linalg.norm(seam) == pytest.approx(0.3, rel=1e-5)
    ax = viz.plot_walk(x, np.array([0.1, 0.0]), 0.3)  # no crossing: no seam point drawn
    assert "seam point Y" not in [c.get_label() for c in ax.collections]


def test_plot_trajectories_segments_and_seam_jumps():
    rng = np.random.default_rng(0)
    traj = np.cumsum(rng.normal(scale=0.01, size=(6, 4, 2)), axis=0) + 1.0
    ax = viz.plot_trajectories(traj)
    lines = [c for c in ax.collections if isinstance(c, LineCollection)][0]
    assert len(lines.get_segments()) == 5 * 4
    ax = viz.plot_trajectories(traj, start=np.ones((4, 2)))
    lines = [c for c in ax.collections if isinstance(c, LineCollection)][0]
    assert len(lines.get_segments()) == 6 * 4
    jumped = traj.copy()
    jumped[3:, 0] *= -1  # particle 0 crosses the seam between steps 2 and 3
    ax = viz.plot_trajectories(jumped, k=0.3)
    lines = [c for c in ax.collections if isinstance(c, LineCollection)][0]
    assert len(lines.get_segments()) == 5 * 4 - 1
    with pytest.raises(ValueError, match="trajectory"):
        viz.plot_trajectories(np.zeros((3, 2)))


def test_plot_detection_on_a_hand_made_detection():
    pts = _square()
    masks = [pts[:, 0] > 0, pts[:, 1] > 0]
    syms = tuple(Symmetry(normal=np.array(n), offset=0.0, support=0.9, strength=0.9,
                          support_mask=m) for n, m in zip(([1.0, 0.0], [0.0, 1.0]), masks,
                                                          strict=True))
    ax = viz.plot_detection(Detection(symmetries=syms, points=pts))
    assert len(ax.get_lines()) == 2
    assert ax.get_title() == "2 symmetries"
    colours = ax.collections[0].get_facecolors()
    first = np.all(np.isclose(colours, to_rgba(viz.PLANE_COLORS[0])), axis=1)
    np.testing.assert_array_equal(first, masks[0])  # the first plane's colour wins
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["1: support 0.90", "2: support 0.90"]


def test_plot_detection_on_the_mitra_baseline():
    from symlib.baselines import mitra
    from symlib.library import load_shape

    shape = load_shape("letter/A/DejaVu Sans", n=400)
    det = mitra(shape.points, n_pairs=5000, seed=0)
    assert len(det) >= 1
    ax = viz.plot_detection(det, max_planes=1)
    assert len(ax.get_lines()) == 1
    assert ax.get_title().endswith("the strongest 1 drawn") == (len(det) > 1)
    ax = viz.plot_detection(det, max_planes=3)
    assert len(ax.get_lines()) == min(3, len(det))
    # the drawn lines lie on the detected planes (input coordinates)
    for line, sym in zip(ax.get_lines(), det.symmetries, strict=False):
        xy = np.stack(line.get_data(), axis=1)
        np.testing.assert_allclose(xy @ sym.normal, sym.offset, atol=1e-9)


def test_plot_field_draws_one_arrow_per_grid_point_outside_the_disc():
    rng = np.random.default_rng(0)
    votes = rng.normal(scale=0.5, size=(200, 2)).astype(np.float32)
    votes = votes[np.linalg.norm(votes, axis=1) > 0.3]
    ax = viz.plot_field(votes, 0.3, 0.1, extent=1.0, resolution=11)
    (quiver,) = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    g = np.linspace(-1, 1, 11)
    grid = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    assert len(quiver.U) == int((np.linalg.norm(grid, axis=1) >= 0.3).sum())
    assert any(isinstance(p, Circle) for p in ax.patches)
    constant = viz.plot_field(votes, 0.3, 0.1, resolution=5, field_fn=lambda x: np.ones_like(x))
    q = [c for c in constant.collections if c.__class__.__name__ == "Quiver"][0]
    np.testing.assert_allclose(q.U, 1.0)
    assert q.scale == 1.0
    shrunk = viz.plot_field(votes, 0.3, 0.1, resolution=5, field_fn=np.ones_like, shrink=3.0)
    assert [c for c in shrunk.collections if c.__class__.__name__ == "Quiver"][0].scale == 3.0
    with pytest.raises(ValueError, match="votes"):
        viz.plot_field(np.zeros((3, 3)), 0.3, 0.1)


def test_plot_detection_marks_rotation_centres_and_translation_vectors():
    from symlib.shapes import normalize

    pts = np.random.default_rng(0).normal(size=(60, 2))
    rot = Symmetry(normal=None, offset=float("nan"), support=1.0, strength=1.0, kind="rotation",
                   center=np.array([0.5, -0.2]), angle=np.pi / 2)
    move = Symmetry(normal=None, offset=float("nan"), support=0.5, strength=0.5,
                    kind="translation", vector=np.array([1.0, 0.0]))
    det = Detection(symmetries=(rot, move), points=pts, normalization=normalize(pts)[1])
    ax = viz.plot_detection(det)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith("1: rotation 90.0 deg") and "translation" in labels[1]
    offsets = [c.get_offsets() for c in ax.collections]
    assert any(np.allclose(o, [[0.5, -0.2]]) for o in offsets if len(o) == 1)
    plt.close(ax.figure)


def test_plot_detection_says_when_nothing_is_found():
    pts = _square()
    ax = viz.plot_detection(Detection(symmetries=(), points=pts))
    assert ax.get_title() == "no symmetry found"


def test_plot_shape_3d_has_equal_axes_outlined_patches_and_sparse_ticks_on_thin_sides():
    rng = np.random.default_rng(0)
    pts = rng.uniform([-4.0, -0.2, -1.0], [4.0, 0.2, 1.0], (400, 3))  # a thin wall
    ax = viz.plot_shape(pts, [(np.array([1.0, 0.0, 0.0]), 0.0)])
    extents = np.array([np.ptp(getattr(ax, f"get_{a}lim")()) for a in "xyz"])
    aspect = np.asarray(ax.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect.max(), extents / extents.max(), rtol=1e-6)
    assert len(ax.yaxis.get_majorticklocs()) == 1  # the thin side: one tick, no pile of labels
    assert len(ax.xaxis.get_majorticklocs()) >= 3
    (quad,) = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert 0 < quad.get_alpha() < 1
    assert len(ax.get_lines()) == 1  # the patch's outline
