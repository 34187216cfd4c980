"""The trajectory designer: impact motions from a task file to the robot's formats.

>>> from impactlog.design import load_task, design
>>> d = design(load_task("examples/nailing.toml"))     # doctest: +SKIP
>>> round(d.tool_speed_at_impact_mps, 2)               # doctest: +SKIP
1.32

Modules: ``profile`` (velocity-domain impact profile, quintics), ``task`` (TOML task files), ``ik``
(whole-body IK with the feet fixed), ``motion`` (the whole motion, checks, the designed Trial),
``export`` (store, hrpsys, Choreonoid, MCAP, Rerun preview).
"""

from __future__ import annotations

import os
from typing import Any

from impactlog.design.motion import Design, JointReport, Violation, design
from impactlog.design.profile import ImpactProfile, impact_profile, quintic, rest_to_rest, swing_back
from impactlog.design.task import Task, load_task, parse_task
from impactlog.robot import load_robot
from impactlog.store import Trial


def design_trial(path: str | os.PathLike[str], *, robot: Any = None) -> Trial:
    """The designed Trial of the task file ``path`` (limits are reported in ``trial.notes``, not raised).

    Args:
        path: a TOML task file.
        robot: a RobotModel, a model name or path, or None for the task's robot.
    """
    task = load_task(os.fspath(path))
    if isinstance(robot, str | os.PathLike):
        robot = load_robot(os.fspath(robot))
    d = design(task, robot=robot)
    trial = d.trial
    trial.notes.extend(v.message for v in d.violations)
    return trial


__all__ = [
    "Design",
    "ImpactProfile",
    "JointReport",
    "Task",
    "Violation",
    "design",
    "design_trial",
    "impact_profile",
    "load_task",
    "parse_task",
    "quintic",
    "rest_to_rest",
    "swing_back",
]
