"""Tests of the Choreonoid WorldLogFile reader (parsers/choreonoid_worldlog.py), on logs written by a
Python port of WorldLogFileItem's writer (beginFrameOutput, outputLinkPositions, outputDeviceState)."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from impactlog.parsers._common import resolve_robot
from impactlog.parsers.choreonoid_worldlog import read_worldlog

from impactlog import names, parsers
from impactlog.errors import ParseError

HRP2 = resolve_robot(None)
SAME = object()  # a device whose state object did not change since the previous frame


class WorldLogWriter:
    """WorldLogFileItem's output, byte for byte: little-endian ints, float32 values, size headers
    patched after each block, unchanged device states as -1 + the file position of the earlier record."""

    def __init__(self, bodies: list[str]) -> None:
        head = b"".join(struct.pack("<h", len(b.encode())) + b.encode() for b in bodies)
        self.data = bytearray(struct.pack("<i", len(head)) + head)
        self.last_frame = 0
        self.cache: dict[tuple[int, int], int] = {}
        self.starts: list[int] = []  # byte offset of every frame

    def _block(self, ident: int, payload: bytes) -> bytes:
        return struct.pack("<Bi", ident, len(payload)) + payload

    def frame(self, time: float, bodies: list[dict[str, Any]]) -> None:
        """One frame: per body ``links`` (x y z qx qy qz qw each), ``joints``, ``devices`` (arrays,
        None for no state, SAME for unchanged)."""
        pos = len(self.data)
        self.starts.append(pos)
        prev = pos - self.last_frame if self.last_frame else 0
        self.last_frame = pos
        payload = bytearray()
        start = pos + 12  # absolute position of the payload
        for b, st in enumerate(bodies):
            inner = bytearray()
            if "links" in st:
                links = np.asarray(st["links"], dtype=np.float64).reshape(-1, 7)[:, [0, 1, 2, 6, 3, 4, 5]]
                inner += self._block(1, struct.pack("<h", links.shape[0]) + links.astype("<f4").tobytes())
            if "joints" in st:
                q = np.asarray(st["joints"], dtype="<f4")
                inner += self._block(2, struct.pack("<h", q.size) + q.tobytes())
            if "devices" in st:
                # absolute position of this device-states payload: body block header (5) + inner so far + its header (5)
                dev_abs = start + len(payload) + 5 + len(inner) + 5
                dev = bytearray()
                for k, state in enumerate(st["devices"]):
                    here = dev_abs + len(dev)
                    if state is SAME:
                        dev += struct.pack("<hi", -1, self.cache[(b, k)])
                        continue
                    self.cache[(b, k)] = here
                    arr = np.zeros(0) if state is None else np.asarray(state, dtype="<f4")
                    dev += struct.pack("<h", arr.size) + arr.astype("<f4").tobytes()
                inner += self._block(3, bytes(dev))
            payload += self._block(0, bytes(inner))
        self.data += struct.pack("<ifi", prev, time, len(payload)) + payload

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.data))
        return path


def _simulation(n: int = 200, dt: float = 0.001) -> tuple[WorldLogWriter, dict[str, np.ndarray]]:
    """HRP2 walking forward 0.2 m/s with 30 joints, gsensor, gyrometer, two foot sensors; a static floor."""
    w = WorldLogWriter(["HRP2", "Floor"])
    rng = np.random.default_rng(3)
    t = np.arange(n) * dt
    q = rng.normal(0, 0.3, (n, 30))
    fz = 280.0 + 10 * np.sin(2 * np.pi * t)
    for i in range(n):
        rf = [1.0, 2.0, fz[i], 0.1, 0.2, 0.3]
        lf = SAME if i % 4 else [0.0, 0.0, 270.0, 0.0, 0.0, 0.0]  # changes every 4th frame
        w.frame(
            float(t[i]),
            [
                {
                    "links": [0.2 * t[i], 0.0, 0.6487, 0.0, 0.0, np.sin(0.05), np.cos(0.05)],
                    "joints": q[i],
                    "devices": [[0.0, 0.0, 9.8], [0.01, 0.0, 0.0], rf, lf],
                },
                {"links": [0, 0, 0, 0, 0, 0, 1], "devices": []},
            ],
        )
    return w, {"t": t, "q": q, "fz": fz}


DEVICES = {"devices": {"HRP2": ["gsensor", "gyrometer", "rfsensor", "lfsensor"]}}


def test_simulation_signals(tmp_path: Path) -> None:
    """Root pose -> base, joints -> q, devices by the mapping's names; float32 values and times."""
    w, ref = _simulation()
    p = w.save(tmp_path / "sim.log")
    trial = read_worldlog(p, naming=HRP2, mapping=DEVICES)
    assert trial.role == names.ROLE_SIMULATED and trial.meta["bodies"] == ["HRP2", "Floor"]
    q = trial["q"]
    assert q.columns == HRP2.names and q.rows == 200
    assert np.array_equal(q.values, ref["q"].astype(np.float32).astype(np.float64))
    assert np.array_equal(q.t_ns, np.arange(200) * 1_000_000)  # float32 times back to the 1 ms steps
    base = trial["base"].values
    assert np.allclose(base[:, 0], 0.2 * ref["t"], atol=1e-7) and np.all(base[:, 2] == np.float32(0.6487))
    assert np.allclose(base[0, 3:], [0, 0, np.sin(0.05), np.cos(0.05)], atol=1e-7)
    rf = trial["wrench/rfsensor"]
    assert rf.columns == names.WRENCH_COLUMNS and np.allclose(rf.values[:, 2], ref["fz"], rtol=1e-7)
    lf = trial["wrench/lfsensor"]  # -1 references resolved to the earlier record
    assert lf.rows == 200 and np.all(lf.values[:, 2] == 270.0)
    assert trial["imu/gsensor/acc"].values[0].tolist() == [0.0, 0.0, np.float32(9.8)]
    assert trial["imu/gyrometer/gyro"].rows == 200
    assert trial["Floor/pose"].values[0].tolist() == [0, 0, 0, 0, 0, 0, 1]


def test_devices_unnamed_without_mapping(tmp_path: Path) -> None:
    """Without a mapping the devices keep their index (the log holds no device names)."""
    w, _ = _simulation(10)
    trial = parsers.read(w.save(tmp_path / "sim.log"))
    assert {"HRP2/device0", "HRP2/device2", "HRP2/device3"} <= set(trial.signals)
    assert trial["HRP2/device2"].columns == ("v0", "v1", "v2", "v3", "v4", "v5")
    with pytest.raises(ParseError, match=r"unknown key\(s\) sensors in the world-log mapping"):
        read_worldlog(tmp_path / "sim.log", naming=HRP2, mapping={"sensors": {}})


def test_device_without_state_and_all_links(tmp_path: Path) -> None:
    """A device with no state in some frames has samples only where it has one; all-link records
    become <body>/links."""
    w = WorldLogWriter(["arm"])
    for i in range(6):
        links = [[0.0, 0.0, 0.1 * i, 0, 0, 0, 1], [1.0, 0.0, 0.0, 0, 0, 0, 1]]
        w.frame(i * 0.01, [{"links": links, "joints": [0.1 * i], "devices": [None if i % 2 else [float(i)]]}])
    trial = read_worldlog(w.save(tmp_path / "arm.log"), naming=resolve_robot(["elbow"]))
    assert trial["arm/links"].columns[:3] == ("link0.x", "link0.y", "link0.z")
    assert trial["arm/links"].values[3, 2] == np.float32(0.3)
    d = trial["arm/device0"]
    assert d.t_ns.tolist() == [0, 20_000_000, 40_000_000] and d.values[:, 0].tolist() == [0.0, 2.0, 4.0]
    assert trial["q"].columns == ("elbow",)


def test_truncated_and_lenient(tmp_path: Path) -> None:
    """A log cut inside frame 150: frame index and byte in the error; lenient keeps the 150 before."""
    w, _ = _simulation()
    cut = tmp_path / "cut.log"
    cut.write_bytes(bytes(w.data)[: w.starts[150] + 40])
    with pytest.raises(
        ParseError, match=rf"frame 150 at byte {w.starts[150]}: truncated \(\d+ of \d+ data bytes\).*150 frames"
    ):
        read_worldlog(cut, naming=HRP2)
    with pytest.warns(parsers.ParserWarning, match="kept the 150 frames before it"):
        trial = read_worldlog(cut, naming=HRP2, lenient=True)
    assert trial["q"].rows == 150 and trial.meta["skipped_rows"] == 1


def test_bad_header_and_empty(tmp_path: Path) -> None:
    """A header size past the end of the file, no bodies, no frames: each a clear error."""
    p = tmp_path / "x.log"
    p.write_bytes(struct.pack("<i", 1000) + b"\x04\x00HRP2")
    with pytest.raises(ParseError, match=r"not a Choreonoid world log \(header size 1000 does not fit a file of 10"):
        read_worldlog(p, naming=HRP2)
    p.write_bytes(struct.pack("<i", 0))
    with pytest.raises(ParseError, match="without bodies"):
        read_worldlog(p, naming=HRP2)
    p.write_bytes(WorldLogWriter(["HRP2"]).data)
    with pytest.raises(ParseError, match=r"no frames in the world log \(bodies: HRP2\)"):
        read_worldlog(p, naming=HRP2)


def test_time_going_back(tmp_path: Path) -> None:
    """Frame times must increase (float32 seconds): the frame is named; lenient skips it."""
    w = WorldLogWriter(["b"])
    for t in (0.0, 0.01, 0.02, 0.015, 0.03):
        w.frame(t, [{"joints": [t]}])
    p = w.save(tmp_path / "b.log")
    with pytest.raises(ParseError, match=r"frame 3 at byte 91: time 0.015 s is not after the previous frame's 0.02 s"):
        read_worldlog(p, naming=resolve_robot(["j"]))
    with pytest.warns(parsers.ParserWarning, match="1 frame"):
        trial = read_worldlog(p, naming=resolve_robot(["j"]), lenient=True)
    assert trial["q"].rows == 4


def test_detect_and_cli(tmp_path: Path) -> None:
    """A binary .log is a world log, a %-headed .log a legacy HRP-2 log; `impactlog info` reads it."""
    w, _ = _simulation(20)
    p = w.save(tmp_path / "sim.log")
    assert parsers.detect(p).name == "choreonoid-worldlog"
    (tmp_path / "motion.log").write_text("%JA0 clockv2\n0.1 0.0\n")
    assert parsers.detect(tmp_path / "motion.log").name == "hrp2-legacy"
    info = subprocess.run(
        [sys.executable, "-m", "impactlog", "info", str(p)], capture_output=True, text=True, check=False
    )
    assert info.returncode == 0, info.stderr
    assert "HRP2/device3" in info.stdout and "base" in info.stdout


def test_corrupt_block_named_or_skipped(tmp_path: Path) -> None:
    """A body block whose size overruns its frame: frame index and byte, or (lenient) the frame skipped."""
    w, _ = _simulation(20)
    data = bytearray(w.data)
    data[w.starts[5] + 13 : w.starts[5] + 17] = struct.pack("<i", 10**6)  # frame 5's BODY_STATE size
    p = tmp_path / "c.log"
    p.write_bytes(bytes(data))
    with pytest.raises(
        ParseError, match=rf"frame 5 at byte {w.starts[5]}: body block at byte {w.starts[5] + 12} of size"
    ):
        read_worldlog(p, naming=HRP2)
    with pytest.warns(parsers.ParserWarning, match="1 corrupt frame"):
        trial = read_worldlog(p, naming=HRP2, lenient=True)
    assert trial["q"].rows == 19 and trial.meta["skipped_rows"] == 1 and 5_000_000 not in trial["q"].t_ns


def test_missing_file(tmp_path: Path) -> None:
    """A world log that does not exist: a ParseError naming it."""
    with pytest.raises(ParseError, match=r"cannot read the world log \(No such file or directory\): .*nope.log"):
        read_worldlog(tmp_path / "nope.log", naming=HRP2)
