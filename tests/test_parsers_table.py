"""Tests of the generic CSV / TSV reader and writer (parsers/table.py)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from checks import assert_bit_exact
from hypothesis import given
from hypothesis import strategies as st
from impactlog.parsers._common import JointNaming
from impactlog.parsers.table import read_table, write_table
from strategies import FILE_PROPERTIES, increasing_ns, matrices

from impactlog import names, parsers
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial

NAMING = JointNaming(("J0", "J1"), "toy")


def test_mapping_groups_columns(tmp_path: Path) -> None:
    """A TOML mapping groups spreadsheet columns into canonical signals with names, frames and ms times."""
    f = tmp_path / "sim.csv"
    f.write_text("time_ms,a0,a1,fx,fy,fz,tx,ty,tz\n0,0.1,0.2,1,2,3,4,5,6\n1.5,0.3,0.4,1,2,3.5,4,5,6\n")
    m = tmp_path / "map.toml"
    m.write_text(
        '[signals]\nq = ["a0", "a1"]\n"wrench/rfsensor" = { columns = ["fx", "fy", "fz", "tx", "ty", "tz"], '
        'names = ["fx", "fy", "fz", "tx", "ty", "tz"], frame = "rfsensor" }\n'
    )
    trial = parsers.read(f, robot=["J0", "J1"], mapping=m)
    assert trial["q"].columns == ("J0", "J1") and trial["q"].t_ns.tolist() == [0, 1_500_000]
    assert trial["wrench/rfsensor"].values[1, 2] == 3.5 and trial["wrench/rfsensor"].frame == "rfsensor"


def test_default_grouping_tsv(tmp_path: Path) -> None:
    """Without a mapping, 'signal:column' headers form signals; other columns stand alone."""
    f = tmp_path / "x.tsv"
    f.write_text("time\tzmp:x\tzmp:y\tzmp:z\tbattery\n10.0\t0.01\t0\t0\t48.1\n10.005\t0.02\t0\t0\t48.0\n")
    trial = read_table(f, naming=NAMING)
    assert trial["zmp"].columns == ("x", "y", "z") and trial["zmp"].values[1, 0] == 0.02
    assert trial["battery"].columns == ("value",)
    assert trial["zmp"].t_ns.tolist() == [0, 5_000_000] and trial.meta["time_origin_ns"] == 10 * 10**9


def test_table_errors(tmp_path: Path) -> None:
    """No time column, a missing mapped column, a non-numeric cell and time going back are errors with the line."""
    f = tmp_path / "e.csv"
    f.write_text("a,b\n1,2\n")
    with pytest.raises(
        ParseError,
        match=re.escape(f"no time column (t_ns, time_ns, time, t, time_s, timestamp); the columns are: a, b: {f}"),
    ):
        read_table(f, naming=NAMING)
    f.write_text("t,a\n0,1\n1,x\n")
    with pytest.raises(
        ParseError, match=re.escape(f"column 'a': 'x' is not a number (use --lenient to skip bad rows): {f}:3")
    ):
        read_table(f, naming=NAMING)
    f.write_text("t,a\n0,1\n1,2\n")
    with pytest.raises(
        ParseError, match=re.escape(f"signal 'q' maps column(s) zz that the table does not have; it has: t, a: {f}")
    ):
        read_table(f, naming=NAMING, mapping={"signals": {"q": ["zz"]}})
    f.write_text("t,a\n0,1\n2,1\n1,1\n")
    with pytest.raises(
        ParseError,
        match=re.escape(
            f"time 1000000000 ns is not after the previous row's 2000000000 ns "
            f"(time must increase; use --lenient to skip such rows): {f}:4"
        ),
    ):
        read_table(f, naming=NAMING)
    with pytest.warns(parsers.ParserWarning):
        assert read_table(f, naming=NAMING, lenient=True)["a"].rows == 2


_v = st.floats(allow_nan=False, width=64)


@FILE_PROPERTIES
@given(n=st.integers(1, 8), data=st.data(), start=st.integers(0, 2 * 10**18))
def test_write_read_identity(tmp_path_factory: pytest.TempPathFactory, n: int, data: st.DataObject, start: int) -> None:
    """write -> read is bit-exact, two clocks in one table included."""
    t = data.draw(increasing_ns(n))
    q = data.draw(matrices(n, 2, _v))
    trial = Trial(start_ns=start if start >= 946_684_800 * 10**9 else None)
    trial.add(Signal.canonical("q", t, q, ("J0", "J1")))
    trial.add(Signal.canonical("zmp", t[::2] + 1, q[::2, :1].repeat(3, axis=1), names.XYZ))
    if trial.start_ns is None:
        trial.meta["time_origin_ns"] = 0
    out = tmp_path_factory.mktemp("t") / "rt.csv"
    write_table(trial.shifted(0), out)
    back = read_table(out, naming=NAMING)
    assert back.start_ns == trial.start_ns
    for s in trial:
        assert_bit_exact(back[s.name], s, "columns")
