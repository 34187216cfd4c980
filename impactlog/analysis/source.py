"""One input path to its impact report: the function behind ``impactlog analyze`` (and the catalog).

``analyze_source`` reads any log the parsers read (or a saved trial), picks the robot model the way
the command does and returns the report whose ``to_dict()`` is ``impactlog analyze --json``; the
catalog calls the same function, so its metrics are the command's, by construction.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import impactlog.parsers as parsers
from impactlog import names
from impactlog.analysis.arrays import AnalysisParams
from impactlog.analysis.detection import DetectionParams
from impactlog.analysis.report import ImpactReport
from impactlog.analysis.trial import analyze_trial
from impactlog.errors import ImpactlogError
from impactlog.robot import load_robot
from impactlog.store import Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


@dataclass(frozen=True)
class SourceOptions:
    """How one input is read and analysed (the options of ``impactlog analyze``).

    Args:
        robot: robot model (URDF, VRML or a shipped name); None: the trial's robot if shipped, else the default.
        no_robot: analyse without a robot model (force and the ``zmp`` signal only).
        sensor: F/T sensor (None: ``rhsensor``, ``lhsensor``, or the only wrench).
        tool: tool whose speed is measured (None: the robot's first).
        tool_mass_kg: tool mass for the energies [kg] (None: the tool link's mass).
        min_force_n: smallest peak force reported as an impact [N] (None: ``DetectionParams``'s).
        direction_check: reject forces that pull the robot along the tool's motion.
        lenient: skip damaged rows (counted) instead of failing.
        clock: the clock of an MCAP input (``impactlog.parsers.read``'s ``clock``: ``auto``, ``header``,
            ``log``; None: auto). Given ``header`` or ``log``, an input of another format is a FormatError
            (the catalog applies it to its MCAP sources only).
    """

    robot: str | None = None
    no_robot: bool = False
    sensor: str | None = None
    tool: str | None = None
    tool_mass_kg: float | None = None
    min_force_n: float | None = None
    direction_check: bool = True
    lenient: bool = False
    clock: str | None = None

    def clock_for(self, fmt: str) -> str | None:
        """``clock`` for an input of format ``fmt`` found in a directory (the catalog's sources): MCAP's
        clock for an MCAP file, None for the formats with one time per row."""
        return self.clock if fmt == "ros2-mcap" else None

    def params(self) -> AnalysisParams:
        """The analysis parameters these options select."""
        det = DetectionParams()
        if self.min_force_n is not None:
            det = replace(det, min_peak_force_n=self.min_force_n)
        if not self.direction_check:
            det = replace(det, direction_check=False)
        return AnalysisParams(detection=det, tool_mass_kg=self.tool_mass_kg)


def choose_robot(name: str | None, trial: Trial) -> RobotModel:
    """The robot model: ``name``, else the trial's robot if it is a shipped one, else the default."""
    if name:
        return load_robot(name)
    try:
        return load_robot(trial.robot) if trial.robot else load_robot()
    except ImpactlogError:
        return load_robot()


def analysis_ports(commands: bool, *, other_hands: frozenset[str] = frozenset()) -> Callable[[str], bool]:
    """The DataLogger ports the analysis reads (by leaf name): all but the torques and the IMU, but the
    commanded joints unless ``commands`` (a design or a run without contact to compare), and but the
    wrist sensors ``other_hands`` (those it does not analyse: :func:`read_source`). The commanded ZMP
    stays: the floating base of a log without one is estimated with it."""
    # the DataLogger reader: ~0.03 CPU-s after this module (load 10), only for a DataLogger set
    from impactlog.parsers.datalogger import ACC_SENSORS, COMMAND_PORTS, GYRO_SENSORS, TORQUE_PORTS

    skip = TORQUE_PORTS | ACC_SENSORS | GYRO_SENSORS | (frozenset() if commands else COMMAND_PORTS) | other_hands
    return lambda leaf: leaf not in skip


def _other_hands(path: str | os.PathLike[str], sensor: str | None) -> frozenset[str]:
    """The wrist sensors of the DataLogger set at ``path`` the analysis does not read: every one but the
    sensor it analyses (``sensor``, else the first of ``names.HAND_SENSORS`` the set has, as
    :func:`~impactlog.analysis.trial_arrays.pick_sensor` picks it); none when ``sensor`` is not in the set
    (its error then lists every wrench) or the set has no wrist sensor."""
    # the DataLogger reader: ~0.03 CPU-s after this module (load 10), only for a DataLogger set
    from impactlog.parsers.datalogger import _split, find_set

    base, files = find_set(path)
    stem = Path(base).name
    leaves = {_split(f.name[len(stem) + 1 :])[1] for f in files}
    analysed = sensor if sensor is not None else next((h for h in names.HAND_SENSORS if h in leaves), None)
    if analysed is None or analysed not in leaves:
        return frozenset()
    return frozenset(h for h in names.HAND_SENSORS if h in leaves and h != analysed)


def read_source(
    path: str | os.PathLike[str],
    *,
    robot: str | None = None,
    lenient: bool = False,
    clock: str | None = None,
    only_analysed: bool = False,
    sensor: str | None = None,
) -> Trial:
    """A saved trial directory, or any log the parsers read (``impactlog.parsers.read``; ``clock``: MCAP's).

    ``only_analysed``: of a DataLogger set read only the ports the analysis of ``sensor`` (None: the
    default one) uses (:func:`analysis_ports` without the commands and the other wrist sensor; the 10-min
    benchmark set: 527 of its 997 MB of text).
    """
    if only_analysed and parsers.detect(path).name == "datalogger":
        ports = analysis_ports(False, other_hands=_other_hands(path, sensor))
        return parsers.read(path, robot=robot, lenient=lenient, clock=clock, ports=ports)
    return parsers.read(path, robot=robot, lenient=lenient, clock=clock)


def analyze_source(
    path: str | os.PathLike[str],
    options: SourceOptions | None = None,
    *,
    trial: Trial | None = None,
    design: Trial | None = None,
    design_offset_s: float | None = None,
    no_contact: Trial | None = None,
    whole_trial: bool = True,
) -> tuple[ImpactReport, Trial, Any]:
    """The report of one input, with the trial and the robot model used.

    Args:
        path: the input (named in the report's ``source``).
        options: reading and analysis options.
        trial: the input already read (None: read ``path``).
        design: designed motion to compare with.
        design_offset_s: designed t = 0 on the measured clock [s]; None aligns by the joints.
        no_contact: a run of the same motion without the collision.
        whole_trial: read every signal of ``path``; False: of a DataLogger set only those the analysis
            reads (see :func:`read_source`; with ``design`` or ``no_contact`` the commands too).

    Returns:
        (report, trial, robot model or None).
    """
    o = options or SourceOptions()
    if trial is None:
        only = not whole_trial and design is None and no_contact is None
        trial = read_source(path, robot=o.robot, lenient=o.lenient, clock=o.clock, only_analysed=only, sensor=o.sensor)
    model = None if o.no_robot else choose_robot(o.robot, trial)
    report = analyze_trial(
        trial,
        robot=model,
        sensor=o.sensor,
        tool=o.tool,
        design=design,
        design_offset_s=design_offset_s,
        no_contact=no_contact,
        params=o.params(),
        source=os.fspath(path),
    )
    return report, trial, model
