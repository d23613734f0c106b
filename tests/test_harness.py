"""The test harness: `conftest.py`'s cache, and `symlib.course`'s sliced polls and execute."""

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


def test_course_execute_runs_a_notebook_in_place(tmp_path, capsys):
    import nbformat

    from symlib import course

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
    from symlib import course

    assert course.main(["execute", str(tmp_path / "missing.ipynb")]) == 2
    assert "missing.ipynb" in capsys.readouterr().err
