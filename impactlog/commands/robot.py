"""``impactlog robot [MODEL] [--json] [--export-urdf DIR]``: describe a robot model (default: the shipped one)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from impactlog.commands.common import add_robot_options
from impactlog.robot import RobotModel, load_robot


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog robot`` (its parser, help line and description: ``impactlog.cli``)."""
    p.add_argument("model", nargs="?", default=None, help="URDF or VRML file, or a shipped name (default: tetsu)")
    p.add_argument("--mapping", default=None, help="mapping TOML (default: <model>.toml beside the URDF)")
    add_robot_options(p)
    p.add_argument("--json", action="store_true", help="print JSON (keys documented in the README)")
    p.add_argument(
        "--export-urdf",
        metavar="DIR",
        default=None,
        help="write the model (shipped, URDF or VRML) as DIR/<name>.urdf, its mapping .toml and meshes/",
    )
    p.set_defaults(func=run)


def _axis_name(axis: np.ndarray, prismatic: bool) -> str:
    """ "x", "-y", ... for axis-aligned joints, else the unit vector; "prismatic " prefix for sliders."""
    name = " ".join(f"{a:.3f}" for a in axis)
    for k, letter in enumerate("xyz"):
        for sign in (1.0, -1.0):
            if np.allclose(axis, sign * np.eye(3)[k], atol=1e-9):
                name = letter if sign > 0 else f"-{letter}"
    return f"prismatic {name}" if prismatic else name


def describe(robot: RobotModel) -> dict[str, Any]:
    """The robot's description as a JSON-ready dict (the ``--json`` output).

    Keys: name, dof, mass_kg, joints [{name, axis, lower, upper, velocity, effort}] (limits in rad,
    rad/s, N m; null when the model has none), half_sitting {pose, waist_z_m, com_m, q_rad} (pose:
    "half-sitting" when the model's mapping defines one, else "zero pose"),
    sensors [{name, frame, kind, link}], tools [{name, frame, link}],
    soles [{name, frame, sensor, corners_m}], base_link, urdf.
    """
    # the library when the command runs, not for `--help`: impactlog.dynamics (with the kinematics)
    from impactlog import dynamics

    tree = robot.tree
    axes = {robot.joint_names[int(c)]: (tree.axis[k], bool(tree.prismatic[k])) for k, c in enumerate(tree.column)}
    q = robot.half_sitting()
    base = robot.half_sitting_base() if robot.soles else np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    com = dynamics.com(robot, q, base)

    def num(x: float) -> float | None:
        return None if not math.isfinite(x) else float(x)

    return {
        "name": robot.name,
        "dof": robot.nj,
        "mass_kg": robot.mass,
        "joints": [
            {
                "name": n,
                "axis": _axis_name(*axes[n]),
                "lower": num(robot.lower[i]),
                "upper": num(robot.upper[i]),
                "velocity": num(robot.velocity_limit[i]),
                "effort": num(robot.effort_limit[i]),
            }
            for i, n in enumerate(robot.joint_names)
        ],
        "half_sitting": {
            "pose": robot.standard_pose,
            "waist_z_m": float(base[2]) if robot.soles else None,  # None: no soles, nothing to stand on
            "com_m": [float(v) for v in com],
            "q_rad": [float(v) for v in q],
        },
        "sensors": [{"name": s.name, "frame": s.frame, "kind": s.kind, "link": s.link} for s in robot.sensors.values()],
        "tools": [{"name": t.name, "frame": t.frame, "link": t.link} for t in robot.tools.values()],
        "soles": [
            {
                "name": s.name,
                "frame": s.frame,
                "sensor": s.sensor,
                "corners_m": s.corners.tolist(),
                "source": s.source,
                "link": s.link,
            }
            for s in robot.soles.values()
        ],
        "notes": list(robot.notes),
        "base_link": robot.base_link,
        "urdf": str(robot.urdf_path),
    }


def format_text(d: dict[str, Any]) -> str:
    """Human-readable table of :func:`describe`'s dict."""
    w = max([len("joint"), *(len(j["name"]) for j in d["joints"])])  # the longest joint name
    lines = [
        f"robot {d['name']}: {d['dof']} DOF, {d['mass_kg']:.2f} kg, base link {d['base_link']}",
        f"  urdf: {d['urdf']}",
        f"  {d['half_sitting']['pose']}: waist z = "
        + (
            f"{d['half_sitting']['waist_z_m']:.4f} m, CoM = "
            if d["half_sitting"]["waist_z_m"] is not None
            else "- (no soles: base at the origin), CoM = "
        )
        + f"({', '.join(f'{v:.4f}' for v in d['half_sitting']['com_m'])}) m",
        "",
        f"  {'id':>3} {'joint':<{w}} {'axis':<6} {'lower':>8} {'upper':>8} {'vel':>6} {'effort':>7}",
        f"  {'':>3} {'':<{w}} {'':<6} {'[deg]':>8} {'[deg]':>8} {'[r/s]':>6} {'[N m]':>7}",
    ]

    def deg(x: float | None) -> str:
        return "-" if x is None else f"{math.degrees(x):.1f}"

    def val(x: float | None, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    for i, j in enumerate(d["joints"]):
        lines.append(
            f"  {i:>3} {j['name']:<{w}} {j['axis']:<6} {deg(j['lower']):>8} {deg(j['upper']):>8} "
            f"{val(j['velocity'], '.2f'):>6} {val(j['effort'], '.1f'):>7}"
        )
    lines.append("")
    lines.append(
        "  sensors: " + (", ".join(f"{s['name']} ({s['kind']}, on {s['link']})" for s in d["sensors"]) or "none")
    )
    lines.append(
        "  soles:   "
        + (
            ", ".join(
                f"{s['name']} (sensor {s['sensor'] or '-'}"
                + (f", {s['source']} on {s['link']}" if s["source"] != "frame" and s["link"] else "")
                + ")"
                for s in d["soles"]
            )
            or "none"
        )
    )
    lines.append(
        "  tools:   " + (", ".join(f"{t['name']} (frame {t['frame']} on {t['link']})" for t in d["tools"]) or "none")
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the description of ``args.model`` (or export it as a URDF folder)."""
    if args.export_urdf:
        # the library when the command runs, not for `--help`: the URDF export (meshes: trimesh, ~1.2 s)
        from impactlog.robot.export import export_urdf

        print(f"wrote {export_urdf(args.model, args.export_urdf, mapping=args.mapping)}")
        return 0
    robot = load_robot(args.model, mapping=args.mapping)
    d = describe(robot)
    print(json.dumps(d, indent=2) if args.json else format_text(d))
    return 0
