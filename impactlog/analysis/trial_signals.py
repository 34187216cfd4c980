"""A Trial's signals as the analysis reads them: the F/T sensor it analyses and the robot's joints on the
force clock (the joint angles and velocities every robot quantity of the analysis starts from)."""

from __future__ import annotations

import numpy as np

from impactlog import names
from impactlog.errors import AnalysisError, ModelError
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import joints_on_clock
from impactlog.store import Signal, Trial


def pick_sensor(trial: Trial, sensor: str | None = None) -> str:
    """The F/T sensor to analyse: ``sensor``, else the right wrist, the left wrist, the only wrench.

    Raises:
        AnalysisError: the sensor is not in the trial, or the trial has no wrench; lists the choices.
    """
    have = [s.name[len(names.WRENCH_PREFIX) :] for s in trial if s.name.startswith(names.WRENCH_PREFIX)]
    if sensor is not None:
        if sensor not in have:
            raise AnalysisError(
                f"the trial has no wrench of sensor '{sensor}'; it has wrenches of: {', '.join(have) or '(none)'}"
            )
        return sensor
    for s in (*names.HAND_SENSORS, *have):
        if s in have:
            return s
    raise AnalysisError(
        f"no wrench signal (wrench/<sensor>) to find impacts in; the trial has: "
        f"{', '.join(sorted(trial.signals)) or '(none)'}"
    )


def joints_as_they_are(robot: RobotModel, sig: Signal, t_ns: np.ndarray) -> np.ndarray | None:
    """``sig``'s values themselves (read only, not copied: 144 MB at 600k samples) when they already are
    the robot's joints in its order on clock ``t_ns``; else None."""
    if sig.rows != t_ns.shape[0] or sig.values.shape[1] != robot.nj or not np.array_equal(sig.t_ns, t_ns):
        return None
    try:
        idx = robot.joint_index(list(sig.columns))
    except ModelError:
        return None
    return sig.values if list(idx) == list(range(robot.nj)) else None


def joints_for_analysis(robot: RobotModel, sig: Signal, t_ns: np.ndarray) -> np.ndarray:
    """(n, nj) joint values of ``sig`` on clock ``t_ns`` (:func:`~impactlog.robot.trial_samples.joints_on_clock`),
    a joint signal that does not fit the robot an AnalysisError that says what to do."""
    try:
        return joints_on_clock(robot, sig, t_ns)
    except ModelError as exc:
        raise AnalysisError(
            f"signal '{sig.name}' does not match robot '{robot.name}' ({exc}); give the robot of this log with "
            "--robot MODEL, or analyse without one (--no-robot)"
        ) from exc
