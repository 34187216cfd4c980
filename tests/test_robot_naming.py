"""Issue 15 item 7: a VRML robot is named from its Humanoid node, its standard pose is called what it
is, and ``impactlog robot``'s joint table fits the longest joint name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_vrml import PROTOS  # tests/ is on sys.path (rootdir-less tests)

from impactlog import cli
from impactlog.robot import load_robot

LONG = "RIGHT_KNEE_PITCH_JOINT_OF_THE_LEG"
BODY = f"""DEF WAIST Joint {{ jointType "free" children [
  Segment {{ mass 2 momentsOfInertia [ 0.1 0 0 0 0.1 0 0 0 0.1 ] }}
  DEF {LONG} Joint {{ jointType "rotate" jointAxis 0 1 0 jointId 0 translation 0 0 -0.3
    llimit [ -1 ] ulimit [ 1 ] children Segment {{ mass 1 momentsOfInertia [ 0.01 0 0 0 0.01 0 0 0 0.01 ] }} }}
  DEF HIP Joint {{ jointType "rotate" jointAxis 1 0 0 jointId 1 translation 0 0.1 -0.3
    llimit [ -1 ] ulimit [ 1 ] children Segment {{ mass 1 momentsOfInertia [ 0.01 0 0 0 0.01 0 0 0 0.01 ] }} }}
] }}"""


def _wrl(tmp_path: Path, name_field: str) -> Path:
    path = tmp_path / "main.wrl"
    path.write_text(PROTOS + f"DEF Kogata Humanoid {{ {name_field} humanoidBody [\n{BODY}\n] }}\n")
    return path


@pytest.fixture(autouse=True)
def _own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))


def test_vrml_robot_named_from_its_humanoid(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The DEF name of the Humanoid when it has no ``name`` field (never the file name ``main``); its
    all-zero pose is printed as "zero pose", not "half-sitting"; the table's joint column fits LONG."""
    robot = load_robot(_wrl(tmp_path, ""))
    assert robot.name == "Kogata" and robot.standard_pose == "zero pose"
    assert cli.main(["robot", str(tmp_path / "main.wrl")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("robot Kogata: 2 DOF, 4.00 kg")
    assert out[2].startswith("  zero pose: waist z = ") and not any("half-sitting" in line for line in out)
    head = next(i for i, line in enumerate(out) if line.split()[:2] == ["id", "joint"])
    rows = out[head + 2 : head + 4]
    assert [r.split()[1] for r in rows] == [LONG, "HIP"]
    axis_col = out[head].index("axis")
    assert all(r[axis_col - 1] == " " and r[axis_col] != " " for r in rows)  # axes in one column after LONG
    assert out[head].index("axis") == len("   id ") + len(LONG) + 1


def test_humanoid_name_field_wins(tmp_path: Path) -> None:
    assert load_robot(_wrl(tmp_path, 'name "kogata-2"')).name == "kogata-2"


def test_half_sitting_only_where_the_model_defines_one(capsys: pytest.CaptureFixture[str]) -> None:
    """The shipped robot's mapping defines its half-sitting: printed and in --json as such."""
    assert load_robot().standard_pose == "half-sitting"
    assert cli.main(["robot", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["half_sitting"]["pose"] == "half-sitting"
    assert cli.main(["robot"]) == 0
    assert "\n  half-sitting: waist z = 0.6487 m" in capsys.readouterr().out
