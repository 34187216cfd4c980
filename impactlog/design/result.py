"""The result of ``impactlog.design.motion.design``: the designed motion and its report (``Design``), and
its JSON summary."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.design.checks import JointReport, VelocityStep, Violation
from impactlog.design.ik import IkResult
from impactlog.design.task import Task
from impactlog.store import Trial

# --- results ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Design:
    """A designed impact motion and its report.

    Attributes:
        task: the task.
        trial: the designed Trial (q, dq, ddq, base, com, zmp_ref, tool_pose, tool_velocity, events).
        postures: the solved key postures (the impact start posture as actually used).
        impact_time_s: time of the impact in the trial [s].
        impact_joints: the impact limb's joints.
        dq_impact: their impact velocities [rad/s].
        t_rise_s: their rise times [s] (nan: rest-to-rest).
        twist_impact: tool-frame (or hand) twist the design gives at impact, world [m/s, rad/s].
        tool_velocity_at_impact: (6,) tool twist at impact (world-aligned, at the tool origin).
        tool_speed_at_impact_mps: tool speed along the direction of the task's impact velocity.
        tool_position_error_m: distance of the tool frame to its impact target at tf.
        min_zmp_margin_m: smallest signed distance of the ZMP inside the support polygon [m].
        joints: per-joint report.
        violations: broken limits (a motion with any is written only with ``--force``).
        warnings: findings that do not block the output.
        notes: remarks (start posture moved into the feasible band, segment durations snapped...).
        velocity_steps: the impact joints' velocity steps at tf (impact velocity -> swing-back start
            velocity in one sample), the instantaneous impact the design models.
        changes: what the designer changed from the task and why (``{"what", "message", ...}``; the
            start posture moved into the feasible bands: per joint, the hand's displacement; the
            backswing inserted).
        closest_approach: the closest link pair of the whole motion (``{"links", "distance_m",
            "pairs"}``; None when the self-collision check is off).
    """

    task: Task
    trial: Trial
    postures: dict[str, IkResult]
    impact_time_s: float
    impact_joints: tuple[str, ...]
    dq_impact: np.ndarray
    t_rise_s: np.ndarray
    tool_velocity_at_impact: np.ndarray
    tool_speed_at_impact_mps: float
    tool_position_error_m: float
    min_zmp_margin_m: float
    joints: tuple[JointReport, ...]
    violations: tuple[Violation, ...]
    warnings: tuple[Violation, ...] = field(default_factory=tuple)
    notes: tuple[str, ...] = field(default_factory=tuple)
    velocity_steps: tuple[VelocityStep, ...] = field(default_factory=tuple)
    changes: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    closest_approach: dict[str, Any] | None = None

    @property
    def ok(self) -> bool:
        """No limit is broken."""
        return not self.violations

    def summary(self, files: Sequence[str | Path] = ()) -> dict[str, Any]:
        """The JSON summary (stable keys: impact_time_s, tool_speed_at_impact_mps, min_zmp_margin_m,
        joints[{name, dq_impact, t_rise_s, peak_velocity, velocity_limit}], files)."""
        return {
            "task": self.task.name,
            "robot": self.trial.robot,
            "ok": self.ok,
            "impact_time_s": self.impact_time_s,
            "duration_s": self.trial.duration_s,
            "rate_hz": self.task.rate_hz,
            "tool_speed_at_impact_mps": self.tool_speed_at_impact_mps,
            "tool_velocity_at_impact": [float(x) for x in self.tool_velocity_at_impact],
            "tool_position_error_m": self.tool_position_error_m,
            "min_zmp_margin_m": self.min_zmp_margin_m,
            "joints": [
                {
                    "name": j.name,
                    "dq_impact": j.dq_impact,
                    "t_rise_s": j.t_rise_s,
                    "peak_velocity": j.peak_velocity,
                    "velocity_limit": _finite(j.velocity_limit),
                    "peak_acceleration": j.peak_acceleration,
                    "acceleration_limit": _finite(j.acceleration_limit),
                    "peak_torque": _finite(j.peak_torque),
                    "torque_limit": _finite(j.torque_limit),
                }
                for j in self.joints
            ],
            "postures": {
                n: {
                    "iterations": r.iterations,
                    "max_position_error_m": r.max_position_error_m,
                    "max_orientation_error_deg": r.max_orientation_error_deg,
                }
                for n, r in self.postures.items()
            },
            "violations": [
                {
                    "kind": v.kind,
                    "what": v.what,
                    "time_s": v.time_s,
                    "value": v.value,
                    "limit": v.limit,
                    "message": v.message,
                }
                for v in self.violations
            ],
            "warnings": [
                {"kind": v.kind, "what": v.what, "time_s": v.time_s, "value": v.value, "message": v.message}
                for v in self.warnings
            ],
            "notes": list(self.notes),
            "velocity_step_at_impact": [
                {
                    "joint": v.joint,
                    "time_s": v.time_s,
                    "before_rad_s": v.before,
                    "after_rad_s": v.after,
                    "step_rad_s": v.step,
                    "implied_acceleration_rad_s2": v.implied_acceleration,
                    "acceleration_limit_rad_s2": _finite(v.acceleration_limit),
                }
                for v in self.velocity_steps
            ],
            "changes": [dict(c) for c in self.changes],
            "self_collision": self.closest_approach,
            "files": [str(f) for f in files],
        }


def _finite(x: float) -> float | None:
    """``x``, or None for an unbounded limit (JSON has no infinity)."""
    return float(x) if np.isfinite(x) and abs(x) < 1e300 else None
