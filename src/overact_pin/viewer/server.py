"""The Meshcat server subprocess bound to 127.0.0.1, and the connection to a server."""

from __future__ import annotations

import contextlib
import io
import os
import select
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from collections.abc import Iterator, Sequence
from typing import Any

from ..exceptions import InvalidInput, OutputError

#: Seconds to wait for the meshcat server to start or to answer a command.
SERVER_TIMEOUT = 30.0


# ---------------------------------------------------------------------- the server
_SERVER_SCRIPT = r"""
import os, sys
import tornado.ioloop
from meshcat.servers import zmqserver as zs

class LoopbackBridge(zs.ZMQWebSocketBridge):
    def make_app(self):  # meshcat's own app, listening on the loopback interface only
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, address=None, **kw: listen(port, address="127.0.0.1", **kw)
        return app

def orphaned():  # the process that started this server died without stopping it: exit
    if os.getppid() != parent:
        os._exit(0)

port = int(sys.argv[1]) if sys.argv[1] else None
parent = int(sys.argv[2])
bridge = LoopbackBridge(host="127.0.0.1", port=port)
print("zmq_url=" + bridge.zmq_url)
print("web_url=" + bridge.web_url, flush=True)
sys.stdout = open(os.devnull, "w")
tornado.ioloop.PeriodicCallback(orphaned, 1000).start()
bridge.run()
"""


class MeshcatServer:
    """A Meshcat server subprocess bound to 127.0.0.1 (web page and ZeroMQ socket).

    meshcat's own ``start_zmq_server_as_subprocess`` serves the page on every network
    interface; this one binds both sockets to the loopback interface, and exits by itself if
    the process that started it dies without stopping it. The page and its
    JavaScript come from the installed ``meshcat`` package (no internet access).

    Parameters
    ----------
    port
        Port of the web page; ``None`` = the first free port from 7000.
    timeout
        Seconds to wait for the server to start.

    Raises
    ------
    OutputError
        The server did not start (port in use, meshcat missing, timeout); the message quotes
        the server's error output.

    Example
    -------
    >>> with MeshcatServer() as server:
    ...     server.web_url.startswith("http://127.0.0.1:"), server.alive
    (True, True)
    """

    def __init__(self, port: int | None = None, *, timeout: float = SERVER_TIMEOUT) -> None:
        if port is not None and (isinstance(port, bool) or not isinstance(port, int)
                                 or not 0 < port < 65536):
            raise InvalidInput(f"port = {port!r}, expected an integer in [1, 65535]",
                               name="port", value=port)
        self._timeout = float(timeout)
        self._stderr = tempfile.TemporaryFile()
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-u", "-c", _SERVER_SCRIPT, "" if port is None else str(port),
                 str(os.getpid())],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=self._stderr,
                start_new_session=True)
        except OSError as e:
            self._stderr.close()
            raise OutputError(f"cannot start the meshcat server: {e}") from e
        self._finalizer = weakref.finalize(self, _stop_process, self.process, self._stderr)
        try:
            lines = _read_lines(self.process, ("zmq_url=", "web_url="), timeout)
        except OutputError as e:
            detail = self._error_output(timed_out=str(e) == "timeout")
            self.close()
            where = f" on port {port}" if port is not None else ""
            raise OutputError(f"the meshcat server did not start{where}: {detail}",
                              port=port) from None
        self.zmq_url: str = lines["zmq_url="]
        self.web_url: str = lines["web_url="]

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return int(self.process.pid)

    @property
    def alive(self) -> bool:
        """Whether the server process is still running."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server (terminate, then kill after 5 s); idempotent."""
        self._finalizer()

    def _error_output(self, *, timed_out: bool) -> str:
        if timed_out:
            return f"no answer within {self._timeout:g} s"
        try:
            self.process.wait(timeout=5.0)  # its output ended: it is exiting
        except subprocess.TimeoutExpired:
            return "it closed its output but kept running"
        self._stderr.seek(0)
        text = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        last = text[-1] if text else "no error output"
        return f"exit code {self.process.returncode}: {last}"

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.alive else "stopped"
        return f"MeshcatServer({self.web_url!r}, pid={self.pid}, {state})"


def _read_lines(proc: subprocess.Popen[bytes], keys: Sequence[str],
                timeout: float) -> dict[str, str]:
    """Read ``key=value`` lines from ``proc``'s stdout until every key is seen."""
    if proc.stdout is None:
        raise OutputError("no pipe to the server's output")
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout
    buf = b""
    found: dict[str, str] = {}
    try:
        while len(found) < len(keys):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                raise OutputError("timeout")
            chunk = os.read(fd, 4096)
            if not chunk:
                raise OutputError("exited")
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for line in lines:
                text = line.decode("utf-8", "replace").strip()
                for key in keys:
                    if text.startswith(key):
                        found[key] = text[len(key):]
    finally:
        proc.stdout.close()
    return found


def _stop_process(proc: subprocess.Popen[bytes], stderr: Any) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    stderr.close()



@contextlib.contextmanager
def server_errors() -> Iterator[None]:
    """Turn ZeroMQ failures (server gone, no answer) into :class:`OutputError`."""
    import zmq

    try:
        yield
    except zmq.ZMQError as e:
        raise OutputError(f"the meshcat server does not answer: {e}") from e


def connect(zmq_url: str, timeout: float = SERVER_TIMEOUT) -> Any:
    """Connect a ``meshcat.Visualizer`` to ``zmq_url`` without printing its greeting."""
    import zmq

    with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated ioloop module
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat

    probe: Any = zmq.Context.instance().socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        web_url = probe.recv().decode("utf-8")
    except zmq.ZMQError as e:
        raise OutputError(f"no meshcat server answers at {zmq_url!r}: {e}",
                          zmq_url=zmq_url) from e
    finally:
        probe.close()

    # meshcat's public constructor, its greeting (it prints the URL) kept off our stdout; it
    # connects twice and drops its first socket, which pyzmq then reports as unclosed
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    if vis.window.web_url != web_url:
        raise OutputError(f"the meshcat server at {zmq_url!r} changed its page URL while "
                          f"connecting ({web_url!r}, then {vis.window.web_url!r})",
                          zmq_url=zmq_url)
    vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    vis.window.zmq_socket.setsockopt(zmq.LINGER, 0)
    return vis
