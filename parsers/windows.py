"""Logs read in time windows: bounded memory for long logs (``impactlog.stream.windows`` converts them).

``read_windows`` gives a log as a sequence of ``TrialWindow``: each holds the samples of its window
``[lo, hi)`` and a margin on both sides, on the whole log's clock, so that quantities derived near a
window's edges (low-pass filters, differences, trails) equal the whole log's once the margin is longer
than their reach. DataLogger sets are parsed block by block; any other input is read whole and given as
one window.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from impactlog.parsers import detect, read, resolve_robot

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Trial

WINDOW_S = 30.0
"""Default length of one window [s] (a 1 kHz DataLogger set: about 40 MB of numbers)."""
MARGIN_S = 2.0
"""Default margin each side of a window [s]: the ZMP's 15 Hz low-pass settles to 1e-12 within ~0.5 s,
the floor's trails reach back 0.5 s."""
ALL = (-(2**62), 2**62)
"""The window of an input read whole."""


@dataclass(frozen=True)
class TrialWindow:
    """One window of a log: ``trial`` holds its samples at ``lo_ns - margin <= t < hi_ns + margin``.

    Args:
        lo_ns: start of the window on the log's clock [ns] (its rows are ``lo_ns <= t < hi_ns``).
        hi_ns: end of the window (the last window's is past every sample).
        trial: the samples, with the whole log's metadata (sources, start, notes of this window).
        index: 0 for the first window.
    """

    lo_ns: int
    hi_ns: int
    trial: Trial
    index: int


def windowed(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is read block by block by ``read_windows`` (a DataLogger set)."""
    try:
        return detect(path).name == "datalogger"
    except (ParseError, OSError, ValueError):
        return False


def read_windows(
    path: str | os.PathLike[str],
    *,
    window_s: float = WINDOW_S,
    margin_s: float = MARGIN_S,
    robot: Any = None,
    lenient: bool = False,
    mapping: Any = None,
    ports: Callable[[str], bool] | None = None,
) -> Iterator[TrialWindow]:
    """``path`` in windows of ``window_s`` with ``margin_s`` each side (see ``TrialWindow``).

    Args:
        path: any input ``impactlog.parsers.read`` takes; DataLogger sets are read block by block, the
            rest whole (one window).
        window_s: window length [s] (> 0).
        margin_s: margin each side [s] (>= 0).
        robot, lenient, mapping: as for ``impactlog.parsers.read``.
        ports: DataLogger only: read the ports whose leaf name it accepts (e.g. the F/T sensors).

    Raises:
        ParseError: as ``read``; a window or margin out of range.
    """
    if not (window_s > 0 and margin_s >= 0):
        raise ParseError(f"windows need a length > 0 and a margin >= 0 [s], found {window_s} and {margin_s}")
    if windowed(path):
        from impactlog.parsers.datalogger import iter_datalogger

        it = iter_datalogger(
            path,
            naming=resolve_robot(robot),
            window_ns=int(round(window_s * names.NS_PER_S)),
            margin_ns=int(round(margin_s * names.NS_PER_S)),
            lenient=lenient,
            ports=ports,
        )
        for k, (lo, hi, trial) in enumerate(it):
            yield TrialWindow(lo, hi, trial, k)
        return
    yield TrialWindow(ALL[0], ALL[1], read(path, robot=robot, lenient=lenient, mapping=mapping), 0)
