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
from impactlog.simulate.model import ServoGains, SimModel, build_model, hrpsys_gains
from impactlog.simulate.outputs import MotionInput, load_motion, write_datalogger, write_mcap
from impactlog.simulate.run import EVENT_CODES, NAIL_DEPTH, SimulationOptions, simulate
from impactlog.simulate.scene import NailScene, StrikeResult, free_strike

__all__ = [
    "EVENT_CODES",
    "NAIL_DEPTH",
    "Blow",
    "MotionInput",
    "NailScene",
    "ServoGains",
    "SimModel",
    "SimulationOptions",
    "StrikeResult",
    "build_model",
    "free_strike",
    "hrpsys_gains",
    "load_motion",
    "simple_blow",
    "simulate",
    "write_datalogger",
    "write_mcap",
]
