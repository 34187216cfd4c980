"""Impact task files: TOML in, frozen dataclasses out, every key validated.

A task says where the feet stand in the task frame Σb (X forward, Z up, soles flat on z = 0), the key
postures (end-effector targets and joint angles), the impact segment (start and impact postures,
travel time tf, velocity of the hand or the tool at impact in Σb) and the swing-back. See
``examples/nailing.toml`` for a commented example; the README lists every key.

Errors name the key (``impact.duration_s``), what was expected and what was found, then the file.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

from impactlog.design.task_tables import TableReader as TableReader  # public here too (optimize.spec)
from impactlog.design.task_tables import TaskTable
from impactlog.errors import DesignError
from impactlog.robot import load_robot

HALF_SITTING = "half_sitting"
"""Built-in posture name: the robot's half-sitting posture with the feet where the task puts them."""
VELOCITY_FRAMES = ("hand", "tool")
START_VELOCITIES = ("zero", "impact", "follow_through")
PLACEMENTS = ("fixed", "auto")
DEFAULT_ARM = tuple(f"RARM_JOINT{i}" for i in range(6))
#: upper bounds on what a task file may ask for (issue 16): the rate (hrpsys runs at 200-1000 Hz), each
#: phase's duration or hold, the frames of the whole motion (2e6 frames x 30 joints = 0.5 GB of q, dq,
#: ddq), and the IK iterations
MAX_RATE_HZ = 10_000.0
MAX_PHASE_S = 600.0
MAX_FRAMES = 2_000_000
MAX_IK_ITERATIONS = 100_000


@dataclass(frozen=True)
class Target:
    """A target for one frame in Σb; either part may be absent.

    Attributes:
        position: (x, y, z) [m] or None.
        rpy_deg: (roll, pitch, yaw) [deg], R = Rz(yaw) Ry(pitch) Rx(roll), or None.
    """

    position: tuple[float, float, float] | None = None
    rpy_deg: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Posture:
    """A key posture: end-effector targets and fixed joint angles; the IK fills in the rest.

    Attributes:
        name: the posture's name in the task.
        hand: target of the hand frame (O_r5).
        tool: target of the tool frame (the hammer head).
        waist: target of the base link.
        joints_deg: joint name -> angle [deg], held exactly (chest, head, gripper...).
    """

    name: str
    hand: Target | None = None
    tool: Target | None = None
    waist: Target | None = None
    joints_deg: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Foot:
    """A fixed contact: a sole flat on the floor.

    Attributes:
        name: sole name of the robot (``rsole``/``lsole``).
        position: (x, y) of the sole frame in Σb [m].
        yaw_deg: heading of the sole about Zb [deg].
    """

    name: str
    position: tuple[float, float]
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class Approach:
    """From a start posture to the impact segment's start posture, rest-to-rest.

    Attributes:
        start: posture name (``half_sitting`` or one of the task's postures).
        duration_s: travel time [s]; 0 starts the motion at the impact's start posture.
        hold_s: time to hold the start posture before the impact segment [s].
    """

    start: str = HALF_SITTING
    duration_s: float = 2.0
    hold_s: float = 0.2


@dataclass(frozen=True)
class Impact:
    """The impact segment.

    Attributes:
        start: posture the segment starts from (at rest).
        target: posture at impact (the tool frame at the impact point).
        duration_s: travel time tf [s].
        joints: the limb's joints driven by q̇f = J⁻¹[v; ω] (6 for a 6×6 Jacobian).
        velocity_frame: ``hand`` (the wrist O_r5, as in the paper) or ``tool``: whose velocity is given.
        linear_velocity_mps: v_f in Σb [m/s].
        angular_velocity_rad_s: ω_f in Σb [rad/s] (the file gives ``angular_velocity_dps`` in deg/s).
        adjust_start: when the start posture makes a joint's profile infeasible, move that joint's start
            angle to the nearest angle in its feasible band (the report says how far the hand moved).
        backswing: keep the start posture and, when it makes a joint's profile infeasible, insert a
            rest-to-rest backswing of the limb from the start into its feasible bands before the profile
            (the motion then starts where the task says; the report gives the backswing's posture).
        backswing_s: the backswing's duration [s] (None: the shortest within the velocity and
            acceleration limits, with a 25 % margin).
    """

    start: str
    target: str
    duration_s: float
    linear_velocity_mps: tuple[float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]
    joints: tuple[str, ...] = DEFAULT_ARM
    velocity_frame: str = "hand"
    adjust_start: bool = False
    backswing: bool = False
    backswing_s: float | None = None


@dataclass(frozen=True)
class MeasuredVelocity:
    """Joint velocities taken from a measured (or simulated) trial, for the swing-back's start.

    Attributes:
        source: anything ``impactlog`` reads (trial directory, DataLogger set, pattern, MCAP); relative
            paths resolve against the task file.
        time_s: time in that trial to take them at [s] (just after the impact).
    """

    source: str
    time_s: float


@dataclass(frozen=True)
class SwingBack:
    """After impact: back to a posture, rest-to-rest with continuous acceleration.

    Attributes:
        target: posture to return to.
        duration_s: swing-back time [s].
        start_velocity: ``zero`` (the original tool: zero velocity after impact), ``impact`` (continue
            from the impact velocity: no jump), a float r: start at r × the impact velocity (r = 0.3
            for a partly elastic blow), ``follow_through`` (no velocity step: the limb decelerates from the
            impact velocity to rest within the acceleration limit, as it must when it meets no nail, and
            swings back from there), or a MeasuredVelocity: the joint velocities a measured trial
            had just after its impact (TOML: ``start_velocity = { trial = "run42", time_s = 0.70 }``).
        hold_s: time to hold the final posture [s].
        trigger: when the robot starts it: ``timed`` (at the designed impact time, the original tool)
            or ``on_contact`` (when the wrist F/T sensor detects the contact: ``impactlog simulate``).
    """

    target: str
    duration_s: float = 1.0
    start_velocity: str | float | MeasuredVelocity = "zero"
    hold_s: float = 0.5
    trigger: str = "timed"


@dataclass(frozen=True)
class IkOptions:
    """Inverse-kinematics settings.

    Attributes:
        position_tolerance_m: accepted position residual [m].
        orientation_tolerance_deg: accepted orientation residual [deg].
        max_iterations: Gauss-Newton iterations per posture.
        damping: Levenberg-Marquardt damping of the least squares.
        com_weight: weight of keeping the CoM's ground projection at the centre of the feet (0 = off).
        posture_weight: weight of staying near the half-sitting posture (regularisation).
    """

    position_tolerance_m: float = field(default=1e-4, metadata={"lo": 0.0, "lo_open": True})
    orientation_tolerance_deg: float = field(default=0.05, metadata={"lo": 0.0, "lo_open": True})
    max_iterations: int = field(default=300, metadata={"hi": MAX_IK_ITERATIONS})
    damping: float = field(default=1e-6, metadata={"lo": 0.0})
    com_weight: float = field(default=10.0, metadata={"lo": 0.0})
    posture_weight: float = field(default=0.03, metadata={"lo": 0.0})


@dataclass(frozen=True)
class Checks:
    """Limit checks over the whole motion.

    Attributes:
        velocity_scale: fraction of the model's velocity limits allowed.
        acceleration_limit_rad_s2: joint acceleration limit [rad/s²] (the model has none).
        min_zmp_margin_m: smallest accepted distance of the ZMP inside the support polygon [m].
        self_collision: check self-collision on the simulator's link pairs (coal on the model's collision
            shapes): a contact anywhere in the motion is a violation naming the links, the time and the
            depth; false turns the check off (the report says so).
        collision_is_error: always true (self-collision is a hard constraint; false is refused).
        min_clearance_m: the distance the key postures (and a backswing or moved start) keep between the
            links of every pair [m].
    """

    velocity_scale: float = field(default=1.0, metadata={"lo": 0.0, "lo_open": True})
    acceleration_limit_rad_s2: float = field(default=60.0, metadata={"lo": 0.0, "lo_open": True})
    min_zmp_margin_m: float = 0.01
    self_collision: bool = True
    collision_is_error: bool = True
    min_clearance_m: float = field(default=0.005, metadata={"lo": 0.0})


@dataclass(frozen=True)
class Task:
    """An impact task, as read from a TOML file.

    Attributes:
        name: task name (file stem by default).
        description: free text.
        robot: shipped robot name or model path (relative paths resolve against the task file).
        rate_hz: output rate [Hz] (hrpsys: 200).
        tool: the robot's tool (``robot.tools`` key).
        hand_frame: model frame of the hand (O_r5); empty: the frame of the impact limb's last joint.
        feet: the fixed contacts.
        placement: ``fixed`` (the feet where ``feet`` puts them) or ``auto`` (the designer shifts both
            feet together to where the impact profile is feasible from the start posture, or least
            infeasible, and reports where: ``impactlog.design.placement``).
        postures: key postures by name.
        approach, impact, swing_back: the three segments.
        ik, checks: options.
        path: the file the task was read from (None if built in code).
    """

    name: str
    impact: Impact
    swing_back: SwingBack
    feet: tuple[Foot, ...]
    postures: Mapping[str, Posture]
    description: str = ""
    robot: str = "tetsu"
    rate_hz: float = 200.0
    tool: str = "hammer"
    hand_frame: str = ""
    placement: str = "fixed"
    approach: Approach = field(default_factory=Approach)
    ik: IkOptions = field(default_factory=IkOptions)
    checks: Checks = field(default_factory=Checks)
    path: Path | None = None

    def posture(self, name: str) -> Posture:
        """The posture ``name``; DesignError listing the task's postures."""
        if name == HALF_SITTING:
            return Posture(HALF_SITTING)
        try:
            return self.postures[name]
        except KeyError:
            raise DesignError(
                f"unknown posture '{name}'; the task has: {', '.join([HALF_SITTING, *self.postures])}"
            ) from None


# --- reading ---------------------------------------------------------------------------------------


_TOP = (
    "name",
    "description",
    "robot",
    "rate_hz",
    "tool",
    "hand_frame",
    "placement",
    "feet",
    "postures",
    "approach",
    "impact",
    "swing_back",
    "ik",
    "checks",
    "optimize",  # read by impactlog.optimize.spec; the designer ignores it
)
_Options = TypeVar("_Options", "IkOptions", "Checks")
_TARGET = ("position", "rpy_deg")
_POSTURE = ("hand", "tool", "waist", "joints_deg")


def _keys_of(options: type) -> tuple[str, ...]:
    """The keys of the task table that sets the dataclass ``options``: its fields, in order."""
    return tuple(f.name for f in fields(options))


def _options(table: TaskTable | None, default: _Options) -> _Options:
    """The options dataclass ``default`` with what ``table`` sets (None: no table): each field read by the
    type of its default (bool, int, float), in field order, within the bounds of its metadata (``lo``,
    ``lo_open``, ``hi``; see ``IkOptions``)."""
    if table is None:
        return default
    values: list[Any] = []
    for f in fields(default):
        d = getattr(default, f.name)
        if isinstance(d, bool):
            values.append(table.boolean(f.name, d))
        elif isinstance(d, int):
            values.append(table.integer(f.name, d, **f.metadata))
        else:
            values.append(table.number(f.name, d, **f.metadata))
    return type(default)(*values)


def _target(r: TaskTable, k: str) -> Target | None:
    t = r.table(k, _TARGET)
    if t is None:
        return None
    if not (t.has("position") or t.has("rpy_deg")):
        raise r.error(k, "expected 'position' and/or 'rpy_deg', found neither")
    pos = t.vector("position", 3) if t.has("position") else None
    rpy = t.vector("rpy_deg", 3) if t.has("rpy_deg") else None
    return Target(pos, rpy)  # type: ignore[arg-type]


def _posture(r: TaskTable, name: str) -> Posture:
    p = r.table(name, _POSTURE, required=True)
    assert p is not None
    joints: list[tuple[str, float]] = []
    raw = p.raw("joints_deg", {})
    if not isinstance(raw, dict):
        raise p.error("joints_deg", f"expected a table joint name = angle [deg], found {raw!r}")
    for jn, v in raw.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise p.error(f"joints_deg.{jn}", f"expected an angle in degrees, found {v!r}")
        joints.append((str(jn), float(v)))
    post = Posture(name, _target(p, "hand"), _target(p, "tool"), _target(p, "waist"), tuple(joints))
    if not (post.hand or post.tool or post.waist or post.joints_deg):
        raise r.error(name, "empty posture; give at least one of hand, tool, waist, joints_deg")
    return post


def parse_task(data: Mapping[str, Any], *, file: str = "<task>", path: Path | None = None) -> Task:
    """A Task from the parsed TOML mapping ``data``; ``file`` names the source in messages."""
    top = TaskTable(data, "", file, _TOP)
    name = top.string("name", default=path.stem if path else "task")
    # feet
    feet_t = top.table("feet", ("rsole", "lsole"), required=True)
    assert feet_t is not None
    feet = []
    for sole in ("rsole", "lsole"):
        f = feet_t.table(sole, ("position", "yaw_deg"), required=True)
        assert f is not None
        pos = f.vector("position", 2)
        feet.append(Foot(sole, (pos[0], pos[1]), f.number("yaw_deg", 0.0)))
    # postures
    raw_p = top.raw("postures", None)
    if not isinstance(raw_p, dict) or not raw_p:
        raise top.error("postures", f"expected a table of named postures ([postures.NAME]), found {raw_p!r}")
    if HALF_SITTING in raw_p:
        raise top.error(f"postures.{HALF_SITTING}", "this name is built in (the robot's half-sitting posture)")
    preader = TaskTable(raw_p, "postures", file, tuple(raw_p))
    postures = {n: _posture(preader, n) for n in raw_p}
    valid = (HALF_SITTING, *postures)

    def posture_ref(r: TaskTable, k: str, default: str | None = None) -> str:
        v = r.string(k, default)
        if v not in valid:
            raise r.error(k, f"unknown posture {v!r}; the task has: {', '.join(valid)}")
        return v

    # impact
    it = top.table(
        "impact",
        (
            "start",
            "target",
            "duration_s",
            "joints",
            "velocity_frame",
            "linear_velocity_mps",
            "angular_velocity_dps",
            "adjust_start",
            "backswing",
            "backswing_s",
        ),
        required=True,
    )
    assert it is not None
    joints = it.raw("joints", list(DEFAULT_ARM))
    if not (isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)):
        raise it.error("joints", f"expected a list of joint names, found {joints!r}")
    if len(set(joints)) != len(joints):
        raise it.error("joints", f"duplicate joint names in {joints!r}")
    w = it.vector("angular_velocity_dps", 3)
    impact = Impact(
        start=posture_ref(it, "start"),
        target=posture_ref(it, "target"),
        duration_s=it.number("duration_s", lo=0.0, lo_open=True, hi=MAX_PHASE_S),
        linear_velocity_mps=it.vector("linear_velocity_mps", 3),  # type: ignore[arg-type]
        angular_velocity_rad_s=tuple(math.radians(x) for x in w),  # type: ignore[arg-type]
        joints=tuple(joints),
        velocity_frame=it.string("velocity_frame", "hand", VELOCITY_FRAMES),
        adjust_start=it.boolean("adjust_start", False),
        backswing=it.boolean("backswing", False),
        backswing_s=it.number("backswing_s", lo=0.0, lo_open=True) if it.raw("backswing_s") is not None else None,
    )
    if impact.adjust_start and impact.backswing:
        raise it.error("backswing", "adjust_start and backswing exclude each other: keep one")
    if impact.start == impact.target:
        raise it.error("target", f"the impact target must differ from the start posture, both are {impact.start!r}")
    # approach
    at = top.table("approach", ("start", "duration_s", "hold_s"))
    approach = Approach()
    if at is not None:
        approach = Approach(
            posture_ref(at, "start", HALF_SITTING),
            at.number("duration_s", 2.0, lo=0.0, hi=MAX_PHASE_S),
            at.number("hold_s", 0.2, lo=0.0, hi=MAX_PHASE_S),
        )
    # swing-back
    st = top.table("swing_back", ("target", "duration_s", "start_velocity", "hold_s", "trigger"), required=True)
    assert st is not None
    sv_raw = st.raw("start_velocity", "zero")
    sv: str | float | MeasuredVelocity
    if isinstance(sv_raw, str):
        sv = st.string("start_velocity", "zero", choices=START_VELOCITIES)
    elif isinstance(sv_raw, dict):
        mt = st.table("start_velocity", ("trial", "time_s"))
        assert mt is not None
        sv = MeasuredVelocity(mt.string("trial"), mt.number("time_s", lo=0.0))
    else:
        sv = st.number("start_velocity", lo=-1.0, hi=1.0)
    swing = SwingBack(
        posture_ref(st, "target"),
        st.number("duration_s", 1.0, lo=0.0, lo_open=True, hi=MAX_PHASE_S),
        sv,
        st.number("hold_s", 0.5, lo=0.0, hi=MAX_PHASE_S),
        st.string("trigger", "timed", choices=("timed", "on_contact")),
    )
    # options
    ik = _options(top.table("ik", _keys_of(IkOptions)), IkOptions())
    ct = top.table("checks", _keys_of(Checks))
    checks = _options(ct, Checks())
    if ct is not None and not checks.collision_is_error:
        raise ct.error(
            "collision_is_error",
            "self-collision is a hard constraint; set self_collision = false to design without the check",
        )
    rate_hz = top.number("rate_hz", 200.0, lo=0.0, lo_open=True, hi=MAX_RATE_HZ)
    total_s = approach.duration_s + approach.hold_s + impact.duration_s + swing.duration_s + swing.hold_s
    if rate_hz * total_s > MAX_FRAMES:
        raise top.error(
            "rate_hz",
            f"{rate_hz:g} Hz over the {total_s:g} s of the motion is {rate_hz * total_s:.3g} frames, more than the "
            f"{MAX_FRAMES:.0e} a task may ask for",
        )
    return Task(
        name=name,
        description=top.string("description", ""),
        robot=top.string("robot", "tetsu"),
        rate_hz=rate_hz,
        tool=top.string("tool", "hammer"),
        hand_frame=top.string("hand_frame", ""),
        placement=top.string("placement", "fixed", choices=PLACEMENTS),
        feet=tuple(feet),
        postures=postures,
        approach=approach,
        impact=impact,
        swing_back=swing,
        ik=ik,
        checks=checks,
        path=path,
    )


def read_task_file(path: str | Path) -> dict[str, Any]:
    """The parsed TOML of a task file (not validated; ``parse_task`` does that).

    Raises:
        DesignError: the file cannot be read, is not UTF-8, or has a TOML syntax error (line and column).
    """
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as exc:
        raise DesignError(f"cannot read task file ({exc.strerror}): {p}") from exc
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise DesignError(f"task file is not UTF-8 text (byte {exc.start}): {p}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"invalid TOML ({exc}): {p}") from exc


def load_task(path: str | Path) -> Task:
    """Read and validate a TOML task file.

    Raises:
        DesignError: a TOML syntax error (with line and column) or an invalid key (named).
    """
    p = Path(path)
    return parse_task(read_task_file(p), file=str(p), path=p)


def task_robot(task: Task) -> Any:
    """The RobotModel a task names: a shipped name, or a model path (relative to the task file)."""
    spec = task.robot
    if task.path is not None and ("/" in spec or spec.endswith((".urdf", ".wrl"))):
        p = Path(spec)
        if not p.is_absolute():
            spec = str((task.path.parent / p).resolve())
    return load_robot(spec)
