"""The test harness: `conftest.py`'s cache and sliced polls, and `symlib.course`'s execute."""

import asyncio
import os
import queue
from types import SimpleNamespace

import jax
import pytest
from jupyter_client import channels

from symlib import course

# jupyter_client's own wait, whether or not conftest.py has wrapped it
_GET_MSG = getattr(channels.AsyncZMQSocketChannel.get_msg, "__wrapped__",
                   channels.AsyncZMQSocketChannel.get_msg)


class _Clock:
    """A monotonic clock that moves only when the fake socket waits."""

    def __init__(self):
        self.now = 0.0

    def monotonic(self):
        return self.now


class _Socket:
    """A shell socket whose first `misses` polls wait their whole timeout and return nothing.

    That is a missed wake-up; with ``misses=None`` no message ever comes.
    """

    def __init__(self, clock, misses=None):
        self.clock, self.misses, self.timeouts = clock, misses, []

    async def poll(self, timeout_ms):
        self.timeouts.append(timeout_ms)
        if self.misses is not None and self.misses == 0:
            return 1
        self.clock.now += timeout_ms / 1000
        if self.misses is not None:
            self.misses -= 1
        return 0


def _channel(socket):
    async def recv():
        return {"msg_type": "execute_reply"}

    return SimpleNamespace(socket=socket, _recv=recv)


@pytest.fixture
def clock(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(course, "time", SimpleNamespace(monotonic=clock.monotonic))
    return clock


def test_the_harness_slices_the_polls_of_nbmakes_clients():
    assert channels.AsyncZMQSocketChannel.get_msg.__wrapped__ is _GET_MSG


def test_sliced_poll_returns_a_message_that_one_long_poll_missed(clock):
    socket = _Socket(clock, misses=2)
    msg = asyncio.run(course.sliced_poll(_GET_MSG)(_channel(socket), timeout=300))
    assert msg == {"msg_type": "execute_reply"}
    # one-second polls until the third, which sees the reply; one poll of 300 s would have
    # waited out the whole timeout
    assert socket.timeouts == [1000, 1000, 1000]
    assert clock.now == 2.0


def test_sliced_poll_keeps_the_timeout_and_raises_empty(clock):
    socket = _Socket(clock)
    with pytest.raises(queue.Empty):
        asyncio.run(course.sliced_poll(_GET_MSG)(_channel(socket), timeout=2.5))
    assert socket.timeouts == [1000, 1000, 500]
    assert clock.now == 2.5


def test_run_shares_one_compilation_cache_folder():
    path = os.environ["JAX_COMPILATION_CACHE_DIR"]
    assert os.path.isdir(path)
    assert jax.config.jax_compilation_cache_dir == path


def test_course_execute_runs_a_notebook_in_place(tmp_path, capsys):
    import nbformat

    path = tmp_path / "tiny.ipynb"
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 6 * 7"),
                                         nbformat.v4.new_code_cell("print(x)")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, path)
    assert course.main(["execute", str(path)]) == 0
    assert "executed" in capsys.readouterr().out
    ran = nbformat.read(path, as_version=4)
    assert ran.cells[1].outputs[0]["text"] == "42\n"
    assert [c.execution_count for c in ran.cells] == [1, 2]


def test_course_execute_names_a_missing_notebook(tmp_path, capsys):
    assert course.main(["execute", str(tmp_path / "missing.ipynb")]) == 2
    assert "missing.ipynb" in capsys.readouterr().err
