"""Benchmark of the impact analysis: detection and metrics on long logs, and the robot path.

Run: ``.venv/bin/python benchmarks/bench_analysis.py [--minutes M] [--rate HZ]``. Prints figures; asserts
that every generated impact is found.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from impactlog import names
from impactlog.analysis import analyze_arrays, analyze_trial
from impactlog.store import Signal, Trial


def synthetic(minutes: float, rate_hz: float, blows: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, (n, 3) force with ``blows`` half-sine impacts, noise, offset and swing forces, (n, 2) ZMP."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, minutes * 60.0, 1.0 / rate_hz)
    f = rng.normal(0.0, 1.0, (t.size, 3)) + [3.0, -2.0, -4.3]
    f[:, 2] += 3.0 * np.sin(2 * np.pi * 0.5 * t)  # the tool's weight turning with the wrist
    z = np.c_[0.03 + rng.normal(0, 5e-4, t.size), rng.normal(0, 5e-4, t.size)]
    starts = np.linspace(2.0, t[-1] - 2.0, blows)
    for t0 in starts:
        i0 = int(np.searchsorted(t, t0))
        k = int(0.03 * rate_hz)
        pulse = 100.0 * np.sin(np.pi * np.arange(k) / k)
        f[i0 : i0 + k, 0] -= pulse
        z[i0 + k // 2 + int(0.07 * rate_hz) : i0 + int(0.4 * rate_hz), 0] -= 0.02
    return t, f, z


def bench_arrays(minutes: float, rate_hz: float, blows: int) -> None:
    t, f, z = synthetic(minutes, rate_hz, blows)
    poly = np.array([[-0.1, -0.2], [0.15, -0.2], [0.15, 0.2], [-0.1, 0.2]])
    t0 = time.perf_counter()
    rep = analyze_arrays(t, f, zmp_xy=z, polygon=poly)
    dt = time.perf_counter() - t0
    assert len(rep.impacts) == blows, (len(rep.impacts), blows)
    print(
        f"analyze_arrays: {t.size:,} samples ({minutes:g} min at {rate_hz:g} Hz), {blows} impacts: "
        f"{dt:.3f} s = {t.size / dt / 1e6:.2f} M samples/s ({dt / blows * 1e3:.2f} ms per impact incl. ZMP)"
    )


def bench_robot(seconds: float, rate_hz: float) -> None:
    from impactlog.robot import load_robot

    robot = load_robot()
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    t_ns = np.round(t * names.NS_PER_S).astype(np.int64)
    q = np.tile(robot.half_sitting(), (t.size, 1))
    arm = robot.joint_index(["RARM_JOINT0", "RARM_JOINT3"])
    q[:, arm] += 0.5 * np.sin(2 * np.pi * 0.5 * t)[:, None]
    rng = np.random.default_rng(1)
    w = np.c_[rng.normal(0, 1, (t.size, 3)), np.zeros((t.size, 3))]
    feet = np.tile([0.0, 0.0, robot.mass * names.GRAVITY / 2, 0.0, 0.0, 0.0], (t.size, 1))
    sigs = [
        Signal.canonical(names.Q, t_ns, q, robot.joint_names),
        Signal.canonical(names.wrench("rhsensor"), t_ns, w, names.WRENCH_COLUMNS, frame="rhsensor"),
    ]
    sigs += [Signal.canonical(names.wrench(s), t_ns, feet, names.WRENCH_COLUMNS, frame=s) for s in names.FOOT_SENSORS]
    trial = Trial(signals={s.name: s for s in sigs}, robot=robot.name)
    t0 = time.perf_counter()
    rep = analyze_trial(trial, robot=robot)
    dt = time.perf_counter() - t0
    print(
        f"analyze_trial with the robot (world force, tool speed x2 filters, foot ZMP, polygon): {t.size:,} "
        f"samples ({seconds:g} s at {rate_hz:g} Hz): {dt:.3f} s = {t.size / dt / 1e3:.1f} k samples/s "
        f"({len(rep.impacts)} impacts)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--blows", type=int, default=100)
    ap.add_argument("--robot-seconds", type=float, default=60.0)
    args = ap.parse_args()
    bench_arrays(args.minutes, args.rate, args.blows)
    bench_robot(args.robot_seconds, 200.0)


if __name__ == "__main__":
    main()
