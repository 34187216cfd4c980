"""The Rerun viewer processes impactlog starts: a native viewer to stream to, or a served web viewer.

Rerun 0.41's Python API binds every server it starts on all interfaces (``rr.spawn``, ``serve_grpc`` and
``serve_web_viewer`` take a port but no address; ``GrpcServerSink`` takes one, the web-viewer server does
not), and ``rr.spawn`` finds the viewer only through ``PATH``. So both are run here as the ``rerun``
executable that the ``rerun-sdk`` wheel installs (``rerun_cli``, found beside the running interpreter,
not through ``PATH``) with ``--bind ADDR`` (default 127.0.0.1: nothing is reachable from another
machine unless asked for) and the recording is sent to it with ``connect_grpc``:

- :func:`spawn_viewer`: ``rerun --bind ADDR --port PORT`` (the native viewer, which listens for SDKs
  on PORT); a viewer already listening there gets the recording (as ``rr.spawn`` does).
- :func:`serve_web_viewer`: ``rerun --serve-web --bind ADDR --port GRPC --web-viewer-port WEB``, a gRPC
  server that buffers the recording for late viewers and an HTTP server for the web viewer; stopped
  with :meth:`Served.stop` (and when this process dies, on Linux).

A port in use is a :class:`~impactlog.errors.ViewerError` naming it before anything is started.
"""

from __future__ import annotations

import errno
import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote

from impactlog.errors import ViewerError

BIND = "127.0.0.1"
"""The default address of every viewer server impactlog starts (``--bind``)."""
GRPC_PORT = 9876
"""The default gRPC port (``--grpc-port``): the one ``rerun`` and ``rr.connect_grpc()`` use."""
WEB_PORT = 9090
"""The default HTTP port of the served web viewer (``--web-port``), Rerun's."""
START_TIMEOUT_S = 30.0
"""How long a started viewer may take to listen on its ports [s]."""
SERVER_MEMORY_LIMIT = "1GiB"
"""What the served gRPC server buffers for late viewers (Rerun's default)."""


def find_viewer() -> Path | None:
    """The ``rerun`` executable matching the running SDK, or None.

    Looked for, in order: the binary in the ``rerun_cli`` package of this interpreter (installed with
    ``rerun-sdk``), ``rerun`` beside ``sys.executable`` (a virtual environment's ``bin/``), then ``PATH``.
    """
    spec = importlib.util.find_spec("rerun_cli")
    candidates = []
    if spec is not None and spec.submodule_search_locations:
        candidates += [Path(p) / ("rerun.exe" if os.name == "nt" else "rerun") for p in spec.submodule_search_locations]
    candidates.append(Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun"))
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    found = shutil.which("rerun")
    return Path(found) if found else None


def _host(bind: str) -> str:
    """The address a local client uses to reach a server bound to ``bind`` (URL form)."""
    if bind in ("0.0.0.0", ""):
        return "127.0.0.1"
    if bind == "::":
        return "[::1]"
    return f"[{bind}]" if ":" in bind else bind


def grpc_url(bind: str = BIND, port: int = GRPC_PORT) -> str:
    """The ``rerun+http://HOST:PORT/proxy`` URL of a viewer or server listening on ``bind:port``."""
    return f"rerun+http://{_host(bind)}:{port}/proxy"


def _family(bind: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in bind else socket.AF_INET


def check_address(bind: str) -> None:
    """Refuse an address this machine cannot listen on (one line naming it)."""
    try:
        socket.inet_pton(_family(bind), bind)
    except OSError:
        raise ViewerError(
            f"--bind: expected an IP address of this machine (e.g. 127.0.0.1, 0.0.0.0, ::), found '{bind}'"
        ) from None
    with socket.socket(_family(bind), socket.SOCK_STREAM) as s:
        try:
            s.bind((bind, 0))
        except OSError as exc:
            raise ViewerError(f"--bind {bind}: not an address of this machine ({exc.strerror})") from None


def check_port(flag: str, port: int) -> None:
    """Refuse a port number a server cannot listen on (one line naming the flag)."""
    if not 1 <= port <= 65535:
        raise ViewerError(f"{flag}: expected a TCP port 1-65535, found {port}")


def port_in_use(bind: str, port: int) -> bool:
    """True when a socket cannot listen on ``bind:port`` because another one does."""
    with socket.socket(_family(bind), socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers do: TIME_WAIT is not "in use"
        try:
            s.bind((bind, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                return True
            raise ViewerError(f"cannot listen on {bind}:{port}: {exc.strerror}") from None
    return False


def _listening(bind: str, port: int) -> bool:
    """True when something accepts connections on ``bind:port`` (its local address for a wildcard)."""
    host = _host(bind).strip("[]")
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def _die_with_parent() -> None:  # pragma: no cover (runs in the child between fork and exec)
    """Linux: the served viewer gets SIGTERM when impactlog dies, even by SIGKILL."""
    try:
        # here, in the child between fork and exec (Linux only)
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


@dataclass
class Served:
    """A started viewer process: its gRPC URL, the web viewer's URL (served) and the process."""

    grpc_url: str
    web_url: str | None
    process: subprocess.Popen[bytes] | None = field(repr=False, default=None)

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def stop(self, timeout_s: float = 10.0) -> None:
        """Terminate the process this module started (a served viewer), waiting for it."""
        if self.process is not None:
            stop_process(self.process, timeout_s)


def stop_process(proc: subprocess.Popen[Any], timeout_s: float = 10.0) -> None:
    """Terminate ``proc`` if it still runs and wait for it; kill it when it has not ended in ``timeout_s``."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout_s)


def connect_client(url: str, proc: subprocess.Popen[Any] | None, timeout_s: float, *, poll_s: float = 0.1) -> Any:
    """A ``rerun.experimental.ViewerClient`` on the viewer at ``url`` as soon as it answers; None when
    ``proc`` (the viewer's process, when the caller started it) ended or ``timeout_s`` passed first."""
    from rerun.experimental import ViewerClient  # rerun: only where a client is asked for

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            client = ViewerClient.connect(url)
            client.get_state()
            return client
        except OSError:  # not answering yet (the client raises ConnectionError "transport error"): try again
            if (proc is not None and proc.poll() is not None) or time.monotonic() > deadline:
                return None
            time.sleep(poll_s)


def _start(cmd: list[str], ports: list[int], bind: str, *, detach: bool, what: str) -> subprocess.Popen[bytes]:
    """Start ``cmd`` and wait until it listens on every port; a ViewerError with its last line if it dies."""
    env = dict(os.environ, RERUN_APP_ONLY="true")  # as rr.spawn does: an app, no analytics prompt
    log = tempfile.TemporaryFile()  # its log (not a pipe: a pipe nobody reads would block or break it)
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=log,
        env=env,
        start_new_session=detach,
        preexec_fn=None if detach or not sys.platform.startswith("linux") else _die_with_parent,
    )
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not all(_listening(bind, p) for p in ports):
            if proc.poll() is not None:
                log.seek(0)
                err = log.read().decode(errors="replace").strip().splitlines()
                last = err[-1] if err else f"exit status {proc.returncode}"
                raise ViewerError(f"{what} ({cmd[0]}) stopped before listening on {bind}:{ports}: {last[-300:]}")
            if time.monotonic() > deadline:
                proc.terminate()
                raise ViewerError(f"{what} ({cmd[0]}) did not listen on {bind}:{ports} within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.05)
    finally:
        log.close()  # the child keeps its own descriptor
    return proc


def _executable() -> Path:
    exe = find_viewer()
    if exe is None:
        raise ViewerError(
            f"no Rerun viewer executable: not in the rerun_cli package, not beside {sys.executable}, "
            "not on PATH (pip install rerun-sdk installs it)"
        )
    return exe


def spawn_viewer(
    recording: Any,
    *,
    blueprint: Any = None,
    bind: str = BIND,
    port: int = GRPC_PORT,
    executable: Path | None = None,
    headless: bool = False,
) -> Served:
    """Start a native viewer listening on ``bind:port`` (or use the one already there) and send ``recording``.

    Args:
        recording: the ``rr.RecordingStream`` to stream to it.
        blueprint: its default blueprint.
        executable: the ``rerun`` executable (default :func:`find_viewer`).
        headless: the viewer without a window (``rerun --headless``, for tests and screenshots).

    Returns:
        The viewer's URL; ``process`` is None when a viewer already listened there. The spawned viewer
        is detached: it stays open after this process ends, as ``rr.spawn``'s.
    """
    check_address(bind)
    check_port("--grpc-port", port)
    url = grpc_url(bind, port)
    proc = None
    if not (port_in_use(bind, port) and _listening(bind, port)):
        exe = executable or _executable()
        cmd = [str(exe), "--bind", bind, "--port", str(port), "--memory-limit", "75%", "--expect-data-soon"]
        proc = _start(cmd + (["--headless"] if headless else []), [port], bind, detach=True, what="the Rerun viewer")
    recording.connect_grpc(url, default_blueprint=blueprint)
    return Served(grpc_url=url, web_url=None, process=proc)


def serve_web_viewer(
    recording: Any,
    *,
    blueprint: Any = None,
    bind: str = BIND,
    grpc_port: int = GRPC_PORT,
    web_port: int = WEB_PORT,
    executable: Path | None = None,
) -> Served:
    """Serve ``recording`` to web viewers: a gRPC server on ``bind:grpc_port`` and the web viewer on
    ``bind:web_port``, in a ``rerun --serve-web`` process that stops with this one.

    Raises:
        ViewerError: a port in use or equal to the other, an address not of this machine, no executable.
    """
    check_address(bind)
    if grpc_port == web_port:
        raise ViewerError(f"--grpc-port and --web-port must differ, found {grpc_port} for both")
    for flag, port in (("--grpc-port", grpc_port), ("--web-port", web_port)):
        check_port(flag, port)
        if port_in_use(bind, port):
            raise ViewerError(
                f"{flag} {port}: {bind}:{port} is already in use (another `--serve` or a Rerun viewer?); "
                f"choose another port with {flag} PORT"
            )
    exe = executable or _executable()
    cmd = [
        str(exe), "--serve-web", "--bind", bind, "--port", str(grpc_port), "--web-viewer-port", str(web_port),
        "--server-memory-limit", SERVER_MEMORY_LIMIT,
    ]  # fmt: skip
    proc = _start(cmd, [grpc_port, web_port], bind, detach=False, what="the Rerun web-viewer server")
    url = grpc_url(bind, grpc_port)
    try:
        recording.connect_grpc(url, default_blueprint=blueprint)
    except Exception:
        proc.terminate()
        raise
    # theme=dark: the web viewer otherwise opens light, where the arrows' scale chips are nearly invisible
    # (the query parameter is honoured by Rerun 0.41's web viewer: checked in headless Chromium)
    web = f"http://{_host(bind)}:{web_port}/?url={quote(url, safe='')}&theme=dark"
    return Served(grpc_url=url, web_url=web, process=proc)
