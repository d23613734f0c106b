"""Helpers shared by `test_space.py` and `test_premetric.py`.

The premetric's terms alone in array form, ``(d (...,), grad (..., d))``: the library gives each
term with its gradient only in the coordinate-list form the fast Langevin engine evaluates
(`symlib.premetric.geodesic_and_grad_parts` with ``term=``); these stack it back into arrays.
Also a chunked runner (one compilation per shape) and samplers of points of the space.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np

from symlib.premetric import N_NEWTON, geodesic_and_grad_parts

K = 0.3
CHUNK = 512


@functools.partial(jax.jit, static_argnames=("term", "through", "n_newton"))
def term_and_grad(x, y, k, term, through="paper", n_newton=N_NEWTON):
    """One term of the premetric ("min", "outside" or "through") and its gradient in x."""
    x, y = jnp.asarray(x), jnp.asarray(y)
    dtype = jnp.result_type(x, y, jnp.float32)
    x, y = x.astype(dtype), y.astype(dtype)
    d, grad = geodesic_and_grad_parts([x[..., i] for i in range(x.shape[-1])],
                                      [y[..., i] for i in range(y.shape[-1])], k,
                                      through=through, n_newton=n_newton, term=term)
    return d, jnp.stack(grad, axis=-1)


def outside_and_grad(x, y, k):
    """The outside term alone and its gradient in x."""
    return term_and_grad(x, y, k, "outside")


def through_and_grad(x, y, k, through="paper", n_newton=N_NEWTON):
    """The through term alone and its gradient in x."""
    return term_and_grad(x, y, k, "through", through=through, n_newton=n_newton)


def run(fn, *arrays):
    """Call fn on rows in fixed-size chunks, so each jitted function compiles once per dim."""
    arrays = [np.asarray(a) for a in arrays]
    n, outs = len(arrays[0]), []
    for start in range(0, n, CHUNK):
        part = [a[start:start + CHUNK] for a in arrays]
        m = len(part[0])
        part = [np.concatenate([p, np.repeat(p[:1], CHUNK - m, 0)]) for p in part]
        outs.append(jax.tree.map(lambda o, m=m: np.asarray(o)[:m], fn(*part)))
    return jax.tree.map(lambda *o: np.concatenate(o), *outs)


def outside_points(rng, n, dim, k=K, radius=1.8):
    """Uniform in the box [-radius, radius]^dim, rejecting the invalid ball."""
    out = np.empty((0, dim))
    while len(out) < n:
        p = rng.uniform(-radius, radius, size=(4 * n, dim))
        out = np.vstack([out, p[np.linalg.norm(p, axis=1) > k * 1.001]])
    return out[:n]


def segment_clearance(a, b):
    """Distance from the origin to the segment a-b (rows)."""
    d = b - a
    s = np.clip(-np.sum(a * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0, 1)
    return np.linalg.norm(a + s[..., None] * d, axis=-1)
