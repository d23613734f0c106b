"""Settings for every pytest item: the unit tests and the notebooks that nbmake executes.

One JAX compilation cache for the whole run
-------------------------------------------
Every notebook runs in a fresh kernel, and every chapter runs twice (``notebooks/`` and its
student version in ``exercises/``), so without a shared cache the same programs are compiled
again and again; a cold detection spends most of its time compiling. The test process and the
kernels it starts (they inherit the environment) share one persistent cache in a folder made
for this run, so nothing carries over between runs: every program is still compiled once per
run, and the cache only returns what the same run compiled. Set ``JAX_COMPILATION_CACHE_DIR``
yourself to keep a cache across runs instead.

Kernel replies that arrive unseen
---------------------------------
nbmake runs each notebook through nbclient in the pytest process, and nbclient waits for a cell's
reply with one ``poll`` of the kernel's shell socket, as long as the cell timeout (300 s here).
pyzmq's asyncio poller now and then misses the wake-up of a message that has already arrived (an
edge-triggered ZMQ file descriptor; pyzmq issue 1558 describes the pattern), and then sees the
message only when the poll times out. Measured on this project: about one notebook in five run
in a fresh process waited 300 s after its cell had finished, with both processes idle, and passed
(CI runs took 14 to 22 minutes for the same code). Polling in slices of at most one second finds
such a message within a second; the result of every wait is unchanged (a message if one arrives
before the timeout, else ``queue.Empty``).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import time

POLL_SLICE = 1.0  # seconds


def _sliced(get_msg):
    async def get_msg_sliced(self, timeout=None):
        from queue import Empty

        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = POLL_SLICE if deadline is None else deadline - time.monotonic()
            try:
                return await get_msg(self, timeout=max(0.0, min(POLL_SLICE, left)))
            except Empty:
                if deadline is not None and time.monotonic() >= deadline:
                    raise

    get_msg_sliced.__wrapped__ = get_msg
    return get_msg_sliced


def _patch_kernel_channels():
    try:
        from jupyter_client.channels import AsyncZMQSocketChannel
    except ImportError:  # the notebook extras are not installed: no notebook runs
        return
    if not hasattr(AsyncZMQSocketChannel.get_msg, "__wrapped__"):
        AsyncZMQSocketChannel.get_msg = _sliced(AsyncZMQSocketChannel.get_msg)


def _share_compilation_cache():
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return
    path = tempfile.mkdtemp(prefix="symlib-test-jax-cache-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = path
    # the command line's threshold (`symlib.cli.CACHE_MIN_COMPILE_SECS`): a program that compiles
    # faster than this is cheaper to compile than to read back
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")


_share_compilation_cache()
_patch_kernel_channels()
