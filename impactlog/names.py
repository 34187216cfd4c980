"""Canonical signal names, column names and kinds shared by every part of impactlog.

Units are SI, angles in radians. A parser that reads a log writes these names, so the dynamics,
the analysis and the streamer find their inputs without configuration.
"""

from __future__ import annotations

# --- signal names -------------------------------------------------------------------------------
Q = "q"  # measured joint angles [rad], columns = joint names
DQ = "dq"  # measured joint velocities [rad/s]
DDQ = "ddq"  # joint accelerations [rad/s^2] (designed motions)
TAU = "tau"  # measured joint torques [N m]
Q_REF = "q_ref"  # commanded joint angles [rad]
BASE = "base"  # floating-base pose in the world: x y z qx qy qz qw
ZMP = "zmp"  # measured ZMP [m], world
ZMP_REF = "zmp_ref"  # reference ZMP [m], world unless frame says otherwise
COM = "com"  # centre of mass [m], world
EVENTS = "events"  # impacts, phases: see EVENT_COLUMNS
TOOL_POSE = "tool_pose"  # designed: world pose of the tool frame, x y z qx qy qz qw
TOOL_VELOCITY = "tool_velocity"  # designed: world-aligned tool twist at its origin, vx vy vz wx wy wz [m/s, rad/s]

WRENCH_PREFIX = "wrench/"
IMU_PREFIX = "imu/"


def wrench(sensor: str) -> str:
    """Signal name of the wrench measured by force/torque sensor ``sensor``."""
    return f"{WRENCH_PREFIX}{sensor}"


def imu_acc(sensor: str) -> str:
    """Signal name of the linear acceleration of IMU ``sensor`` [m/s^2]."""
    return f"{IMU_PREFIX}{sensor}/acc"


def imu_gyro(sensor: str) -> str:
    """Signal name of the angular velocity of IMU ``sensor`` [rad/s]."""
    return f"{IMU_PREFIX}{sensor}/gyro"


# --- sensors (hrpsys names) ----------------------------------------------------------------------
RFSENSOR, LFSENSOR, RHSENSOR, LHSENSOR = "rfsensor", "lfsensor", "rhsensor", "lhsensor"
FORCE_SENSORS = (RFSENSOR, LFSENSOR, RHSENSOR, LHSENSOR)
FOOT_SENSORS = (RFSENSOR, LFSENSOR)
HAND_SENSORS = (RHSENSOR, LHSENSOR)
GSENSOR, GYROMETER = "gsensor", "gyrometer"

# --- columns -------------------------------------------------------------------------------------
WRENCH_COLUMNS = ("fx", "fy", "fz", "tx", "ty", "tz")
POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
XYZ = ("x", "y", "z")
# events: one row per event at its start time; `code` indexes Signal.attrs["codes"]
EVENT_COLUMNS = ("code", "duration_s", "value")

# --- kinds ---------------------------------------------------------------------------------------
KIND_JOINT_POSITION = "joint_position"
KIND_JOINT_VELOCITY = "joint_velocity"
KIND_JOINT_ACCELERATION = "joint_acceleration"
KIND_JOINT_TORQUE = "joint_torque"
KIND_WRENCH = "wrench"
KIND_ACCELERATION = "acceleration"
KIND_ANGULAR_VELOCITY = "angular_velocity"
KIND_POSE = "pose"
KIND_POINT = "point"
KIND_EVENTS = "events"
KIND_SCALAR = "scalar"
KIND_OTHER = "other"

# default unit, kind of every canonical signal (parsers use these so that names agree everywhere)
CANONICAL: dict[str, tuple[str, str]] = {
    Q: ("rad", KIND_JOINT_POSITION),
    Q_REF: ("rad", KIND_JOINT_POSITION),
    DQ: ("rad/s", KIND_JOINT_VELOCITY),
    DDQ: ("rad/s^2", KIND_JOINT_ACCELERATION),
    TAU: ("N m", KIND_JOINT_TORQUE),
    BASE: ("m", KIND_POSE),
    ZMP: ("m", KIND_POINT),
    ZMP_REF: ("m", KIND_POINT),
    COM: ("m", KIND_POINT),
    EVENTS: ("", KIND_EVENTS),
}


def canonical_unit_kind(name: str) -> tuple[str, str]:
    """Unit and kind of a canonical signal name; ("", "other") for any other name."""
    if name in CANONICAL:
        return CANONICAL[name]
    if name.startswith(WRENCH_PREFIX):
        return ("N, N m", KIND_WRENCH)
    if name.startswith(IMU_PREFIX) and name.endswith("/acc"):
        return ("m/s^2", KIND_ACCELERATION)
    if name.startswith(IMU_PREFIX) and name.endswith("/gyro"):
        return ("rad/s", KIND_ANGULAR_VELOCITY)
    return ("", KIND_OTHER)


# --- trial roles ---------------------------------------------------------------------------------
ROLE_DESIGNED, ROLE_MEASURED, ROLE_SIMULATED = "designed", "measured", "simulated"
ROLES = (ROLE_DESIGNED, ROLE_MEASURED, ROLE_SIMULATED)

NS_PER_S = 1_000_000_000

# --- physical constants ------------------------------------------------------------------------
#: standard gravity [m/s^2] (CGPM 1901): the one value the dynamics, the designer and the MuJoCo model use
GRAVITY = 9.80665
