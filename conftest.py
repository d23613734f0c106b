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
reply with one poll of the kernel's shell socket, as long as the cell timeout (300 s here);
pyzmq's poller now and then misses a reply that has already arrived, and the notebook then waits
out the whole timeout after its cell has finished. nbmake builds its clients itself, so this
harness wraps jupyter_client's ``AsyncZMQSocketChannel.get_msg`` for the test process with
`symlib.course.sliced_poll` (the wrapper ``python -m symlib.course execute`` gives its own
clients): every wait polls in slices of a second, and the result of every wait is unchanged.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile


def _share_compilation_cache():
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return
    path = tempfile.mkdtemp(prefix="symlib-test-jax-cache-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = path
    # the command line's threshold: a program that compiles faster than this is cheaper to
    # compile than to read back (symlib.cli does not import JAX, so the variable still counts)
    from symlib.cli import CACHE_MIN_COMPILE_SECS

    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", str(CACHE_MIN_COMPILE_SECS))


def _slice_kernel_polls():
    try:
        from jupyter_client.channels import AsyncZMQSocketChannel
    except ImportError:  # without the notebook extras there is no kernel to talk to
        return
    from symlib.course import sliced_poll

    if not hasattr(AsyncZMQSocketChannel.get_msg, "__wrapped__"):
        AsyncZMQSocketChannel.get_msg = sliced_poll(AsyncZMQSocketChannel.get_msg)


_share_compilation_cache()
_slice_kernel_polls()  # after the cache's environment: symlib.course is imported here
