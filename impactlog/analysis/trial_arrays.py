"""A Trial's arrays for the analysis, on its F/T sensor's clock: the force (in the world with a robot),
the tool velocity from the measured joints (Jacobian x filtered dq), the ZMP and the support polygon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog import dynamics, kinematics, names
from impactlog.analysis.arrays import AnalysisParams, PolygonAt
from impactlog.contacts import TrialBase, trial_base
from impactlog.errors import AnalysisError, ImpactlogError, ModelError
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import hold_on_clock, joints_on_clock
from impactlog.store import Signal, Trial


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
        base: (n, 7) the base poses the robot quantities used (the ``base`` signal, else
            :func:`impactlog.contacts.trial_base`'s estimate, its rule in ``notes``), or None without them.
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
    base: np.ndarray | None = None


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
    # scipy.signal imported where used (here and in compare, detection, metrics), not at module top: it
    # pulls scipy.stats, ~1.6 s and ~50 MB of start-up (`python -c 'import impactlog.analysis'` 3.1 s ->
    # 1.5 s, 186 -> 135 MB, medians of 3 alternated runs at load ~6 on 2 cores; issue 22). `analyze` still
    # pays it once, in detect_impacts; `view`, `convert` and the catalog no longer do unless they filter.
    from scipy.signal import butter, sosfilt, sosfilt_zi

    if cutoff <= 0 or cutoff >= 0.5 * fs:
        return x
    sos = butter(2, cutoff, btype="low", fs=fs, output="sos")
    y = x[::-1] if backward else x
    zi = sosfilt_zi(sos)[:, :, None] * y[0][None, None, :]
    out, _ = sosfilt(sos, y, axis=0, zi=zi)
    return out[::-1] if backward else out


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
    tb: TrialBase | None = None
    if robot is None:
        notes.append("no robot model: force kept in the sensor frame; tool speed and ZMP from the robot skipped")
    elif q is None:
        notes.append(f"no measured joints ('{names.Q}'): force kept in the sensor frame, no tool speed")
    else:
        qf = joints_for_analysis(robot, q, t_ns)
        tb = trial_base(robot, trial, t_ns, qf)  # the base signal, else from the contacts (its rule noted)
        if tb.note:
            notes.append(tb.note)
        base, foot = tb.given, tb.foot
        sensors = robot.sensors
        if sensor in sensors:
            rot = kinematics.frame_pose(robot, sensors[sensor].frame, qf, base, foot=foot)[:, :3, :3]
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
            dqf = joints_for_analysis(robot, dq_sig, t_ns)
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
            if base is not None:  # a measured or estimated base: its twist by differentiation
                bt = kinematics.base_twist_from_poses(t, base)
                bt_fwd = _lowpass_causal(bt, fs, p.dq_cutoff_hz)
                bt_bwd = _lowpass_causal(bt, fs, p.dq_cutoff_hz, backward=True)
            dq_fwd = _lowpass_causal(dqf, fs, p.dq_cutoff_hz)
            dq_bwd = _lowpass_causal(dqf, fs, p.dq_cutoff_hz, backward=True)
            vel = kinematics.frame_velocity(robot, tl.frame, qf, dq_fwd, base, bt_fwd, foot=foot)[:, :3]
            vel_after = kinematics.frame_velocity(robot, tl.frame, qf, dq_bwd, base, bt_bwd, foot=foot)[:, :3]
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
    zmp, poly, zmp_src, znotes = zmp_and_polygon(trial, t_ns, robot, base=tb)
    used_base = None if tb is None else tb.base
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
            used_base,
        )
    return TrialArrays(
        t, f, frame, vel, vel_after, zmp, poly, mass, speed_src, zmp_src, tuple(notes), tool_name, used_base
    )


def zmp_and_polygon(
    trial: Trial, t_ns: np.ndarray, robot: RobotModel | None, *, base: TrialBase | None = None
) -> tuple[np.ndarray | None, PolygonAt | None, str, list[str]]:
    """ZMP (n, 2) on ``t_ns``, the support polygon, where it came from, and notes. ``base``: the trial's
    :func:`~impactlog.contacts.trial_base` on ``t_ns`` when the caller has it (else found here, its rule
    in the notes)."""
    notes: list[str] = []
    q = trial.get(names.Q)
    feet = {s: trial.get(names.wrench(s)) for s in names.FOOT_SENSORS}
    have_feet = all(v is not None for v in feet.values())
    if robot is not None and q is not None:
        qf = joints_for_analysis(robot, q, t_ns)
        tb = base
        if tb is None:
            tb = trial_base(robot, trial, t_ns, qf)
            if tb.note:
                notes.append(tb.note)
        b, foot = tb.given, tb.foot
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
                None if b is None else b[i : i + 1],
                None if wrenches is None else {s: v[i : i + 1] for s, v in wrenches.items()},
                foot,
            )

        poly: PolygonAt | None = None
        try:
            polygon_at(0)  # fails early (no soles, no foot loaded) with the reason
            poly = PolygonAt(polygon_at)
        except ImpactlogError as exc:
            notes.append(f"no support polygon: {exc}")
        if wrenches is not None:
            return dynamics.zmp_from_wrenches(robot, qf, b, wrenches, foot=foot)[:, :2], poly, "foot wrenches", notes
        zsig = trial.get(names.ZMP)
        if zsig is not None and zsig.frame in ("", "world"):
            return zsig.resample(t_ns, method="linear").values[:, :2], poly, "zmp signal", notes
        z = dynamics.zmp_multibody(robot, t_ns / names.NS_PER_S, qf, b, foot=foot)[:, :2]
        notes.append("ZMP from the multibody model (joint motion only; no foot wrenches in the log)")
        return z, poly, "multibody", notes
    zsig = trial.get(names.ZMP)
    if zsig is not None:
        if zsig.frame not in ("", "world"):
            notes.append(f"ZMP signal is in frame '{zsig.frame}', used as is (no robot to move it to the world)")
        return zsig.resample(t_ns, method="linear").values[:, :2], None, "zmp signal", notes
    return None, None, "", notes


def _support_polygon(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray] | None,
    foot: str = "rsole",
) -> np.ndarray:
    """(k, 2) support polygon [m] (counter-clockwise, world) at the first sample of ``q``
    (``dynamics.support_polygon``: the soles loaded above its contact force, else those on the floor).

    Raises:
        AnalysisError: no foot in contact there.
    """
    hull = dynamics.support_polygon(robot, q[:1], None if base is None else base[:1], wrenches, foot=foot)[0]
    if hull.shape[0] < 3:
        raise AnalysisError(
            f"no foot in contact (vertical force < {dynamics.CONTACT_FZ_N:g} N on every sole, or soles off the floor)"
        )
    return np.asarray(hull, dtype=np.float64)
