"""Experiment: the nail moved along the strike, timed vs impact-triggered swing-back (issue 18).

The paper's conclusion: a swing-back started at a fixed time makes the motion fragile against an error in
the nail's position. This script moves the nail -20/-10/0/+10/+20 mm along +Xb (negative = nearer than
designed) and simulates one blow of the same designed motion with the swing-back ``timed`` and
``on_contact`` (the wrist F/T detector), and prints a markdown table:

- contact or miss; the peak normal force on the hammer head [N] (physics clock);
- the quasi-static push: the mean force the wrist F/T feels against the strike 15-60 ms after the contact
  (what the arm keeps pressing once the impact transient is over) [N];
- the nail depth [mm]; the smallest ZMP margin to the support polygon over the run [mm];
- torque saturation: how long a joint servo sat at its limit in all, and which joints.

Run: ``.venv/bin/python scripts/swing_back_experiment.py [--speed 0.49]`` (default: the designed blow of
``simulate.simple_blow`` at 1.32 m/s; ``--speed`` scales its wrist velocities to that head speed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from impactlog import names
from impactlog.dynamics import support_polygon, zmp_margin
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot
from impactlog.simulate import NailScene, SimulationOptions, simple_blow, simulate
from impactlog.simulate.options import EVENT_CODES

OFFSETS_MM = (-20, -10, 0, 10, 20)


def _events(trial, code: str) -> tuple[np.ndarray, np.ndarray]:
    ev = trial[names.EVENTS]
    sel = ev.column("code") == EVENT_CODES.index(code)
    return ev.t_s[sel], ev.values[sel]


def measure(robot, trial) -> dict[str, object]:
    """The table's numbers for one run."""
    t_imp, v_imp = _events(trial, "impact")
    rot = frame_pose(robot, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    fx = np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])[:, 0]
    t = trial[names.Q].t_s
    push = float("nan")
    if t_imp.size:
        base = np.median(fx[(t > t_imp[0] - 0.12) & (t < t_imp[0] - 0.06)])
        w = (t >= t_imp[0] + 0.015) & (t <= t_imp[0] + 0.06)
        push = float(np.mean(base - fx[w]))
    feet = {s: trial[names.wrench(s)].values for s in names.FOOT_SENSORS}
    margin = zmp_margin(
        trial[names.ZMP].values[:, :2], support_polygon(robot, trial[names.Q].values, trial[names.BASE].values, feet)
    )
    _, v_sat = _events(trial, "torque_saturation")
    joints = sorted({robot.joint_names[int(j)] for j in v_sat[:, 2]})
    t_sb, v_sb = _events(trial, "swing_back_start")
    return {
        "contact": "contact" if t_imp.size else "miss",
        "peak_n": float(v_imp[0, 2]) if t_imp.size else 0.0,
        "push_n": push,
        "depth_mm": 1e3 * float(trial["nail_depth"].values[-1, 0]),
        "margin_mm": 1e3 * float(np.nanmin(margin)),
        "sat_ms": 1e3 * float(v_sat[:, 1].sum()) if v_sat.size else 0.0,
        "sat_joints": ", ".join(joints) or "-",
        "sb_after_contact_ms": 1e3 * float(t_sb[0] - t_imp[0]) if t_imp.size and t_sb.size else float("nan"),
    }


def main() -> None:
    """Run the ten simulations and print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=None, help="designed head speed [m/s] (default 1.32)")
    args = ap.parse_args()
    robot = load_robot()
    blow = simple_blow(robot)
    if args.speed is not None:
        s = args.speed / blow.head_speed_mps
        blow = simple_blow(robot, wrist_velocity_mps=(0.3 * s, 0.0, 0.0), wrist_rate_dps=(0.0, 254.0 * s, 0.0))
    print(f"designed head speed {blow.head_speed_mps:.2f} m/s, nail point {np.round(blow.nail_point, 3).tolist()}\n")
    print(
        "| nail [mm] | swing-back | contact | peak [N] | push 15-60 ms [N] | swing-back after contact [ms] "
        "| depth [mm] | min ZMP margin [mm] | torque saturation [ms] (joints) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for off in OFFSETS_MM:
        p = (blow.nail_point[0] + off * 1e-3, blow.nail_point[1], blow.nail_point[2])
        for mode in ("timed", "on_contact"):
            opts = SimulationOptions(settle_s=0.2, tail_s=0.2, noise=False, rate_hz=1000.0, swing_back=mode)
            trial = simulate(robot, blow.motion, scene=NailScene(nail_point=p), options=opts)
            m = measure(robot, trial)
            print(
                f"| {off:+d} | {mode} | {m['contact']} | {m['peak_n']:.0f} | {m['push_n']:.0f} | "
                f"{m['sb_after_contact_ms']:.0f} | {m['depth_mm']:.2f} | {m['margin_mm']:.0f} | "
                f"{m['sat_ms']:.0f} ({m['sat_joints']}) |"
            )
    print(f"\n10 runs in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
