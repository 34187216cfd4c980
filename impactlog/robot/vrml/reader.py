"""Reading an OpenHRP VRML file into a :class:`~impactlog.robot.vrml.model.VrmlModel`: PROTOs, Inlines,
the Humanoid tree, masses and visual shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.errors import ModelError, ParseError
from impactlog.robot.meshes import model_folders
from impactlog.robot.vrml.geometry import _homogeneous, _is_rigid, _rotation, _transform_node
from impactlog.robot.vrml.model import (
    _AXES,
    _NO_GEOMETRY,
    _OPENHRP_PROTOS,
    JOINT_TYPES,
    SENSOR_KINDS,
    VrmlJoint,
    VrmlModel,
    VrmlSensor,
    VrmlVisual,
)
from impactlog.robot.vrml.parser import Field, Node, Proto, new_loader, parse_file, resolve_url
from impactlog.robot.vrml.triangulation import _faceset

#: Inline chains deeper than this are refused (OpenHRP models Inline one level of part files)
MAX_INLINE_DEPTH = 16
#: the node tree walked, across Inlines (Python's recursion limit is reached near 300)
MAX_WALK_DEPTH = 250
#: plausibility bounds of a Segment's mass properties (a humanoid link weighs 0.01-50 kg)
MAX_SEGMENT_MASS_KG = 1.0e4
MAX_COM_OFFSET_M = 100.0
MAX_INERTIA_KGM2 = 1.0e4


def _field_loc(node: Node, name: str) -> str:
    return str(node.fields[name].loc if name in node.fields else node.loc)


def _node_name(node: Node, kind: str, what: str, where: str) -> str:
    """The name of a Joint or sensor ``node``: its DEF name, else its ``name`` field (SFString).

    Raises:
        ModelError: neither (``kind`` at ``where``; OpenHRP names ``what`` by DEF).
    """
    if node.def_name:
        return node.def_name
    label = node.get("name") if node.field_type("name") == "SFString" else ""
    if not label:
        raise ModelError(f"{kind} without a DEF name at {where}; OpenHRP names {what} by DEF")
    return str(label)


@dataclass
class _Link:
    joint: str
    masses: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    segments: list[str] = field(default_factory=list)
    visuals: list[tuple[np.ndarray, Node, str]] = field(default_factory=list)


class _Reader:
    def __init__(self, path: Path, allow_outside_paths: bool = False) -> None:
        self.path = path
        self.loader = new_loader(None if allow_outside_paths else model_folders(path))
        self.notes: list[str] = []
        self.files: list[Path] = []
        self.joints: list[dict[str, Any]] = []
        self.links: dict[str, _Link] = {}
        self.sensors: list[dict[str, Any]] = []
        self.keep: list[Node] = []
        self._expanding = 0
        self.inlining: list[Path] = []  # the chain of Inline'd files being walked
        self.depth = 0  # walk nesting, across Inlines

    def note(self, msg: str) -> None:
        if msg not in self.notes:
            self.notes.append(msg)

    # -- PROTO expansion for PROTOs that are not OpenHRP's: an instance stands for its body's first node
    def expand(self, node: Node) -> Node:
        while node.proto is not None and node.type not in _OPENHRP_PROTOS:
            self._expanding += 1
            if self._expanding > 100:
                raise ParseError(f"PROTO {node.type} expands into itself at {node.loc}")
            node = _instantiate(node.proto, node)
        self._expanding = 0
        return node

    def walk(self, node: Node, t: np.ndarray, link: _Link) -> None:
        self.depth += 1
        try:
            if self.depth > MAX_WALK_DEPTH:
                raise ParseError(f"nodes nested more than {MAX_WALK_DEPTH} deep (across Inlines) at {node.loc}")
            self._walk(node, t, link)
        finally:
            self.depth -= 1

    def _walk(self, node: Node, t: np.ndarray, link: _Link) -> None:
        node = self.expand(node)
        kind = node.type
        if node.proto is not None:
            if kind == "Joint":
                self.joint(node, t, link.joint)
            elif kind == "Segment":
                self.segment(node, t, link)
            elif kind in SENSOR_KINDS:
                self.sensor(node, t, link)
            elif kind == "Humanoid":
                raise ModelError(f"Humanoid nested inside joint {link.joint!r} at {node.loc}")
            else:
                self.note(f"{kind} at {node.loc} is not converted")
            return
        if kind == "Transform":
            m = t @ _transform_node(node)
            for c in node.get("children"):
                self.walk(c, m, link)
        elif kind in ("Group", "Collision", "Anchor", "Billboard"):
            if kind == "Billboard":
                self.note(f"Billboard at {node.loc} drawn as a Group (no view-dependent rotation)")
            for c in node.get("children"):
                self.walk(c, t, link)
        elif kind == "Switch":
            choice = node.get("choice")
            i = node.get("whichChoice")
            if 0 <= i < len(choice):
                self.walk(choice[i], t, link)
        elif kind == "LOD":
            levels = node.get("level")
            if levels:
                self.walk(levels[0], t, link)
        elif kind == "Inline":
            path, nodes = self.inline(node)
            self.inlining.append(path)
            try:
                for top in nodes:
                    self.walk(top, t, link)
            finally:
                self.inlining.pop()
        elif kind == "Shape":
            link.visuals.append((t, node, str(node.loc)))
        elif kind not in _NO_GEOMETRY:
            self.note(f"{kind} at {node.loc} is not converted")

    def inline(self, node: Node) -> tuple[Path, list[Node]]:
        urls = node.get("url")
        tried = []
        for url in urls:
            p = resolve_url(url, node.base_dir)
            if p is None:
                tried.append(f"{url} (not a local file)")
                continue
            tried.append(str(p))
            self.loader.confine(p, f"Inline at {node.loc}")
            if p.exists() and not p.is_dir():  # a device or fifo is refused by parse_file, not "not found"
                chain = [self.path.resolve(), *self.inlining]
                if p.resolve() in chain:
                    shown = " -> ".join(str(x) for x in [*chain[chain.index(p.resolve()) :], p.resolve()])
                    raise ParseError(f"Inline cycle: {shown} (the Inline is at {node.loc})")
                if len(self.inlining) >= MAX_INLINE_DEPTH:
                    raise ParseError(
                        f"Inlines nested more than {MAX_INLINE_DEPTH} files deep: "
                        f"{' -> '.join(str(x) for x in [*chain, p.resolve()])} (the Inline is at {node.loc})"
                    )
                scene = parse_file(p, protos=_visible_protos(node), loader=self.loader)
                for f in scene.files:
                    if f not in self.files:
                        self.files.append(f)
                if scene.routes:
                    self.note(f"{scene.routes} ROUTE statement(s) in {p} ignored")
                return p.resolve(), scene.nodes
        if not urls:
            raise ParseError(f"Inline without url at {node.loc}")
        raise ParseError(f"Inline file not found: tried {', '.join(tried)}; the Inline is at {node.loc}")

    def joint(self, node: Node, t_parent: np.ndarray, parent: str | None) -> None:
        where = str(node.loc)
        name = _node_name(node, "Joint", "joints", where)
        if any(j["name"] == name for j in self.joints):
            raise ModelError(f"duplicate joint name {name!r} at {where} (a Joint USEd twice, or two DEFs)")
        jtype = str(node.get("jointType")).strip()
        if jtype not in JOINT_TYPES:
            raise ModelError(f"joint {name!r}: unknown jointType {jtype!r} at {where}; valid: {', '.join(JOINT_TYPES)}")
        if jtype == "free" and parent is not None:
            raise ModelError(f"joint {name!r}: jointType 'free' is only valid for the root joint, at {where}")
        for fname, default in (("center", (0.0, 0.0, 0.0)), ("scale", (1.0, 1.0, 1.0))):
            if node.field_type(fname) is not None and fname in node.fields and tuple(node.get(fname)) != default:
                self.note(f"joint {name!r}: {fname} {node.get(fname)} ignored (OpenHRP semantics) at {where}")
        if not _is_rigid(t_parent):
            raise ModelError(f"joint {name!r} sits under a scaled Transform at {where}; links must not scale")
        origin = t_parent @ _homogeneous(
            _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), f"rotation of joint {name!r}", where),
            node.opt("translation", (0.0, 0.0, 0.0)),
        )
        axis = self.axis(node, name, jtype)
        attrs: dict[str, Any] = {}
        for fname in ("gearRatio", "rotorInertia", "rotorResistor", "torqueConst", "encoderPulse", "climit"):
            if node.field_type(fname) is not None:
                v = node.get(fname)
                attrs[fname] = v.tolist() if isinstance(v, np.ndarray) else v
        jid = node.get("jointId") if node.field_type("jointId") == "SFInt32" else -1
        lo, hi = self.limit(node, "llimit", name, -math.inf), self.limit(node, "ulimit", name, math.inf)
        vlo, vhi = self.limit(node, "lvlimit", name, -math.inf), self.limit(node, "uvlimit", name, math.inf)
        if lo > hi:
            raise ModelError(f"joint {name!r}: llimit {lo} > ulimit {hi} at {where}")
        if vlo > vhi:
            raise ModelError(f"joint {name!r}: lvlimit {vlo} > uvlimit {vhi} at {where}")
        self.joints.append(
            dict(
                name=name,
                type=jtype,
                parent=parent,
                origin=origin,
                axis=axis,
                joint_id=jid,
                lower=lo,
                upper=hi,
                velocity_lower=vlo,
                velocity_upper=vhi,
                attrs=attrs,
                where=where,
            )
        )
        link = _Link(name)
        self.links[name] = link
        for c in node.opt("children", []):
            self.walk(c, np.eye(4), link)

    def axis(self, node: Node, name: str, jtype: str) -> np.ndarray:
        ftype = node.field_type("jointAxis")
        where = str(node.fields["jointAxis"].loc) if "jointAxis" in node.fields else str(node.loc)
        if ftype is None:
            return np.array([0.0, 0.0, 1.0])
        raw = node.get("jointAxis")
        if ftype == "SFString":
            key = raw.strip().upper()
            if key not in _AXES:
                if jtype in ("free", "fixed") and not key:
                    return np.array([0.0, 0.0, 1.0])
                raise ParseError(
                    f'malformed field \'jointAxis\' of joint {name!r}: expected "X", "Y" or "Z", '
                    f"found {raw!r} at {where}"
                )
            return np.array(_AXES[key])
        v = np.asarray(raw, dtype=np.float64)
        norm = float(np.linalg.norm(v))
        if norm == 0.0:
            if jtype in ("free", "fixed"):
                return np.array([0.0, 0.0, 1.0])
            raise ParseError(f"malformed field 'jointAxis' of joint {name!r}: the axis is 0 0 0 at {where}")
        return v / norm

    def limit(self, node: Node, fname: str, name: str, default: float) -> float:
        if node.field_type(fname) is None:
            return default
        v = np.atleast_1d(np.asarray(node.get(fname), dtype=np.float64))
        if v.size == 0:
            return default
        if v.size > 1:
            self.note(f"joint {name!r}: {fname} has {v.size} values, the first is used")
        return float(v[0])

    def segment(self, node: Node, t: np.ndarray, link: _Link) -> None:
        where = str(node.loc)
        if not _is_rigid(t):
            raise ModelError(f"Segment {node.def_name or ''} sits under a scaled Transform at {where}")
        mass = float(node.opt("mass", 0.0))
        if mass < 0:
            raise ParseError(f"malformed field 'mass' of Segment {node.def_name!r}: negative ({mass}) at {where}")
        if not math.isfinite(mass) or mass > MAX_SEGMENT_MASS_KG:
            raise ParseError(
                f"malformed field 'mass' of Segment {node.def_name!r}: {mass} kg is not a plausible mass "
                f"(expected a finite value up to {MAX_SEGMENT_MASS_KG:g} kg) at {_field_loc(node, 'mass')}"
            )
        com = np.asarray(node.opt("centerOfMass", (0.0, 0.0, 0.0)), dtype=np.float64)
        if not np.isfinite(com).all() or np.abs(com).max(initial=0.0) > MAX_COM_OFFSET_M:
            raise ParseError(
                f"malformed field 'centerOfMass' of Segment {node.def_name!r}: {com.tolist()} is not a plausible "
                f"centre of mass (finite, within {MAX_COM_OFFSET_M:g} m of the segment) at "
                f"{_field_loc(node, 'centerOfMass')}"
            )
        inertia = np.asarray(node.opt("momentsOfInertia", np.zeros(9)), dtype=np.float64)
        if not np.isfinite(inertia).all() or np.abs(inertia).max(initial=0.0) > MAX_INERTIA_KGM2:
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: {inertia.tolist()} is not a "
                f"plausible inertia (finite, entries up to {MAX_INERTIA_KGM2:g} kg m^2) at "
                f"{_field_loc(node, 'momentsOfInertia')}"
            )
        if inertia.size != 9:
            loc = node.fields["momentsOfInertia"].loc if "momentsOfInertia" in node.fields else node.loc
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: expected 9 numbers "
                f"(3x3 row-major), found {inertia.size} at {loc}"
            )
        inertia = inertia.reshape(3, 3)
        if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: not symmetric "
                f"({inertia.tolist()}) at {node.fields['momentsOfInertia'].loc}"
            )
        eig = np.linalg.eigvalsh(inertia)
        if eig.min() < -1e-9 * max(1.0, float(np.abs(eig).max())):
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: not positive semi-definite "
                f"(principal moments {eig.tolist()}) at {_field_loc(node, 'momentsOfInertia')}"
            )
        r = t[:3, :3]
        link.masses.append((mass, t[:3, :3] @ com + t[:3, 3], r @ inertia @ r.T))
        link.segments.append(node.def_name or "")
        for c in node.opt("children", []):
            self.walk(c, t, link)

    def sensor(self, node: Node, t: np.ndarray, link: _Link) -> None:
        where = str(node.loc)
        name = _node_name(node, node.type, "sensors", where)
        if not _is_rigid(t):
            raise ModelError(f"sensor {name!r} sits under a scaled Transform at {where}")
        pose = t @ _homogeneous(
            _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), f"rotation of sensor {name!r}", where),
            node.opt("translation", (0.0, 0.0, 0.0)),
        )
        attrs: dict[str, Any] = {}
        for fname, decl in node.proto.fields.items() if node.proto else ():
            if fname in ("translation", "rotation", "children", "sensorId") or decl.access in ("eventIn", "eventOut"):
                continue
            v = node.get(fname)
            attrs[fname] = v.tolist() if isinstance(v, np.ndarray) else v
        sid = node.get("sensorId") if node.field_type("sensorId") == "SFInt32" else -1
        if any(s["name"] == name for s in self.sensors):
            raise ModelError(f"duplicate sensor name {name!r} at {where}")
        self.sensors.append(
            dict(name=name, kind=SENSOR_KINDS[node.type], joint=link.joint, pose=pose, sensor_id=sid, attrs=attrs)
        )
        if node.field_type("children") == "MFNode":
            for c in node.get("children"):
                self.walk(c, pose, link)


def _visible_protos(node: Node) -> dict[str, Proto]:
    """PROTOs an Inline'd file may use: those declared where the Inline node is (OpenHRP models split
    into part files use the main file's Joint/Segment declarations; strict VRML97 would not allow it)."""
    return dict(node.visible or {})


def _instantiate(proto: Proto, inst: Node) -> Node:
    """A copy of the PROTO body's first node with ``IS`` references replaced by the instance's values."""
    memo: dict[int, Node] = {}

    def sub(f: Field) -> Field | None:
        if f.kind == "is":
            given = inst.fields.get(f.value)
            if given is not None:
                return given
            decl = proto.fields[f.value]
            return decl.default
        if f.kind == "nodes":
            return Field("nodes", [copy(n) if n is not None else None for n in f.value], f.loc, f.bracketed)
        return f

    def copy(n: Node) -> Node:
        if id(n) in memo:
            return memo[id(n)]
        out = Node(n.type, {}, n.loc, n.def_name, n.proto, n.base_dir, n.visible)
        memo[id(n)] = out
        for k, f in n.fields.items():
            v = sub(f)
            if v is not None:
                out.fields[k] = v
        return out

    result = copy(proto.body[0])
    if inst.def_name and not result.def_name:
        result.def_name = inst.def_name
    result.base_dir = inst.base_dir
    return result


def _find_humanoid(nodes: list[Node], reader: _Reader) -> tuple[Node | None, list[Node], np.ndarray]:
    """The Humanoid (with the transform above it), else the top-level Joints."""
    joints: list[Node] = []

    def search(ns: list[Node], t: np.ndarray, depth: int = 0) -> tuple[Node, np.ndarray] | None:
        for n in ns:
            if depth > MAX_WALK_DEPTH:
                raise ParseError(f"nodes nested more than {MAX_WALK_DEPTH} deep (across Inlines) at {n.loc}")
            n = reader.expand(n)
            if n.proto is not None and n.type == "Humanoid":
                return n, t
            if n.proto is not None and n.type == "Joint":
                joints.append(n)
            elif n.proto is None and n.type == "Transform":
                found = search(n.get("children"), t @ _transform_node(n), depth + 1)
                if found:
                    return found
            elif n.proto is None and n.type in ("Group", "Collision", "Anchor"):
                found = search(n.get("children"), t, depth + 1)
                if found:
                    return found
            elif n.proto is None and n.type == "Inline":
                path, inlined = reader.inline(n)
                reader.inlining.append(path)
                try:
                    found = search(inlined, t, depth + 1)
                finally:
                    reader.inlining.pop()
                if found:
                    return found
        return None

    found = search(nodes, np.eye(4))
    if found is None:
        return None, joints, np.eye(4)
    return found[0], [], found[1]


def read_vrml(path: str | Path, *, allow_outside_paths: bool = False) -> VrmlModel:
    """Read an OpenHRP VRML97 robot model (and every file it Inlines).

    Args:
        path: The main ``.wrl`` file.
        allow_outside_paths: Inline and EXTERNPROTO targets may lie outside the model's folders (by
            default they must lie in the main file's folder, its parent for a ``models/``-like folder,
            or its package tree: :func:`~impactlog.robot.meshes.model_folders`; one outside is an error
            naming it, and it is not opened).

    Returns:
        The model: joint tree, masses, sensors, visuals.

    Raises:
        ParseError: Syntax error, unknown PROTO, missing Inline file, malformed field (with line and
            column).
        ModelError: The tree is not a valid OpenHRP model (no Humanoid or Joint, unknown jointType,
            duplicate jointId or name).
    """
    path = Path(path)
    if not path.is_file():
        raise ParseError(f"VRML file not found: {path}")
    reader = _Reader(path, allow_outside_paths)
    scene = parse_file(path, loader=reader.loader)
    reader.files.extend(f for f in scene.files if f not in reader.files)
    if scene.routes:
        reader.note(f"{scene.routes} ROUTE statement(s) in {path} ignored")
    humanoid, top_joints, t_top = _find_humanoid(scene.nodes, reader)
    info: tuple[str, ...] = ()
    name = path.stem
    if humanoid is not None:
        where = str(humanoid.loc)
        t_top = t_top @ _transform_node(humanoid)
        name = humanoid.opt("name", "") or humanoid.def_name or path.stem  # the Humanoid names the robot
        info = tuple(humanoid.opt("info", []))
        body = [reader.expand(n) for n in humanoid.get("humanoidBody")]
        roots = [n for n in body if n.proto is not None and n.type == "Joint"]
        if len(roots) != 1:
            raise ModelError(
                f"Humanoid {name!r}: humanoidBody must hold exactly one root Joint, found {len(roots)} at {where}"
            )
        root = roots[0]
    else:
        if len(top_joints) != 1:
            raise ModelError(
                f"no Humanoid node and {len(top_joints)} top-level Joint nodes (expected a Humanoid or one "
                f"root Joint) in {path}"
            )
        root = top_joints[0]
    if not _is_rigid(t_top):
        raise ModelError(f"the robot sits under a scaled Transform in {path}")
    reader.joint(root, t_top, None)
    # the root joint's origin is its world pose; its link is the URDF root
    first = reader.joints[0]
    root_pose = first["origin"]
    first["origin"] = np.eye(4)
    if first["type"] not in ("free", "fixed"):
        raise ModelError(
            f"root joint {first['name']!r} is {first['type']!r}; supported root joint types: free, fixed "
            f"({first['where']})"
        )
    ids: dict[int, str] = {}
    for j in reader.joints:
        if j["joint_id"] >= 0 and j["type"] in ("rotate", "slide"):
            if j["joint_id"] in ids:
                raise ModelError(
                    f"jointId {j['joint_id']} is used by both {ids[j['joint_id']]!r} and {j['name']!r} ({j['where']})"
                )
            ids[j["joint_id"]] = j["name"]
    if ids and sorted(ids) != list(range(len(ids))):
        missing = sorted(set(range(max(ids) + 1)) - set(ids))
        reader.note(f"jointIds are not contiguous from 0: missing {missing}")
    link_names = _link_names(reader)
    joints = []
    for j in reader.joints:
        link = reader.links[j["name"]]
        mass, com, inertia = _combine(link.masses)
        joints.append(
            VrmlJoint(
                link=link_names[j["name"]], mass=mass, com=com, inertia=inertia, segments=tuple(link.segments), **j
            )
        )
    sensors = tuple(VrmlSensor(link=link_names[s["joint"]], **s) for s in reader.sensors)
    visuals = tuple(v for jn, link in reader.links.items() for v in _visuals(link, link_names[jn], reader))
    _check_unique_names(joints, sensors, path)
    return VrmlModel(
        name=name,
        path=path,
        joints=tuple(joints),
        sensors=sensors,
        visuals=visuals,
        root_pose=root_pose,
        info=info,
        files=tuple(reader.files),
        notes=tuple(reader.notes),
    )


def _link_names(reader: _Reader) -> dict[str, str]:
    """URDF link names: the Segment's DEF name when the joint has exactly one named Segment, else
    ``<JOINT>_LINK`` (a link may not share its joint's name: Pinocchio frame names must be unique)."""
    out = {}
    for jname, link in reader.links.items():
        named = [s for s in link.segments if s]
        out[jname] = named[0] if len(link.segments) == 1 and len(named) == 1 else f"{jname}_LINK"
    return out


def _check_unique_names(joints: list[VrmlJoint], sensors: tuple[VrmlSensor, ...], path: Path) -> None:
    seen: dict[str, str] = {}
    items = [(j.name, "joint") for j in joints] + [(j.link, "link") for j in joints]
    items += [(s.name, "sensor") for s in sensors] + [(f"{s.name}_joint", "sensor joint") for s in sensors]
    for name, what in items:
        if name in seen:
            raise ModelError(
                f"name {name!r} is used by a {seen[name]} and a {what}; URDF frame names must be unique in {path}"
            )
        seen[name] = what


def _combine(masses: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM and inertia about the CoM of rigidly joined bodies (parallel-axis theorem)."""
    m = sum(x[0] for x in masses)
    if not masses or m == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    if len(masses) == 1:
        return float(m), masses[0][1], masses[0][2]
    c = sum(x[0] * x[1] for x in masses) / m
    inertia = np.zeros((3, 3))
    for mi, ci, ii in masses:
        d = ci - c
        inertia += ii + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return float(m), np.asarray(c), inertia


def _rgba(shape: Node) -> tuple[float, float, float, float]:
    app = shape.get("appearance")
    mat = app.get("material") if app is not None and app.type == "Appearance" else None
    if mat is None or mat.type != "Material":
        return (1.0, 1.0, 1.0, 1.0)  # VRML97: no Material -> unlit white
    r, g, b = mat.get("diffuseColor")
    return (r, g, b, 1.0 - mat.get("transparency"))


def _visuals(link: _Link, link_name: str, reader: _Reader) -> list[VrmlVisual]:
    out = []
    for t, shape, where in link.visuals:
        geom = shape.get("geometry")
        if geom is None:
            continue
        geom = reader.expand(geom)
        reader.keep.append(geom)  # ids key shared meshes: keep expanded PROTO copies alive while reading
        rgba = _rgba(shape)
        kind = geom.type
        verts = faces = colors = None
        if kind == "Box":
            size = tuple(geom.get("size"))
            if min(size) <= 0:
                raise ParseError(f"malformed field 'size' of Box: expected positive sizes, found {size} at {geom.loc}")
            vk = "box"
        elif kind == "Cylinder":
            size = (geom.get("radius"), geom.get("height"))
            vk = "cylinder"
        elif kind == "Sphere":
            size = (geom.get("radius"),)
            vk = "sphere"
        elif kind == "Cone":
            size = (geom.get("bottomRadius"), geom.get("height"))
            vk = "cone"
        elif kind == "IndexedFaceSet":
            verts, faces, colors = _faceset(geom)
            if faces is None or len(faces) == 0:
                reader.note(f"IndexedFaceSet at {geom.loc} has no faces")
                continue
            size = ()
            vk = "mesh"
            if geom.get("color") is not None and colors is None:
                reader.note(f"IndexedFaceSet at {geom.loc}: fewer colours than points (Material colour used)")
        else:
            reader.note(f"geometry {kind} at {geom.loc} is not converted")
            continue
        if vk != "mesh" and min(size) <= 0:
            raise ParseError(f"malformed {kind} at {geom.loc}: sizes must be positive, found {size}")
        out.append(
            VrmlVisual(link_name, t, vk, tuple(float(s) for s in size), verts, faces, rgba, colors, id(geom), where)
        )
    return out
