"""Issue 16 item 8 for VRML: Inline and EXTERNPROTO targets stay inside the model's folders.

A model's own parts (a sub-folder, the parent of a ``models/`` folder, its package tree) load as
before; a target outside (``../..``, an absolute path, ``file://``) is an error naming the Inline or
EXTERNPROTO, the file and the folders allowed, and the file is never opened (checked with a Python
audit hook, a second route that sees every ``open`` the process makes); ``--allow-outside-paths``
(``allow_outside_paths=True``) lifts the rule.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_vrml_limits import _part, _robot  # tests/ is on sys.path (rootdir-less tests)

from impactlog.errors import ParseError
from impactlog.robot.vrml import read_vrml

_OPENED: list[str] | None = None


def _audit(event: str, args: tuple) -> None:
    if event == "open" and _OPENED is not None and isinstance(args[0], (str, bytes, os.PathLike)):
        _OPENED.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)  # cannot be removed; it records only while a test sets _OPENED


@pytest.fixture()
def opened() -> Iterator[list[str]]:
    global _OPENED
    _OPENED = []
    try:
        yield _OPENED
    finally:
        _OPENED = None


def _joints(path: Path, **kw: bool) -> list[str]:
    return [j.name for j in read_vrml(path, **kw).joints]


def test_parts_inside_the_model_folder_and_package_tree_load(tmp_path: Path) -> None:
    """Sub-folders, the parent of a ``models/`` folder and the package tree (a ``package.xml``) are inside."""
    pkg = tmp_path / "robot_pkg"
    (pkg / "models" / "bot" / "parts").mkdir(parents=True)
    (pkg / "common").mkdir()
    (pkg / "package.xml").write_text("<package><name>robot_pkg</name></package>")
    knee = 'DEF KNEE Joint { jointType "rotate" jointAxis 0 1 0 jointId 1 children Segment { mass 1 } }'
    _part(pkg / "common" / "knee.wrl", knee)
    _part(pkg / "models" / "bot" / "parts" / "leg.wrl", 'Inline { url "../../../common/knee.wrl" }')
    main = _robot(pkg / "models" / "bot" / "main.wrl", 'Inline { url "parts/leg.wrl" }')
    assert "KNEE" in _joints(main)


@pytest.mark.parametrize(
    "url",
    ["../outside/part.wrl", "{outside}", "file://{outside}"],
    ids=["dotdot", "absolute", "file-url"],
)
def test_inline_outside_the_model_is_refused_unopened(tmp_path: Path, url: str, opened: list[str]) -> None:
    model = tmp_path / "model"
    model.mkdir()
    (tmp_path / "outside").mkdir()
    knee = 'DEF KNEE Joint { jointType "rotate" jointAxis 0 1 0 jointId 1 children Segment { mass 1 } }'
    outside = _part(tmp_path / "outside" / "part.wrl", knee)
    main = _robot(model / "main.wrl", f'Inline {{ url "{url.format(outside=outside)}" }}')
    opened.clear()  # the files this test wrote
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    msg = str(e.value)
    assert msg.startswith(f"Inline at line 43, column 3 in {main.resolve()}: {outside} lies outside the model's folder")
    assert msg.endswith(f"({model}); it is not read (--allow-outside-paths allows it)")
    assert opened and not any(p.endswith("part.wrl") for p in opened)  # main.wrl was opened, part.wrl never
    assert "KNEE" in _joints(main, allow_outside_paths=True)  # the flag reads it: the model is whole


def test_externproto_outside_the_model_is_refused_unopened(tmp_path: Path, opened: list[str]) -> None:
    model = tmp_path / "model"
    model.mkdir()
    protos = tmp_path / "protos.wrl"
    protos.write_text("#VRML V2.0 utf8\nPROTO G [ field SFFloat x 0 ] { Group { } }\n")
    text = '#VRML V2.0 utf8\nEXTERNPROTO G [ field SFFloat x ] [ "../protos.wrl#G" ]\nG { }\n'
    main = model / "main.wrl"
    main.write_text(text)
    opened.clear()  # the files this test wrote
    with pytest.raises(ParseError) as e:
        read_vrml(main)
    assert str(e.value) == (
        f"EXTERNPROTO G at line 2, column 1 in {main.resolve()}: {protos} lies outside the model's folder "
        f"({model}); it is not read (--allow-outside-paths allows it)"
    )
    assert opened and not any(p.endswith("protos.wrl") for p in opened)


def test_cli_refuses_with_one_line_and_the_flag_allows(tmp_path: Path) -> None:
    """``impactlog robot`` (and every command that loads a robot) says it in one line, exit 1; with
    ``--allow-outside-paths`` the model loads (the flag reaches the VRML reader through robot_options)."""
    (tmp_path / "model").mkdir()
    knee = 'DEF KNEE Joint { jointType "rotate" jointAxis 0 1 0 jointId 1 children Segment { mass 1 } }'
    _part(tmp_path / "part.wrl", knee)
    main = _robot(tmp_path / "model" / "main.wrl", 'Inline { url "../part.wrl" }')
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", "impactlog", "robot", str(main), "--json"]
    bad = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 1, bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    assert "Traceback" not in bad.stderr
    assert "part.wrl lies outside the model's folder" in bad.stderr and "--allow-outside-paths" in bad.stderr
    good = subprocess.run([*cmd, "--allow-outside-paths"], capture_output=True, text=True, env=env, timeout=120)
    assert good.returncode == 0, good.stderr
    assert "KNEE" in good.stdout
