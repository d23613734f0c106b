"""The fast engine: the Langevin field over the votes that can matter, found anew every step.

``engine="exact"`` evaluates every particle against every vote (in blocks of votes, with a
streaming softmax, so memory stays bounded for 10^6 votes). ``engine="fast"`` evaluates the same
field over the votes that can matter, found anew at every step:

* the votes are cut once into spatially compact blocks of 64 (`vote_blocks`: the leaves of a
  k-d tree with proportional splits) with their bounding boxes, grouped by eights into
  superblocks (subtrees of that tree);
* a vote matters to a particle x while d^2 <= d_min^2 + (cutoff sigma)^2, i.e. while its weight is
  at least e^-cutoff^2 = e^-16 of the nearest vote's (cutoff = 4). The nearest block of the
  previous step gives D >= d_min, and since d(x, y) >= min(|x - y|, |x + y|) (see
  `symlib.space`), every vote that matters lies in a block whose box is within
  R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x. On the reflection space a block near -x must
  also pass d >= (|x| - k) + (|y| - k), the bound of any path through the seam;
* a block near x only, every segment to which clears the invalid ball (`_sees_straight`), is
  evaluated with the straight kernel (the premetric is |x - y| there, and the field term is
  y - x: mean-shift). The straight blocks are most of the work (84% of the pairs on a 2D
  glyph, 54% on the 3D table) at a quarter of the cost of a through-term pair. Of the others,
  a block near x only gets the outside term alone and a block near -x only the through term alone
  (the other term exceeds R there), so XLA never evaluates Alhazen's problem, or the arc
  around the ball, where it cannot matter; a block near both (rare) gets the full premetric;
* the blocks are found in two rounds, the superblocks within R first and then their blocks
  (200 x 98 + 3,300 x 8 box tests per step on a 2D glyph instead of 200 x 784); the pairs are
  listed kind after kind with one prefix count and evaluated in chunks; a step whose list
  overflows is redone with a larger capacity, so the truncation is the only approximation.

No neighbour list outlives its step, so there are no skins to tune; only a capacity overflow
costs a segment of steps twice. The particles walk in two groups, each in its own thread with
its own lists (`PARTICLE_GROUPS`): one walk's steps wait on each other, and the groups keep both
cores of a small machine busy. Arrays are kept component-major ((d, m) rather than (m, d)):
XLA vectorizes a loop per coordinate far better than a trailing axis of 2 or 3. Its speed
against the exact engine is measured by ``python benchmarks/bench_detect.py``
(`results/bench_detect.txt`).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from symlib.blocks import _box_gap2, _origin_gap, pad_blocks, vote_blocks
from symlib.field import _noise, _step

_SCAN_WIDTH = 64


def _running_count(flags):
    """Inclusive prefix sum of a flat bool array, shape (n,) int32.

    ``jnp.cumsum`` of 2 x 10^5 flags costs about a millisecond on 2 CPU cores, more than the
    field's cheapest chunk; here rows of 64 flags, and then rows of 64 row totals, are summed by
    products with a triangular matrix (exact: the sums stay below 2^12), leaving a cumsum of
    n / 4096 totals (0.5 ms).
    """
    n = flags.shape[0]
    w = _SCAN_WIDTH
    rows = -(-n // (w * w)) * w
    padded = jnp.zeros(rows * w, jnp.float32).at[:n].set(flags.astype(jnp.float32))
    tri = jnp.triu(jnp.ones((w, w), jnp.float32))
    within = (padded.reshape(rows, w) @ tri).astype(jnp.int32)  # prefix within a row
    totals = within[:, -1]
    inner = (totals.reshape(-1, w).astype(jnp.float32) @ tri).astype(jnp.int32)
    outer = jnp.cumsum(inner[:, -1]) - inner[:, -1]
    before = (inner + outer[:, None]).reshape(-1) - totals  # rows' totals before each row
    return (within + before[:, None]).reshape(-1)[:n]


def _materialized(a, count):
    """Non-negative ints `a`, computed once: XLA fuses a producer into each of its consumers.

    Neither `jax.lax.optimization_barrier` (gone before fusion on the CPU) nor a loop that
    passes `a` through unchanged (simplified away) stops that; a loop of data-dependent trip
    count (1, as ``count`` >= 0) whose body XLA cannot prove to be the identity does, since a
    loop's result is materialized.
    """
    floor = jnp.minimum(count, 0) - 1  # -1
    return jax.lax.fori_loop(0, floor + 2, lambda _, v: jnp.maximum(v, floor), a)


def _list_pairs(mask, size):
    """The first `size` true entries of a (p, m) mask in row-major order, as (row, column).

    Equivalent to ``jnp.nonzero(mask, size=size)`` at a third of its cost on the CPU (a prefix
    count by `_running_count`, then one scatter). Returns ``(rows, cols, used, count)``, each of
    the first three shape (size,): unused slots hold row p - 1 and column 0, so the rows stay
    sorted.
    """
    p, m = mask.shape
    flags = mask.reshape(-1)
    rank = _running_count(flags)
    slot = jnp.where(flags, rank - 1, size)
    index = jnp.full((size,), (p - 1) * m, jnp.int32).at[slot].set(
        jnp.arange(p * m, dtype=jnp.int32), mode="drop")
    count = rank[-1]
    used = jnp.arange(size) < count
    return index // m, jnp.where(used, index % m, 0), used, count


def _ball_radius(space):
    """The radius of the space's invalid ball, where the fast engine may use it to cull.

    A space that declares ``ball_radius`` (`symlib.space.ReflectionSpace`: k) promises two facts
    of its premetric's terms: the through term is >= (|x| - k) + (|y| - k) (each leg of a path
    through the seam runs from a point to the sphere), and the outside term is |x - y| wherever
    the segment x -> y clears the ball (`_sees_straight` tests that for whole boxes).
    """
    radius = getattr(space, "ball_radius", None)
    return None if radius is None else float(radius)


def _straight_kernel(xs, ys):
    """Squared distance and displacement y - x: the premetric where the outside term is straight.

    With d = |x - y| and grad d = (x - y) / d, the field's per-vote term -d grad / |grad|^2 is
    y - x, so no square root is needed, and a weighted sum of displacements is
    sum_i e_i y_i - x sum_i e_i.
    """
    diff = [b - a for a, b in zip(xs, ys, strict=True)]

    def reduce(e, e_sum):
        return [jnp.sum(e * b, axis=-1) - a[..., 0] * e_sum for a, b in zip(xs, ys, strict=True)]

    return sum(c * c for c in diff), reduce


def _premetric_kernel(space, term="min"):
    """``(kernel, polar)``: ``kernel(xv, yv) -> (d^2, reduce)`` of the premetric.

    ``reduce(e, e_sum)`` gives the components of sum_i e_i disp_i over the last axis (e_sum is
    sum_i e_i), where disp = -d grad / |grad|^2 is the displacement the vote asks for (as in
    `_field_terms`). Where the space has ``field_terms_polar`` (`symlib.space.ReflectionSpace`),
    ``polar`` is True and xv, yv are the points' ``polar_parts`` (the votes' computed once per
    run); disp is then -(alpha u_x + beta u_y) (`symlib.space.field_terms_polar`), and the sum
    takes one scalar sum and one of beta u_y. Otherwise xv, yv are lists of coordinate arrays,
    given to ``geodesic_and_grad_parts`` where the space has one (no (..., d) arrays). ``term``
    other than "min" asks for the outside or the through term alone.
    """
    polar = _has_polar(space)
    if polar:
        def kernel(xv, yv):
            dist, alpha, beta = space.field_terms_polar(xv, yv, term=term)

            def reduce(e, e_sum):
                a, eb = jnp.sum(e * alpha, axis=-1), e * beta
                return [-(a * ux[..., 0] + jnp.sum(eb * uy, axis=-1))
                        for ux, uy in zip(xv[0], yv[0], strict=True)]

            return dist * dist, reduce

        return kernel, True
    parts = getattr(space, "geodesic_and_grad_parts", None)
    if term != "min":
        if parts is None:  # a space that declares ball_radius must give its terms apart
            raise TypeError(f"space: {type(space).__name__} declares ball_radius but has no "
                            "geodesic_and_grad_parts(xs, ys, term=...)")
        parts = partial(parts, term=term)

    def kernel(xv, yv):
        if parts is not None:
            dist, grads = parts(xv, yv)
        else:
            dist, grad = space.geodesic_and_grad(jnp.stack(xv, axis=-1), jnp.stack(yv, axis=-1))
            grads = [grad[..., j] for j in range(len(xv))]
        gn2 = sum(gj * gj for gj in grads)
        safe = gn2 > 1e-12
        scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)

        def reduce(e, e_sum):
            return [jnp.sum(e * (-scale * gj), axis=-1) for gj in grads]

        return dist * dist, reduce

    return kernel, False


def _has_polar(space):
    """Whether the space gives its premetric of ``polar_parts``.

    `_fast_run` then stores the votes' polar parts once per run, and `_premetric_kernel`'s
    kernels take them.
    """
    return getattr(space, "field_terms_polar", None) is not None


def _antipodal(space):
    """Whether the fast engine must search around -x too.

    The fast engine needs a Euclidean lower bound of the space's premetric in the coordinates of
    its points: d(x, y) >= min(|x - y|, |x + y|) for spaces that identify antipodes (the default,
    e.g. reflections and translations), d(x, y) >= |x - y| for a space that declares
    ``antipodal = False`` (e.g. a flat space, or an angle embedded as a chord).
    """
    return getattr(space, "antipodal", True)


def _sees_straight(xs, rx, lo, hi, box_r, k):
    """Whether every segment from x to a point of the box clears the ball |z| < k.

    ``xs``, ``lo``, ``hi`` are lists of coordinate arrays and ``rx`` = |x|, ``box_r`` (the box's
    nearest distance to the origin) arrays, all broadcast against each other (e.g. (p, 1)
    against (1, m), or one box per particle).

    The segment from x to y (both outside the ball) clears it iff the angle gamma between them is
    at most alpha(x) + alpha(y), alpha(r) = arccos(k / r) (the tangent angles; the test of the
    outside term in `symlib.space`). Over a box with centre c and half-diagonal h < |c|, gamma is
    at most angle(x, c) + arcsin(h / |c|) and alpha(y) at least alpha(box_r); compared through
    cosines. Or the box lies in the half-space u . y >= k, u = x / |x|, which misses the ball
    (tighter for boxes near x).
    """
    centre = [(a + b) / 2 for a, b in zip(lo, hi, strict=True)]
    c_norm = jnp.maximum(jnp.sqrt(sum(ci * ci for ci in centre)), 1e-30)
    half = jnp.sqrt(sum(((b - a) / 2) ** 2 for a, b in zip(lo, hi, strict=True)))
    sin_d = half / c_norm
    cos_d = jnp.sqrt(jnp.maximum(0.0, 1.0 - sin_d * sin_d))
    cos_g = sum(xi * ci for xi, ci in zip(xs, centre, strict=True)) / (rx * c_norm)
    cos_g = jnp.clip(cos_g, -1.0, 1.0)
    sin_g = jnp.sqrt(1.0 - cos_g * cos_g)
    cos_gmax = cos_g * cos_d - sin_g * sin_d  # cos(angle(x, c) + arcsin(h / |c|))
    cos_1 = jnp.minimum(1.0, k / rx)
    cos_2 = jnp.minimum(1.0, k / jnp.maximum(box_r, k))
    cos_a = cos_1 * cos_2 - jnp.sqrt(1.0 - cos_1 * cos_1) * jnp.sqrt(1.0 - cos_2 * cos_2)
    by_angle = (sin_d < 1.0) & (cos_g >= -cos_d) & (cos_gmax >= cos_a)
    low = sum(jnp.minimum((xi / rx) * lo_i, (xi / rx) * hi_i)
              for xi, lo_i, hi_i in zip(xs, lo, hi, strict=True))  # min of u . y on the box
    return by_angle | (low >= k)


def _n_kinds(space):
    """How many kinds of (particle, block) pairs `_culled_field` evaluates for this space.

    Four on a space with an invalid ball (straight, outside term, through term, both terms),
    one otherwise.
    """
    return 4 if _antipodal(space) and _ball_radius(space) is not None else 1


def _culled_field(space, x, near, blocks, sigma, cutoff, capacity, chunk):
    """The field over the vote blocks that can matter, and each particle's nearest block.

    A vote matters to x while d^2 <= d_min^2 + (cutoff sigma)^2 (its weight is at least
    e^-cutoff^2 of the nearest vote's). The votes of the previous step's nearest block ``near``
    give D >= d_min, and d(x, y) >= min(|x - y|, |x + y|), so every vote that matters lies in a
    block whose bounding box is within R = sqrt(D^2 + (cutoff sigma)^2) of x or of -x (of x alone
    for a space with ``antipodal = False``, see `_antipodal`). The nearest block is always among
    them, so no particle is left without votes.

    The (particle, block) pairs are found in two rounds: the superblocks (``blocks["slo"]``,
    ``blocks["shi"]``: the boxes of `vote_blocks`' groups of G blocks) within R of x or -x, then
    the blocks of those superblocks. A block's box lies inside its superblock's, so the second
    round finds every block the first would have missed; it tests G x (superblocks found) pairs
    instead of every particle against every block.

    Where the space has an invalid ball of radius k (`_ball_radius`, the reflection space) three
    more facts cut the work:

    * through the seam, d >= (|x| - k) + (|y| - k): a box near -x whose nearest point to the
      origin is farther than R + 2k - |x| holds no vote that matters through the seam (applied
      to superblocks and blocks alike);
    * a block near x only, every segment to which clears the ball (`_sees_straight`), is seen
      from x along straight segments: its outside term is |x - y|, and its through term is
      >= |x + y| > R, so the straight kernel (mean-shift's term y - x) is the premetric for
      every vote there that matters. Such blocks are most of the work, and a straight pair
      costs a fraction of a premetric one;
    * for the other blocks near x only, the through term exceeds R, and for a block near -x
      only (the seam bound passed) the outside term is >= |x - y| > R: each gets the one term
      that can matter, so XLA never evaluates the other (Alhazen's problem, or the arc around
      the ball). Blocks near both (rare) get the full premetric.

    The pairs found are listed kind after kind, at most ``capacity[1]`` of them, by one prefix
    count (`_running_count`) over the second round's cells; each kind is evaluated `chunk`
    pairs at a time with a streaming softmax (as in the exact engine), in loops that stop after
    the last chunk holding pairs. The kernels of the reflection space take the votes' polar
    parts and return each pair's displacement in the frame of x and y
    (`symlib.space.field_terms_polar`), so a weighted sum over a block takes one scalar sum and
    one of beta u_y instead of forming the gradient's d components per pair.

    Returns ``(g (p, d), new_near (p,), hits (2,), kinds (n_kinds,))``: ``hits`` counts the
    superblocks and the pairs found, and ``hits[i] > capacity[i]`` means some were dropped and
    the caller must redo the step with a larger capacity; ``kinds`` counts the pairs of each kind
    (straight, outside term, through term, both terms) on the reflection space, (all pairs,)
    otherwise.
    """
    reach = _reach(space, x, near, blocks, sigma, cutoff, capacity[0])
    owner, blk, starts, ends, kernels, n_pairs = _list_by_kind(space, reach, blocks, capacity[1])
    g, arg = _reduce_pairs(space, x, near, blocks, sigma, owner, blk, starts, ends, kernels,
                           chunk)
    kinds = jnp.stack([e - s0 for s0, e in zip(starts, ends, strict=True)])
    return g, arg, jnp.stack([reach["n_super"], n_pairs]), kinds


def _reach(space, x, near, blocks, sigma, cutoff, cap_super):
    """The two rounds of box tests of `_culled_field`: superblocks, then their blocks.

    Returns a dict: ``own`` and ``sup`` (cap_super,), the particle and superblock of each listed
    pair, ``n_super`` the pairs found, and per (listed pair, block of its superblock) cell
    (cap_super, G): ``found``, ``near_x``, ``near_a`` (within R of x, of -x), with the
    particles' coordinates ``xs`` and norms ``rx`` and the blocks' boxes ``lo``, ``hi``.
    """
    p, dim = x.shape
    pts, lo, hi, valid = blocks["pts"], blocks["lo"], blocks["hi"], blocks["valid"]
    slo, shi = blocks["slo"], blocks["shi"]
    group = lo.shape[1] // slo.shape[1]
    xs = [x[:, i] for i in range(dim)]
    near_d = space.geodesic(x[:, None, :], jnp.stack([pc[near] for pc in pts], axis=-1))
    big_d = jnp.min(jnp.where(valid[near], near_d, jnp.inf), axis=-1)
    r2 = big_d * big_d + (cutoff * sigma) ** 2
    rx = jnp.sqrt(sum(xi * xi for xi in xs))
    ball = _ball_radius(space)
    anti = _antipodal(space)

    def within(xs_, r2_, rx_, lo_, hi_):
        # (box near x, box near -x and within the seam bound), broadcast particles x boxes
        near_x = _box_gap2(xs_, lo_, hi_) <= r2_
        if not anti:
            return near_x, jnp.zeros_like(near_x)
        near_a = _box_gap2([-a for a in xs_], lo_, hi_) <= r2_
        if ball is not None:
            near_a = near_a & ((rx_ - ball) + (_origin_gap(lo_, hi_) - ball) <= jnp.sqrt(r2_))
        return near_x, near_a

    # round 1: particles x superblocks
    nx1, na1 = within([xi[:, None] for xi in xs], r2[:, None], rx[:, None],
                      [a[None] for a in slo], [a[None] for a in shi])
    own1, sup, used1, n_super = _list_pairs(nx1 | na1, cap_super)
    # round 2: the blocks of the superblocks found, (cap_super, group)
    blk2 = sup[:, None] * group + jnp.arange(group, dtype=jnp.int32)[None]
    xs2, rx2 = [xi[own1][:, None] for xi in xs], rx[own1][:, None]
    lo2, hi2 = [a[blk2] for a in lo], [a[blk2] for a in hi]
    nx2, na2 = within(xs2, r2[own1][:, None], rx2, lo2, hi2)
    return {"own": own1, "sup": sup, "n_super": n_super, "group": group,
            "found": (nx2 | na2) & used1[:, None], "near_x": nx2, "near_a": na2,
            "xs": xs2, "rx": rx2, "lo": lo2, "hi": hi2}


def _list_by_kind(space, reach, blocks, cap_pairs):
    """The (particle, block) pairs found, listed kind after kind, and each kind's kernel.

    Returns ``(owner, blk, starts, ends, kernels, n_pairs)``: the particle and block of each
    listed pair (padded by a chunk's room at the end by `_reduce_pairs`' caller), each kind's
    slice of the list, its kernel, and the pairs found (more than `cap_pairs`: some dropped).
    """
    own1, sup, group, found = reach["own"], reach["sup"], reach["group"], reach["found"]
    kernels = [_premetric_kernel(space)]
    if _n_kinds(space) == 1:
        # materialized, or XLA recomputes the box tests in the count and in the scatter
        found = _materialized(found.astype(jnp.int32), reach["n_super"]) > 0
        row, col, _, n_pairs = _list_pairs(found, cap_pairs)
        owner, blk = own1[row], sup[row] * group + col
        return owner, blk, [jnp.int32(0)], [jnp.minimum(n_pairs, cap_pairs)], kernels, n_pairs
    # kinds 0-3 as in `kernels` below, 4 for the cells found empty; materialized, or XLA
    # recomputes the box tests in each kind's flags and in each cell's place
    nx2, na2 = reach["near_x"], reach["near_a"]
    straight = _sees_straight(reach["xs"], reach["rx"], reach["lo"], reach["hi"],
                              _origin_gap(reach["lo"], reach["hi"]), _ball_radius(space))
    kind = jnp.where(nx2 & ~na2, jnp.where(straight, 0, 1), jnp.where(nx2, 3, 2))
    kind = _materialized(jnp.where(found, kind, 4).astype(jnp.int32), reach["n_super"])
    kind = kind.reshape(-1)
    n_cells = kind.shape[0]
    # the pairs listed by kind, each kind in row-major order (so by particle): one prefix
    # count over the kinds' flags laid end to end gives each cell found its place, and the
    # kinds' ends; places past the capacity are dropped (and the step redone)
    rank = _running_count((kind[None] == jnp.arange(4, dtype=jnp.int32)[:, None]).reshape(-1))
    cell = jnp.arange(n_cells, dtype=jnp.int32)
    slot = jnp.where(kind < 4, rank[jnp.minimum(kind, 3) * n_cells + cell] - 1, cap_pairs)
    index = jnp.full((cap_pairs,), n_cells - 1, jnp.int32).at[slot].set(cell, mode="drop")
    owner, blk = own1[index // group], sup[index // group] * group + index % group
    ends = [jnp.minimum(rank[(j + 1) * n_cells - 1], cap_pairs) for j in range(4)]
    starts = [jnp.int32(0)] + ends[:-1]
    # a block near x only holds no vote within R through the seam, and one near -x only
    # none within R outside: one term is the premetric for every vote there that matters
    kernels = [(_straight_kernel, False), _premetric_kernel(space, "outside"),
               _premetric_kernel(space, "through"), kernels[0]]
    return owner, blk, starts, ends, kernels, rank[-1]


def _reduce_pairs(space, x, near, blocks, sigma, owner, blk, starts, ends, kernels, chunk):
    """The streaming softmax over the listed pairs: ``(g (p, d), nearest block (p,))``.

    Each kind's slice is evaluated `chunk` pairs at a time with its kernel, in a loop that stops
    after the last chunk holding pairs; the softmax runs within each (particle, block) row first,
    then across a particle's rows (segment reductions over the sorted owners).
    """
    p, dim = x.shape
    pts, valid = blocks["pts"], blocks["valid"]
    xs = [x[:, i] for i in range(dim)]
    # room for a chunk that starts at the last pair (unused entries: last particle, block 0)
    owner = jnp.concatenate([owner, jnp.full((chunk,), p - 1, jnp.int32)])
    blk = jnp.concatenate([blk, jnp.zeros((chunk,), jnp.int32)])
    sig2 = sigma * sigma

    carry = (
        jnp.full((p,), -jnp.inf, jnp.float32),
        jnp.zeros((p,), jnp.float32),
        jnp.zeros((p, dim), jnp.float32),
        jnp.full((p,), jnp.inf, jnp.float32),
        near,
    )
    # the particles' polar parts once per call, the votes' once per run (`_fast_run`)
    px = space.polar_parts(xs) if any(polar for _, polar in kernels) else None
    for (kernel, polar), start, end in zip(kernels, starts, ends, strict=True):

        def body(i, carry, kernel=kernel, polar=polar, start=start, end=end):
            m, s, v, best, arg = carry
            first = start + i * chunk
            ok_item = first + jnp.arange(chunk) < end
            # entries past the kind's end (masked) are given the last particle, so the owners
            # of a chunk stay sorted
            own = jnp.where(ok_item, jax.lax.dynamic_slice(owner, (first,), (chunk,)), p - 1)
            b = jax.lax.dynamic_slice(blk, (first,), (chunk,))
            ok = valid[b] & ok_item[:, None]
            if polar:
                dist2, reduce = kernel(jax.tree.map(lambda a: a[own][:, None], px),
                                       jax.tree.map(lambda a: a[b], blocks["polar"]))
            else:
                dist2, reduce = kernel([xi[own][:, None] for xi in xs], [pc[b] for pc in pts])
            # softmax within each (particle, block) row first, then across a particle's rows:
            # the (chunk, block) work does not wait for a reduction over particles
            logits = jnp.where(ok, -dist2 / sig2[own][:, None], -jnp.inf)
            row_m = jnp.max(logits, axis=-1)
            e = jnp.exp(logits - jnp.where(jnp.isfinite(row_m), row_m, 0.0)[:, None])
            row_s = jnp.sum(e, axis=-1)
            row_v = jnp.stack(reduce(e, row_s), axis=-1)
            new_m = jnp.maximum(m, jax.ops.segment_max(row_m, own, p, indices_are_sorted=True))
            safe_m = jnp.where(jnp.isfinite(new_m), new_m, 0.0)
            row_w = jnp.exp(jnp.where(jnp.isfinite(row_m), row_m - safe_m[own], -jnp.inf))
            corr = jnp.exp(jnp.where(jnp.isfinite(m), m - safe_m, -jnp.inf))
            s = s * corr + jax.ops.segment_sum(row_s * row_w, own, p, indices_are_sorted=True)
            v = v * corr[:, None] + jax.ops.segment_sum(row_v * row_w[:, None], own, p,
                                                        indices_are_sorted=True)
            # the block of the nearest vote seen so far, per particle (squared distances)
            item_min = jnp.min(jnp.where(ok, dist2, jnp.inf), axis=-1)
            cmin = jax.ops.segment_min(item_min, own, p, indices_are_sorted=True)
            cand = jnp.where(ok_item & (item_min <= cmin[own]), b, -1)
            carg = jax.ops.segment_max(cand, own, p, indices_are_sorted=True)
            better = cmin < best
            return new_m, s, v, jnp.where(better, cmin, best), jnp.where(better, carg, arg)

        carry = jax.lax.fori_loop(0, (end - start + chunk - 1) // chunk, body, carry)
    _, s, v, _, arg = carry
    g = jnp.where(s[:, None] > 0, v / jnp.where(s > 0, s, 1.0)[:, None], 0.0)
    return g, arg


@partial(jax.jit, static_argnums=(0, 11, 12, 13))
def _culled_segment(space, x, near, blocks, key, sig, frac, beta_arr, start, first_id, cutoff,
                    length, capacity, chunk):
    """`length` Langevin steps from step `start` with the culled field (particles `first_id`...).

    Steps past the schedule's end (the last segment's tail) are skipped by a `jax.lax.cond`, not
    computed and discarded.
    """
    p, dim = x.shape
    ids = first_id + jnp.arange(p)
    n_steps = sig.shape[0]

    def live(carry, t):
        x, near = carry
        s = jnp.full((p,), sig[t])
        f = jnp.full((p,), frac[t])
        b = jnp.full((p,), beta_arr[t])
        eps = _noise(key, jnp.full((p,), t), ids, dim)
        found = []

        def field_fn(xx, ss):
            g, new_near, hits, kinds = _culled_field(space, xx, near, blocks, ss, cutoff,
                                                     capacity, chunk)
            found.append((new_near, hits, kinds))
            return g

        new, _ = _step(space, field_fn, x, eps, s, f, b)
        new_near, hits, kinds = found[0]
        return (new, new_near), (new, hits, kinds)

    def past_end(carry, t):
        return carry, (carry[0], jnp.zeros(2, jnp.int32), jnp.zeros(_n_kinds(space), jnp.int32))

    def body(carry, j):
        t = start + j
        return jax.lax.cond(t < n_steps, live, past_end, carry, jnp.minimum(t, n_steps - 1))

    (x, near), (traj, hits, kinds) = jax.lax.scan(body, (x, near), jnp.arange(length))
    return x, near, traj, hits, kinds


#: Blocks per superblock (`vote_blocks`' ``group``): the fast engine finds the superblocks that
#: can matter first and tests only their blocks (see `_culled_field`).
GROUP = 8

#: Starting capacities, as shares of a particle group's (`PARTICLE_GROUPS`) particle x
#: superblock and particle x block pairs, with
#: room above the busiest step of a detection at the defaults (``stats["busiest_share"]``): 2D,
#: the 26 letters of DejaVu Sans and 4 of STIXGeneral at 0 and 5% noise, at most 40% and 33%;
#: 3D, the library and composites at 0 and 3%, at most 45% and 30%. A run that needs more grows
#: them and redoes its segment, which compiles the segment again for the new sizes.
_START_SHARE = {2: (0.5, 0.4), 3: (0.7, 0.35)}

def _round_capacity(n, chunk):
    """A whole number of chunks, a power of two of them, holding at least n pairs."""
    return chunk * (1 << max(0, math.ceil(math.log2(max(1.0, n / chunk)))))


def _round_super(n):
    """Room for n superblock pairs: 256 times a power of two.

    Each capacity is a static size of the compiled segment, so every new value compiles it
    again (seconds). Powers of two keep the values few, so that other seeds and other shapes of
    the same size reuse the program; a larger listing costs little (the slots past the pairs
    found are skipped).
    """
    return 256 * (1 << max(0, math.ceil(math.log2(max(1.0, n / 256)))))


@partial(jax.jit, static_argnums=3)
def _nearest_box(x, lo, hi, antipodal):
    """Each point's nearest box, or its antipode's, shape (p,) int32 (x (p, d), boxes (m, d))."""
    boxes = [a[None] for a in lo.T], [a[None] for a in hi.T]  # (1, m) per coordinate
    gap2 = _box_gap2([a[:, None] for a in x.T], *boxes)
    if antipodal:
        gap2 = jnp.minimum(gap2, _box_gap2([-a[:, None] for a in x.T], *boxes))
    return jnp.argmin(gap2, axis=1).astype(jnp.int32)


def fast_run(space, votes, x, sig, frac, beta, key, record_every, segment, block, chunk,
             cutoff, pad_to=None, capacity=None):
    """Langevin steps with the culled field: ``(particles (p, d), trajectory or None, stats)``.

    Parameters
    ----------
    space : transformation space
    votes : array, shape (n, d)
    x : array, shape (p, d)
        Start particles.
    sig, frac, beta : arrays, shape (n_steps,)
        Per-step noise level, step fraction and temperature (`Schedule.per_step`).
    key : jax.random.PRNGKey
    record_every : int or None
    segment, block, chunk, cutoff
        As in `symlib.langevin.annealed_langevin`.
    pad_to : (int, int), optional
        Pad the vote blocks to this many blocks of this width (`pad_blocks`).
    capacity : (int, int), optional
        Start capacities (superblock pairs, block pairs) of each particle group
        (`PARTICLE_GROUPS`), e.g. ``stats["capacity"]`` of an earlier run on the same input
        sizes; the run grows them when a step needs more, and the result does not depend on them
        (only how many segments are redone, and compiled).
    """
    n_steps = len(sig)
    p, dim = x.shape
    blocks = vote_blocks(votes, block, GROUP)
    if pad_to is not None and blocks["group"] == GROUP:
        blocks = pad_blocks(blocks, *pad_to)
    bsize = blocks["points"].shape[1]
    n_blocks, group = len(blocks["lo"]), blocks["group"]
    # the start points' nearest blocks, by the Euclidean gap from x or -x to the blocks' boxes
    # (any block gives a valid first radius; the dynamics keep the nearest one up to date)
    lo, hi = blocks["lo"], blocks["hi"]
    near = _nearest_box(jnp.asarray(x, jnp.float32), lo, hi, _antipodal(space))
    # component-major copies for the engine (see `_box_gap2`), with the superblocks' boxes
    blocks_j = {"pts": jnp.asarray(np.moveaxis(blocks["points"], -1, 0)),
                "lo": jnp.asarray(lo.T), "hi": jnp.asarray(hi.T),
                "slo": jnp.asarray(lo.reshape(-1, group, dim).min(axis=1).T),
                "shi": jnp.asarray(hi.reshape(-1, group, dim).max(axis=1).T),
                "valid": jnp.asarray(blocks["valid"])}
    if _has_polar(space):
        blocks_j["polar"] = space.polar_parts(list(blocks_j["pts"]))
    walk = partial(_walk_group, space, blocks_j, key, tuple(map(jnp.asarray, (sig, frac, beta))),
                   segment, chunk, cutoff, capacity)
    groups = _particle_groups(p)
    with ThreadPoolExecutor(max_workers=len(groups)) as pool:
        walks = list(pool.map(lambda ids: walk(x[ids], near[ids], int(ids[0])), groups))
    # a padded group's extra particle (a copy of its last) is dropped
    sizes = [len(np.unique(ids)) for ids in groups]
    xs = np.concatenate([w["x"][:n] for w, n in zip(walks, sizes, strict=True)])
    traj_all = np.concatenate([w["traj"][:, :n] for w, n in zip(walks, sizes, strict=True)],
                              axis=1)
    # (a padded group's copy is counted in the pairs: one particle in 200 at most)
    kind_steps = sum(w["kind_steps"] for w in walks)
    stats = {"engine": "fast", "block": bsize, "group": group, "particle_groups": len(groups),
             "redone_segments": sum(w["redone"] for w in walks),
             "pair_steps": int(kind_steps.sum()),
             "capacity": [int(max(w["capacity"][i] for w in walks)) for i in range(2)]}
    # the most (superblock, block) pairs one step of a group found (what its capacities must
    # hold), and as shares of all of that group's pairs
    busiest_run = np.max([w["hits"].max(axis=0) for w in walks], axis=0)
    size = len(groups[0])
    stats["busiest"] = [int(b) for b in busiest_run]
    stats["busiest_share"] = [float(busiest_run[0]) / (size * (n_blocks // group)),
                              float(busiest_run[1]) / (size * n_blocks)]
    stats["pairs_per_step"] = stats["pair_steps"] / n_steps
    # (straight kernel, premetric or one of its terms) for the reflection space, (premetric,)
    # otherwise; by term: (straight, outside term, through term, both) on the reflection space
    per_step = [float(k) / n_steps for k in kind_steps]
    stats["pairs_per_step_by_term"] = per_step
    stats["pairs_per_step_by_kind"] = per_step[:1] + ([sum(per_step[1:])] if len(per_step) > 1
                                                       else [])
    traj = traj_all[record_every - 1 :: record_every] if record_every else None
    return xs, traj, stats


#: The fast engine walks its particles in this many groups, each in its own thread, when there
#: are at least `SPLIT_FROM` of them: one walk's steps wait on each other, so it keeps one core
#: busy. The particles never interact and each one's noise is keyed by its index
#: (`symlib.field._noise`), so the groups walk the particles one walk would, up to the order in
#: which a chunk of the pair list sums a particle's votes (float rounding: on the 26 letters of
#: DejaVu Serif at 0 and 5% noise, the same symmetries, particles and planes within 5e-7). The
#: number is fixed, not the machine's core count, so that a seed gives the same result on every
#: machine.
PARTICLE_GROUPS = 2
SPLIT_FROM = 64


def _particle_groups(p):
    """The particles' indices in `PARTICLE_GROUPS` groups of one size (the last may repeat one).

    Groups of one size share one compiled segment: where p does not divide evenly the last group
    repeats its last particle, which is walked and dropped. Fewer than `SPLIT_FROM` particles
    walk as one group.
    """
    if p < SPLIT_FROM:
        return [np.arange(p)]
    size = -(-p // PARTICLE_GROUPS)
    return [np.minimum(np.arange(start, start + size), p - 1) for start in range(0, p, size)]


def _walk_group(space, blocks, key, schedule, segment, chunk, cutoff, capacity, x, near,
                first_id):
    """Walk one group of particles (indices `first_id`, ...) through the whole schedule.

    Segment after segment of `_culled_segment`; a segment whose busiest step overflows the pair
    lists is redone with room for it (and some margin). Returns a dict: the end particles ``x``
    (p, d), the trajectory ``traj`` (n_steps, p, d), the (superblock, block) pairs found at each
    step ``hits`` (n_steps, 2), the pairs evaluated by kind over all steps ``kind_steps``, the
    ``capacity`` reached and the segments ``redone``.
    """
    sig, frac, beta = schedule
    n_steps, (p, dim) = sig.shape[0], x.shape
    n_blocks, n_super = blocks["lo"].shape[1], blocks["slo"].shape[1]
    share_super, share_pairs = _START_SHARE.get(dim) or max(_START_SHARE.values())
    start = (_round_super(share_super * p * n_super),
             _round_capacity(share_pairs * p * n_blocks, chunk))
    # static sizes of the compiled segment: each new one compiles it again
    capacity = start if capacity is None else tuple(
        max(int(a), b) for a, b in zip(capacity, start, strict=True))
    bsize = blocks["pts"].shape[-1]
    x, near = jnp.asarray(x, jnp.float32), jnp.asarray(near)
    trajs, hits_all, redone = [], [], 0
    kind_steps = np.zeros(_n_kinds(space), np.int64)
    t = 0
    while t < n_steps:
        length = min(segment, n_steps - t)
        out = _culled_segment(space, x, near, blocks, key, sig, frac, beta, jnp.int32(t),
                              jnp.int32(first_id), float(cutoff), segment, capacity, chunk)
        hits = np.asarray(out[3])[:length]
        busiest = hits.max(axis=0)
        if (busiest > np.asarray(capacity)).any():
            capacity = (max(capacity[0], _round_super(1.25 * busiest[0])),
                        max(capacity[1], _round_capacity(1.25 * busiest[1], chunk)))
            redone += 1
            continue
        x, near = out[0], out[1]
        trajs.append(np.asarray(out[2])[:length])
        hits_all.append(hits)
        kind_steps += np.asarray(out[4])[:length].sum(axis=0) * bsize
        t += length
    return {"x": np.asarray(x), "traj": np.concatenate(trajs), "hits": np.concatenate(hits_all),
            "kind_steps": kind_steps, "capacity": capacity, "redone": redone}
