"""The viewer processes impactlog starts (impactlog.viewer): found without PATH, listening on 127.0.0.1
unless --bind says otherwise, on the ports asked for, with one-line errors for a port in use."""

from __future__ import annotations

import glob
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, viewer
from impactlog.cli import main
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial

BIN = Path(sys.executable).parent
CLEAN_PATH = "/usr/bin:/bin"  # no virtual environment on it, as pipx or /path/to/venv/bin/impactlog run


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listeners(port: int) -> set[str]:
    """Local addresses of the sockets listening on TCP ``port`` (Linux /proc/net/tcp and tcp6)."""
    out = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state != "0A" or int(p, 16) != port:  # 0A = LISTEN
                continue
            raw = bytes.fromhex(addr)
            if width == 8:
                out.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
            else:  # four little-endian 32-bit words
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                out.add(socket.inet_ntop(socket.AF_INET6, words))
    return out


def _external_address() -> str | None:
    """A non-loopback IPv4 address of this machine (none on an isolated box)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: no packet is sent by a UDP connect
            addr = s.getsockname()[0]
    except OSError:
        return None
    return None if addr.startswith("127.") else addr


def _small_trial(tmp: Path) -> Path:
    """One second of the shipped robot standing (the served recording need not be big)."""
    robot = load_robot()
    t_ns = np.arange(101, dtype=np.int64) * 10_000_000
    q = np.tile(robot.half_sitting(), (len(t_ns), 1))
    return Trial({names.Q: Signal.canonical(names.Q, t_ns, q, robot.joint_names)}, robot="tetsu").save(tmp / "stand")


def test_the_viewer_is_found_without_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """With PATH empty the rerun executable of this interpreter's rerun-sdk is found (rerun_cli)."""
    import rerun_cli

    monkeypatch.setenv("PATH", "")
    exe = viewer.find_viewer()
    assert exe == Path(rerun_cli.__file__).parent / "rerun"
    assert subprocess.run([str(exe), "--version"], capture_output=True, text=True).stdout.startswith("rerun-cli 0.41")


def test_serve_listens_on_loopback_only_and_prints_the_url(tmp_path: Path) -> None:
    """`view TRIAL --serve --grpc-port G --web-port W`, run as the venv's entry point with a PATH lacking
    the venv: both ports listen on 127.0.0.1 and nowhere else, the printed web-viewer URL answers with the
    viewer's page, the external address is refused; Ctrl-C ends it and its server."""
    trial = _small_trial(tmp_path)
    grpc, web = _free_port(), _free_port()
    env = {"PATH": CLEAN_PATH, "HOME": str(tmp_path), "LANG": "C.UTF-8"}
    proc = subprocess.Popen(
        [str(BIN / "impactlog"), "view", str(trial), "--serve", "--grpc-port", str(grpc), "--web-port", str(web)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    try:
        lines = []
        assert proc.stdout is not None
        for line in proc.stdout:  # the recording is sent, then "serving; press Ctrl-C to stop"
            lines.append(line)
            if line.startswith("serving;"):
                break
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&theme=dark"
        assert (
            next(ln for ln in lines if ln.startswith(f"{trial}:"))
            == f"{trial}: serving on 127.0.0.1: open {url} (gRPC rerun+http://127.0.0.1:{grpc}/proxy)\n"
        )
        assert _listeners(grpc) == {"127.0.0.1"} and _listeners(web) == {"127.0.0.1"}
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
        ext = _external_address()
        if ext is not None:
            for port in (grpc, web):
                with pytest.raises(ConnectionRefusedError), socket.create_connection((ext, port), timeout=5):
                    pass
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert _listeners(grpc) == set() and _listeners(web) == set()  # the server went with it


@pytest.mark.parametrize("which", ["--grpc-port", "--web-port"])
def test_a_port_in_use_is_a_one_line_error(tmp_path: Path, which: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A second `--serve` on a port in use (here: any socket listening on it) exits 1 with one line."""
    trial = _small_trial(tmp_path)
    ports = {"--grpc-port": _free_port(), "--web-port": _free_port()}
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", ports[which]))
        busy.listen()
        args = ["view", str(trial), "--serve", "--grpc-port", str(ports["--grpc-port"])]
        assert main([*args, "--web-port", str(ports["--web-port"])]) == 1
    err = capsys.readouterr().err
    assert err == (
        f"impactlog: error: {which} {ports[which]}: 127.0.0.1:{ports[which]} is already in use (another `--serve` "
        f"or a Rerun viewer?); choose another port with {which} PORT\n"
    )


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--bind", "localhost"], "--bind: expected an IP address of this machine (e.g. 127.0.0.1, 0.0.0.0, ::)"),
        (["--bind", "192.0.2.7"], "--bind 192.0.2.7: not an address of this machine"),
        (["--grpc-port", "70000"], "--grpc-port: expected a TCP port 1-65535, found 70000"),
        (["--grpc-port", "9999", "--web-port", "9999"], "--grpc-port and --web-port must differ, found 9999"),
    ],
)
def test_bad_addresses_are_one_line_errors(
    tmp_path: Path, flags: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["view", str(_small_trial(tmp_path)), "--serve", *flags]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_no_viewer_executable_writes_the_recording(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """With a display but no rerun executable anywhere (find_viewer finds none), one line says so and
    names the .rrd written instead, which holds the recording."""
    trial = _small_trial(tmp_path)
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(viewer, "find_viewer", lambda: None)
    monkeypatch.chdir(tmp_path)
    assert main(["view", str(trial)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert next(ln for ln in out if ln.startswith(f"{trial}:")) == (
        f"{trial}: no Rerun viewer executable (not beside {sys.executable}, not on PATH): wrote stand.rrd instead"
    )
    assert (tmp_path / "stand.rrd").stat().st_size > 10_000


@pytest.fixture
def vulkan() -> dict[str, str]:
    """The environment of a headless viewer (software Vulkan)."""
    if not (glob.glob("/usr/share/vulkan/icd.d/*.json") or glob.glob("/etc/vulkan/icd.d/*.json")):
        pytest.skip("no Vulkan driver for a headless viewer (apt-get install mesa-vulkan-drivers)")
    tmp = tempfile.mkdtemp(prefix="impactlog-viewer-")
    return {"XDG_CONFIG_HOME": tmp, "XDG_DATA_HOME": tmp, "WGPU_BACKEND": "vulkan"}


def test_the_spawned_viewer_listens_on_loopback_only(monkeypatch: pytest.MonkeyPatch, vulkan: dict[str, str]) -> None:
    """spawn_viewer (what `view`/`demo` do with a display), with PATH lacking the venv: the viewer listens on
    127.0.0.1:PORT only and receives the recording; a second spawn on that port reuses it."""
    import rerun as rr
    from rerun.experimental import ViewerClient

    for k, v in vulkan.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setenv("PATH", CLEAN_PATH)
    monkeypatch.delenv("DISPLAY", raising=False)
    port = _free_port()
    rec = rr.RecordingStream("impactlog", recording_id="spawned")
    served = viewer.spawn_viewer(rec, port=port, headless=True)
    try:
        assert served.process is not None and served.grpc_url == f"rerun+http://127.0.0.1:{port}/proxy"
        assert _listeners(port) == {"127.0.0.1"}
        rec.log("x", rr.Scalars(1.0))
        rec.flush()
        client = ViewerClient.connect(served.grpc_url)
        deadline = time.monotonic() + 20
        while not any("spawned" in str(r.store_id) for r in client.get_state().recordings):
            assert time.monotonic() < deadline, "the recording did not reach the spawned viewer"
            time.sleep(0.2)
        again = viewer.spawn_viewer(rr.RecordingStream("impactlog", recording_id="again"), port=port)
        assert again.process is None and again.grpc_url == served.grpc_url
    finally:
        rec.disconnect()
        served.stop()
