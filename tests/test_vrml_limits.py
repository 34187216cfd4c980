"""Issue 16 item 7: hostile VRML. Inline chains and self-inclusion, deep nesting and huge files are
refused with a clear error (no RecursionError, nothing read whole); an error never shows the content
of a file that is not VRML; absurd or non-finite masses and inertias are refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_vrml import PROTOS  # tests/ is on sys.path (rootdir-less tests)

from impactlog.errors import ParseError
from impactlog.robot.vrml import parser as vrml_parser
from impactlog.robot.vrml import read_vrml

SEG = "Segment { mass 1 momentsOfInertia [ 0.01 0 0 0 0.01 0 0 0 0.01 ] }"


def _robot(path: Path, inside: str, segment: str = SEG) -> Path:
    """A one-joint Humanoid whose waist link holds ``inside`` (an Inline...)."""
    path.write_text(
        PROTOS + 'DEF R Humanoid { humanoidBody [ DEF WAIST Joint { jointType "free" children [\n'
        f"  {segment}\n  {inside}\n"
        '  DEF J0 Joint { jointType "rotate" jointAxis 0 1 0 jointId 0 children ' + SEG + " }\n] } ] }\n"
    )
    return path


def _part(path: Path, inside: str = "") -> Path:
    path.write_text(f"#VRML V2.0 utf8\nTransform {{ children [ {inside} ] }}\n")
    return path


def test_self_inclusion_is_an_inline_cycle(tmp_path: Path) -> None:
    main = _robot(tmp_path / "main.wrl", 'Inline { url "main.wrl" }')
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    msg = str(e.value)
    assert msg.startswith(f"Inline cycle: {main.resolve()} -> {main.resolve()} (the Inline is at line ")
    assert msg.endswith(f"in {main.resolve()})")


def test_inline_cycle_through_two_files_and_at_the_top_level(tmp_path: Path) -> None:
    a, b = tmp_path / "a.wrl", tmp_path / "b.wrl"
    _part(a, 'Inline { url "b.wrl" }')
    _part(b, 'Inline { url "a.wrl" }')
    main = _robot(tmp_path / "main.wrl", 'Inline { url "a.wrl" }')
    with pytest.raises(ParseError, match=re.escape(f"Inline cycle: {a.resolve()} -> {b.resolve()} -> {a.resolve()}")):
        read_vrml(main)
    top = tmp_path / "top.wrl"  # no Humanoid: the search for one goes through the Inlines
    top.write_text('#VRML V2.0 utf8\nInline { url "top.wrl" }\n')
    with pytest.raises(ParseError, match=re.escape(f"Inline cycle: {top.resolve()} -> {top.resolve()}")):
        read_vrml(top)


def test_inline_chain_depth_limit(tmp_path: Path) -> None:
    n = 20
    for i in range(n):
        _part(tmp_path / f"p{i}.wrl", f'Inline {{ url "p{i + 1}.wrl" }}' if i + 1 < n else "")
    main = _robot(tmp_path / "main.wrl", 'Inline { url "p0.wrl" }')
    with pytest.raises(ParseError, match=r"^Inlines nested more than 16 files deep: .*main\.wrl -> .*p0\.wrl -> "):
        read_vrml(main)
    (tmp_path / "p10.wrl").write_text("#VRML V2.0 utf8\n")  # a chain of 10 is fine
    assert read_vrml(main).name == "R"


def test_deep_nesting_in_one_file(tmp_path: Path) -> None:
    deep = "Transform { children [ " * 200 + "]}" * 200
    main = _robot(tmp_path / "main.wrl", deep)
    with pytest.raises(
        ParseError, match=r"^nodes nested more than 150 deep at line \d+, column \d+ in .*main\.wrl \(Transform\)$"
    ):
        read_vrml(main)
    main = _robot(tmp_path / "main.wrl", "Transform { children [ " * 100 + "]}" * 100)
    assert read_vrml(main).name == "R"


@pytest.mark.parametrize("target", ["secret.txt", "bin.dat"])
def test_inline_of_a_file_that_is_not_vrml_is_not_shown(tmp_path: Path, target: str) -> None:
    """As an Inline of /etc/passwd or /proc/self/environ: the message names the file, never its text."""
    (tmp_path / "secret.txt").write_text("root:x:0:0:TOPSECRET:/root:/bin/bash\n")
    (tmp_path / "bin.dat").write_bytes(b"\x00\x01TOPSECRET\xff" * 10)
    main = _robot(tmp_path / "main.wrl", f'Inline {{ url "{target}" }}')
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    where = str((tmp_path / target).resolve())
    msg = str(e.value)
    assert msg == f"not a VRML97 file: the first line does not start with '#VRML V2.0': {where}"
    assert "TOPSECRET" not in msg.replace(where, "") and "root:" not in msg


def test_inline_of_a_device_or_an_lfs_pointer(tmp_path: Path) -> None:
    main = _robot(tmp_path / "main.wrl", 'Inline { url "/dev/zero" }')
    with pytest.raises(ParseError, match=r"^not a regular file \(a VRML model is a \.wrl file\): /dev/zero$"):
        read_vrml(main, allow_outside_paths=True)  # outside the model's folder: refused before this without the flag
    (tmp_path / "part.wrl").write_text("version https://git-lfs.github.com/spec/v1\noid sha256:00\nsize 9\n")
    main = _robot(tmp_path / "main.wrl", 'Inline { url "part.wrl" }')
    with pytest.raises(ParseError, match=r"^a Git LFS pointer, not the file: run git lfs pull: .*part\.wrl$"):
        read_vrml(main)


def test_size_bounds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A file over the bound is refused from its size, before it is read; so is a model whose files
    together exceed theirs. (The bounds are lowered here to keep the test small.)"""
    big = _part(tmp_path / "big.wrl", "Shape { }" * 500)
    main = _robot(tmp_path / "main.wrl", 'Inline { url "big.wrl" }')
    monkeypatch.setattr(vrml_parser, "MAX_FILE_BYTES", 4096)
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    assert str(e.value) == (
        f"VRML file too large: {big.stat().st_size} bytes, over the 0 MiB a model file may have: {big.resolve()}"
    )
    monkeypatch.setattr(vrml_parser, "MAX_FILE_BYTES", 1 << 20)
    monkeypatch.setattr(vrml_parser, "MAX_MODEL_BYTES", main.stat().st_size + 1000)
    with pytest.raises(ParseError, match=r"^the model's VRML files exceed 0 MiB together \(\d+ bytes read before"):
        read_vrml(main)


@pytest.mark.parametrize(
    ("segment", "message"),
    [
        ("DEF S Segment { mass 1e400 }", "malformed field 'mass' of Segment 'S': inf kg is not a plausible mass"),
        ("DEF S Segment { mass 2e6 }", "malformed field 'mass' of Segment 'S': 2000000.0 kg is not a plausible mass"),
        (
            "DEF S Segment { mass 1 centerOfMass 0 0 1e400 }",
            "malformed field 'centerOfMass' of Segment 'S': [0.0, 0.0, inf] is not a plausible centre of mass",
        ),
        (
            "DEF S Segment { mass 1 momentsOfInertia [ 1e30 0 0 0 1 0 0 0 1 ] }",
            "malformed field 'momentsOfInertia' of Segment 'S': [1e+30, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] "
            "is not a plausible inertia",
        ),
        (
            "DEF S Segment { mass 1 momentsOfInertia [ -0.1 0 0 0 0.1 0 0 0 0.1 ] }",
            "malformed field 'momentsOfInertia' of Segment 'S': not positive semi-definite "
            "(principal moments [-0.1, 0.1, 0.1])",
        ),
    ],
)
def test_absurd_mass_properties_refused(tmp_path: Path, segment: str, message: str) -> None:
    main = _robot(tmp_path / "main.wrl", "", segment=segment)
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    assert str(e.value).startswith(message) and re.search(r"at line \d+, column \d+ in .*main\.wrl$", str(e.value))
