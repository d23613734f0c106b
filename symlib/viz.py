"""Plotting for the course and for results: shapes with their planes, votes, the premetric, walks.

Every function draws with matplotlib, takes an optional `ax` (a new figure is made when it is
None) and returns the Axes it drew on, so a notebook can call it once with defaults and then wrap
it with ``ipywidgets.interact``. Nothing here changes global matplotlib state; headless runs use
``MPLBACKEND=Agg``.

Coordinates are whatever the caller passes: shapes and planes in input units (or normalized units,
as long as both agree), votes, particles and trajectories in the units of the transformation
space (normalized shape units, paper Section 3.2).
"""

from __future__ import annotations

import numpy as np

from symlib.planes import as_planes
from symlib.validation import check_positive

PLANE_COLORS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown",
                "tab:pink", "tab:olive", "tab:cyan")
"""Colours of the first planes; later planes cycle through them."""


def _axes(ax, dim=2, figsize=(4.5, 4.5)):
    """Return `ax`, or the Axes of a new figure (3D axes when dim == 3)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=figsize)
    if dim == 3:
        return fig.add_subplot(projection="3d")
    return fig.add_subplot()


def _as_points(points, name="points"):
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name}: expected shape (n, 2) or (n, 3), got {arr.shape}")
    return arr


def planes_in(planes, dim):
    """The planes as (unit normal (dim,), offset) pairs (`symlib.planes.as_planes`' forms)."""
    return [(row[:-1], float(row[-1])) for row in as_planes(planes, "planes", dims=dim)]


def padded_box(points, margin):
    """Corners (lo, hi) of the axis-aligned box around `points`, grown by `margin` of each side.

    Each side grows by `margin` times its length on both ends (a side of zero length counts as
    1e-9 long).
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = margin * np.maximum(hi - lo, 1e-9)
    return lo - pad, hi + pad


def clip_plane_to_box(normal, offset, lo, hi):
    """Polygon where the plane {x : normal . x = offset} cuts an axis-aligned box.

    Parameters
    ----------
    normal : array, shape (d,)
        Unit normal, d = 2 or 3.
    offset : float
    lo, hi : array, shape (d,)
        Opposite corners of the box.

    Returns
    -------
    array, shape (m, d)
        In 2D the two end points of the clipped line (m = 2); in 3D the vertices of the convex
        polygon in cyclic order (3 <= m <= 6). m = 0 when the plane misses the box.
    """
    normal = np.asarray(normal, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    d = len(normal)
    corners = np.array(np.meshgrid(*[(lo[i], hi[i]) for i in range(d)], indexing="ij"))
    corners = corners.reshape(d, -1).T
    hits = []
    # every box edge joins two corners that differ in one coordinate
    for a in range(len(corners)):
        for b in range(a + 1, len(corners)):
            if np.count_nonzero(corners[a] != corners[b]) != 1:
                continue
            fa, fb = corners[a] @ normal - offset, corners[b] @ normal - offset
            if fa == 0:
                hits.append(corners[a])
            if fa * fb < 0:
                hits.append(corners[a] + fa / (fa - fb) * (corners[b] - corners[a]))
            if fb == 0:
                hits.append(corners[b])
    if not hits:
        return np.zeros((0, d))
    hits = np.unique(np.round(np.array(hits), 12), axis=0)
    if d == 2:
        if len(hits) < 2:
            return np.zeros((0, 2))
        along = np.array([-normal[1], normal[0]])
        t = hits @ along
        return hits[[np.argmin(t), np.argmax(t)]]
    if len(hits) < 3:
        return np.zeros((0, 3))
    centre = hits.mean(axis=0)
    e1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    angle = np.arctan2((hits - centre) @ e2, (hits - centre) @ e1)
    return hits[np.argsort(angle)]


def plot_shape(points, planes=(), support=None, ax=None, margin=0.08, point_size=4.0,
               alpha_plane=0.25, labels=None):
    """Draw a shape with its reflection lines (2D) or planes (3D).

    Parameters
    ----------
    points : array, shape (n, d), d = 2 or 3
    planes : sequence
        Each a pair ``(normal (d,), offset)`` or an object with ``normal`` and ``offset``
        (`symlib.symmetry.Symmetry`, `symlib.parts.Plane`); the plane is
        {x : normal . x = offset}, in the units of `points`. Lines and planes are clipped to the
        bounding box of the points enlarged by `margin`; 3D planes are translucent quads.
    support : array of bool, shape (n,) or (len(planes), n), optional
        Which points each plane is supported on; supported points take the plane's colour (the
        first plane's colour wins where supports overlap), the others stay grey.
    ax : matplotlib Axes, optional
        3D axes for 3D points.
    margin : float
        Box enlargement, a fraction of the extent.
    point_size : float
    alpha_plane : float
        Opacity of the 3D quads.
    labels : sequence of str, optional
        Legend entries, one per plane.

    Returns
    -------
    matplotlib Axes
    """
    pts = _as_points(points)
    dim = pts.shape[1]
    ax = _axes(ax, dim)
    planes = planes_in(planes, dim)
    colours = np.full(len(pts), "0.55", dtype=object)
    if support is not None:
        mask = np.asarray(support, dtype=bool)
        if mask.ndim == 1:
            mask = mask[None]
        if mask.shape[1] != len(pts) or mask.shape[0] > max(len(planes), 1):
            raise ValueError(f"support: expected shape (n,) or ({len(planes)}, {len(pts)}), "
                             f"got {np.shape(support)}")
        for i in range(mask.shape[0] - 1, -1, -1):
            colours[mask[i]] = PLANE_COLORS[i % len(PLANE_COLORS)]
    colours = list(colours)
    lo, hi = padded_box(pts, margin)
    if dim == 2:
        ax.scatter(pts[:, 0], pts[:, 1], s=point_size, c=colours, linewidths=0)
        for i, (normal, offset) in enumerate(planes):
            seg = clip_plane_to_box(normal, offset, lo, hi)
            if len(seg):
                ax.plot(seg[:, 0], seg[:, 1], color=PLANE_COLORS[i % len(PLANE_COLORS)], lw=2,
                        label=None if labels is None else labels[i])
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
    else:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=point_size, c=colours, linewidths=0)
        for i, (normal, offset) in enumerate(planes):
            poly = clip_plane_to_box(normal, offset, lo, hi)
            if len(poly):
                colour = PLANE_COLORS[i % len(PLANE_COLORS)]
                quad = Poly3DCollection([poly], alpha=alpha_plane, facecolor=colour,
                                        edgecolor="none", label=None if labels is None else
                                        labels[i])
                ax.add_collection3d(quad)
                ring = np.vstack([poly, poly[:1]])
                ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color=colour, lw=1.2, alpha=0.9)
        _equal_3d_axes(ax, lo, hi)
    if labels is not None and planes:
        if dim == 2:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small",
                      frameon=False)
        else:
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.02), fontsize="small",
                      frameon=False, ncol=1)
    return ax


def _equal_3d_axes(ax, lo, hi):
    """Equal scales on the three axes of the box [lo, hi], with ticks that do not collide.

    The number of ticks on an axis follows its share of the longest side, so a thin side gets
    one tick at its middle instead of a stack of overlapping labels.
    """
    from matplotlib.ticker import FixedLocator, MaxNLocator

    side = hi - lo
    for i, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        getattr(ax, f"set_{'xyz'[i]}lim")(lo[i], hi[i])
        bins = int(np.clip(np.floor(4 * side[i] / side.max()), 1, 4))
        if bins == 1:
            mid = 0.5 * (lo[i] + hi[i])
            step = 10.0 ** np.floor(np.log10(max(side[i], 1e-12)))
            axis.set_major_locator(FixedLocator([np.round(mid / step) * step]))
        else:
            axis.set_major_locator(MaxNLocator(nbins=bins))
    ax.tick_params(labelsize="small", pad=0)
    ax.set_box_aspect(side, zoom=1.1)


def plot_detection(det, ax=None, max_planes=None, **kw):
    """Draw a `symlib.symmetry.Detection`: its points, planes and supported points.

    Parameters
    ----------
    det : Detection
        Planes are in input coordinates, like ``det.points``.
    ax : matplotlib Axes, optional
    max_planes : int, optional
        Draw only the strongest planes.
    **kw
        Passed to :func:`plot_shape`.

    Returns
    -------
    matplotlib Axes
    """
    syms = list(det.symmetries)[:max_planes]
    masks = [s.region_mask if s.region_mask is not None else s.support_mask for s in syms]
    support = None
    if syms and all(m is not None for m in masks):
        support = np.stack([np.asarray(m, dtype=bool) for m in masks])
    labels = [f"{i + 1}: {_describe(s)}support {s.support:.2f}" for i, s in enumerate(syms)]
    planes = [s for s in syms if getattr(s, "kind", "reflection") == "reflection"]
    if len(planes) == len(syms):
        ax = plot_shape(det.points, syms, support=support, ax=ax, labels=labels or None, **kw)
    else:
        ax = plot_shape(det.points, (), support=support[:1] if support is not None else None,
                        ax=ax, **kw)
        _plot_motions(ax, det.points, syms, labels)
    n = len(det.symmetries)
    title = f"{n} symmetr{'y' if n == 1 else 'ies'}"
    if n == 0:
        title = "no symmetry found"
    elif len(syms) < n:
        title = f"{title}, the strongest {len(syms)} drawn"
    ax.set_title(title, fontsize="medium")
    return ax


def _describe(sym):
    """A short label of a rotation or translation ("" for a reflection)."""
    if sym.kind == "rotation":
        return f"rotation {np.degrees(sym.angle):.1f} deg, "
    if sym.kind == "translation":
        return f"translation |t| {np.linalg.norm(sym.vector):.3g}, "
    return ""


def _plot_motions(ax, points, syms, labels):
    """Mark rotation centres (2D) or axes (3D) and translation vectors over a drawn shape."""
    pts = _as_points(points)
    dim = pts.shape[1]
    centre = pts.mean(axis=0)
    extent = float(np.max(pts.max(axis=0) - pts.min(axis=0)))
    for i, (sym, label) in enumerate(zip(syms, labels, strict=True)):
        colour = PLANE_COLORS[i % len(PLANE_COLORS)]
        if sym.kind == "rotation":
            c = np.asarray(sym.center, dtype=float)
            if dim == 2:
                ax.scatter([c[0]], [c[1]], s=60, marker="+", color=colour, label=label, zorder=5)
            else:
                axis = np.asarray(sym.axis, dtype=float)
                seg = np.stack([c - 0.6 * extent * axis, c + 0.6 * extent * axis])
                ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=colour, lw=2, label=label)
        elif sym.kind == "translation":
            v = np.asarray(sym.vector, dtype=float)
            ends = np.stack([centre, centre + v])
            ax.plot(*ends.T, color=colour, lw=2, label=label)
            ax.scatter(*ends[1:].T, color=colour, s=20)
    if syms:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)


def _invalid_disc(ax, k, colour="0.85"):
    import matplotlib.patches as mpatches

    ax.add_patch(mpatches.Circle((0.0, 0.0), k, facecolor=colour, edgecolor="k", lw=1,
                                 zorder=3, label=f"invalid disc, radius k = {k:g}"))


def plot_votes(votes, k, ax=None, extent=None, bins=None, point_size=2.0, alpha=0.3,
               particles=None):
    """Draw votes in the 2D reflection space, with the invalid disc |T| < k.

    Parameters
    ----------
    votes : array, shape (m, 2)
        Points T = n (sign(l) k + l) of the reflection space (paper eq. sym_emb).
    k : float
        Radius of the invalid disc.
    ax : matplotlib Axes, optional
    extent : float, optional
        Half-width of the square drawn; default just beyond the farthest vote.
    bins : int, optional
        If given, a 2D histogram with this many bins per side instead of a scatter plot (better
        for many votes).
    point_size, alpha : float
        Scatter style.
    particles : array, shape (p, 2), optional
        Drawn on top as black crosses.

    Returns
    -------
    matplotlib Axes
    """
    votes = np.asarray(votes, dtype=float)
    if votes.ndim != 2 or votes.shape[1] != 2:
        raise ValueError(f"votes: expected shape (m, 2), got {votes.shape}")
    ax = _axes(ax)
    if extent is None:
        extent = 1.05 * max(float(np.abs(votes).max(initial=0.0)), 1.5 * k)
    if bins:
        ax.hist2d(votes[:, 0], votes[:, 1], bins=bins, range=[[-extent, extent]] * 2,
                  cmap="magma_r", cmin=1)
    else:
        ax.scatter(votes[:, 0], votes[:, 1], s=point_size, alpha=alpha, color="tab:blue",
                   linewidths=0)
    _invalid_disc(ax, k)
    if particles is not None:
        part = np.asarray(particles, dtype=float)
        ax.scatter(part[:, 0], part[:, 1], marker="x", color="k", s=25, zorder=4)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("$T_1$")
    ax.set_ylabel("$T_2$")
    return ax


def plot_density(samples, kernel_size, ax=None, extent=None, resolution=120, particles=None):
    """Heat map of the Gaussian kernel density estimate of 2D samples (paper Section 3.1).

    P(x) = 1 / (m pi sigma^2) sum_i exp(-|x - y_i|^2 / sigma^2), the kernel of paper eq.
    langevin-dynamic and of `symlib.langevin` (a normal density of standard deviation
    sigma / sqrt(2) per axis), drawn with the samples on top.

    Parameters
    ----------
    samples : array, shape (m, 2)
    kernel_size : float
        sigma, in the units of the samples.
    ax : matplotlib Axes, optional
    extent : tuple (xmin, xmax, ymin, ymax), optional
        Default: the samples' bounding box enlarged by 3 sigma.
    resolution : int
        Grid cells per side.
    particles : array, shape (p, 2), optional
        Drawn as black crosses.

    Returns
    -------
    matplotlib Axes
    """
    y = np.asarray(samples, dtype=float)
    if y.ndim != 2 or y.shape[1] != 2:
        raise ValueError(f"samples: expected shape (m, 2), got {y.shape}")
    kernel_size = check_positive(kernel_size, "kernel_size")
    ax = _axes(ax)
    if extent is None:
        lo, hi = y.min(axis=0) - 3 * kernel_size, y.max(axis=0) + 3 * kernel_size
        extent = (lo[0], hi[0], lo[1], hi[1])
    gx = np.linspace(extent[0], extent[1], resolution)
    gy = np.linspace(extent[2], extent[3], resolution)
    grid = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2).astype(np.float32)
    samples = y.astype(np.float32)
    density = np.zeros(len(grid))
    g2 = (grid**2).sum(axis=1)[:, None]
    for start in range(0, len(samples), 512):  # bounded memory: (cells, 512) at a time
        part = samples[start:start + 512]
        d2 = np.maximum(g2 + (part**2).sum(axis=1)[None] - 2.0 * grid @ part.T, 0.0)
        density += np.exp(-d2 / np.float32(kernel_size**2)).sum(axis=1)
    density /= len(y) * np.pi * kernel_size**2
    ax.imshow(density.reshape(resolution, resolution), origin="lower", extent=extent,
              cmap="viridis", aspect="equal")
    ax.scatter(y[:, 0], y[:, 1], s=1.5, color="w", alpha=0.4, linewidths=0)
    if particles is not None:
        part = np.asarray(particles, dtype=float)
        ax.scatter(part[:, 0], part[:, 1], marker="x", color="tab:red", s=25)
    ax.set_title(f"kernel density, $\\sigma$ = {kernel_size:g}")
    return ax


def plot_geodesic(reference, k, through="paper", ax=None, extent=None, resolution=200,
                  colorbar=True):
    """Heat map of the premetric d(reference, x) over the 2D reflection space (paper Fig. geodesic).

    Parameters
    ----------
    reference : array, shape (2,)
        The reference point (|reference| >= k), drawn in black; its antipode -reference (the same
        family of planes seen from the other side of the origin) in white.
    k : float
        Radius of the invalid disc; cells inside it are left blank.
    through : {"paper", "valid", "fixed"}
        Which through term (`symlib.space`).
    ax : matplotlib Axes, optional
    extent : float, optional
        Half-width of the square; default max(2.2 k, 1.3 |reference|).
    resolution : int
        Grid cells per side (200 takes well under a second; use about 80 for widgets).
    colorbar : bool

    Returns
    -------
    matplotlib Axes
    """
    from symlib.space import geodesic

    ref = np.asarray(reference, dtype=np.float32).reshape(-1)
    if ref.shape != (2,):
        raise ValueError(f"reference: expected shape (2,), got {ref.shape}")
    ax = _axes(ax)
    if extent is None:
        extent = max(2.2 * k, 1.3 * float(np.linalg.norm(ref)))
    g = np.linspace(-extent, extent, resolution, dtype=np.float32)
    grid = np.stack(np.meshgrid(g, g), axis=-1)
    dist = np.asarray(geodesic(grid, ref, k, through=through), dtype=float)
    dist[np.linalg.norm(grid, axis=-1) < k] = np.nan
    im = ax.imshow(dist, origin="lower", extent=(-extent, extent, -extent, extent),
                   cmap="RdYlBu_r", aspect="equal")
    ax.contour(g, g, dist, levels=12, colors="k", linewidths=0.4, alpha=0.5)
    _invalid_disc(ax, k, colour="w")
    ax.scatter(*ref, color="k", s=40, zorder=5, label="reference x")
    ax.scatter(*(-ref), color="w", edgecolor="k", s=40, zorder=5, label="-x")
    ax.set_title(f"d(x, .), through = {through!r}")
    if colorbar:
        ax.figure.colorbar(im, ax=ax, shrink=0.8, label="premetric distance")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize="x-small",
              frameon=False)
    return ax


def seam_point(x, v, k):
    """First point where the straight move x + s v (0 <= s <= 1) meets the sphere |T| = k.

    Parameters
    ----------
    x, v : array, shape (d,)
        Start (|x| >= k) and displacement.
    k : float

    Returns
    -------
    array, shape (d,) or None
        The seam point Y (|Y| = k), or None when the segment stays outside the open ball.
    """
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    a, b, c = v @ v, 2 * x @ v, x @ x - k * k
    disc = b * b - 4 * a * c
    if a == 0 or disc <= 0 or b >= 0:
        return None
    s = (-b - np.sqrt(disc)) / (2 * a)
    return x + s * v if 0 <= s < 1 else None


def plot_walk(x, v, k, ax=None, extent=None):
    """Draw one move on the 2D reflection space across the seam (paper Fig. step, Algorithm 3).

    Shows the start x, the straight move x + v (dashed, it would enter the invalid disc), the seam
    point Y where it meets |T| = k, the glued point -Y, and the continuation from -Y to
    ``symlib.space.walk(x, v, k)``.

    Parameters
    ----------
    x, v : array, shape (2,)
        Start and displacement, in the units of the space.
    k : float
    ax : matplotlib Axes, optional
    extent : float, optional
        Half-width of the square; default fits every drawn point.

    Returns
    -------
    matplotlib Axes
    """
    from symlib.space import walk

    x = np.asarray(x, dtype=np.float32).reshape(-1)
    v = np.asarray(v, dtype=np.float32).reshape(-1)
    if x.shape != (2,) or v.shape != (2,):
        raise ValueError(f"x, v: expected shape (2,), got {x.shape} and {v.shape}")
    end = np.asarray(walk(x, v, k), dtype=float)
    seam = seam_point(x, v, k)
    ax = _axes(ax)
    _invalid_disc(ax, k)
    straight = x + v
    ax.annotate("", straight, x, arrowprops=dict(arrowstyle="->", ls="--", color="0.5"))
    ax.scatter(*x, color="k", zorder=5, label="x")
    ax.scatter(*straight, color="0.5", marker="x", zorder=5, label="x + v (straight)")
    drawn = [x, straight, end]
    if seam is not None:
        ax.plot(*np.stack([x, seam]).T, color="tab:blue", lw=2, zorder=4)
        ax.plot(*np.stack([seam, -seam]).T, color="tab:blue", lw=0.8, ls=":", zorder=4)
        ax.plot(*np.stack([-seam, end]).T, color="tab:blue", lw=2, zorder=4,
                label="walk: to Y, on from -Y")
        ax.scatter(*seam, color="tab:orange", zorder=6, label="seam point Y")
        ax.scatter(*(-seam), color="tab:orange", marker="s", zorder=6, label="-Y (same plane)")
        drawn.append(seam)
    else:
        ax.plot(*np.stack([x, end]).T, color="tab:blue", lw=2, zorder=4, label="walk")
    ax.scatter(*end, color="tab:red", zorder=6, label="walk(x, v)")
    if extent is None:
        extent = 1.15 * max(max(float(np.abs(p).max()) for p in drawn), k)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small", frameon=False)
    return ax


def plot_trajectories(trajectory, votes=None, k=None, ax=None, max_particles=None, start=None,
                      line_alpha=0.7):
    """Draw particle paths in a 2D space, start to end.

    Parameters
    ----------
    trajectory : array, shape (s, p, 2)
        Positions of p particles at s recorded steps (``LangevinResult.trajectory``).
    votes : array, shape (m, 2), optional
        Drawn faintly underneath.
    k : float, optional
        If given, the invalid disc of the reflection space is drawn. A path that crosses the seam
        jumps to the antipode; such jumps are not drawn as lines.
    ax : matplotlib Axes, optional
    max_particles : int, optional
        Draw only the first particles.
    start : array, shape (p, 2), optional
        Positions before the first recorded step (the initial particles), prepended to the paths.
    line_alpha : float
        Opacity of the paths (lower it for long, noisy runs).

    Returns
    -------
    matplotlib Axes
    """
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 3 or traj.shape[2] != 2:
        raise ValueError(f"trajectory: expected shape (s, p, 2), got {traj.shape}")
    if start is not None:
        traj = np.concatenate([np.asarray(start, dtype=float)[None], traj])
    traj = traj[:, :max_particles]
    ax = _axes(ax)
    if votes is not None:
        vv = np.asarray(votes, dtype=float)
        ax.scatter(vv[:, 0], vv[:, 1], s=1.5, color="tab:blue", alpha=0.25, linewidths=0)
    if k is not None:
        _invalid_disc(ax, k)
    segs = np.stack([traj[:-1], traj[1:]], axis=2)  # (s - 1, p, 2 points, 2)
    if k is not None:
        # a seam crossing moves a particle to the other side of the origin in one step
        keep = np.linalg.norm(segs[:, :, 1] - segs[:, :, 0], axis=-1) < 1.5 * k
        segs = segs[keep]
    else:
        segs = segs.reshape(-1, 2, 2)
    from matplotlib.collections import LineCollection

    ax.add_collection(LineCollection(segs, colors="0.3", linewidths=0.6, alpha=line_alpha))
    ax.scatter(traj[0, :, 0], traj[0, :, 1], s=12, color="tab:green", label="start", zorder=4)
    ax.scatter(traj[-1, :, 0], traj[-1, :, 1], s=25, marker="x", color="tab:red", label="end",
               zorder=5)
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize="small")
    return ax


def plot_field(votes, k, sigma, ax=None, extent=None, resolution=21, field_fn=None, shrink=1.0):
    """Quiver plot of the Langevin field g_sigma over the 2D reflection space (paper Sec. 3.3).

    Parameters
    ----------
    votes : array, shape (m, 2)
        Votes of the reflection space, drawn faintly underneath.
    k : float
        Radius of the invalid disc; grid points inside it get no arrow.
    sigma : float
        Noise level of the field (normalized units).
    ax : matplotlib Axes, optional
    extent : float, optional
        Half-width of the square; default just beyond the farthest vote.
    resolution : int
        Arrows per side.
    field_fn : callable, optional
        ``field_fn(x (p, 2)) -> (p, 2)``; default ``symlib.langevin.field`` on
        ``ReflectionSpace(2, k)`` against `votes`.
    shrink : float
        Arrows are drawn ``shrink`` times shorter than the move g_sigma(x) (1: to scale).

    Returns
    -------
    matplotlib Axes
    """
    votes = np.asarray(votes, dtype=np.float32)
    if votes.ndim != 2 or votes.shape[1] != 2:
        raise ValueError(f"votes: expected shape (m, 2), got {votes.shape}")
    if field_fn is None:
        from symlib.langevin import field
        from symlib.space import ReflectionSpace

        space = ReflectionSpace(2, k)

        def field_fn(x):
            return field(space, x, votes, sigma)

    ax = _axes(ax)
    if extent is None:
        extent = 1.05 * max(float(np.abs(votes).max(initial=0.0)), 1.5 * k)
    g = np.linspace(-extent, extent, resolution, dtype=np.float32)
    grid = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    grid = grid[np.linalg.norm(grid, axis=1) >= k]
    vec = np.asarray(field_fn(grid), dtype=float)
    ax.scatter(votes[:, 0], votes[:, 1], s=1.5, color="tab:blue", alpha=0.25, linewidths=0)
    _invalid_disc(ax, k)
    ax.quiver(grid[:, 0], grid[:, 1], vec[:, 0], vec[:, 1], angles="xy", scale_units="xy",
              scale=float(shrink), width=0.004, color="k", zorder=4)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_title(f"field $g_\\sigma$, $\\sigma$ = {sigma:g}")
    return ax
