"""Tests of the unified time-series store (impactlog.store)."""

from __future__ import annotations

import json
import string
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from impactlog import names
from impactlog.errors import StoreError, UnknownSignalError, ValidationError
from impactlog.store import MANIFEST, Signal, Trial, is_trial_dir


def make_signal(name: str = "q", n: int = 5, m: int = 3, dt_ns: int = 5_000_000) -> Signal:
    rng = np.random.default_rng(0)
    return Signal.canonical(
        name, np.arange(n, dtype=np.int64) * dt_ns, rng.normal(size=(n, m)), [f"c{j}" for j in range(m)]
    )


# --- hypothesis strategies -------------------------------------------------------------------------
column_names = st.text(alphabet=string.ascii_letters + string.digits + "_/. -", min_size=1, max_size=12).filter(
    lambda s: s != "t_ns"
)
signal_names = st.text(alphabet=string.ascii_letters + string.digits + "_/.-", min_size=1, max_size=16)
any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)


@st.composite
def signals(draw: st.DrawFn, name: str) -> Signal:
    n = draw(st.integers(0, 40))
    m = draw(st.integers(1, 5))
    steps = draw(hnp.arrays(np.int64, n, elements=st.integers(1, 2**40)))
    t0 = draw(st.integers(-(2**60), 2**60))
    t = t0 + np.cumsum(steps)
    values = draw(hnp.arrays(np.float64, (n, m), elements=any_float))
    cols = draw(st.lists(column_names, min_size=m, max_size=m, unique=True))
    attrs = draw(st.dictionaries(st.text(max_size=5), st.integers() | st.text(max_size=5), max_size=3))
    return Signal(
        name,
        t,
        values,
        tuple(cols),
        unit=draw(st.text(max_size=6)),
        frame=draw(st.text(max_size=6)),
        kind=draw(st.sampled_from([names.KIND_OTHER, names.KIND_WRENCH, names.KIND_POSE])),
        attrs=attrs,
    )


@st.composite
def trials(draw: st.DrawFn) -> Trial:
    sig_names = draw(st.lists(signal_names, min_size=0, max_size=4, unique_by=lambda s: s.lower()))
    sigs = {n: draw(signals(n)) for n in sig_names}
    return Trial(
        signals=sigs,
        role=draw(st.sampled_from(names.ROLES)),
        robot=draw(st.text(max_size=8)),
        sources=draw(st.lists(st.text(max_size=10), max_size=3)),
        start_ns=draw(st.none() | st.integers(0, 2**62)),
        notes=draw(st.lists(st.text(max_size=20), max_size=3)),
        meta=draw(
            st.dictionaries(st.text(max_size=5), st.integers() | st.text(max_size=5) | st.booleans(), max_size=3)
        ),
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(trial=trials())
def test_save_load_round_trip_is_bit_identical(tmp_path: Path, trial: Trial) -> None:
    """Any trial (NaN, inf, subnormals, extreme times, odd names) saved and loaded is bit-identical."""
    out = trial.save(tmp_path / "trial")
    back = Trial.load(out)
    assert back.identical(trial)
    for name, sig in trial.signals.items():
        assert np.array_equal(back[name].values.view(np.uint64), sig.values.view(np.uint64))


def test_negative_zero_and_nan_payloads_survive(tmp_path: Path) -> None:
    """-0.0 and NaN payloads keep their bits (no dictionary encoding merging them)."""
    raw = np.array([0x8000000000000000, 0x7FF8000000000001, 0x7FF0000000000123, 0], dtype=np.uint64)
    sig = Signal("x", np.arange(4), raw.view(np.float64), ("v",))
    Trial({"x": sig}).save(tmp_path / "t")
    assert np.array_equal(Trial.load(tmp_path / "t")["x"].values[:, 0].view(np.uint64), raw)


def test_manifest_is_readable_json_and_parquet_opens_with_pandas(tmp_path: Path) -> None:
    """trial.json lists the signals; each Parquet file opens with plain pandas."""
    trial = Trial({"wrench/rhsensor": make_signal("wrench/rhsensor", m=6)}, robot="tetsu", start_ns=123)
    trial.save(tmp_path / "t")
    manifest = json.loads((tmp_path / "t" / MANIFEST).read_text())
    entry = manifest["signals"][0]
    assert (manifest["robot"], manifest["start_ns"], entry["name"], entry["rows"]) == (
        "tetsu",
        123,
        "wrench/rhsensor",
        5,
    )
    df = pd.read_parquet(tmp_path / "t" / entry["file"])
    assert list(df.columns) == ["t_ns", "c0", "c1", "c2", "c3", "c4", "c5"]
    assert np.array_equal(df.to_numpy()[:, 1:], trial["wrench/rhsensor"].values)


# --- validation ------------------------------------------------------------------------------------
def test_non_monotonic_time_names_first_offender() -> None:
    """Time going backwards names the sample index and both times."""
    with pytest.raises(ValidationError) as exc:
        Signal("q", np.array([0, 10, 20, 15, 30]), np.zeros((5, 1)), ("a",))
    assert str(exc.value) == (
        "signal 'q': non-monotonic time at sample 3: t=15 ns is not after sample 2 "
        "(t=20 ns); time must be strictly increasing"
    )


def test_duplicate_time_names_first_offender() -> None:
    """A repeated time stamp is reported as duplicate at its index."""
    with pytest.raises(ValidationError, match=r"duplicate time at sample 2: t=10 ns is not after sample 1"):
        Signal("q", np.array([0, 10, 10]), np.zeros((3, 1)), ("a",))


def test_row_count_mismatch() -> None:
    """Values with another number of rows than times."""
    with pytest.raises(ValidationError) as exc:
        Signal("dq", np.arange(4), np.zeros((3, 2)), ("a", "b"))
    assert str(exc.value) == "signal 'dq': expected values of shape (4, 2) (one row per time), found (3, 2)"


def test_column_count_mismatch() -> None:
    """More value columns than names."""
    with pytest.raises(ValidationError) as exc:
        Signal("q", np.arange(3), np.zeros((3, 30)), ("a", "b", "c"))
    assert str(exc.value) == "signal 'q': 3 column names for 30 value columns"


def test_duplicate_and_reserved_columns() -> None:
    """Column names are unique and 't_ns' is reserved."""
    with pytest.raises(ValidationError, match="duplicate column names: a"):
        Signal("q", np.arange(2), np.zeros((2, 2)), ("a", "a"))
    with pytest.raises(ValidationError, match="'t_ns' is reserved"):
        Signal("q", np.arange(2), np.zeros((2, 1)), ("t_ns",))


def test_float_time_is_rejected() -> None:
    """Time in float seconds is refused: the store holds int64 ns."""
    with pytest.raises(ValidationError, match="time must be int64 nanoseconds, found dtype float64"):
        Signal("q", np.array([0.0, 0.1]), np.zeros((2, 1)), ("a",))


def test_unknown_signal_lists_known() -> None:
    """Asking for a missing signal lists the ones the trial has."""
    trial = Trial({"q": make_signal("q"), "dq": make_signal("dq")})
    with pytest.raises(UnknownSignalError) as exc:
        trial["qq"]
    assert str(exc.value) == "unknown signal 'qq'; the trial has: dq, q"


def test_unknown_column_and_role() -> None:
    """Unknown column and unknown role give the valid choices."""
    with pytest.raises(UnknownSignalError, match=r"signal 'q' has no column 'zz'; it has: c0, c1, c2"):
        make_signal().column("zz")
    with pytest.raises(ValidationError, match="unknown trial role 'planned'; expected one of: designed, measured"):
        Trial(role="planned")


# --- disk errors -----------------------------------------------------------------------------------
def test_load_names_damaged_file(tmp_path: Path) -> None:
    """A truncated Parquet file is named in the error."""
    Trial({"q": make_signal()}).save(tmp_path / "t")
    f = tmp_path / "t" / "q.parquet"
    f.write_bytes(f.read_bytes()[:40])
    with pytest.raises(StoreError, match=r"damaged or missing signal file .*q\.parquet$"):
        Trial.load(tmp_path / "t")


def test_load_names_damaged_manifest(tmp_path: Path) -> None:
    """A broken manifest is named; a directory without one is not a trial."""
    Trial({"q": make_signal()}).save(tmp_path / "t")
    (tmp_path / "t" / MANIFEST).write_text("{not json")
    with pytest.raises(StoreError, match=r"damaged trial manifest .*trial\.json$"):
        Trial.load(tmp_path / "t")
    with pytest.raises(StoreError, match=r"not a saved trial \(no trial.json\)"):
        Trial.load(tmp_path)


def test_failed_save_leaves_nothing_and_keeps_old(tmp_path: Path) -> None:
    """An error during save leaves the previous trial untouched and no temporary directory."""
    dest = tmp_path / "t"
    Trial({"q": make_signal()}, notes=["first"]).save(dest)
    bad = Trial({"q": make_signal()}, meta={"x": object()})
    with pytest.raises(StoreError, match="not JSON-serialisable"):
        bad.save(dest)
    assert Trial.load(dest).notes == ["first"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]


def test_save_refuses_to_clobber_other_directories(tmp_path: Path) -> None:
    """A non-empty directory that is not a trial is never overwritten."""
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "precious.txt").write_text("x")
    with pytest.raises(StoreError, match="refusing to overwrite"):
        Trial({"q": make_signal()}).save(tmp_path / "data")
    assert (tmp_path / "data" / "precious.txt").exists()
    assert not is_trial_dir(tmp_path / "data")


# --- operations ------------------------------------------------------------------------------------
def test_window_is_half_open() -> None:
    """window(t0, t1) keeps t0 <= t < t1."""
    sig = make_signal(n=10, dt_ns=10)
    w = sig.window(20, 50)
    assert w.t_ns.tolist() == [20, 30, 40]
    assert np.array_equal(w.values, sig.values[2:5])


def test_resample_previous_and_linear() -> None:
    """Zero-order hold and linear interpolation give the textbook values; no extrapolation."""
    sig = Signal("x", np.array([0, 10, 20]), np.array([[0.0], [1.0], [3.0]]), ("v",))
    t = np.array([-5, 0, 5, 10, 15, 20, 25])
    prev = sig.resample(t, method="previous").values[:, 0]
    lin = sig.resample(t, method="linear").values[:, 0]
    assert np.array_equal(prev, [np.nan, 0, 0, 1, 1, 3, 3], equal_nan=True)
    assert np.array_equal(lin, [np.nan, 0, 0.5, 1, 2, 3, np.nan], equal_nan=True)
    with pytest.raises(ValidationError, match="unknown resample method 'cubic'"):
        sig.resample(t, method="cubic")  # type: ignore[arg-type]


def test_resample_linear_is_exact_on_own_clock() -> None:
    """Resampling onto the signal's own clock returns its values bit for bit."""
    sig = make_signal(n=50, m=4)
    assert np.array_equal(sig.resample(sig.t_ns, method="linear").values, sig.values)


def test_join_with_offset_and_shift_keeps_absolute_time() -> None:
    """join shifts and prefixes the other trial; shifted keeps absolute times."""
    measured = Trial({"q": make_signal("q")}, start_ns=1_000)
    designed = Trial({"q": make_signal("q")}, role=names.ROLE_DESIGNED)
    both = measured.join(designed, offset_ns=140, prefix="design/")
    assert list(both.signals) == ["q", "design/q"]
    assert np.array_equal(both["design/q"].t_ns, designed["q"].t_ns + 140)
    assert both.meta["joined"] == [{"prefix": "design/", "offset_ns": 140, "role": "designed"}]
    moved = measured.shifted(500)
    assert moved.start_ns + int(moved["q"].t_ns[0]) == measured.start_ns + int(measured["q"].t_ns[0])


def test_dataframe_round_trip() -> None:
    """to_dataframe / from_dataframe restore signals on different clocks."""
    a = make_signal("q", n=4, dt_ns=10)
    b = make_signal("dq", n=3, dt_ns=15, m=2)
    trial = Trial({"q": a, "dq": b})
    df = trial.to_dataframe()
    assert df.index.tolist() == [0, 10, 15, 20, 30]  # the union of both clocks
    assert df.shape == (5, 5)
    back = Trial.from_dataframe(df)
    for name in ("q", "dq"):
        assert np.array_equal(back[name].t_ns, trial[name].t_ns)
        assert np.array_equal(back[name].values, trial[name].values)


def test_signal_is_immutable_and_contiguous() -> None:
    """Signals are frozen and hold contiguous int64/float64 arrays."""
    sig = Signal("x", np.arange(3, dtype=np.int32), np.ones((2, 3)).T, ("v", "w"))
    assert sig.t_ns.dtype == np.int64 and sig.values.dtype == np.float64
    assert sig.values.flags["F_CONTIGUOUS"]  # kept as given: no copy
    strided = Signal("x", np.arange(3), np.ones((3, 4))[:, ::2], ("v", "w"))
    assert strided.values.flags["C_CONTIGUOUS"]
    with pytest.raises(AttributeError):
        sig.name = "y"  # type: ignore[misc]


def test_saved_directory_has_ordinary_permissions(tmp_path: Path) -> None:
    """The atomic temporary directory does not leave the trial private (mkdtemp's 0700)."""
    import os

    out = Trial({"q": make_signal()}).save(tmp_path / "t")
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask


def test_arrow_column_same_bytes_as_pa_array_and_no_pandas(tmp_path: Path) -> None:
    """store.arrow_column gives pa.array's column (NaN payloads, -0.0, strided input), and saving a trial
    does not import pandas (pa.array on a NumPy array would: ~0.4 CPU-s of a convert -o trial)."""
    import subprocess
    import sys

    import pyarrow as pa

    from impactlog.store import arrow_column

    v = np.array([[1.5, -0.0], [np.nan, 2.0], [np.inf, -np.inf]])
    v[1, 0] = np.frombuffer(np.uint64(0x7FF8000000000123).tobytes(), np.float64)[0]  # a NaN with a payload
    for col in (v[:, 0], v[:, 1], np.arange(5, dtype=np.int64)):  # C order: strided columns
        got, want = arrow_column(col), pa.array(col)
        assert got.type == want.type and got.null_count == want.null_count == 0
        bits = np.asarray(got).view(np.int64).tolist()
        assert bits == np.asarray(want).view(np.int64).tolist() == np.ascontiguousarray(col).view(np.int64).tolist()
    code = (
        "import sys, numpy as np\n"
        "from impactlog.store import Signal, Trial\n"
        "t = Trial()\n"
        "t.add(Signal('x', np.arange(3, dtype=np.int64), np.ones((3, 2)), ('a', 'b')))\n"
        f"t.save({str(tmp_path / 'trial')!r})\n"
        "print('pandas' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    assert Trial.load(tmp_path / "trial")["x"].values.tolist() == [[1.0, 1.0]] * 3


def test_manifest_fields_are_the_ones_written():
    """``Trial.load`` reads back by name exactly the fields ``_manifest_meta`` writes (one list of keys)."""
    from impactlog.store.trial import _MANIFEST_FIELDS

    assert tuple(Trial()._manifest_meta()) == _MANIFEST_FIELDS
