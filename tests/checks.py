"""Checks shared by the tests: a damaged input refused strictly and read leniently, an error's message."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from impactlog import parsers
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial


def refused_then_lenient(
    read: Callable[..., Trial], path: str | Path, match: str, *, warns: str | None = None, **kw: Any
) -> Trial:
    """``read(path, **kw)`` raises a ParseError whose message matches ``match`` (a regex: ``re.escape``
    an exact message); ``read(path, lenient=True, **kw)`` warns a ParserWarning (matching ``warns`` if
    given) and its trial is returned for the test's assertions."""
    with pytest.raises(ParseError, match=match):
        read(path, **kw)
    with pytest.warns(parsers.ParserWarning, match=warns):
        return read(path, lenient=True, **kw)


def message_of(kind: type[Exception], call: Callable[..., object], *args: Any, **kw: Any) -> str:
    """The message of the ``kind`` error that ``call(*args, **kw)`` raises (the test fails if it raises none),
    for an exact comparison."""
    with pytest.raises(kind) as e:
        call(*args, **kw)
    return str(e.value)


def assert_bit_exact(got: Signal, want: Signal, *same: str) -> None:
    """``got`` has ``want``'s times and its values bit for bit (the float64 bit patterns), and the same
    attributes ``same`` (``"columns"``, ``"frame"``...): what a write -> read identity asserts per signal."""
    assert np.array_equal(got.t_ns, want.t_ns), want.name
    assert got.values.view(np.uint64).tolist() == want.values.view(np.uint64).tolist(), want.name
    for attr in same:
        assert getattr(got, attr) == getattr(want, attr), (want.name, attr)


def write_then_read(
    write: Callable[[Trial, Path], object], read: Callable[..., Trial], trial: Trial, path: Path, **read_kw: Any
) -> Trial:
    """``trial`` written to ``path`` by ``write`` and read back by ``read(path, **read_kw)``, any warning an
    error (a file the writer made reads without one)."""
    write(trial, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read(path, **read_kw)
