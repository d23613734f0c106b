"""Benchmark and measurements for symlib.space (the reflection transformation space).

Prints, for 2D and 3D:

* geodesic + gradient evaluations per second on P particles x M votes (default 200 x 50,000,
  chunked over votes), the fused closed form ``geodesic_and_grad`` against ``jax.grad`` of a naive
  jnp implementation of the same premetric (through term by dense sampling of z on the sphere),
  with the ratio measured in the same run;
* the time of ``jax.jit(geodesic_and_grad)`` on x (200, 1, d) against y (1, 3000, d);
* how often, and by how much, the authors' fixed choice z = k x/|x| over-estimates the paper's
  minimum, and how often ``through="valid"`` differs from ``through="paper"``, on random pairs.

Run:  python benchmarks/bench_space.py [--votes 50000] [--particles 200]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from symlib import space


def outside_box(rng, n, dim, k, half_width):
    """Uniform in [-half_width, half_width]^dim outside the ball of radius k."""
    out = np.empty((0, dim))
    while len(out) < n:
        p = rng.uniform(-half_width, half_width, size=(2 * n, dim))
        out = np.vstack([out, p[np.linalg.norm(p, axis=1) > k]])
    return out[:n].astype(np.float32)


def shape_votes(rng, n, dim, k):
    """Votes of random point pairs of the normalized square/cube [-1, 1]^dim."""
    p, q = rng.uniform(-1, 1, (n, dim)), rng.uniform(-1, 1, (n, dim))
    return np.asarray(space.embed(p, q, k))


def sphere_samples(dim, k, n):
    if dim == 2:
        th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        z = np.c_[np.cos(th), np.sin(th)]
    else:
        i = np.arange(n) + 0.5
        phi, th = np.arccos(1 - 2 * i / n), np.pi * (1 + 5**0.5) * i
        z = np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]
    return jnp.asarray(k * z, jnp.float32)


def naive_geodesic(x, y, k, z):
    """Straightforward premetric for one pair: closed-form outside term, sampled through term."""
    r1, r2 = jnp.linalg.norm(x), jnp.linalg.norm(y)
    gamma = jnp.arccos(jnp.clip(x @ y / (r1 * r2), -1.0, 1.0))
    a1, a2 = jnp.arccos(k / r1), jnp.arccos(k / r2)
    arc = jnp.sqrt(r1**2 - k**2) + jnp.sqrt(r2**2 - k**2) + k * (gamma - a1 - a2)
    d_out = jnp.where(gamma <= a1 + a2, jnp.linalg.norm(x - y), arc)
    d_thr = jnp.min(jnp.linalg.norm(x - z, axis=1) + jnp.linalg.norm(y + z, axis=1))
    return jnp.minimum(d_out, d_thr)


def chunked(chunk_fn, chunk):
    """Sum chunk_fn(x, votes[i:i + chunk]) over chunks, looping in Python.

    A Python loop over a jitted chunk is about 2.4 times faster on CPU than ``lax.map`` over the
    chunks inside one jit (XLA runs the body of a while loop on fewer threads).
    """

    def run(x, votes):
        return sum(chunk_fn(x, votes[i:i + chunk]) for i in range(0, len(votes), chunk))

    return run


def make_fused(k, chunk):
    @jax.jit
    def one(x, vchunk):
        # as the Langevin field would: kernel-weighted sum of the gradients over the votes
        d, g = space.geodesic_and_grad(x[:, None, :], vchunk[None, :, :], k)
        w = jnp.exp(-(d**2) / 0.05**2)
        return jnp.einsum("pm,pmd->pd", w, g)

    return chunked(one, chunk)


def make_naive(k, chunk, z):
    value_and_grad = jax.vmap(jax.vmap(jax.value_and_grad(naive_geodesic), (None, 0, None, None)),
                              (0, None, None, None))

    @jax.jit
    def one(x, vchunk):
        d, g = value_and_grad(x, vchunk, k, z)
        w = jnp.exp(-(d**2) / 0.05**2)
        return jnp.einsum("pm,pmd->pd", w, g)

    return chunked(one, chunk)


def best_time(fn, *args, repeats):
    jax.block_until_ready(fn(*args))  # compile
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--votes", type=int, default=50_000)
    parser.add_argument("--chunk", type=int, default=5_000)
    parser.add_argument("--naive-votes", type=int, default=2_000,
                        help="votes for the (slow) naive version; its rate is per evaluation")
    parser.add_argument("--naive-z", type=int, default=0,
                        help="sphere samples of the naive through term (default 256 2D, 1024 3D)")
    parser.add_argument("--pairs", type=int, default=200_000, help="random pairs for the shares")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"jax {jax.__version__} on {jax.devices()[0].device_kind}, float32")
    for dim, k in ((2, 0.3), (3, 0.5)):  # the paper's k for 2D and 3D
        print(f"\n== dim {dim}, k {k}")
        x = shape_votes(rng, args.particles, dim, k)
        votes = shape_votes(rng, args.votes, dim, k)
        pairs = args.particles * args.votes
        t_fused = best_time(make_fused(k, args.chunk), x, votes, repeats=args.repeats)
        n_z = args.naive_z or (256 if dim == 2 else 1024)
        z = sphere_samples(dim, k, n_z)
        naive_chunk = min(args.chunk, 500, args.naive_votes)
        nv = votes[: args.naive_votes]
        t_naive = best_time(make_naive(k, naive_chunk, z), x, nv, repeats=args.repeats)
        rate_fused, rate_naive = pairs / t_fused, args.particles * len(nv) / t_naive
        print(f"fused geodesic_and_grad : {rate_fused / 1e6:8.1f} M pair-evaluations/s "
              f"({args.particles} x {args.votes}: {t_fused * 1e3:.0f} ms)")
        print(f"jax.grad of naive (n_z={n_z}): {rate_naive / 1e6:8.2f} M pair-evaluations/s "
              f"(measured on {args.particles} x {len(nv)})")
        print(f"ratio fused / naive     : {rate_fused / rate_naive:8.1f}x")

        d_naive = jax.vmap(naive_geodesic, (0, 0, None, None))(
            jnp.asarray(x[:200]), jnp.asarray(votes[:200]), k, z)
        d_exact = space.geodesic(x[:200], votes[:200], k)
        print(f"naive - exact distance  : max {float(jnp.max(d_naive - d_exact)):.2e} "
              "(sampling over-estimates)")

        gg = jax.jit(space.geodesic_and_grad, static_argnames=("through", "n_newton"))
        xs, ys = jnp.asarray(x[:, None, :]), jnp.asarray(votes[None, :3000, :])
        t_small = best_time(gg, xs, ys, k, repeats=10)
        print(f"jit(geodesic_and_grad) x {tuple(xs.shape)} vs y {tuple(ys.shape)}: "
              f"{t_small * 1e3:.2f} ms")

        for name, (a, b) in {
            "shape votes": (shape_votes(rng, args.pairs, dim, k),
                            shape_votes(rng, args.pairs, dim, k)),
            "box |x_i| <= k + 1": (outside_box(rng, args.pairs, dim, k, k + 1),
                                   outside_box(rng, args.pairs, dim, k, k + 1)),
        }.items():
            paper = np.asarray(space.geodesic(a, b, k, "paper"))
            fixed = np.asarray(space.geodesic(a, b, k, "fixed"))
            valid = np.asarray(space.geodesic(a, b, k, "valid"))
            over = fixed - paper
            big = over > 1e-4
            rel = over[big] / np.maximum(paper[big], 1e-6)
            print(f"[{name}] fixed z over-estimates d for {big.mean():.1%} of pairs: "
                  f"median {np.median(over[big]):.3f}, max {over.max():.3f} "
                  f"(relative median {np.median(rel):.1%})")
            near = paper < 3 * (0.025 if dim == 2 else 0.08)  # within 3 kernel sizes
            print(f"[{name}]   ... among pairs within 3 kernel sizes: {big[near].mean():.1%}")
            differ = valid - paper > 1e-4
            print(f"[{name}] valid differs from paper for {differ.mean():.2%} of pairs "
                  f"(max {np.max(valid - paper):.3f})")


if __name__ == "__main__":
    main()
