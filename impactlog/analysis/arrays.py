"""Impact analysis on plain arrays: times, wrist force, tool velocity, ZMP and support polygon -> an
ImpactReport (no robot, no Trial needed).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from impactlog.analysis.detection import (
    Detection,
    DetectionParams,
    ForceStage,
    detect_impacts,
    speed_before_after,
)
from impactlog.analysis.events import swing_phases
from impactlog.analysis.metrics import force_metrics, kinetic_energy_j, zmp_metrics
from impactlog.analysis.report import Impact, ImpactReport
from impactlog.errors import AnalysisError, ImpactlogError
from impactlog.spatial import row_norms


@dataclass(frozen=True)
class PolygonAt:
    """The support polygon at a sample of the force clock: ``polygon(i) -> (k, 2)`` [m], world.

    Raises:
        ImpactlogError: no sole in contact at that sample.
    """

    at: Callable[[int], np.ndarray]
    at_many: Callable[[Sequence[int]], list[np.ndarray | ImpactlogError]] | None = None
    """The polygons at several samples in one pass (each the polygon or its error), or None: one by one."""

    def __call__(self, i: int) -> np.ndarray:
        return self.at(i)

    def many(self, samples: Sequence[int]) -> list[np.ndarray | ImpactlogError]:
        """The polygon at each of ``samples`` (the error where no sole is in contact), as ``self(i)`` gives it."""
        if self.at_many is not None:
            return self.at_many(samples)
        out: list[np.ndarray | ImpactlogError] = []
        for i in samples:
            try:
                out.append(self.at(i))
            except ImpactlogError as exc:
                out.append(exc)
        return out


@dataclass(frozen=True)
class AnalysisParams:
    """Windows and filters of the analysis.

    Args:
        detection: impact detection thresholds.
        zmp_pre_s: window before contact for the ZMP's rest value and margin [s].
        zmp_post_s: window after the contact for the ZMP response [s].
        zmp_max_lag_s: longest ZMP delay searched [s].
        dq_cutoff_hz: cut-off of the 2nd-order Butterworth filter of the joint velocities [Hz]. The
            speed before contact uses the causal (forward) filter, the speed after it the anti-causal
            (backward) one, so that neither is smeared across the impact.
        rest_fraction: speed fraction taken as rest for the swing phases.
        tool_mass_kg: tool mass for the energies [kg]; None takes the robot tool's mass if it has one.
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    zmp_pre_s: float = 0.1
    zmp_post_s: float = 0.3
    zmp_max_lag_s: float = 0.3
    dq_cutoff_hz: float = 50.0
    rest_fraction: float = 0.1
    tool_mass_kg: float | None = None


def _opt(x: float | None) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def detect_with_motion(
    t: np.ndarray, f: np.ndarray, vel: np.ndarray | None, params: DetectionParams, stage: ForceStage | None = None
) -> Detection:
    """``detect_impacts`` with the tool motion as ``analyze_arrays`` gives it: the velocity when it is in
    the force's frame (the direction test too), else its norm (the speed test only)."""
    same_frame = vel is not None and vel.shape[1] == f.reshape(t.shape[0], -1).shape[1] and vel.shape[1] > 1
    speed = None if vel is None else row_norms(vel)
    return detect_impacts(
        t,
        f,
        speed=None if same_frame else speed,
        velocity=vel if same_frame else None,
        params=params,
        stage=stage,
    )


def analyze_arrays(
    t_s: np.ndarray,
    force: np.ndarray,
    *,
    tool_velocity: np.ndarray | None = None,
    tool_velocity_after: np.ndarray | None = None,
    zmp_xy: np.ndarray | None = None,
    polygon: np.ndarray | PolygonAt | None = None,
    tool_mass_kg: float | None = None,
    params: AnalysisParams | None = None,
    source: str = "",
    sensor: str = "",
    force_frame: str = "",
    robot: str = "",
    tool: str = "",
    speed_source: str = "",
    zmp_source: str = "",
    notes: tuple[str, ...] = (),
    stage: ForceStage | None = None,
) -> ImpactReport:
    """Find and measure every impact from arrays on one clock.

    Args:
        t_s: (n,) times [s].
        force: (n, 3) force [N] (or (n,) / (n, k)).
        tool_velocity: (n, 3) tool velocity [m/s] in the force's frame (its direction projects the
            force), or (n,) speed; used for the speed before contact, the speed-drop test and the phases.
        tool_velocity_after: the same, filtered backwards in time, for the speed after contact
            (``tool_velocity`` when None).
        zmp_xy: (n, 2) ZMP [m] on the same clock.
        polygon: (k, 2) support polygon [m] in the ZMP's frame, or a ``PolygonAt`` (the polygon at
            each impact's contact sample).
        tool_mass_kg: tool mass for the energies [kg].
        params: windows and thresholds.
        source, sensor, force_frame, robot, tool, speed_source, zmp_source, notes: copied into the report.
        stage: the detection's force stage of ``t_s``/``force`` (``detection.force_stage``), already computed.

    Returns:
        The report (no design comparison; see ``analyze_trial``).
    """
    p = params or AnalysisParams()
    t = np.asarray(t_s, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    vel = None if tool_velocity is None else np.asarray(tool_velocity, dtype=np.float64)
    if vel is not None and vel.ndim == 1:
        vel = vel[:, None]
    vel_after = vel if tool_velocity_after is None else np.asarray(tool_velocity_after, dtype=np.float64)
    if vel_after is not None and vel_after.ndim == 1:
        vel_after = vel_after[:, None]
    for nm, arr in (("tool_velocity", vel), ("tool_velocity_after", vel_after), ("zmp_xy", zmp_xy)):
        if arr is not None and np.asarray(arr).shape[0] != t.shape[0]:
            raise AnalysisError(
                f"{nm}: expected {t.shape[0]} samples on the force clock, found {np.asarray(arr).shape[0]}"
            )
    speed = None if vel is None else row_norms(vel)
    speed_after = None if vel_after is None else row_norms(vel_after)
    det = detect_with_motion(t, f, vel, p.detection, stage)
    phases = (
        swing_phases(t, speed, det.windows, speed_after=speed_after, rest_fraction=p.rest_fraction)
        if speed is not None
        else [(None, None)] * len(det.windows)
    )
    impacts = []
    extra_notes: list[str] = []
    sw = p.detection.speed_window_s
    # the robot's support polygon at every contact, in one pass over the contacts' samples
    polys = polygon.many([w.i_start for w in det.windows]) if isinstance(polygon, PolygonAt) else None
    for k, w in enumerate(det.windows):
        direction = None
        v_before = v_after = None
        if vel is not None and speed is not None and speed_after is not None:
            v_before, _ = speed_before_after(t, speed, w.t_contact_s, w.t_end_s, sw)
            _, v_after = speed_before_after(t, speed_after, w.t_contact_s, w.t_end_s, sw)
            if vel.shape[1] == det.residual.shape[1]:
                i0 = int(np.searchsorted(t, w.t_contact_s - sw, side="left"))
                seg = vel[min(i0, max(w.i_start - 1, 0)) : w.i_start]
                if seg.size and np.isfinite(seg).all():
                    direction = seg.mean(axis=0)
        fm = force_metrics(t, det.residual, w, direction=direction)
        zm = None
        poly_k: np.ndarray | None = None if isinstance(polygon, PolygonAt) else polygon
        if polys is not None:  # the robot's feet at this contact
            got = polys[k]
            if isinstance(got, ImpactlogError):
                extra_notes.append(f"impact {k + 1}: no support polygon ({got})")
            else:
                poly_k = got
        if zmp_xy is not None:
            zm = zmp_metrics(
                t,
                np.asarray(zmp_xy, float),
                w,
                force=det.residual,
                polygon=poly_k,
                pre_s=p.zmp_pre_s,
                post_s=p.zmp_post_s,
                max_lag_s=p.zmp_max_lag_s,
            )
        vb, va = _opt(v_before), _opt(v_after)
        impacts.append(
            Impact(
                index=k + 1,
                t_contact_s=w.t_contact_s,
                t_peak_s=w.t_peak_s,
                t_end_s=w.t_end_s,
                duration_s=w.duration_s,
                t_to_peak_s=fm.t_to_peak_s,
                peak_force_n=fm.peak_force_n,
                peak_force_along_motion_n=fm.peak_force_along_motion_n,
                impulse_ns=fm.impulse_ns,
                impulse_along_motion_ns=fm.impulse_along_motion_ns,
                rise_rate_n_per_s=fm.peak_force_n / fm.t_to_peak_s if fm.t_to_peak_s > 0 else float("nan"),
                tool_speed_before_mps=vb,
                tool_speed_after_mps=va,
                tool_energy_before_j=kinetic_energy_j(tool_mass_kg, vb),
                tool_energy_after_j=kinetic_energy_j(tool_mass_kg, va),
                zmp_before_m=None if zm is None else zm.before_m,
                zmp_during_m=None if zm is None else zm.during_m,
                zmp_after_m=None if zm is None else zm.after_m,
                zmp_margin_before_m=None if zm is None else zm.margin_before_m,
                zmp_margin_during_m=None if zm is None else zm.margin_during_m,
                zmp_margin_after_m=None if zm is None else zm.margin_after_m,
                zmp_margin_min_m=None if zm is None else zm.margin_min_m,
                zmp_delay_s=None if zm is None else zm.delay_s,
                zmp_excursion_m=None if zm is None else _opt(zm.excursion_m),
                zmp_excursion_delay_s=None if zm is None else _opt(zm.excursion_delay_s),
                swing_start_s=phases[k][0],
                swing_back_end_s=phases[k][1],
            )
        )
    all_notes = list(notes) + extra_notes
    if speed is None:
        all_notes.append("no tool speed: tool speed, energy, force along the motion and phases not computed")
    if zmp_xy is None:
        all_notes.append("no ZMP: ZMP metrics not computed")
    elif polygon is None:
        all_notes.append("no support polygon: ZMP margins not computed")
    return ImpactReport(
        source=source,
        robot=robot,
        sensor=sensor,
        force_frame=force_frame,
        tool=tool,
        tool_mass_kg=tool_mass_kg,
        speed_source=speed_source if speed is not None else "",
        zmp_source=zmp_source if zmp_xy is not None else "",
        impacts=tuple(impacts),
        rejected=tuple((r.t_contact_s, r.peak_force_n, r.reason) for r in det.rejected),
        thresholds={
            "high_n": det.high_n,
            "low_n": det.low_n,
            "rate_n_per_s": det.rate_threshold_n_per_s,
            "noise_n": det.noise_n,
            "sample_period_s": float(np.median(np.diff(t))),
        },
        notes=tuple(all_notes),
    )


# --- from a Trial ------------------------------------------------------------------------------
