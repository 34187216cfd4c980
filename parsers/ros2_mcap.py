"""ROS 2 MCAP bags (formats.md §5): read and write without a ROS install.

Reading is column-wise: the chunk and message indexes of the file give every message's offset, the
messages of one channel with one byte layout form a (k, L) uint8 block, and every numeric field is
read from it with numpy (see ``_cdr``). Messages whose layout cannot be walked fall back to
mcap_ros2's decoder. Read: ``sensor_msgs/JointState`` (by joint name, any order, partial messages),
``geometry_msgs/WrenchStamped``, ``sensor_msgs/Imu``, ``tf2_msgs/TFMessage`` (base pose),
``geometry_msgs/PointStamped`` and ``PoseStamped``, and JSON channels with the Foxglove schemas
``foxglove.FrameTransform(s)``, ``foxglove.PoseInFrame``, ``foxglove.Point3InFrame``,
``foxglove.JointStates``. Other message types are listed in the trial's notes, not silently ignored.

Topic mapping (a dict or a TOML file)::

    base_frame = "WAIST"            # child frame of the base pose in TF / FrameTransform
    [topics]
    "/joint_states" = "q"           # JointState: "q" (-> q dq tau) or "q_ref" (-> q_ref dq_ref tau_ref)
    "/ft/right_ankle" = "rfsensor"  # WrenchStamped: the sensor -> wrench/rfsensor
    "/imu" = "gsensor"              # Imu: the sensor -> imu/gsensor/acc, .../gyro, .../orientation
    "/zmp" = "zmp"                  # PointStamped / Point3InFrame / PoseStamped: the signal name
    "/camera/debug" = ""            # "" ignores a topic
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from impactlog.parsers._common import NS_PER_S, JointNaming, warn

from impactlog import names
from impactlog.errors import ParseError, check_not_lfs_pointer
from impactlog.store import Trial

try:
    import mcap.stream_reader  # noqa: F401 - the record reader the recovery path uses
except ImportError as exc:  # soft dependency: the registry reports the pip line
    raise ImportError(
        "mcap is needed for MCAP files: pip install 'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<0.7'", name="mcap"
    ) from exc

from impactlog.parsers._mcap_clock import choose_clock  # noqa: E402
from impactlog.parsers._mcap_messages import (  # noqa: E402 - after the soft-dependency check
    _KNOWN,
    BASE_FRAMES,
    FOXGLOVE,
    IMU,
    JOINT_STATE,
    POINT_STAMPED,
    POSE_STAMPED,
    SCHEMAS,
    SEP,
    TF_MESSAGE,
    WRENCH_STAMPED,
    TopicMapping,
    _assemble,
    _Channel,
    load_mapping,
)
from impactlog.parsers._mcap_read import McapDamage, read_channels  # noqa: E402
from impactlog.parsers._mcap_write import write_mcap  # noqa: E402

__all__ = [
    "BASE_FRAMES",
    "FOXGLOVE",
    "IMU",
    "JOINT_STATE",
    "POINT_STAMPED",
    "POSE_STAMPED",
    "SCHEMAS",
    "SEP",
    "TF_MESSAGE",
    "WRENCH_STAMPED",
    "TopicMapping",
    "load_mapping",
    "read_mcap",
    "write_mcap",
]


# --- reading ---------------------------------------------------------------------------------------------
def read_mcap(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    clock: str | None = None,
) -> Trial:
    """Read a ROS 2 MCAP file into a measured Trial.

    Args:
        path: the ``.mcap`` file.
        naming: joint order of the robot (JointState names are matched by name; names the model does not
            have are appended in order of appearance).
        lenient: for a truncated or corrupt file, keep every message that is intact (see ``_mcap_read``:
            a cut chunk to its last complete message, a chunk whose CRC fails skipped whole, reading resumed
            at the next intact chunk) and skip messages that do not decode, each reported in the notes
            with its byte offset or log time, instead of failing.
        mapping: topic mapping (see the module docstring).
        clock: ``"auto"`` (default, or the mapping's ``clock``), ``"header"`` or ``"log"``: which of the
            messages' two times the trial uses, for every channel alike (``_mcap_clock``). The choice
            and its reason are a note and ``meta["clock"]``.

    Returns:
        Signals named as the store expects, on one clock, relative to the earliest time.

    Raises:
        ParseError: not an MCAP, only the magic, nothing intact; not lenient: a truncated or corrupt file
            (the record and its byte offset), a message that does not decode (its topic and log time);
            ``clock="header"`` on channels without usable stamps or on clocks more than 1 s apart.
    """
    path = Path(path)
    topics = load_mapping(mapping)
    if clock is not None:
        topics = replace(topics, clock=clock)
    notes: list[str] = []
    check_file(path)
    try:
        with open(path, "rb") as f:
            got = read_channels(f, str(path), topics, lenient=lenient)
    except McapDamage as d:
        raise damage_error(d, path, lenient) from None
    except OSError as exc:
        raise ParseError(f"cannot read the MCAP ({exc.strerror}): {path}") from None
    channels = got.channels
    if got.damage and got.messages == 0:
        raise ParseError(f"corrupt MCAP: no intact message found ({got.damage[0]}): {path}")
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta["format"] = "ros2-mcap"
    for what in got.damage:
        warn(notes, f"MCAP damaged: {what}")
    if got.damage:
        trial.meta["recovered_messages"] = got.messages
    present = {ch.topic for ch in channels.values()}
    content_notes(trial, present, got.unknown, topics, path)
    chosen, why = choose_clock(channels, topics.clock, str(path))
    clock_note(trial, chosen, why, topics)
    sigs = _assemble(channels, naming, replace(topics, clock=chosen), notes)
    decode_notes(trial, channels.values())
    if sigs:
        t0 = min(int(s.t_ns[0]) for s in sigs if s.rows)
        set_origin(trial, t0)
        for s in sigs:
            trial.add(s.shifted(-t0))
    return trial


def check_file(path: Path) -> None:
    """The checks before an MCAP is opened: there, not empty, not a Git LFS pointer (``ParseError``)."""
    if not path.is_file():
        raise ParseError(f"no such MCAP file: {path}")
    if path.stat().st_size == 0:
        raise ParseError(f"empty file (not an MCAP): {path}")
    check_not_lfs_pointer(path)


def damage_error(d: McapDamage, path: Path, lenient: bool) -> ParseError:
    """The error for damage found in ``path``."""
    hint = (
        ""
        if lenient or d.what.startswith(("not an MCAP", "the file holds only"))
        else ("; --lenient recovers every intact message")
    )
    return ParseError(f"corrupt MCAP: {d.what}{hint}: {path}")


def content_notes(
    trial: Trial, present: set[str], unknown: Mapping[int, list[Any]], topics: TopicMapping, path: Path
) -> None:
    """The notes (and meta) on what the bag holds: mapped topics absent, topics of unknown types.

    Raises:
        ParseError: a mapped topic whose message type impactlog cannot read.
    """
    notes = trial.notes
    mapped = [(info[0], info[1]) for info in unknown.values() if topics.topics.get(info[0])]
    if mapped:
        topic, kind = mapped[0]
        raise ParseError(
            f"topic {topic} is mapped to '{topics.topics[topic]}' but impactlog cannot read its message type "
            f"{kind} (readable: {', '.join(sorted(_KNOWN | set(FOXGLOVE)))}): {path}"
        )
    present = present | {info[0] for info in unknown.values()}
    absent = [t for t, target in topics.topics.items() if target and t not in present]
    if absent:
        warn(notes, f"mapped topic(s) not in the bag: {', '.join(f'{t} (-> {topics.topics[t]})' for t in absent)}")
    if unknown:
        listed = "; ".join(f"{info[0]} [{info[1]}] {info[2]} messages" for info in unknown.values())
        warn(notes, f"not read (unknown message types): {listed}")
        trial.meta["unknown_topics"] = {info[0]: info[1] for info in unknown.values()}


def clock_note(trial: Trial, chosen: str, why: str, topics: TopicMapping) -> None:
    """The clock chosen (``_mcap_clock``) as a note (a warning when two clocks were found) and ``meta``."""
    if chosen == "log" and topics.clock == "auto" and "different clocks" in why:
        warn(trial.notes, why)
    else:
        trial.notes.append(why)
    trial.meta["clock"] = chosen


def decode_notes(trial: Trial, channels: Iterable[_Channel]) -> None:
    """The notes on messages skipped as they do not decode and on those decoded one by one."""
    channels = list(channels)
    bad = [(ch.topic, ch.undecodable) for ch in channels if ch.undecodable]
    for topic, times in bad:
        warn(
            trial.notes,
            f"{topic}: {len(times)} message(s) that do not decode skipped (first at log time {times[0]} ns)",
        )
    if bad:
        trial.meta["undecodable_messages"] = sum(len(t) for _, t in bad)
    fb = sum(c.fallback_count for c in channels)
    if fb:
        trial.notes.append(f"{fb} message(s) decoded one by one with mcap_ros2 (no fixed layout)")


def set_origin(trial: Trial, t0: int) -> None:
    """The trial's time origin: its absolute start when ``t0`` is a date (2000 or later), else in ``meta``."""
    trial.start_ns = t0 if t0 >= 946_684_800 * NS_PER_S else None
    if trial.start_ns is None:
        trial.meta["time_origin_ns"] = t0
