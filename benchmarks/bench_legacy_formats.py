"""Legacy HRP-2 logs and mc_rtc .bin logs: our readers against the plain readers people use today.

    .venv/bin/python benchmarks/bench_legacy_formats.py [--minutes 10] [--only hrp2|mc_rtc|worldlog] [--dir DIR]

1. Legacy HRP-2: a ``--minutes`` long 200 Hz pair (``-astate.log`` 176 columns + ``-rstate.log`` 100
   columns, written with ``write_hrp2_legacy``: shortest-repr values), read by ``read_hrp2_legacy`` and by
   ``np.loadtxt(path, comments="%")`` (sot-torque-control's ``load_hrpsys_log.py``), best of 3.
2. mc_rtc: ``--minutes`` of a 200 Hz controller log (t, qIn, qOut, tauIn, alphaIn for 30 joints, ff, 4
   ForceVecd sensors, com, 10 scalars) framed as version 1; ``read_mc_rtc`` against the dict-per-record
   loop of formats.md §4 (``msgpack.unpackb`` per record, ``{name: value}`` per record, then numpy per
   key), best of 3.
3. Choreonoid world log: ``--minutes`` of a 1 kHz simulation (HRP2: root pose, 30 joints, gsensor,
   gyrometer, 4 force sensors; a static floor), built as a numpy structured array in the writer's
   byte layout; ``read_worldlog`` against a frame-by-frame ``struct.unpack_from`` reader, best of 3.
"""

from __future__ import annotations

import argparse
import struct
import tempfile
import time
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
from bench_parsers import _best  # the benchmarks' best-of-n timer
from impactlog.parsers._common import resolve_robot
from impactlog.parsers.choreonoid_worldlog import read_worldlog
from impactlog.parsers.hrp2_legacy import read_hrp2_legacy, write_hrp2_legacy
from impactlog.parsers.mc_rtc import read_mc_rtc

from impactlog import names
from impactlog.store import Signal, Trial

RATE_HZ = 200


def make_trial(minutes: float) -> Trial:
    """A 200 Hz measured trial with every block of the legacy layout (smooth motion, real magnitudes)."""
    n = int(minutes * 60 * RATE_HZ)
    t = np.arange(n, dtype=np.int64) * (1_000_000_000 // RATE_HZ)
    rng = np.random.default_rng(0)
    ts = t / 1e9
    j = resolve_robot(None).names
    assert j is not None
    q = 0.5 * np.sin(2 * np.pi * 0.3 * ts[:, None] + rng.uniform(0, 6, 30)) + 1e-4 * rng.standard_normal((n, 30))
    tr = Trial(role=names.ROLE_MEASURED, start_ns=1_403_256_789_120_000_000)
    tr.add(Signal.canonical(names.Q, t, q, j))
    tr.add(Signal.canonical(names.TAU, t, 20 * q + rng.standard_normal((n, 30)), j))
    tr.add(Signal.canonical(names.Q_REF, t, q + 1e-3, j))
    tr.add(Signal.canonical("dq_ref", t, np.gradient(q, axis=0) * RATE_HZ, j))
    for s in names.FORCE_SENSORS:
        tr.add(Signal.canonical(names.wrench(s), t, rng.normal(0, 50, (n, 6)), names.WRENCH_COLUMNS, frame=s))
    tr.add(Signal.canonical(names.imu_acc("gsensor"), t, rng.normal(0, 0.1, (n, 3)) + [0, 0, 9.81], ("ax", "ay", "az")))
    tr.add(Signal.canonical(names.imu_gyro("gyrometer"), t, rng.normal(0, 0.01, (n, 3)), ("wx", "wy", "wz")))
    base = np.zeros((n, 7))
    base[:, 0] = 0.1 * ts
    base[:, 2] = 0.6487
    base[:, 5] = np.sin(0.05 * ts)
    base[:, 6] = np.cos(0.05 * ts)
    tr.add(Signal.canonical(names.BASE, t, base, names.POSE_COLUMNS))
    tr.add(Signal.canonical(names.ZMP_REF, t, rng.normal(0, 0.05, (n, 3)) * [1, 1, 0], names.XYZ, frame="world"))
    return tr


def bench_hrp2(minutes: float, d: Path) -> None:
    """Legacy pair: read_hrp2_legacy vs np.loadtxt of both files."""
    tr = make_trial(minutes)
    t0 = time.perf_counter()
    files = write_hrp2_legacy(tr, d / "bench")
    wrote = time.perf_counter() - t0
    size = sum(f.stat().st_size for f in files)
    naming = resolve_robot(None)
    ours = _best(lambda: read_hrp2_legacy(d / "bench", naming=naming, zmp_frame="world"))
    plain = _best(lambda: [np.loadtxt(f, comments="%") for f in files])
    rows = tr["q"].rows
    print(f"legacy HRP-2, {minutes:g} min at {RATE_HZ} Hz: 2 files, {rows} lines each, {size / 1e6:.0f} MB")
    print(f"  write_hrp2_legacy {wrote:.2f} s")
    print(f"  read_hrp2_legacy  {ours:.2f} s ({size / 1e6 / ours:.0f} MB/s)")
    print(f"  np.loadtxt        {plain:.2f} s ({size / 1e6 / plain:.0f} MB/s): ours is {plain / ours:.1f}x faster")


def _mc_rtc_log(minutes: float, path: Path) -> int:
    """A version-1 controller log of ``minutes`` at 200 Hz; returns the record count."""
    n = int(minutes * 60 * RATE_HZ)
    rng = np.random.default_rng(1)
    keys: list[tuple[int, str]] = [(11, "t"), (21, "qIn"), (21, "qOut"), (21, "tauIn"), (21, "alphaIn"), (18, "ff")]
    keys += [
        (19, s) for s in ("RightFootForceSensor", "LeftFootForceSensor", "RightHandForceSensor", "LeftHandForceSensor")
    ]
    keys += [(14, "com")] + [(11, f"perf_{i}") for i in range(10)]
    q = rng.normal(0, 0.5, (n, 30)).tolist()
    wr = rng.normal(0, 50, (n, 6)).tolist()
    eye = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    events: list[Any] = [[3, 1.0 / RATE_HZ, "hrp2_drc", ["HRP2DRC"], {}, {}], *([0, ty, k] for ty, k in keys)]
    with open(path, "wb") as f:
        f.write(b"ANNF")
        for k in range(n):
            vals = [k / RATE_HZ, q[k], q[k], q[k], q[k], [*eye, 0.0, 0.0, 0.75], wr[k], wr[k], wr[k], wr[k]]
            vals += [[0.0, 0.0, 0.78]] + [float(k)] * 10
            body = msgpack.packb([events if k == 0 else None, vals])
            f.write(len(body).to_bytes(8, "little") + body)
    return n


def _dict_per_record(path: Path) -> dict[str, np.ndarray]:
    """formats.md §4's sketch: one dict per record, then numpy per key."""
    recs = []
    with open(path, "rb") as f:
        f.read(4)
        keys: list[tuple[int, str]] = []
        while (sz := f.read(8)) and len(sz) == 8:
            first, data = msgpack.unpackb(f.read(int.from_bytes(sz, "little")), raw=False, strict_map_key=False)
            for ev in first or []:
                if ev[0] == 0:
                    keys.append((ev[1], ev[2]))
            recs.append({name: v for (_, name), v in zip(keys, data, strict=True)})
    return {k: np.asarray([r[k] for r in recs], dtype=np.float64) for k in recs[0]}


def bench_mc_rtc(minutes: float, d: Path) -> None:
    """read_mc_rtc vs the dict-per-record loop."""
    path = d / "bench.bin"
    n = _mc_rtc_log(minutes, path)
    naming = resolve_robot(None)
    ours = _best(lambda: read_mc_rtc(path, naming=naming))
    plain = _best(lambda: _dict_per_record(path))
    mb = path.stat().st_size / 1e6
    print(f"mc_rtc, {minutes:g} min at {RATE_HZ} Hz: {n} records, 21 keys, {mb:.0f} MB")
    print(f"  read_mc_rtc       {ours:.2f} s ({n / ours:,.0f} records/s)")
    print(f"  dict per record   {plain:.2f} s ({n / plain:,.0f} records/s): ours is {plain / ours:.2f}x faster")


def _worldlog(minutes: float, path: Path) -> int:
    """A 1 kHz world log in WorldLogFileItem's byte layout (every device state written in full)."""
    n = int(minutes * 60 * 1000)
    hdr = [("id", "u1"), ("size", "<i4")]
    dev = [(f"d{k}", [("h", "<i2"), ("v", "<f4", m)]) for k, m in enumerate((3, 3, 6, 6, 6, 6))]
    robot = np.dtype(
        hdr
        + [("l", hdr + [("n", "<i2"), ("pose", "<f4", 7)]), ("j", hdr + [("n", "<i2"), ("q", "<f4", 30)])]
        + [("d", hdr + dev)],
        align=False,
    )
    floor = np.dtype(hdr + [("l", hdr + [("n", "<i2"), ("pose", "<f4", 7)])])
    frame = np.dtype([("prev", "<i4"), ("time", "<f4"), ("size", "<i4"), ("robot", robot), ("floor", floor)])
    f = np.zeros(n, dtype=frame)
    f["prev"][1:] = frame.itemsize
    f["time"] = np.arange(n) / 1000.0
    f["size"] = frame.itemsize - 12
    for body, dt in (("robot", robot), ("floor", floor)):
        f[body]["size"] = dt.itemsize - 5
        f[body]["l"]["id"], f[body]["l"]["size"], f[body]["l"]["n"] = 1, dt["l"].itemsize - 5, 1
        f[body]["l"]["pose"][:, 6] = 1.0
    r = f["robot"]
    r["j"]["id"], r["j"]["size"], r["j"]["n"] = 2, robot["j"].itemsize - 5, 30
    r["j"]["q"] = np.random.default_rng(2).normal(0, 0.3, (n, 30))
    r["d"]["id"], r["d"]["size"] = 3, robot["d"].itemsize - 5
    for k, m in enumerate((3, 3, 6, 6, 6, 6)):
        r["d"][f"d{k}"]["h"] = m
        r["d"][f"d{k}"]["v"] = np.arange(m) + k
    r["l"]["pose"][:, 2] = 0.6487
    names_ = b"".join(struct.pack("<h", len(b)) + b for b in (b"HRP2", b"Floor"))
    path.write_bytes(struct.pack("<i", len(names_)) + names_ + f.tobytes())
    return n


def _frame_by_frame(path: Path) -> dict[str, np.ndarray]:
    """The plain reader: every frame, block and device with struct.unpack_from."""
    b = path.read_bytes()
    (hsize,) = struct.unpack_from("<i", b, 0)
    p, out = 4 + hsize, {"t": [], "q": [], "dev": []}  # type: ignore[var-annotated]
    while p + 12 <= len(b):
        _, t, size = struct.unpack_from("<ifi", b, p)
        q, end = p + 12, p + 12 + size
        out["t"].append(t)
        while q < end:
            _, bsize = struct.unpack_from("<Bi", b, q)
            r, bend = q + 5, q + 5 + bsize
            while r < bend:
                sub, ssize = struct.unpack_from("<Bi", b, r)
                if sub == 2:
                    (n,) = struct.unpack_from("<h", b, r + 5)
                    out["q"].append(struct.unpack_from(f"<{n}f", b, r + 7))
                elif sub == 3:
                    d, dend = r + 5, r + 5 + ssize
                    while d < dend:
                        (h,) = struct.unpack_from("<h", b, d)
                        out["dev"].append(struct.unpack_from(f"<{h}f", b, d + 2))
                        d += 2 + 4 * h
                r += 5 + ssize
            q = bend
        p = end
    return {k: np.asarray(v, dtype=object if k == "dev" else np.float64) for k, v in out.items()}


def bench_worldlog(minutes: float, d: Path) -> None:
    """read_worldlog vs the frame-by-frame struct reader."""
    path = d / "bench.log"
    n = _worldlog(minutes, path)
    naming = resolve_robot(None)
    mapping = {"devices": {"HRP2": ["gsensor", "gyrometer", "rfsensor", "lfsensor", "rhsensor", "lhsensor"]}}
    ours = _best(lambda: read_worldlog(path, naming=naming, mapping=mapping))
    plain = _best(lambda: _frame_by_frame(path))
    mb = path.stat().st_size / 1e6
    print(f"Choreonoid world log, {minutes:g} min at 1 kHz: {n} frames, 2 bodies, {mb:.0f} MB")
    print(f"  read_worldlog     {ours:.2f} s ({n / ours:,.0f} frames/s)")
    print(f"  frame by frame    {plain:.2f} s ({n / plain:,.0f} frames/s): ours is {plain / ours:.1f}x faster")


def main() -> None:
    """Run the benchmarks and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--only", choices=("hrp2", "mc_rtc", "worldlog"), default=None)
    ap.add_argument("--dir", type=Path, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        if args.only in (None, "hrp2"):
            bench_hrp2(args.minutes, Path(tmp))
        if args.only in (None, "mc_rtc"):
            bench_mc_rtc(args.minutes, Path(tmp))
        if args.only in (None, "worldlog"):
            bench_worldlog(args.minutes, Path(tmp))


if __name__ == "__main__":
    main()
