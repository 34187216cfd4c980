"""Tests of the VRML97 syntax layer (impactlog.robot.vrml.parser): tokens, values, PROTOs, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from checks import message_of
from hypothesis import given, settings
from hypothesis import strategies as st

from impactlog.errors import ParseError
from impactlog.robot.vrml.parser import parse_file, parse_string

H = "#VRML V2.0 utf8\n"


def test_values_and_tokens() -> None:
    """Comments, commas, strings with escapes, hex ints, booleans, NULL, signs and exponents."""
    s = parse_string(
        H
        + """# comment
WorldInfo { title "a \\"quoted\\" # not a comment" info [ "x", "y" ] }
Transform { translation -1,+2.5 3e-1  # trailing comment
  children [ Shape { geometry IndexedFaceSet { coordIndex [ 0x1F 1 -1 ] solid FALSE } } ] }
Shape { appearance NULL }
"""
    )
    info, tr, shape = s.nodes
    assert info.fields["title"].value == ['a "quoted" # not a comment']
    assert info.fields["info"].value == ["x", "y"]
    assert tr.get("translation") == (-1.0, 2.5, 0.3)
    ifs = tr.get("children")[0].get("geometry")
    np.testing.assert_array_equal(ifs.get("coordIndex"), [31, 1, -1])
    assert ifs.get("solid") is False and ifs.get("ccw") is True
    assert shape.get("appearance") is None
    assert tr.loc.line == 4 and tr.loc.col == 1


def test_defaults_from_proto_interface() -> None:
    """A PROTO instance's missing fields come from the interface defaults, typed."""
    s = parse_string(
        H + 'PROTO P [ exposedField SFVec3f v 1 2 3 field MFFloat f [ 4 5 ] field SFString s "x" ] { Group { } }\n'
        "P { f 7 }\n"
    )
    (p,) = s.nodes
    assert p.proto is not None and p.proto.name == "P"
    assert p.get("v") == (1.0, 2.0, 3.0)
    np.testing.assert_array_equal(p.get("f"), [7.0])
    assert p.get("s") == "x"


def test_def_use_shares_the_node() -> None:
    """USE gives the very node that DEF named."""
    s = parse_string(H + "DEF A Material { diffuseColor 1 0 0 }\nShape { appearance Appearance { material USE A } }\n")
    mat, shape = s.nodes
    assert shape.get("appearance").get("material") is mat
    assert s.defs["A"] is mat


def test_def_redefined_later_use_takes_the_last() -> None:
    """A name DEFined twice (OpenHRP's sample1.wrl does it) refers to the latest DEF from then on."""
    s = parse_string(
        H + "DEF A Material { diffuseColor 1 0 0 }\nShape { appearance Appearance { material USE A } }\n"
        "DEF A Material { diffuseColor 0 1 0 }\nShape { appearance Appearance { material USE A } }\n"
    )
    first, second = s.nodes[1], s.nodes[3]
    assert first.get("appearance").get("material").get("diffuseColor") == (1.0, 0.0, 0.0)
    assert second.get("appearance").get("material").get("diffuseColor") == (0.0, 1.0, 0.0)


def test_routes_and_script_are_skipped() -> None:
    """ROUTE statements are counted, Script declarations parsed, neither fails."""
    s = parse_string(
        H + 'DEF T TimeSensor { }\nDEF S Script { eventIn SFTime t field SFFloat k 2 url "x.js" }\n'
        "ROUTE T.time TO S.t\n"
    )
    assert s.routes == 1 and [n.type for n in s.nodes] == ["TimeSensor", "Script"]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), min_size=0, max_size=30))
def test_number_list_fast_and_slow_paths_agree(values: list[float]) -> None:
    """A numeric list reads the same through numpy's fast path and the token loop (a comment forces it)."""
    text = " ".join(repr(v) for v in values)
    proto = "PROTO P [ field MFFloat f [ ] ] { Group { } }\n"
    fast = parse_string(H + proto + f"P {{ f [ {text} ] }}\n").nodes[0]
    slow = parse_string(H + proto + f"P {{ f [ # c\n {text} ] }}\n").nodes[0]
    assert fast.fields["f"].kind == slow.fields["f"].kind == ("numbers" if values else "empty")
    np.testing.assert_array_equal(fast.get("f"), np.array(values))
    np.testing.assert_array_equal(slow.get("f"), np.array(values))


ERRORS = [
    (
        "Transform {\n  children [ Shape { geometry Box { size 1 1 1 } ]\n}\n",
        "syntax error: expected a field name or '}' in Shape, found ']' at line 3, column 50 in <string>",
    ),
    ("Transform { translation 0 0 1\n", "syntax error: expected a field name or '}' in Transform, found end of file "
     "at line 3, column 1 in <string>"),
    ("Group { children [ Shape { } \n", "syntax error: expected ']' to close the list opened at line 2, column 18 "
     "in <string>, found end of file"),
    ("Transform { translation 0 0 1 } }\n", "syntax error: expected a node, PROTO or ROUTE, found '}' at line 2, "
     "column 33 in <string>"),
    ('WorldInfo { title "abc }\n', "syntax error: unterminated string at line 2, column 19 in <string>"),
    ("Transform { translation 0 0 \\1 }\n",
     "syntax error: unexpected character '\\\\' at line 2, column 29 in <string>"),
    ("Joint { }\n", "unknown node type or PROTO 'Joint' at line 2, column 1 in <string>; PROTOs declared before this "
     "point: none"),
    ("PROTO Segment [ ] { Group { } }\nSegment { }\nJoitn { }\n", "unknown node type or PROTO 'Joitn' at line 4, "
     "column 1 in <string>; PROTOs declared before this point: Segment"),
    ("Transform { translaton 0 0 1 }\n", "unknown field 'translaton' for node Transform at line 2, column 13 in "
     "<string>; fields: addChildren, bboxCenter, bboxSize, center, children, removeChildren, rotation, scale, "
     "scaleOrientation, translation"),
    ("PROTO P [ field SFFloat mass 0 ] { Group { } }\nP { masss 1 }\n", "unknown field 'masss' for PROTO P at "
     "line 3, column 5 in <string>; fields: mass"),
    ("Transform { translation 0 1 }\n", "malformed field 'translation' of Transform: expected SFVec3f (3 numbers), "
     "found 2 numbers at line 2, column 25 in <string>"),
    ("Transform { rotation [ 0 0 1 0 ] }\n", "malformed field 'rotation' of Transform: expected SFRotation "
     "(4 numbers), found 4 numbers at line 2, column 22 in <string>"),
    ('Material { transparency "half" }\n', "malformed field 'transparency' of Material: expected SFFloat (1 number), "
     "found string 'half' at line 2, column 25 in <string>"),
    ("IndexedFaceSet { solid 0 }\n", "malformed field 'solid' of IndexedFaceSet: expected SFBool (TRUE or FALSE), "
     "found 1 number at line 2, column 24 in <string>"),
    ("IndexedFaceSet { coordIndex [ 0 1.5 2 ] }\n", "malformed field 'coordIndex' of IndexedFaceSet: expected "
     "MFInt32 (integers), found 3 numbers at line 2, column 29 in <string>"),
    ("Coordinate { point [ 0 0 0 1 ] }\n", "malformed field 'point' of Coordinate: expected MFVec3f (a multiple of "
     "3 numbers), found 4 numbers at line 2, column 20 in <string>"),
    ("Shape { geometry Box { } appearance 3 }\n", "malformed field 'appearance' of Shape: expected SFNode (one node "
     "or NULL), found 1 number at line 2, column 37 in <string>"),
    ("Group { children [ Box { } 1 ] }\n", "malformed field 'children': a list mixes nodes and numbers at line 2, "
     "column 28 in <string>"),
    ("Shape { appearance USE APP }\n", "USE of undefined name 'APP' at line 2, column 24 in <string>; names DEFined "
     "before this point: none"),
    ("Box { size 1 1 1 size 2 2 2 }\n", "field 'size' of Box given twice at line 2, column 18 in <string> (first at "
     "line 2, column 12 in <string>)"),
    ("Transform { translation IS t }\n", "IS outside a PROTO body for field 'translation' at line 2, column 25 in "
     "<string>"),
    ("PROTO P [ field SFVec3f t 0 0 0 ] { Transform { translation IS s } }\n", "translation IS s: PROTO P has no "
     "field 's' at line 2, column 61 in <string>; fields: t"),
    ("PROTO P [ field SFVec2d t 0 0 ] { Group { } }\n", "unknown field type 'SFVec2d' in PROTO P at line 2, column 17 "
     "in <string>; types: MFColor, MFFloat, MFInt32, MFNode, MFRotation, MFString, MFTime, MFVec2f, MFVec3f, SFBool, "
     "SFColor, SFFloat, SFImage, SFInt32, SFNode, SFRotation, SFString, SFTime, SFVec2f, SFVec3f"),
    ("PROTO P [ field SFVec3f t 0 0 ] { Group { } }\n", "malformed field 't': expected SFVec3f (3 numbers), found "
     "2 numbers at line 2, column 27 in <string>"),
    ("ROUTE A.b FROM C.d\n", "syntax error in ROUTE: expected 'TO', found 'FROM' at line 2, column 11 in <string>"),
    ("Transform { translation 0 0 1e }\n", "unknown field 'e' for node Transform at line 2, column 30 in <string>; "
     "fields: addChildren, bboxCenter, bboxSize, center, children, removeChildren, rotation, scale, "
     "scaleOrientation, translation"),
]  # fmt: skip


@pytest.mark.parametrize(("body", "message"), ERRORS)
def test_syntax_errors(body: str, message: str) -> None:
    """Every syntax or field error names the line and column, what was expected and what was found."""
    assert message_of(ParseError, parse_string, H + body) == message


def test_not_vrml97(tmp_path: Path) -> None:
    """A file without the VRML97 header (e.g. VRML 1.0) is refused, naming the version found."""
    p = tmp_path / "old.wrl"
    p.write_text("#VRML V1.0 ascii\nSeparator { }\n")
    assert message_of(ParseError, parse_file, p) == (
        f"a VRML 1.0 file (its first line is '#VRML V1.0 ...'); VRML97 (V2.0) is read: {p.resolve()}"
    )


def test_missing_file_and_externproto(tmp_path: Path) -> None:
    """A missing file, and an EXTERNPROTO whose urls all fail, say what was tried."""
    missing = tmp_path / "nope.wrl"
    assert message_of(ParseError, parse_file, missing) == f"VRML file not found: {missing.resolve()}"
    p = tmp_path / "m.wrl"
    p.write_text(H + 'EXTERNPROTO G [ field SFFloat x ] [ "a.wrl#G" "http://x/y.wrl#G" ]\n')
    assert message_of(ParseError, parse_file, p) == (
        f"EXTERNPROTO G at line 2, column 1 in {p.resolve()}: no url can be read; tried: "
        f"{tmp_path.resolve() / 'a.wrl'}, http://x/y.wrl#G (not a local file)"
    )
    (tmp_path / "a.wrl").write_text(H + "PROTO H [ ] { Group { } }\n")
    assert message_of(ParseError, parse_file, p) == (
        f"EXTERNPROTO G at line 2, column 1 in {p.resolve()}: PROTO 'G' not found in "
        f"{(tmp_path / 'a.wrl').resolve()}; it declares: H"
    )


def test_externproto_resolves(tmp_path: Path) -> None:
    """EXTERNPROTO takes the interface defaults and body of the PROTO in the other file."""
    (tmp_path / "lib.wrl").write_text(H + "PROTO G [ field SFFloat x 2.5 ] { Group { } }\n")
    p = tmp_path / "m.wrl"
    p.write_text(H + 'EXTERNPROTO G [ field SFFloat x ] "lib.wrl#G"\nG { }\n')
    s = parse_file(p)
    assert s.nodes[0].get("x") == 2.5
    assert [f.name for f in s.files] == ["m.wrl", "lib.wrl"]
