"""The stepping loop of a run (``_Run``): the servos fed the scheduled reference every physics step, and at
the control rate the nail's resistance, pushes, the stabilizer, re-aiming at the driven nail and the wrist
F/T contact detector that triggers the swing-back; the fall checks and what it keeps for the recording.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from tqdm import tqdm

from impactlog.errors import SimulationError
from impactlog.kinematics import frame_jacobian, frame_pose
from impactlog.simulate.collision import pair_lookup
from impactlog.simulate.model import HAMMER_HEAD_GEOM
from impactlog.simulate.schedule import (
    Schedule,
    _fall_message,
    _initial_base,
    _smoothstep,
    _world_bases,
    _zmp_reference,
    write_swing_back,
)
from impactlog.simulate.stabilizer import Stabilizer

if TYPE_CHECKING:
    from impactlog.robot import RobotModel
    from impactlog.simulate.model import SimModel
    from impactlog.simulate.options import SimulationOptions
    from impactlog.simulate.scene import NailScene
    from impactlog.store import Trial


AIM_PHASE_S = 0.03  # the aim's feedback measures the head-to-nail gap this long before each designed impact [s]
REAIM_ROT_WEIGHT_M = 0.01  # the re-aim's weight on the hammer's orientation against its position [m/rad]
PREROLL_S = 0.2  # unrecorded settling of the feet on the floor before t = 0 [s]


def _tilt_cos(qpos_quat_wxyz: np.ndarray, zaxis_ref: np.ndarray) -> float:
    """cos of the angle between the base z axis of a MuJoCo orientation (w x y z) and ``zaxis_ref``."""
    w, x, y, z = qpos_quat_wxyz.tolist()
    rx, ry, rz = zaxis_ref.tolist()
    dot = 2 * (x * z + w * y) * rx + 2 * (y * z - w * x) * ry + (1 - 2 * (x * x + y * y)) * rz
    return dot / max(math.sqrt(rx * rx + ry * ry + rz * rz), 1e-12)


class _Run:
    """The stepping loop and what it records (see ``simulate``)."""

    def __init__(
        self,
        robot: RobotModel,
        sim: SimModel,
        scene: NailScene,
        motion: Trial,
        options: SimulationOptions,
        sched: Schedule,
    ) -> None:
        self.robot, self.sim, self.scene, self.options, self.sched = robot, sim, scene, options, sched
        m = sim.model
        dt = options.timestep_s
        q0 = sched.q_ref[0]
        self.base0 = _initial_base(robot, motion, q0, sched.start_s)
        self.d = sim.make_data(q0, self.base0)
        g = sim.gains
        self.ratio = np.divide(g.kd, g.kp, out=np.zeros_like(g.kd), where=g.kp > 0)
        n = sched.q_ref.shape[0]
        self.shift = np.zeros_like(sched.q_ref)  # re-aiming at the driven nail (follow_nail)
        self.kc = options.steps_per_control
        self.k = options.steps_per_sample
        self.n_steps = (n - 1) // self.k * self.k
        n_ticks = self.n_steps // self.kc + 1
        # the reference on the control clock, for the stabilizer (world as the run's)
        ticks = np.arange(n_ticks) * self.kc
        q_c = sched.q_ref[ticks]
        self.base_c = _world_bases(robot, q_c, self.base0, q0)
        self.zmp_ref = _zmp_reference(robot, motion, sched, q_c, self.base_c, ticks * dt, options)
        self.st = None
        feet_sensed = any(s.sensor in sim.force_sensors for s in robot.soles.values() if s.sensor is not None)
        self.st_note = "on (TPCC + body posture + ankle damping control, 200 Hz)" if options.stabilizer else "off"
        if options.stabilizer and not feet_sensed:
            self.st_note = "off: the robot has no foot F/T sensors for it"
        if options.stabilizer and feet_sensed:
            self.st = Stabilizer(sim, q_c, self.base_c, self.zmp_ref, options.stabilizer_gains, self.kc * dt)
            self.st_state = np.zeros((n_ticks, self.st.state().shape[0]))
        self.st_offset = np.zeros(m.nu)
        self.zmp_act = np.zeros((n_ticks, 2))
        self.tick_zmp_ok = False
        self.events: list[tuple[float, str, float, float]] = []  # t, code, duration, value
        self.lookup = pair_lookup(m, sim.self_pairs) if sim.self_pairs and sim.self_collision == "contact" else None
        self.self_hits: list[tuple[int, int, float]] = []  # step, pair, penetration [m]
        self.nail_dof = sim.nail_dof
        self.hand = next((s for s in ("rhsensor",) if s in sim.force_sensors), None)
        self.strike = np.array([1.0, 0.0, 0.0])
        self.fired = np.zeros(sched.blow_start_s.size, dtype=bool)
        self.push_body = [int(m.body(p.link).id) for p in options.pushes]
        self.prev_force: float | None = None
        if self.nail_dof is not None:
            m.dof_frictionloss[self.nail_dof] = scene.resistance_at(0.0)
        # the aim's feedback (follow_nail): the head's distance to the nail head along the strike AIM_PHASE_S
        # before each designed impact, interpolated between control ticks; later blows are corrected by how
        # much farther than the first blow's it was (integral), on top of the depth feedforward
        head_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, HAMMER_HEAD_GEOM)
        self.head_geom = int(head_geom) if head_geom >= 0 else None
        self.aim_idx = np.where(sched.impact_idx >= 0, sched.impact_idx - int(round(AIM_PHASE_S / dt)), -1)
        self.aim_gap = np.full(sched.impact_idx.size, np.nan)
        self.aim_corr = 0.0
        self.prev_gap: tuple[int, float] | None = None

    # --- per control step ------------------------------------------------------------------------
    def control(self, i: int) -> None:
        """Control step at physics step ``i``: nail resistance, pushes, stabilizer, contact detector."""
        d, m, o, sched = self.d, self.sim.model, self.options, self.sched
        c = i // self.kc
        if self.nail_dof is not None and self.sim.nail_depth_adr is not None:
            m.dof_frictionloss[self.nail_dof] = self.scene.resistance_at(float(d.sensordata[self.sim.nail_depth_adr]))
        if self.st is not None:
            off = self.st.update(d, c)
            self.st_offset[self.sim.actuator] = off
            self.st_state[c] = self.st.state()
            self.zmp_act[c] = self.st.zmp
        # follow the nail: at the start of each transition to the next blow, re-aim by the depth so far
        if o.follow_nail and self.sim.nail_depth_adr is not None and sched.impact_cols.size:
            if self.head_geom is not None:
                self._measure_gap(i, float(d.sensordata[self.sim.nail_depth_adr]))
            tr = sched.transition_idx[1:]
            for k in np.flatnonzero((tr >= i) & (tr < i + self.kc)) + 1:
                self._reaim(int(k), float(d.sensordata[self.sim.nail_depth_adr]))
        if o.swing_back == "on_contact" and self.hand is not None and sched.swing_back is not None:
            self._detect(i, self.hand, sched.swing_back)

    def _measure_gap(self, i: int, depth: float) -> None:
        """Record the head's distance to the nail head along the strike at each blow's aim phase."""
        gap = self.scene.nail_point[0] + depth - float(self.d.geom_xpos[self.head_geom, 0])
        prev, self.prev_gap = self.prev_gap, (i, gap)
        if prev is None:
            return
        for k in np.flatnonzero((self.aim_idx > prev[0]) & (self.aim_idx <= i)):
            w = (self.aim_idx[k] - prev[0]) / (i - prev[0])
            self.aim_gap[k] = prev[1] + w * (gap - prev[1])

    def _reaim(self, k: int, depth: float) -> None:

        sched, robot = self.sched, self.robot
        i_imp = int(sched.impact_idx[k])
        tool = robot.tools.get("hammer")
        if i_imp < 0 or tool is None:
            return
        if np.isfinite(self.aim_gap[0]) and np.isfinite(self.aim_gap[k - 1]):
            self.aim_corr += float(self.aim_gap[k - 1] - self.aim_gap[0])
        q_imp = sched.q_ref[i_imp][None]
        base = _world_bases(robot, q_imp, self.base0, sched.q_ref[0])
        cols = sched.impact_cols
        # only the joints that move the hammer (the impact segment's legs and chest keep their reference)
        cols = cols[np.linalg.norm(frame_jacobian(robot, tool.frame, q_imp, base)[0][:, 6 + cols], axis=0) > 1e-9]
        v_imp = np.zeros(cols.size) if sched.impact_velocity is None else sched.impact_velocity[cols]
        shift = float(depth + self.aim_corr)
        # the impact posture moved by the shift along the strike, with the head's speed along the strike kept
        # (a plain translation of the joints changes the arm's Jacobian: -2.1 % head speed at 9 mm) and the
        # hammer's orientation kept as far as the arm's joints allow (weighted); two Newton steps
        dq = np.zeros(cols.size)
        eps = 1e-6
        x0 = None
        for _ in range(2):
            qs = np.repeat(q_imp, cols.size + 1, axis=0)
            qs[:, cols] += dq
            qs[1:, cols] += eps * np.eye(cols.size)
            jacs = frame_jacobian(robot, tool.frame, qs, np.repeat(base, cols.size + 1, axis=0))[:, :, 6 + cols]
            pose = frame_pose(robot, tool.frame, qs[:1], base)[0]
            if x0 is None:
                x0, r0, speed0 = pose[:3, 3].copy(), pose[:3, :3].copy(), float(self.strike @ jacs[0, :3] @ v_imp)
            w = pose[:3, :3] @ r0.T  # the hammer's rotation so far (world), small
            rot = 0.5 * np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]])
            dspeed = (jacs[1:, :3] @ v_imp @ self.strike - self.strike @ jacs[0, :3] @ v_imp) / eps
            a = np.vstack([jacs[0, :3], REAIM_ROT_WEIGHT_M * jacs[0, 3:], dspeed[None]])
            err = np.r_[
                x0 + self.strike * shift - pose[:3, 3],
                -REAIM_ROT_WEIGHT_M * rot,
                speed0 - self.strike @ jacs[0, :3] @ v_imp,
            ]
            dq = dq + np.linalg.lstsq(a, err, rcond=1e-9)[0]
        i0, i1 = int(sched.transition_idx[k]), int(sched.blow_start_idx[k])
        new = self.shift[i0].copy()
        new[cols] = dq
        ramp = _smoothstep(i1 - i0 + 1)[:, None]
        self.shift[i0 : i1 + 1] = self.shift[i0] + ramp * (new - self.shift[i0])
        self.shift[i1 + 1 :] = new

    def _detect(self, i: int, hand: str, swing_back: np.ndarray) -> None:
        """The wrist F/T contact detector (``on_contact``): armed from the blow's start to the end of its
        impact extension; fires the swing-back at this control step when the force against the strike
        rose by more than the threshold since the previous control step."""
        sched, d = self.sched, self.d
        k = int(np.searchsorted(sched.blow_start_idx, i, side="right")) - 1
        if k < 0 or self.fired[k] or sched.impact_idx[k] < 0:
            self.prev_force = None
            return
        i_imp = int(sched.impact_idx[k])
        i_last = i_imp + sched.extension_steps
        if i > i_last:
            self.fired[k] = True
            self.events.append((i_last * self.options.timestep_s, "swing_back_start", 0.0, 2.0))
            self.prev_force = None
            return
        fa, _ = self.sim.force_sensors[hand]
        rot = d.site_xmat[self.sim.model.site(f"site_{hand}").id].reshape(3, 3)
        f_robot = -rot @ d.sensordata[fa : fa + 3]
        push = float(-f_robot @ self.strike)  # the nail pushing the hand side back
        prev, self.prev_force = self.prev_force, push
        if prev is None or push - prev <= self.options.contact_threshold_n:
            return
        self.fired[k] = True
        q_meas = d.qpos[self.sim.joint_qpos] - self.shift[i]
        write_swing_back(sched.q_ref, swing_back, sched.impact_cols, i, q_meas, int(sched.blow_end_idx[k]))
        lo = max(i - 2, 0)
        hi = min(int(sched.blow_end_idx[k]) + 2, sched.q_ref.shape[0])
        sched.dq_ref[lo:hi] = np.gradient(sched.q_ref[lo:hi], self.options.timestep_s, axis=0)
        self.events.append((i * self.options.timestep_s, "swing_back_start", 0.0, 1.0))

    def check_recorded(self) -> None:
        """``report`` mode: check every recorded sample's posture against the self-collision pairs with the
        kinematic copy of the model (``SimModel.checker``)."""
        chk = self.sim.checker
        if chk is None or not chk.self_pairs:
            return
        m = chk.model
        d = mujoco.MjData(m)
        lookup = pair_lookup(m, chk.self_pairs)
        src = self.sim
        for r in range(self.qpos.shape[0]):
            d.qpos[chk.base_qpos : chk.base_qpos + 7] = self.qpos[r, src.base_qpos : src.base_qpos + 7]
            d.qpos[chk.joint_qpos] = self.qpos[r, src.joint_qpos]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            if not d.ncon:
                continue
            g = d.contact.geom
            pk = lookup[g[:, 0], g[:, 1]]
            dist = d.contact.dist
            for c in np.flatnonzero((pk >= 0) & (dist < 0)):
                self.self_hits.append((r * self.k, int(pk[c]), float(-dist[c])))

    def _self_contacts(self, i: int, lookup: np.ndarray) -> None:
        """Record the self-collision contacts at step ``i`` (checked every control step, 5 ms); ``lookup``:
        the pair index of each geom pair (``pair_lookup``)."""
        d = self.d
        if not d.ncon:
            return
        g = d.contact.geom
        pk = lookup[g[:, 0], g[:, 1]]
        if pk.max() >= 0:
            dist = d.contact.dist
            for c in np.flatnonzero(pk >= 0):
                self.self_hits.append((i, int(pk[c]), float(-dist[c])))

    def _push_wrench(self, i: int) -> None:
        d, dt = self.d, self.options.timestep_s
        d.xfrc_applied[:] = 0.0
        t = i * dt
        for p, body in zip(self.options.pushes, self.push_body, strict=True):
            if p.t_s <= t < p.t_s + p.duration_s:
                d.xfrc_applied[body, :3] += p.force_n
                d.xfrc_applied[body, 3:] += p.torque_nm

    # --- the loop ----------------------------------------------------------------------------------
    def step_all(self) -> None:
        m, d, o, sched, sim = self.sim.model, self.d, self.options, self.sched, self.sim
        dt = o.timestep_s
        act = sim.actuator
        # pre-roll (not recorded): let the soles settle into the floor's soft contact
        d.ctrl[act] = sched.q_ref[0] + self.ratio * sched.dq_ref[0]
        mujoco.mj_step(m, d, nstep=max(1, int(round(PREROLL_S / dt))))
        d.time = 0.0
        k, kc = self.k, self.kc
        n_steps = self.n_steps
        n_rec = n_steps // k + 1
        self.sens = sens = np.empty((n_steps + 1, m.nsensordata))
        self.qpos = np.empty((n_rec, m.nq))
        self.qvel = np.empty((n_rec, m.nv))
        self.tau = np.empty((n_rec, m.nu))
        sens[0] = d.sensordata
        self.qpos[0], self.qvel[0], self.tau[0] = d.qpos, d.qvel, d.actuator_force
        b = sim.base_qpos
        bref = sched.base_ref
        cos_tilt = float(np.cos(np.radians(o.fall_tilt_deg)))
        bar = None
        if o.progress:
            bar = tqdm(
                total=round(n_steps * dt, 3),
                unit="sim s",
                desc="simulate",
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
            )
        step = mujoco.mj_step
        lookup = self.lookup
        pushes = bool(o.pushes)
        update_every = max(1, int(round(0.1 / (k * dt))))
        ctrl = np.empty((kc, m.nu))
        q_ref, dq_ref, shift = sched.q_ref, sched.dq_ref, self.shift
        # MuJoCo's arrays as numpy views, taken once (each attribute access builds a new view)
        d_ctrl, d_sens, d_qpos, d_qvel, d_force = d.ctrl, d.sensordata, d.qpos, d.qvel, d.actuator_force
        qpos_rec, qvel_rec, tau_rec = self.qpos, self.qvel, self.tau
        try:
            i = 0
            r = 0
            while i < n_steps:
                self.control(i)
                if lookup is not None:
                    self._self_contacts(i, lookup)
                hi = min(i + kc, n_steps)
                nb = hi - i
                ctrl[:nb] = self.st_offset
                ctrl[:nb, act] += q_ref[i:hi] + shift[i:hi] + self.ratio * dq_ref[i:hi]
                for j in range(nb):
                    if pushes:
                        self._push_wrench(i)
                    d_ctrl[:] = ctrl[j]
                    step(m, d)
                    i += 1
                    sens[i] = d_sens
                    if i % k == 0:
                        r = i // k
                        qpos_rec[r], qvel_rec[r], tau_rec[r] = d_qpos, d_qvel, d_force
                        cos_now = _tilt_cos(d_qpos[b + 3 : b + 7], bref[i, 1:])
                        drop = bref[i, 0] - d_qpos[b + 2]
                        if drop > o.fall_drop_m or cos_now < cos_tilt:
                            tilt = np.degrees(np.arccos(np.clip(cos_now, -1.0, 1.0)))
                            raise SimulationError(
                                _fall_message(
                                    d.time,
                                    sched,
                                    f"the base is {drop:.3f} m below and {tilt:.0f} deg tilted from the designed "
                                    f"base (limits {o.fall_drop_m:g} m, {o.fall_tilt_deg:g} deg)",
                                )
                            )
                        if not np.all(np.isfinite(d.qacc)):
                            raise SimulationError(
                                _fall_message(d.time, sched, "the physics diverged (non-finite accelerations)")
                            )
                        if bar is not None and r % update_every == 0:
                            bar.update(round(update_every * k * dt, 6))
        finally:
            if bar is not None:
                bar.close()
