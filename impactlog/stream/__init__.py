"""Trials -> Rerun, column-wise: robot copies, wrenches, ZMP / GCoM / support polygon, plots, events.

Every time series goes through ``rr.send_columns`` in blocks of ``chunk_rows`` rows, on the ``time``
timeline (duration since the trial's origin) and, where the trial knows its absolute start, on the
``log_time`` timeline too. Nothing here computes physics: poses, velocities, ZMP, CoM and the support
polygon come from ``impactlog.kinematics`` and ``impactlog.dynamics``.

The robot is drawn from its URDF: the meshes once (static, by Rerun's own URDF importer), and the
kinematic tree as nested entities, one per joint (``/measured/kin/<root>/<joint>/<joint>/...``),
each carrying its joint transform (origin times joint motion; fixed joints static) per sample, on
the entity-path frames: each link's meshes are attached to their joint's entity frame, so the viewer
chains the transforms (and no frame-name strings are stored per row). Three copies can be drawn:
``measured`` (solid, with the force arrows), ``torque_model`` (see-through, with the torque arrows)
and ``designed`` (a semi-transparent ghost, hidden outside its motion). The 3-D scene is sent at most
at ``scene_rate_hz``; a simulated trial's task scene (wall, block, nail) comes from its meta. The
floor stage (GCoM, ZMPs, polygon) is computed in a worker thread while the plots are sent.

One module per concept: ``trials`` (``stream_trials``: the order of the stages), ``context``
(sending columns in blocks), ``columns`` (arrow columns from numpy), ``scene_rate`` (the rate rule),
``motion`` (a robot copy's joints and base on its clock), ``robots`` (the copies), ``wrenches``
(force/torque arrows and plots), ``floor`` (GCoM, ZMPs, footprints, support polygon), ``plots``
(joints, tool speed, velocity limits, other signals), ``events`` (lanes, log, markers), ``scene``
(the simulated task's wall, block and nail), ``rrd`` (``.rrd`` files), ``windows`` (a long log window by
window, at bounded memory), ``blows`` (the design repeated at every
blow of a log), ``catalog_blows`` (the blows of a catalog overlaid at their contact, ``view --catalog``).

Example::

    import rerun as rr
    from impactlog import blueprints
    from impactlog.stream import send_layout, stream_trials
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id="run42")
    rec.save("run42.rrd")
    summary = stream_trials([measured, designed], recording=rec)
    send_layout(rec, "impact", summary.extents)  # the layout, with the plots' y ranges from the data
"""

from __future__ import annotations

from impactlog.stream.context import CHUNK_ROWS
from impactlog.stream.events import EVENT_MARKER_MAX_S, EVENT_MARKER_S, EVENT_TICK_S
from impactlog.stream.floor import ZMP_CUTOFF_HZ
from impactlog.stream.robots import GHOST_RGBA, HIDDEN_SCALE, TORQUE_MODEL_RGBA, RobotEntities
from impactlog.stream.rrd import (
    RrdOptions,
    convert_each_to_rrd,
    convert_log_to_rrd,
    convert_to_rrd,
    design_preview,
    rrd_file,
    send_layout,
    stream_log_windows,
)
from impactlog.stream.scene import NAIL_LENGTH_M, WALL_PANEL_M
from impactlog.stream.scene_rate import SCENE_RATE_HZ, scene_rate_hz, scene_samples, scene_step
from impactlog.stream.trials import StreamSummary, align_offset_ns, stream_trials
from impactlog.stream.windows import stream_windows
from impactlog.stream.wrenches import (
    DEFAULT_FORCE_SCALE,
    DEFAULT_TORQUE_SCALE,
    ArrowScales,
    arrow_scales,
)

__all__ = [
    "CHUNK_ROWS",
    "DEFAULT_FORCE_SCALE",
    "DEFAULT_TORQUE_SCALE",
    "EVENT_MARKER_MAX_S",
    "EVENT_MARKER_S",
    "EVENT_TICK_S",
    "GHOST_RGBA",
    "HIDDEN_SCALE",
    "NAIL_LENGTH_M",
    "SCENE_RATE_HZ",
    "TORQUE_MODEL_RGBA",
    "WALL_PANEL_M",
    "ZMP_CUTOFF_HZ",
    "ArrowScales",
    "RobotEntities",
    "RrdOptions",
    "StreamSummary",
    "align_offset_ns",
    "arrow_scales",
    "convert_each_to_rrd",
    "convert_log_to_rrd",
    "convert_to_rrd",
    "design_preview",
    "rrd_file",
    "scene_rate_hz",
    "send_layout",
    "scene_samples",
    "scene_step",
    "stream_log_windows",
    "stream_trials",
    "stream_windows",
]
