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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impactlog.parsers._common import NS_PER_S, JointNaming, warn

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Trial

try:
    import mcap.stream_reader  # noqa: F401 - the record reader the recovery path uses
    from mcap.reader import make_reader
except ImportError as exc:  # soft dependency: the registry reports the pip line
    raise ImportError(
        "mcap is needed for MCAP files: pip install 'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<0.7'", name="mcap"
    ) from exc

from impactlog.parsers._mcap_messages import (  # noqa: E402 - after the soft-dependency check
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
from impactlog.parsers._mcap_read import _read_indexed, _read_stream  # noqa: E402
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
) -> Trial:
    """Read a ROS 2 MCAP file into a measured Trial.

    Args:
        path: the ``.mcap`` file.
        naming: joint order of the robot (JointState names are matched by name; names the model does not
            have are appended in order of appearance).
        lenient: for a truncated or corrupt file, recover every message before the damage (counted in
            the notes) instead of failing.
        mapping: topic mapping (see the module docstring).

    Returns:
        Signals named as the store expects; times are header stamps (the log time when a message has no
        header), relative to the earliest one.

    Raises:
        ParseError: a truncated or corrupt file (not lenient), a message that does not decode.
    """
    path = Path(path)
    topics = load_mapping(mapping)
    notes: list[str] = []
    if not path.is_file():
        raise ParseError(f"no such MCAP file: {path}")
    if path.stat().st_size == 0:
        raise ParseError(f"empty file (not an MCAP): {path}")
    channels: dict[int, _Channel] = {}
    unknown: dict[int, list[Any]] = {}
    recovered = None
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as exc:  # noqa: BLE001 - mcap raises many types on damaged files
            summary = None
            if not lenient:
                raise ParseError(
                    f"truncated or corrupt MCAP ({type(exc).__name__}: {exc}); --lenient recovers the "
                    f"messages before the damage: {path}"
                ) from exc
            damaged: str | None = f"{type(exc).__name__}: {exc}"
        else:
            damaged = None
        if summary is not None and summary.chunk_indexes:
            try:
                _read_indexed(f, summary, channels, unknown, topics)
            except Exception as exc:  # noqa: BLE001 - zstd / lz4 / struct errors all mean a damaged chunk
                if isinstance(exc, ParseError) and "does not decode" in str(exc):
                    raise
                if not lenient:
                    raise ParseError(
                        f"corrupt MCAP chunk ({exc}); --lenient recovers the messages before the damage: {path}"
                    ) from exc
                channels.clear()
                unknown.clear()
                damaged = str(exc)
                summary = None
        if summary is None or not summary.chunk_indexes:
            f.seek(0)
            recovered = _read_stream(f, channels, unknown, topics, lenient=lenient, path=path)
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta["format"] = "ros2-mcap"
    if recovered is not None and recovered[1] is not None:
        count, err = recovered
        warn(notes, f"MCAP damaged ({err}); recovered {count} messages before the damage")
        trial.meta["recovered_messages"] = count
    elif damaged is not None and recovered is not None:
        warn(notes, f"MCAP index unreadable ({damaged}); read {recovered[0]} messages sequentially")
    if unknown:
        listed = "; ".join(f"{info[0]} [{info[1]}] {info[2]} messages" for info in unknown.values())
        warn(notes, f"not read (unknown message types): {listed}")
        trial.meta["unknown_topics"] = {info[0]: info[1] for info in unknown.values()}
    sigs = _assemble(channels, naming, topics, notes)
    if sigs:
        t0 = min(int(s.t_ns[0]) for s in sigs if s.rows)
        trial.start_ns = t0 if t0 >= 946_684_800 * NS_PER_S else None
        if trial.start_ns is None:
            trial.meta["time_origin_ns"] = t0
        for s in sigs:
            trial.add(s.shifted(-t0))
    fb = sum(c.fallback_count for c in channels.values())
    if fb:
        notes.append(f"{fb} message(s) decoded one by one with mcap_ros2 (no fixed layout)")
    return trial
