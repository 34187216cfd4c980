"""Tests of the compiled numeric-text scanner (parsers/_scan.py: its C and numba kernels) and its place in
the DataLogger reader: every route (C kernel, numba kernel, pyarrow, the careful pass) gives the same
trial and the same error messages."""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from impactlog.parsers import _scan, _text
from impactlog.parsers._common import JointNaming
from impactlog.parsers._scan import scan
from impactlog.parsers.datalogger import read_datalogger

from impactlog import _native
from impactlog.errors import ParseError

NAMING = JointNaming(tuple(f"j{i}" for i in range(3)))
SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


@pytest.fixture(params=["c", "numba"])
def kernel(request: pytest.FixtureRequest) -> _scan.Kernel:
    """Each kernel of the scanner. The C one is skipped only where no C compiler exists at all."""
    if request.param == "c":
        if _native.compiler() is None:
            pytest.skip("no C compiler here (the numba kernel and pyarrow read instead)")
        k = _scan.c_kernel()
    else:
        k = _scan.numba_kernel()
    assert k is not None and k.name == request.param
    return k


def _scan_text(tmp: Path, text: str, ncols: int, kernel: _scan.Kernel, piece_bytes: int | None = None) -> tuple | None:
    f = tmp / "x.txt"
    f.write_bytes(text.encode())
    return scan(f, ncols, f.stat().st_size, piece_bytes=piece_bytes, kernel=kernel)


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
    tmp_path: Path, kernel: _scan.Kernel, vals: list[list[float]], us: list[int], fmt: str, sep: str, eol: str
) -> None:
    """Every value parses to the bits of Python's float(), every time to its exact ns, or the file is declined
    (by both kernels alike: the same rule decides)."""
    times = [f"{u // 1_000_000}.{u % 1_000_000:06d}" for u in sorted(us)[: len(vals)]]
    toks = [[fmt % v for v in row] for row in vals]
    text = "".join(t + sep + sep.join(r) + eol for t, r in zip(times, toks, strict=True))
    got = _scan_text(tmp_path, text, 3, kernel)
    want = np.array([[float(x) for x in r] for r in toks])
    assert (got is not None) == all(_in_fast_path(x) for r in toks for x in r)
    if got is None:
        return
    t, v = got
    assert t.tolist() == [_exact_ns(x) for x in times]
    assert v.view(np.int64).tolist() == want.view(np.int64).tolist()


def test_nan_inf_and_signs(tmp_path: Path, kernel: _scan.Kernel) -> None:
    """nan/inf in printf's spellings, signed zeros and explicit plus signs."""
    got = _scan_text(tmp_path, "-1.5 nan -inf +2.000000\n0 -nan INF -0.000000\n", 3, kernel)
    assert got is not None
    t, v = got
    assert t.tolist() == [-1_500_000_000, 0]
    assert np.isnan(v[0, 0]) and v[0, 1] == -np.inf and v[0, 2] == 2.0
    assert np.isnan(v[1, 0]) and v[1, 1] == np.inf and v[1, 2] == 0.0 and np.signbit(v[1, 2])
    assert v[:, 0].view(np.int64).tolist() == [0x7FF8000000000000] * 2  # numpy's nan, whatever the sign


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
        "1.0 1 .nan 3\n",  # a point before nan (float() refuses it)
        "1.0 1 -.inf 3\n",
        "1.0 1 . 3\n",  # a point alone
        "1.0 1 2e123456 3\n",  # an exponent of more than 4 digits
        "12345678901.0 1 2 3\n",  # a time beyond int64 ns
    ],
)
def test_declines_what_it_does_not_parse(tmp_path: Path, kernel: _scan.Kernel, text: str) -> None:
    """Anything outside the plain layout is declined (None), so the general reader can name the line."""
    assert _scan_text(tmp_path, text, 3, kernel) is None


def test_pieces_and_threads_change_nothing(tmp_path: Path, kernel: _scan.Kernel) -> None:
    """Cutting the file into many small pieces parsed by several threads gives the same arrays."""
    rng = np.random.default_rng(3)
    v = np.round(rng.normal(0, 100, (500, 3)), 6)
    text = "".join(f"{10 + i / 1000:.6f} " + "".join(f"{x:.6f} " for x in row) + "\n" for i, row in enumerate(v))
    whole = _scan_text(tmp_path, text, 3, kernel)
    parts = _scan_text(tmp_path, text, 3, kernel, piece_bytes=100)
    assert whole is not None and parts is not None
    assert np.array_equal(whole[0], parts[0]) and np.array_equal(whole[1], parts[1])
    assert whole[0][-1] == 10_499_000_000 and np.array_equal(whole[1], v)
    assert whole[1].flags.f_contiguous  # each column one run, as pyarrow's route gives it


def test_without_any_kernel_the_same_trial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """If neither kernel loads (no C compiler, numba not installed), reading and writing fall back: same bytes."""
    import sys

    from impactlog.parsers.datalogger import write_datalogger

    body = "".join(f"{10 + i / 200:.6f} {i * 0.25:.6f} {-i:.6f} {i % 7:.6f} \n" for i in range(40))
    base = _write_set(tmp_path, body)
    with_scanner = read_datalogger(base, naming=NAMING)
    monkeypatch.setattr(_scan, "_kernels", {})
    monkeypatch.setenv("CC", "impactlog-no-such-compiler")
    monkeypatch.setattr(_native.shutil, "which", lambda name: None)  # no compiler on the PATH
    monkeypatch.setitem(sys.modules, "impactlog.parsers._scan_numba", None)  # import now raises ImportError
    monkeypatch.setitem(sys.modules, "impactlog.parsers._printf_kernel", None)
    monkeypatch.setattr(_text, "SCAN_MIN_BYTES", 0)
    assert _scan.best_kernel() is None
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


def test_c_kernel_built_once_into_the_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The C kernel is built into the cache directory once; a compiler that fails is remembered there
    (not retried every run) and the reader falls back to the same trial."""
    if _native.compiler() is None:
        pytest.skip("no C compiler here")
    body = "".join(f"{10 + i / 200:.6f} {i * 0.25:.6f} {-i:.6f} {i % 7:.6f} \n" for i in range(40))
    base = _write_set(tmp_path, body)
    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(_scan, "_kernels", {})
    k = _scan.c_kernel()
    assert k is not None and k.name == "c"
    (lib,) = (tmp_path / "cache" / "scan").glob("_scan-*.so")
    built = lib.stat().st_mtime_ns
    monkeypatch.setattr(_scan, "_kernels", {})
    assert _scan.c_kernel() is not None and lib.stat().st_mtime_ns == built  # loaded, not built again
    via_c = read_datalogger(base, naming=NAMING)

    monkeypatch.setattr(_scan, "_kernels", {})
    monkeypatch.setenv("CC", "false")  # a "compiler" that fails
    assert _scan.c_kernel() is None
    (failed,) = (tmp_path / "cache" / "scan").glob("_scan-*.failed")
    assert failed.read_text().startswith("false ")
    monkeypatch.setattr(_scan, "_kernels", {})
    monkeypatch.setattr(_native.subprocess, "run", lambda *a, **kw: pytest.fail("built again"))
    assert _scan.c_kernel() is None  # the failure is remembered
    assert read_datalogger(base, naming=NAMING).identical(via_c)


def test_self_check_refuses_a_kernel_with_wrong_bits() -> None:
    """A kernel that rounds one value differently (as fast math would) is not used."""
    good = _scan.c_kernel() or _scan.numba_kernel()
    assert good is not None and _scan._self_check(good)

    def off_by_one_ulp(buf, a, b, ncols, t, v, row):  # noqa: ANN001, ANN202
        n = good.parse(buf, a, b, ncols, t, v, row)
        v[row, 0] = np.nextafter(v[row, 0], np.inf)
        return n

    assert not _scan._self_check(_scan.Kernel("bad", good.count, off_by_one_ulp))


def test_stop_must_be_a_line_end(tmp_path: Path) -> None:
    """The caller passes complete lines only; anything else is a programming error, said at once."""
    f = tmp_path / "x.txt"
    f.write_bytes(b"1.0 1 2 3\n2.0 1 2")
    with pytest.raises(ValueError, match="not a line end"):
        scan(f, 3, f.stat().st_size)


ROUTES = ["c", "numba", "arrow"]


def _route(monkeypatch: pytest.MonkeyPatch, route: str) -> None:
    """Send every file, however small, to one route: the C kernel, the numba kernel, or pyarrow (no kernel)."""
    if route == "c" and _native.compiler() is None:
        pytest.skip("no C compiler here")
    monkeypatch.setenv("IMPACTLOG_SCANNER", {"c": "auto", "numba": "numba", "arrow": "none"}[route])
    monkeypatch.setattr(_text, "SCAN_MIN_BYTES", 0)
    want = None if route == "arrow" else route
    assert (_scan.best_kernel() or _scan.Kernel("arrow", len, len)).name == (want or "arrow")


def _each_route(monkeypatch: pytest.MonkeyPatch, fn):  # noqa: ANN001, ANN202
    """``fn()`` through every route: {route: its result, or the ParseError's message}."""
    out = {}
    for route in ROUTES:
        with monkeypatch.context() as m:
            _route(m, route)
            try:
                out[route] = fn()
            except ParseError as exc:
                out[route] = str(exc)
    return out


def _write_set(tmp: Path, body: str) -> Path:
    (tmp / "run.RobotHardware0_q").write_text(body)
    return tmp / "run"


@pytest.mark.parametrize("route", ROUTES)
def test_reader_through_scanner_same_trial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, route: str) -> None:
    """The DataLogger reader gives the identical trial through each kernel and through pyarrow."""
    body = "".join(f"1403256789.{123457 + 5000 * i:06d} {i * 0.1:.6f} {-i:.6f} nan \n" for i in range(50))
    base = _write_set(tmp_path, body)
    _route(monkeypatch, route)
    trial = read_datalogger(base, naming=NAMING)
    assert trial.start_ns == 1403256789_123457000
    assert trial["q"].t_ns.tolist() == [5_000_000 * i for i in range(50)]
    assert trial["q"].values[:, :2].tolist() == [[float(f"{i * 0.1:.6f}"), float(-i)] for i in range(50)]


@pytest.mark.parametrize("sample", ["nailing_datalogger/nailing", "swing_no_nail/swing"])
def test_every_route_reads_the_shipped_samples_alike(monkeypatch: pytest.MonkeyPatch, sample: str) -> None:
    """The shipped DataLogger samples: the same trial, bit for bit, through C, numba and pyarrow."""
    from impactlog import parsers

    got = _each_route(monkeypatch, lambda: parsers.read(SAMPLES / sample))
    ref = got["arrow"]
    assert not isinstance(ref, str) and ref["q"].rows > 500
    for route in ("c", "numba"):
        assert got[route].identical(ref), route


def _damaged(tmp: Path, *, scanned: bool = False) -> Path:
    """A copy of the nailing sample's joint file with one of each damage, and a cut last line
    (``scanned``: only the damage the kernels take: the rest is left to ``_check_time``)."""
    lines = (SAMPLES / "nailing_datalogger" / "nailing.tetsu(Robot)0_q").read_text().splitlines(keepends=True)

    def with_token(i: int, j: int, tok: str) -> str:
        toks = lines[i].split()
        toks[j] = tok
        return " ".join(toks) + " \n"

    lines[14] = lines[10]  # a time not after the previous line's
    lines[20] = lines[20].replace(" ", "  ", 3)  # irregular spacing (a reader keeps it)
    lines[25] = lines[25][:-1] + "\r\n"
    lines[-1] = lines[-1][:20]  # a save cut mid-line
    if not scanned:
        lines[5] = " ".join(lines[5].split()[:-1]) + " \n"  # one value short
        lines[9] = with_token(9, 1, "x")  # a token that is not a number
        lines[30] = with_token(30, 1, ".nan")  # float() refuses it
        lines[40] = "\n"  # a blank line
    d = tmp / ("scanned" if scanned else "damaged")
    d.mkdir()
    (d / "run.RobotHardware0_q").write_text("".join(lines))
    return d / "run"


def test_every_route_same_damaged_file_and_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A damaged file: the same error message without --lenient, the same kept rows and notes with it."""
    base = _damaged(tmp_path)
    naming = JointNaming(tuple(f"j{i}" for i in range(len(open(f"{base}.RobotHardware0_q").readline().split()) - 1)))
    strict = _each_route(monkeypatch, lambda: read_datalogger(base, naming=naming))
    assert all(isinstance(m, str) for m in strict.values()) and len(set(strict.values())) == 1
    assert strict["c"].endswith("run.RobotHardware0_q:6"), strict["c"]
    lenient = _each_route(monkeypatch, lambda: read_datalogger(base, naming=naming, lenient=True))
    ref = lenient["arrow"]
    said = "\n".join(ref.notes)
    assert ref.meta["skipped_rows"] == 5  # the blank line is no sample: passed over silently
    for where in (":6: expected a time", ":10: column 2: 'x'", ":15: time out of order", ":31: column 2: '.nan'"):
        assert where in said, where
    assert f":{ref['q'].rows + 5 + 1}: truncated last line" in said
    for route in ("c", "numba"):
        assert lenient[route].identical(ref), route


def test_every_route_same_file_the_kernels_take(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Damage the kernels parse (a time out of order, double spaces, CRLF, a cut last line): they read the
    file, and the errors, kept rows and notes are pyarrow's and the careful pass's."""
    base = _damaged(tmp_path, scanned=True)
    f = Path(f"{base}.RobotHardware0_q")
    ncols = len(f.open().readline().split()) - 1
    stop = f.read_bytes().rfind(b"\n") + 1
    for k in (_scan.c_kernel(), _scan.numba_kernel()):
        assert k is None or scan(f, ncols, stop, kernel=k) is not None  # the kernel took it
    naming = JointNaming(tuple(f"j{i}" for i in range(ncols)))
    strict = _each_route(monkeypatch, lambda: read_datalogger(base, naming=naming))
    assert len(set(strict.values())) == 1 and "run.RobotHardware0_q:15" in strict["c"], strict
    lenient = _each_route(monkeypatch, lambda: read_datalogger(base, naming=naming, lenient=True))
    ref = lenient["arrow"]
    assert ref.meta["skipped_rows"] == 2
    for route in ("c", "numba"):
        assert lenient[route].identical(ref), route


@pytest.mark.parametrize("route", ROUTES)
def test_truncated_last_line_through_scanner(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, route: str) -> None:
    """A save cut mid-line: the complete lines are kept and the cut one is reported with its number."""
    _route(monkeypatch, route)
    base = _write_set(tmp_path, "1.0 1 2 3 \n2.0 4 5 6 \n3.0 7 8")
    trial = read_datalogger(base, naming=NAMING)
    assert trial["q"].rows == 2
    assert trial.meta["skipped_rows"] == 1
    assert any("run.RobotHardware0_q:3: truncated last line" in n for n in trial.notes)


@pytest.mark.parametrize("route", ROUTES)
def test_bad_line_still_named_when_scanner_declines(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, route: str
) -> None:
    """A bad line makes the scanner decline; the general reader then names file and line."""
    _route(monkeypatch, route)
    base = _write_set(tmp_path, "1.0 1 2 3\n2.0 4 5\n3.0 7 8 9\n")
    with pytest.raises(
        ParseError, match=r"expected a time and 3 values .*found a time and 2 .*run\.RobotHardware0_q:2$"
    ):
        read_datalogger(base, naming=NAMING)
    trial = read_datalogger(base, naming=NAMING, lenient=True)
    assert trial["q"].t_ns.tolist() == [0, 2_000_000_000]
