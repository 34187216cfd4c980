"""Run a designed motion in MuJoCo, closed loop, and record what the robot's sensors would log.

The designed joint trajectory (``q_ref``, or ``q`` of a designed Trial, any rate) is played N times
("blows"): interpolated linearly onto the 1 kHz physics clock and fed to the joint servos with its
finite-difference velocity as the D-term reference. The first blow plays the motion from ``start_s``;
the next ones replay it from ``repeat_from_s`` (by default the motion's ``impact_start`` event when the
motion ends in that posture, as a task's swing-back to the raised hammer does), after a rest-to-rest
transition (quintic, ``return_s``) from the motion's last posture. The recorded Trial has the role
``simulated`` and the canonical signals a real experiment log has, at ``rate_hz``:

- ``q``, ``dq``, ``tau`` (servo torques), ``q_ref`` (the reference at the sample times);
- ``wrench/<sensor>`` for each F/T sensor and ``imu/<sensor>/acc|gyro``: the mean over the sample
  period of the physics-rate values (a box anti-aliasing filter, so an impact's impulse survives the
  200 Hz sampling), plus Gaussian sensor noise drawn from ``seed``;
- ``base`` (the floating base in the world), ``zmp`` (from the foot F/T sensors);
- ``nail_depth`` (how far the nail has been driven [m]) and ``events``: ``blow`` (start of each
  repetition, duration = the motion's, value = blow index), ``impact`` (each contact of the hammer head,
  found on the physics clock: start, duration, value = peak normal force [N]) and, when the motion
  carries events, its ``impact`` events shifted to each blow as ``designed_impact``.

The run is deterministic: the same inputs and seed give the same Trial, bit for bit.

Modules: ``options`` (what is asked), ``schedule`` (the reference on the physics clock), ``loop`` (the
stepping with the controllers), ``record`` (the Trial and its events); this module runs them in order.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from impactlog.errors import SimulationError
from impactlog.simulate.loop import PREROLL_S, _Run
from impactlog.simulate.model import SimModel, build_model
from impactlog.simulate.options import EVENT_CODES, NAIL_DEPTH, STABILIZER, SWING_BACK_MODES, Push, SimulationOptions
from impactlog.simulate.record import CONTACT_THRESHOLD_N, NOISE, _record
from impactlog.simulate.scene import NailScene
from impactlog.simulate.schedule import (
    Schedule,
    _smoothstep,
    build_schedule,
    event_times,
    follow_through_warning,
    motion_reference,
)

if TYPE_CHECKING:
    from impactlog.robot import RobotModel
    from impactlog.store import Trial

__all__ = [
    "CONTACT_THRESHOLD_N",
    "EVENT_CODES",
    "NAIL_DEPTH",
    "NOISE",
    "PREROLL_S",
    "STABILIZER",
    "SWING_BACK_MODES",
    "Push",
    "Schedule",
    "SimulationOptions",
    "_smoothstep",
    "build_schedule",
    "event_times",
    "follow_through_warning",
    "motion_reference",
    "simulate",
]


def simulate(
    robot: RobotModel,
    motion: Trial,
    *,
    scene: NailScene | None = None,
    options: SimulationOptions | None = None,
    sim: SimModel | None = None,
) -> Trial:
    """Simulate ``motion`` on ``robot`` in ``scene`` and return the recorded Trial (role ``simulated``).

    Args:
        robot: the RobotModel.
        motion: a designed Trial with ``q_ref`` or ``q`` (and optionally ``base`` at its start and
            ``events`` with ``impact``).
        scene: the nailing scene (default ``NailScene()``); ``scene.nail=False`` swings in the air.
        options: run options (blows, rate, seed...).
        sim: a model already built for this robot and scene (to reuse it across runs); its scene is the
            default ``scene``.

    Raises:
        SimulationError: bad motion, or the robot fell (the message says when and how).
    """
    options = SimulationOptions() if options is None else options
    if scene is None:
        scene = sim.scene if sim is not None and sim.scene is not None else NailScene()
    elif sim is not None and sim.scene is not None and sim.scene != scene:
        raise SimulationError("the model was built for another scene than the one given; pass one of them")
    if sim is None:
        sim = build_model(robot, scene, timestep_s=options.timestep_s, self_collision=options.self_collision)
    if abs(sim.timestep_s - options.timestep_s) > 1e-12:
        raise SimulationError(f"the model's step is {sim.timestep_s} s, the options ask for {options.timestep_s} s")
    sched = build_schedule(robot, motion, options)
    warning = follow_through_warning(motion, options, scene.nail)
    if warning:
        sched = dataclasses.replace(sched, warning=warning)
    run = _Run(robot, sim, scene, motion, options, sched)
    run.step_all()
    run.check_recorded()
    return _record(robot, sim, scene, options, sched, run)
