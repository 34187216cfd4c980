"""Logs read in time windows: bounded memory for long logs (``impactlog.stream.windows`` converts them).

``read_windows`` gives a log as a sequence of ``TrialWindow``: each holds the samples of its window
``[lo, hi)`` and a margin on both sides, on the whole log's clock, so that quantities derived near a
window's edges (low-pass filters, differences, trails) equal the whole log's once the margin is longer
than their reach. DataLogger sets are parsed block by block, indexed MCAP bags chunk by chunk
(``parsers._mcap_windows``); any other input is read whole and given as one window.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypedDict, Unpack

import pyarrow as pa
import pyarrow.parquet as pq
from impactlog.parsers import check_clock, detect, read, resolve_robot

from impactlog import names
from impactlog.errors import ParseError, StoreError
from impactlog.store import TIME_COLUMN, Trial, _file_name, arrow_column, save_trial_directory, signal_entry

WINDOW_S = 30.0
"""Default length of one window [s] (a 1 kHz DataLogger set: about 40 MB of numbers)."""
MARGIN_S = 2.0
"""Default margin each side of a window [s]: the ZMP's 15 Hz low-pass settles to 1e-12 within ~0.5 s,
the floor's trails reach back 0.5 s."""
WINDOWED_FROM_BYTES = 64 << 20
"""DataLogger sets from this size (about 40 s of a 1 kHz humanoid) are converted in windows by default."""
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
    """True when ``path`` is read in windows by ``read_windows``: a DataLogger set or an MCAP bag (one
    without a summary, a damaged one read leniently, or one with Foxglove JSON channels then comes as one
    window, read whole)."""
    return _kind(path) in ("datalogger", "ros2-mcap")


def _kind(path: str | os.PathLike[str]) -> str | None:
    try:
        return detect(path).name
    except (ParseError, OSError, ValueError):
        return None


class ReadOptions(TypedDict, total=False):
    """The keywords of ``impactlog.parsers.read`` that :func:`read_windows` and :func:`read_wrench_peaks`
    take and pass on: ``robot`` (default None), ``lenient`` (False), ``mapping`` (None), ``clock`` (None)."""

    robot: Any
    lenient: bool
    mapping: Any
    clock: str | None


def read_windows(
    path: str | os.PathLike[str],
    *,
    window_s: float = WINDOW_S,
    margin_s: float = MARGIN_S,
    ports: Callable[[str], bool] | None = None,
    **options: Unpack[ReadOptions],
) -> Iterator[TrialWindow]:
    """``path`` in windows of ``window_s`` with ``margin_s`` each side (see ``TrialWindow``).

    Args:
        path: any input ``impactlog.parsers.read`` takes; DataLogger sets are read block by block, MCAP
            bags chunk by chunk, the rest whole (one window).
        window_s: window length [s] (> 0).
        margin_s: margin each side [s] (>= 0).
        ports: read the ports (DataLogger) or F/T sensors (MCAP: WrenchStamped channels) whose leaf name
            it accepts (e.g. the F/T sensors); other inputs: ignored.
        options: ``robot``, ``lenient``, ``mapping``, ``clock``, as for ``impactlog.parsers.read``
            (:class:`ReadOptions`).

    Raises:
        ParseError: as ``read``; a window or margin out of range.
    """
    if not (window_s > 0 and margin_s >= 0):
        raise ParseError(f"windows need a length > 0 and a margin >= 0 [s], found {window_s} and {margin_s}")
    robot, lenient = options.get("robot"), options.get("lenient", False)
    mapping, clock = options.get("mapping"), options.get("clock")
    kind = _kind(path)
    if kind is not None:
        check_clock(clock, kind, path)
    window_ns = int(round(window_s * names.NS_PER_S))
    margin_ns = int(round(margin_s * names.NS_PER_S))
    it: Iterator[tuple[int, int, Trial]]
    if kind in ("datalogger", "ros2-mcap"):  # what both windowed readers take
        each: dict[str, Any] = {
            "naming": resolve_robot(robot),
            "window_ns": window_ns,
            "margin_ns": margin_ns,
            "lenient": lenient,
            "ports": ports,
        }
    if kind == "datalogger":
        # one format's windowed reader on demand (datalogger ~0.9 s)
        from impactlog.parsers.datalogger import iter_datalogger

        it = iter_datalogger(path, **each)
    elif kind == "ros2-mcap":
        # one format's windowed reader on demand (the MCAP readers)
        from impactlog.parsers._mcap_windows import iter_mcap

        it = iter_mcap(path, mapping=mapping, clock=clock, **each)
    else:
        yield TrialWindow(ALL[0], ALL[1], read(path, robot=robot, lenient=lenient, mapping=mapping, clock=clock), 0)
        return
    for k, (lo, hi, trial) in enumerate(it):
        yield TrialWindow(lo, hi, trial, k)


def read_wrench_peaks(
    path: str | os.PathLike[str],
    *,
    window_s: float = WINDOW_S,
    ports: Callable[[str], bool],
    **options: Unpack[ReadOptions],
) -> Iterator[TrialWindow]:
    """Windows holding every F/T row that can be the log's largest force or torque: for an MCAP bag whose
    chunk plan found no sensor repeating a time stamp, one window of each sensor's rows of largest force
    and torque (``parsers._mcap_windows.mcap_extremes``: no pass of its own); else ``read_windows`` of the
    ``ports`` without margins. ``ports`` picks the sensors by name (``read_windows``)."""
    if _kind(path) == "ros2-mcap":
        # the MCAP readers on demand (~0.07 CPU-s after this module, load 10), as in read_windows
        from impactlog.parsers._mcap_windows import mcap_extremes

        got = mcap_extremes(
            path,
            naming=resolve_robot(options.get("robot")),
            lenient=options.get("lenient", False),
            mapping=options.get("mapping"),
            clock=options.get("clock"),
        )
        if got is not None:
            sensors = [s for s in got if ports(s.name[len(names.WRENCH_PREFIX) :])]
            yield TrialWindow(ALL[0], ALL[1], got.with_signals(sensors), 0)
            return
    yield from read_windows(path, window_s=window_s, margin_s=0.0, ports=ports, **options)


def set_bytes(path: str | os.PathLike[str]) -> int:
    """Bytes of the DataLogger set or the file ``path``."""
    if _kind(path) != "datalogger":
        return Path(path).stat().st_size
    # one format's module on demand (datalogger ~0.9 s)
    from impactlog.parsers.datalogger import find_set

    return sum(f.stat().st_size for f in find_set(path)[1])


def use_windows(path: str | os.PathLike[str], window_s: float | None) -> bool:
    """Whether ``path`` is converted in windows: a DataLogger set or an MCAP bag, and ``window_s`` > 0 or
    (None) it has at least ``WINDOWED_FROM_BYTES``."""
    if window_s is not None and window_s <= 0:
        return False
    return windowed(path) and (window_s is not None or set_bytes(path) >= WINDOWED_FROM_BYTES)


def save_trial_windows(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    window_s: float | None = None,
    robot: Any = None,
    lenient: bool = False,
    mapping: Any = None,
    clock: str | None = None,
) -> tuple[Path, list[str]]:
    """``path`` read in windows (no margin) and saved as the trial directory ``out`` (``save_windows``:
    the same directory as ``read(path).save(out)``, one window in memory at a time).

    Returns:
        ``out`` and the notes of the read.
    """
    notes: list[str] = []

    def parts() -> Iterator[tuple[int, int, Trial]]:
        for w in read_windows(
            path,
            window_s=window_s or WINDOW_S,
            margin_s=0.0,
            robot=robot,
            lenient=lenient,
            mapping=mapping,
            clock=clock,
        ):
            notes.extend(n for n in w.trial.notes if n not in notes)
            yield w.lo_ns, w.hi_ns, w.trial

    return save_windows(parts(), out), notes


def save_windows(windows: Iterable[tuple[int, int, Trial]], path: str | os.PathLike[str]) -> Path:
    """Write a long trial given as windows ``(lo_ns, hi_ns, trial)`` to directory ``path``, as ``Trial.save``
    would write the whole trial (the same files, signals, metadata), holding one window at a time.

    Each signal's rows ``lo_ns <= t < hi_ns`` of each window are appended to its Parquet file as row groups;
    the metadata is the first window's, with every window's notes (each once) and the last window's
    ``meta`` (its counts cover the whole read, ``impactlog.parsers.windows``). Atomic as ``Trial.save``.

    Raises:
        StoreError: no window, a signal whose columns, unit, frame or kind change between windows, or
            ``path`` exists and is not a saved trial.
    """
    return save_trial_directory(path, lambda tmp: _write_windows(windows, tmp, path))


def _write_windows(
    windows: Iterable[tuple[int, int, Trial]], tmp: Path, dest: str | os.PathLike[str]
) -> tuple[Trial, list[dict[str, Any]]]:
    """Append every window's rows of each signal to its Parquet file in ``tmp`` (one row group a window):
    (the trial whose metadata the manifest takes, the signals' entries)."""
    writers: dict[str, tuple[pq.ParquetWriter, dict[str, Any]]] = {}
    used: set[str] = set()
    first: Trial | None = None
    notes: list[str] = []
    meta: dict[str, Any] = {}
    try:
        for lo, hi, trial in windows:
            if first is None:
                first = trial
            notes.extend(n for n in trial.notes if n not in notes)
            meta = dict(trial.meta)
            for sig in trial:
                part = sig.window(lo, hi)
                got = writers.get(sig.name)
                if got is None:
                    fname = _file_name(sig.name, used)
                    schema = pa.schema([(TIME_COLUMN, pa.int64()), *[(c, pa.float64()) for c in sig.columns]])
                    w = pq.ParquetWriter(
                        tmp / fname,
                        schema,
                        use_dictionary=False,
                        compression="snappy",
                        write_statistics=False,
                        write_page_checksum=True,
                    )
                    got = writers[sig.name] = (w, signal_entry(sig, fname, 0))
                w, entry = got
                if (entry["columns"], entry["unit"], entry["frame"], entry["kind"]) != (
                    list(sig.columns),
                    sig.unit,
                    sig.frame,
                    sig.kind,
                ):
                    raise StoreError(
                        f"signal '{sig.name}' changes between windows: columns/unit/frame/kind "
                        f"{entry['columns']}/{entry['unit']}/{entry['frame']}/{entry['kind']}, then "
                        f"{list(sig.columns)}/{sig.unit}/{sig.frame}/{sig.kind}"
                    )
                if part.rows:
                    arrays = [arrow_column(part.t_ns)]  # not pa.array: it imports pandas
                    arrays += [arrow_column(part.values[:, j]) for j in range(part.values.shape[1])]
                    w.write_table(pa.Table.from_arrays(arrays, schema=w.schema))
                    entry["rows"] += part.rows
        if first is None:
            raise StoreError(f"nothing to save to '{dest}': no window")
    finally:
        for w, _ in writers.values():
            with contextlib.suppress(Exception):
                w.close()
    return replace(first, signals={}, notes=notes, meta=meta), [e for _, e in writers.values()]
