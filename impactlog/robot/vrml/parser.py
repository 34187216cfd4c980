"""VRML97 reader: tokenizer with line/column, node tree, PROTO/EXTERNPROTO, DEF/USE, typed fields.

This module knows the VRML97 *syntax* and the field types of the standard nodes a robot model uses; it
knows nothing about robots. :mod:`impactlog.robot.vrml` interprets the OpenHRP PROTOs (``Humanoid``,
``Joint``, ``Segment``, sensors) on top of the tree built here.

Parsing is a single regular-expression scanner over the whole text. Bracketed lists of numbers (mesh
coordinates and indices, often 10^5 values) take a fast path that hands the whole list to numpy.
Every node and field keeps its source location, so that errors name the file, the line and the column.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.errors import ParseError, check_not_lfs_pointer
from impactlog.robot.meshes import inside_any, model_folders

__all__ = [
    "STANDARD_NODES",
    "Loc",
    "Field",
    "FieldDecl",
    "Node",
    "Proto",
    "Scene",
    "parse_file",
    "parse_string",
]

#: a VRML file larger than this is refused before it is read (OpenHRP models are a few MB; the largest
#: mesh-heavy ones tens of MB)
MAX_FILE_BYTES = 128 * 1024 * 1024
#: all the files of one model together (main, Inlines, EXTERNPROTOs)
MAX_MODEL_BYTES = 512 * 1024 * 1024
#: nodes nested deeper than this in one file are refused (a humanoid nests about 40 deep; Python's
#: recursion limit is reached near 250)
MAX_NESTING = 150

# The 54 node types of VRML97 (ISO/IEC 14772-1:1997, section 6).
STANDARD_NODES = frozenset(
    """Anchor Appearance AudioClip Background Billboard Box Collision Color ColorInterpolator Cone
    Coordinate CoordinateInterpolator Cylinder CylinderSensor DirectionalLight ElevationGrid Extrusion
    Fog FontStyle Group ImageTexture IndexedFaceSet IndexedLineSet Inline LOD Material MovieTexture
    NavigationInfo Normal NormalInterpolator OrientationInterpolator PixelTexture PlaneSensor PointLight
    PointSet PositionInterpolator ProximitySensor ScalarInterpolator Script Shape Sound Sphere
    SphereSensor SpotLight Switch Text TextureCoordinate TextureTransform TimeSensor TouchSensor
    Transform Viewpoint VisibilitySensor WorldInfo""".split()
)

FIELD_TYPES = frozenset(
    """SFBool SFColor SFFloat SFImage SFInt32 SFNode SFRotation SFString SFTime SFVec2f SFVec3f
    MFColor MFFloat MFInt32 MFNode MFRotation MFString MFTime MFVec2f MFVec3f""".split()
)

_GROUPING = {
    "children": ("MFNode", []),
    "bboxCenter": ("SFVec3f", (0.0, 0.0, 0.0)),
    "bboxSize": ("SFVec3f", (-1.0, -1.0, -1.0)),
    "addChildren": ("MFNode", None),
    "removeChildren": ("MFNode", None),
}

# Field types and defaults of the standard nodes the robot reader interprets. A default of None is an
# eventIn (no value). Other standard nodes are parsed without type checks and ignored by the reader.
NODE_FIELDS: dict[str, dict[str, tuple[str, Any]]] = {
    "Group": dict(_GROUPING),
    "Transform": {
        **_GROUPING,
        "center": ("SFVec3f", (0.0, 0.0, 0.0)),
        "rotation": ("SFRotation", (0.0, 0.0, 1.0, 0.0)),
        "scale": ("SFVec3f", (1.0, 1.0, 1.0)),
        "scaleOrientation": ("SFRotation", (0.0, 0.0, 1.0, 0.0)),
        "translation": ("SFVec3f", (0.0, 0.0, 0.0)),
    },
    "Billboard": {**_GROUPING, "axisOfRotation": ("SFVec3f", (0.0, 1.0, 0.0))},
    "Collision": {**_GROUPING, "collide": ("SFBool", True), "proxy": ("SFNode", None)},
    "Anchor": {
        **_GROUPING,
        "description": ("SFString", ""),
        "parameter": ("MFString", []),
        "url": ("MFString", []),
    },
    "Switch": {"choice": ("MFNode", []), "whichChoice": ("SFInt32", -1)},
    "LOD": {"level": ("MFNode", []), "center": ("SFVec3f", (0.0, 0.0, 0.0)), "range": ("MFFloat", [])},
    "Inline": {
        "url": ("MFString", []),
        "bboxCenter": ("SFVec3f", (0.0, 0.0, 0.0)),
        "bboxSize": ("SFVec3f", (-1.0, -1.0, -1.0)),
    },
    "Shape": {"appearance": ("SFNode", None), "geometry": ("SFNode", None)},
    "Appearance": {
        "material": ("SFNode", None),
        "texture": ("SFNode", None),
        "textureTransform": ("SFNode", None),
    },
    "Material": {
        "ambientIntensity": ("SFFloat", 0.2),
        "diffuseColor": ("SFColor", (0.8, 0.8, 0.8)),
        "emissiveColor": ("SFColor", (0.0, 0.0, 0.0)),
        "shininess": ("SFFloat", 0.2),
        "specularColor": ("SFColor", (0.0, 0.0, 0.0)),
        "transparency": ("SFFloat", 0.0),
    },
    "Box": {"size": ("SFVec3f", (2.0, 2.0, 2.0))},
    "Cylinder": {
        "bottom": ("SFBool", True),
        "height": ("SFFloat", 2.0),
        "radius": ("SFFloat", 1.0),
        "side": ("SFBool", True),
        "top": ("SFBool", True),
    },
    "Cone": {
        "bottomRadius": ("SFFloat", 1.0),
        "height": ("SFFloat", 2.0),
        "side": ("SFBool", True),
        "bottom": ("SFBool", True),
    },
    "Sphere": {"radius": ("SFFloat", 1.0)},
    "IndexedFaceSet": {
        "color": ("SFNode", None),
        "coord": ("SFNode", None),
        "normal": ("SFNode", None),
        "texCoord": ("SFNode", None),
        "ccw": ("SFBool", True),
        "colorIndex": ("MFInt32", []),
        "colorPerVertex": ("SFBool", True),
        "convex": ("SFBool", True),
        "coordIndex": ("MFInt32", []),
        "creaseAngle": ("SFFloat", 0.0),
        "normalIndex": ("MFInt32", []),
        "normalPerVertex": ("SFBool", True),
        "solid": ("SFBool", True),
        "texCoordIndex": ("MFInt32", []),
        "set_colorIndex": ("MFInt32", None),
        "set_coordIndex": ("MFInt32", None),
        "set_normalIndex": ("MFInt32", None),
        "set_texCoordIndex": ("MFInt32", None),
    },
    "Coordinate": {"point": ("MFVec3f", [])},
    "Color": {"color": ("MFColor", [])},
    "Normal": {"vector": ("MFVec3f", [])},
    "TextureCoordinate": {"point": ("MFVec2f", [])},
}

_TOKEN = re.compile(
    r"""
    (?P<ws>(?:[\s,]+|\#[^\n\r]*)+)
  | (?P<num>[+-]?(?:0[xX][0-9a-fA-F]+|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?))
  | (?P<str>"(?:[^"\\]|\\.)*")
  | (?P<punct>[{}\[\].])
  | (?P<id>[^\x00-\x20\x22\x23\x27\x2b\x2c\x2d\x2e\x30-\x39\x5b\x5c\x5d\x7b\x7d\x7f]
           [^\x00-\x20\x22\x23\x27\x2c\x2e\x5b\x5c\x5d\x7b\x7d\x7f]*)
    """,
    re.VERBOSE | re.DOTALL,
)
# A bracketed list that holds only numbers: handed to numpy in one go.
_NUM_LIST = re.compile(r"\[([-+0-9.eE,\s]*)\]")
_UNTERMINATED_STR = re.compile(r'"(?:[^"\\]|\\.)*\Z', re.DOTALL)


@dataclass(frozen=True)
class Loc:
    """A place in a source file.

    Attributes:
        path: The file (or a label such as ``<string>``).
        line: 1-based line number.
        col: 1-based column number.
    """

    path: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"line {self.line}, column {self.col} in {self.path}"


@dataclass
class Field:
    """One field value of a node as written in the file.

    Attributes:
        kind: ``numbers``, ``strings``, ``bools``, ``nodes``, ``empty`` (``[]``) or ``is`` (a PROTO
            body's ``IS`` reference, ``value`` is the interface field name).
        value: ``np.ndarray`` (numbers), ``list[str]``, ``list[bool]``, ``list[Node | None]``.
        loc: Where the value starts.
        bracketed: True if the value was written as a ``[ ... ]`` list.
    """

    kind: str
    value: Any
    loc: Loc
    bracketed: bool = False


@dataclass(frozen=True)
class FieldDecl:
    """A PROTO interface declaration (``exposedField SFVec3f translation 0 0 0``)."""

    access: str
    type: str
    name: str
    default: Field | None
    loc: Loc


@dataclass
class Proto:
    """A PROTO (or resolved EXTERNPROTO) declaration.

    Attributes:
        name: The PROTO name.
        fields: Interface declarations by name, in file order.
        body: The body's nodes; the first one is what an instance stands for.
        loc: Where the declaration starts.
    """

    name: str
    fields: dict[str, FieldDecl]
    body: list[Node]
    loc: Loc


@dataclass(eq=False)
class Node:
    """A node instance: a standard node or an instance of a PROTO.

    Attributes:
        type: The node type name (``Transform``, ``Joint``...).
        fields: Field values given in the file, by name (defaults are not filled in).
        loc: Where the node type name is.
        def_name: The ``DEF`` name, if any.
        proto: The PROTO declaration when the node is a PROTO instance.
        base_dir: Directory of the file the node was written in (``Inline`` urls resolve against it).
        visible: For ``Inline`` nodes, the PROTOs declared where the Inline is (its file may use them).
    """

    type: str
    fields: dict[str, Field]
    loc: Loc
    def_name: str | None = None
    proto: Proto | None = None
    base_dir: Path | None = None
    visible: dict[str, Proto] | None = None

    def field_type(self, name: str) -> str | None:
        """The declared VRML type of field ``name`` (None if the node type has no table)."""
        if self.proto is not None:
            decl = self.proto.fields.get(name)
            return decl.type if decl is not None else None
        spec = NODE_FIELDS.get(self.type)
        if spec is None or name not in spec:
            return None
        return spec[name][0]

    def get(self, name: str) -> Any:
        """The typed value of field ``name``: the file's value, else the declared default.

        SF numeric types come back as float/int/tuple, MF numeric types as ``np.ndarray``
        (``MFVec3f`` as ``(n, 3)``), SFNode as ``Node | None``, MFNode as ``list[Node]``.

        Raises:
            ParseError: The field is unknown for this node type, or the value does not fit its type.
        """
        ftype = self.field_type(name)
        if ftype is None:
            raise ParseError(
                f"node {self.type}{_def_label(self)} has no field {name!r} at {self.loc}; "
                f"fields: {', '.join(self._field_names())}"
            )
        f = self.fields.get(name)
        if f is None:
            if self.proto is not None:
                decl = self.proto.fields[name]
                if decl.default is None:
                    return _default_for_missing(ftype)
                return convert(decl.default, ftype, name, self)
            default = NODE_FIELDS[self.type][name][1]
            return _default_for_missing(ftype) if default is None else _wrap_default(default, ftype)
        return convert(f, ftype, name, self)

    def opt(self, name: str, default: Any) -> Any:
        """:meth:`get` for a field the node type may not declare (a trimmed PROTO): ``default`` if not."""
        return default if self.field_type(name) is None else self.get(name)

    def _field_names(self) -> list[str]:
        if self.proto is not None:
            return list(self.proto.fields)
        return sorted(NODE_FIELDS.get(self.type, {}))


def _def_label(node: Node) -> str:
    return f" {node.def_name!r}" if node.def_name else ""


def _default_for_missing(ftype: str) -> Any:
    if ftype == "SFNode":
        return None
    if ftype == "MFNode":
        return []
    if ftype in ("MFString",):
        return []
    if ftype.startswith("MF"):
        return _empty_mf(ftype)
    return None


def _empty_mf(ftype: str) -> np.ndarray:
    width = {"MFVec3f": 3, "MFColor": 3, "MFVec2f": 2, "MFRotation": 4}.get(ftype)
    dtype = np.int64 if ftype == "MFInt32" else np.float64
    return np.zeros((0, width), dtype) if width else np.zeros(0, dtype)


def _wrap_default(default: Any, ftype: str) -> Any:
    if ftype.startswith("MF"):
        if ftype in ("MFString", "MFNode"):
            return list(default)
        return _empty_mf(ftype) if len(default) == 0 else np.asarray(default, dtype=np.float64)
    return default


_SF_WIDTH = {"SFFloat": 1, "SFTime": 1, "SFInt32": 1, "SFVec2f": 2, "SFVec3f": 3, "SFColor": 3, "SFRotation": 4}
_MF_WIDTH = {"MFFloat": 1, "MFTime": 1, "MFInt32": 1, "MFVec2f": 2, "MFVec3f": 3, "MFColor": 3, "MFRotation": 4}


def _found(f: Field) -> str:
    if f.kind == "numbers":
        n = len(f.value)
        return f"{n} number{'s' if n != 1 else ''}"
    if f.kind == "strings":
        return f"string {f.value[0]!r}" if len(f.value) == 1 else f"{len(f.value)} strings"
    if f.kind == "bools":
        return "TRUE/FALSE" if len(f.value) == 1 else f"{len(f.value)} booleans"
    if f.kind == "nodes":
        nodes = [n for n in f.value if n is not None]
        return f"node {nodes[0].type}" if len(f.value) == 1 and nodes else f"{len(f.value)} nodes"
    if f.kind == "is":
        return f"IS {f.value}"
    return "[]"


_SF_ONE = {
    "SFBool": ("bools", "TRUE or FALSE"),
    "SFString": ("strings", 'one "string"'),
    "SFNode": ("nodes", "one node or NULL"),
}
"""Single-valued types other than numbers: the parsed kind of their one (unbracketed) value, and what a
message says was expected."""
_MF_OF = {"MFString": ("strings", '"strings"'), "MFNode": ("nodes", "nodes")}
"""Multi-valued types other than numbers: the parsed kind of their values, and what was expected."""


def convert(f: Field, ftype: str, name: str, node: Node | None = None) -> Any:
    """Check a parsed field value against its VRML type and return it typed (see :meth:`Node.get`).

    Raises:
        ParseError: The value does not fit the type; names the field, the node and the location.
    """

    def bad(expected: str) -> ParseError:
        where = f" of {node.type}{_def_label(node)}" if node is not None else ""
        return ParseError(
            f"malformed field {name!r}{where}: expected {ftype} ({expected}), found {_found(f)} at {f.loc}"
        )

    if f.kind == "is":
        raise bad("a value; IS is only allowed inside a PROTO body")
    if ftype in _SF_WIDTH:
        w = _SF_WIDTH[ftype]
        if f.kind != "numbers" or len(f.value) != w or f.bracketed:
            raise bad(f"{w} number{'s' if w > 1 else ''}")
        if ftype == "SFInt32":
            v = f.value[0]
            if v != int(v):
                raise bad("an integer")
            return int(v)
        return float(f.value[0]) if w == 1 else tuple(float(x) for x in f.value)
    if ftype in _MF_WIDTH:
        w = _MF_WIDTH[ftype]
        if f.kind == "empty":
            return _empty_mf(ftype)
        if f.kind != "numbers":
            raise bad("numbers")
        arr = f.value
        if w > 1:
            if len(arr) % w:
                raise bad(f"a multiple of {w} numbers")
            arr = arr.reshape(-1, w)
        if ftype == "MFInt32":
            ints = arr.astype(np.int64)
            if not np.array_equal(ints, arr):
                raise bad("integers")
            return ints
        return arr
    if ftype in _SF_ONE:
        kind, expected = _SF_ONE[ftype]
        if f.kind != kind or len(f.value) != 1 or f.bracketed:
            raise bad(expected)
        return f.value[0]
    if ftype in _MF_OF:
        kind, expected = _MF_OF[ftype]
        if f.kind == "empty":
            return []
        if f.kind != kind:
            raise bad(expected)
        return [v for v in f.value if v is not None]  # an MFNode's NULL entries are dropped
    if ftype == "SFImage":
        if f.kind != "numbers":
            raise bad("width height components pixels")
        return f.value
    raise bad("a known VRML type")


def check_type(f: Field, ftype: str, name: str, node: Node | None = None) -> None:
    """Raise the :func:`convert` error if ``f`` does not fit ``ftype`` (IS references pass)."""
    if f.kind != "is":
        convert(f, ftype, name, node)


@dataclass
class Scene:
    """A parsed VRML file.

    Attributes:
        path: The file read.
        nodes: Top-level nodes in file order.
        protos: PROTO and EXTERNPROTO declarations by name (including the ones inherited from an
            including file, see :func:`parse_file`).
        defs: Top-level ``DEF`` names.
        routes: Number of ``ROUTE`` statements (parsed and ignored: a model has no behaviour).
        files: Every file read to build this scene (EXTERNPROTO targets included).
    """

    path: Path
    nodes: list[Node]
    protos: dict[str, Proto]
    defs: dict[str, Node]
    routes: int = 0
    files: list[Path] = field(default_factory=list)


class _Scope:
    """DEF names and PROTOs visible at one point (a file, or a PROTO body)."""

    def __init__(self, protos: dict[str, Proto], proto: Proto | None = None) -> None:
        self.protos = protos
        self.defs: dict[str, Node] = {}
        self.proto = proto  # set while parsing a PROTO body: IS references refer to it


class _Parser:
    def __init__(self, text: str, path: str, base_dir: Path | None, loader: _Loader | None) -> None:
        self.text = text
        self.path = path
        self.base_dir = base_dir
        self.loader = loader
        self.pos = 0
        self.n = len(text)
        self._lpos, self._lline = 0, 1  # last position asked for and its line (positions mostly increase)
        self.routes = 0
        self.files: list[Path] = []
        self._tok: tuple[str, str, int] | None = None
        self.depth = 0  # node nesting

    # ----------------------------------------------------------------- tokens
    def loc(self, pos: int) -> Loc:
        """Line and column of a position, counting newlines in C (``str.count``) from the last position."""
        text = self.text
        if pos >= self._lpos:
            line = self._lline + text.count("\n", self._lpos, pos)
        else:
            line = 1 + text.count("\n", 0, pos)
        self._lpos, self._lline = pos, line
        return Loc(self.path, line, pos - text.rfind("\n", 0, pos))

    def _scan(self) -> tuple[str, str, int]:
        text, pos = self.text, self.pos
        while True:
            if pos >= self.n:
                return ("eof", "", pos)
            m = _TOKEN.match(text, pos)
            if m is None:
                if text[pos] == '"':
                    raise ParseError(f"syntax error: unterminated string at {self.loc(pos)}")
                raise ParseError(f"syntax error: unexpected character {text[pos]!r} at {self.loc(pos)}")
            kind = m.lastgroup or ""
            if kind == "ws":
                pos = m.end()
                continue
            return (kind, m.group(), pos)

    def peek(self) -> tuple[str, str, int]:
        if self._tok is None:
            self._tok = self._scan()
        return self._tok

    def next(self) -> tuple[str, str, int]:
        tok = self.peek()
        self._tok = None
        self.pos = tok[2] + len(tok[1])
        return tok

    def expect(self, value: str, context: str) -> tuple[str, str, int]:
        tok = self.next()
        if tok[1] != value or tok[0] not in ("punct", "id"):
            raise ParseError(f"syntax error: expected {value!r} {context}, found {_show(tok)} at {self.loc(tok[2])}")
        return tok

    def expect_id(self, context: str) -> tuple[str, str, int]:
        tok = self.next()
        if tok[0] != "id":
            raise ParseError(f"syntax error: expected {context}, found {_show(tok)} at {self.loc(tok[2])}")
        return tok

    # -------------------------------------------------------------- statements
    def parse_scene(self, protos: dict[str, Proto]) -> tuple[list[Node], _Scope]:
        scope = _Scope(protos)
        nodes = self.statements(scope, end=None)
        return nodes, scope

    def statements(self, scope: _Scope, end: str | None) -> list[Node]:
        nodes: list[Node] = []
        while True:
            kind, val, pos = self.peek()
            if kind == "eof":
                if end is not None:
                    raise ParseError(f"syntax error: expected {end!r}, found end of file at {self.loc(pos)}")
                return nodes
            if end is not None and kind == "punct" and val == end:
                return nodes
            if kind == "id" and val in ("PROTO", "EXTERNPROTO"):
                self.proto_statement(scope)
            elif kind == "id" and val == "ROUTE":
                self.route_statement()
            else:
                node = self.node_statement(scope, context="a node, PROTO or ROUTE")
                if node is not None:
                    nodes.append(node)

    def route_statement(self) -> None:
        self.next()
        for part in ("node name", "'.'", "event name", "'TO'", "node name", "'.'", "event name"):
            tok = self.next()
            if part == "'.'" and tok[1] == ".":
                continue
            if part == "'TO'" and tok[1] == "TO":
                continue
            if part in ("node name", "event name") and tok[0] == "id":
                continue
            raise ParseError(f"syntax error in ROUTE: expected {part}, found {_show(tok)} at {self.loc(tok[2])}")
        self.routes += 1

    def proto_statement(self, scope: _Scope) -> None:
        kind_tok = self.next()
        external = kind_tok[1] == "EXTERNPROTO"
        name_tok = self.expect_id("a PROTO name")
        name = name_tok[1]
        self.expect("[", f"to open the interface of PROTO {name}")
        decls: dict[str, FieldDecl] = {}
        while True:
            tok = self.next()
            if tok[1] == "]" and tok[0] == "punct":
                break
            if tok[0] != "id" or tok[1] not in ("field", "exposedField", "eventIn", "eventOut"):
                raise ParseError(
                    f"syntax error in PROTO {name} interface: expected field, exposedField, eventIn, eventOut "
                    f"or ']', found {_show(tok)} at {self.loc(tok[2])}"
                )
            access = tok[1]
            type_tok = self.expect_id("a field type")
            if type_tok[1] not in FIELD_TYPES:
                raise ParseError(
                    f"unknown field type {type_tok[1]!r} in PROTO {name} at {self.loc(type_tok[2])}; "
                    f"types: {', '.join(sorted(FIELD_TYPES))}"
                )
            fname = self.expect_id("a field name")[1]
            default = None
            if not external and access in ("field", "exposedField"):
                default = self.value(scope, fname)
                check_type(default, type_tok[1], fname)
            decls[fname] = FieldDecl(access, type_tok[1], fname, default, self.loc(tok[2]))
        loc = self.loc(kind_tok[2])
        if external:
            urls = self.value(scope, "url")
            if urls.kind != "strings":
                raise ParseError(
                    f"malformed EXTERNPROTO {name}: expected url strings, found {_found(urls)} at {urls.loc}"
                )
            scope.protos = {**scope.protos, name: self.resolve_externproto(name, decls, urls.value, loc)}
            return
        self.expect("{", f"to open the body of PROTO {name}")
        proto = Proto(name, decls, [], loc)
        body_scope = _Scope(dict(scope.protos), proto)
        proto.body = self.statements(body_scope, end="}")
        self.next()
        if not proto.body:
            raise ParseError(f"PROTO {name} has an empty body at {loc}")
        scope.protos = {**scope.protos, name: proto}

    def resolve_externproto(self, name: str, decls: dict[str, FieldDecl], urls: list[str], loc: Loc) -> Proto:
        tried = []
        for url in urls:
            file_part, _, frag = url.partition("#")
            path = _resolve_url(file_part, self.base_dir)
            if path is None:
                tried.append(f"{url} (not a local file)")
                continue
            tried.append(str(path))
            if self.loader is not None:
                self.loader.confine(path, f"EXTERNPROTO {name} at {loc}")
            if not path.is_file() or self.loader is None:
                continue
            scene = self.loader.load(path, {})
            self.files.extend(scene.files)
            target = scene.protos.get(frag or name)
            if target is None:
                raise ParseError(
                    f"EXTERNPROTO {name} at {loc}: PROTO {frag or name!r} not found in {path}; "
                    f"it declares: {', '.join(scene.protos) or 'none'}"
                )
            return Proto(name, {**{k: v for k, v in target.fields.items()}}, target.body, target.loc)
        raise ParseError(f"EXTERNPROTO {name} at {loc}: no url can be read; tried: {', '.join(tried) or 'none'}")

    def node_statement(self, scope: _Scope, context: str) -> Node | None:
        kind, val, pos = self.next()
        if kind == "id" and val == "DEF":
            name = self.expect_id("a name after DEF")[1]
            node = self.node(scope, self.expect_id("a node type after DEF " + name))
            node.def_name = name
            scope.defs[name] = node
            return node
        if kind == "id" and val == "USE":
            name_tok = self.expect_id("a name after USE")
            used = scope.defs.get(name_tok[1])
            if used is None:
                known = ", ".join(sorted(scope.defs)) or "none"
                raise ParseError(
                    f"USE of undefined name {name_tok[1]!r} at {self.loc(name_tok[2])}; "
                    f"names DEFined before this point: {known}"
                )
            return used
        if kind == "id" and val == "NULL":
            return None
        if kind == "id":
            return self.node(scope, (kind, val, pos))
        raise ParseError(f"syntax error: expected {context}, found {_show((kind, val, pos))} at {self.loc(pos)}")

    def node(self, scope: _Scope, type_tok: tuple[str, str, int]) -> Node:
        tname, tpos = type_tok[1], type_tok[2]
        loc = self.loc(tpos)
        proto = scope.protos.get(tname)
        if proto is None and tname not in STANDARD_NODES:
            declared = ", ".join(sorted(scope.protos)) or "none"
            raise ParseError(
                f"unknown node type or PROTO {tname!r} at {loc}; PROTOs declared before this point: {declared}"
            )
        self.expect("{", f"after node type {tname}")
        self.depth += 1
        if self.depth > MAX_NESTING:
            raise ParseError(f"nodes nested more than {MAX_NESTING} deep at {loc} ({tname})")
        try:
            return self._node_body(scope, tname, loc, proto)
        finally:
            self.depth -= 1

    def _node_body(self, scope: _Scope, tname: str, loc: Loc, proto: Proto | None) -> Node:
        node = Node(tname, {}, loc, proto=proto, base_dir=self.base_dir)
        if tname == "Inline":
            node.visible = scope.protos
        spec = NODE_FIELDS.get(tname) if proto is None else None
        while True:
            kind, val, pos = self.peek()
            if kind == "punct" and val == "}":
                self.next()
                return node
            if kind == "id" and val in ("PROTO", "EXTERNPROTO"):
                self.proto_statement(scope)
                continue
            if kind == "id" and val == "ROUTE":
                self.route_statement()
                continue
            if kind != "id":
                raise ParseError(
                    f"syntax error: expected a field name or '}}' in {tname}, found {_show((kind, val, pos))} "
                    f"at {self.loc(pos)}"
                )
            self.next()
            if tname == "Script" and val in ("field", "exposedField", "eventIn", "eventOut"):
                self.expect_id("a field type")
                fname = self.expect_id("a field name")[1]
                if val == "field":
                    self.value(scope, fname)
                continue
            fname = val
            ftype: str | None = None
            if proto is not None:
                decl = proto.fields.get(fname)
                if decl is None:
                    raise ParseError(
                        f"unknown field {fname!r} for PROTO {tname} at {self.loc(pos)}; "
                        f"fields: {', '.join(proto.fields)}"
                    )
                ftype = decl.type
            elif spec is not None:
                if fname not in spec:
                    raise ParseError(
                        f"unknown field {fname!r} for node {tname} at {self.loc(pos)}; "
                        f"fields: {', '.join(sorted(spec))}"
                    )
                ftype = spec[fname][0]
            if fname in node.fields:
                raise ParseError(
                    f"field {fname!r} of {tname} given twice at {self.loc(pos)} (first at {node.fields[fname].loc})"
                )
            f = self.value(scope, fname)
            if ftype is not None:
                check_type(f, ftype, fname, node)
            if f.kind == "is" and scope.proto is not None and f.value not in scope.proto.fields:
                raise ParseError(
                    f"{fname} IS {f.value}: PROTO {scope.proto.name} has no field {f.value!r} at {f.loc}; "
                    f"fields: {', '.join(scope.proto.fields)}"
                )
            node.fields[fname] = f

    # ------------------------------------------------------------------ values
    def value(self, scope: _Scope, fname: str) -> Field:
        kind, val, pos = self.peek()
        loc = self.loc(pos)
        if kind == "id" and val == "IS":
            self.next()
            if scope.proto is None:
                raise ParseError(f"IS outside a PROTO body for field {fname!r} at {loc}")
            return Field("is", self.expect_id("an interface field name after IS")[1], loc)
        if kind == "punct" and val == "[":
            m = _NUM_LIST.match(self.text, pos)
            if m is not None:
                body = m.group(1)
                self._tok = None
                self.pos = m.end()
                if not body.strip(" \t\r\n,"):
                    return Field("empty", [], loc, bracketed=True)
                return Field("numbers", self._numbers(body, pos + 1), loc, bracketed=True)
            self.next()
            items: list[Any] = []
            kinds: set[str] = set()
            while True:
                kind, val, p = self.peek()
                if kind == "punct" and val == "]":
                    self.next()
                    break
                if kind == "eof":
                    raise ParseError(f"syntax error: expected ']' to close the list opened at {loc}, found end of file")
                item = self.single(scope, fname)
                kinds.add(item.kind)
                if len(kinds) > 1:
                    raise ParseError(
                        f"malformed field {fname!r}: a list mixes {' and '.join(sorted(kinds))} at {self.loc(p)}"
                    )
                items.extend(item.value)
            if not items:
                return Field("empty", [], loc, bracketed=True)
            (k,) = kinds
            value = np.asarray(items, dtype=np.float64) if k == "numbers" else items
            return Field(k, value, loc, bracketed=True)
        return self.single(scope, fname)

    def single(self, scope: _Scope, fname: str) -> Field:
        kind, val, pos = self.peek()
        loc = self.loc(pos)
        if kind == "num":
            start = pos
            vals = []
            while kind == "num":
                self.next()
                vals.append(val)
                kind, val, pos = self.peek()
            return Field("numbers", self._numbers(" ".join(vals), start), loc)
        if kind == "str":
            self.next()
            return Field("strings", [_unescape(val)], loc)
        if kind == "id" and val in ("TRUE", "FALSE"):
            self.next()
            return Field("bools", [val == "TRUE"], loc)
        if kind == "id" and (val in ("DEF", "USE", "NULL") or self._is_node_start()):
            return Field("nodes", [self.node_statement(scope, "a node")], loc)
        raise ParseError(
            f"syntax error: expected a value for field {fname!r}, found {_show((kind, val, pos))} at {loc}"
        )

    def _is_node_start(self) -> bool:
        """True if the peeked identifier is followed by '{' (a node), without consuming anything."""
        kind, val, pos = self.peek()
        m = _TOKEN.match(self.text, pos + len(val))
        while m is not None and m.lastgroup == "ws":
            m = _TOKEN.match(self.text, m.end())
        return m is not None and m.group() == "{"

    def _numbers(self, body: str, pos: int) -> np.ndarray:
        parts = body.replace(",", " ").split()
        try:
            return np.array(parts, dtype=np.float64)
        except ValueError:
            pass
        out = np.empty(len(parts))
        for i, p in enumerate(parts):
            try:
                out[i] = float(int(p, 16)) if p.lower().lstrip("+-").startswith("0x") else float(p)
            except ValueError:
                off = body.find(p)
                raise ParseError(f"syntax error: malformed number {p!r} at {self.loc(pos + max(off, 0))}") from None
        return out


def _show(tok: tuple[str, str, int]) -> str:
    kind, val, _ = tok
    if kind == "eof":
        return "end of file"
    if kind == "num":
        return f"number {val}"
    if kind == "str":
        return f"string {val}"
    return repr(val)


def _unescape(s: str) -> str:
    return re.sub(r"\\(.)", r"\1", s[1:-1])


def _resolve_url(url: str, base_dir: Path | None) -> Path | None:
    if url.startswith("file://"):
        url = url[len("file://") :]
    if "://" in url or not url:
        return None
    p = Path(url)
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    return p


class _Loader:
    """Parses files once each (Inline targets are often shared), keyed by path and inherited PROTOs.

    ``roots``: the folders an Inline or EXTERNPROTO target must lie in (None: anywhere, what
    ``--allow-outside-paths`` asks for)."""

    def __init__(self, roots: tuple[Path, ...] | None = None) -> None:
        self.cache: dict[tuple[Path, tuple[int, ...]], Scene] = {}
        self.stack: list[Path] = []
        self.bytes_read = 0
        self.roots = roots

    def confine(self, path: Path, what: str) -> None:
        """Refuse ``path`` (named by ``what``, e.g. "Inline at line 3, column 1 in x.wrl") when it lies
        outside the model's folders. The file is not opened: an Inline may name any file. A refused
        Inline or EXTERNPROTO is an error, not a warning: it may hold joints, and a model without them
        would be a different robot."""
        if self.roots is None or inside_any(path, self.roots) is not None:
            return
        raise ParseError(
            f"{what}: {os.path.normpath(os.path.abspath(path))} lies outside the model's folder "
            f"({', '.join(map(str, self.roots))}); it is not read (--allow-outside-paths allows it)"
        )

    def load(self, path: Path, protos: dict[str, Proto]) -> Scene:
        path = path.resolve()
        key = (path, tuple(sorted(id(p) for p in protos.values())))
        if key in self.cache:
            return self.cache[key]
        if path in self.stack:
            chain = " -> ".join(str(p) for p in [*self.stack, path])
            raise ParseError(f"Inline/EXTERNPROTO cycle: {chain}")
        text = self._read(path)
        self.stack.append(path)
        try:
            scene = _parse_text(text, str(path), path.parent, self, protos)
        finally:
            self.stack.pop()
        scene.path = path
        self.cache[key] = scene
        return scene

    def _read(self, path: Path) -> str:
        """The text of a VRML file: a regular file within the size bounds whose first bytes are the VRML97
        header. Nothing of a file that is not VRML is read beyond its first bytes, nor shown."""
        try:
            st = path.stat()
        except FileNotFoundError:
            raise ParseError(f"VRML file not found: {path}") from None
        except OSError as e:
            raise ParseError(f"cannot read the VRML file ({e.strerror}): {path}") from None

        if not stat.S_ISREG(st.st_mode):
            raise ParseError(f"not a regular file (a VRML model is a .wrl file): {path}")
        if st.st_size > MAX_FILE_BYTES:
            raise ParseError(
                f"VRML file too large: {st.st_size} bytes, over the {MAX_FILE_BYTES // 2**20} MiB a model file may "
                f"have: {path}"
            )
        if self.bytes_read + st.st_size > MAX_MODEL_BYTES:
            raise ParseError(
                f"the model's VRML files exceed {MAX_MODEL_BYTES // 2**20} MiB together "
                f"({self.bytes_read} bytes read before this one): {path}"
            )
        try:
            with open(path, "rb") as f:
                head = f.read(64)
                _check_header(head.removeprefix(b"\xef\xbb\xbf"), str(path))
                data = head + f.read(MAX_FILE_BYTES + 1 - len(head))
        except OSError as e:
            raise ParseError(f"cannot read the VRML file ({e.strerror}): {path}") from None
        if len(data) > MAX_FILE_BYTES:  # it grew since stat
            raise ParseError(f"VRML file too large: over {MAX_FILE_BYTES // 2**20} MiB: {path}")
        self.bytes_read += len(data)
        try:
            return data.decode("utf-8", errors="strict")
        except UnicodeDecodeError as e:
            raise ParseError(f"VRML file is not UTF-8 text (byte {e.start}): {path}") from None


def _check_header(head: bytes, label: str) -> None:
    """The first line must be the VRML97 header. The message never quotes a file that is not VRML (an
    Inline may name any file: ``/etc/passwd``); a VRML 1.0 header, which is VRML, is named."""
    if head.startswith(b"#VRML V2.0"):
        return
    check_not_lfs_pointer(label, head)
    if head.startswith(b"#VRML V1.0"):
        raise ParseError(f"a VRML 1.0 file (its first line is '#VRML V1.0 ...'); VRML97 (V2.0) is read: {label}")
    raise ParseError(f"not a VRML97 file: the first line does not start with '#VRML V2.0': {label}")


def _parse_text(
    text: str, label: str, base_dir: Path | None, loader: _Loader | None, protos: dict[str, Proto]
) -> Scene:
    text = text.removeprefix("\ufeff")
    _check_header(text[:64].encode("utf-8", "replace"), label)
    p = _Parser(text, label, base_dir, loader)
    nodes, scope = p.parse_scene(dict(protos))
    return Scene(Path(label), nodes, scope.protos, scope.defs, p.routes, [Path(label), *p.files])


def parse_string(text: str, *, path: str = "<string>", base_dir: Path | None = None) -> Scene:
    """Parse VRML97 text.

    Args:
        text: The file content, starting with ``#VRML V2.0 utf8``.
        path: Label used in error messages.
        base_dir: Directory that relative EXTERNPROTO urls resolve against; EXTERNPROTO targets must lie
            in its model folders (see :func:`~impactlog.robot.meshes.model_folders`).

    Raises:
        ParseError: Syntax error, unknown node type or PROTO, malformed field; with line and column.
    """
    roots = model_folders(Path(base_dir) / "_") if base_dir is not None else None
    return _parse_text(text, path, base_dir, _Loader(roots), {})


def parse_file(path: str | Path, *, protos: dict[str, Proto] | None = None, loader: Any = None) -> Scene:
    """Parse a VRML97 file.

    Args:
        path: The ``.wrl`` file.
        protos: PROTOs visible from the start (an ``Inline``'d file sees its includer's PROTOs: OpenHRP
            model parts are often written against the main file's declarations).
        loader: Internal cache shared across the files of one model (:func:`new_loader`); without one,
            EXTERNPROTO targets must lie in the file's model folders.

    Raises:
        ParseError: Missing file, syntax error, unknown PROTO, malformed field, a target outside the
            model's folders; with line and column.
    """
    loader = loader if loader is not None else _Loader(model_folders(Path(path)))
    return loader.load(Path(path), protos or {})


def new_loader(roots: tuple[Path, ...] | None = None) -> Any:
    """A file cache to share between :func:`parse_file` calls of one model; Inline and EXTERNPROTO
    targets must lie inside ``roots`` (None: anywhere)."""
    return _Loader(roots)


def resolve_url(url: str, base_dir: Path | None) -> Path | None:
    """A local path for an ``Inline``/``EXTERNPROTO`` url (None for network urls)."""
    return _resolve_url(url, base_dir)
