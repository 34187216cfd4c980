"""Benchmark: whole-trial dynamics of the shipped humanoid over a 10-minute 1 kHz trial (600k samples).

Times CoM, the multibody ZMP (from q alone: filtered numerical derivatives, feet-flat base), the F/T
ZMP (both ankle sensors), the support polygon + signed margin, and the hammer-head velocity, and
prints samples/s for each. Target: everything under 30 s on the 2-core machine.

    .venv/bin/python benchmarks/bench_dynamics.py [--samples 600000]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from impactlog import dynamics, kinematics
from impactlog.robot import load_robot


def make_trial(robot, n: int, rate_hz: float = 1000.0):
    """A smooth whole-body motion about half-sitting, with ankle wrenches that hold the weight."""
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(0)
    amp = rng.uniform(0.02, 0.15, robot.nj)
    freq = rng.uniform(0.1, 1.5, robot.nj)
    ph = rng.uniform(0, 2 * np.pi, robot.nj)
    q = robot.half_sitting() + amp * np.sin(2 * np.pi * freq * t[:, None] + ph)
    dq = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t[:, None] + ph)
    share = 0.5 + 0.4 * np.sin(2 * np.pi * 0.2 * t)
    weight = robot.mass * dynamics.GRAVITY
    wr = np.zeros((n, 6))
    wl = np.zeros((n, 6))
    wr[:, 2], wl[:, 2] = share * weight, (1 - share) * weight
    wr[:, 4] = wl[:, 4] = 3.0 * np.sin(2 * np.pi * 0.7 * t)
    return t, q, dq, {"rfsensor": wr, "lfsensor": wl}


def main() -> None:
    """Run and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600_000)
    args = ap.parse_args()
    n = args.samples
    robot = load_robot()
    t, q, dq, wrenches = make_trial(robot, n)
    print(f"robot {robot.name}: {robot.nj} joints, {n} samples ({n / 1000 / 60:.1f} min at 1 kHz)")
    rows = []

    def timed(label, fn):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows.append((label, dt, cpu))
        print(f"  {label:<52} {dt:7.2f} s wall {cpu:7.2f} s cpu  {n / dt:10,.0f} samples/s")
        return out

    base = timed("feet-flat base (base_from_feet)", lambda: kinematics.base_from_feet(robot, q))
    timed("CoM", lambda: dynamics.com(robot, q, base))
    zmp = timed(
        "ZMP multibody (q only, 20 Hz filtered derivatives)",
        lambda: dynamics.zmp_multibody(robot, t, q, None, cutoff_hz=20.0),
    )
    timed("ZMP from F/T (rfsensor + lfsensor)", lambda: dynamics.zmp_from_wrenches(robot, q, base, wrenches))
    poly = timed("support polygon (F/T contact)", lambda: dynamics.support_polygon(robot, q, base, wrenches))
    timed("ZMP margin", lambda: dynamics.zmp_margin(zmp, poly))
    timed("hammer-head velocity (given dq)", lambda: kinematics.frame_velocity(robot, "hammer_head", q, dq, base))
    total, cpu = sum(r[1] for r in rows), sum(r[2] for r in rows)
    print(f"  {'total':<52} {total:7.2f} s wall {cpu:7.2f} s cpu  (target < 30 s)")
    print(f"  load average during the run: {os.getloadavg()[0]:.1f} (2 cores shared: wall time grows with it)")


if __name__ == "__main__":
    main()
