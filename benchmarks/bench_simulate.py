"""Benchmark: simulated seconds per wall-clock second for the nailing scene at 1 kHz physics.

Run: ``.venv/bin/python benchmarks/bench_simulate.py [--blows N]``. Prints the load, the model build time,
the raw ``mj_step`` rate of the scene, and the whole ``simulate`` call (schedule, stepping with servo
references, the stabilizer and the contact detector every 5 ms, self-collision checks, sensor capture
every step, recording at 200 Hz, ZMP, events) in simulated s per wall s, with the stabilizer on and off.
The target (issue 18): the nailing scene with the stabilizer at 1 kHz physics >= 5x real time.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from impactlog.robot import load_robot
from impactlog.simulate import NailScene, SimulationOptions, build_model, load_motion, simple_blow, simulate


def main() -> None:
    """Time the pieces and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--blows", type=int, default=5)
    args = ap.parse_args()
    print(f"load average before: {Path('/proc/loadavg').read_text().split()[:3]} on {os.cpu_count()} cores")
    robot = load_robot()
    blow = simple_blow(robot)
    scene = NailScene(nail_point=blow.nail_point)

    t0 = time.perf_counter()
    sim = build_model(robot, scene, timestep_s=0.001)
    t_build = time.perf_counter() - t0
    print(
        f"model: nq {sim.model.nq}, nv {sim.model.nv}, nu {sim.model.nu}, ngeom {sim.model.ngeom}, "
        f"nsensordata {sim.model.nsensordata}; built in {t_build * 1e3:.0f} ms"
    )

    q = robot.half_sitting()
    from impactlog.kinematics import base_from_feet

    d = sim.make_data(q, base_from_feet(robot, q[None])[0])
    n = 5000
    t0 = time.perf_counter()
    mujoco.mj_step(sim.model, d, nstep=n)
    raw = time.perf_counter() - t0
    print(f"raw mj_step (standing, C loop): {n / raw:,.0f} steps/s = {n * 0.001 / raw:.1f}x real time")

    for stabilizer, mode in ((True, "timed"), (True, "on_contact"), (False, "timed")):
        opts = SimulationOptions(
            blows=args.blows, rate_hz=200.0, timestep_s=0.001, seed=0, stabilizer=stabilizer, swing_back=mode
        )
        runs, cpu = [], []
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            trial = simulate(robot, blow.motion, scene=scene, options=opts, sim=sim)
            runs.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        wall = float(np.median(runs))
        sim_s = trial.duration_s + 0.2  # + the unrecorded pre-roll
        ev = trial["events"]
        n_imp = int(np.sum(ev.column("code") == 1))
        depth = float(trial["nail_depth"].values[-1, 0])
        print(
            f"simulate(), stabilizer {'on ' if stabilizer else 'off'}, swing-back {mode}: {args.blows} blows, "
            f"{sim_s:.2f} simulated s (1 kHz physics, 200 Hz recording) in {wall:.3f} s wall (median of 3, "
            f"best {min(runs):.3f}) = {sim_s / wall:.1f}x real time (best {sim_s / min(runs):.1f}x); {n_imp} "
            f"impacts, nail driven {depth * 1e3:.2f} mm; CPU {float(np.median(cpu)):.3f} s = "
            f"{sim_s / float(np.median(cpu)):.1f}x real time per CPU-second (what one free core gives)"
        )
    opts = SimulationOptions(blows=args.blows, rate_hz=200.0, timestep_s=0.001, seed=0)
    t0 = time.perf_counter()
    simulate(robot, blow.motion, scene=scene, options=opts)
    full = time.perf_counter() - t0
    print(f"simulate() including the model build: {full:.3f} s = {sim_s / full:.1f}x real time")

    task = Path(__file__).resolve().parents[1] / "examples" / "nailing.toml"
    if task.is_file():
        inp = load_motion(task, robot=robot)
        t0 = time.perf_counter()
        trial = simulate(robot, inp.motion, scene=inp.scene, options=opts)
        wall = time.perf_counter() - t0
        sim_s = trial.duration_s + 0.2
        print(
            f"designed task examples/nailing.toml, {args.blows} blows: {sim_s:.2f} simulated s in {wall:.3f} s "
            f"wall (model build included) = {sim_s / wall:.1f}x real time"
        )
    print(f"load average after: {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
