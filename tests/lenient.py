"""The readers' damaged-input check, shared by their tests: refused strictly, read leniently with a warning."""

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
