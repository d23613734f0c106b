"""The test harness itself (the top-level `conftest.py`): its cache and its sliced kernel polls."""

import asyncio
import os
import queue
import time
from types import SimpleNamespace

import jax
import pytest
from jupyter_client import channels


class _Socket:
    """A shell socket whose first `misses` polls return nothing, like a missed wake-up."""

    def __init__(self, misses=None):
        self.misses, self.timeouts = misses, []

    async def poll(self, timeout_ms):
        self.timeouts.append(timeout_ms)
        if self.misses is None:
            return 0
        self.misses -= 1
        return int(self.misses < 0)


def _channel(socket):
    async def recv():
        return {"msg_type": "execute_reply"}

    return SimpleNamespace(socket=socket, _recv=recv)


def test_kernel_polls_are_sliced_and_still_return_the_message():
    get_msg = channels.AsyncZMQSocketChannel.get_msg
    assert hasattr(get_msg, "__wrapped__")
    socket = _Socket(misses=2)
    start = time.monotonic()
    msg = asyncio.run(get_msg(_channel(socket), timeout=300))
    assert msg == {"msg_type": "execute_reply"}
    assert time.monotonic() - start < 5
    # three polls of at most a second each, instead of one of 300 s that could miss the reply
    assert len(socket.timeouts) == 3 and max(socket.timeouts) <= 1000


def test_sliced_poll_keeps_the_timeout_and_raises_empty():
    socket = _Socket()
    start = time.monotonic()
    with pytest.raises(queue.Empty):
        asyncio.run(channels.AsyncZMQSocketChannel.get_msg(_channel(socket), timeout=0.2))
    assert 0.2 <= time.monotonic() - start < 2
    assert max(socket.timeouts) <= 200


def test_run_shares_one_compilation_cache_folder():
    path = os.environ["JAX_COMPILATION_CACHE_DIR"]
    assert os.path.isdir(path)
    assert jax.config.jax_compilation_cache_dir == path
