"""The search variables and how a set of values becomes a task.

Each variable changes one thing in the task (a frozen ``impactlog.design.task.Task``, so the designer
runs on it unchanged); ``initial_value`` reads the task's own value (offsets 0, scales 1).

| name | unit | what it changes |
|---|---|---|
| ``t_f`` | s | ``impact.duration_s`` (snapped to the task's 1/rate_hz grid) |
| ``speed_scale`` | 1 | scales the impact twist v_f, ω_f |
| ``impact_pitch_deg``, ``impact_yaw_deg`` | deg | turn the impact twist about Yb, then Zb (its direction) |
| ``start_dx_m``, ``start_dy_m``, ``start_dz_m`` | m | move the start posture's hand (else tool) position target |
| ``start_pitch_deg`` | deg | offset of that target's pitch |
| ``feet_dx_m``, ``feet_dy_m`` | m | move both soles in Σb (the placement; the nail stays where it is) |
| ``swing_back_s`` | s | ``swing_back.duration_s`` (snapped to the grid) |
| ``swing_back_velocity`` | 1 | ``swing_back.start_velocity`` as a fraction r of the impact velocity, in [-1, 1] |
| ``stabilizer_<gain>`` | the gain's | one field of the simulator's ``StabilizerGains`` (``stabilizer_k_dcm``, ...) |

The ``stabilizer_*`` variables change the simulation, not the task (``stabilizer_gains``); the others
change the task (``apply_variables``), so a candidate that differs from another only in the gains has
the same design (``task_values`` is what the design depends on).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from impactlog.design.task import HALF_SITTING, MeasuredVelocity, Posture, Target, Task
from impactlog.errors import OptimizeError, SimulationError
from impactlog.simulate.stabilizer import StabilizerGains

STABILIZER_PREFIX = "stabilizer_"
"""Variables named ``stabilizer_<field>`` set that field of the simulator's ``StabilizerGains``."""
_GAIN_DOCS: dict[str, tuple[str, str]] = {
    "k_tpcc_p": ("1/s", "TPCC ZMP feedback gain"),
    "k_tpcc_x": ("1/s", "TPCC CoM feedback gain"),
    "k_brot_p": ("1/s", "body rotation feedback gain"),
    "k_brot_tc": ("s", "body rotation offset time constant"),
    "k_dcm": ("1", "DCM feedback gain of the commanded ZMP"),
    "ankle_damping_nms_per_rad": ("N m s/rad", "ankle damping control's damping D"),
    "ankle_time_const_s": ("s", "ankle damping control's return time constant T"),
    "max_dcom_m": ("m", "limit of the stabilizer's CoM offset"),
    "max_rot_rad": ("rad", "limit of the stabilizer's body and sole rotation offsets"),
}


@dataclass(frozen=True)
class Variable:
    """A kind of search variable.

    Attributes:
        name: the key in ``[optimize.variables]``.
        unit: its unit (``1`` for a ratio).
        doc: what it changes.
    """

    name: str
    unit: str
    doc: str


VARIABLES: dict[str, Variable] = {
    v.name: v
    for v in (
        Variable("t_f", "s", "impact travel time tf (impact.duration_s), snapped to the 1/rate_hz grid"),
        Variable("speed_scale", "1", "scale of the impact twist (v_f and ω_f)"),
        Variable("impact_pitch_deg", "deg", "rotation of the impact twist about Yb (its direction)"),
        Variable("impact_yaw_deg", "deg", "rotation of the impact twist about Zb"),
        Variable("start_dx_m", "m", "Xb offset of the impact start posture's hand (else tool) target"),
        Variable("start_dy_m", "m", "Yb offset of that target"),
        Variable("start_dz_m", "m", "Zb offset of that target"),
        Variable("start_pitch_deg", "deg", "pitch offset of that target's orientation"),
        Variable("feet_dx_m", "m", "Xb offset of both soles (where the robot stands)"),
        Variable("feet_dy_m", "m", "Yb offset of both soles"),
        Variable("swing_back_s", "s", "swing-back duration (swing_back.duration_s), snapped to the grid"),
        Variable("swing_back_velocity", "1", "swing-back start velocity as a fraction of the impact velocity"),
        *(
            Variable(
                STABILIZER_PREFIX + f.name,
                _GAIN_DOCS.get(f.name, ("", ""))[0] or "see StabilizerGains",
                f"stabilizer: {_GAIN_DOCS.get(f.name, ('', f.name))[1]} "
                f"(StabilizerGains.{f.name}, default {f.default:g})",
            )
            for f in fields(StabilizerGains)
        ),
    )
}
"""Every variable by name; the ``stabilizer_*`` ones follow the fields of ``StabilizerGains``."""


def is_gain(name: str) -> bool:
    """``name`` is a stabilizer-gain variable (it changes the simulation, not the task)."""
    return name.startswith(STABILIZER_PREFIX) and name in VARIABLES


def _start_posture(task: Task, name: str) -> tuple[Posture, str]:
    """The impact start posture and which of its targets (``hand``/``tool``) the start_* variables move."""
    pname = task.impact.start
    if pname == HALF_SITTING:
        raise OptimizeError(
            f"variable '{name}': the impact starts from the built-in posture {HALF_SITTING!r}, which has no target "
            "to move; start the impact from a posture of the task"
        )
    p = task.posture(pname)
    want_rot = name == "start_pitch_deg"
    for which in ("hand", "tool"):
        t: Target | None = getattr(p, which)
        if t is not None and (t.rpy_deg if want_rot else t.position) is not None:
            return p, which
    what = "an rpy_deg" if want_rot else "a position"
    raise OptimizeError(
        f"variable '{name}': the impact start posture '{pname}' has no hand or tool target with {what} to offset"
    )


def initial_value(task: Task, name: str) -> float:
    """The task's own value of variable ``name`` (0 for offsets, 1 for the speed scale).

    Raises:
        OptimizeError: an unknown name (lists them), or a variable the task cannot have.
    """
    if name not in VARIABLES:
        raise OptimizeError(f"unknown variable {name!r}; the variables are: {', '.join(VARIABLES)}")
    if is_gain(name):
        return float(getattr(StabilizerGains(), name.removeprefix(STABILIZER_PREFIX)))
    if name == "t_f":
        return task.impact.duration_s
    if name == "speed_scale":
        return 1.0
    if name == "swing_back_s":
        return task.swing_back.duration_s
    if name == "swing_back_velocity":
        sv = task.swing_back.start_velocity
        if isinstance(sv, MeasuredVelocity):
            raise OptimizeError(
                "variable 'swing_back_velocity': the task's swing_back.start_velocity is taken from a measured "
                f"trial ({sv.source}); give it as a ratio or 'zero' to optimise it"
            )
        return {"zero": 0.0, "impact": 1.0}[sv] if isinstance(sv, str) else float(sv)
    if name.startswith("start_"):
        _start_posture(task, name)  # the task must have something to move
    return 0.0


def check_variables(task: Task, names: tuple[str, ...]) -> None:
    """OptimizeError when a variable cannot apply to ``task`` (say which and why)."""
    for n in names:
        initial_value(task, n)


def check_bound(name: str, lower: float, upper: float) -> str:
    """Why ``[lower, upper]`` is not a valid range for variable ``name`` ('' when it is): a stabilizer
    gain's range must hold only values the stabilizer accepts (its own validation decides)."""
    if not is_gain(name):
        return ""
    field_name = name.removeprefix(STABILIZER_PREFIX)
    for x in (lower, upper):
        try:
            StabilizerGains(**{field_name: x})
        except SimulationError as exc:
            return f"the range [{lower:g}, {upper:g}] holds a value the stabilizer refuses ({exc})"
    return ""


def task_values(values: Mapping[str, float]) -> dict[str, float]:
    """The values the design depends on (every variable but the stabilizer gains)."""
    return {n: float(x) for n, x in values.items() if not is_gain(n)}


def stabilizer_gains(
    values: Mapping[str, float], base: StabilizerGains | None = None
) -> tuple[StabilizerGains, dict[str, float]]:
    """The simulator's stabilizer gains with the ``stabilizer_*`` variables of ``values`` set.

    Returns:
        (gains, applied): ``applied`` holds the gain variables as given.

    Raises:
        OptimizeError: a gain the stabilizer refuses (names the variable).
    """
    base = StabilizerGains() if base is None else base
    changes = {n.removeprefix(STABILIZER_PREFIX): float(x) for n, x in values.items() if is_gain(n)}
    try:
        gains = replace(base, **changes) if changes else base
    except SimulationError as exc:
        raise OptimizeError(f"stabilizer gain variables {changes}: {exc}") from exc
    return gains, {STABILIZER_PREFIX + k: v for k, v in changes.items()}


def _snap(x: float, rate_hz: float) -> float:
    return round(x * rate_hz) / rate_hz


def _rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _with_target(p: Posture, which: str, t: Target) -> Posture:
    return replace(p, hand=t) if which == "hand" else replace(p, tool=t)


def apply_variables(task: Task, values: Mapping[str, float]) -> tuple[Task, dict[str, float]]:
    """The task with the variables set to ``values`` (the stabilizer gains are ignored here: they go to
    the simulation, ``stabilizer_gains``).

    Returns:
        (task, applied): ``applied`` holds the values the task really got (``t_f`` and
        ``swing_back_s`` on the sample grid, ``swing_back_velocity`` clipped to [-1, 1]).

    Raises:
        OptimizeError: an unknown variable, or one the task cannot have.
    """
    applied: dict[str, float] = {}
    for n in values:
        initial_value(task, n)  # names checked, and the task can take them
    v = task_values(values)
    imp, sb = task.impact, task.swing_back
    if "t_f" in v:
        applied["t_f"] = max(_snap(v["t_f"], task.rate_hz), 1.0 / task.rate_hz)
        imp = replace(imp, duration_s=applied["t_f"])
    if {"speed_scale", "impact_pitch_deg", "impact_yaw_deg"} & v.keys():
        s = v.get("speed_scale", 1.0)
        rot = _rot_z(v.get("impact_yaw_deg", 0.0)) @ _rot_y(v.get("impact_pitch_deg", 0.0))
        lin = s * rot @ np.asarray(imp.linear_velocity_mps)
        ang = s * rot @ np.asarray(imp.angular_velocity_rad_s)
        imp = replace(
            imp,
            linear_velocity_mps=tuple(float(x) for x in lin),  # type: ignore[arg-type]
            angular_velocity_rad_s=tuple(float(x) for x in ang),  # type: ignore[arg-type]
        )
        for n in ("speed_scale", "impact_pitch_deg", "impact_yaw_deg"):
            if n in v:
                applied[n] = v[n]
    if "swing_back_s" in v:
        applied["swing_back_s"] = max(_snap(v["swing_back_s"], task.rate_hz), 1.0 / task.rate_hz)
        sb = replace(sb, duration_s=applied["swing_back_s"])
    if "swing_back_velocity" in v:
        applied["swing_back_velocity"] = min(max(v["swing_back_velocity"], -1.0), 1.0)
        sb = replace(sb, start_velocity=applied["swing_back_velocity"])
    postures = dict(task.postures)
    moves: dict[str, float] = {n: v[n] for n in ("start_dx_m", "start_dy_m", "start_dz_m", "start_pitch_deg") if n in v}
    if moves:
        p = task.posture(task.impact.start)
        if {"start_dx_m", "start_dy_m", "start_dz_m"} & moves.keys():
            _, which = _start_posture(task, "start_dx_m")
            t: Target = getattr(p, which)
            assert t.position is not None
            d = (moves.get("start_dx_m", 0.0), moves.get("start_dy_m", 0.0), moves.get("start_dz_m", 0.0))
            x, y, z = (a + b for a, b in zip(t.position, d, strict=True))
            p = _with_target(p, which, replace(t, position=(x, y, z)))
        if "start_pitch_deg" in moves:
            _, which = _start_posture(task, "start_pitch_deg")
            t = getattr(p, which)
            assert t.rpy_deg is not None
            r, pitch, y = t.rpy_deg
            p = _with_target(p, which, replace(t, rpy_deg=(r, pitch + moves["start_pitch_deg"], y)))
        postures[p.name] = p
        applied.update(moves)
    feet = task.feet
    if {"feet_dx_m", "feet_dy_m"} & v.keys():
        dx, dy = v.get("feet_dx_m", 0.0), v.get("feet_dy_m", 0.0)
        feet = tuple(replace(f, position=(f.position[0] + dx, f.position[1] + dy)) for f in feet)
        applied.update({n: v[n] for n in ("feet_dx_m", "feet_dy_m") if n in v})
    return replace(task, impact=imp, swing_back=sb, postures=postures, feet=feet), applied
