"""Issue 16 item 8: upper bounds on the sizes a task file can ask for. ``rate_hz = 1e7`` used to try to
allocate 10.5 GiB; now each is a one-line error naming the key, the bound and the file, raised before
anything is designed."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import pytest

from impactlog import cli
from impactlog.design.task import parse_task
from impactlog.errors import DesignError, OptimizeError
from impactlog.optimize.spec import parse_spec

EXAMPLES = Path(__file__).parents[1] / "examples"


def _task(**edits: Any) -> dict[str, Any]:
    data = tomllib.loads((EXAMPLES / "nailing.toml").read_text())
    for path, value in edits.items():
        d = data
        *tables, key = path.split("__")
        for t in tables:
            d = d[t]
        d[key] = value
    return data


def test_shipped_task_is_within_the_bounds() -> None:
    assert parse_task(_task(), file="nailing.toml").rate_hz == 200.0


@pytest.mark.parametrize(
    ("edits", "message"),
    [
        ({"rate_hz": 1e7}, "task key 'rate_hz': expected a number <= 10000, found 1e+07: t.toml"),
        ({"impact__duration_s": 1e6}, "task key 'impact.duration_s': expected a number <= 600, found 1e+06: t.toml"),
        ({"approach__hold_s": 3600.0}, "task key 'approach.hold_s': expected a number <= 600, found 3600: t.toml"),
        (
            {"swing_back__duration_s": 601},
            "task key 'swing_back.duration_s': expected a number <= 600, found 601: t.toml",
        ),
        (
            {"rate_hz": 5000.0, "approach__duration_s": 500.0},
            "task key 'rate_hz': 5000 Hz over the 502.2 s of the motion is 2.51e+06 frames, more than the 2e+06 a "
            "task may ask for: t.toml",
        ),
    ],
)
def test_task_sizes_bounded(edits: dict[str, Any], message: str) -> None:
    with pytest.raises(DesignError) as e:
        parse_task(_task(**edits), file="t.toml")
    assert str(e.value) == message


def test_ik_iterations_bounded() -> None:
    data = _task()
    data["ik"] = {"max_iterations": 10**9}
    with pytest.raises(
        DesignError, match=r"^task key 'ik.max_iterations': expected an integer <= 100000, found 1000000000"
    ):
        parse_task(data, file="t.toml")


def test_design_command_refuses_a_huge_rate_at_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (EXAMPLES / "nailing.toml").read_text().replace("rate_hz = 200.0", "rate_hz = 1e7")
    assert "rate_hz = 1e7" in text
    (tmp_path / "t.toml").write_text(text)
    assert cli.main(["design", str(tmp_path / "t.toml"), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "task key 'rate_hz': expected a number <= 10000, found 1e+07" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("simulation.blows", 10**6, "expected an integer <= 100, found 1000000"),
        ("simulation.settle_s", 1e9, "expected a number <= 600, found 1e+09"),
        ("budget", 10**9, "expected an integer <= 100000, found 1000000000"),
        ("population", 10**7, "expected an integer <= 10000, found 10000000"),
    ],
)
def test_optimize_sizes_bounded(key: str, value: Any, message: str) -> None:
    table = copy.deepcopy(tomllib.loads((EXAMPLES / "nailing_optimize.toml").read_text())["optimize"])
    parse_spec(table, file="o.toml")  # the shipped one is within the bounds
    d = table
    *tables, last = key.split(".")
    for t in tables:
        d = d[t]
    d[last] = value
    with pytest.raises(OptimizeError) as e:
        parse_spec(table, file="o.toml")
    assert message in str(e.value) and key.split(".")[-1] in str(e.value) and str(e.value).endswith("o.toml")
