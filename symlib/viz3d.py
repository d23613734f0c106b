"""Interactive 3D views (plotly): a shape's points or mesh with its planes as clipped patches.

Each plane {x : normal . x = offset} is drawn as the translucent polygon where it cuts the
shape's bounding box (`plane_patch`, pure NumPy and tested on its own), so a plane never sticks
out of the shape and its tilt can be read from any side. plotly is imported only when a figure
is built (the ``viewer`` extra: ``pip install -e ".[viewer]"``). In a notebook, set
``plotly.io.renderers.default = "notebook_connected"`` so that plotly.js comes from its CDN and
the saved notebook stays small; `max_points` subsamples the points for the same reason.

Coordinates are whatever the caller passes (input units or normalized units, as long as points
and planes agree).
"""

from __future__ import annotations

import numpy as np

from symlib.validation import check_count, check_number, check_points, check_seed, check_share
from symlib.viz import PLANE_COLORS, clip_plane_to_box, padded_box, planes_in

_INSTALL = 'plotly is needed for the interactive 3D views: pip install -e ".[viewer]"'


def _plotly():
    """plotly.graph_objects, or ImportError saying how to install it."""
    try:
        import plotly.graph_objects as go
    except ImportError as exc:
        raise ImportError(_INSTALL) from exc
    return go


def bounding_box(points, margin=0.05):
    """Corners of the axis-aligned box around `points`, enlarged by `margin` of its extent.

    Parameters
    ----------
    points : array, shape (n, 3)
    margin : float
        A share in [0, 1] of each side's length added on both ends.

    Returns
    -------
    lo, hi : arrays, shape (3,)
    """
    pts = check_points(points, dims=(3,), min_points=1)
    return padded_box(pts, check_share(margin, "margin"))


def plane_patch(normal, offset, lo, hi):
    """The convex polygon where the plane {x : normal . x = offset} cuts the box [lo, hi].

    Parameters
    ----------
    normal : array, shape (3,)
        Need not be unit length (the plane is scaled with it).
    offset : float
    lo, hi : array, shape (3,)
        Opposite corners of the box, lo < hi.

    Returns
    -------
    array, shape (m, 3)
        The vertices in cyclic order, 3 <= m <= 6; m = 0 when the plane misses the box or only
        touches it in an edge or a corner.
    """
    normal = np.asarray(normal, dtype=float).reshape(-1)
    if normal.shape != (3,) or not np.all(np.isfinite(normal)) or not normal.any():
        raise ValueError(f"normal: expected a finite non-zero vector of shape (3,), got {normal}")
    length = np.linalg.norm(normal)
    unit, off = normal / length, check_number(offset, "offset") / length
    lo = check_points(np.reshape(lo, (1, -1)), "lo", dims=(3,), min_points=1)[0]
    hi = check_points(np.reshape(hi, (1, -1)), "hi", dims=(3,), min_points=1)[0]
    if not np.all(lo < hi):
        raise ValueError(f"lo, hi: expected lo < hi in every coordinate, got {lo} and {hi}")
    return clip_plane_to_box(unit, off, lo, hi)


def polygon_area(polygon):
    """Area of a planar polygon given by its vertices in cyclic order.

    Parameters
    ----------
    polygon : array, shape (m, 3)

    Returns
    -------
    float
        0 for fewer than 3 vertices.
    """
    poly = np.asarray(polygon, dtype=float).reshape(-1, 3)
    if len(poly) < 3:
        return 0.0
    return float(0.5 * np.linalg.norm(np.cross(poly, np.roll(poly, -1, axis=0)).sum(axis=0)))


def _mesh_arrays(mesh):
    """(vertices (v, 3), faces (f, 3)) of a trimesh mesh or of such a pair."""
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        vertices, faces = mesh.vertices, mesh.faces
    else:
        try:
            vertices, faces = mesh
        except (TypeError, ValueError):
            raise TypeError("mesh: expected a trimesh mesh or a pair (vertices, faces)") from None
    vertices = check_points(vertices, "mesh vertices", dims=(3,))
    faces = np.asarray(faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise ValueError(f"mesh faces: expected integers of shape (f, 3), got {faces.shape}")
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ValueError("mesh faces: indices out of range of the vertices")
    return vertices, faces


def shape_figure(points, planes=(), support=None, mesh=None, labels=None, title=None,
                 max_points=3000, point_size=2.0, opacity=0.35, margin=0.05, seed=0,
                 height=480):
    """An interactive plotly figure of a 3D shape with its planes as clipped translucent patches.

    Parameters
    ----------
    points : array, shape (n, 3)
        The shape's points; they set the box the planes are clipped to.
    planes : sequence
        Each a pair ``(normal (3,), offset)`` or an object with ``normal`` and ``offset``
        (`symlib.symmetry.Symmetry`).
    support : array of bool, shape (n,) or (len(planes), n), optional
        Points each plane is supported on take its colour (the first plane wins); others grey.
    mesh : trimesh.Trimesh or (vertices, faces), optional
        Drawn as a light grey surface under the points.
    labels : sequence of str, optional
        One legend entry per plane; by default "plane 1", "plane 2", ...
    title : str, optional
    max_points : int
        At most this many points are drawn (a seeded subsample), to keep notebooks small.
    point_size : float
    opacity : float
        Opacity of the plane patches, in [0, 1].
    margin : float
        Box enlargement, a share of each side.
    seed : int
        Seed of the subsample.
    height : int
        Figure height in pixels.

    Returns
    -------
    plotly.graph_objects.Figure

    Raises
    ------
    ImportError
        When plotly is not installed (``pip install -e ".[viewer]"``).
    """
    pts = check_points(points, dims=(3,), min_points=1)
    planes = planes_in(planes, 3)
    max_points = check_count(max_points, "max_points")
    opacity = check_share(opacity, "opacity")
    seed = check_seed(seed)
    height = check_count(height, "height")
    if labels is not None and len(labels) != len(planes):
        raise ValueError(f"labels: expected {len(planes)} labels, got {len(labels)}")
    colours = np.full(len(pts), "#8c8c8c", dtype=object)
    if support is not None:
        mask = np.asarray(support, dtype=bool)
        mask = mask[None] if mask.ndim == 1 else mask
        if mask.ndim != 2 or mask.shape[1] != len(pts) or mask.shape[0] > max(len(planes), 1):
            raise ValueError(f"support: expected shape (n,) or ({len(planes)}, {len(pts)}), "
                             f"got {np.shape(support)}")
        for i in range(mask.shape[0] - 1, -1, -1):
            colours[mask[i]] = _hex(PLANE_COLORS[i % len(PLANE_COLORS)])
    go = _plotly()
    lo, hi = bounding_box(pts, margin)
    keep = np.arange(len(pts))
    if len(pts) > max_points:
        keep = np.sort(np.random.default_rng(seed).choice(len(pts), max_points, replace=False))
    traces = []
    if mesh is not None:
        vertices, faces = _mesh_arrays(mesh)
        traces.append(go.Mesh3d(x=vertices[:, 0], y=vertices[:, 1], z=vertices[:, 2],
                                i=faces[:, 0], j=faces[:, 1], k=faces[:, 2], color="#d9d9d9",
                                opacity=0.5, name="mesh", hoverinfo="skip"))
    traces.append(go.Scatter3d(x=pts[keep, 0], y=pts[keep, 1], z=pts[keep, 2], mode="markers",
                               marker=dict(size=point_size, color=list(colours[keep])),
                               name="points", hoverinfo="skip"))
    for i, (normal, offset) in enumerate(planes):
        poly = clip_plane_to_box(normal, offset, lo, hi)
        if len(poly) < 3:
            continue
        fan = np.arange(1, len(poly) - 1)
        colour = _hex(PLANE_COLORS[i % len(PLANE_COLORS)])
        traces.append(go.Mesh3d(x=poly[:, 0], y=poly[:, 1], z=poly[:, 2], i=np.zeros_like(fan),
                                j=fan, k=fan + 1, color=colour, opacity=opacity,
                                name=labels[i] if labels is not None else f"plane {i + 1}",
                                showlegend=True, hoverinfo="name"))
    fig = go.Figure(traces)
    side = hi - lo
    fig.update_layout(
        title=title, height=height, margin=dict(l=0, r=0, t=40 if title else 10, b=0),
        legend=dict(itemsizing="constant"),
        scene=dict(aspectmode="manual",
                   aspectratio=dict(zip("xyz", (float(s) for s in side / side.max()), strict=True)),
                   xaxis=dict(range=[lo[0], hi[0]], nticks=4),
                   yaxis=dict(range=[lo[1], hi[1]], nticks=4),
                   zaxis=dict(range=[lo[2], hi[2]], nticks=4)))
    return fig


def detection_figure(det, max_planes=3, **kw):
    """`shape_figure` of a `symlib.symmetry.Detection`: its points, strongest planes, regions.

    Parameters
    ----------
    det : Detection
        A 3D reflection detection; planes are in the units of ``det.points``.
    max_planes : int
        Draw the strongest `max_planes` planes.
    **kw
        Passed to `shape_figure` (``mesh``, ``title``, ``max_points``, ...).

    Returns
    -------
    plotly.graph_objects.Figure
    """
    max_planes = check_count(max_planes, "max_planes", minimum=0)
    syms = list(det.symmetries)[:max_planes]
    masks = [s.region_mask if s.region_mask is not None else s.support_mask for s in syms]
    support = None
    if syms and all(m is not None for m in masks):
        support = np.stack([np.asarray(m, dtype=bool) for m in masks])
    labels = [f"{i + 1}: support {s.support:.2f}, region {s.strength:.2f}"
              for i, s in enumerate(syms)]
    if "title" not in kw:
        n = len(det.symmetries)
        kw["title"] = ("no symmetry found" if n == 0 else
                       f"{n} plane{'s' if n != 1 else ''}, the strongest {len(syms)} drawn")
    return shape_figure(det.points, syms, support=support, labels=labels, **kw)


def _hex(colour):
    from matplotlib.colors import to_hex

    return to_hex(colour)
