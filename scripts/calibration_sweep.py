"""The calibration sweep of docs/simulate.md: the paper's measured blow (0.49 m/s) with the contact, grip, arm
servo and nail parameters varied, every figure from the simulated wrist F/T sensor.

Run: ``.venv/bin/python scripts/calibration_sweep.py [--rows 0,6] [--blows 13]`` (rows: the defaults, their
neighbourhood of +-10-17 % in each calibrated parameter, the nail's split between its point and its shank, and the
session-4 defaults). Each row is one blow of
``simple_blow`` scaled to 0.49 m/s (as ``tests/test_simulate_truth.py``), no noise, recorded at 1 kHz. From the
wrist force against the strike (Xb, the rhsensor rotated into the world, minus its level 80-150 ms before the
designed impact): the contact (first sample above 10 N to the first below 10 N after the peak), the peak's delay
after the contact, the width at half the peak, and the nail depth; with ``--blows N`` also the depth after N
identical blows, how many blows drove the first 9 mm and the depth of the first and the last of those.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from impactlog import names
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot
from impactlog.simulate import (
    Compliance,
    NailScene,
    ServoGains,
    SimulationOptions,
    build_model,
    hrpsys_gains,
    simple_blow,
    simulate,
)
from impactlog.simulate.options import EVENT_CODES

THRESHOLD_N = 10.0


@dataclass(frozen=True)
class Row:
    """One variation: scene and compliance keyword arguments, and a factor on the arm servos' kp and kd."""

    label: str
    scene: dict[str, Any] = field(default_factory=dict)
    comp: dict[str, Any] = field(default_factory=dict)
    arm: float = 1.0


ROWS = (
    Row("defaults"),
    Row("arm servos x0.9", arm=0.9),
    Row("arm servos x1.1", arm=1.1),
    Row("grip 260 N m/rad", comp={"grip_stiffness_nm_per_rad": 260.0}),
    Row("grip 340 N m/rad", comp={"grip_stiffness_nm_per_rad": 340.0}),
    Row("grip damping 1.275 N m s/rad", comp={"grip_damping_nms_per_rad": 1.275}),
    Row("grip damping 1.725 N m s/rad", comp={"grip_damping_nms_per_rad": 1.725}),
    Row("grip damping 2 N m s/rad", comp={"grip_damping_nms_per_rad": 2.0}),
    Row("head contact 2.5 ms", scene={"contact_timeconst_s": 0.0025}),
    Row("head contact 3.5 ms", scene={"contact_timeconst_s": 0.0035}),
    Row("nail point 28.35 N (-10 %)", scene={"tip_resistance_n": 28.35}),
    Row("nail point 34.65 N (+10 %)", scene={"tip_resistance_n": 34.65}),
    Row("shank 0 N/m (point 35 N: no growth)", scene={"tip_resistance_n": 35.0, "resistance_n_per_m": 1e-6}),
    Row("shank 200 N/m (point 28 N)", scene={"tip_resistance_n": 28.0, "resistance_n_per_m": 200.0}),
    Row("shank 300 N/m (point 24.5 N)", scene={"tip_resistance_n": 24.5, "resistance_n_per_m": 300.0}),
    Row("shank 1000 N/m, no point (h18's nail)", scene={"tip_resistance_n": 0.0, "resistance_n_per_m": 1000.0}),
    Row("nail 270 N s/m", scene={"damping_ns_per_m": 270.0}),
    Row("nail 330 N s/m", scene={"damping_ns_per_m": 330.0}),
    Row("nail 150 N s/m", scene={"damping_ns_per_m": 150.0}),
    Row(
        "session 4 defaults (arm x2: 3000 / 30, grip 450 / 2, head 4 ms, shank 1000 N/m, no point)",
        scene={"contact_timeconst_s": 0.004, "tip_resistance_n": 0.0, "resistance_n_per_m": 1000.0},
        comp={"grip_stiffness_nm_per_rad": 450.0, "grip_damping_nms_per_rad": 2.0},
        arm=2.0,
    ),
)


def run_row(row: Row, blows: int) -> str:
    """Simulate one row and return its markdown table line."""
    r = load_robot()
    s = 0.49 / simple_blow(r).head_speed_mps
    b = simple_blow(r, wrist_velocity_mps=(0.3 * s, 0.0, 0.0), wrist_rate_dps=(0.0, 254.0 * s, 0.0))
    scene = NailScene(nail_point=b.nail_point, **row.scene)
    g = hrpsys_gains(r)
    arm = np.array(["ARM" in n.upper() for n in r.joint_names])
    kp, kd = g.kp.copy(), g.kd.copy()
    kp[arm] *= row.arm
    kd[arm] *= row.arm
    sim = build_model(r, scene, gains=ServoGains(kp=kp, kd=kd, armature=g.armature), compliance=Compliance(**row.comp))
    opts = SimulationOptions(settle_s=0.2, tail_s=0.2, noise=False, rate_hz=1000.0, blows=blows)
    trial = simulate(r, b.motion, scene=scene, options=opts, sim=sim)
    rot = frame_pose(r, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    fx = np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])[:, 0]
    t = trial[names.Q].t_s
    ev = trial[names.EVENTS]
    t_design = ev.t_s[ev.column("code") == EVENT_CODES.index("designed_impact")][0]
    push = np.median(fx[(t > t_design - 0.15) & (t < t_design - 0.08)]) - fx
    win = np.flatnonzero((t > t_design - 0.1) & (t < t_design + 0.3))
    ip = win[np.argmax(push[win])]
    i0 = win[push[win] > THRESHOLD_N][0]
    i1 = ip + np.flatnonzero(push[ip:] < THRESHOLD_N)[0]
    at = {th: 1e3 * (t[ip + np.flatnonzero(push[ip:] < th)[0]] - t[win[push[win] > th][0]]) for th in (5.0, 15.0)}
    half = win[push[win] > push[ip] / 2]
    h0, h1 = half[0], ip + np.flatnonzero(push[ip:] < push[ip] / 2)[0]
    depth = trial["nail_depth"]
    starts = np.asarray(trial.meta["blow_start_s"])
    per_blow = [float(depth.values[np.searchsorted(depth.t_s, s_) - 1, 0]) for s_ in starts[1:]]
    per_blow.append(float(depth.values[-1, 0]))
    first = 1e3 * per_blow[0]
    each = np.diff(np.r_[0.0, per_blow]) * 1e3
    total = "-"
    if blows > 1:
        n9 = int(np.searchsorted(np.asarray(per_blow), 0.009)) + 1  # blows to 9 mm (the nail is 10 mm out)
        upto = f"{n9} blows to 9 mm, {each[0]:.2f} -> {each[n9 - 1]:.2f} mm a blow" if n9 <= blows else "< 9 mm"
        total = f"{1e3 * per_blow[-1]:.2f} mm ({upto}; {each[0]:.2f} .. {each[-1]:.2f} mm)"
    return (
        f"| {row.label} | {1e3 * (t[i1] - t[i0]):.0f} ms ({at[5.0]:.0f} / {at[15.0]:.0f}) | "
        f"{1e3 * (t[ip] - t[i0]):.0f} ms | "
        f"{1e3 * (t[h1] - t[h0]):.0f} ms | {push[ip]:.0f} N | {first:.2f} mm | {total} |"
    )


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", default=None, help="comma-separated row indices (default all)")
    ap.add_argument("--blows", type=int, default=1, help="identical blows per row (default 1)")
    args = ap.parse_args()
    rows = ROWS if args.rows is None else [ROWS[int(i)] for i in args.rows.split(",")]
    print(
        "| change from the defaults | contact > 10 N (> 5 / > 15 N) | peak after contact | width at half the peak | "
        "peak | 1st blow | N blows |"
    )
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print(run_row(row, args.blows), flush=True)


if __name__ == "__main__":
    main()
