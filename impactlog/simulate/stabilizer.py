"""A balance controller of the class hrpsys runs on HRP-2 (its Stabilizer, TPCC mode + damping control).

It runs at the robot's control rate (``CONTROL_RATE_HZ``, HRP-2's 5 ms cycle) between the sequencer
(the designed joint reference) and the joint servos, and modifies the legs' references only:

1. **TPCC** (Sugihara's "target ZMP position control of the CoM", hrpsys ``k_tpcc_p``/``k_tpcc_x``): the
   commanded CoM offset integrates ``dc' = -k_p (p_ref - p) + k_x (c_ref - c)`` on each horizontal
   axis, with ``p`` the ZMP measured by the foot F/T sensors and ``c`` the CoM (the simulator's; HRP-2
   estimates it from the model and the IMU). It is realised as a horizontal waist shift relative to the
   feet (leg Jacobians at the reference posture).
2. **Body posture compliance** (hrpsys ``k_brot_p``/``k_brot_tc``): the waist's roll and pitch offset
   integrates ``dr' = k_brot_p (r_ref - r) - r / k_brot_tc``, realised by the legs with the soles fixed.
3. **Ankle damping control** (hrpsys's foot moment damping control, each foot in contact): the sole's
   roll/pitch offset integrates ``dth' = (tau - tau_ref) / D - th / T`` with ``tau`` the floor moment about
   the sole centre from that foot's sensor and ``tau_ref`` the moment that puts the feet's CoP on the
   commanded ZMP ``p_cmd = p_ref + k_dcm (xi - xi_ref)`` (DCM feedback, xi = c + c'/omega,
   omega = sqrt(g / c_z); distributed by the measured normal forces, clipped to each sole).

The reference ZMP ``p_ref`` is the designed motion's (``zmp_ref``), or computed from the reference joint
trajectory (multibody ZMP) when the motion has none; ``c_ref`` is the reference posture's CoM. The
state (``dc``, ``dr``, each foot's ``dth``) is logged as the ``stabilizer`` signal with ``zmp_ref``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog.errors import SimulationError

if TYPE_CHECKING:
    from impactlog.robot import RobotModel
    from impactlog.simulate.model import SimModel

CONTROL_RATE_HZ = 200.0  # HRP-2's control cycle (5 ms): the stabilizer and the contact detector run at it
CONTACT_FZ_N = 20.0  # a foot with less normal force is not in contact (its damping control relaxes)
STATE_COLUMNS = ("dcom_x", "dcom_y", "droll", "dpitch")


@dataclass(frozen=True)
class StabilizerGains:
    """Gains of the stabilizer (see the module docstring); hrpsys's defaults where it has one.

    Args:
        k_tpcc_p: ZMP feedback gain of TPCC [1/s] (hrpsys default 0.2).
        k_tpcc_x: CoM feedback gain of TPCC [1/s] (hrpsys default 4.0).
        k_brot_p: body rotation feedback gain [1/s] (hrpsys default 0.1).
        k_brot_tc: body rotation offset time constant [s] (hrpsys default 1.5).
        k_dcm: gain of the DCM feedback that moves the ZMP the damping control asks of the feet: ``p_cmd
            = p_ref + k_dcm (xi - xi_ref)``, xi = c + c'/omega (as hrpsys's EEFM stabilizer does).
        ankle_damping_nms_per_rad: D of the ankle damping control [N m s/rad].
        ankle_time_const_s: T, its return-to-zero time constant [s].
        max_dcom_m: limit of the CoM offset [m].
        max_rot_rad: limit of the body and sole rotation offsets [rad].
    """

    k_tpcc_p: float = 0.2
    k_tpcc_x: float = 4.0
    k_brot_p: float = 0.1
    k_brot_tc: float = 1.5
    k_dcm: float = 2.0
    ankle_damping_nms_per_rad: float = 200.0
    ankle_time_const_s: float = 1.5
    max_dcom_m: float = 0.04
    max_rot_rad: float = 0.1

    def __post_init__(self) -> None:
        for name in ("k_tpcc_p", "k_tpcc_x", "k_brot_p"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0:
                raise SimulationError(f"stabilizer gain {name} must be >= 0, found {getattr(self, name)!r}")
        for name in ("k_brot_tc", "ankle_damping_nms_per_rad", "ankle_time_const_s", "max_dcom_m", "max_rot_rad"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0:
                raise SimulationError(f"stabilizer parameter {name} must be > 0, found {getattr(self, name)!r}")


def _rpy_of_quat_wxyz(q: np.ndarray) -> tuple[float, float]:
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return float(roll), float(pitch)


class Stabilizer:
    """The controller for one run: references on its control clock, state, and the leg offsets.

    Args:
        sim: the MuJoCo model.
        q_ref: (n, nj) joint reference on the control clock [rad].
        base_ref: (n, 7) the reference base poses (world) on that clock.
        zmp_ref: (n, 2) reference ZMP [m, world] on that clock.
        gains: the gains.
        dt: control period [s].
    """

    def __init__(
        self,
        sim: SimModel,
        q_ref: np.ndarray,
        base_ref: np.ndarray,
        zmp_ref: np.ndarray,
        gains: StabilizerGains,
        dt: float,
    ) -> None:
        from impactlog.dynamics import com
        from impactlog.kinematics import frame_jacobian, frame_pose

        robot: RobotModel = sim.robot
        self.gains, self.dt, self.sim = gains, dt, sim
        self.zmp_ref = zmp_ref
        self.com_ref = com(robot, q_ref, base_ref)[:, :2]
        quat = base_ref[:, [6, 3, 4, 5]]
        self.rot_ref = np.array([_rpy_of_quat_wxyz(q) for q in quat])
        m = sim.model
        self.root = 1  # the robot's root link: the first body under the world (build_model)
        self.feet = []  # per sole: its sensor site, leg columns, J^-1 (n, 6, 6), sole centre, sensor address
        waist = base_ref[:, :3]
        for sole in robot.soles.values():
            if sole.sensor is None or sole.sensor not in sim.force_sensors:
                continue
            jac = frame_jacobian(robot, sole.frame, q_ref, base_ref)[:, :, 6:]
            cols = np.flatnonzero(np.abs(jac).sum(axis=(0, 1)) > 1e-9)
            if cols.size != 6:
                raise SimulationError(
                    f"the stabilizer needs 6 joints between the base and sole '{sole.name}', found {cols.size}"
                )
            jinv = np.linalg.inv(jac[:, :, cols])
            pose = frame_pose(robot, sole.frame, q_ref, base_ref)
            corners = np.asarray(sole.corners, dtype=np.float64)
            lo, hi = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
            site = int(m.site(f"site_{sole.sensor}").id)
            self.feet.append(
                {
                    "name": sole.name,
                    "site": site,
                    "cols": cols,
                    "jinv": jinv,
                    "rel": pose[:, :3, 3] - waist,  # sole minus waist (world) at the reference
                    "sole_rot": pose[:, :3, :3],
                    "centre_local": np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0]),
                    "half": (hi - lo) / 2,
                    "adr": sim.force_sensors[sole.sensor],
                }
            )
        if not self.feet:
            raise SimulationError("the stabilizer needs soles with foot F/T sensors; the robot has none")
        self.dcom = np.zeros(2)
        self.drot = np.zeros(2)  # roll, pitch
        self.dth = np.zeros((len(self.feet), 2))  # per foot: about x (roll), about y (pitch)
        self.nj = q_ref.shape[1]
        self.zmp = np.zeros(2)
        self.c_prev: np.ndarray | None = None
        self.dc = np.zeros(2)
        from impactlog import names

        self.omega = float(np.sqrt(names.GRAVITY / max(float(np.mean(com(robot, q_ref[:1], base_ref[:1])[:, 2])), 0.1)))
        self.dcom_ref_vel = np.gradient(self.com_ref, dt, axis=0)
        self.pcmd = np.zeros(2)

    def measured_zmp(self, d: mujoco.MjData) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        """ZMP on z = 0 [m] from the foot sensors, and per foot (force, moment about the site, site pos), world."""
        nx = ny = fz_total = 0.0
        feet = []
        for foot in self.feet:
            fa, ta = foot["adr"]
            rot = d.site_xmat[foot["site"]].reshape(3, 3)
            f = -rot @ d.sensordata[fa : fa + 3]
            tau = -rot @ d.sensordata[ta : ta + 3]
            p = d.site_xpos[foot["site"]]
            feet.append((f, tau, p))
            if f[2] <= CONTACT_FZ_N:
                continue
            nx += -tau[1] - p[2] * f[0] + p[0] * f[2]
            ny += tau[0] - p[2] * f[1] + p[1] * f[2]
            fz_total += f[2]
        zmp = np.array([nx / fz_total, ny / fz_total]) if fz_total > 0 else self.zmp
        self.zmp = zmp
        return zmp, feet

    def update(self, d: mujoco.MjData, k: int) -> np.ndarray:
        """One control step at control sample ``k``: read the sensors in ``d``, update the state, and
        return the joint reference offsets (nj,) [rad] for the legs."""
        g, dt = self.gains, self.dt
        zmp, feet = self.measured_zmp(d)
        c = d.subtree_com[self.root]
        zr0 = self.zmp_ref[k]
        cr = self.com_ref[k]
        # CoM velocity: difference over the control step, low-passed (30 Hz)
        if self.c_prev is not None:
            a_f = min(1.0, dt * 2 * np.pi * 30.0)
            self.dc += a_f * ((c[:2] - self.c_prev) / dt - self.dc)
        self.c_prev = c[:2].copy()
        xi_err = (c[:2] - cr) + (self.dc - self.dcom_ref_vel[k]) / self.omega
        zr = zr0 + g.k_dcm * xi_err
        self.pcmd = zr
        lim = g.max_dcom_m
        for a in (0, 1):
            v = self.dcom[a] + dt * (-g.k_tpcc_p * (zr0[a] - zmp[a]) + g.k_tpcc_x * (cr[a] - c[a]))
            self.dcom[a] = min(max(v, -lim), lim)
        b = self.sim.base_qpos
        roll, pitch = _rpy_of_quat_wxyz(d.qpos[b + 3 : b + 7])
        rr = self.rot_ref[k]
        lim = g.max_rot_rad
        for a, act in ((0, roll), (1, pitch)):
            v = self.drot[a] + dt * (g.k_brot_p * (rr[a] - act) - self.drot[a] / g.k_brot_tc)
            self.drot[a] = min(max(v, -lim), lim)
        # the feet's reference CoPs: the reference ZMP moved by each foot's offset from the force-weighted
        # mean of the sole centres, clipped to the sole
        nf = len(self.feet)
        rel_c = [self.feet[i]["rel"][k] + self.feet[i]["sole_rot"][k] @ self.feet[i]["centre_local"] for i in range(nf)]
        fz = [max(float(f[2]), 0.0) for f, _, _ in feet]
        total = sum(fz)
        w = self._waist(d)
        out = np.zeros(self.nj)
        if total > 0:
            mx = sum(fz[i] * rel_c[i][0] for i in range(nf)) / total
            my = sum(fz[i] * rel_c[i][1] for i in range(nf)) / total
        dr0, dr1 = self.drot
        for i, (foot, (f, tau, p)) in enumerate(zip(self.feet, feet, strict=True)):
            th = self.dth[i]
            if total > 0 and f[2] > CONTACT_FZ_N:
                hx, hy = foot["half"]
                ox = min(max(zr[0] - w[0] - mx, -hx), hx)
                oy = min(max(zr[1] - w[1] - my, -hy), hy)
                r = p - w - rel_c[i]  # site minus sole centre
                mx_meas = tau[0] + r[1] * f[2] - r[2] * f[1]  # floor moment about the sole centre
                my_meas = tau[1] + r[2] * f[0] - r[0] * f[2]
                ex = mx_meas - f[2] * oy
                ey = my_meas + f[2] * ox
                th[0] += dt * (ex / g.ankle_damping_nms_per_rad - th[0] / g.ankle_time_const_s)
                th[1] += dt * (ey / g.ankle_damping_nms_per_rad - th[1] / g.ankle_time_const_s)
            else:
                th *= 1.0 - dt / g.ankle_time_const_s
            th[0] = min(max(th[0], -lim), lim)
            th[1] = min(max(th[1], -lim), lim)
            rel = foot["rel"][k]
            # waist shift dcom and rotation drot with the sole fixed = the sole moving by their opposite
            dx = np.array(
                [
                    -self.dcom[0] - dr1 * rel[2],
                    -self.dcom[1] + dr0 * rel[2],
                    -(dr0 * rel[1] - dr1 * rel[0]),
                    th[0] - dr0,
                    th[1] - dr1,
                    0.0,
                ]
            )
            out[foot["cols"]] += foot["jinv"][k] @ dx
        return out

    def _waist(self, d: mujoco.MjData) -> np.ndarray:
        b = self.sim.base_qpos
        return d.qpos[b : b + 3]

    def state(self) -> np.ndarray:
        """The state logged each control step: dcom_x dcom_y droll dpitch, then each foot's roll, pitch."""
        return np.concatenate([self.dcom, self.drot, self.dth.reshape(-1)])

    def state_columns(self) -> tuple[str, ...]:
        """Column names of ``state``."""
        cols = list(STATE_COLUMNS)
        for foot in self.feet:
            cols += [f"{foot['name']}_droll", f"{foot['name']}_dpitch"]
        return tuple(cols)
