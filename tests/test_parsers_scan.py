"""Tests of the compiled numeric-text scanner (parsers/_scan.py) and its place in the DataLogger reader."""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from impactlog.parsers import _text
from impactlog.parsers._common import JointNaming
from impactlog.parsers._scan import scan
from impactlog.parsers.datalogger import read_datalogger

from impactlog.errors import ParseError

NAMING = JointNaming(tuple(f"j{i}" for i in range(3)))


def _scan_text(tmp: Path, text: str, ncols: int, piece_bytes: int | None = None) -> tuple | None:
    f = tmp / "x.txt"
    f.write_bytes(text.encode())
    return scan(f, ncols, f.stat().st_size, piece_bytes=piece_bytes)


def _exact_ns(tok: str) -> int:
    return int(Decimal(tok) * 1_000_000_000)


def _in_fast_path(tok: str) -> bool:
    """Whether Clinger's fast path covers the token: mantissa <= 2^53 and a power of ten within 10^+-22."""
    body, _, exp = tok.lstrip("+-").lower().partition("e")
    whole, _, frac = body.partition(".")
    m = int(whole + frac or "0")
    e = int(exp or 0) - len(frac)
    return len(whole + frac) <= 18 and m <= 2**53 and (m == 0 or -22 <= e <= 22)


FORMATS = ["%.6f", "%.17g", "%.10e", "%r", "%.3f", "%.15e", "%g"]
FLOATS = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12) | st.sampled_from(
    [0.0, -0.0, 5e-324, 1e-300, 0.1, 2.5, 9007199254740993.0, 1e22, 1e23, -1.5e-7]
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    vals=st.lists(st.lists(FLOATS, min_size=3, max_size=3), min_size=1, max_size=30),
    us=st.lists(st.integers(0, 9_000_000_000_000_000), min_size=30, max_size=30, unique=True),
    fmt=st.sampled_from(FORMATS),
    sep=st.sampled_from([" ", "\t", "  "]),
    eol=st.sampled_from(["\n", " \n", "\r\n"]),
)
def test_same_bits_as_float_or_declines(
    tmp_path: Path, vals: list[list[float]], us: list[int], fmt: str, sep: str, eol: str
) -> None:
    """Every value parses to the bits of Python's float(), every time to its exact ns, or the file is declined."""
    times = [f"{u // 1_000_000}.{u % 1_000_000:06d}" for u in sorted(us)[: len(vals)]]
    toks = [[fmt % v for v in row] for row in vals]
    text = "".join(t + sep + sep.join(r) + eol for t, r in zip(times, toks, strict=True))
    got = _scan_text(tmp_path, text, 3)
    want = np.array([[float(x) for x in r] for r in toks])
    assert (got is not None) == all(_in_fast_path(x) for r in toks for x in r)
    if got is None:
        return
    t, v = got
    assert t.tolist() == [_exact_ns(x) for x in times]
    assert v.view(np.int64).tolist() == want.view(np.int64).tolist()


def test_nan_inf_and_signs(tmp_path: Path) -> None:
    """nan/inf in printf's spellings, signed zeros and explicit plus signs."""
    got = _scan_text(tmp_path, "-1.5 nan -inf +2.000000\n0 -nan INF -0.000000\n", 3)
    assert got is not None
    t, v = got
    assert t.tolist() == [-1_500_000_000, 0]
    assert np.isnan(v[0, 0]) and v[0, 1] == -np.inf and v[0, 2] == 2.0
    assert np.isnan(v[1, 0]) and v[1, 1] == np.inf and v[1, 2] == 0.0 and np.signbit(v[1, 2])


@pytest.mark.parametrize(
    "text",
    [
        "1.0 1 2\n",  # a value missing
        "1.0 1 2 3 4\n",  # one too many
        "1.0 1 2 3\n\n2.0 1 2 3\n",  # a blank line
        "1.0 1 x 3\n",  # not a number
        "1.0 1 2e 3\n",  # an exponent without digits
        "1.0000000001 1 2 3\n",  # a 10th decimal of time
        "1.0 12345678901234567891 2 3\n",  # a mantissa beyond 2^53
        "1.0 1e-300 2 3\n",  # an exponent beyond the exact powers of ten
        "nan 1 2 3\n",  # a time that is not a number
        "1.0 1 2 infinity\n",  # a spelling printf does not write
        "1.0 1,5 2 3\n",  # a decimal comma
    ],
)
def test_declines_what_it_does_not_parse(tmp_path: Path, text: str) -> None:
    """Anything outside the plain layout is declined (None), so the general reader can name the line."""
    assert _scan_text(tmp_path, text, 3) is None


def test_pieces_and_threads_change_nothing(tmp_path: Path) -> None:
    """Cutting the file into many small pieces parsed by several threads gives the same arrays."""
    rng = np.random.default_rng(3)
    v = np.round(rng.normal(0, 100, (500, 3)), 6)
    text = "".join(f"{10 + i / 1000:.6f} " + "".join(f"{x:.6f} " for x in row) + "\n" for i, row in enumerate(v))
    whole = _scan_text(tmp_path, text, 3)
    parts = _scan_text(tmp_path, text, 3, piece_bytes=100)
    assert whole is not None and parts is not None
    assert np.array_equal(whole[0], parts[0]) and np.array_equal(whole[1], parts[1])
    assert whole[0][-1] == 10_499_000_000 and np.array_equal(whole[1], v)


def test_without_numba_the_same_trial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """If numba cannot load (not installed, no writable cache), reading and writing fall back: same bytes."""
    import sys

    from impactlog.parsers.datalogger import write_datalogger

    body = "".join(f"{10 + i / 200:.6f} {i * 0.25:.6f} {-i:.6f} {i % 7:.6f} \n" for i in range(40))
    base = _write_set(tmp_path, body)
    monkeypatch.setattr(_text, "SCAN_MIN_BYTES", 0)
    with_scanner = read_datalogger(base, naming=NAMING)
    monkeypatch.setitem(sys.modules, "impactlog.parsers._scan", None)  # import now raises ImportError
    monkeypatch.setitem(sys.modules, "impactlog.parsers._printf_kernel", None)
    without = read_datalogger(base, naming=NAMING)
    assert without.identical(with_scanner)
    monkeypatch.setattr("impactlog.parsers.datalogger.COMPILED_MIN_VALUES", 0)  # would take the compiled printer
    from impactlog.parsers import _printf

    printed: list[int] = []
    python_percent = _printf.percent_lines
    monkeypatch.setattr(_printf, "percent_lines", lambda t, *a: printed.append(len(t)) or python_percent(t, *a))
    (tmp_path / "again").mkdir()
    (out,) = write_datalogger(without, tmp_path / "again" / "run")
    assert out.read_text() == body
    assert sum(printed) == 40  # every row printed by Python's %


def test_stop_must_be_a_line_end(tmp_path: Path) -> None:
    """The caller passes complete lines only; anything else is a programming error, said at once."""
    f = tmp_path / "x.txt"
    f.write_bytes(b"1.0 1 2 3\n2.0 1 2")
    with pytest.raises(ValueError, match="not a line end"):
        scan(f, 3, f.stat().st_size)


@pytest.fixture
def compiled_always(monkeypatch: pytest.MonkeyPatch) -> None:
    """Send every file, however small, to the compiled scanner."""
    monkeypatch.setattr(_text, "SCAN_MIN_BYTES", 0)


def _write_set(tmp: Path, body: str) -> Path:
    (tmp / "run.RobotHardware0_q").write_text(body)
    return tmp / "run"


def test_reader_through_scanner_same_trial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The DataLogger reader gives the identical trial through the scanner and through pyarrow."""
    body = "".join(f"1403256789.{123457 + 5000 * i:06d} {i * 0.1:.6f} {-i:.6f} nan \n" for i in range(50))
    base = _write_set(tmp_path, body)
    via_arrow = read_datalogger(base, naming=NAMING)
    monkeypatch.setattr(_text, "SCAN_MIN_BYTES", 0)
    via_scan = read_datalogger(base, naming=NAMING)
    assert via_scan.identical(via_arrow)
    assert via_scan.start_ns == 1403256789_123457000


@pytest.mark.usefixtures("compiled_always")
def test_truncated_last_line_through_scanner(tmp_path: Path) -> None:
    """A save cut mid-line: the complete lines are kept and the cut one is reported with its number."""
    base = _write_set(tmp_path, "1.0 1 2 3 \n2.0 4 5 6 \n3.0 7 8")
    trial = read_datalogger(base, naming=NAMING)
    assert trial["q"].rows == 2
    assert trial.meta["skipped_rows"] == 1
    assert any("run.RobotHardware0_q:3: truncated last line" in n for n in trial.notes)


@pytest.mark.usefixtures("compiled_always")
def test_bad_line_still_named_when_scanner_declines(tmp_path: Path) -> None:
    """A bad line makes the scanner decline; the general reader then names file and line."""
    base = _write_set(tmp_path, "1.0 1 2 3\n2.0 4 5\n3.0 7 8 9\n")
    with pytest.raises(
        ParseError, match=r"expected a time and 3 values .*found a time and 2 .*run\.RobotHardware0_q:2$"
    ):
        read_datalogger(base, naming=NAMING)
    trial = read_datalogger(base, naming=NAMING, lenient=True)
    assert trial["q"].t_ns.tolist() == [0, 2_000_000_000]
