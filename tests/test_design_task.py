"""Tests of impactlog.design.task: TOML task files and their validation messages."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from impactlog.design.task import HALF_SITTING, load_task, parse_task
from impactlog.errors import DesignError

EXAMPLES = Path(__file__).parents[1] / "examples"

MINIMAL = """
[feet.rsole]
position = [0.0, -0.095]
[feet.lsole]
position = [0.0, 0.095]
[postures.a]
hand = { position = [0.3, -0.2, 1.0], rpy_deg = [0, -90, 0] }
[postures.b]
tool = { position = [0.5, -0.2, 0.9] }
[impact]
start = "a"
target = "b"
duration_s = 0.4
linear_velocity_mps = [0.0, 0.0, -1.0]
angular_velocity_dps = [0.0, 90.0, 0.0]
[swing_back]
target = "a"
"""


def _parse(text: str, tmp_path: Path) -> object:
    p = tmp_path / "t.toml"
    p.write_text(text)
    return load_task(p)


def test_nailing_example_values():
    """The shipped nailing task holds the paper's numbers."""
    t = load_task(EXAMPLES / "nailing.toml")
    assert t.name == "nailing" and t.rate_hz == 200.0 and t.tool == "hammer"
    assert t.postures["raised"].hand.position == (0.06, 0.23, 1.4)
    assert t.postures["raised"].hand.rpy_deg == (0.0, -170.0, 0.0)
    assert t.postures["strike"].tool.position == (0.53, 0.23, 1.5)
    assert t.postures["strike"].hand.rpy_deg == (0.0, -90.0, 0.0)
    assert t.impact.duration_s == 0.5 and t.impact.velocity_frame == "hand"
    assert t.impact.linear_velocity_mps == (0.3, 0.0, 0.0)
    assert t.impact.angular_velocity_rad_s[1] == pytest.approx(math.radians(254.0))


def test_every_example_loads():
    """Every examples/*.toml parses (at least two tasks of different kinds)."""
    files = sorted(EXAMPLES.glob("*.toml"))
    assert len(files) >= 2
    kinds = {load_task(f).impact.linear_velocity_mps for f in files}
    assert len(kinds) >= 2


def test_minimal_defaults(tmp_path):
    """Omitted keys take the documented defaults."""
    t = _parse(MINIMAL, tmp_path)
    assert t.name == "t" and t.robot == "tetsu" and t.approach.start == HALF_SITTING
    assert t.swing_back.duration_s == 1.0 and t.swing_back.start_velocity == "zero"
    assert t.impact.joints == tuple(f"RARM_JOINT{i}" for i in range(6))
    assert t.posture(HALF_SITTING).name == HALF_SITTING


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("duration_s = 0.4", "duration_s = 0"), "task key 'impact.duration_s': expected a number > 0, found 0"),
        (
            ("duration_s = 0.4", 'duration_s = "x"'),
            "task key 'impact.duration_s': expected a finite number, found str 'x'",
        ),
        (
            ('target = "b"', 'target = "c"'),
            "task key 'impact.target': unknown posture 'c'; the task has: half_sitting, a, b",
        ),
        (
            ("[impact]", "[impact]\nspeed = 3"),
            "task key 'impact.speed': unknown key; valid keys in impact: start, target",
        ),
        (
            ("linear_velocity_mps = [0.0, 0.0, -1.0]", "linear_velocity_mps = [0.0, -1.0]"),
            "task key 'impact.linear_velocity_mps': expected a list of 3 finite numbers, found [0.0, -1.0]",
        ),
        (
            ("position = [0.0, 0.095]", "position = 0.0"),
            "task key 'feet.lsole.position': expected a list of 2 finite numbers, found 0.0",
        ),
        (
            ('[swing_back]\ntarget = "a"', '[swing_back]\ntarget = "a"\nstart_velocity = "fast"'),
            "task key 'swing_back.start_velocity': expected one of zero, impact, follow_through, found 'fast'",
        ),
        (
            ('[swing_back]\ntarget = "a"', '[swing_back]\ntarget = "a"\nstart_velocity = 2.0'),
            "task key 'swing_back.start_velocity': expected a number <= 1, found 2",
        ),
        (
            ("[postures.b]\ntool = { position = [0.5, -0.2, 0.9] }", "[postures.b]\ntool = { rpy = [0, 0, 0] }"),
            "task key 'postures.b.tool.rpy': unknown key; valid keys in postures.b.tool: position, rpy_deg",
        ),
        (
            ("[feet.lsole]\nposition = [0.0, 0.095]", ""),
            "task key 'feet.lsole': missing table; expected keys: position",
        ),
        (
            ('start = "a"\ntarget = "b"', 'start = "a"\ntarget = "a"'),
            "task key 'impact.target': the impact target must differ from the start posture, both are 'a'",
        ),
    ],
)
def test_invalid_keys_are_named(tmp_path, edit, message):
    """Each invalid key is reported with its dotted name, what was expected and what was found."""
    old, new = edit
    assert old in MINIMAL
    with pytest.raises(DesignError) as exc:
        _parse(MINIMAL.replace(old, new, 1), tmp_path)
    assert message in str(exc.value)
    assert str(exc.value).endswith(str(tmp_path / "t.toml"))


def test_toml_syntax_error_names_line(tmp_path):
    """A TOML syntax error is reported with its line and the file."""
    with pytest.raises(DesignError, match=r"invalid TOML \(.*line 3.*\): .*t\.toml"):
        _parse("name = 'x'\n[feet]\nrsole = {\nx = 1\n", tmp_path)


def test_missing_file():
    """A missing task file is reported with the path."""
    with pytest.raises(DesignError, match=r"cannot read task file \(No such file or directory\): .*nope\.toml"):
        load_task("nope.toml")


def test_unknown_posture_lookup(tmp_path):
    """Task.posture lists the task's postures for an unknown name."""
    t = _parse(MINIMAL, tmp_path)
    with pytest.raises(DesignError, match=r"unknown posture 'z'; the task has: half_sitting, a, b"):
        t.posture("z")


def test_parse_task_from_mapping():
    """parse_task works on an in-memory mapping and rejects an empty posture."""
    import tomllib

    data = tomllib.loads(MINIMAL)
    assert parse_task(data).impact.target == "b"
    data["postures"]["c"] = {}
    with pytest.raises(DesignError, match=r"task key 'postures.c': empty posture"):
        parse_task(data)
