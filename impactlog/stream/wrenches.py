"""Force/torque sensors: force arrows on the measured robot, torque arrows (three per sensor, one per
world axis) on the torque model, and the sensor-frame components as plots."""

from __future__ import annotations

import colorsys
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import kinematics, names
from impactlog.store import Signal, Trial
from impactlog.stream.columns import vec_column
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import Motion, motion_at
from impactlog.stream.scene_rate import scene_step

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


DEFAULT_FORCE_SCALE = 0.001
"""Force arrow length per newton [m/N]: the weight of a 58 kg robot on one foot (~570 N) is 0.57 m."""
DEFAULT_TORQUE_SCALE = 0.02
"""Torque arrow length per newton metre [m/(N m)]: 10 N m (an ankle while standing) is 0.2 m, out of
the foot; at 0.01 the ankle arrows of a standing robot (1-10 N m) stayed inside the foot mesh."""

# component colours: one hue per sensor; x, y, z of its force/torque as dark, mid, light shades
SENSOR_HUES = {"rfsensor": 0.03, "lfsensor": 0.13, "rhsensor": 0.83, "lhsensor": 0.52}
AXIS_LIGHTNESS = (0.38, 0.55, 0.72)


def _sensor_rgb(sensor: str, axis: int | None = None) -> tuple[int, int, int]:
    hue = SENSOR_HUES.get(sensor, (hash(sensor) % 100) / 100.0)
    light = 0.55 if axis is None else AXIS_LIGHTNESS[axis]
    r, g, b = colorsys.hls_to_rgb(hue, light, 0.85)
    return int(r * 255), int(g * 255), int(b * 255)


def stream_wrenches(
    ctx: StreamContext, trial: Trial, m: Motion, force_scale: float, torque_scale: float, scene_rate_hz: float | None
) -> None:
    robot, rec = ctx.robot, ctx.rec
    sensors = [s for s in robot.sensors.values() if s.kind == "force"]
    shown = []
    # the sensor frames on the scene clock, in one pass over the tree (F/T ports share q's clock)
    on_scene = {
        s.frame
        for s in sensors
        if (g := trial.get(names.wrench(s.name))) is not None and _same_scene_clock(g.t_ns, m.t_ns, scene_rate_hz)
    }
    poses = kinematics.link_poses(robot, m.q, m.base, links=sorted(on_scene)) if on_scene else {}
    for s in sensors:
        sig = trial.get(names.wrench(s.name))
        if sig is None:
            continue
        w_full = wrench_values(sig)
        k = scene_step(sig.t_ns, scene_rate_hz)
        t_scene, w = sig.t_ns[::k], w_full[::k]
        if s.frame in poses:
            pose = poses[s.frame]
        else:
            q, base = motion_at(m, t_scene)
            pose = kinematics.frame_pose(robot, s.frame, q, base)  # (n, 4, 4) world
        rot, pos = pose[:, :3, :3], np.ascontiguousarray(pose[:, :3, 3])
        f_world = np.einsum("nij,nj->ni", rot, w[:, :3])
        t_world = np.einsum("nij,nj->ni", rot, w[:, 3:])
        color = _sensor_rgb(s.name)
        rec.log(
            E.force_arrow(s.name),
            rr.Arrows3D.from_fields(colors=[color], radii=0.006, labels=[s.name], show_labels=False),
            static=True,
        )
        # hands: tail at the sensor; feet: head at the sensor (the floor pushing up), else the arrow
        # would run inside the leg
        vec_f = f_world * force_scale
        orig_f = pos - vec_f if s.name in _foot_sensor_names(robot) else pos
        ctx.send(
            E.force_arrow(s.name),
            t_scene,
            lambda v, o: [
                vec_column(rr.Arrows3D.descriptor_vectors(), v),
                vec_column(rr.Arrows3D.descriptor_origins(), o),
            ],
            v=vec_f,
            o=orig_f,
        )
        # three orthogonal arrows: the world-frame torque components, right-hand rule
        n = t_scene.shape[0]
        vec = np.zeros((n, 3, 3))
        vec[:, 0, 0], vec[:, 1, 1], vec[:, 2, 2] = t_world[:, 0], t_world[:, 1], t_world[:, 2]
        orig = np.repeat(pos[:, None, :], 3, axis=1)
        rec.log(
            E.torque_arrows(s.name),
            rr.Arrows3D.from_fields(
                colors=[_sensor_rgb(s.name, a) for a in range(3)],
                radii=0.005,
                labels=[f"{s.name} t{c}" for c in "xyz"],
                show_labels=False,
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
        # plots: the raw sensor-frame components, in the sensor's colours
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'force')}",
            sig.t_ns,
            w_full[:, :3],
            [f"{s.name} {c}" for c in ("fx", "fy", "fz")],
            [_sensor_rgb(s.name, a) for a in range(3)],
        )
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'torque')}",
            sig.t_ns,
            w_full[:, 3:],
            [f"{s.name} {c}" for c in ("tx", "ty", "tz")],
            [_sensor_rgb(s.name, a) for a in range(3)],
        )
        shown.append(s.name)
    # the scale, drawn in both 3-D views: a reference arrow beside the feet
    if shown:
        ref_n, ref_nm = 100.0, 10.0
        rec.log(
            f"{E.FORCES}/scale",
            rr.Arrows3D(
                vectors=[[0, 0, ref_n * force_scale]],
                origins=[[0.0, -0.45, 0.0]],
                colors=[(200, 200, 200)],
                radii=0.004,
                labels=[f"{ref_n:g} N = {ref_n * force_scale:.3g} m"],
            ),
            static=True,
        )
        rec.log(
            f"{E.TORQUES}/scale",
            rr.Arrows3D(
                vectors=[[0, 0, ref_nm * torque_scale]],
                origins=[[0.0, -0.45, 0.0]],
                colors=[(200, 200, 200)],
                radii=0.004,
                labels=[f"{ref_nm:g} N m = {ref_nm * torque_scale:.3g} m"],
            ),
            static=True,
        )
        rec.log(
            E.WRENCH_SCALE_NOTE,
            rr.TextDocument(
                f"force arrows: {force_scale:g} m/N ({1 / force_scale:g} N per metre), tail at the sensor\n"
                f"torque arrows: {torque_scale:g} m/(N m), one per world axis, right-hand rule\n"
                f"sensors: {', '.join(shown)}"
            ),
            static=True,
        )
    missing = [s.name for s in sensors if s.name not in shown]
    if missing:
        ctx.notes.append(f"no wrench signal for sensor(s) {', '.join(missing)}: no arrows there")


def _same_scene_clock(t_ns: np.ndarray, scene_t_ns: np.ndarray, scene_rate_hz: float | None) -> bool:
    """True when a signal sampled at ``t_ns`` lands exactly on the scene samples ``scene_t_ns``."""
    sub = t_ns[:: scene_step(t_ns, scene_rate_hz)]
    return sub.shape == scene_t_ns.shape and np.array_equal(sub, scene_t_ns)


def _foot_sensor_names(robot: RobotModel) -> set[str]:
    return {sole.sensor for sole in robot.soles.values() if sole.sensor}


# --- stability ------------------------------------------------------------------------------------
def wrench_values(sig: Signal) -> np.ndarray:
    """(n, 6) ``fx fy fz tx ty tz`` of a wrench signal (its own array, no copy, when already in that order)."""
    return sig.values if tuple(sig.columns) == names.WRENCH_COLUMNS else sig.select(names.WRENCH_COLUMNS).values
