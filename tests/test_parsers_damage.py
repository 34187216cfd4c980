"""Damaged and hostile text inputs (issue 16 items 4 and 6): one test per case, its message asserted."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from checks import refused_then_lenient
from impactlog.parsers._common import JointNaming
from impactlog.parsers._text import MAX_LINE_BYTES, increasing_rows
from impactlog.parsers.choreonoid import read_body_motion
from impactlog.parsers.datalogger import read_datalogger
from impactlog.parsers.hrp2_legacy import read_hrp2_legacy
from impactlog.parsers.table import read_table

from impactlog import parsers
from impactlog.errors import ParseError

NAMING = JointNaming(("A", "B", "C"), "toy")


def _gyro(lines: list[str]) -> str:
    return "".join(f"{ln}\n" for ln in lines)


def _rows(n: int, t0: float = 1.0) -> list[str]:
    return [f"{t0 + 0.001 * i:.6f} {i * 0.5:.6f} {-i * 0.25:.6f} {i:.6f} " for i in range(n)]


def test_one_huge_line_is_an_error_naming_it(tmp_path: Path) -> None:
    """A 5 MB DataLogger file of one line: an error naming line 1 and the limit, in well under a second
    of work (the line is never split into a million tokens)."""
    f = tmp_path / "h.RobotHardware0_gyrometer"
    f.write_bytes(b"1.0 " + b"0.5 " * (5 << 18) + b"\n")
    t = time.perf_counter()
    with pytest.raises(
        ParseError,
        match=re.escape(
            f"line longer than {MAX_LINE_BYTES} bytes (the limit for one line of a text log) (use "
            f"--lenient to skip bad lines): {f}:1"
        ),
    ):
        read_datalogger(tmp_path / "h", naming=NAMING)
    assert time.perf_counter() - t < 5


def test_huge_line_without_newline(tmp_path: Path) -> None:
    """A long line with no end of line at all (the 50 MB bad_alloc case, here 8 MB): a clear error;
    lenient: nothing readable is an error too."""
    f = tmp_path / "n.RobotHardware0_gyrometer"
    f.write_bytes(b"1.0" + b" 0.25" * ((8 << 20) // 5))
    with pytest.raises(ParseError, match=rf"line longer than {MAX_LINE_BYTES} bytes .*n.RobotHardware0_gyrometer:1$"):
        read_datalogger(tmp_path / "n", naming=NAMING)
    with pytest.raises(ParseError, match=r"no readable DataLogger files in the set .n\.\*."):
        read_datalogger(tmp_path / "n", naming=NAMING, lenient=True)


def test_huge_line_in_the_middle_lenient(tmp_path: Path) -> None:
    """A 2 MB line between good ones: strict names its line; lenient skips just that line."""
    rows = _rows(6)
    f = tmp_path / "m.RobotHardware0_gyrometer"
    f.write_bytes((_gyro(rows[:3]) + "1.5 " + "7 " * (1 << 20) + "\n" + _gyro(rows[3:])).encode())
    with pytest.raises(ParseError, match=rf"line longer than {MAX_LINE_BYTES} bytes .*m.RobotHardware0_gyrometer:4$"):
        read_datalogger(tmp_path / "m", naming=NAMING)
    with pytest.warns(parsers.ParserWarning):
        trial = read_datalogger(tmp_path / "m", naming=NAMING, lenient=True)
    assert trial["imu/gyrometer/gyro"].values[:, 2].tolist() == [0, 1, 2, 3, 4, 5]
    assert any(f"m.RobotHardware0_gyrometer:4: line longer than {MAX_LINE_BYTES}" in n for n in trial.notes)


def test_time_spike_skipped_not_everything_after(tmp_path: Path) -> None:
    """One time stamp of 99999 s at line 501 of 1000: lenient skips that line only (999 rows kept)."""
    rows = _rows(1000)
    rows[500] = "99999.000000 1 1 1 "
    f = tmp_path / "s.RobotHardware0_gyrometer"
    f.write_text(_gyro(rows))
    with pytest.raises(ParseError, match=r"time 1\.501 s is not after the previous line's 99999 s .*:502$"):
        read_datalogger(tmp_path / "s", naming=NAMING)
    with pytest.warns(parsers.ParserWarning):
        trial = read_datalogger(tmp_path / "s", naming=NAMING, lenient=True)
    g = trial["imu/gyrometer/gyro"]
    assert g.rows == 999 and 500 not in g.values[:, 2].tolist() and g.values[-1, 2] == 999
    assert trial.meta["skipped_rows"] == 1


def test_increasing_rows_keeps_the_longest_run() -> None:
    """The kept rows are the longest strictly increasing run; of equal ones the earlier rows."""
    assert increasing_rows(np.array([0, 1, 99, 3, 4])).tolist() == [True, True, False, True, True]
    assert increasing_rows(np.array([0, 5, 2, 6])).tolist() == [True, True, False, True]
    assert increasing_rows(np.array([9, 1, 2, 3])).tolist() == [False, True, True, True]
    t = np.r_[np.arange(10), np.arange(5, 30)]  # a clock that jumped back
    assert increasing_rows(t).sum() == 30


def test_width_from_the_majority_not_line_1(tmp_path: Path) -> None:
    """An extra value on line 1: the strict error names line 1; lenient skips line 1 only."""
    rows = _rows(5)
    rows[0] += "9 "
    f = tmp_path / "w.RobotHardware0_gyrometer"
    f.write_text(_gyro(rows))
    trial = refused_then_lenient(
        read_datalogger,
        tmp_path / "w",
        re.escape(
            f"expected a time and 3 values (as on most lines), found a time and 4 (use --lenient to skip "
            f"bad lines): {f}:1"
        ),
        naming=NAMING,
    )
    assert trial["imu/gyrometer/gyro"].values[:, 2].tolist() == [1, 2, 3, 4]


def _csv(tmp_path: Path, text: str | bytes, name: str = "t.csv") -> Path:
    f = tmp_path / name
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    return f


def test_csv_bad_cell_lenient(tmp_path: Path) -> None:
    """A non-numeric cell: strict names column and line; lenient skips that row and says so."""
    f = _csv(tmp_path, "time,a,b\n0.0,1,2\n0.1,x,3\n0.2,4,5\n")
    with pytest.raises(
        ParseError, match=re.escape(f"column 'a': 'x' is not a number (use --lenient to skip bad rows): {f}:3")
    ):
        read_table(f, naming=NAMING)
    with pytest.warns(parsers.ParserWarning, match="1 line"):
        trial = read_table(f, naming=NAMING, lenient=True)
    assert trial["a"].values[:, 0].tolist() == [1, 4] and trial["b"].t_ns.tolist() == [0, 200_000_000]
    assert any("t.csv:3: column 'a': 'x' is not a number" in n for n in trial.notes)


def test_csv_truncated_last_line(tmp_path: Path) -> None:
    """A last row cut mid-number (no end of line) is refused, not read as a shorter number; lenient skips it."""
    f = _csv(tmp_path, "time,a\n0.0,0.5\n0.1,0.001951748328218576\n0.2,0.001951")
    trial = refused_then_lenient(
        read_table,
        f,
        re.escape(
            f"truncated last line (no end of line: the file may have been cut while written); use "
            f"--lenient to skip it: {f}:4"
        ),
        naming=NAMING,
    )
    assert trial["a"].values[:, 0].tolist() == [0.5, 0.001951748328218576]


def test_csv_binary_input(tmp_path: Path) -> None:
    """Binary bytes named .csv: a clear error, no UnicodeDecodeError."""
    f = _csv(tmp_path, bytes(range(128, 256)) * 4 + b"\n")
    with pytest.raises(ParseError, match=r"not a text table \(line 1, byte 1: not UTF-8 text; a binary file\?\): "):
        read_table(f, naming=NAMING)
    g = _csv(tmp_path, b"time,a\n0.0,1\n\xff\xfe,2\n", "g.csv")
    with pytest.raises(ParseError, match=r"byte 1 is not UTF-8 text \(use --lenient to skip bad rows\): .*g.csv:3$"):
        read_table(g, naming=NAMING)
    with pytest.warns(parsers.ParserWarning):
        assert read_table(g, naming=NAMING, lenient=True)["a"].rows == 1


def test_csv_field_limit_is_an_error_not_a_traceback(tmp_path: Path) -> None:
    """A 200 kB quoted cell (over Python's csv field limit): a one-line error naming the line."""
    f = _csv(tmp_path, 'time,a\n0.0,1\n0.1,"' + "x" * 200_000 + '"\n')
    with pytest.raises(ParseError, match=r"(unreadable row \(field larger than field limit|is not a number).*t.csv:3$"):
        read_table(f, naming=NAMING)


def test_csv_bom(tmp_path: Path) -> None:
    """A UTF-8 BOM before the header (a spreadsheet's export) is not part of the time column's name."""
    f = _csv(tmp_path, b"\xef\xbb\xbftime,a\n0.0,1\n0.5,2\n")
    assert read_table(f, naming=NAMING)["a"].t_ns.tolist() == [0, 500_000_000]


SEQ = """type: BodyMotion
format_version: 4
components:
  -
    type: Vector3Seq
    content: ZMP
    frame_rate: 100
    num_frames: 2
    frames:
      - [ 0.01, 0, 0 ]
      - [ 0.02, 0, 0 ]
"""


def test_seq_bom_and_long_line_not_echoed(tmp_path: Path) -> None:
    """A BOM before a .seq is fine; an error on a 1 MB line quotes 40 characters of it, not the line."""
    f = tmp_path / "b.seq"
    f.write_bytes(b"\xef\xbb\xbf" + SEQ.encode())
    assert read_body_motion(f, naming=NAMING)["zmp_ref"].values[:, 0].tolist() == [0.01, 0.02]
    g = tmp_path / "l.seq"
    g.write_text(SEQ.replace("num_frames: 2", "x" * (1 << 20)))
    with pytest.raises(ParseError) as err:
        read_body_motion(g, naming=NAMING)
    assert len(str(err.value)) < 300 and "(1048576 characters)" in str(err.value) and str(err.value).endswith(":8")


def test_legacy_header_bom(tmp_path: Path) -> None:
    """A BOM before the % header of a label file: the labels are read as written."""
    (tmp_path / "x.log").write_bytes(b"\xef\xbb\xbf%JA0 JA1 clockv2\n0.1 0.2 1.0\n0.3 0.4 1.005\n")
    trial = read_hrp2_legacy(tmp_path / "x.log", naming=JointNaming(("J0", "J1"), "toy"))
    assert trial["q"].values.tolist() == [[0.1, 0.2], [0.3, 0.4]]


def test_legacy_long_line(tmp_path: Path) -> None:
    """A legacy log with a 2 MB line: an error naming it; lenient skips it."""
    body = "%JA0 JA1 clockv2\n0.1 0.2 1.0\n" + "0.5 " * (1 << 19) + "\n0.3 0.4 1.005\n"
    (tmp_path / "x.log").write_text(body)
    with pytest.raises(ParseError, match=rf"line longer than {MAX_LINE_BYTES} bytes .*x.log:3$"):
        read_hrp2_legacy(tmp_path / "x.log", naming=JointNaming(("J0", "J1"), "toy"))
    with pytest.warns(parsers.ParserWarning):
        trial = read_hrp2_legacy(tmp_path / "x.log", naming=JointNaming(("J0", "J1"), "toy"), lenient=True)
    assert trial["q"].values.tolist() == [[0.1, 0.2], [0.3, 0.4]]


def test_time_beyond_int64_ns_is_an_error(tmp_path: Path) -> None:
    """A time of 1e30 s (or 10^10 s written out) is an error naming the line, not an OverflowError or a
    silently wrapped int64."""
    f = _csv(tmp_path, "time,a\n0.0,1\n1e30,2\n")
    with pytest.raises(ParseError, match=r"column 'time': '1e30' is beyond the int64 ns range .*t\.csv:3$"):
        read_table(f, naming=NAMING)
    g = tmp_path / "w.RobotHardware0_gyrometer"
    g.write_text("1.000000 0 0 0 \n9300000000.000000 0 0 1 \n")
    with pytest.raises(ParseError, match=r"9300000000\.000000' is beyond the int64 ns range"):
        read_datalogger(tmp_path / "w", naming=NAMING)
