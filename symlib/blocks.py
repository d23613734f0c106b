"""The votes cut into spatially compact blocks with bounding boxes, for the fast engine.

`vote_blocks` cuts the votes into the leaves of a k-d tree with proportional splits, grouped
into superblocks (its subtrees); `pad_blocks` pads them to a fixed shape, so that runs on fewer
votes share a compiled program; `_box_gap2` and `_origin_gap` are the box distances the engine
tests particles against (`symlib.engine`).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

#: Where `pad_blocks` puts the boxes of the blocks it adds: far beyond every real vote (the
#: normalized shape lies in [-1, 1]^d, so votes lie within k + sqrt(d)), so no particle ever
#: lists them.
_PARKED = 1.0e3


def pad_blocks(blocks, n_blocks, width):
    """`vote_blocks` output padded to `n_blocks` blocks of `width` votes, the padding invalid.

    Added blocks are whole superblocks parked at `_PARKED`; added columns repeat a block's first
    vote, flagged invalid, as `vote_blocks` pads its short blocks. Levels that walk on fewer votes
    thus hand the fast engine arrays of one shape, and share its compiled program.
    """
    m, b = blocks["valid"].shape
    if m == n_blocks and b == width:
        return blocks
    if m > n_blocks or b > width:
        raise ValueError("blocks: more blocks or a wider block than the padding allows")
    pts = np.concatenate([blocks["points"], np.repeat(blocks["points"][:, :1], width - b, 1)], 1)
    valid = np.concatenate([blocks["valid"], np.zeros((m, width - b), bool)], 1)
    index = np.concatenate([blocks["index"], np.full((m, width - b), -1, np.int32)], 1)
    extra = n_blocks - m
    dim = pts.shape[-1]
    return {
        "points": np.concatenate([pts, np.full((extra, width, dim), _PARKED, np.float32)]),
        "valid": np.concatenate([valid, np.zeros((extra, width), bool)]),
        "index": np.concatenate([index, np.full((extra, width), -1, np.int32)]),
        "lo": np.concatenate([blocks["lo"], np.full((extra, dim), _PARKED, np.float32)]),
        "hi": np.concatenate([blocks["hi"], np.full((extra, dim), _PARKED, np.float32)]),
        "group": blocks["group"],
    }


def _stable_argsort(key, axis=-1):
    """``np.argsort(key, axis, kind="stable")`` of finite or +inf float32 keys, 3-4x faster.

    Each key's order-preserving 32-bit pattern (-0.0 taken as 0.0) goes in the high half of an
    int64 and its position in the low half, so the keys are distinct and numpy's default
    (unstable) sort gives the stable order.
    """
    bits = (np.asarray(key, np.float32) + np.float32(0.0)).view(np.uint32).astype(np.int64)
    # negative floats sort in reverse of their bit patterns; centred on 0 so the shift fits
    bits = np.where(bits >= 1 << 31, (1 << 31) - 1 - bits, bits)
    pos = np.arange(key.shape[axis], dtype=np.int64)
    pos = pos.reshape([-1 if i == axis % key.ndim else 1 for i in range(key.ndim)])
    return np.argsort(bits * (1 << 32) + pos, axis=axis)


def vote_blocks(votes, block=64, group=1):
    """Cut the votes into spatially compact blocks of equal size (a k-d tree's leaves).

    m = ceil(n / block) blocks (rounded up to a multiple of `group` when there are enough votes):
    recursive splits along the widest axis, each part getting votes in proportion to its share of
    the blocks (a median split when m is a power of two), so every block holds ceil(n / m) or
    floor(n / m) votes. Splits above `group` leaves keep whole groups on each side, so every run
    of `group` consecutive blocks is a subtree: a compact superblock. The width is rounded up to a
    multiple of 16 (XLA's CPU loops over a block run fastest then: 64 votes cost less than 49),
    and the last votes of short blocks repeat a real vote, flagged invalid, so no bounding box
    grows.

    Parameters
    ----------
    votes : array, shape (n, d)
    block : int
        Votes per block (B).
    group : int
        Blocks per superblock (G); 1 for plain blocks.

    Returns
    -------
    dict
        ``points`` (m, B, d) float32, ``valid`` (m, B) bool, ``index`` (m, B) int32 (the row of
        ``votes``, -1 for padding), ``lo``, ``hi`` (m, d): the blocks' bounding boxes, and
        ``group``: G, or 1 where the votes are too few for m to be rounded up.
    """
    votes = np.asarray(votes, np.float32)
    n, dim = votes.shape
    m = max(1, -(-n // block))
    grouped = -(-m // group) * group
    if group > 1 and m >= group and grouped <= n:
        m = grouped
    else:
        group = 1
    # the tree is built a level at a time: every segment of a level is sorted along its widest
    # axis by one argsort of a (segments, longest) array padded with +inf (a Python loop over
    # the 2m - 1 nodes took 90 ms for 50,000 votes, most of it in per-call overhead)
    order = np.arange(n)
    start, size, leaves = np.zeros(1, np.int64), np.array([n]), np.array([m])
    while (leaves > 1).any():
        pts = np.take(votes, order, axis=0)  # 4x faster than votes[order]
        width = np.maximum.reduceat(pts, start) - np.minimum.reduceat(pts, start)
        axis = np.argmax(width, axis=1)
        split = np.flatnonzero(leaves > 1)
        longest = int(size[split].max())
        cols = np.arange(longest)
        place = start[split, None] + cols  # (segments split, longest)
        inside = cols < size[split, None]
        place = np.where(inside, place, 0)
        key = np.where(inside, np.take(pts.reshape(-1), place * dim + axis[split, None]), np.inf)
        ranked = np.take_along_axis(place, _stable_argsort(key, axis=1), axis=1)
        order[place[inside]] = np.take(order, ranked[inside])  # +inf pads sort last
        lv = leaves[split]
        left = np.where(lv <= group, lv // 2, (lv // group // 2) * group)
        cut = (size[split] * left + lv // 2) // lv  # the nearest share to left / leaves
        # children replace their parent in place, left then right (the leaves' order is the
        # tree's left-to-right order)
        n_child = np.where(leaves > 1, 2, 1)
        at = np.cumsum(n_child) - n_child
        new_start = np.repeat(start, n_child)
        new_size = np.repeat(size, n_child)
        new_leaves = np.repeat(leaves, n_child)
        first = at[split]
        new_size[first], new_leaves[first] = cut, left
        new_start[first + 1] = start[split] + cut
        new_size[first + 1], new_leaves[first + 1] = size[split] - cut, lv - left
        start, size, leaves = new_start, new_size, new_leaves
    width = -(-int(size.max()) // 16) * 16  # XLA vectorizes rows of 16 best
    cols = np.arange(width)
    index = np.where(cols < size[:, None], order[np.minimum(start[:, None] + cols, n - 1)],
                     -1).astype(np.int32)
    valid = index >= 0
    # padding repeats the block's first vote (blocks are never empty: n >= m)
    filled = np.where(valid, index, index[:, :1])
    pts = np.take(votes, filled, axis=0)
    by_coord = np.moveaxis(pts, -1, 0).copy()  # (d, m, B): reductions over B 10x faster
    return {"points": pts, "valid": valid, "index": index, "lo": by_coord.min(axis=2).T,
            "hi": by_coord.max(axis=2).T, "group": group}


def _box_gap2(xs, lo, hi):
    """Squared Euclidean distance from points to boxes, broadcast between the two.

    ``xs``, ``lo`` and ``hi`` are lists of d coordinate arrays, e.g. xs of shape (p, 1) and the
    boxes' of shape (1, m): component-major, because XLA vectorizes a loop per coordinate far
    better than a reduction over a trailing axis of 2 or 3.
    """
    gap2 = 0.0
    for xi, lo_i, hi_i in zip(xs, lo, hi, strict=True):
        g = jnp.maximum(0.0, jnp.maximum(lo_i - xi, xi - hi_i))
        gap2 = gap2 + g * g
    return gap2


def _origin_gap(lo, hi):
    """Distance from the origin to boxes given by coordinate lists (0 for a box around it)."""
    return jnp.sqrt(sum(jnp.maximum(0.0, jnp.maximum(lo_i, -hi_i)) ** 2
                        for lo_i, hi_i in zip(lo, hi, strict=True)))
