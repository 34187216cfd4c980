"""Robot models: :class:`RobotModel` (any URDF with a floating base) and the shipped humanoid "tetsu".

>>> from impactlog.robot import load_robot
>>> robot = load_robot()          # the shipped HRP-2-class humanoid, 30 joints
>>> robot.joint_names[:2]
('RLEG_JOINT0', 'RLEG_JOINT1')
"""

from __future__ import annotations

from impactlog.robot.loader import DEFAULT_ROBOT, load_robot, robot_options
from impactlog.robot.model import RobotModel, Sensor, Sole, Tool

__all__ = ["DEFAULT_ROBOT", "RobotModel", "Sensor", "Sole", "Tool", "load_robot", "robot_options"]
