"""A designed motion from wherever it is: a task file (``.toml``, designed here) or anything the
parsers read (a trial directory, a SequencePlayer pattern set ``.pos``, a Choreonoid ``.seq``, MCAP).

The one place that decides between the two (``impactlog view --design``, ``impactlog analyze
--design``, ``impactlog convert --design`` and ``impactlog simulate`` all go through it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from impactlog import parsers
from impactlog.design.motion import Design, design
from impactlog.design.task import Task, load_task, task_robot
from impactlog.names import ROLE_DESIGNED
from impactlog.robot import load_robot
from impactlog.store import Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

TASK_SUFFIX = ".toml"
"""A file with this suffix (any case) is a task file; anything else is read by the parsers."""


@dataclass(frozen=True)
class LoadedDesign:
    """A designed motion and where it came from.

    Args:
        trial: the designed Trial (role ``designed``); a task's broken limits are in its ``notes``.
        source: the path it was loaded from.
        design: the design (task files only), with its report; None for a motion read from a file.
        robot: the RobotModel the task was designed for (task files only; None otherwise).
    """

    trial: Trial
    source: str
    design: Design | None = None
    robot: RobotModel | None = None

    @property
    def task(self) -> Task | None:
        """The task file's task (None for a motion read from a file)."""
        return None if self.design is None else self.design.task


def is_task_file(path: str | os.PathLike[str]) -> bool:
    """True for a task file (``.toml``): designed, not read."""
    return Path(path).suffix.lower() == TASK_SUFFIX


def read_design(path: str | os.PathLike[str], *, robot: Any = None) -> LoadedDesign:
    """The designed motion of ``path``: a task file designed here, or a motion the parsers read.

    Args:
        path: a task file (``.toml``) or a motion (a trial directory, ``.pos`` pattern set, ...).
        robot: a RobotModel, a model name or path, or None: for a task, the task's robot; for a
            motion file, the model that names its joint columns (None: the shipped humanoid).

    Returns:
        The motion, role ``designed`` (whatever the file said); limits a task breaks are listed in the
        trial's notes, not raised.

    Raises:
        DesignError: a task that cannot be designed; ParseError / FormatError from the parsers.
    """
    p = Path(path)
    if is_task_file(p):
        task = load_task(p)
        if isinstance(robot, str | os.PathLike):
            robot = load_robot(os.fspath(robot))
        model = task_robot(task) if robot is None else robot
        d = design(task, robot=model)
        trial = d.trial
        trial.notes.extend(v.message for v in d.violations)
        target = task.posture(task.impact.target)
        if target.tool is not None and target.tool.position is not None:  # the task's nail: the viewer draws it
            trial.meta.setdefault("scene", {"nail_point": [float(v) for v in target.tool.position], "nail": True})
        loaded = LoadedDesign(trial=trial, source=str(p), design=d, robot=model)
    else:
        loaded = LoadedDesign(trial=parsers.read(p, robot=robot), source=str(p))
    if loaded.trial.role != ROLE_DESIGNED:
        loaded.trial.role = ROLE_DESIGNED
    return loaded


def load_design(path: str | os.PathLike[str], *, robot: Any = None) -> Trial:
    """The designed Trial of ``path`` (a task file or a motion file); see ``read_design``."""
    return read_design(path, robot=robot).trial
