"""One clock per MCAP trial (issue 15 item 4).

An MCAP message carries two times: the **log time** the recorder stamped when it wrote the message
(one clock for the whole file, the recorder's) and, for most ROS 2 types, a **header stamp** the
publisher set (``header.stamp``; ``transforms[0].header.stamp`` of a TFMessage; ``timestamp`` of a
Foxglove JSON message). Header stamps are the better times (when the data was measured, not when it
reached the disk) but each publisher stamps on its own clock: a robot's TF on the robot's clock and an
IMU on the recorder's give a trial that spans days when they are mixed.

The rule (``choose_clock``):

* ``auto`` (the default): header stamps when **every** channel read has them, none of them zero, and
  all on one clock (the channels' median offsets header - log time agree within ``SAME_CLOCK_NS``,
  1 s); otherwise the log time of every channel. Either way the choice and its reason are a note.
* ``header``: header stamps; refused (``ParseError``) when a channel has none or zero ones, or when two
  channels' clocks are more than 1 s apart, naming both channels' spans.
* ``log``: the log time of every channel.

A channel is never read on one clock and another on the other: the trial has one clock.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from impactlog.parsers._common import NS_PER_S
from impactlog.parsers._mcap_messages import TF_MESSAGE, _Channel, _short

from impactlog.errors import ParseError

CLOCKS = ("auto", "header", "log")
#: two channels whose header stamps are offset from the log time by more than this are on two clocks
SAME_CLOCK_NS = NS_PER_S


@dataclass(frozen=True)
class ChannelTimes:
    """The two times of one channel's messages (aligned: message i has ``header[i]`` and ``log[i]``)."""

    topic: str
    log: np.ndarray
    header: np.ndarray | None  # None: the messages have no header stamp


def channel_times(ch: _Channel) -> ChannelTimes:
    """Log times and header stamps of every message of ``ch`` (any group, CDR or JSON)."""
    logs: list[np.ndarray] = []
    heads: list[np.ndarray] = []
    has_header = True
    tf = _short(ch.type) == _short(TF_MESSAGE)
    for g in ch.groups:
        if not g.log_t:
            continue
        log_t = np.concatenate(g.log_t).astype(np.int64)
        prefix = "transforms.0.header.stamp." if tf else "header.stamp."
        if tf and g.counts.get("transforms", 0) == 0:
            continue  # an empty TFMessage carries no transform, so no time is read from it
        if f"{prefix}sec" not in g.cols:
            has_header = False
        else:
            heads.append(g.time_ns(prefix))
        logs.append(log_t)
    for log_t, m in ch.json_rows:
        stamp = _json_stamp(m)
        logs.append(np.array([log_t], dtype=np.int64))
        if stamp is None:
            has_header = False
        else:
            heads.append(np.array([stamp], dtype=np.int64))
    log = np.concatenate(logs) if logs else np.zeros(0, dtype=np.int64)
    header = np.concatenate(heads) if has_header and heads else None
    return ChannelTimes(ch.topic, log, header)


def _json_stamp(m: object) -> int | None:
    """The ``timestamp`` of a Foxglove message (of its first transform for FrameTransforms)."""
    try:
        if isinstance(m, Mapping) and isinstance(m.get("transforms"), list) and m["transforms"]:
            m = m["transforms"][0]
        st = m.get("timestamp") if isinstance(m, Mapping) else None
        return int(st["sec"]) * NS_PER_S + int(st["nsec"]) if st else None
    except (KeyError, TypeError, ValueError):
        return None  # the handler reports the message as undecodable


@dataclass
class ClockStats:
    """What the clock rule reads of one channel's times, gathered part by part (``add``): the same
    decision whether the channel's messages come at once or chunk by chunk (``_mcap_windows``)."""

    topic: str
    n: int = 0
    stamped: bool = True  # every message read has a header stamp
    zeros: int = 0  # header stamps equal to 0
    offsets: list[np.ndarray] = field(default_factory=list)  # header stamp - log time per message
    log_span: tuple[int, int] | None = None
    header_span: tuple[int, int] | None = None

    def add(self, c: ChannelTimes) -> None:
        """The times of more of the channel's messages."""
        if not c.log.size:
            return
        self.n += int(c.log.size)
        self.log_span = _joined(self.log_span, c.log)
        if c.header is None:
            self.stamped = False
        if not self.stamped:
            self.offsets = []
            return
        assert c.header is not None
        self.zeros += int(np.count_nonzero(c.header == 0))
        self.offsets.append(c.header - c.log)
        self.header_span = _joined(self.header_span, c.header)

    def offset_ns(self) -> int:
        """Median of header stamp - log time [ns]."""
        return int(np.median(self.offsets[0] if len(self.offsets) == 1 else np.concatenate(self.offsets)))


def _joined(span: tuple[int, int] | None, t: np.ndarray) -> tuple[int, int]:
    lo, hi = int(t.min()), int(t.max())
    return (lo, hi) if span is None else (min(span[0], lo), max(span[1], hi))


def _span(span: tuple[int, int] | None) -> str:
    assert span is not None
    return f"{span[0] / NS_PER_S:.3f}..{span[1] / NS_PER_S:.3f} s"


def _unstamped(c: ClockStats) -> str | None:
    """Why ``c``'s header stamps cannot be used (None: they can)."""
    if not c.stamped:
        return f"{c.topic} has no header stamps"
    if c.zeros:
        return f"{c.topic} has zero header stamps on {c.zeros} of {c.n} messages"
    return None


def channel_stats(ch: _Channel) -> ClockStats:
    """The clock statistics of every message of ``ch``."""
    stats = ClockStats(ch.topic)
    stats.add(channel_times(ch))
    return stats


def choose_clock(channels: Mapping[int, _Channel], clock: str, source: str) -> tuple[str, str]:
    """The clock of the trial read from ``channels``: (``"header"`` or ``"log"``, the note saying why).

    Raises:
        ParseError: ``clock`` unknown; ``clock="header"`` and a channel without usable stamps, or two
            channels on clocks more than 1 s apart (both spans named).
    """
    if clock not in CLOCKS:
        raise ParseError(f"unknown clock '{clock}' (expected one of {', '.join(CLOCKS)}): {source}")
    return choose_clock_of([channel_stats(ch) for ch in channels.values()], clock, source)


def choose_clock_of(stats: list[ClockStats], clock: str, source: str) -> tuple[str, str]:
    """``choose_clock`` from each channel's ``ClockStats``."""
    if clock not in CLOCKS:
        raise ParseError(f"unknown clock '{clock}' (expected one of {', '.join(CLOCKS)}): {source}")
    times = [c for c in stats if c.n]
    if clock == "log":
        return "log", "clock: log time (--clock log), the recorder's clock for every channel"
    if not times:
        return "header", "clock: header stamps (no message read)"
    why = [w for w in map(_unstamped, times) if w]
    if why:
        if clock == "header":
            raise ParseError(f"--clock header: {'; '.join(why)} (use --clock log): {source}")
        return "log", f"clock: log time for every channel, as {'; '.join(why)}"
    offs = [(c.offset_ns(), c) for c in times]
    lo, hi = min(offs, key=lambda x: x[0]), max(offs, key=lambda x: x[0])
    if hi[0] - lo[0] > SAME_CLOCK_NS:
        a, b = lo[1], hi[1]
        apart = (hi[0] - lo[0]) / NS_PER_S
        spans = (
            f"{a.topic} header stamps span {_span(a.header_span)} (log time {_span(a.log_span)}), "
            f"{b.topic} header stamps span {_span(b.header_span)} (log time {_span(b.log_span)}): "
            f"their clocks are {apart:.3f} s apart"
        )
        if clock == "header":
            raise ParseError(
                f"--clock header: the channels' header stamps are on different clocks: {spans}; "
                f"use --clock log to read every channel on the recorder's log time: {source}"
            )
        return "log", f"clock: log time for every channel, as the header stamps are on different clocks: {spans}"
    how = "--clock header" if clock == "header" else "every channel has them, on one clock"
    return "header", f"clock: header stamps ({how})"
