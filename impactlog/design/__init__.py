"""The trajectory designer: impact motions from a task file to the robot's formats.

>>> from impactlog.design import load_task, design
>>> d = design(load_task("examples/nailing.toml"))     # doctest: +SKIP
>>> round(d.tool_speed_at_impact_mps, 2)               # doctest: +SKIP
1.32

Modules: ``profile`` (velocity-domain impact profile, quintics), ``task`` (TOML task files), ``ik``
(whole-body IK with the feet fixed), ``motion`` (the whole motion, checks, the designed Trial),
``export`` (store, hrpsys, Choreonoid, MCAP), ``load`` (a designed motion from a task file or any
motion file).
"""

from __future__ import annotations

from impactlog.design.checks import JointReport, Violation
from impactlog.design.load import LoadedDesign, load_design, read_design
from impactlog.design.motion import design
from impactlog.design.profile import ImpactProfile, impact_profile, quintic, rest_to_rest, swing_back
from impactlog.design.result import Design
from impactlog.design.task import Task, load_task, parse_task, task_robot

__all__ = [
    "Design",
    "ImpactProfile",
    "JointReport",
    "LoadedDesign",
    "Task",
    "Violation",
    "design",
    "impact_profile",
    "load_design",
    "load_task",
    "parse_task",
    "quintic",
    "read_design",
    "rest_to_rest",
    "swing_back",
    "task_robot",
]
