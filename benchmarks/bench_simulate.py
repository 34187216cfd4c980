"""Benchmark: ``impactlog simulate`` end to end (wall clock of the whole command) and its inner loop.

Run: ``.venv/bin/python benchmarks/bench_simulate.py [--blows 5] [--repeat 3] [--baseline-exe EXE]``.

The target (issues 18 and 22): the nailing scene (``examples/nailing.toml``) with the stabilizer at 1 kHz
physics >= 5x real time on the 2-core machine, as the wall clock of the whole command a user runs
(interpreter start, imports, the design, the model build, the run, writing the trial).

1. **Whole command**, in alternated pairs: this tree's ``impactlog simulate TASK -o OUT --blows N --quiet``
   with the design cache warm (an unchanged task: the design is read from the cache, keyed by the task
   file's content), the same with a cold cache (the task designed in the run), and, with ``--baseline-exe``,
   another tree's ``impactlog`` executable on the same task (e.g. ``/work/main/.venv/bin/impactlog`` before a
   change) with its own warm cache. Each run: wall clock, CPU (user + sys of the child), the simulated time
   the command printed, and the load (``/proc/loadavg``, 1-minute) just before it.
2. **Inner loop** in this process: ``simulate()`` alone (stabilizer on/off, swing-back timed/on-contact; the
   model build excluded), and the raw ``mj_step`` rate of the scene standing (the C loop's ceiling).

Real time = simulated seconds (the recorded trial's duration, as the command prints it) / wall seconds.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIMULATED = re.compile(r"simulated ([0-9.]+) s in ([0-9.]+) s")


def load1() -> float:
    """The 1-minute load average."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def run_command(exe: list[str], task: Path, blows: int, cache: Path, out: Path, cwd: Path) -> dict[str, float]:
    """One whole ``simulate`` command: wall, CPU of the child, simulated s, the command's own loop time, load."""
    env = dict(os.environ, IMPACTLOG_CACHE_DIR=str(cache))
    load = load1()
    before = os.times()
    t0 = time.perf_counter()
    res = subprocess.run(
        [*exe, "simulate", str(task), "-o", str(out), "--blows", str(blows), "--quiet"],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    after = os.times()
    if res.returncode != 0:
        sys.exit(f"{' '.join(exe)} simulate failed ({res.returncode}):\n{res.stderr[-2000:]}")
    m = SIMULATED.search(res.stdout)
    if m is None:
        sys.exit(f"{' '.join(exe)} simulate printed no 'simulated S s in W s' line:\n{res.stdout[-2000:]}")
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return {"wall": wall, "cpu": cpu, "sim": float(m.group(1)), "loop": float(m.group(2)), "load": load}


def summary(name: str, runs: list[dict[str, float]]) -> str:
    """One table row: medians and ranges over the runs."""
    wall = [r["wall"] for r in runs]
    cpu = [r["cpu"] for r in runs]
    sim = runs[0]["sim"]
    loads = [r["load"] for r in runs]
    xs = sorted(sim / w for w in wall)
    return (
        f"| {name} | {len(runs)} | {statistics.median(wall):.2f} ({min(wall):.2f}-{max(wall):.2f}) | "
        f"{statistics.median(cpu):.2f} | {sim / statistics.median(wall):.1f}x ({xs[0]:.1f}-{xs[-1]:.1f}) | "
        f"{sim / statistics.median(cpu):.1f}x | {statistics.median(r['loop'] for r in runs):.2f} | "
        f"{min(loads):.1f}-{max(loads):.1f} |"
    )


def whole_command(args: argparse.Namespace) -> None:
    """Part 1: the whole command, alternated."""
    task = (ROOT / "examples" / "nailing.toml") if args.task is None else Path(args.task).resolve()
    ours = [sys.executable, "-m", "impactlog"]
    rows: dict[str, list[dict[str, float]]] = {"this tree, design cache warm": [], "this tree, cache cold": []}
    base_exe = [args.baseline_exe] if args.baseline_exe else None
    if base_exe:
        rows[f"baseline {args.baseline_exe}, warm"] = []
    with tempfile.TemporaryDirectory(prefix="bench_simulate_") as tmp:
        tmpd = Path(tmp)
        warm, warm_base = tmpd / "cache", tmpd / "cache_base"
        # fill the warm caches once (not timed)
        run_command(ours, task, args.blows, warm, tmpd / "out", ROOT)
        if base_exe:
            # the baseline runs from its own folder so its interpreter imports its own tree
            run_command(base_exe, task, args.blows, warm_base, tmpd / "out_b", Path(args.baseline_exe).parents[2])
        for k in range(args.repeat):
            rows["this tree, design cache warm"].append(run_command(ours, task, args.blows, warm, tmpd / "o", ROOT))
            if base_exe:
                exe_root = Path(args.baseline_exe).parents[2]
                rows[f"baseline {args.baseline_exe}, warm"].append(
                    run_command(base_exe, task, args.blows, warm_base, tmpd / "ob", exe_root)
                )
            cold = tmpd / f"cold{k}"
            rows["this tree, cache cold"].append(run_command(ours, task, args.blows, cold, tmpd / "oc", ROOT))
    print(f"\n## Whole command: impactlog simulate {task.name} --blows {args.blows} --quiet (alternated)\n")
    print("| run | n | wall s median (range) | CPU s | real time (wall) | per CPU-s | loop s | load |")
    print("|---|---|---|---|---|---|---|---|")
    for name, runs in rows.items():
        print(summary(name, runs))
    print("\n(real time = simulated s / wall s; 'loop s' = the simulation loop's own time as the command prints it)")


def inner_loop(args: argparse.Namespace) -> None:
    """Part 2: simulate() in-process and the raw mj_step rate."""
    import mujoco

    from impactlog.kinematics import base_from_feet
    from impactlog.simulate import SimulationOptions, build_model, simulate
    from impactlog.simulate.outputs import load_motion

    task = (ROOT / "examples" / "nailing.toml") if args.task is None else Path(args.task).resolve()
    inp = load_motion(task)
    robot = inp.robot
    assert robot is not None
    t0 = time.perf_counter()
    sim = build_model(robot, inp.scene, timestep_s=0.001)
    t_build = time.perf_counter() - t0
    print(f"\n## Inner loop (in this process, model built once in {t_build * 1e3:.0f} ms)\n")
    print("| what | wall s | CPU s | real time (wall) | per CPU-s | load |")
    print("|---|---|---|---|---|---|")
    q = robot.half_sitting()
    d = sim.make_data(q, base_from_feet(robot, q[None])[0])
    n = 5000
    load, t0, c0 = load1(), time.perf_counter(), time.process_time()
    mujoco.mj_step(sim.model, d, nstep=n)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(
        f"| raw mj_step, standing ({n} steps, C loop) | {wall:.3f} | {cpu:.3f} | {n * 1e-3 / wall:.1f}x | "
        f"{n * 1e-3 / cpu:.1f}x | {load:.1f} |"
    )
    for stabilizer, mode in ((True, "timed"), (True, "on_contact"), (False, "timed")):
        opts = SimulationOptions(blows=args.blows, seed=0, stabilizer=stabilizer, swing_back=mode, progress=False)
        load, t0, c0 = load1(), time.perf_counter(), time.process_time()
        trial = simulate(robot, inp.motion, scene=inp.scene, options=opts, sim=sim)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        sim_s = trial.duration_s
        print(
            f"| simulate(), stabilizer {'on' if stabilizer else 'off'}, swing-back {mode} ({sim_s:.2f} sim s) | "
            f"{wall:.3f} | {cpu:.3f} | {sim_s / wall:.1f}x | {sim_s / cpu:.1f}x | {load:.1f} |"
        )


def main() -> None:
    """Run both parts and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--blows", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=3, help="alternated runs of each whole command (default 3)")
    ap.add_argument("--task", default=None, help="task file (default examples/nailing.toml)")
    ap.add_argument(
        "--baseline-exe",
        default=None,
        metavar="EXE",
        help="another tree's impactlog executable to time beside this one (e.g. /work/main/.venv/bin/impactlog)",
    )
    ap.add_argument("--no-inner", action="store_true", help="only the whole command")
    args = ap.parse_args()
    print(f"load average before: {Path('/proc/loadavg').read_text().split()[:3]} on {os.cpu_count()} cores")
    whole_command(args)
    if not args.no_inner:
        inner_loop(args)
    print(f"\nload average after: {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
