"""Benchmark: the cost of one optimisation evaluation, by stage, and a whole run with --jobs.

Run: ``.venv/bin/python benchmarks/bench_optimize.py [--task examples/nailing_optimize.toml]
[--samples 12] [--budget 200] [--jobs 2] [--skip-run]``.

1. One evaluation (design + 1-blow simulation + analysis + checks) on ``--samples`` candidates drawn
   uniformly in the task's bounds (seeded): CPU seconds of each stage (median, max), the designer's
   self-collision check separately, and ``Evaluator.evaluate`` as a whole. Targets: <= 1 CPU-s.
2. ``optimize`` with ``--budget`` evaluations on ``--jobs`` local processes (``--start-method``: fork,
   the default, or forkserver): wall time, CPU of this process and of the workers (their evaluations
   and the rest: start-up, IPC), evaluations per second. Target: 200 evaluations in <= 5 minutes
   with 2 jobs.

The machine's load (``/proc/loadavg``) is printed before and after: on a shared box the wall times
move with it, the CPU times much less.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    p = Path("/proc/loadavg")
    return " ".join(p.read_text().split()[:3]) if p.exists() else "?"


def stages(task_path: Path, samples: int) -> None:
    """CPU per stage over ``samples`` candidates."""
    from impactlog.analysis import analyze_trial
    from impactlog.design import design
    from impactlog.optimize import Evaluator, apply_variables, load_problem
    from impactlog.simulate import SimulationOptions, self_collision_pairs, simulate

    prob = load_problem(task_path)
    ev = Evaluator(prob)
    rng = np.random.default_rng(0)
    bounds = prob.spec.variables
    cands = [ev.initial_values()] + [
        {b.name: float(rng.uniform(b.lower, b.upper)) for b in bounds} for _ in range(samples - 1)
    ]
    ev.evaluate(cands[0])  # warm: imports, the collision pair cache (once per process)
    rows: dict[str, list[float]] = {k: [] for k in ("design", "design_no_collision", "simulate", "analyze", "evaluate")}
    feasible = 0
    for v in cands:
        task, _ = apply_variables(ev.task, v)
        c = time.process_time()
        try:
            d = design(task, robot=ev.robot, collision_pairs=self_collision_pairs)
        except Exception:  # noqa: BLE001 (a refused candidate: counted by evaluate below)
            d = None
        rows["design"].append(time.process_time() - c)
        c = time.process_time()
        try:
            design(replace(task, checks=replace(task.checks, self_collision=False)), robot=ev.robot)
        except Exception:  # noqa: BLE001
            pass
        rows["design_no_collision"].append(time.process_time() - c)
        if d is not None:
            sim = prob.spec.simulation
            t_start = float(d.trial.meta["impact_start_s"])
            opts = SimulationOptions(blows=sim.blows, settle_s=sim.settle_s, tail_s=0.0, noise=False, start_s=t_start)
            c = time.process_time()
            try:
                tr = simulate(ev.robot, d.trial, scene=ev.scene, options=opts, sim=ev.sim)
            except Exception:  # noqa: BLE001 (a fall)
                tr = None
            rows["simulate"].append(time.process_time() - c)
            if tr is not None:
                c = time.process_time()
                analyze_trial(tr, robot=ev.robot)
                rows["analyze"].append(time.process_time() - c)
        c = time.process_time()
        e = ev.evaluate(v)
        rows["evaluate"].append(time.process_time() - c)
        feasible += e.feasible
    print(f"one evaluation, {len(cands)} candidates in the bounds of {task_path.name} ({feasible} feasible):")
    for k, xs in rows.items():
        if xs:
            print(f"  {k:<20} CPU median {np.median(xs):.3f} s, max {max(xs):.3f} s  (n = {len(xs)})")
    print(f"  load {load()}")


def whole_run(task_path: Path, budget: int, jobs: int, start_method: str | None) -> None:
    """``optimize`` with ``budget`` evaluations on ``jobs`` processes."""
    import resource

    from impactlog.optimize import ProcessExecutor, load_problem, make_executor, optimize

    prob = load_problem(task_path)
    with tempfile.TemporaryDirectory(prefix="bench-optimize-") as tmp:
        c_self = time.process_time()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        ex = ProcessExecutor(jobs, start_method=start_method) if jobs > 1 else make_executor(jobs=1)
        with ex:
            res = optimize(prob, Path(tmp) / "run", budget=budget, executor=ex, progress=False)
        wall = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers, reaped by the executor's close
        main_cpu = time.process_time() - c_self
        workers_cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    recs = res.records
    per = [r.evaluation.cpu_s for r in recs if r.kind == "cma"]
    n_feas = sum(r.evaluation.feasible for r in recs)
    b = res.best.evaluation
    method = f" ({getattr(ex, 'start_method', 'in process')})"
    print(
        f"optimize {task_path.name}: {len(recs)} evaluations ({n_feas} feasible) on {res.executor}{method} in "
        f"{wall:.1f} s wall ({len(recs) / wall:.2f} eval/s)"
    )
    print(
        f"  CPU: this process {main_cpu:.1f} s (the initial design, CMA-ES, the table), workers {workers_cpu:.1f} s "
        f"(of which their evaluations {sum(per):.1f} s); in all {main_cpu + workers_cpu:.1f} CPU-s = "
        f"{(main_cpu + workers_cpu) / jobs:.0f} s on {jobs} idle cores"
    )
    print(f"  CPU per candidate evaluation: median {np.median(per):.3f} s, max {max(per):.3f} s")
    print(f"  stopped: {res.stopped}")
    print(
        f"  best #{res.best.eval_id}: {prob.spec.objective_text()} = {b.objective:.6g} "
        f"(initial {res.initial.evaluation.objective:.6g}, feasible {res.initial.evaluation.feasible}); "
        + ", ".join(f"{k} = {v:.4g}" for k, v in b.applied.items())
    )
    print(f"  load {load()}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", type=Path, default=REPO / "examples" / "nailing_optimize.toml")
    ap.add_argument("--samples", type=int, default=12)
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--skip-run", action="store_true", help="only the per-evaluation figures")
    ap.add_argument("--skip-stages", action="store_true", help="only the whole run")
    ap.add_argument("--start-method", choices=("fork", "forkserver"), default=None, help="of the --jobs workers")
    args = ap.parse_args()
    print(f"load {load()}")
    if not args.skip_stages:
        stages(args.task, args.samples)
    if not args.skip_run:
        whole_run(args.task, args.budget, args.jobs, args.start_method)


if __name__ == "__main__":
    main()
