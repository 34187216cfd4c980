"""Tests of the ``%.6f`` row printer (impactlog.parsers._printf and its compiled kernel) against Python's ``%``."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from impactlog.parsers._printf import BLOCK_ROWS, format_rows, percent_lines, write_rows
from impactlog.parsers._printf_kernel import FAST_LIMIT


def _edge_values() -> np.ndarray:
    """Values where a shortcut would print a different digit: ties, carries, limits, signs, specials."""
    k = np.arange(-3000, 3000, dtype=np.float64)
    ties = np.concatenate([k / 2.0**j for j in (7, 8, 9, 10, 13, 20)])  # x.5e-6 exactly: k / 2^7 = ...0.0078125
    near = [
        0.0000005,
        0.0000015,
        0.0000025,
        2.5e-6,
        9.9999995,
        99.9999995,
        999999.9999995,
        0.9999995,
        1.0000005,
        4503599627.370495,
        123456.1234565,
    ]
    around = [np.nextafter(v, d) for v in near for d in (-np.inf, np.inf)]
    limits = [np.nextafter(FAST_LIMIT, 0.0), FAST_LIMIT, np.nextafter(FAST_LIMIT, np.inf), 4e9, 1e10, 1e300]
    tiny = [5e-324, 2.2250738585072014e-308, 1e-300, 1e-7, 4.9999999999999996e-7, 5.000000000000001e-7]
    special = [0.0, np.nan, np.inf, np.finfo(np.float64).max, 2.0**53, 2.0**63, 1e22]
    base = np.array([*near, *around, *limits, *tiny, *special])
    return np.concatenate([ties, base, -base])


def test_edge_values_print_as_python_does() -> None:
    """Ties to even, carries into the integer part, the fast-path limit, -0.0, nan, inf: same bytes as %."""
    v = _edge_values()
    v = np.resize(v, (v.size // 7 + 1) * 7).reshape(-1, 7)
    t = np.abs(v[:, 0])
    assert format_rows(t, v, compiled=True) == percent_lines(t, v)
    got = format_rows(np.array([0.0]), np.array([[0.0078125, -0.0, -1e-9, 0.0000025, np.nan, -np.inf]]), compiled=True)
    assert got == b"0.000000 0.007812 -0.000000 -0.000000 0.000003 nan -inf \n"


@settings(max_examples=300, deadline=None)
@given(v=hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=9), elements=st.floats(width=64)))
def test_any_float64_prints_as_python_does(v: np.ndarray) -> None:
    """Every float64 hypothesis draws (all magnitudes, subnormals, nan, inf) prints byte for byte as % does."""
    t = np.arange(v.shape[0], dtype=np.float64) * 1e-3 + 1.4e9
    assert format_rows(t, v, compiled=True) == percent_lines(t, v)


@settings(max_examples=200, deadline=None)
@given(
    v=hnp.arrays(
        np.float64,
        (4, 5),
        elements=st.one_of(
            st.floats(-1e3, 1e3),
            st.integers(-(10**9), 10**9).map(lambda k: k / 2**7),  # exact decimal ties
            st.integers(-(10**12), 10**12).map(lambda k: (k + 0.5) / 1e6),  # near the rounding boundary
        ),
    )
)
def test_robot_magnitudes_and_ties(v: np.ndarray) -> None:
    """Values of a log's size and values at or next to a 6-decimal rounding boundary print as % does."""
    t = np.zeros(v.shape[0])
    assert format_rows(t, v, compiled=True) == percent_lines(t, v)


def test_blocks_and_fallback_rows_keep_the_order() -> None:
    """Several blocks in threads, with nan/huge rows in the middle printed by %, come out in row order."""
    rng = np.random.default_rng(3)
    n = 2 * BLOCK_ROWS + 17
    v = rng.standard_normal((n, 4)) * [1, 1e3, 1e-6, 1e5]
    v[5, 1] = np.nan
    v[BLOCK_ROWS, 0] = 1e20
    v[BLOCK_ROWS + 1, 3] = -np.inf
    v[-1, 2] = -0.0
    t = 1.4e9 + np.arange(n) * 1e-3
    f = io.BytesIO()
    write_rows(f, t, v, compiled=True)
    assert f.getvalue() == percent_lines(t, v)
    assert f.getvalue().count(b"\n") == n


def test_other_formats_use_python() -> None:
    """log_precision's ``%.{p}e`` values are printed with Python's %, the time still ``%.6f``."""
    f = io.BytesIO()
    write_rows(f, np.array([1.5]), np.array([[305.1234567, -2.0]]), fmt="%.4e ", compiled=True)
    assert f.getvalue() == b"1.500000 3.0512e+02 -2.0000e+00 \n"
