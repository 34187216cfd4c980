"""Tests of the mc_rtc .bin log reader (parsers/mc_rtc.py), on logs framed here as mc_rtc's Logger does."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
import pytest
from impactlog.parsers._common import JointNaming, resolve_robot
from impactlog.parsers.mc_rtc import read_mc_rtc

from impactlog import names, parsers
from impactlog.errors import ParseError
from impactlog.store import Trial

HRP2 = resolve_robot(None)
DT = 0.005  # mc_rtc's usual 200 Hz controller


def _frame(records: list[Any], version: int) -> bytes:
    """The file bytes: 'ANN' + (0x45 + version), then per record a little-endian uint64 size + MessagePack."""
    out = [b"ANN" + bytes([0x45 + version])]
    for r in records:
        body = msgpack.packb(r, use_bin_type=True)
        out.append(len(body).to_bytes(8, "little") + body)
    return b"".join(out)


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# (type id, key) as a controller logs them; the values per iteration k follow
KEYS = [
    (11, "t"),
    (21, "qIn"),
    (21, "qOut"),
    (21, "tauIn"),
    (21, "alphaIn"),
    (18, "ff"),
    (19, "RightFootForceSensor"),
    (19, "LeftFootForceSensor"),
    (14, "com"),
    (17, "imu_orientation"),
    (1, "stabilizer_enabled"),
    (4, "iteration"),
    (12, "controller_state"),
]


def _values(k: int) -> list[Any]:
    """Iteration k: joints ramping, the base yawed 0.1 rad at 0.75 m, 280 N / 270 N on the feet."""
    q = [0.01 * j + 1e-4 * k for j in range(30)]
    e = _rot_z(0.1).T  # SpaceVecAlg's E = R^T, row-major
    return [
        k * DT,
        q,
        [x + 0.001 for x in q],
        [float(j) for j in range(30)],
        [0.02] * 30,
        [*e.reshape(9).tolist(), 0.1, 0.0, 0.75],
        [1.0, 2.0, 3.0, 10.0, 20.0, 280.0],  # cx cy cz fx fy fz
        [-1.0, -2.0, -3.0, -10.0, -20.0, 270.0],
        [0.0, 0.0, 0.78],
        [1.0, 0.0, 0.0, 0.0],  # w x y z
        k % 2 == 0,
        k,
        "Walking",
    ]


def _v1_records(n: int) -> list[Any]:
    start = [3, DT, "hrp2_drc", ["HRP2DRC"], {}, {}]
    events: list[Any] = [[0, ty, key] for ty, key in KEYS]
    return [[[start, *events] if k == 0 else None, _values(k)] for k in range(n)]


def _v0_records(n: int) -> list[Any]:
    keys = [key for _, key in KEYS]
    out = []
    for k in range(n):
        flat: list[Any] = []
        for (ty, _), v in zip(KEYS, _values(k), strict=True):
            flat += [ty, v]
        out.append([keys if k == 0 else None, flat])
    return out


@pytest.fixture
def log_v1(tmp_path: Path) -> Path:
    """A 40-iteration version-1 log."""
    p = tmp_path / "mc-control-LIPMWalking-2024-03-13-18-36-53.bin"
    p.write_bytes(_frame(_v1_records(40), 1))
    return p


def test_version1_canonical_signals(log_v1: Path) -> None:
    """t, the joint vectors, ff -> base (R = E^T), ForceVecd -> wrench (fx first), the rest under its key."""
    assert parsers.detect(log_v1).name == "mc-rtc"
    trial = parsers.read(log_v1)
    assert trial.meta["format"] == "mc_rtc" and trial.meta["mc_rtc"]["timestep_s"] == DT
    assert trial.meta["mc_rtc"]["main_robot"] == "hrp2_drc" and trial.meta["mc_rtc"]["version"] == 1
    q = trial["q"]
    assert q.columns == HRP2.names and q.rows == 40
    assert q.t_ns.tolist()[:3] == [0, 5_000_000, 10_000_000] and q.t_ns[-1] == 195_000_000
    assert q.values[3, 2] == 0.02 + 3e-4
    assert trial["q_ref"].values[0, 0] == 0.001 and trial["tau"].values[0, 29] == 29.0
    assert np.all(trial["dq"].values == 0.02)
    base = trial["base"].values[0]
    assert base[:3].tolist() == [0.1, 0.0, 0.75]
    assert np.allclose(base[3:], [0, 0, np.sin(0.05), np.cos(0.05)], atol=1e-15)  # +0.1 rad about z
    rf = trial["wrench/rfsensor"]  # mc_rtc's RightFootForceSensor under the hrpsys name
    assert rf.columns == names.WRENCH_COLUMNS and rf.values[0].tolist() == [10.0, 20.0, 280.0, 1.0, 2.0, 3.0]
    assert rf.attrs["key"] == "RightFootForceSensor" and rf.frame == "rfsensor"
    assert trial["com"].columns == ("x", "y", "z") and trial["com"].values[0, 2] == 0.78
    assert trial["imu_orientation"].values[0].tolist() == [0.0, 0.0, 0.0, 1.0]  # x y z w
    assert trial["stabilizer_enabled"].values[:4, 0].tolist() == [1.0, 0.0, 1.0, 0.0]
    assert trial["iteration"].values[-1, 0] == 39.0
    assert "controller_state" not in trial.signals
    assert any("controller_state (String)" in n for n in trial.notes)


def test_version0_reads_the_same(tmp_path: Path, log_v1: Path) -> None:
    """Version 0 ([keys | nil, [type, value, ...]], magic ANNE) gives the same signals as version 1."""
    p = tmp_path / "old.bin"
    p.write_bytes(_frame(_v0_records(40), 0))
    assert p.read_bytes()[:4] == b"ANNE"
    old, new = read_mc_rtc(p, naming=HRP2), read_mc_rtc(log_v1, naming=HRP2)
    assert old.meta["mc_rtc"]["version"] == 0
    assert set(old.signals) == set(new.signals)
    for s in new:
        assert np.array_equal(old[s.name].t_ns, s.t_ns) and np.array_equal(old[s.name].values, s.values), s.name


def test_keys_added_and_removed(tmp_path: Path) -> None:
    """A key added at record 2 and removed at record 4 has samples at exactly those records' times."""
    recs: list[Any] = [
        [[[0, 11, "t"], [0, 16, "x"]], [0.0, [1.0]]],
        [None, [0.005, [1.0, 2.0]]],
        [[[0, 11, "late"]], [0.010, [1.0, 2.0, 3.0], 7.5]],
        [None, [0.015, [], 8.5]],
        [[[1, "late"]], [0.020, [4.0]]],
    ]
    p = tmp_path / "k.bin"
    p.write_bytes(_frame(recs, 1))
    trial = read_mc_rtc(p, naming=HRP2)
    assert trial["late"].t_ns.tolist() == [10_000_000, 15_000_000] and trial["late"].values[:, 0].tolist() == [7.5, 8.5]
    x = trial["x"]  # VectorXd of changing size: NaN-padded to the widest
    assert x.columns == ("v0", "v1", "v2") and x.rows == 5
    assert np.array_equal(x.values[1], [1.0, 2.0, np.nan], equal_nan=True)
    assert np.all(np.isnan(x.values[3]))


def test_truncated_file_and_lenient(tmp_path: Path, log_v1: Path) -> None:
    """A log cut inside record 30: the error gives the record and byte; lenient keeps records 0..29."""
    data = log_v1.read_bytes()
    cut = tmp_path / "cut.bin"
    cut.write_bytes(data[: len(data) - 10 * (len(data) - 4) // 40 - 100])
    with pytest.raises(ParseError, match=r"record 29 at byte \d+: truncated \(\d+ of \d+ bytes\) .*29 records before"):
        read_mc_rtc(cut, naming=HRP2)
    with pytest.warns(parsers.ParserWarning, match="kept the 29 records before it"):
        trial = read_mc_rtc(cut, naming=HRP2, lenient=True)
    assert trial["q"].rows == 29 and trial.meta["skipped_rows"] == 1
    head = tmp_path / "head.bin"
    head.write_bytes(data[:4] + data[4:9])
    with pytest.raises(ParseError, match=r"record 0 at byte 4: truncated size field \(5 of 8 bytes\)"):
        read_mc_rtc(head, naming=HRP2)


def test_wrong_magic_and_version(tmp_path: Path, log_v1: Path) -> None:
    """Not 'ANN': the bytes found are shown; a version byte beyond 1 is named."""
    p = tmp_path / "x.bin"
    p.write_bytes(b"PK\x03\x04" + log_v1.read_bytes()[4:])
    with pytest.raises(ParseError, match=r"expected the magic 'ANN' \+ a version byte .*found 50 4B 03 04"):
        read_mc_rtc(p, naming=HRP2)
    p.write_bytes(b"ANNH" + log_v1.read_bytes()[4:])
    with pytest.raises(ParseError, match=r"unsupported mc_rtc log version 3 \(byte 0x48\)"):
        read_mc_rtc(p, naming=HRP2)
    p.write_bytes(b"ANNF")
    with pytest.raises(ParseError, match="no records in the mc_rtc log"):
        read_mc_rtc(p, naming=HRP2)


def test_corrupt_record_skipped_when_lenient(tmp_path: Path) -> None:
    """A record whose bytes are not MessagePack: an error naming it, or skipped and counted."""
    good = _frame(_v1_records(3), 1)
    bad_body = b"\xc1\xc1\xc1"  # 0xc1 is never used in MessagePack
    extra = len(bad_body).to_bytes(8, "little") + bad_body
    rec3 = _frame([[None, _values(3)]], 1)[4:]
    p = tmp_path / "c.bin"
    p.write_bytes(good + extra + rec3)
    with pytest.raises(ParseError, match=r"record 3 at byte \d+: not a MessagePack \[keys/events, values\] pair"):
        read_mc_rtc(p, naming=HRP2)
    trial = read_mc_rtc(p, naming=HRP2, lenient=True)
    assert trial["q"].rows == 4 and trial.meta["skipped_rows"] == 1
    assert trial["q"].t_ns[-1] == 15_000_000


def test_values_not_matching_keys(tmp_path: Path) -> None:
    """A record with one value fewer than the key list: record index and both counts."""
    recs = _v1_records(2)
    recs[1][1] = recs[1][1][:-1]
    p = tmp_path / "m.bin"
    p.write_bytes(_frame(recs, 1))
    with pytest.raises(ParseError, match=r"record 1 at byte \d+: 12 values for 13 keys"):
        read_mc_rtc(p, naming=HRP2)


def test_time_going_back(tmp_path: Path) -> None:
    """t must increase: the record is named; lenient drops it from every key."""
    recs = _v1_records(5)
    recs[3][1][0] = 0.001
    p = tmp_path / "b.bin"
    p.write_bytes(_frame(recs, 1))
    with pytest.raises(ParseError, match=r"record 3: t = 0.001 s is not after the previous record's 0.01 s"):
        read_mc_rtc(p, naming=HRP2)
    with pytest.warns(parsers.ParserWarning, match="1 record"):
        trial = read_mc_rtc(p, naming=HRP2, lenient=True)
    assert trial["q"].t_ns.tolist() == [0, 5_000_000, 10_000_000, 20_000_000]
    assert trial["iteration"].values[:, 0].tolist() == [0.0, 1.0, 2.0, 4.0]


def test_joint_count_mismatch_and_rename(log_v1: Path, tmp_path: Path) -> None:
    """Another robot's joint count: a warning with both counts and j0..; a mapping renames sensors."""
    with pytest.warns(parsers.ParserWarning, match="has 7 joints but 'qIn' of .* has 30 joint columns"):
        trial = read_mc_rtc(log_v1, naming=JointNaming(tuple("abcdefg"), "arm"))
    assert trial["q"].columns[-1] == "j29"
    toml = tmp_path / "map.toml"
    toml.write_text(
        '[signals]\nRightFootForceSensor = "wrench/right_ankle"\nLeftFootForceSensor = "wrench/left_ankle"\n'
    )
    t2 = parsers.read(log_v1, mapping=toml)
    assert t2["wrench/right_ankle"].frame == "right_ankle" and t2["wrench/left_ankle"].values[0, 2] == 270.0
    with pytest.raises(ParseError, match=r"unknown key\(s\) topics in the mc_rtc mapping"):
        read_mc_rtc(log_v1, naming=HRP2, mapping={"topics": {}})


def test_cli_info_and_convert(log_v1: Path, tmp_path: Path) -> None:
    """`impactlog info` and `impactlog convert` take a .bin directly."""
    cmd = [sys.executable, "-m", "impactlog"]
    info = subprocess.run([*cmd, "info", str(log_v1)], capture_output=True, text=True, check=False)
    assert info.returncode == 0, info.stderr
    assert "wrench/rfsensor" in info.stdout
    out = tmp_path / "mc.trial"
    conv = subprocess.run([*cmd, "convert", str(log_v1), "-o", str(out)], capture_output=True, text=True, check=False)
    assert conv.returncode == 0, conv.stderr
    back = Trial.load(out)
    assert back["base"].rows == 40 and back.meta["format"] == "mc_rtc"


@pytest.mark.parametrize("single", [False, True])
def test_byte_templates_equal_msgpack(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, single: bool) -> None:
    """Records decoded together from byte templates equal msgpack's decoding one by one: ints that grow
    from fixint to uint8/uint16 (new layouts), negative ints, bools, float32, arrays of 16+ values, a
    string that changes (its own layout), a key list changing mid-log."""
    keys = [(11, "t"), (21, "qIn"), (5, "counter"), (4, "neg"), (1, "flag"), (12, "state"), (15, "v6")]
    recs: list[Any] = []
    for k in range(400):
        vals: list[Any] = [k * DT, [0.5 * j - 1e-3 * k for j in range(30)], k * 3, -k, k % 3 == 0]
        vals += ["walk" if k < 200 else "stand", [float(k)] * 6]
        events: list[Any] = [[0, ty, key] for ty, key in keys] if k == 0 else []
        if k == 250:
            events = [[1, "neg"], [0, 14, "com"]]
        if k >= 250:
            vals = [*vals[:3], *vals[4:], [0.0, 0.1, 0.8 + 1e-4 * k]]
        recs.append([events or None, vals])
    body = [b"ANNF"]
    for r in recs:
        b = msgpack.packb(r, use_single_float=single)
        body.append(len(b).to_bytes(8, "little") + b)
    p = tmp_path / "t.bin"
    p.write_bytes(b"".join(body))
    fast = read_mc_rtc(p, naming=HRP2)
    monkeypatch.setattr("impactlog.parsers._mc_rtc_templates.MAX_TEMPLATES", 0)
    slow = read_mc_rtc(p, naming=HRP2)
    assert set(fast.signals) == set(slow.signals) == {"q", "counter", "neg", "flag", "v6", "com"}
    for s in slow:
        assert np.array_equal(fast[s.name].t_ns, s.t_ns), s.name
        assert np.array_equal(fast[s.name].values, s.values), s.name
    assert fast["counter"].values[-1, 0] == 399 * 3 and fast["neg"].values[-1, 0] == -249
    assert fast["com"].t_ns[0] == 250 * 5_000_000 and fast["flag"].values[:4, 0].tolist() == [1, 0, 0, 1]


def test_empty_record_at_the_end(tmp_path: Path) -> None:
    """A zero-size record (a writer that died after the size field): named, or skipped when lenient."""
    p = tmp_path / "z.bin"
    p.write_bytes(_frame(_v1_records(3), 1) + (0).to_bytes(8, "little"))
    with pytest.raises(ParseError, match=r"record 3 at byte \d+: not a MessagePack .*incomplete input"):
        read_mc_rtc(p, naming=HRP2)
    assert read_mc_rtc(p, naming=HRP2, lenient=True)["q"].rows == 3


def test_missing_file(tmp_path: Path) -> None:
    """A .bin that does not exist: a ParseError naming it (not a traceback)."""
    with pytest.raises(ParseError, match=r"no such file \(to read as mc-rtc\): .*nope.bin"):  # parsers.read says it
        parsers.read(tmp_path / "nope.bin")
