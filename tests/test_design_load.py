"""impactlog.design.load: one way to a designed motion, from a task file or from any motion file."""

from __future__ import annotations

import functools
import shutil
from pathlib import Path

import numpy as np
import pytest

from impactlog import names
from impactlog.design import load_design as _load_design
from impactlog.design import read_design as _read_design
from impactlog.design.load import is_task_file
from impactlog.errors import DesignError, FormatError
from impactlog.robot import load_robot
from impactlog.simulate import self_collision_pairs
from impactlog.store import Signal, Trial

load_design = functools.partial(_load_design, collision_pairs=self_collision_pairs)
read_design = functools.partial(_read_design, collision_pairs=self_collision_pairs)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_task_files_are_told_by_their_suffix_in_any_case() -> None:
    """A .toml (or .TOML) file is a task; anything else is a motion for the parsers."""
    assert is_task_file("a/nailing.toml") and is_task_file("NAILING.TOML")
    assert not is_task_file("run42.pos") and not is_task_file("trials/run42")


def test_a_task_file_is_designed_for_its_robot(tmp_path: Path) -> None:
    """A task file (here with an upper-case suffix) gives the designed trial, its Design and robot."""
    task = tmp_path / "NAILING.TOML"
    shutil.copy(EXAMPLES / "nailing.toml", task)
    loaded = read_design(task)
    assert loaded.design is not None and loaded.task is not None and loaded.task.name == "nailing"
    assert loaded.robot is not None and loaded.robot.name == "tetsu"
    assert loaded.trial.role == names.ROLE_DESIGNED and names.Q in loaded.trial
    # the same motion as designing the task directly
    assert np.array_equal(loaded.trial[names.Q].values, loaded.design.trial[names.Q].values)


def test_a_motion_file_is_read_and_becomes_the_design(tmp_path: Path) -> None:
    """A saved trial of another role is read by the parsers and is the designed motion afterwards."""
    robot = load_robot()
    t = np.arange(5, dtype=np.int64) * 10_000_000
    q = np.tile(robot.half_sitting(), (5, 1))
    Trial([Signal.canonical(names.Q, t, q, robot.joint_names)], role=names.ROLE_MEASURED).save(tmp_path / "m")
    trial = load_design(tmp_path / "m")
    assert trial.role == names.ROLE_DESIGNED
    assert np.array_equal(trial[names.Q].values, q)


def test_a_bad_design_input_is_a_one_line_error(tmp_path: Path) -> None:
    """A task file that does not parse is a DesignError; a folder that is no saved trial a FormatError."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[impact\n")
    with pytest.raises(DesignError, match="bad.toml"):
        load_design(bad)
    other = tmp_path / "not_a_trial"
    other.mkdir()
    with pytest.raises(FormatError, match="a directory that is not a saved trial"):
        load_design(other)
