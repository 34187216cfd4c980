"""Impact analysis of a Trial: gather the arrays (force, tool velocity, ZMP, polygon) and measure.

``analyze_arrays`` runs on plain arrays (no robot needed); ``analyze_trial`` takes a Trial and,
with a robot model, rotates the wrist force into the world, computes the tool velocity from the
measured joints (Jacobian x filtered dq), the ZMP from the foot wrenches and the support polygon.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.signal import butter, sosfilt, sosfilt_zi

from impactlog import dynamics, kinematics, names
from impactlog.analysis.compare import (
    DesignComparison,
    ZmpComparison,
    align_offset_s,
    compare_zmp_responses,
    tracking_errors,
)
from impactlog.analysis.detection import DetectionParams, detect_impacts, speed_before_after
from impactlog.analysis.events import swing_phases
from impactlog.analysis.metrics import force_metrics, kinetic_energy_j, zmp_metrics
from impactlog.analysis.report import Impact, ImpactReport
from impactlog.errors import AnalysisError, ImpactlogError, ModelError
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import base_on_clock, hold_on_clock, joints_on_clock
from impactlog.store import Signal, Trial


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
    speed = None if vel is None else np.linalg.norm(vel, axis=1)
    speed_after = None if vel_after is None else np.linalg.norm(vel_after, axis=1)
    same_frame = vel is not None and vel.shape[1] == f.reshape(t.shape[0], -1).shape[1] and vel.shape[1] > 1
    det = detect_impacts(
        t, f, speed=None if same_frame else speed, velocity=vel if same_frame else None, params=p.detection
    )
    phases = (
        swing_phases(t, speed, det.windows, speed_after=speed_after, rest_fraction=p.rest_fraction)
        if speed is not None
        else [(None, None)] * len(det.windows)
    )
    impacts = []
    extra_notes: list[str] = []
    sw = p.detection.speed_window_s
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
        if isinstance(polygon, PolygonAt):  # the robot's feet at this contact
            try:
                poly_k = polygon(w.i_start)
            except ImpactlogError as exc:
                poly_k = None
                extra_notes.append(f"impact {k + 1}: no support polygon ({exc})")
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


@dataclass(frozen=True, eq=False)
class TrialArrays:
    """The arrays ``analyze_trial`` measures, on the force clock (kept for plots and events).

    Args:
        t_s: (n,) times [s].
        force: (n, 3) force [N] in ``force_frame``.
        tool_velocity: (n, 3) causally filtered tool velocity [m/s] in ``force_frame``, or None.
        tool_velocity_after: (n, 3) anti-causally filtered tool velocity, or None.
        zmp_xy: (n, 2) ZMP [m], or None.
        polygon: the support polygon at any sample (``PolygonAt``, world), or None.
    """

    t_s: np.ndarray
    force: np.ndarray
    force_frame: str
    tool_velocity: np.ndarray | None = None
    tool_velocity_after: np.ndarray | None = None
    zmp_xy: np.ndarray | None = None
    polygon: PolygonAt | None = None
    tool_mass_kg: float | None = None
    speed_source: str = ""
    zmp_source: str = ""
    notes: tuple[str, ...] = ()
    tool: str = ""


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


def _lowpass_causal(x: np.ndarray, fs: float, cutoff: float, *, backward: bool = False) -> np.ndarray:
    """2nd-order Butterworth low-pass along axis 0, forward (causal) or backward in time."""
    if cutoff <= 0 or cutoff >= 0.5 * fs:
        return x
    sos = butter(2, cutoff, btype="low", fs=fs, output="sos")
    y = x[::-1] if backward else x
    zi = sosfilt_zi(sos)[:, :, None] * y[0][None, None, :]
    out, _ = sosfilt(sos, y, axis=0, zi=zi)
    return out[::-1] if backward else out


def _joints_full(robot: RobotModel, sig: Signal, t_ns: np.ndarray) -> np.ndarray:
    """(n, nj) joint values of ``sig`` on clock ``t_ns`` (:func:`~impactlog.robot.trial_samples.joints_on_clock`),
    a joint signal that does not fit the robot an AnalysisError that says what to do."""
    try:
        return joints_on_clock(robot, sig, t_ns)
    except ModelError as exc:
        raise AnalysisError(
            f"signal '{sig.name}' does not match robot '{robot.name}' ({exc}); give the robot of this log with "
            "--robot MODEL, or analyse without one (--no-robot)"
        ) from exc


def trial_arrays(
    trial: Trial,
    *,
    robot: RobotModel | None = None,
    sensor: str | None = None,
    tool: str | None = None,
    params: AnalysisParams | None = None,
) -> TrialArrays:
    """Arrays of a Trial on its F/T sensor's clock; what needs a robot is skipped (with a note) without one."""
    p = params or AnalysisParams()
    sensor = pick_sensor(trial, sensor)
    w = trial[names.wrench(sensor)]
    t_ns = w.t_ns
    t = w.t_s
    f = w.select(names.WRENCH_COLUMNS[:3]).values
    notes: list[str] = []
    frame = w.frame or sensor
    vel = vel_after = zmp = poly = None
    mass = None
    speed_src = zmp_src = tool_name = ""
    q = trial.get(names.Q)
    if robot is None:
        notes.append("no robot model: force kept in the sensor frame; tool speed and ZMP from the robot skipped")
    elif q is None:
        notes.append(f"no measured joints ('{names.Q}'): force kept in the sensor frame, no tool speed")
    else:
        qf = _joints_full(robot, q, t_ns)
        base = base_on_clock(trial, t_ns)
        sensors = robot.sensors
        if sensor in sensors:
            rot = kinematics.frame_pose(robot, sensors[sensor].frame, qf, base)[:, :3, :3]
            f = np.einsum("nij,nj->ni", rot, f)
            frame = "world"
        else:
            notes.append(
                f"robot '{robot.name}' has no sensor '{sensor}' (it has: {', '.join(sensors)}); "
                "force kept in the sensor frame"
            )
        fs = 1.0 / float(np.median(np.diff(t)))
        dq_sig = trial.get(names.DQ)
        if dq_sig is not None:
            dqf = _joints_full(robot, dq_sig, t_ns)
            speed_src = f"jacobian x dq (low-pass {p.dq_cutoff_hz:g} Hz)"
        else:
            dqf = np.gradient(qf, t, axis=0)
            speed_src = f"jacobian x differentiated q (low-pass {p.dq_cutoff_hz:g} Hz)"
        tools = robot.tools
        if tool is not None and tool not in tools:
            raise AnalysisError(f"robot '{robot.name}' has no tool '{tool}'; it has: {', '.join(tools) or '(none)'}")
        tname = tool or (next(iter(tools)) if tools else None)
        if tname is None or tname not in tools:
            notes.append(
                f"robot '{robot.name}' has no tool '{tname}' (it has: {', '.join(tools) or '(none)'}); no tool speed"
            )
            speed_src = ""
        else:
            tl = tools[tname]
            bt_fwd = bt_bwd = None  # base None: the feet-flat twist of kinematics.frame_velocity
            if base is not None:  # a measured base (simulation): its twist by differentiation
                bt = kinematics.base_twist_from_poses(t, base)
                bt_fwd = _lowpass_causal(bt, fs, p.dq_cutoff_hz)
                bt_bwd = _lowpass_causal(bt, fs, p.dq_cutoff_hz, backward=True)
            dq_fwd = _lowpass_causal(dqf, fs, p.dq_cutoff_hz)
            dq_bwd = _lowpass_causal(dqf, fs, p.dq_cutoff_hz, backward=True)
            vel = kinematics.frame_velocity(robot, tl.frame, qf, dq_fwd, base, bt_fwd)[:, :3]
            vel_after = kinematics.frame_velocity(robot, tl.frame, qf, dq_bwd, base, bt_bwd)[:, :3]
            mass = robot.link_mass(tl.link)
            if p.tool_mass_kg is not None:
                mass = p.tool_mass_kg
            elif mass is None:
                notes.append(
                    f"tool '{tname}' has no mass in the robot model: energies not computed "
                    "(give AnalysisParams.tool_mass_kg / --tool-mass)"
                )
            tool_name = tname
            if frame != "world":
                notes.append(
                    "tool velocity is in the world, force in the sensor frame: force along the motion not computed"
                )
    zmp, poly, zmp_src, znotes = _zmp(trial, t_ns, robot)
    notes += znotes
    if vel is not None and vel_after is not None and frame != "world":
        return TrialArrays(
            t,
            f,
            frame,
            np.linalg.norm(vel, axis=1),
            np.linalg.norm(vel_after, axis=1),
            zmp,
            poly,
            mass,
            speed_src,
            zmp_src,
            tuple(notes),
            tool_name,
        )
    return TrialArrays(t, f, frame, vel, vel_after, zmp, poly, mass, speed_src, zmp_src, tuple(notes), tool_name)


@dataclass(frozen=True)
class PolygonAt:
    """The support polygon at a sample of the force clock: ``polygon(i) -> (k, 2)`` [m], world.

    Raises:
        ImpactlogError: no sole in contact at that sample.
    """

    at: Callable[[int], np.ndarray]

    def __call__(self, i: int) -> np.ndarray:
        return self.at(i)


def _zmp(
    trial: Trial, t_ns: np.ndarray, robot: RobotModel | None
) -> tuple[np.ndarray | None, PolygonAt | None, str, list[str]]:
    """ZMP (n, 2) on ``t_ns``, the support polygon, where it came from, and notes."""
    notes: list[str] = []
    q = trial.get(names.Q)
    feet = {s: trial.get(names.wrench(s)) for s in names.FOOT_SENSORS}
    have_feet = all(v is not None for v in feet.values())
    if robot is not None and q is not None:
        qf = _joints_full(robot, q, t_ns)
        base = base_on_clock(trial, t_ns)
        wrenches = None
        if have_feet:
            wrenches = {
                s: np.nan_to_num(hold_on_clock(sig.select(names.WRENCH_COLUMNS), t_ns))  # damaged samples: 0
                for s, sig in feet.items()
                if sig is not None
            }

        def polygon_at(i: int) -> np.ndarray:
            return _support_polygon(
                robot,
                qf[i : i + 1],
                None if base is None else base[i : i + 1],
                None if wrenches is None else {s: v[i : i + 1] for s, v in wrenches.items()},
            )

        poly: PolygonAt | None = None
        try:
            polygon_at(0)  # fails early (no soles, no foot loaded) with the reason
            poly = PolygonAt(polygon_at)
        except ImpactlogError as exc:
            notes.append(f"no support polygon: {exc}")
        if wrenches is not None:
            return dynamics.zmp_from_wrenches(robot, qf, base, wrenches)[:, :2], poly, "foot wrenches", notes
        zsig = trial.get(names.ZMP)
        if zsig is not None and zsig.frame in ("", "world"):
            return zsig.resample(t_ns, method="linear").values[:, :2], poly, "zmp signal", notes
        z = dynamics.zmp_multibody(robot, t_ns / names.NS_PER_S, qf, base)[:, :2]
        notes.append("ZMP from the multibody model (joint motion only; no foot wrenches in the log)")
        return z, poly, "multibody", notes
    zsig = trial.get(names.ZMP)
    if zsig is not None:
        if zsig.frame not in ("", "world"):
            notes.append(f"ZMP signal is in frame '{zsig.frame}', used as is (no robot to move it to the world)")
        return zsig.resample(t_ns, method="linear").values[:, :2], None, "zmp signal", notes
    return None, None, "", notes


def _support_polygon(
    robot: RobotModel, q: np.ndarray, base: np.ndarray | None, wrenches: dict[str, np.ndarray] | None
) -> np.ndarray:
    """(k, 2) support polygon [m] (counter-clockwise, world) at the first sample of ``q``
    (``dynamics.support_polygon``: the soles loaded above its contact force, else those on the floor).

    Raises:
        AnalysisError: no foot in contact there.
    """
    hull = dynamics.support_polygon(robot, q[:1], None if base is None else base[:1], wrenches)[0]
    if hull.shape[0] < 3:
        raise AnalysisError(
            f"no foot in contact (vertical force < {dynamics.CONTACT_FZ_N:g} N on every sole, or soles off the floor)"
        )
    return np.asarray(hull, dtype=np.float64)


def _design_contact_s(design: Trial) -> float | None:
    """Designed contact time [s] from the design's events or metadata."""
    ev = design.get(names.EVENTS)
    if ev is not None and ev.rows:
        codes = list(ev.attrs.get("codes", []))
        for want in ("contact", "impact"):
            if want in codes:
                sel = ev.values[:, 0] == codes.index(want)
                if sel.any():
                    return float(ev.t_s[np.flatnonzero(sel)[0]])
    for key in ("t_impact_s", "impact_time_s", "t_contact_s"):
        v: Any = design.meta.get(key)
        if isinstance(v, int | float):
            return float(v)
    return None


def design_offset_s(measured: Trial, design: Trial) -> tuple[float, str]:
    """Time on the measured clock of the designed motion's t = 0 [s], from the joints of both trials.

    The measured side uses ``q_ref`` when the log has it (the commands follow the design exactly),
    else ``q``; the design uses ``q`` (or ``q_ref``). Joints are matched by name and the offset is
    ``compare.align_offset_s`` (least squares on the joint velocities). The viewer's alignment
    (``impactlog.stream.align_offset_ns``) is this function too.

    Returns:
        The offset [s] (designed time ``td`` happens at measured time ``td + offset``) and how it was
        found (for ``DesignComparison.aligned_by`` and notes).

    Raises:
        AnalysisError: a trial has no joints, they share none, or the design does not move.
    """
    dq = design.get(names.Q) or design.get(names.Q_REF)
    if dq is None:
        raise AnalysisError(
            f"the design has no joint trajectory ('{names.Q}' or '{names.Q_REF}'); it has: "
            f"{', '.join(sorted(design.signals)) or '(none)'}"
        )
    mq = measured.get(names.Q_REF) or measured.get(names.Q)
    if mq is None:
        raise AnalysisError(
            f"the measured trial has no joints ('{names.Q}' or '{names.Q_REF}'); it has: "
            f"{', '.join(sorted(measured.signals)) or '(none)'}"
        )
    joints = [c for c in dq.columns if c in mq.columns]
    if not joints:
        raise AnalysisError(
            f"design and measured trials share no joint; design {dq.name}: {', '.join(dq.columns[:6])}..., "
            f"measured {mq.name}: {', '.join(mq.columns[:6])}..."
        )
    off = align_offset_s(mq.t_s, mq.select(joints).values, dq.t_s, dq.select(joints).values)
    return off, f"joint velocities least squares vs measured '{mq.name}'"


def compare_design(
    measured: Trial,
    design: Trial,
    report: ImpactReport,
    *,
    robot: RobotModel | None = None,
    offset_s: float | None = None,
) -> tuple[DesignComparison, list[str]]:
    """Designed vs measured: alignment, contact time offset, tool speeds, joint tracking over the swing."""
    notes: list[str] = []
    dq = design.get(names.Q) or design.get(names.Q_REF)
    if dq is None:
        raise AnalysisError(
            f"the design has no joint trajectory ('{names.Q}' or '{names.Q_REF}'); it has: "
            f"{', '.join(sorted(design.signals)) or '(none)'}"
        )
    mq = measured.get(names.Q_REF) or measured.get(names.Q)
    meas_q = measured.get(names.Q)
    if mq is None or meas_q is None:
        raise AnalysisError(
            f"the measured trial has no joints ('{names.Q}'); it has: {', '.join(sorted(measured.signals))}"
        )
    joints = [c for c in dq.columns if c in meas_q.columns]
    if not joints:
        raise AnalysisError(
            f"design and measured trials share no joint; design: {', '.join(dq.columns[:6])}..., "
            f"measured: {', '.join(meas_q.columns[:6])}..."
        )
    aligned_by = "given"
    if offset_s is None:
        offset_s, aligned_by = design_offset_s(measured, design)
    t_des = _design_contact_s(design)
    t_des_m = None if t_des is None else t_des + offset_s
    if t_des is None:
        notes.append("the design states no contact time (events 'contact'/'impact' or meta 't_impact_s')")
    first = report.impacts[0] if report.impacts else None
    if first is not None and t_des_m is not None:
        # the measured impact nearest to the designed one
        first = min(report.impacts, key=lambda i: abs(i.t_contact_s - t_des_m))
    off = None if (first is None or t_des_m is None) else first.t_contact_s - t_des_m
    end = t_des_m if t_des_m is not None else offset_s + float(dq.t_s[-1])
    swing = (offset_s + float(dq.t_s[0]), end)
    tracking = tracking_errors(
        meas_q.t_s,
        meas_q.select(joints).values,
        dq.t_s,
        dq.select(joints).values,
        joints,
        offset_s=offset_s,
        window_s=swing,
    )
    v_des = None
    tv = design.get(names.TOOL_VELOCITY)
    if tv is not None and t_des is not None and tv.rows:
        k = int(np.clip(np.searchsorted(tv.t_ns, round(t_des * names.NS_PER_S), side="right") - 1, 0, tv.rows - 1))
        v_des = float(np.linalg.norm(tv.values[k, :3]))  # the designer's own tool velocity at contact
    if v_des is None and robot is not None and t_des is not None and robot.tools:
        tl = next(iter(robot.tools.values()))
        t_ns = np.array([round(t_des * names.NS_PER_S)], dtype=np.int64)
        qd = _joints_full(robot, dq, dq.t_ns)
        vd = np.gradient(qd, dq.t_s, axis=0)
        k = int(np.clip(np.searchsorted(dq.t_ns, t_ns[0]), 0, dq.rows - 1))
        k = max(k - 1, 0)  # the last designed sample before contact (velocity is constant up to it)
        v = kinematics.frame_velocity(robot, tl.frame, qd[k : k + 1], vd[k : k + 1])[0, :3]
        v_des = float(np.linalg.norm(v))
    return DesignComparison(
        offset_s=float(offset_s),
        aligned_by=aligned_by,
        t_contact_designed_s=t_des_m,
        contact_time_offset_s=off,
        tool_speed_designed_mps=v_des,
        tool_speed_measured_mps=None if first is None else first.tool_speed_before_mps,
        swing_s=swing,
        tracking=tracking,
    ), notes


def analyze_trial(
    trial: Trial,
    *,
    robot: RobotModel | None = None,
    sensor: str | None = None,
    tool: str | None = None,
    design: Trial | None = None,
    design_offset_s: float | None = None,
    no_contact: Trial | None = None,
    params: AnalysisParams | None = None,
    source: str = "",
) -> ImpactReport:
    """Find and measure every impact of a trial; compare with a design and a run without the collision.

    Args:
        trial: the measured (or simulated) trial; needs ``wrench/<sensor>``; ``q`` (and ``dq``,
            ``base``, the foot wrenches or ``zmp``) for the tool speed and the ZMP.
        robot: the robot the joints belong to (None: force and ZMP metrics only).
        sensor: F/T sensor (default: ``rhsensor``, ``lhsensor``, or the only wrench).
        tool: robot tool whose speed is measured (default: the robot's first tool).
        design: the designed motion (a Trial with ``q`` and a contact time in its events or meta).
        design_offset_s: designed t = 0 on the measured clock [s]; None aligns by the joints.
        no_contact: a run of the same motion without the collision.
        params: windows and thresholds.
        source: name of the input for the report.
    """
    p = params or AnalysisParams()
    arr = trial_arrays(trial, robot=robot, sensor=sensor, tool=tool, params=p)
    rep = analyze_arrays(
        arr.t_s,
        arr.force,
        tool_velocity=arr.tool_velocity,
        tool_velocity_after=arr.tool_velocity_after,
        zmp_xy=arr.zmp_xy,
        polygon=arr.polygon,
        tool_mass_kg=arr.tool_mass_kg,
        params=p,
        source=source or (trial.sources[0] if trial.sources else "trial"),
        sensor=pick_sensor(trial, sensor),
        force_frame=arr.force_frame,
        robot=robot.name if robot is not None else "",
        tool=arr.tool,
        speed_source=arr.speed_source,
        zmp_source=arr.zmp_source,
        notes=arr.notes,
    )
    notes = list(rep.notes)
    dcmp: DesignComparison | None = None
    if design is not None:
        dcmp, dn = compare_design(trial, design, rep, robot=robot, offset_s=design_offset_s)
        notes += dn
    zcmp: ZmpComparison | None = None
    if no_contact is not None:
        zcmp = compare_no_contact(trial, arr, rep, no_contact, robot=robot)
    return replace(rep, design=dcmp, no_contact=zcmp, notes=tuple(notes))


def compare_no_contact(
    trial: Trial, arr: TrialArrays, report: ImpactReport, other: Trial, *, robot: RobotModel | None = None
) -> ZmpComparison:
    """ZMP response of ``trial`` (first impact) vs ``other``, a run of the same motion without the collision."""
    if not report.impacts:
        raise AnalysisError("no impact found, so there is no response to compare with the run without collision")
    if arr.zmp_xy is None:
        raise AnalysisError("the trial has no ZMP (zmp signal, or foot wrenches with a robot) to compare")
    sensor = report.sensor if names.wrench(report.sensor) in other else None
    clock = other[names.wrench(sensor)].t_ns if sensor else None
    if clock is None:
        zs = other.get(names.ZMP)
        if zs is None:
            raise AnalysisError("the run without collision has no ZMP and no wrench to compute it")
        clock = zs.t_ns
    z_other, _, _, _ = _zmp(other, clock, robot)
    if z_other is None:
        raise AnalysisError("the run without collision has no ZMP (zmp signal, or foot wrenches with a robot)")
    # the commands when both runs have them (the same motion: exact), else the measured joints
    key = names.Q_REF if (names.Q_REF in trial and names.Q_REF in other) else names.Q
    qa, qb = trial.get(key), other.get(key)
    t_c = report.impacts[0].t_contact_s
    if qa is not None and qb is not None:
        joints = [c for c in qa.columns if c in qb.columns]
        # the swing of this impact only (a log may hold several blows, and the runs differ after contact)
        win = qa.select(joints).window(round((t_c - 1.5) * names.NS_PER_S), round(t_c * names.NS_PER_S))
        if win.rows < 8:
            raise AnalysisError(f"too few joint samples before the contact at {t_c:.3f} s to align the runs")
        off = align_offset_s(qb.t_s, qb.select(joints).values, win.t_s, win.values)
    else:
        off = 0.0  # without joints both runs are taken to share the clock (ZmpComparison.aligned_by says so)
    axis, source = swing_axis(arr, t_c)
    cmp = compare_zmp_responses(
        arr.t_s, arr.zmp_xy, t_c, clock / names.NS_PER_S, z_other, t_c + off, axis=axis, axis_source=source
    )
    return replace(cmp, aligned_by=f"joints ({key})" if qa is not None and qb is not None else "same clock")


def swing_axis(arr: TrialArrays, t_contact_s: float) -> tuple[tuple[float, float] | None, str]:
    """The horizontal direction the tool moves in just before contact, the axis ZMP excursions are signed along.

    Taken from the (causally filtered) tool velocity in the world at the last sample before contact when
    its horizontal part is at least a fifth of the speed; else (no robot, a force in a sensor frame, a
    vertical blow) None with "world x".

    Returns:
        ((x, y) unit axis or None, its description).
    """
    v = arr.tool_velocity
    if v is None or arr.force_frame != "world":
        return None, "world x"
    i = max(int(np.searchsorted(arr.t_s, t_contact_s, side="left")) - 1, 0)
    vi = v[i]
    horizontal = float(np.hypot(vi[0], vi[1]))
    if not np.isfinite(vi).all() or horizontal < 1e-3 or horizontal < 0.2 * float(np.linalg.norm(vi)):
        return None, "world x"
    return (float(vi[0] / horizontal), float(vi[1] / horizontal)), "tool motion at contact"
