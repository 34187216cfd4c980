"""Benchmark: the CPU cost of one optimisation evaluation (feasible and infeasible candidates apart) and
of a whole run with --jobs, for this tree and, side by side in the same run, a baseline tree.

Run: ``.venv/bin/python benchmarks/bench_optimize.py [--task examples/nailing_optimize.toml]
[--samples 24] [--budget 200] [--jobs 2] [--rounds 2] [--baseline-rev 8a4262a | --baseline DIR]
[--skip-run] [--skip-stages]``.

1. One evaluation (``Evaluator.evaluate``: design + 1-blow simulation + analysis + checks) on
   ``--samples`` candidates drawn uniformly in the task's bounds (seeded, the same in both trees), each
   designed afresh: CPU seconds per candidate, the median and max of the feasible ones and of the
   infeasible ones apart (an infeasible one stops at the stage that rejects it), and of the stages
   (design, its self-collision-free variant, simulation, analysis). Target: every evaluation <= 1 CPU-s.
2. ``optimize`` with ``--budget`` evaluations on ``--jobs`` local processes (fork): wall time, CPU of the
   main process and of the workers, and the CPU of each evaluation as the run recorded it (its
   ``cpu_s`` column: workers sharing the cores), median and max, feasible and infeasible apart. Target:
   200 evaluations in <= 5 minutes with 2 jobs.

Each measurement runs in a fresh process of this interpreter with the measured tree first on
``PYTHONPATH``; with a baseline the two trees alternate (``--rounds`` times, the order swapped each
round), so that both see the same load. ``--baseline-rev REV`` makes a temporary git worktree of this
repository at REV (removed at the end); ``--baseline DIR`` uses a checkout already there. The machine's
load (``/proc/loadavg``) is printed before and after each measurement: on a shared box the wall times
move with it, the CPU times much less.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    p = Path("/proc/loadavg")
    return " ".join(p.read_text().split()[:3]) if p.exists() else "?"


# --- measurements (in a worker process, on the tree first on sys.path) -----------------------------------


def measure_stages(task_path: Path, samples: int) -> dict:
    """CPU per candidate (whole evaluation and stages) over ``samples`` seeded candidates."""
    from dataclasses import replace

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
    ev.evaluate(cands[0])  # warm: imports, compiled kernels, the per-robot tables
    out: dict = {"evaluations": [], "stages": {k: [] for k in ("design", "design_no_collision", "simulate", "analyze")}}
    for v in cands:
        ev._designs.clear()  # every candidate designed afresh
        e = ev.evaluate(v)
        out["evaluations"].append({"cpu_s": e.cpu_s, "feasible": bool(e.feasible), "stage": e.stage})
        task, _ = apply_variables(ev.task, v)
        c = time.process_time()
        try:
            d = design(task, robot=ev.robot, collision_pairs=self_collision_pairs)
        except Exception:  # noqa: BLE001 (a refused candidate)
            d = None
        out["stages"]["design"].append(time.process_time() - c)
        c = time.process_time()
        try:
            design(replace(task, checks=replace(task.checks, self_collision=False)), robot=ev.robot)
        except Exception:  # noqa: BLE001
            pass
        out["stages"]["design_no_collision"].append(time.process_time() - c)
        if d is not None:
            sim = prob.spec.simulation
            opts = SimulationOptions(
                blows=sim.blows,
                settle_s=sim.settle_s,
                tail_s=0.0,
                noise=False,
                start_s=float(d.trial.meta["impact_start_s"]),
            )
            c = time.process_time()
            try:
                tr = simulate(ev.robot, d.trial, scene=ev.scene, options=opts, sim=ev.sim)
            except Exception:  # noqa: BLE001 (a fall)
                tr = None
            out["stages"]["simulate"].append(time.process_time() - c)
            if tr is not None:
                c = time.process_time()
                analyze_trial(tr, robot=ev.robot)
                out["stages"]["analyze"].append(time.process_time() - c)
    return out


def measure_run(task_path: Path, budget: int, jobs: int) -> dict:
    """``optimize`` with ``budget`` evaluations on ``jobs`` processes."""
    import resource

    from impactlog.optimize import ProcessExecutor, load_problem, make_executor, optimize

    prob = load_problem(task_path)
    with tempfile.TemporaryDirectory(prefix="bench-optimize-") as tmp:
        c_self = time.process_time()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        ex = ProcessExecutor(jobs) if jobs > 1 else make_executor(jobs=1)
        with ex:
            res = optimize(prob, Path(tmp) / "run", budget=budget, executor=ex, progress=False)
        wall = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers, reaped by the executor's close
        main_cpu = time.process_time() - c_self
    recs = [r for r in res.records if r.kind == "cma"]
    return {
        "wall_s": wall,
        "main_cpu_s": main_cpu,
        "workers_cpu_s": (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime),
        "evaluations": [{"cpu_s": r.evaluation.cpu_s, "feasible": bool(r.evaluation.feasible)} for r in recs],
        "n": len(res.records),
        "feasible": sum(bool(r.evaluation.feasible) for r in res.records),
        "best": f"#{res.best.eval_id} {prob.spec.objective_text()} = {res.best.evaluation.objective:.6g} "
        f"(initial {res.initial.evaluation.objective:.6g})",
    }


# --- the driver -------------------------------------------------------------------------------------------


def _in_tree(tree: Path, what: str, args: argparse.Namespace) -> dict:
    """Run ``what`` (stages / run) in a fresh process on ``tree``; its JSON result, with the load."""
    env = dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", what, "--task", str(args.task)]
    cmd += ["--samples", str(args.samples), "--budget", str(args.budget), "--jobs", str(args.jobs)]
    before = load()
    p = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise SystemExit(f"bench_optimize: the {what} measurement failed on {tree}:\n{p.stderr[-3000:]}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["load"] = f"{before} -> {load()}"
    return out


def _split(evals: list[dict]) -> str:
    parts = []
    for name, want in (("feasible", True), ("infeasible", False)):
        xs = [e["cpu_s"] for e in evals if e["feasible"] == want]
        parts.append(f"{name} {len(xs)}: median {np.median(xs):.3f}, max {max(xs):.3f}" if xs else f"{name} 0: -")
    allx = [e["cpu_s"] for e in evals]
    over = sum(x > 1.0 for x in allx)
    return "; ".join(parts) + f"; all: median {np.median(allx):.3f}, max {max(allx):.3f}, over 1 CPU-s: {over}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", type=Path, default=REPO / "examples" / "nailing_optimize.toml")
    ap.add_argument("--samples", type=int, default=24)
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2, help="alternations of this tree and the baseline")
    ap.add_argument("--baseline", type=Path, default=None, help="a checkout of the tree to compare with")
    ap.add_argument("--baseline-rev", default=None, help="make a temporary git worktree at this revision")
    ap.add_argument("--skip-run", action="store_true", help="only the per-evaluation figures")
    ap.add_argument("--skip-stages", action="store_true", help="only the whole run")
    ap.add_argument("--worker", choices=("stages", "run"), default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.task = args.task.resolve()
    if args.worker == "stages":
        print(json.dumps(measure_stages(args.task, args.samples)))
        return
    if args.worker == "run":
        print(json.dumps(measure_run(args.task, args.budget, args.jobs)))
        return
    made = None
    trees = {"this tree": REPO}
    if args.baseline_rev:
        made = Path(tempfile.mkdtemp(prefix="bench-optimize-base-")) / "tree"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(made), args.baseline_rev], check=True
        )
        trees[f"baseline {args.baseline_rev}"] = made
    elif args.baseline:
        trees[f"baseline {args.baseline}"] = args.baseline.resolve()
    try:
        print(f"load {load()}; task {args.task.name}; trees: " + ", ".join(f"{k} = {v}" for k, v in trees.items()))
        names_ = list(trees)
        for what, skip in (("stages", args.skip_stages), ("run", args.skip_run)):
            if skip:
                continue
            results: dict[str, list[dict]] = {k: [] for k in names_}
            for r in range(args.rounds if len(names_) > 1 else 1):
                for k in names_ if r % 2 == 0 else names_[::-1]:
                    res = _in_tree(trees[k], what, args)
                    results[k].append(res)
                    if what == "stages":
                        print(f"[{what}, round {r + 1}] {k}: {_split(res['evaluations'])}  (load {res['load']})")
                    else:
                        print(
                            f"[{what}, round {r + 1}] {k}: {res['n']} evaluations ({res['feasible']} feasible) in "
                            f"{res['wall_s']:.1f} s wall, CPU main {res['main_cpu_s']:.1f} + workers "
                            f"{res['workers_cpu_s']:.1f} s; per evaluation in the run: {_split(res['evaluations'])}; "
                            f"best {res['best']}  (load {res['load']})"
                        )
            print(f"--- {what}: every round together")
            for k in names_:
                evals = [e for res in results[k] for e in res["evaluations"]]
                line = f"  {k:<28} per evaluation: {_split(evals)}"
                if what == "stages":
                    st = {s: [x for res in results[k] for x in res["stages"][s]] for s in results[k][0]["stages"]}
                    line += "\n" + "".join(
                        f"  {'':<28}   {s:<20} median {np.median(xs):.3f}, max {max(xs):.3f} (n = {len(xs)})\n"
                        for s, xs in st.items()
                        if xs
                    ).rstrip("\n")
                else:
                    walls = ", ".join(f"{res['wall_s']:.1f}" for res in results[k])
                    line += f"; wall {walls} s"
                print(line)
        print(f"load {load()}")
    finally:
        if made is not None:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(made)], check=False)


if __name__ == "__main__":
    main()
