"""An indexed MCAP read in time windows (issue 22): memory bounded by a window, not by the bag.

``iter_mcap`` gives what ``read_mcap`` gives, window by window (``parsers.windows.TrialWindow``): each
window holds the samples at ``lo - margin <= t < hi + margin`` on the whole read's clock, equal to the
whole read's rows there. Two passes over the chunks the summary's chunk indexes list:

1. **the plan** (``_plan``), chunk by chunk, one chunk in memory at a time: every chunk decompressed, its
   CRC and message indexes checked as the whole read checks them, and of each message only its times
   (log time and header stamps, through the same byte layouts as the whole read: ``_Channel.times_only``).
   From them the clock (``_mcap_clock.choose_clock_of``: the same rule on the same times as the whole
   read), each chunk's time range on that clock, the layouts of every channel in the order the whole
   read finds them (kept, so that a message falls into the same group in every window), the messages
   decoded one by one or not at all, and the whole read's signals with one row each (``skeleton``: their
   names, order, columns, frames and topics).
2. **the windows**: for each window, only the chunks whose time range meets it are decoded, assembled
   as the whole read assembles (``_assemble``), cut to the window and shifted by the first sample's time
   (the first window with a sample); a signal whose columns in a window are fewer than the whole read's
   (a JointState topic silent there) is widened with NaN as the whole read's rows are. Messages that
   repeat a time stamp are counted by the window their time falls in; the counts are said by the last
   window, in the whole read's words.

A bag without a summary or chunk indexes, a bag whose framing is damaged when read ``lenient``, or Foxglove
JSON channels (one time per message, transforms with times of their own) are read whole (one window).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from impactlog.parsers._common import JointNaming
from impactlog.parsers._mcap_clock import ClockStats, channel_times, choose_clock_of
from impactlog.parsers._mcap_indexed import (
    _index_plan,
    _prefetched,
    _take,
    check_counts,
    chunks_to_read,
    summary_channels,
)
from impactlog.parsers._mcap_messages import (
    WRENCH_STAMPED,
    TopicMapping,
    _assemble,
    _Channel,
    _Group,
    _Rows,
    _short,
    _wrench,
    load_mapping,
    repeated_note,
)
from impactlog.parsers._mcap_read import check_magic, read_summary
from impactlog.parsers._mcap_records import McapDamage, _Reader
from impactlog.parsers.ros2_mcap import (
    check_file,
    clock_note,
    content_notes,
    damage_error,
    decode_notes,
    read_mcap,
    set_origin,
)
from mcap.records import ChunkIndex

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial

ALL = (-(2**62), 2**62)


@dataclass
class _Plan:
    """What the first pass learnt of a bag (see the module)."""

    topics: TopicMapping  # with the chosen clock
    channels: dict[int, _Channel]  # every wanted channel, its layouts found, no message
    chunks: list[tuple[ChunkIndex, list[int]]]  # the chunks holding wanted channels, in file order
    lo: np.ndarray  # (chunks,) int64: each chunk's earliest time on the chosen clock [ns]
    hi: np.ndarray  # its latest
    skeleton: dict[str, Signal]  # the whole read's signals, one row each, in its order
    head: Trial  # the whole read's trial without its signals: notes and meta of the bag
    tail: list[str]  # the notes the whole read gives after those on repeated time stamps
    extremes: Trial | None  # per F/T sensor its rows of largest force and torque (None: a stamp repeats)


_CACHE: dict[tuple[object, ...], _Plan | None] = {}


def _key(path: Path, topics: TopicMapping, lenient: bool) -> tuple[object, ...]:
    st = path.stat()
    return (str(path.resolve()), st.st_size, st.st_mtime_ns, repr(topics), lenient)


def plan_of(path: Path, topics: TopicMapping, naming: JointNaming, lenient: bool) -> _Plan | None:
    """The plan of ``path`` (None: read it whole), kept for the next call on the same unchanged file (a
    conversion reads the bag's wrenches first, then everything)."""
    key = (*_key(path, topics, lenient), naming.robot, tuple(naming.names or ()))
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = _plan(path, topics, naming, lenient)
    return _CACHE[key]


def _plan(path: Path, topics: TopicMapping, naming: JointNaming, lenient: bool) -> _Plan | None:
    """The first pass (see the module); None for a bag read whole.

    Raises:
        McapDamage: damage in the framing, the summary, a chunk or an index (the whole read's checks).
        ParseError: a message that does not decode (not lenient); the clock refused (``--clock header``).
    """
    with open(path, "rb") as f:
        r = _Reader(f, str(path), topics, False)
        check_magic(r)
        s = read_summary(r)
        if s is None or not s.chunk_indexes:
            return None
        chans = summary_channels(r, s)
        if any(ch.encoding != "cdr" for ch in chans.values()):
            return None
        stats = {cid: ClockStats(ch.topic) for cid, ch in chans.items()}
        totals = dict.fromkeys(chans, 0)
        ones: dict[int, dict[tuple[object, ...], _Group]] = {cid: {} for cid in chans}
        for ch in chans.values():
            ch.times_only, ch.lenient = True, lenient
        wrench = [cid for cid, ch in chans.items() if _short(ch.type) == _short(WRENCH_STAMPED)]
        peaks = _Extremes(naming, topics)
        for cid in wrench:
            chans[cid].times_only = False  # their values too: the largest force and torque (``_Extremes``)
        todo = chunks_to_read(s, chans)
        spans = np.zeros((len(todo), 4), dtype=np.int64)  # log lo, hi, header lo, hi
        spans[:, [0, 2]], spans[:, [1, 3]] = ALL[1], ALL[0]
        for k, ((ci, ids), loaded) in enumerate(zip(todo, _prefetched(r, [ci for ci, _ in todo]), strict=True)):
            if isinstance(loaded, McapDamage):
                raise loaded
            rec, mi = loaded
            buf = np.frombuffer(rec, dtype=np.uint8)
            for cid, start, data_len, log_t in _index_plan(r, ci, buf, mi, ids):
                _take(chans[cid], buf, start, data_len, log_t)
            for cid in ids:
                ch = chans[cid]
                stats[cid].add(channel_times(ch))
                totals[cid] += ch.count
                for g in ch.groups:
                    if not g.log_t:
                        continue
                    log_t = np.concatenate(g.log_t)
                    spans[k, 0] = min(spans[k, 0], int(log_t.min()))
                    spans[k, 1] = max(spans[k, 1], int(log_t.max()))
                    for p in g.cols:
                        if p.endswith("header.stamp.sec"):
                            t = g.time_ns(p[: -len("sec")])
                            spans[k, 2] = min(spans[k, 2], int(t.min()))
                            spans[k, 3] = max(spans[k, 3], int(t.max()))
                    if g.one:
                        ones[cid].setdefault(_shape(g), g)
                if cid in wrench:
                    peaks.add(ch)
                ch.clear()
        check_counts(r, s, {cid: (chans[cid].topic, n) for cid, n in totals.items()})
        unknown = r.out.unknown
    head = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)])
    head.meta["format"] = "ros2-mcap"
    content_notes(head, {ch.topic for ch in chans.values()}, unknown, topics, path)
    chosen, why = choose_clock_of(list(stats.values()), topics.clock, str(path))
    clock_note(head, chosen, why, topics)
    topics = replace(topics, clock=chosen)
    tail = Trial()
    decode_notes(tail, chans.values())
    head.meta.update(tail.meta)
    for ch in chans.values():
        ch.times_only = False
    lo, hi = (spans[:, 0], spans[:, 1]) if chosen == "log" else (spans[:, 2], spans[:, 3])
    skeleton = _skeleton(chans, ones, naming, topics)
    return _Plan(topics, chans, todo, lo.copy(), hi.copy(), skeleton, head, tail.notes, peaks.trial(chosen))


class _Extremes:
    """The F/T sensors' rows of largest force and torque norm, chunk by chunk, and every row's time on both
    clocks: the peaks (``impactlog.stream.wrenches.wrench_peaks``) of the whole read when no time stamp of
    a sensor repeats (the whole read drops a repeat, which might hold the peak)."""

    def __init__(self, naming: JointNaming, topics: TopicMapping) -> None:
        self.naming = naming
        self.topics = {c: replace(topics, clock=c) for c in ("log", "header")}
        self.rows: dict[str, list[np.ndarray]] = {}
        self.times: dict[tuple[str, str], list[np.ndarray]] = {}

    def add(self, ch: _Channel) -> None:
        """The messages ``ch`` holds now (one chunk's)."""
        view = copy.copy(ch)
        view.groups = [g for g in ch.groups if g.log_t]
        for clock, topics in self.topics.items():
            out: dict[str, _Rows] = {}
            _wrench(view, out, self.naming, topics)
            for name, rows in out.items():
                self.times.setdefault((name, clock), []).append(np.concatenate(rows.t))
                if clock != "log":
                    continue
                v = np.concatenate([np.asarray(x, dtype=np.float64) for x in rows.v])
                keep = self.rows.setdefault(name, [])
                for part in (v[:, :3], v[:, 3:]):
                    with np.errstate(invalid="ignore"):
                        norm = np.linalg.norm(part, axis=1)
                    if v.shape[0] and not np.isnan(norm).all():
                        keep.append(v[int(np.nanargmax(norm))])

    def trial(self, clock: str) -> Trial | None:
        """Per sensor its candidate rows (a trial whose peaks are the whole read's), or None when a sensor's
        time stamp repeats on ``clock``."""
        out = Trial()
        for name, parts in self.rows.items():
            t = np.sort(np.concatenate(self.times[(name, clock)]))
            if t.size > 1 and not np.all(np.diff(t) > 0):
                return None
            v = np.array(parts, dtype=np.float64).reshape(-1, 6)
            out.add(Signal.canonical(name, np.arange(v.shape[0], dtype=np.int64), v, names.WRENCH_COLUMNS))
        return out


def _shape(g: _Group) -> tuple[object, ...]:
    """What makes one message's group shape the whole read's columns (its strings, counts, widths)."""
    return (
        tuple(sorted(g.strings.items())),
        tuple(sorted(g.counts.items())),
        tuple(sorted((p, v[0].shape[1] if v[0].ndim == 2 else 1) for p, v in g.cols.items())),
    )


def _skeleton(
    chans: dict[int, _Channel],
    ones: dict[int, dict[tuple[object, ...], _Group]],
    naming: JointNaming,
    topics: TopicMapping,
) -> dict[str, Signal]:
    """The whole read's signals (names, order, columns, frames, topics), from every group the first pass
    found given one row of zeros."""
    fake: dict[int, _Channel] = {}
    for cid, ch in chans.items():
        f = copy.copy(ch)
        lays = {id(g): lay for cands in ch.layouts.values() for lay, g in cands}
        groups: list[_Group] = []
        for g in [*ch.groups, *ones[cid].values()]:
            cols: dict[str, list[np.ndarray]]
            if id(g) in lays:
                cols = {p: [np.zeros((1, n))] for p, (_, _, n) in lays[id(g)].numeric.items()}
            else:
                cols = {p: [np.zeros((1, v[0].shape[1] if v[0].ndim == 2 else 1))] for p, v in g.cols.items()}
            t = np.array([len(groups)], dtype=np.int64)  # apart: no row merged or dropped (nor pandas imported)
            groups.append(_Group(g.strings, g.counts, [t], cols))
        f.groups, f.json_rows = groups, []
        fake[cid] = f
    return {s.name: s for s in _assemble(fake, naming, topics, [], drops={})}


def _fresh(ch: _Channel) -> _Channel:
    """A copy of ``ch`` for one read: the same layouts (in order), groups of its own, no message."""
    out = copy.copy(ch)
    new = {id(g): _Group(g.strings, g.counts) for g in ch.groups}
    out.layouts = {n: [(lay, new[id(g)]) for lay, g in cands] for n, cands in ch.layouts.items()}
    out.groups = [new[id(g)] for g in ch.groups]
    out.undecodable, out.json_rows, out.count = [], [], 0
    return out


def _mapping_and_plan(
    path: Path, naming: JointNaming, lenient: bool, mapping: object, clock: str | None
) -> tuple[TopicMapping, _Plan | None]:
    """The topic mapping (``clock`` put in) and the bag's plan; None when the bag is read whole (see the
    module), or when its framing is damaged and ``lenient`` (the whole read recovers what is intact).

    Raises:
        ParseError: as ``read_mcap``; damaged framing (not lenient); the file unreadable.
    """
    topics = load_mapping(mapping)  # type: ignore[arg-type]
    if clock is not None:
        topics = replace(topics, clock=clock)
    check_file(path)
    try:
        return topics, plan_of(path, topics, naming, lenient)
    except McapDamage as d:
        if not lenient:
            raise damage_error(d, path, lenient) from None
        return topics, None
    except OSError as exc:
        raise ParseError(f"cannot read the MCAP ({exc.strerror}): {path}") from None


def iter_mcap(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    window_ns: int,
    margin_ns: int,
    lenient: bool = False,
    mapping: object = None,
    clock: str | None = None,
    ports: Callable[[str], bool] | None = None,
) -> Iterator[tuple[int, int, Trial]]:
    """``read_mcap(path, ...)`` in windows: ``(lo, hi, trial)`` per window of ``window_ns`` (see the module).

    ``trial`` holds the whole read's samples at ``lo - margin_ns <= t < hi + margin_ns`` (t on the whole
    read's clock: t = 0 at its first sample); the last window's ``hi`` is past every sample. ``ports``:
    only the WrenchStamped channels, and of their signals those whose sensor name it accepts. A bag the
    module's rules read whole is one window ``(-2**62, 2**62, read_mcap(...))``.

    Raises:
        ParseError: as ``read_mcap``.
    """
    path = Path(path)
    topics, plan = _mapping_and_plan(path, naming, lenient, mapping, clock)
    if plan is None:
        yield ALL[0], ALL[1], read_mcap(path, naming=naming, lenient=lenient, mapping=topics)
        return
    yield from _windows(path, plan, naming, int(window_ns), int(margin_ns), lenient, ports)


def mcap_extremes(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: object = None,
    clock: str | None = None,
) -> Trial | None:
    """Per F/T sensor of the bag, its rows of largest force and torque norm, as the plan found them (no
    pass over the bag of its own): the whole read's ``wrench_peaks``. None when the bag is read whole or a
    sensor repeats a time stamp (then read its wrenches in windows: ``iter_mcap(ports=)``).

    Raises:
        ParseError: as ``read_mcap``.
    """
    plan = _mapping_and_plan(Path(path), naming, lenient, mapping, clock)[1]
    return None if plan is None else plan.extremes


def _windows(
    path: Path,
    plan: _Plan,
    naming: JointNaming,
    window_ns: int,
    margin_ns: int,
    lenient: bool,
    ports: Callable[[str], bool] | None,
) -> Iterator[tuple[int, int, Trial]]:
    chans = {cid: _fresh(ch) for cid, ch in plan.channels.items()}
    if ports is not None:
        chans = {cid: ch for cid, ch in chans.items() if _short(ch.type) == _short(WRENCH_STAMPED)}
        if not chans:
            return
    used = np.array([any(c in chans for c in ids) for _, ids in plan.chunks], dtype=bool)
    if not used.any():
        return
    first, last = int(plan.lo[used].min()), int(plan.hi[used].max())
    repeated = dict.fromkeys(plan.skeleton, 0)
    t0: int | None = None
    with open(path, "rb") as f:
        r = _Reader(f, str(path), plan.topics, False)
        lo_abs = first
        while True:
            hi_abs = lo_abs + window_ns
            a, b = lo_abs - margin_ns, hi_abs + margin_ns
            pick = np.flatnonzero(used & (plan.lo < b) & (plan.hi >= a))
            sel = [plan.chunks[i] for i in pick.tolist()]
            for ch in chans.values():
                ch.clear()
            # the plan checked every chunk's CRC; the message indexes are checked again (they give the offsets)
            for (ci, ids), loaded in zip(sel, _prefetched(r, [ci for ci, _ in sel], crc=False), strict=True):
                if isinstance(loaded, McapDamage):
                    raise damage_error(loaded, path, lenient)
                rec, mi = loaded
                buf = np.frombuffer(rec, dtype=np.uint8)
                try:
                    got = _index_plan(r, ci, buf, mi, [c for c in ids if c in chans])
                except McapDamage as d:
                    raise damage_error(d, path, lenient) from None
                for cid, start, data_len, log_t in got:
                    _take(chans[cid], buf, start, data_len, log_t)
            views = {}
            for cid, ch in chans.items():
                v = copy.copy(ch)
                v.groups = [g for g in ch.groups if g.log_t]
                views[cid] = v
            drops: dict[str, tuple[np.ndarray, list[str]]] = {}
            sigs = {s.name: s.window(a, b) for s in _assemble(views, naming, plan.topics, [], drops=drops)}
            for name, (times, _) in drops.items():
                repeated[name] = repeated.get(name, 0) + int(np.count_nonzero((times >= lo_abs) & (times < hi_abs)))
            more = hi_abs <= last
            if t0 is None:
                firsts = [int(s.t_ns[0]) for s in sigs.values() if s.rows]
                t0 = min(firsts) if firsts else None
            if t0 is not None:
                trial = _window_trial(plan, sigs, t0, ports)
                if not more:
                    trial.notes.extend(
                        repeated_note(n, k, list(plan.skeleton[n].attrs.get("topics", ())))
                        for n, k in repeated.items()
                        if k
                    )
                    trial.notes.extend(plan.tail)
                yield lo_abs - t0, hi_abs - t0, trial
            if not more:
                return
            lo_abs = hi_abs


def _window_trial(plan: _Plan, sigs: dict[str, Signal], t0: int, ports: Callable[[str], bool] | None) -> Trial:
    """One window's trial: the bag's notes and meta, its signals in the whole read's order and columns."""
    head = plan.head
    trial = Trial(role=head.role, robot=head.robot, sources=list(head.sources), notes=list(head.notes))
    trial.meta = dict(head.meta)
    set_origin(trial, t0)
    for name, sk in plan.skeleton.items():
        s = sigs.get(name)
        if s is None or not s.rows:
            continue
        if ports is not None and not (name.startswith(names.WRENCH_PREFIX) and ports(name[len(names.WRENCH_PREFIX) :])):
            continue
        v = s.values
        if s.columns != sk.columns:
            v = np.full((s.rows, len(sk.columns)), np.nan)
            v[:, [sk.columns.index(c) for c in s.columns]] = s.values
        trial.add(
            replace(s, t_ns=s.t_ns - np.int64(t0), values=v, columns=sk.columns, frame=sk.frame, attrs=dict(sk.attrs))
        )
    return trial
