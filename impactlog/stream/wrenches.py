"""Force/torque sensors: force arrows on the measured robot, torque arrows (three per sensor, one per
world axis) on the torque model, and the sensor-frame components as plots."""

from __future__ import annotations

import colorsys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import kinematics, names, spatial
from impactlog.store import Signal, Trial
from impactlog.stream.columns import vec_column
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import Motion, motion_at

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


DEFAULT_FORCE_SCALE = 0.001
"""A common force arrow scale [m/N] (``--force-scale 0.001``: the weight of a 58 kg robot on one foot,
~570 N, is 0.57 m). Not the default: the default is fitted per kind of sensor (``arrow_scales``)."""
DEFAULT_TORQUE_SCALE = 0.02
"""A common torque arrow scale [m/(N m)] (``--torque-scale 0.02``: 10 N m is 0.2 m). Not the default."""
FORCE_FIT_M = 0.5
"""The longest force arrow of each kind (feet, hands) over the trial is at most this long [m]: it fits
a view that frames the 1.6 m robot."""
TORQUE_FIT_M = 0.3
"""The longest torque arrow of each kind over the trial is at most this long [m]."""

# component colours: x red, y green, z blue everywhere (plots and torque arrows); each sensor's force
# arrow has its own hue
SENSOR_HUES = {"rfsensor": 0.03, "lfsensor": 0.13, "rhsensor": 0.83, "lhsensor": 0.52}
FOOT_ARROW_RADIUS_M = 0.013
"""Radius of a foot's force arrow [m]: its head (which the viewer sizes from the radius) reads at the
sole in a view of the whole robot (at 0.008 it was a stick ending under the foot)."""
FOOT_ARROW_GAP_M = 0.006
"""A foot's force arrow ends this far below its centre of pressure on the floor [m]: its head is not
drawn into the sole."""
AXIS_RGB = ((235, 70, 70), (70, 200, 90), (80, 140, 255))
"""x, y, z: red, green, blue (the plots' and the torque arrows' colour rule)."""


def _sensor_rgb(sensor: str) -> tuple[int, int, int]:
    hue = SENSOR_HUES.get(sensor, (hash(sensor) % 100) / 100.0)
    r, g, b = colorsys.hls_to_rgb(hue, 0.55, 0.85)
    return int(r * 255), int(g * 255), int(b * 255)


def axis_rgb(axis: int, *, designed: bool = False) -> tuple[int, int, int]:
    """The colour of component ``axis`` (0 x red, 1 y green, 2 z blue); lighter for a designed series."""
    c = AXIS_RGB[axis]
    return tuple(int(v + 0.55 * (255 - v)) for v in c) if designed else c  # type: ignore[return-value]


def nice_scale(target_m: float, peak: float) -> float:
    """The largest 1-2-5 x 10^k scale [m per unit] that draws ``peak`` at most ``target_m`` long."""
    if not peak > 0 or not np.isfinite(peak):
        return target_m / 100.0  # nothing to fit (all zeros): 100 units per target length
    raw = target_m / peak
    k = np.floor(np.log10(raw))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= raw * (1 + 1e-12):
            return float(m * 10**k)
    return float(10**k)


@dataclass(frozen=True)
class ArrowScales:
    """Arrow scales of one recording, per kind of sensor (``feet``, ``hands``).

    Args:
        force: kind -> force arrow length per newton [m/N].
        torque: kind -> torque arrow length per newton metre [m/(N m)].
        fitted: True where the scale was fitted to the trial's peak (not given).
    """

    force: Mapping[str, float]
    torque: Mapping[str, float]
    fitted: bool

    def of(self, kind: str) -> tuple[float, float]:
        return self.force[kind], self.torque[kind]


def sensor_kind(robot: RobotModel, sensor: str) -> str:
    """``feet`` for a sensor under a sole, else ``hands``."""
    return "feet" if sensor in _foot_sensor_names(robot) else "hands"


def wrench_peaks(robot: RobotModel, trial: Trial) -> dict[str, tuple[float, float]]:
    """Per kind of F/T sensor (feet, hands), the longest force and torque of the trial (norms [N], [N m])."""
    peaks: dict[str, tuple[float, float]] = {"feet": (0.0, 0.0), "hands": (0.0, 0.0)}
    for s in robot.sensors.values():
        sig = trial.get(names.wrench(s.name)) if s.kind == "force" else None
        if sig is None or sig.rows == 0:
            continue
        w = wrench_values(sig)
        kind = sensor_kind(robot, s.name)
        with np.errstate(invalid="ignore"):
            # norms are frame-free: a world component is never longer than the vector
            f = float(np.nanmax(np.linalg.norm(w[:, :3], axis=1), initial=0.0))
            t = float(np.nanmax(np.linalg.norm(w[:, 3:], axis=1), initial=0.0))
        peaks[kind] = (max(peaks[kind][0], f), max(peaks[kind][1], t))
    return peaks


def arrow_scales(
    robot: RobotModel,
    trial: Trial | None,
    force_scale: float | None = None,
    torque_scale: float | None = None,
    *,
    peaks: dict[str, tuple[float, float]] | None = None,
) -> ArrowScales:
    """Per kind of F/T sensor (feet, hands), the scales that draw the trial's longest arrow of that kind at
    ``FORCE_FIT_M`` / ``TORQUE_FIT_M`` at most (1-2-5 steps); a given scale is used for every kind.
    ``peaks``: the trial's ``wrench_peaks`` if known (a log read in windows: the largest over them)."""
    if peaks is None:
        peaks = wrench_peaks(robot, trial) if trial is not None else {"feet": (0.0, 0.0), "hands": (0.0, 0.0)}
    force = {k: force_scale if force_scale is not None else nice_scale(FORCE_FIT_M, p[0]) for k, p in peaks.items()}
    torque = {k: torque_scale if torque_scale is not None else nice_scale(TORQUE_FIT_M, p[1]) for k, p in peaks.items()}
    return ArrowScales(force, torque, fitted=force_scale is None or torque_scale is None)


def _tool_of(robot: RobotModel, sensor_link: str) -> str | None:
    """The frame of a tool carried below ``sensor_link`` (the hammer below the right wrist), if any."""
    parents = getattr(robot, "_parent_link", {})  # child link -> parent link of the URDF
    for tool in robot.tools.values():
        link, seen = tool.link, 0
        while link and seen < 64:
            if link == sensor_link:
                return tool.frame
            link, seen = parents.get(link, ""), seen + 1
    return None


def stream_wrenches(
    ctx: StreamContext, trial: Trial, m: Motion, scales: ArrowScales, scene_rate_hz: float | None
) -> None:
    """Force arrows (the force the environment applies to the robot, ending at its point of application:
    a foot's centre of pressure on the floor, the tool a hand carries; else starting at the sensor),
    three torque arrows per sensor, the sensor-frame plots and the scale chips."""
    robot, rec = ctx.robot, ctx.rec
    sensors = [s for s in robot.sensors.values() if s.kind == "force"]
    shown = []
    # the sensor frames on the scene clock, in one pass over the tree (F/T ports share q's clock)
    on_scene = {
        s.frame
        for s in sensors
        if (g := trial.get(names.wrench(s.name))) is not None
        and _same_scene_clock(ctx, s.name, g.t_ns, m.t_ns, scene_rate_hz)
    }
    tools = {s.name: _tool_of(robot, s.link) for s in sensors if s.name not in _foot_sensor_names(robot)}
    frames = sorted(on_scene | {f for f in tools.values() if f})
    poses = kinematics.link_poses(robot, m.q, m.base, links=frames) if frames else {}
    for s in sensors:
        sig = trial.get(names.wrench(s.name))
        if sig is None:
            continue
        w_full = wrench_values(sig)
        sel = ctx.scene_samples(names.wrench(s.name), sig.t_ns, scene_rate_hz)
        t_scene, w = sig.t_ns[sel], w_full[sel]
        on_clock = s.frame in on_scene
        if on_clock:
            pose = poses[s.frame]
        else:
            q, base = motion_at(robot, trial, m, t_scene)
            pose = kinematics.frame_pose(robot, s.frame, q, base)  # (n, 4, 4) world
        rot, pos = pose[:, :3, :3], np.ascontiguousarray(pose[:, :3, 3])
        f_world = spatial.matvec_rows(rot, w[:, :3])
        t_world = spatial.matvec_rows(rot, w[:, 3:])
        kind = sensor_kind(robot, s.name)
        force_scale, torque_scale = scales.of(kind)
        color = _sensor_rgb(s.name)
        rec.log(
            E.force_arrow(s.name),
            rr.Arrows3D.from_fields(
                colors=[color],
                radii=FOOT_ARROW_RADIUS_M if kind == "feet" else 0.008,
                labels=[s.name],
                show_labels=False,
            ),
            static=True,
        )
        vec_f = f_world * force_scale
        if kind == "feet":
            # head at the centre of pressure on the floor: the floor pushes up into the sole (an arrow from
            # below, its head visible under the foot, not inside it)
            head = _foot_point(robot, s.name, pos, rot, w)
            head[:, 2] -= FOOT_ARROW_GAP_M  # its head wholly below the sole, not hidden in the foot
            orig_f = head - vec_f
        elif (tool_frame := tools.get(s.name)) and on_clock:
            orig_f = np.ascontiguousarray(poses[tool_frame][:, :3, 3]) - vec_f  # head at the tool it carries
        else:
            orig_f = pos
        ctx.send(
            E.force_arrow(s.name),
            t_scene,
            lambda v, o: [
                vec_column(rr.Arrows3D.descriptor_vectors(), v),
                vec_column(rr.Arrows3D.descriptor_origins(), o),
            ],
            v=vec_f,
            o=np.ascontiguousarray(orig_f),
        )
        # three orthogonal arrows: the world-frame torque components, right-hand rule
        n = t_scene.shape[0]
        vec = np.zeros((n, 3, 3))
        vec[:, 0, 0], vec[:, 1, 1], vec[:, 2, 2] = t_world[:, 0], t_world[:, 1], t_world[:, 2]
        orig = np.repeat(pos[:, None, :], 3, axis=1)
        rec.log(
            E.torque_arrows(s.name),
            rr.Arrows3D.from_fields(
                colors=list(AXIS_RGB), radii=0.007, labels=[f"{s.name} t{c}" for c in "xyz"], show_labels=False
            ),
            static=True,
        )
        ctx.send(
            E.torque_arrows(s.name),
            t_scene,
            lambda v, o: [
                vec_column(rr.Arrows3D.descriptor_vectors(), v.reshape(-1, 3), 3),
                vec_column(rr.Arrows3D.descriptor_origins(), o.reshape(-1, 3), 3),
            ],
            v=vec * torque_scale,
            o=orig,
        )
        # plots: the raw sensor-frame components, x red, y green, z blue
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'force')}",
            sig.t_ns,
            w_full[:, :3],
            [f"{s.name} {c}" for c in ("fx", "fy", "fz")],
            list(AXIS_RGB),
        )
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'torque')}",
            sig.t_ns,
            w_full[:, 3:],
            [f"{s.name} {c}" for c in ("tx", "ty", "tz")],
            list(AXIS_RGB),
        )
        shown.append(s.name)
    if shown:
        _log_scale_chips(ctx, scales, {sensor_kind(robot, s) for s in shown})
    missing = [s.name for s in sensors if s.name not in shown]
    if missing:
        ctx.notes.append(f"no wrench signal for sensor(s) {', '.join(missing)}: no arrows there")


def _foot_point(robot: RobotModel, sensor: str, pos: np.ndarray, rot: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(n, 3) where a foot sensor's force acts: its centre of pressure on the floor (``dynamics.foot_cops``'
    formula, one foot), the sensor's point on the floor where the foot is in the air."""
    f = spatial.matvec_rows(rot, w[:, :3])
    tau = spatial.matvec_rows(rot, w[:, 3:])
    out = pos.copy()
    out[:, 2] = 0.0
    fz = f[:, 2]
    ok = fz > 20.0  # N: the foot bears weight
    h = pos[ok, 2]
    out[ok, 0] = pos[ok, 0] - (tau[ok, 1] + h * f[ok, 0]) / fz[ok]
    out[ok, 1] = pos[ok, 1] + (tau[ok, 0] - h * f[ok, 1]) / fz[ok]
    # a CoP far outside the foot (a tiny fz) is noise: keep the sensor's point
    far = np.linalg.norm(out[:, :2] - pos[:, :2], axis=1) > 0.3
    out[far, :2] = pos[far, :2]
    return out


def _log_scale_chips(ctx: StreamContext, scales: ArrowScales, kinds: set[str]) -> None:
    """Reference arrows beside the feet, one per kind, labelled with their scale, in both 3-D views."""
    rec = ctx.rec
    how = "fitted to this trial's peaks" if scales.fitted else "as given"
    for group, per_kind, unit in ((E.FORCES, scales.force, "N"), (E.TORQUES, scales.torque, "N m")):
        vec, orig, labels = [], [], []
        for i, kind in enumerate(sorted(kinds)):
            sc = per_kind[kind]
            ref = nice_scale(0.2, 1.0) / sc  # a round value drawn 10-20 cm long
            ref = float(f"{ref:.1g}")
            vec.append([0.0, 0.0, ref * sc])
            orig.append([-0.2 + 0.7 * i, -0.45, 0.0])  # feet: behind the robot; hands: under the target
            labels.append(f"{kind}: {ref:g} {unit} = {ref * sc * 100:.3g} cm")
        rec.log(
            f"{group}/scale",
            rr.Arrows3D(vectors=vec, origins=orig, colors=[(220, 220, 220)], radii=0.006, labels=labels),
            static=True,
        )
    lines = [
        f"force arrows [m/N] ({how}): " + ", ".join(f"{k} {scales.force[k]:g}" for k in sorted(kinds)),
        "  the force the environment applies to the robot; feet: ending at the centre of pressure, "
        "hands: ending at the tool (else starting at the sensor)",
        f"torque arrows [m/(N m)] ({how}): " + ", ".join(f"{k} {scales.torque[k]:g}" for k in sorted(kinds)),
        "  one per world axis (x red, y green, z blue), right-hand rule, at the sensor",
    ]
    rec.log(E.WRENCH_SCALE_NOTE, rr.TextDocument("\n".join(lines)), static=True)
    ctx.notes.append(lines[0])
    ctx.notes.append(lines[2])


def _same_scene_clock(
    ctx: StreamContext, sensor: str, t_ns: np.ndarray, scene_t_ns: np.ndarray, scene_rate_hz: float | None
) -> bool:
    """True when the wrench of ``sensor``, sampled at ``t_ns``, lands exactly on the scene samples ``scene_t_ns``."""
    sub = t_ns[ctx.scene_samples(names.wrench(sensor), t_ns, scene_rate_hz)]
    return sub.shape == scene_t_ns.shape and np.array_equal(sub, scene_t_ns)


def _foot_sensor_names(robot: RobotModel) -> set[str]:
    return {sole.sensor for sole in robot.soles.values() if sole.sensor}


# --- stability ------------------------------------------------------------------------------------
def wrench_values(sig: Signal) -> np.ndarray:
    """(n, 6) ``fx fy fz tx ty tz`` of a wrench signal (its own array, no copy, when already in that order)."""
    return sig.values if tuple(sig.columns) == names.WRENCH_COLUMNS else sig.select(names.WRENCH_COLUMNS).values
