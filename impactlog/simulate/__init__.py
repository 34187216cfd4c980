"""Closed-loop dynamics simulation of designed motions in MuJoCo (the nailing scene, the sample logs).

>>> from impactlog.robot import load_robot
>>> from impactlog.simulate import NailScene, SimulationOptions, simple_blow, simulate
>>> robot = load_robot()
>>> blow = simple_blow(robot)                       # or impactlog.design.motion.design(task).trial
>>> trial = simulate(robot, blow.motion, scene=NailScene(nail_point=blow.nail_point),
...                  options=SimulationOptions(blows=3, seed=0))
>>> sorted(trial.signals)[:3]
['base', 'dq', 'events']
"""

from __future__ import annotations

from impactlog.simulate.blow import Blow, simple_blow
from impactlog.simulate.collision import CollisionPair
from impactlog.simulate.model import (
    RIGID,
    Compliance,
    ServoGains,
    SimModel,
    build_model,
    hrpsys_gains,
    self_collision_pairs,
)
from impactlog.simulate.outputs import MotionInput, load_motion, write_datalogger, write_mcap
from impactlog.simulate.run import EVENT_CODES, NAIL_DEPTH, STABILIZER, Push, SimulationOptions, simulate
from impactlog.simulate.scene import NailScene, StrikeResult, free_strike
from impactlog.simulate.schedule import event_times
from impactlog.simulate.stabilizer import CONTROL_RATE_HZ, StabilizerGains
from impactlog.simulate.summary import RunSummary, summarize

__all__ = [
    "CONTROL_RATE_HZ",
    "EVENT_CODES",
    "NAIL_DEPTH",
    "RIGID",
    "STABILIZER",
    "Blow",
    "CollisionPair",
    "Compliance",
    "Push",
    "RunSummary",
    "StabilizerGains",
    "MotionInput",
    "NailScene",
    "ServoGains",
    "SimModel",
    "SimulationOptions",
    "StrikeResult",
    "build_model",
    "event_times",
    "free_strike",
    "hrpsys_gains",
    "self_collision_pairs",
    "load_motion",
    "simple_blow",
    "simulate",
    "summarize",
    "write_datalogger",
    "write_mcap",
]
