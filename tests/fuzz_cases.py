"""Damage fuzzing of the readers: one valid file per reader, a mutation (truncation, byte flip, byte
insertion), and the oracle the issue states. Shared by the hypothesis tests (``test_parsers_fuzz``) and
``benchmarks/fuzz_readers.py`` (thousands of cases per reader).

The oracle, per read (strict and lenient):

* a ``ParseError`` whose message names the file: a **clear error**;
* a trial whose every row (signal, absolute time [ns], float64 values bit for bit) is a row of the
  intact file: **exact**;
* for text formats only, a row that differs is allowed when it is exactly what the mutated line says,
  read independently here with ``float`` (a flipped digit is still a valid number: no text reader can
  tell it from the original): **mutated line read as written**;
* anything else (another exception, a row from nowhere, a truncated last line read as a number) is a
  failure: **other**.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from impactlog.parsers._common import JointNaming, parse_time_ns
from impactlog.parsers.datalogger import read_datalogger
from impactlog.parsers.hrp2_legacy import read_hrp2_legacy
from impactlog.parsers.ros2_mcap import read_mcap, write_mcap
from impactlog.parsers.seqplay import read_pattern
from impactlog.parsers.table import read_table

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial

NAMING = JointNaming(("A", "B", "C"), "toy")
Row = tuple[str, int, bytes]


@dataclass(frozen=True)
class Reader:
    """One reader under test: the file it reads, how to read it, and how a text line reads as rows."""

    name: str
    file: str  # the file name the mutated bytes are written to
    make: Callable[[], bytes]  # the intact file's bytes
    read: Callable[[Path, bool], Trial]  # (the file, lenient)
    line_rows: Callable[[bytes], list[Row]] | None  # text formats: rows a line gives when read as written
    #: the mutations that apply: binary formats without checksums take truncations only (a flipped
    #: float in an unchecked record is undetectable by any reader)
    kinds: tuple[str, ...] = ("truncate", "flip", "insert")
    #: formats whose rows are not lines (YAML key poses, frames whose time is their index): True when
    #: the trial read is what the damaged file says, checked here independently of the reader
    verify: Callable[[bytes, Trial], bool] | None = None


def _num_rows(n: int, width: int, rng: np.random.Generator) -> np.ndarray:
    return np.round(rng.normal(size=(n, width)), 6)


def _text_rows(line: bytes, signal: str, tcol: int, width: int, sep: bytes | None = None) -> list[Row]:
    toks = line.split(sep) if sep else line.split()
    if len(toks) != width:
        return []
    try:
        vals = [float(x) for x in toks]
        t = int(parse_time_ns([toks[tcol].decode()])[0])
    except (ValueError, UnicodeDecodeError):
        return []
    v = np.array([x for j, x in enumerate(vals) if j != tcol], dtype=np.float64)
    return [(signal, t, v.tobytes())]


def _datalogger() -> bytes:
    rng = np.random.default_rng(1)
    v = _num_rows(40, 3, rng)
    return "".join(
        f"{1 + 0.005 * i:.6f} " + "".join(f"{x:.6f} " for x in row) + "\n" for i, row in enumerate(v)
    ).encode()


def _pattern() -> bytes:
    rng = np.random.default_rng(2)
    v = _num_rows(40, 3, rng)
    return "".join(f"{0.002 * i:.3f} " + " ".join(f"{x:.6f}" for x in row) + "\n" for i, row in enumerate(v)).encode()


def _csv() -> bytes:
    rng = np.random.default_rng(3)
    v = _num_rows(40, 2, rng)
    return (
        "time,A,B\n" + "".join(f"{0.01 * i:.2f},{float(a)!r},{float(b)!r}\n" for i, (a, b) in enumerate(v))
    ).encode()


def _csv_rows(line: bytes) -> list[Row]:
    cells = line.rstrip(b"\r\n").split(b",")
    if len(cells) != 3:
        return []
    try:
        t = int(parse_time_ns([cells[0].decode().strip()])[0])
        out = []
        for name, c in zip(("A", "B"), cells[1:], strict=True):
            if c.strip():
                out.append((name, t, np.array([float(c)]).tobytes()))
        return out
    except (ValueError, UnicodeDecodeError):
        return []


def _legacy() -> bytes:
    rng = np.random.default_rng(4)
    v = _num_rows(40, 2, rng)
    body = "".join(f"{a:.6f} {b:.6f} {1 + 0.005 * i:.6f}\n" for i, (a, b) in enumerate(v))
    return ("%JA0 JA1 clockv2\n" + body).encode()


def _mcap() -> bytes:
    import tempfile

    rng = np.random.default_rng(5)
    t = np.arange(120, dtype=np.int64) * 1_000_000
    trial = Trial(start_ns=1_403_256_789_000_000_000)
    trial.add(Signal.canonical("q", t, rng.normal(size=(120, 3)), NAMING.names))
    trial.add(Signal.canonical("wrench/rfsensor", t, rng.normal(size=(120, 6)), names.WRENCH_COLUMNS))
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "f.mcap"
        write_mcap(trial, out, chunk_size=2048)
        return out.read_bytes()


def _mc_rtc() -> bytes:
    from test_parsers_mc_rtc import _frame, _v1_records

    return _frame(_v1_records(30), 1)


def _worldlog() -> bytes:
    from test_parsers_choreonoid_worldlog import _simulation

    w, _ = _simulation(60)
    return bytes(w.data)


def _read_mc_rtc(p: Path, lenient: bool) -> Trial:
    from impactlog.parsers._common import resolve_robot
    from impactlog.parsers.mc_rtc import read_mc_rtc

    return read_mc_rtc(p, naming=resolve_robot(None), lenient=lenient)


def _read_worldlog(p: Path, lenient: bool) -> Trial:
    from impactlog.parsers._common import resolve_robot
    from impactlog.parsers.choreonoid_worldlog import read_worldlog

    return read_worldlog(p, naming=resolve_robot(None), lenient=lenient)


def _seq() -> bytes:
    """A Choreonoid BodyMotion (.seq) of 40 frames of 3 joints at 100 Hz, as our writer writes it."""
    import tempfile

    from impactlog.parsers.choreonoid import write_body_motion

    rng = np.random.default_rng(6)
    trial = Trial(role=names.ROLE_DESIGNED)
    trial.add(Signal.canonical("q", np.arange(40, dtype=np.int64) * 10_000_000, _num_rows(40, 3, rng), NAMING.names))
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "m.seq"
        write_body_motion(trial, out)
        return out.read_bytes()


def _read_seq(p: Path, lenient: bool) -> Trial:
    from impactlog.parsers.choreonoid import read_body_motion

    return read_body_motion(p, naming=NAMING, lenient=lenient)


def _verify_seq(data: bytes, trial: Trial) -> bool:
    """Frames are rows by their index: a damaged header moves every time (frame rate, offset), a split or
    joined line moves the rows after it. So: every row's values are a frame of the damaged file as written
    (read here with ``float``), and the times are one uniform grid."""
    frames = set()
    for line in data.split(b"\n"):
        t = line.strip()
        if t.startswith(b"- [") and t.endswith(b"]"):
            try:
                frames.add(np.array([float(x) for x in t[3:-1].split(b",")], dtype=np.float64).tobytes())
            except ValueError:
                pass
    for sig in trial:  # a damaged 'content' keeps the frames under the name as written
        dt = np.diff(sig.t_ns)
        if dt.size and not np.all(dt == dt[0]):
            return False
        if not all(np.ascontiguousarray(v).tobytes() in frames for v in sig.values):
            return False
    return bool(trial.signals)


PSEQ_KEYS = [(0.0, 0.0, None), (0.25, 0.4, None), (0.6, -0.3, 0.2), (1.0, 0.1, None), (1.2, 0.1, None)]


def _pseq() -> bytes:
    """A PoseSeq of 5 keys of 3 joints (a reversal, a transition time, a hold), a base link and a ZMP."""
    out = ["type: PoseSeq", 'name: "f"', 'targetBody: "toy"', "refs: "]
    for i, (t, q, trans) in enumerate(PSEQ_KEYS):
        out += ["  - ", f"    time: {t}"] + ([f"    maxTransitionTime: {trans}"] if trans else [])
        out += ["    refer: ", "      type: Pose", '      name: ""', "      joints: [ 0, 1, 2 ]"]
        out += [f"      q: [ {q}, {-q}, {0.5 * i} ]", "      ikLinks: ", "        - ", "          name: WAIST"]
        out += ["          index: 0", "          isBaseLink: true", f"          translation: [ {0.01 * i}, 0, 0.7 ]"]
        out += ["          rotation: [ 1, 0, 0, 0, 1, 0, 0, 0, 1 ]", f"      zmp: [ {0.02 * i}, 0, 0 ]"]
    return ("\n".join(out) + "\n").encode()


def _read_pseq(p: Path, lenient: bool) -> Trial:
    from impactlog.parsers.choreonoid_pseq import read_pose_seq

    return read_pose_seq(p, naming=NAMING, lenient=lenient)


def _verify_pseq(data: bytes, trial: Trial) -> bool:
    """The damaged key poses as written (read here by regular expressions, not the reader's YAML), and
    at every key time on the 1 ms grid the joints it keys are exactly its values (the interpolation
    starts at a key's value): q is what the damaged file says at its keys, and finite everywhere."""
    import re

    text = data.decode("utf-8", "replace")
    q = trial.get("q")
    if q is None or not np.isfinite(q.values).all():
        return False
    keys: dict[float, dict[int, float]] = {}
    for block in re.split(r"\n  - \n", text)[1:]:
        tm = re.search(r"^    time: (\S+)$", block, re.M)
        jm = re.search(r"^      joints: \[([^\]]*)\]", block, re.M)
        qm = re.search(r"^      q: \[([^\]]*)\]", block, re.M)
        if not (tm and jm and qm):
            continue
        try:
            t = float(tm.group(1))
            ids = [int(x) for x in jm.group(1).split(",")]
            vals = [float(x) for x in qm.group(1).split(",")]
        except ValueError:
            continue
        if len(ids) == len(vals):
            keys[t] = dict(zip(ids, vals, strict=True))  # the later of equal times wins, as in the reader
    for t, js in keys.items():
        k = round(t * 1000)
        if abs(k - t * 1000) > 1e-9 or not 0 <= k < q.rows:
            continue
        for j, v in js.items():
            if j < q.values.shape[1] and q.values[k, j] != v:
                return False
    return bool(keys)


READERS: dict[str, Reader] = {
    r.name: r
    for r in (
        Reader(
            "datalogger",
            "run.RobotHardware0_q",
            _datalogger,
            lambda p, lenient: read_datalogger(p.with_name("run"), naming=NAMING, lenient=lenient),
            lambda line: _text_rows(line, "q", 0, 4),
        ),
        Reader(
            "seqplay",
            "p.pos",
            _pattern,
            lambda p, lenient: read_pattern(p, naming=NAMING, lenient=lenient),
            lambda line: _text_rows(line, "q", 0, 4),
        ),
        Reader(
            "table",
            "t.csv",
            _csv,
            lambda p, lenient: read_table(p, naming=NAMING, lenient=lenient),
            _csv_rows,
        ),
        Reader(
            "hrp2-legacy",
            "x.log",
            _legacy,
            lambda p, lenient: read_hrp2_legacy(p, naming=JointNaming(("A", "B"), "toy"), lenient=lenient),
            lambda line: _text_rows(line, "q", 2, 3),
        ),
        Reader("ros2-mcap", "f.mcap", _mcap, lambda p, lenient: read_mcap(p, naming=NAMING, lenient=lenient), None),
        Reader("mc-rtc", "mc-control-x.bin", _mc_rtc, _read_mc_rtc, None, ("truncate",)),
        Reader("choreonoid-worldlog", "w.log", _worldlog, _read_worldlog, None, ("truncate",)),
        Reader("choreonoid-seq", "m.seq", _seq, _read_seq, None, verify=_verify_seq),
        Reader("choreonoid-pseq", "m.pseq", _pseq, _read_pseq, None, verify=_verify_pseq),
    )
}
_INTACT: dict[str, bytes] = {}


def intact(name: str) -> bytes:
    """The reader's valid file (made once)."""
    if name not in _INTACT:
        _INTACT[name] = READERS[name].make()
    return _INTACT[name]


def rows_of(trial: Trial) -> set[Row]:
    """Every row of every signal: (name, absolute time [ns], values as bytes)."""
    origin = trial.start_ns if trial.start_ns is not None else int(trial.meta.get("time_origin_ns", 0))
    out: set[Row] = set()
    for s in trial:
        t = (s.t_ns + np.int64(origin)).tolist()
        v = np.ascontiguousarray(s.values)
        out.update((s.name, ti, v[i].tobytes()) for i, ti in enumerate(t))
    return out


def mutate(data: bytes, kind: str, at: int, payload: bytes) -> tuple[bytes, tuple[int, int] | None]:
    """``data`` truncated at ``at``, with the byte at ``at`` xor ``payload[0]`` (a flip), or with
    ``payload`` inserted at ``at``; and the damaged byte span in the result (None for a truncation)."""
    at = at % max(1, len(data))
    if kind == "truncate":
        return data[:at], None
    if kind == "flip":
        b = bytearray(data)
        b[at] ^= payload[0] or 1
        return bytes(b), (at, at + 1)
    return data[:at] + payload + data[at:], (at, at + len(payload))


def _lines_touching(data: bytes, span: tuple[int, int]) -> list[bytes]:
    lo = data.rfind(b"\n", 0, span[0]) + 1
    hi = data.find(b"\n", span[1])
    return data[lo : len(data) if hi < 0 else hi + 1].split(b"\n")


def check(name: str, tmp: Path, kind: str, at: int, payload: bytes, lenient: bool) -> str:
    """Read one mutated file; ``"clear error"``, ``"exact"`` or ``"mutated line read as written"``, or
    raise AssertionError describing what broke the oracle."""
    r = READERS[name]
    good = intact(name)
    kind = kind if kind in r.kinds else r.kinds[0]
    data, span = mutate(good, kind, at, payload)
    path = tmp / r.file
    for p in tmp.iterdir():
        p.unlink()
    path.write_bytes(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trial = r.read(path, lenient)
    except ParseError as exc:
        msg = str(exc)
        assert "\n" not in msg and (str(tmp) in msg or path.name in msg), f"error without the file: {msg!r}"
        return "clear error"
    except Exception as exc:  # noqa: BLE001 - the point: no other exception may escape
        raise AssertionError(f"{name} {kind}@{at} {payload!r} lenient={lenient}: {type(exc).__name__}: {exc}") from exc
    ref = _REFS.get(name)
    if ref is None:
        good_path = tmp / ("good-" + r.file)
        ref_dir = tmp / "ref"
        ref_dir.mkdir(exist_ok=True)
        good_path = ref_dir / r.file
        good_path.write_bytes(good)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = _REFS[name] = rows_of(r.read(good_path, False))
        good_path.unlink()
        ref_dir.rmdir()
    got = rows_of(trial)
    extra = got - ref
    if not extra:
        return "exact"
    if r.line_rows is not None and span is not None:
        allowed = {row for line in _lines_touching(data, span) for row in r.line_rows(line)}
        if data.find(b"\n") >= span[0]:  # the header line: a label read as written renames a column (or,
            # for clockv2, takes the time column away: frames at the documented rate); values stay the file's
            values = {x for _, _, v2 in ref for x in np.frombuffer(v2).tolist()} | {float(t2) / 1e9 for _, t2, _ in ref}
            allowed |= {(n, t, v) for n, t, v in got if set(np.frombuffer(v).tolist()) <= values}
        if extra <= allowed:
            return "mutated line read as written"
    if r.verify is not None and r.verify(data, trial):
        return "mutated line read as written"
    sample = sorted(extra)[:2]
    raise AssertionError(f"{name} {kind}@{at} {payload!r} lenient={lenient}: rows not in the intact file: {sample}")


_REFS: dict[str, set[Row]] = {}
