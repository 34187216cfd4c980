"""Rerun entity paths: the one vocabulary shared by the streamer and the blueprints.

``impactlog.stream`` logs data at these paths; ``impactlog.blueprints`` lays views out over them.
Neither hard-codes a path of its own. Everything 3-D is expressed in the world frame (z up,
metres) unless stated.

Layout of a recording::

    /measured/<robot>/visual_geometries/<link>/visual_<i>   measured robot meshes (solid)
    /measured/kin/<root>/<joint>/<joint>/...               its kinematic tree: one entity per joint,
                                                           static origin + temporal rotation
    /torque_model/...                                      a second copy of the measured robot
    /designed/...                                          the designed motion (ghost)
    /wrenches/force/<sensor>                               one force arrow per F/T sensor (Arrows3D)
    /wrenches/torque/<sensor>                              three orthogonal torque arrows per sensor
    /floor/...                                             ZMP, GCoM, support polygon, footprints
    /events/markers                                        impact markers (Points3D) at the tool
    /events/state/<kind>                                   StateChange lanes, one per kind of event
    /plots/...                                             every time series (Scalars)
    /blow_<key>/...                                        `view --catalog`: one robot per blow
    /plots/blows/<quantity>/<key>                          ... and its force, tool speed, ZMP (t=0: contact)
"""

from __future__ import annotations

# --- robot copies --------------------------------------------------------------------------------
MEASURED = "measured"
"""The measured (or simulated) robot, drawn solid, carrying the force arrows."""
TORQUE_MODEL = "torque_model"
"""A second copy of the measured robot, carrying the torque arrows (as in the original tool)."""
DESIGNED = "designed"
"""The designed motion, drawn as a semi-transparent ghost."""
ROBOT_COPIES = (MEASURED, TORQUE_MODEL, DESIGNED)

KIN = "kin"
"""Sub-path of a robot copy holding its kinematic tree (one entity per joint)."""
VISUAL_GEOMETRIES = "visual_geometries"
"""Sub-path (below ``/<copy>/<robot name>``) of the visual meshes, as Rerun's URDF importer names it."""


def robot_root(copy: str) -> str:
    """Entity path of one robot copy (``/measured``)."""
    return f"/{copy}"


def kinematic_root(copy: str) -> str:
    """Entity path of the kinematic tree of one robot copy (``/measured/kin``)."""
    return f"/{copy}/{KIN}"


# --- wrenches ------------------------------------------------------------------------------------
WRENCHES = "/wrenches"
FORCES = "/wrenches/force"
TORQUES = "/wrenches/torque"
WRENCH_SCALE_NOTE = "/wrenches/scale"
"""TextDocument that states the N->m and N m->m scales of the arrows."""


def force_arrow(sensor: str) -> str:
    """Entity of the force arrow of ``sensor``."""
    return f"{FORCES}/{sensor}"


def torque_arrows(sensor: str) -> str:
    """Entity of the three torque arrows of ``sensor``."""
    return f"{TORQUES}/{sensor}"


# --- floor (stability) ---------------------------------------------------------------------------
FLOOR = "/floor"
ZMP_FT = "/floor/zmp_ft"
"""ZMP computed from the foot F/T sensors (Points3D on z=0)."""
ZMP_MULTIBODY = "/floor/zmp_multibody"
"""ZMP computed from the multibody dynamics of the measured motion."""
ZMP_LOGGED = "/floor/zmp_logged"
"""The ZMP signal the log itself holds (``zmp``), when present."""
ZMP_DESIGNED = "/floor/zmp_designed"
"""ZMP of the designed motion (multibody)."""
GCOM = "/floor/gcom"
"""Ground projection of the centre of mass."""
FLOOR_SCALE = "/floor/scale"
"""A 10 cm scale bar on the floor (LineStrips3D, labelled)."""
FLOOR_LEGEND = "/floor/legend"
"""What the floor markers are (TextDocument)."""


FLOOR_LABELS = "/floor/labels"
"""The floor markers' labels, each offset from its point with a leader line (top-down view only: the
labels of points that coincide, e.g. the F/T ZMP under the GCoM, were written over each other)."""


def floor_label(point: str) -> str:
    """Entity of the offset label (Points3D) of a floor point (``/floor/gcom`` -> ``/floor/labels/gcom``)."""
    return f"{FLOOR_LABELS}/{point.rsplit('/', 1)[-1]}"


def floor_leader(point: str) -> str:
    """Entity of the leader line (LineStrips3D) from a floor point to its label."""
    return f"{floor_label(point)}_leader"


def trail(point: str) -> str:
    """Entity of the fading trail (LineStrips3D) of a floor point (``/floor/zmp_ft`` -> ``/floor/zmp_ft_trail``)."""
    return f"{point}_trail"


SUPPORT_POLYGON = "/floor/support_polygon"
"""Convex hull of the feet in contact (LineStrips3D, closed)."""
FOOTPRINTS = "/floor/footprints"
"""Sole rectangles (LineStrips3D, one strip per sole)."""
FLOOR_GRID = "/floor/grid"
TRAIL_S = 0.5
"""Length of the ZMP / GCoM trail drawn on the floor [s]."""

# --- the task's scene (a simulated trial's wall, balsa block and nail) -----------------------------
SCENE = "/scene"
SCENE_WALL = "/scene/wall"
"""The wall the block is fixed to (a wireframe box: the camera looks at the robot through it)."""
SCENE_BLOCK = "/scene/block"
"""The balsa block the nail is driven into."""
SCENE_NAIL = "/scene/nail"
SCENE_TARGET = "/scene/target"
"""The task's nail target (the designed point of impact), a labelled marker."""
"""The nail (head and shank); its transform moves it by the simulated ``nail_depth``."""

# --- events --------------------------------------------------------------------------------------
EVENTS = "/events"
EVENT_MARKERS = "/events/markers"
EVENT_STATE = "/events/state"
EVENT_LOG = "/events/log"

# --- plots ---------------------------------------------------------------------------------------
PLOTS = "/plots"
WRENCH_PLOTS = "/plots/wrench"
ZMP_PLOTS = "/plots/zmp"
JOINT_PLOTS = "/plots/joints"
JOINTS_MEASURED = "/plots/joints/measured"
JOINTS_DESIGNED = "/plots/joints/designed"
JOINTS_ERROR = "/plots/joints/error"
JOINT_KEY = "/plots/joint_key"
"""The colour key of the limb plots (a text: per limb, its joints in colour order), their legend."""
LIMBS = ("rleg", "lleg", "rarm", "larm", "torso")
"""Joint plots are split by limb (``limb_of``): one entity per limb below each of the three above."""


def limb_of(joint: str) -> str:
    """The limb of a joint name (``RLEG_JOINT3`` -> ``rleg``; ``left_knee_joint`` -> ``lleg``; else ``torso``)."""
    n = joint.lower()
    for limb in LIMBS[:4]:
        if n.startswith(limb):
            return limb
    side = "r" if n.startswith(("r_", "right")) else "l" if n.startswith(("l_", "left")) else ""
    if side and any(k in n for k in ("leg", "hip", "knee", "ankle", "foot")):
        return side + "leg"
    if side and any(k in n for k in ("arm", "shoulder", "elbow", "wrist", "hand", "gripper")):
        return side + "arm"
    return "torso"


def joint_limb_plot(series: str, limb: str) -> str:
    """Entity of one limb's joints in ``JOINTS_MEASURED``, ``JOINTS_DESIGNED`` or ``JOINTS_ERROR``."""
    return f"{series}/{limb}"


"""Designed minus measured joint angle [rad], one series per joint."""
JOINT_VELOCITY = "/plots/joint_velocity"
"""Joint velocity of the designed motion and its limits [rad/s]."""
ZMP_MARGIN = "/plots/zmp_margin"
"""Signed distance of the ZMP to the support polygon edge [m] (negative outside)."""
TOOL_SPEED = "/plots/tool_speed"
"""Speed of the tool (hammer head) [m/s]."""
SIGNALS = "/plots/signals"
"""Every other signal of a trial, under its own name."""

NOTES = "/notes"


def wrench_plot(sensor: str) -> str:
    """Entity of the six wrench components of ``sensor`` (fx fy fz tx ty tz)."""
    return f"{WRENCH_PLOTS}/{sensor}"


def wrench_component_plot(sensor: str, group: str) -> str:
    """Entity of the force (``group="force"``) or torque (``"torque"``) components of ``sensor``."""
    return f"{WRENCH_PLOTS}/{sensor}/{group}"


def zmp_plot(axis: str) -> str:
    """Entity holding the ZMP series and polygon bounds along ``axis`` ("x" or "y")."""
    return f"{ZMP_PLOTS}/{axis}"


def signal_plot(name: str) -> str:
    """Entity of any other signal, under its own (store) name."""
    return f"{SIGNALS}/{name}"


# --- blows of a catalog (``impactlog view --catalog``) ----------------------------------------------
BLOW_COPY_PREFIX = "blow_"
"""The robot of each selected blow is a copy named ``blow_<key>`` (``/blow_b01/...``): one entity-path
part, as Rerun's URDF importer takes its prefix."""
BLOW_PLOTS = "/plots/blows"
"""The overlaid series of the selected blows, time 0 = contact: ``/plots/blows/<quantity>/<key>``."""
BLOW_QUANTITIES = ("force", "tool_speed", "zmp_x", "zmp_y")
"""What is overlaid per blow: wrist force magnitude [N], tool speed [m/s], ZMP x and y [m]."""


def blow_copy(key: str) -> str:
    """Robot copy name of blow ``key`` (``blow_b01``; its entities are under ``/blow_b01``)."""
    return f"{BLOW_COPY_PREFIX}{key}"


def blow_plot(quantity: str, key: str) -> str:
    """Entity of one overlaid series: ``quantity`` (one of ``BLOW_QUANTITIES``) of blow ``key``."""
    return f"{BLOW_PLOTS}/{quantity}/{key}"


# --- timelines -----------------------------------------------------------------------------------
TIMELINE = "time"
"""Duration since the trial's time origin; every entity has it."""
LOG_TIME = "log_time"
"""Absolute time of the source (epoch), where the trial knows its ``start_ns``."""
