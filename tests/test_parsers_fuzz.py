"""Damage fuzzing of every reader (issue 16): random truncations, byte flips and insertions on a valid
file give a clear ParseError or (strict and lenient) rows of the intact file, never another exception
(the oracle is in ``fuzz_cases``; ``benchmarks/fuzz_readers.py`` runs thousands of cases)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import FILE_PROPERTIES

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzz_cases  # noqa: E402

_KINDS = st.sampled_from(["truncate", "flip", "insert"])
_PAYLOAD = st.one_of(
    st.binary(min_size=1, max_size=8),
    st.sampled_from([b"\n", b" ", b"-", b"1", b"e9", b"\x00", b",", b"%", b"9999999", b"\xef\xbb\xbf"]),
)


@pytest.mark.parametrize("reader", sorted(fuzz_cases.READERS))
@FILE_PROPERTIES
@given(kind=_KINDS, at=st.integers(0, 1 << 20), payload=_PAYLOAD, lenient=st.booleans())
def test_damaged_file_is_an_error_or_intact_rows(
    tmp_path_factory: pytest.TempPathFactory, reader: str, kind: str, at: int, payload: bytes, lenient: bool
) -> None:
    """A damaged file: a ParseError naming the file, or a trial whose rows are rows of the intact file."""
    tmp = tmp_path_factory.mktemp(reader)
    assert fuzz_cases.check(reader, tmp, kind, at, payload, lenient) in (
        "clear error",
        "exact",
        "mutated line read as written",
    )
