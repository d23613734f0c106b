"""The Langevin vector field g_sigma on a transformation space, and one Langevin step.

The vector field
----------------
Given votes y_i in a transformation space with premetric d, the field of Chen & Lipman (paper
Section 3.3, "Langevin Dynamics in Riemannian Geometry") at the noise level sigma is

    g_sigma(x) = - sum_i w_i(x) d(x, y_i) grad_x d(x, y_i) / |grad_x d(x, y_i)|^2,
    w_i(x)     = softmax_i( -d(x, y_i)^2 / sigma^2 ),

a tangent vector at x that points toward the votes. With the Euclidean distance,
grad_x d = (x - y_i) / |x - y_i| and g_sigma(x) = sum_i w_i y_i - x: the Gaussian mean-shift
vector, and g / sigma^2 is the score of the sigma-blurred vote density (paper eq. for
grad log P_sigma). One Langevin step with beta = 0 and alpha = sigma^2 is therefore exactly one
Gaussian mean-shift step (paper Section 3.1); `tests/test_langevin.py` checks it to float32
precision.

Both engines of `symlib.langevin` take their steps with `langevin_step`'s update (`_step`), and
draw its noise from `_noise`; the exact engine evaluates `field` against every vote, the fast
one (`symlib.engine`) the same field over the votes that can matter.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

#: Neighbour radius in units of sigma: votes farther than this carry weight < e^-16.
CUTOFF = 4.0


# --------------------------------------------------------------------------------------------
# The field
# --------------------------------------------------------------------------------------------
def _field_terms(space, x, y, sigma, mask=None):
    """Logits and per-vote field contributions for particles x (..., 1, d) and votes y (..., n, d).

    Returns ``(logits (..., n), contrib (..., n, d))`` with
    contrib = -d * grad / |grad|^2 (the displacement that vote alone asks for).
    """
    dist, grad = space.geodesic_and_grad(x, y)
    gn2 = jnp.sum(grad * grad, axis=-1)
    safe = gn2 > 1e-12
    scale = jnp.where(safe, dist / jnp.where(safe, gn2, 1.0), 0.0)
    contrib = -scale[..., None] * grad
    logits = -(dist * dist) / (sigma * sigma)
    if mask is not None:
        logits = jnp.where(mask, logits, -jnp.inf)
    return logits, contrib


def field(space, x, votes, sigma, block=None):
    """The field g_sigma at particles `x`, against every vote (the exact engine).

    Parameters
    ----------
    space : transformation space
        Provides ``geodesic_and_grad`` and ``walk`` (e.g. `symlib.space.ReflectionSpace`).
    x : array, shape (p, d)
        Particles, normalized units.
    votes : array, shape (n, d)
        Votes, normalized units.
    sigma : float
        Noise level (kernel size), normalized units.
    block : int, optional
        Votes per block of the streaming softmax; bounds memory at p * block * d floats.

    Returns
    -------
    array, shape (p, d)
        g_sigma(x), a tangent vector at each particle (paper Section 3.3).
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    return _exact_field(space, x, votes, jnp.float32(sigma), _block_size(votes.shape[0], block))


def _block_size(n, block):
    if block is None:
        block = 8192
    return int(min(max(1, block), n))


@partial(jax.jit, static_argnums=(0, 4))
def _exact_field(space, x, votes, sigma, block):
    n, dim = votes.shape
    n_blocks = -(-n // block)
    pad = n_blocks * block - n
    vp = jnp.concatenate([votes, jnp.zeros((pad, dim), votes.dtype)]) if pad else votes
    valid = jnp.arange(n_blocks * block) < n
    vp = vp.reshape(n_blocks, block, dim)
    valid = valid.reshape(n_blocks, block)
    p = x.shape[0]

    def body(carry, blk):
        m, s, v = carry
        yb, ok = blk
        logits, contrib = _field_terms(space, x[:, None, :], yb[None], sigma, ok[None])
        bm = jnp.max(logits, axis=-1)
        new_m = jnp.maximum(m, bm)
        safe_m = jnp.where(jnp.isfinite(new_m), new_m, 0.0)
        e = jnp.exp(logits - safe_m[:, None])
        corr = jnp.exp(jnp.where(jnp.isfinite(m), m - safe_m, -jnp.inf))
        s = s * corr + jnp.sum(e, axis=-1)
        v = v * corr[:, None] + jnp.einsum("pn,pnd->pd", e, contrib)
        return (new_m, s, v), None

    init = (
        jnp.full((p,), -jnp.inf, jnp.float32),
        jnp.zeros((p,), jnp.float32),
        jnp.zeros((p, dim), jnp.float32),
    )
    (m, s, v), _ = jax.lax.scan(body, init, (vp, valid))
    return v / jnp.maximum(s, 1e-30)[:, None]


def mean_shift_step(x, votes, bandwidth):
    """One Gaussian mean-shift step in Euclidean space (paper eq. meanshift, Gaussian kernel).

    Parameters
    ----------
    x : array, shape (p, d)
    votes : array, shape (n, d)
    bandwidth : float
        h in K(x, y) = exp(-|x - y|^2 / h^2), the kernel of paper eq. langevin-dynamic.

    Returns
    -------
    array, shape (p, d)
        The kernel-weighted mean of the votes around each x.
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    d2 = jnp.sum((x[:, None, :] - votes[None]) ** 2, axis=-1)
    w = jax.nn.softmax(-d2 / bandwidth**2, axis=-1)
    return w @ votes


# --------------------------------------------------------------------------------------------
# One step, and the two engines' runs
# --------------------------------------------------------------------------------------------
def _noise(key, step, ids, dim):
    """Eps for particles `ids` at step `step`: N(0, I) from fold_in(fold_in(key, step), id).

    Keying the noise by (step, particle) makes every particle's path independent of how the
    particles are batched, so the fast engine may run groups of particles at different steps and
    still reproduce the exact engine's noise.
    """
    return jax.vmap(
        lambda s, i: jax.random.normal(jax.random.fold_in(jax.random.fold_in(key, s), i), (dim,))
    )(step, ids)


def _step(space, field_fn, x, eps, sigma, frac, beta):
    """One Langevin step (noise move then field move), both through `space.walk`.

    ``sigma``, ``frac`` and ``beta`` have shape (p,) or broadcast to it.
    """
    alpha = frac * sigma * sigma
    x_noisy = space.walk(x, (jnp.sqrt(2.0 * alpha) * beta)[..., None] * eps)
    g = field_fn(x_noisy, sigma)
    return space.walk(x_noisy, frac[..., None] * g), x_noisy


def langevin_step(space, x, votes, sigma, alpha, beta, key):
    """One Riemannian Langevin step at noise level sigma with step alpha (paper Section 3.1).

    x <- walk(walk(x, sqrt(2 alpha) beta eps), alpha / sigma^2 * g_sigma(.)). With
    beta = 0 and alpha = sigma^2 on the Euclidean space this is one Gaussian mean-shift step.

    Parameters
    ----------
    space : transformation space
    x : array, shape (p, d)
    votes : array, shape (n, d)
    sigma, alpha, beta : float
    key : jax.random.PRNGKey

    Returns
    -------
    array, shape (p, d)
    """
    x = jnp.asarray(x, jnp.float32)
    votes = jnp.asarray(votes, jnp.float32)
    p, dim = x.shape
    sigma = jnp.full((p,), sigma, jnp.float32)
    frac = jnp.full((p,), alpha, jnp.float32) / (sigma * sigma)
    block = _block_size(votes.shape[0], None)
    eps = _noise(key, jnp.zeros(p, jnp.int32), jnp.arange(p), dim)
    new, _ = _step(
        space,
        lambda xx, s: _exact_field(space, xx, votes, s[0], block),
        x,
        eps,
        sigma,
        frac,
        jnp.full((p,), beta, jnp.float32),
    )
    return new
