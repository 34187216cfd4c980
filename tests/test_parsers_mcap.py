"""Tests of the ROS 2 MCAP reader and writer (parsers/ros2_mcap.py), bags generated in code."""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from checks import assert_bit_exact, refused_then_lenient, write_then_read
from hypothesis import given
from hypothesis import strategies as st
from impactlog.parsers import _mcap_messages, ros2_mcap
from impactlog.parsers._common import JointNaming
from impactlog.parsers.ros2_mcap import SCHEMAS, read_mcap, write_mcap
from mcap.reader import make_reader
from mcap.writer import Writer as CoreWriter
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from strategies import FILE_PROPERTIES, increasing_ns, matrices

from impactlog import names, parsers
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial

JOINTS = ("A0", "A1", "A2", "A3")
NAMING = JointNaming(JOINTS, "toy")
T0 = 1403256789_123457000


def _stamp(t: int) -> dict:
    return {"sec": t // 10**9, "nanosec": t % 10**9}


@contextmanager
def _core_writer(path: Path, *, profile: str) -> Iterator[CoreWriter]:
    """An MCAP file written with the core writer (schemas and channels registered by hand), finished on exit."""
    with open(path, "wb") as f:
        w = CoreWriter(f)
        w.start(profile=profile, library="test")
        yield w
        w.finish()


def _bag(path: Path, n: int = 20, chunk_size: int = 1 << 20) -> None:
    """JointState (two partial publishers, names in any order), wrenches, IMU, TF, ZMP, an unknown type."""
    with open(path, "wb") as f, Ros2Writer(f, chunk_size=chunk_size) as w:
        s = {k: w.register_msgdef(k, v) for k, v in SCHEMAS.items()}
        s_str = w.register_msgdef("std_msgs/msg/String", "string data\n")
        for i in range(n):
            t = T0 + i * 5_000_000
            hdr = {"stamp": _stamp(t), "frame_id": ""}
            for dt, joints, position, velocity in (
                (0, ["A2", "A0"], [2.0 + i, 0.0 + i], [0.2, 0.0]),
                (1, ["A1", "A3"], [1.0 + i, 3.0 + i], [0.1, 0.3]),
            ):
                msg = {"header": hdr, "name": joints, "position": position, "velocity": velocity, "effort": []}
                w.write_message("/joint_states", s[ros2_mcap.JOINT_STATE], msg, log_time=t + dt)
            w.write_message(
                "/ft/right_ankle",
                s[ros2_mcap.WRENCH_STAMPED],
                {
                    "header": {"stamp": _stamp(t), "frame_id": "rfsensor"},
                    "wrench": {"force": {"x": 1, "y": 2, "z": 300.5 + i}, "torque": {"x": 0.1, "y": 0.2, "z": 0.3}},
                },
                log_time=t,
            )
            w.write_message(
                "/lhsensor",
                s[ros2_mcap.WRENCH_STAMPED],
                {"header": {"stamp": _stamp(t), "frame_id": "l_wrist"}, "wrench": {"force": {"x": -1}, "torque": {}}},
                log_time=t,
            )
            w.write_message(
                "/imu",
                s[ros2_mcap.IMU],
                {
                    "header": {"stamp": _stamp(t), "frame_id": "imu_link"},
                    "orientation": {"w": 1.0},
                    "orientation_covariance": [-1] + [0] * 8,
                    "angular_velocity": {"x": 0.01 * i},
                    "linear_acceleration": {"z": 9.80665},
                },
                log_time=t,
            )
            w.write_message(
                "/tf",
                s[ros2_mcap.TF_MESSAGE],
                {
                    "transforms": [
                        {
                            "header": {"stamp": _stamp(t), "frame_id": "odom"},
                            "child_frame_id": "WAIST",
                            "transform": {"translation": {"x": 0.001 * i, "z": 0.705}, "rotation": {"w": 1.0}},
                        }
                    ]
                },
                log_time=t,
            )
            w.write_message(
                "/zmp",
                s[ros2_mcap.POINT_STAMPED],
                {"header": {"stamp": _stamp(t), "frame_id": "world"}, "point": {"x": 0.01, "y": -0.02}},
                log_time=t,
            )
            w.write_message("/chatter", s_str, {"data": "hello"}, log_time=t)


def test_read_stock_writer_bag(tmp_path: Path) -> None:
    """A bag from mcap_ros2's writer: partial JointStates merged by name, sensors, IMU, TF base, ZMP."""
    _bag(tmp_path / "b.mcap")
    with pytest.warns(
        parsers.ParserWarning,
        match=r"not read \(unknown message types\): /chatter "
        r"\[std_msgs/msg/String\] 20 messages",
    ):
        trial = parsers.read(tmp_path / "b.mcap", robot=list(JOINTS))
    q = trial["q"]
    assert q.columns == JOINTS and q.rows == 20
    assert q.values[3].tolist() == [3.0, 4.0, 5.0, 6.0]
    assert trial["dq"].values[0].tolist() == [0.0, 0.1, 0.2, 0.3]
    assert "tau" not in trial
    assert trial.start_ns == T0 and q.t_ns[1] == 5_000_000
    w = trial["wrench/rfsensor"]
    assert w.frame == "rfsensor" and w.values[2].tolist() == [1, 2, 302.5, 0.1, 0.2, 0.3]
    assert trial["wrench/lhsensor"].values[0, 0] == -1  # sensor from the topic when frame_id is not a sensor
    assert trial["imu/imu/acc"].values[0].tolist() == [0, 0, 9.80665]
    assert trial["imu/imu/gyro"].values[5, 0] == 0.05
    assert "imu/imu/orientation" not in trial  # covariance[0] = -1: not provided
    base = trial["base"]
    assert base.values[10].tolist() == [0.01, 0, 0.705, 0, 0, 0, 1]
    assert trial["zmp"].frame == "world" and trial["zmp"].values[0].tolist() == [0.01, -0.02, 0]
    assert trial.meta["unknown_topics"] == {"/chatter": "std_msgs/msg/String"}


def test_mapping_toml(tmp_path: Path) -> None:
    """A TOML mapping renames sensors and signals and ignores topics; unknown keys are an error listing valid ones."""
    _bag(tmp_path / "b.mcap", n=3)
    toml = tmp_path / "topics.toml"
    toml.write_text(
        'base_frame = "WAIST"\n[topics]\n"/imu" = "gsensor"\n"/zmp" = "zmp_ref"\n"/joint_states" = "q_ref"\n'
        '"/chatter" = ""\n'
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trial = parsers.read(tmp_path / "b.mcap", robot=list(JOINTS), mapping=toml)
    assert {"q_ref", "dq_ref", "imu/gsensor/acc", "zmp_ref", "base"} <= set(trial.signals)
    assert "q" not in trial
    bad = tmp_path / "bad.toml"
    bad.write_text('[topic]\n"/imu" = "x"\n')
    with pytest.raises(
        ParseError,
        match=re.escape(
            f"unknown key(s) topic in the topic mapping; valid keys: topics, base_frame, base_frames, clock: {bad}"
        ),
    ):
        parsers.read(tmp_path / "b.mcap", mapping=bad)


def test_foxglove_json_channels(tmp_path: Path) -> None:
    """JSON channels with Foxglove schemas (and a schemaless one) are read."""
    path = tmp_path / "j.mcap"
    with _core_writer(path, profile="") as w:
        s_tf = w.register_schema("foxglove.FrameTransform", "jsonschema", b"{}")
        s_pt = w.register_schema("foxglove.Point3InFrame", "jsonschema", b"{}")
        c_tf = w.register_channel("/tf_json", "json", s_tf)
        c_pt = w.register_channel("/zmp", "json", s_pt)
        c_free = w.register_channel("/free", "json", 0)
        for i in range(5):
            t = T0 + i * 1_000_000
            ts = {"sec": t // 10**9, "nsec": t % 10**9}
            w.add_message(
                c_tf,
                t,
                json.dumps(
                    {
                        "timestamp": ts,
                        "parent_frame_id": "world",
                        "child_frame_id": "WAIST",
                        "translation": {"x": i, "y": 0, "z": 0.7},
                        "rotation": {"x": 0, "y": 0, "z": 0, "w": 1},
                    }
                ).encode(),
                t,
            )
            w.add_message(
                c_pt,
                t,
                json.dumps({"timestamp": ts, "frame_id": "world", "point": {"x": 0.1 * i, "y": 0, "z": 0}}).encode(),
                t,
            )
            w.add_message(c_free, t, b'{"a": 1}', t)
    with pytest.warns(parsers.ParserWarning, match=r"/free \[schemaless json\]"):
        trial = read_mcap(path, naming=NAMING)
    assert trial["base"].values[3].tolist() == [3, 0, 0.7, 0, 0, 0, 1]
    assert trial["zmp"].values[2, 0] == pytest.approx(0.2)
    assert trial["zmp"].t_ns.tolist() == [0, 1_000_000, 2_000_000, 3_000_000, 4_000_000]


def _rows_of(trial: Trial, ref: Trial) -> None:
    """Every row of every signal of ``trial`` is the row of ``ref`` at the same time, bit for bit."""
    for sig in trial:
        r = ref[sig.name]
        idx = np.searchsorted(r.t_ns, sig.t_ns)
        assert np.all(idx < r.rows) and np.array_equal(r.t_ns[np.minimum(idx, r.rows - 1)], sig.t_ns), sig.name
        assert np.array_equal(r.values[idx], sig.values, equal_nan=True), sig.name


def test_truncated_mcap_error_and_lenient_recovery(tmp_path: Path) -> None:
    """A truncated bag is an error with the byte offset; lenient keeps every message before the cut."""
    full = tmp_path / "full.mcap"
    _bag(full, n=200, chunk_size=4096)
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    trial = refused_then_lenient(
        read_mcap,
        cut,
        r"corrupt MCAP: .* record at byte \d+ claims \d+ bytes, the file ends \d+ bytes into it \(truncated\); "
        r"--lenient recovers every intact message: .*cut.mcap",
        warns=r"MCAP damaged: .* \(truncated\)",
        naming=NAMING,
    )
    n = trial["q"].rows
    assert 100 < n < 200
    ref = read_mcap(full, naming=NAMING)
    assert np.array_equal(trial["q"].values, ref["q"].values[:n])
    _rows_of(trial, ref)


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_truncated_single_chunk_recovers_messages(tmp_path: Path, compression: str) -> None:
    """One big chunk cut in the middle: the messages in its decodable part are kept (zstd: to the last
    complete 128 KiB block; lz4 and none: to the last complete message), exactly."""
    from mcap_ros2.writer import CompressionType

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}[compression]
    full = tmp_path / "full.mcap"
    with open(full, "wb") as f, Ros2Writer(f, chunk_size=64 << 20, compression=comp) as w:
        js = w.register_msgdef(ros2_mcap.JOINT_STATE, SCHEMAS[ros2_mcap.JOINT_STATE])
        rng = np.random.default_rng(1)
        for i in range(1500):
            t = T0 + i * 1_000_000
            pos = rng.normal(size=40).tolist()
            w.write_message(
                "/joint_states",
                js,
                {"header": {"stamp": _stamp(t)}, "name": [f"J{k}" for k in range(40)], "position": pos},
                log_time=t,
            )
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    ref = read_mcap(full, naming=NAMING)
    assert ref["q"].rows == 1500
    with pytest.warns(
        parsers.ParserWarning, match=r"chunk record at byte \d+ claims .*truncated.*first \d+ decompressed"
    ):
        trial = read_mcap(cut, naming=NAMING, lenient=True)
    n = trial["q"].rows
    assert n > (550 if compression == "zstd" else 700), n
    assert np.array_equal(trial["q"].values, ref["q"].values[:n])


def _damaged_chunk(tmp_path: Path, edit: object) -> tuple[Path, Path, object]:
    """A 200-sample bag of 4 KiB chunks, and a copy whose 6th chunk ``edit(data, chunk_index)`` damaged."""
    full = tmp_path / "full.mcap"
    _bag(full, n=200, chunk_size=4096)
    data = bytearray(full.read_bytes())
    with open(full, "rb") as f:
        summary = make_reader(f).get_summary()
    ci = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[5]
    edit(data, ci)  # type: ignore[operator]
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    return full, bad, ci


def test_flipped_byte_in_chunk_is_a_crc_error(tmp_path: Path) -> None:
    """One flipped byte in a compressed chunk: a CRC (or decompression) error naming the chunk's byte;
    lenient skips that chunk whole and keeps every other message exactly."""
    full, bad, ci = _damaged_chunk(
        tmp_path,
        lambda d, c: d.__setitem__(
            c.chunk_start_offset + c.chunk_length - 40, d[c.chunk_start_offset + c.chunk_length - 40] ^ 0x10
        ),
    )
    with pytest.raises(
        ParseError,
        match=rf"corrupt MCAP: chunk at byte {ci.chunk_start_offset}(: CRC mismatch \(stored [0-9a-f]{{8}}, computed "
        r"[0-9a-f]{8}\)| does not decompress).*--lenient",
    ):
        read_mcap(bad, naming=NAMING)
    with pytest.warns(
        parsers.ParserWarning, match=rf"chunk at byte {ci.chunk_start_offset}.*its messages were skipped"
    ):
        trial = read_mcap(bad, naming=NAMING, lenient=True)
    ref = read_mcap(full, naming=NAMING)
    assert 150 < trial["q"].rows < 200
    _rows_of(trial, ref)


def test_corrupt_chunk(tmp_path: Path) -> None:
    """Garbage inside a chunk: an error naming the chunk; lenient keeps the messages of the other chunks."""

    def garbage(d: bytearray, c: object) -> None:
        mid = c.chunk_start_offset + c.chunk_length // 2  # type: ignore[attr-defined]
        d[mid : mid + 64] = b"\xff" * 64

    full, bad, ci = _damaged_chunk(tmp_path, garbage)
    with pytest.raises(ParseError, match=rf"corrupt MCAP: chunk at byte {ci.chunk_start_offset}.*--lenient recovers"):
        read_mcap(bad, naming=NAMING)
    with pytest.warns(parsers.ParserWarning, match="its messages were skipped"):
        trial = read_mcap(bad, naming=NAMING, lenient=True)
    assert 150 < trial["q"].rows < 200
    _rows_of(trial, read_mcap(full, naming=NAMING))


def test_summary_crc_checked(tmp_path: Path) -> None:
    """A flipped byte in the summary (a channel's topic) is a summary CRC error; lenient reads the
    file record by record instead and gets every message."""
    full = tmp_path / "full.mcap"
    _bag(full, n=50, chunk_size=4096)
    data = bytearray(full.read_bytes())
    with open(full, "rb") as f:
        f.seek(-8 - 29, 2)
        footer = f.read(29)
    summary_start = int.from_bytes(footer[9:17], "little")
    at = data.index(b"/zmp", summary_start)
    data[at + 1] ^= 0x01
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(
        ParseError,
        match=r"corrupt MCAP: summary CRC mismatch \(stored [0-9a-f]{8}, computed [0-9a-f]{8}; "
        r"footer at byte \d+\)",
    ):
        read_mcap(bad, naming=NAMING)
    with pytest.warns(parsers.ParserWarning, match="the summary was not used"):
        trial = read_mcap(bad, naming=NAMING, lenient=True)
    ref = read_mcap(full, naming=NAMING)
    assert set(trial.signals) == set(ref.signals)
    for sig in ref:
        assert trial[sig.name].identical(sig)


def test_damaged_chunk_length_resyncs(tmp_path: Path) -> None:
    """A chunk whose record length is broken, in a file read record by record (no chunk index): an
    error with its byte; lenient resumes at the next intact chunk."""
    from mcap.writer import IndexType

    full = tmp_path / "full.mcap"
    with open(full, "wb") as f:
        w = CoreWriter(f, chunk_size=2048, index_types=IndexType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(ros2_mcap.POINT_STAMPED, "ros2msg", SCHEMAS[ros2_mcap.POINT_STAMPED].encode())
        cid = w.register_channel("/zmp", "cdr", sid)
        from impactlog.parsers._cdr import encode, parse_schema

        defs = parse_schema(ros2_mcap.POINT_STAMPED, SCHEMAS[ros2_mcap.POINT_STAMPED])
        for i in range(300):
            t = T0 + i * 1_000_000
            msg = encode(defs, ros2_mcap.POINT_STAMPED, {"header": {"stamp": _stamp(t)}, "point": {"x": i * 0.5}})
            w.add_message(cid, t, msg, t)
        w.finish()
    data = bytearray(full.read_bytes())
    with open(full, "rb") as f:
        assert not make_reader(f).get_summary().chunk_indexes
    offs, pos = [], 8
    while data[pos] != 2:  # the records up to the footer
        offs += [pos] if data[pos] == 6 else []
        pos += 9 + int.from_bytes(data[pos + 1 : pos + 9], "little")
    assert len(offs) > 5
    at = offs[2]
    data[at + 1 : at + 9] = (int.from_bytes(data[at + 1 : at + 9], "little") + 1000).to_bytes(8, "little")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(
        ParseError, match=rf"corrupt MCAP: chunk at byte {at}: its record length and records length disagree"
    ):
        read_mcap(bad, naming=NAMING)
    with pytest.warns(parsers.ParserWarning, match=rf"reading resumed at the next intact chunk, byte {offs[3]}"):
        trial = read_mcap(bad, naming=NAMING, lenient=True)
    ref = read_mcap(full, naming=NAMING)
    assert ref["zmp"].rows == 300 and 200 < trial["zmp"].rows < 300
    _rows_of(trial, ref)


def test_undecodable_message_skipped_when_lenient(tmp_path: Path) -> None:
    """A JointState whose bytes do not decode: an error naming topic and log time; lenient skips and
    counts it and keeps the rest."""
    path = tmp_path / "u.mcap"
    with open(path, "wb") as f, Ros2Writer(f) as w:
        js = w.register_msgdef(ros2_mcap.JOINT_STATE, SCHEMAS[ros2_mcap.JOINT_STATE])
        for i in range(5):
            t = T0 + i * 1_000_000
            w.write_message(
                "/joint_states", js, {"header": {"stamp": _stamp(t)}, "name": ["A0"], "position": [i]}, log_time=t
            )
        w._writer.add_message(w._channel_ids["/joint_states"], T0 + 9_000_000, b"\x00\x01\x00\x00\xff\xff", T0)
    trial = refused_then_lenient(
        read_mcap,
        path,
        rf"topic /joint_states: message at log time {T0 + 9_000_000} ns does not "
        r"decode as sensor_msgs/msg/JointState \(.*\) \(use --lenient to skip such messages\): .*u.mcap",
        warns=r"/joint_states: 1 message\(s\) that do not decode skipped",
        naming=NAMING,
    )
    assert trial["q"].values[:, 0].tolist() == [0, 1, 2, 3, 4]
    assert trial.meta["undecodable_messages"] == 1


def test_empty_and_not_mcap(tmp_path: Path) -> None:
    """An empty file, a text file, garbage and a magic-only file named .mcap are errors, lenient too."""
    e = tmp_path / "e.mcap"
    e.write_bytes(b"")
    with pytest.raises(ParseError, match=re.escape(f"empty file (not an MCAP): {e}")):
        parsers.read(e)
    t = tmp_path / "t.mcap"
    t.write_text("1.0 2.0 3.0\n")
    for lenient in (False, True):
        with pytest.raises(
            ParseError,
            match=r"corrupt MCAP: not an MCAP file: expected the magic 89 4d 43 41 50 30 0d 0a "
            r"at byte 0, found 31 2e 30 20 32 2e 30 20: .*t.mcap",
        ):
            parsers.read(t, lenient=lenient)
    m = tmp_path / "m.mcap"
    m.write_bytes(b"\x89MCAP0\r\n")
    for lenient in (False, True):
        with pytest.raises(ParseError, match=r"the file holds only the MCAP magic \(no header record at byte 8\)"):
            parsers.read(m, lenient=lenient)
    g = tmp_path / "g.mcap"
    g.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(ParseError, match=r"corrupt MCAP: expected the header record at byte 8, found opcode 0x00"):
        parsers.read(g)
    with pytest.raises(
        ParseError,
        match=r"corrupt MCAP: no intact message found \(expected the header record at byte 8, found opcode 0x00",
    ):
        parsers.read(g, lenient=True)


def test_mcap_ros2_fallback_matches_column_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With the column-wise path disabled, mcap_ros2's decoder gives the same signals."""
    _bag(tmp_path / "b.mcap", n=6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast = read_mcap(tmp_path / "b.mcap", naming=NAMING)
        monkeypatch.setattr(_mcap_messages, "_MAX_LAYOUTS", 0)
        slow = read_mcap(tmp_path / "b.mcap", naming=NAMING)
    assert any("decoded one by one with mcap_ros2" in n for n in slow.notes)
    assert set(fast.signals) == set(slow.signals)
    for s in fast:
        assert np.array_equal(s.t_ns, slow[s.name].t_ns), s.name
        assert np.array_equal(s.values, slow[s.name].values), s.name
        assert s.columns == slow[s.name].columns


def test_written_bag_opens_with_stock_reader(tmp_path: Path) -> None:
    """Our writer's file decodes with mcap + mcap_ros2, message for message."""
    trial = Trial(start_ns=T0)
    t = np.arange(4, dtype=np.int64) * 1_000_000
    trial.add(Signal.canonical("q", t, np.arange(16.0).reshape(4, 4), JOINTS))
    trial.add(Signal.canonical("wrench/rhsensor", t, np.ones((4, 6)), names.WRENCH_COLUMNS, frame="rhsensor"))
    out = tmp_path / "o.mcap"
    assert write_mcap(trial, out) == [out]
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        msgs = list(reader.iter_decoded_messages())
    js = [m.decoded_message for m in msgs if m.channel.topic == "/joint_states"]
    assert len(js) == 4 and js[2].name == list(JOINTS) and js[2].position == [8.0, 9.0, 10.0, 11.0]
    assert js[1].header.stamp.sec == T0 // 10**9 and js[1].header.stamp.nanosec == T0 % 10**9 + 1_000_000
    wr = [m.decoded_message for m in msgs if m.channel.topic == "/wrench/rhsensor"]
    assert wr[0].header.frame_id == "rhsensor" and wr[0].wrench.torque.z == 1.0


_f = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def _trials(draw: st.DrawFn) -> Trial:
    n = draw(st.integers(1, 12))
    t = draw(increasing_ns(n))
    mat = lambda k: draw(matrices(n, k, _f))  # noqa: E731
    trial = Trial(start_ns=draw(st.integers(10**18, 2 * 10**18)))
    for k in ("q", "dq", "tau"):
        trial.add(Signal.canonical(k, t, mat(4), JOINTS))
    trial.add(Signal.canonical("wrench/lfsensor", t, mat(6), names.WRENCH_COLUMNS, frame="lfsensor"))
    trial.add(Signal.canonical("imu/gsensor/acc", t[::2].copy(), mat(3)[::2], ("ax", "ay", "az"), frame="gsensor"))
    trial.add(Signal.canonical("imu/gsensor/gyro", t, mat(3), ("wx", "wy", "wz"), frame="gsensor"))
    quat = mat(4)
    trial.add(Signal.canonical("base", t, np.hstack([mat(3), quat]), names.POSE_COLUMNS, frame="world"))
    trial.add(Signal.canonical("zmp_ref", t, mat(3), names.XYZ, frame="world"))
    return trial


@FILE_PROPERTIES
@given(trial=_trials())
def test_write_read_identity(tmp_path_factory: pytest.TempPathFactory, trial: Trial) -> None:
    """write -> read is bit-exact for every signal, times, columns and frames included."""
    back = write_then_read(write_mcap, read_mcap, trial, tmp_path_factory.mktemp("m") / "rt.mcap", naming=NAMING)
    assert back.start_ns == trial.start_ns
    assert set(back.signals) == set(trial.signals)
    for s in trial:
        assert_bit_exact(back[s.name], s, "columns", "frame", "unit", "kind")


def test_idl_schema_listed_not_decoded(tmp_path: Path) -> None:
    """A JointState channel with a ros2idl schema (which mcap_ros2 cannot decode) is listed, not an error."""
    path = tmp_path / "idl.mcap"
    with _core_writer(path, profile="ros2") as w:
        sid = w.register_schema("sensor_msgs/msg/JointState", "ros2idl", b"module sensor_msgs { };")
        cid = w.register_channel("/joint_states", "cdr", sid)
        w.add_message(cid, T0, b"\x00\x01\x00\x00", T0)
    with pytest.warns(
        parsers.ParserWarning,
        match=re.escape("/joint_states [sensor_msgs/msg/JointState (ros2idl schema, cdr messages)] 1 messages"),
    ):
        trial = read_mcap(path, naming=NAMING)
    assert len(trial) == 0


def test_bulk_writer_is_a_valid_indexed_mcap(tmp_path: Path) -> None:
    """Many chunks, clocks that differ, two batches on one topic: the stock reader validates CRCs, orders
    by log time, and finds every message, sequence and statistic where the spec puts them."""
    from mcap.records import Chunk, Footer, Message, MessageIndex
    from mcap.stream_reader import StreamReader

    n = 3000
    t = np.arange(n, dtype=np.int64) * 1_000_000
    rng = np.random.default_rng(5)
    trial = Trial(start_ns=T0)
    trial.add(Signal.canonical("q", t, rng.standard_normal((n, 4)), JOINTS))
    trial.add(Signal.canonical("dq", t[::2].copy(), rng.standard_normal((n // 2, 4)), JOINTS))  # another clock
    trial.add(Signal.canonical("wrench/rhsensor", t[::3] + 7, rng.standard_normal((n // 3, 6)), names.WRENCH_COLUMNS))
    out = tmp_path / "b.mcap"
    chunk = 64 << 10
    write_mcap(trial, out, chunk_size=chunk)
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        msgs = list(reader.iter_decoded_messages(log_time_order=True))
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(msgs) == n + n // 2 + n // 3
    size = sum(c.uncompressed_size for c in summary.chunk_indexes)
    assert len(summary.chunk_indexes) == pytest.approx(size / chunk, abs=2) and len(summary.chunk_indexes) > 5
    log = [m.message.log_time for m in msgs]
    assert log == sorted(log) and log[0] == T0 and log[-1] == T0 + int(t[-1])
    for topic, count in (("/joint_states", n + n // 2), ("/wrench/rhsensor", n // 3)):
        mine = [m for m in msgs if m.channel.topic == topic]
        assert [m.message.sequence for m in mine] == list(range(count))
        assert all(m.message.publish_time == m.message.log_time for m in mine)
    js = [m.decoded_message for m in msgs if m.channel.topic == "/joint_states"]
    q_rows = [m.position for m in js if m.position]
    assert np.array_equal(np.array(q_rows), trial["q"].values)
    wr = [m.decoded_message.wrench.force.x for m in msgs if m.channel.topic == "/wrench/rhsensor"]
    assert wr == trial["wrench/rhsensor"].values[:, 0].tolist()
    # the file read record by record: every chunk's time range and message indexes agree with its messages
    with open(out, "rb") as f:
        records = list(StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert len(chunks) == len(summary.chunk_indexes) and isinstance(records[-1], Footer)
    indexes = [r for r in records if isinstance(r, MessageIndex)]
    assert sum(len(r.records) for r in indexes) == len(msgs)
    assert not any(isinstance(r, Message) for r in records)  # every message is inside a chunk
    with open(out, "rb") as f:
        inner = [r for r in StreamReader(f, skip_magic=False).records if isinstance(r, Message)]  # chunks opened
    assert len(inner) == len(msgs)
    assert all([t for t, _ in r.records] == sorted(t for t, _ in r.records) for r in indexes)  # indexes by log time
    # the chunks in file order hold consecutive windows of log time, their ranges exact
    bounds = [(c.message_start_time, c.message_end_time) for c in chunks]
    assert all(a[1] < b[0] for a, b in zip(bounds, bounds[1:], strict=False))
    for ci in summary.chunk_indexes:
        times = [m.message.log_time for m in msgs if ci.message_start_time <= m.message.log_time <= ci.message_end_time]
        assert min(times) == ci.message_start_time and max(times) == ci.message_end_time


def test_zero_crcs_are_skipped(tmp_path: Path) -> None:
    """A bag written without CRCs (0 = not computed, as the spec allows) reads like one with them."""
    with_crc, without = tmp_path / "a.mcap", tmp_path / "b.mcap"
    _bag(with_crc, n=30, chunk_size=4096)
    with open(without, "wb") as f, Ros2Writer(f, chunk_size=4096, enable_crcs=False) as w:
        s = {k: w.register_msgdef(k, v) for k, v in SCHEMAS.items()}
        for i in range(30):
            t = T0 + i * 1_000_000
            w.write_message(
                "/joint_states",
                s[ros2_mcap.JOINT_STATE],
                {"header": {"stamp": _stamp(t)}, "name": ["A0"], "position": [0.1 * i]},
                log_time=t,
            )
    with open(without, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.chunk_indexes
    trial = read_mcap(without, naming=NAMING)
    assert trial["q"].values[:, 0].tolist() == [0.1 * i for i in range(30)]


def test_our_writer_records_the_data_section_crc(tmp_path: Path) -> None:
    """write_mcap's DataEnd carries the CRC of everything before it (so a record-by-record read can check it)."""
    import zlib

    trial = Trial(start_ns=T0)
    t = np.arange(50, dtype=np.int64) * 1_000_000
    trial.add(Signal.canonical("q", t, np.arange(200.0).reshape(50, 4), JOINTS))
    out = tmp_path / "o.mcap"
    write_mcap(trial, out)
    data = out.read_bytes()
    from mcap.records import DataEnd
    from mcap.stream_reader import StreamReader

    with open(out, "rb") as f:
        ends = [r for r in StreamReader(f, skip_magic=False).records if isinstance(r, DataEnd)]
    summary_start = int.from_bytes(data[-8 - 29 + 9 : -8 - 29 + 17], "little")
    data_end_at = data.rindex(b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00", 0, summary_start)
    assert ends[0].data_section_crc == zlib.crc32(data[:data_end_at]) != 0
