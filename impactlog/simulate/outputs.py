"""What a simulation reads (a designed motion or a task file) and writes (trial, DataLogger, MCAP).

The DataLogger set is written as hrpsys-simulator writes one: the RobotHardware ports under the
simulator's instance name ``<robot>(Robot)0`` (``q dq tau``, one file per F/T sensor, ``gsensor``,
``gyrometer``, the base as ``WAIST``), ``sh_qOut`` for the reference and ``st_zmp`` for the ZMP, times
in simulation seconds. The simulator's own signals (``events``, ``nail_depth``) have no hrpsys port and
stay in the trial and the MCAP file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from impactlog import names, parsers
from impactlog.design.load import is_task_file, load_design, read_design
from impactlog.design.task import load_task, task_robot
from impactlog.errors import SimulationError
from impactlog.robot import load_robot
from impactlog.simulate.model import self_collision_pairs
from impactlog.simulate.scene import NailScene
from impactlog.store import Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

#: signals that go into a DataLogger set (hrpsys ports); the rest stays in the trial / MCAP
DATALOGGER_SIGNALS = (names.Q, names.DQ, names.TAU, names.Q_REF, names.BASE, names.ZMP, names.ZMP_REF)


@dataclass(frozen=True)
class MotionInput:
    """A motion to simulate, the robot it is for and the scene it states.

    Args:
        motion: designed Trial (``q_ref`` or ``q``; ``base`` and ``events`` when the designer made it).
        scene: the scene from the task (its nail point), or None when the input does not say.
        source: what it was read from.
        robot: the RobotModel (the task's robot for a task file, unless one was given).
        swing_back: the task's swing-back trigger (``timed`` or ``on_contact``; ``timed`` for other inputs).
    """

    motion: Trial
    scene: NailScene | None
    source: str
    robot: RobotModel | None = None
    swing_back: str = "timed"


def datalogger_prefix(robot: RobotModel) -> str:
    """hrpsys-simulator's RobotHardware instance name for ``robot``: ``<name>(Robot)0``."""
    return f"{robot.name}(Robot)0"


def load_motion(path: str | os.PathLike[str], *, robot: RobotModel | None = None, cache: bool = True) -> MotionInput:
    """A designed motion from a task file (``.toml``, designed here with ``impactlog.design``) or from
    anything ``impactlog`` reads (a trial directory, a pattern set ``.pos``, a DataLogger set, MCAP),
    through ``impactlog.design.read_design``.

    Args:
        path: the task file or the motion.
        robot: the RobotModel; None: the task's robot (task files) or the shipped humanoid.
        cache: a task file's design is taken from ``impactlog.design.load_design``'s cache (keyed by the
            hash of the task file's content, the robot and the designer's code); False: design again.

    Raises:
        SimulationError: the input has no joint trajectory; DesignError / ParseError from the designer
            or the parsers.
    """
    if is_task_file(path) and Path(path).is_file():
        task = load_task(Path(path))
        model = task_robot(task) if robot is None else robot
        trial = load_design(path, robot=model, cache=cache, collision_pairs=self_collision_pairs)
        if trial.role != names.ROLE_DESIGNED:
            trial.role = names.ROLE_DESIGNED
        target = task.posture(task.impact.target)
        point = target.tool.position if target.tool is not None else None
        scene = NailScene(nail_point=point) if point is not None else None
        trigger = str(getattr(task.swing_back, "trigger", "timed"))
        return MotionInput(motion=trial, scene=scene, source=str(Path(path)), robot=model, swing_back=trigger)
    trial = read_design(path, robot=robot).trial
    if names.Q_REF not in trial and names.Q not in trial:
        raise SimulationError(
            f"'{Path(path)}' holds no joint trajectory (expected a signal 'q_ref' or 'q'; it has: "
            f"{', '.join(trial.signals) or '(none)'})"
        )
    point = trial.meta.get("nail_point")
    scene = NailScene(nail_point=tuple(point)) if point is not None else None
    return MotionInput(
        motion=trial, scene=scene, source=str(Path(path)), robot=load_robot() if robot is None else robot
    )


def datalogger_trial(trial: Trial) -> Trial:
    """The part of a simulated trial that a DataLogger set holds (hrpsys ports only)."""
    keep = [
        s for s in trial if s.name in DATALOGGER_SIGNALS or s.name.startswith((names.WRENCH_PREFIX, names.IMU_PREFIX))
    ]
    return trial.with_signals(keep)


def write_datalogger(trial: Trial, basename: str | os.PathLike[str], *, robot: RobotModel) -> list[Path]:
    """Write the hrpsys ports of a simulated trial as hrpsys-simulator's DataLogger would (see the
    module docstring); returns the files."""
    # the DataLogger writer: ~0.02 CPU-s after this module (load 10), only when DataLogger files are written
    from impactlog.parsers.datalogger import write_datalogger as write

    Path(basename).parent.mkdir(parents=True, exist_ok=True)
    return write(datalogger_trial(trial), basename, robot_prefix=datalogger_prefix(robot))


def write_mcap(trial: Trial, path: str | os.PathLike[str]) -> list[Path]:
    """Write the whole simulated trial as a ROS 2 MCAP file (the parsers' ``ros2-mcap`` writer)."""

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return parsers.write(trial, path, format="ros2-mcap")
