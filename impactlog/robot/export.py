"""Export any loadable robot model as a self-contained URDF folder: ``DIR/<name>.urdf``, ``DIR/<name>.toml``
(its mapping) and ``DIR/meshes/`` (``impactlog robot MODEL --export-urdf DIR``).

An OpenHRP VRML model goes through :func:`impactlog.robot.vrml.export_urdf` (the converter). A URDF (a
shipped name or a file) is copied with every mesh it references (``package://``, ``file://``, relative or
absolute, resolved as :meth:`RobotModel.resolve_mesh` does) copied into ``meshes/`` and its reference
rewritten to that copy, and with the mapping the model was loaded with written out in full (name, base
link, joint order and aliases, sensors, soles, tools, half-sitting), so that ``load_robot(DIR/<name>.urdf)``
gives the same robot anywhere. Built in a temporary directory first: a failure leaves nothing behind.
"""

from __future__ import annotations

import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from impactlog.robot import RobotModel, load_robot
from impactlog.robot.loader import current_options
from impactlog.robot.vrml.export import write_model_dir
from impactlog.spatial import matrix_to_rpy


def _toml_str(x: str) -> str:
    return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _key(x: str) -> str:
    return x if re.fullmatch(r"[A-Za-z0-9_-]+", x) else _toml_str(x)


def _num(x: float) -> str:
    return repr(float(x))


def _degrees(rad: float) -> float:
    """Degrees that ``math.radians`` (what the loader applies) turns back into exactly ``rad``."""
    d = math.degrees(rad)
    for _ in range(8):
        back = math.radians(d)
        if back == rad:
            break
        d = math.nextafter(d, math.inf if back < rad else -math.inf)
    return d


def mapping_toml(robot: RobotModel) -> str:
    """The mapping TOML that makes ``robot``'s URDF load as ``robot`` (see :mod:`impactlog.robot.model`)."""
    lines = [
        f"# RobotModel mapping of {robot.name}, written by impactlog robot --export-urdf",
        "[robot]",
        f"name = {_toml_str(robot.name)}",
        f"base_link = {_toml_str(robot.base_link)}",
        "",
        "[joints]",
        "order = [" + ", ".join(_toml_str(n) for n in robot.joint_names) + "]",
    ]
    if robot.aliases:
        lines += ["", "[joints.aliases]"] + [f"{_key(a)} = {_toml_str(t)}" for a, t in robot.aliases.items()]
    lines += ["", "[sensors]"]
    for s in robot.sensors.values():
        lines.append(f"{_key(s.name)} = {{ frame = {_toml_str(s.frame)}, kind = {_toml_str(s.kind)} }}")
    for sole in robot.soles.values():
        corners = ", ".join("[" + ", ".join(_num(v) for v in c) + "]" for c in sole.corners)
        lines += ["", f"[soles.{_key(sole.name)}]", f"frame = {_toml_str(sole.frame)}"]
        if sole.link is not None and sole.placement is not None:  # a frame impactlog added: where it is
            rpy = matrix_to_rpy(np.asarray(sole.placement[:3, :3]))
            lines += [f"link = {_toml_str(sole.link)}"]
            lines += ["offset = [" + ", ".join(_num(v) for v in sole.placement[:3, 3]) + "]"]
            lines += ["rpy = [" + ", ".join(_num(v) for v in rpy) + "]"]
        lines += [f"sensor = {_toml_str(sole.sensor)}"] if sole.sensor is not None else []
        lines += [f"corners = [{corners}]"]
    if not robot.soles:
        lines += ["", "[soles]"]  # none: not the default soles a mapping-less model would get
    lines += ["", "[tools]"] if not robot.tools else []
    for t in robot.tools.values():
        lines += ["", f"[tools.{_key(t.name)}]", f"frame = {_toml_str(t.frame)}"]
    lines += ["", "[half_sitting_deg]"]
    for n, v in zip(robot.joint_names, robot.half_sitting(), strict=True):
        if v != 0.0:
            lines.append(f"{_key(n)} = {_num(_degrees(float(v)))}")
    return "\n".join(lines) + "\n"


def export_urdf(model: str | Path | None, out_dir: str | Path, *, mapping: str | Path | None = None) -> Path:
    """Write ``model`` (a shipped name, None = the default robot, a URDF or a ``.wrl``) to ``out_dir``.

    Returns:
        Path of the written URDF.

    Raises:
        ModelError, ParseError: the model cannot be loaded, or a mesh it names is not found.
    """
    if model is not None and str(model).lower().endswith(".wrl"):
        # the VRML reader (~0.5 s) only for a .wrl model
        from impactlog.robot.vrml import export_urdf as export_vrml

        return export_vrml(model, out_dir, allow_outside_paths=current_options().allow_outside_paths)
    robot = load_robot(model, mapping=mapping)
    tree = ET.parse(robot.urdf_path)
    copies: dict[Path, str] = {}  # source mesh -> meshes/<name>
    for mesh in tree.getroot().iter("mesh"):
        src = robot.resolve_mesh(mesh.get("filename", "")).resolve()
        if src not in copies:
            stem, n = src.name, 1
            while f"meshes/{stem}" in copies.values():  # two folders' meshes of one name
                n += 1
                stem = f"{src.stem}_{n}{src.suffix}"
            copies[src] = f"meshes/{stem}"
        mesh.set("filename", copies[src])
    name = re.sub(r"[^\w.-]", "_", robot.name) or "robot"

    def write(tmp: Path) -> list[str]:
        for src, rel in copies.items():
            shutil.copyfile(src, tmp / rel)
        tree.write(tmp / f"{name}.urdf", encoding="unicode", xml_declaration=True)
        (tmp / f"{name}.toml").write_text(mapping_toml(robot))
        return list(copies.values())

    return write_model_dir(Path(out_dir), name, write, prefix=".urdf-export-")
