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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog import names
from impactlog.dynamics import com
from impactlog.errors import SimulationError
from impactlog.kinematics import frame_jacobian, frame_pose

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


def _rpy_of_quat_wxyz(q: Sequence[float]) -> tuple[float, float]:
    w, x, y, z = (float(v) for v in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(min(max(2 * (w * y - z * x), -1.0), 1.0))
    return roll, pitch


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

        self.omega = float(np.sqrt(names.GRAVITY / max(float(np.mean(com(robot, q_ref[:1], base_ref[:1])[:, 2])), 0.1)))
        self.dcom_ref_vel = np.gradient(self.com_ref, dt, axis=0)
        self._pcmd: tuple[float, float] = (0.0, 0.0)
        self._zmp: tuple[float, float] = (0.0, 0.0)
        self._dc: tuple[float, float] = (0.0, 0.0)
        self._c_prev: tuple[float, float] | None = None
        # the references per control sample as Python floats (see _measure)
        self._zmp_ref = self.zmp_ref.tolist()
        self._com_ref = self.com_ref.tolist()
        self._rot_ref = self.rot_ref.tolist()
        self._dcom_ref_vel = self.dcom_ref_vel.tolist()
        for foot in self.feet:
            foot["rel_c"] = (foot["rel"] + np.einsum("nij,j->ni", foot["sole_rot"], foot["centre_local"])).tolist()
            foot["rel_f"] = foot["rel"].tolist()
            foot["half_f"] = tuple(float(v) for v in foot["half"])
        self._feet_list = list(self.feet)

    def measured_zmp(self, d: mujoco.MjData) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        """ZMP on z = 0 [m] from the foot sensors, and per foot (force, moment about the site, site pos), world."""
        zmp, feet = self._measure(d)
        return np.array(zmp), [(np.array(f), np.array(t), np.array(p)) for f, t, p in feet]

    def _measure(
        self, d: mujoco.MjData
    ) -> tuple[tuple[float, float], list[tuple[list[float], list[float], list[float]]]]:
        """``measured_zmp`` in Python floats (the control step's inner arithmetic: a 3-vector through numpy
        costs ~1 us per operation, a float ~50 ns)."""
        nx = ny = fz_total = 0.0
        feet = []
        sd, xmat, xpos = d.sensordata, d.site_xmat, d.site_xpos
        for foot in self.feet:
            fa, ta = foot["adr"]
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = xmat[foot["site"]].tolist()
            s0, s1, s2 = sd[fa : fa + 3].tolist()
            m0, m1, m2 = sd[ta : ta + 3].tolist()
            f = [-(r0 * s0 + r1 * s1 + r2 * s2), -(r3 * s0 + r4 * s1 + r5 * s2), -(r6 * s0 + r7 * s1 + r8 * s2)]
            tau = [-(r0 * m0 + r1 * m1 + r2 * m2), -(r3 * m0 + r4 * m1 + r5 * m2), -(r6 * m0 + r7 * m1 + r8 * m2)]
            p = xpos[foot["site"]].tolist()
            feet.append((f, tau, p))
            if f[2] <= CONTACT_FZ_N:
                continue
            nx += -tau[1] - p[2] * f[0] + p[0] * f[2]
            ny += tau[0] - p[2] * f[1] + p[1] * f[2]
            fz_total += f[2]
        zmp = (nx / fz_total, ny / fz_total) if fz_total > 0 else self._zmp
        self._zmp = zmp
        return zmp, feet

    @property
    def zmp(self) -> np.ndarray:
        """The last measured ZMP [m, world] (x, y)."""
        return np.array(self._zmp)

    def update(self, d: mujoco.MjData, k: int) -> np.ndarray:
        """One control step at control sample ``k``: read the sensors in ``d``, update the state, and
        return the joint reference offsets (nj,) [rad] for the legs."""
        g, dt = self.gains, self.dt
        (zx, zy), feet = self._measure(d)
        cx, cy = d.subtree_com[self.root, :2].tolist()
        zr0x, zr0y = self._zmp_ref[k]
        crx, cry = self._com_ref[k]
        # CoM velocity: difference over the control step, low-passed (30 Hz)
        dcx, dcy = self._dc
        if self._c_prev is not None:
            a_f = min(1.0, dt * 2 * np.pi * 30.0)
            dcx += a_f * ((cx - self._c_prev[0]) / dt - dcx)
            dcy += a_f * ((cy - self._c_prev[1]) / dt - dcy)
            self._dc = (dcx, dcy)
        self._c_prev = (cx, cy)
        vrx, vry = self._dcom_ref_vel[k]
        zrx = zr0x + g.k_dcm * ((cx - crx) + (dcx - vrx) / self.omega)
        zry = zr0y + g.k_dcm * ((cy - cry) + (dcy - vry) / self.omega)
        self._pcmd = (zrx, zry)
        lim = g.max_dcom_m
        dcom = self.dcom
        v = dcom[0] + dt * (-g.k_tpcc_p * (zr0x - zx) + g.k_tpcc_x * (crx - cx))
        dcom0 = min(max(v, -lim), lim)
        v = dcom[1] + dt * (-g.k_tpcc_p * (zr0y - zy) + g.k_tpcc_x * (cry - cy))
        dcom1 = min(max(v, -lim), lim)
        dcom[0], dcom[1] = dcom0, dcom1
        b = self.sim.base_qpos
        roll, pitch = _rpy_of_quat_wxyz(d.qpos[b + 3 : b + 7].tolist())
        rr0, rr1 = self._rot_ref[k]
        lim = g.max_rot_rad
        drot = self.drot
        v = drot[0] + dt * (g.k_brot_p * (rr0 - roll) - drot[0] / g.k_brot_tc)
        dr0 = min(max(v, -lim), lim)
        v = drot[1] + dt * (g.k_brot_p * (rr1 - pitch) - drot[1] / g.k_brot_tc)
        dr1 = min(max(v, -lim), lim)
        drot[0], drot[1] = dr0, dr1
        # the feet's reference CoPs: the reference ZMP moved by each foot's offset from the force-weighted
        # mean of the sole centres, clipped to the sole
        rel_c = [foot["rel_c"][k] for foot in self._feet_list]
        fz = [max(f[2], 0.0) for f, _, _ in feet]
        total = sum(fz)
        wx, wy, wz = d.qpos[b : b + 3].tolist()
        out = np.zeros(self.nj)
        mx = my = 0.0
        if total > 0:
            mx = sum(fz[i] * rel_c[i][0] for i in range(len(fz))) / total
            my = sum(fz[i] * rel_c[i][1] for i in range(len(fz))) / total
        a_t = 1.0 - dt / g.ankle_time_const_s
        damp = g.ankle_damping_nms_per_rad
        for i, (foot, (f, tau, p)) in enumerate(zip(self.feet, feet, strict=True)):
            th0, th1 = self.dth[i].tolist()
            if total > 0 and f[2] > CONTACT_FZ_N:
                hx, hy = foot["half_f"]
                ox = min(max(zrx - wx - mx, -hx), hx)
                oy = min(max(zry - wy - my, -hy), hy)
                rc = rel_c[i]
                r0, r1, r2 = p[0] - wx - rc[0], p[1] - wy - rc[1], p[2] - wz - rc[2]  # site minus sole centre
                mx_meas = tau[0] + r1 * f[2] - r2 * f[1]  # floor moment about the sole centre
                my_meas = tau[1] + r2 * f[0] - r0 * f[2]
                ex = mx_meas - f[2] * oy
                ey = my_meas + f[2] * ox
                th0 += dt * (ex / damp - th0 / g.ankle_time_const_s)
                th1 += dt * (ey / damp - th1 / g.ankle_time_const_s)
            else:
                th0 *= a_t
                th1 *= a_t
            th0 = min(max(th0, -lim), lim)
            th1 = min(max(th1, -lim), lim)
            self.dth[i, 0], self.dth[i, 1] = th0, th1
            rel = foot["rel_f"][k]
            # waist shift dcom and rotation drot with the sole fixed = the sole moving by their opposite
            dx = (
                -dcom0 - dr1 * rel[2],
                -dcom1 + dr0 * rel[2],
                -(dr0 * rel[1] - dr1 * rel[0]),
                th0 - dr0,
                th1 - dr1,
                0.0,
            )
            out[foot["cols"]] += foot["jinv"][k] @ dx
        return out

    @property
    def pcmd(self) -> np.ndarray:
        """The ZMP commanded to the feet's damping control at the last step [m, world]."""
        return np.array(self._pcmd)

    def state(self) -> np.ndarray:
        """The state logged each control step: dcom_x dcom_y droll dpitch, then each foot's roll, pitch."""
        return np.concatenate([self.dcom, self.drot, self.dth.reshape(-1)])

    def state_columns(self) -> tuple[str, ...]:
        """Column names of ``state``."""
        cols = list(STATE_COLUMNS)
        for foot in self.feet:
            cols += [f"{foot['name']}_droll", f"{foot['name']}_dpitch"]
        return tuple(cols)
