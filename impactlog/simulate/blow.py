"""A simple hammer blow designed in joint space with the arm Jacobian, for tests and benchmarks.

The task designer (``impactlog.design``) plans blows from task files with whole-body IK; this module
makes one without IK, so that the simulator can be exercised on its own:

1. the impact posture is half-sitting with the right arm raised forward (shoulder pitch
   ``shoulder_deg``, elbow ``elbow_deg``): the hand is pitched about Yb by the sum of the pitch joints
   and, at -90 deg, the hammer stands up with its striking face towards +Xb;
2. the joint velocities at impact solve the 6x6 arm Jacobian for the wrist twist
   ``[v_f; w_f]`` (the paper's (0.3, 0, 0) m/s and (0, 254, 0) deg/s by default);
3. the raised posture is ``q_impact - 0.75 tf dq_f``, so that every arm joint's velocity-domain profile
   is feasible with rise time ti = tf / 2;
4. the motion: half-sitting -> raised (rest to rest), hold, impact segment (tf), swing back to the
   raised posture starting at rest (the original tool's assumption of a stop at impact), hold.
   The nail point is where the hammer head is at impact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from impactlog import names
from impactlog.design.profile import impact_profile, rest_to_rest, swing_back
from impactlog.errors import SimulationError
from impactlog.kinematics import base_from_feet, frame_jacobian, frame_pose
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

ARM = tuple(f"RARM_JOINT{i}" for i in range(6))
WRIST = "RARM_LINK5"  # O_r5: the wrist pitch link


@dataclass(frozen=True)
class Blow:
    """A designed blow and where it hits.

    Args:
        motion: designed Trial (``q_ref``, ``base`` at the start, ``events`` with the impact time).
        nail_point: hammer-head position at impact in the world [m].
        impact_s: designed impact time from the motion's start [s].
        head_speed_mps: designed hammer-head speed along +Xb at impact [m/s].
    """

    motion: Trial
    nail_point: tuple[float, float, float]
    impact_s: float
    head_speed_mps: float


def simple_blow(
    robot: RobotModel,
    *,
    shoulder_deg: float = -70.0,
    elbow_deg: float = -50.0,
    wrist_velocity_mps: tuple[float, float, float] = (0.3, 0.0, 0.0),
    wrist_rate_dps: tuple[float, float, float] = (0.0, 254.0, 0.0),
    tf_s: float = 0.5,
    approach_s: float = 1.5,
    hold_s: float = 0.3,
    swing_back_s: float = 0.8,
    end_hold_s: float = 0.4,
    rate_hz: float = 200.0,
    raise_fraction: float = 0.55,
) -> Blow:
    """A hammer blow of ``robot`` (the shipped humanoid's joint names) in joint space.

    Args:
        robot: the RobotModel (needs RARM_JOINT0..5, the wrist link and the hammer tool).
        shoulder_deg: shoulder pitch at impact [deg].
        elbow_deg: elbow at impact [deg]; the wrist pitch makes the hand pitch -90 deg.
        wrist_velocity_mps: wrist linear velocity at impact, world [m/s].
        wrist_rate_dps: wrist angular velocity at impact, world [deg/s].
        tf_s: impact segment duration [s].
        approach_s: half-sitting to the raised posture [s].
        hold_s: hold of the raised posture before the blow [s].
        swing_back_s: impact posture back to the raised posture [s].
        end_hold_s: hold at the end [s].
        rate_hz: sample rate of the motion [Hz].
        raise_fraction: the raised posture is ``q_impact - raise_fraction tf dq_f`` (0.5 < f < 1: the
            rise time is ti = 2 (1 - f) tf).
    """

    missing = [j for j in ARM if j not in robot.joint_names]
    if missing or "hammer" not in robot.tools:
        raise SimulationError(
            f"simple_blow needs the joints {', '.join(ARM)} and a 'hammer' tool; robot '{robot.name}' lacks "
            f"{', '.join(missing) or 'the hammer tool'}"
        )
    arm = robot.joint_index(ARM)
    q_hs = robot.half_sitting()
    q_imp = q_hs.copy()
    q_imp[arm] = np.radians([shoulder_deg, 0.0, 0.0, elbow_deg, 0.0, -90.0 - shoulder_deg - elbow_deg])
    base = base_from_feet(robot, q_imp[None], foot="rsole")[0]
    jac = frame_jacobian(robot, WRIST, q_imp[None], base[None])[0][:, 6 + arm]
    twist = np.concatenate([wrist_velocity_mps, np.radians(wrist_rate_dps)])
    dq_f = np.linalg.solve(jac, twist)
    q_raise = q_imp.copy()
    if not 0.5 < raise_fraction < 1.0:
        raise SimulationError(f"raise_fraction must be in (0.5, 1), found {raise_fraction}")
    q_raise[arm] = q_imp[arm] - raise_fraction * tf_s * dq_f
    lo, hi = robot.lower[arm], robot.upper[arm]
    bad = [f"{ARM[i]} {np.degrees(q_raise[arm][i]):.0f} deg" for i in range(6) if not lo[i] <= q_raise[arm][i] <= hi[i]]
    if bad:
        raise SimulationError(
            f"the raised posture is outside the joint limits: {', '.join(bad)}; "
            "lower the wrist velocity or the duration"
        )
    dt = 1.0 / rate_hz

    def times(duration: float) -> np.ndarray:
        return np.arange(int(round(duration * rate_hz))) * dt

    segs = []
    segs.append(rest_to_rest(q_hs, q_raise, approach_s).evaluate(times(approach_s))[0])
    segs.append(np.tile(q_raise, (int(round(hold_s * rate_hz)), 1)))
    prof = impact_profile(q_raise[arm], q_imp[arm], dq_f, tf_s, names=ARM)
    imp = np.tile(q_raise, (int(round(tf_s * rate_hz)), 1))
    imp[:, arm] = prof.evaluate(times(tf_s))[0]
    segs.append(imp)
    back = swing_back(q_imp, q_raise, swing_back_s).evaluate(times(swing_back_s))[0]
    segs.append(back)
    segs.append(np.tile(q_raise, (int(round(end_hold_s * rate_hz)) + 1, 1)))
    q = np.concatenate(segs)
    t_ns = np.arange(q.shape[0], dtype=np.int64) * int(round(dt * names.NS_PER_S))
    impact_s = approach_s + hold_s + tf_s
    head = frame_pose(robot, robot.tools["hammer"].frame, q_imp[None], base[None])[0]
    v_head = frame_jacobian(robot, robot.tools["hammer"].frame, q_imp[None], base[None])[0][:, 6 + arm] @ dq_f
    base0 = base_from_feet(robot, q_hs[None], foot="rsole")
    sigs = [
        Signal.canonical(names.Q_REF, t_ns, q, robot.joint_names),
        Signal.canonical(names.BASE, t_ns[:1], base0, names.POSE_COLUMNS, frame="world"),
        Signal.canonical(
            names.EVENTS,
            np.array([int(round((approach_s + hold_s) * names.NS_PER_S)), int(round(impact_s * names.NS_PER_S))]),
            np.array([[0.0, tf_s, 0.0], [1.0, 0.0, float(v_head[0])]]),
            names.EVENT_COLUMNS,
            attrs={"codes": ["impact_start", "impact"]},
        ),
    ]
    motion = Trial(
        signals={s.name: s for s in sigs},
        role=names.ROLE_DESIGNED,
        robot=robot.name,
        notes=["simple joint-space blow (impactlog.simulate.blow)"],
        meta={"impact_s": impact_s, "head_speed_mps": float(v_head[0])},
    )
    return Blow(
        motion=motion,
        nail_point=(float(head[0, 3]), float(head[1, 3]), float(head[2, 3])),
        impact_s=impact_s,
        head_speed_mps=float(v_head[0]),
    )
