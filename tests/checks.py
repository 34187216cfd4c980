"""Checks shared by the tests: a damaged input refused strictly and read leniently, an error's message."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from impactlog import parsers
from impactlog.errors import ParseError
from impactlog.store import Trial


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
