"""``impactlog optimize TASK.toml -o DIR [--budget N] [--jobs J] [--resume] [--cluster ADDRESS]``: optimise an
impact motion with the simulator in the loop.

The task's ``[optimize]`` table names the objective, the variables with their bounds and the
constraints (docs/optimize.md). Every evaluation (design + simulated blows + analysis) is appended to
``DIR/evaluations.parquet``; at the end ``DIR`` holds ``report.md`` (with ``convergence.png``), the best
motion in every export format (``DIR/best/``), its simulated blow (``best_blow.trial``) and a Rerun
recording of it with the initial design as the ghost (``best_blow.rrd``).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog optimize`` (its parser, help line and description: ``impactlog.cli``)."""
    p.add_argument("task", metavar="TASK.toml", help="a task file with an [optimize] table")
    p.add_argument("-o", "--out", metavar="DIR", required=True, help="the run's directory")
    p.add_argument("--budget", type=int, default=None, metavar="N",
                   help="evaluations in all, the initial design's included (default: optimize.budget)")  # fmt: skip
    p.add_argument("--jobs", type=int, default=1, metavar="J", help="local worker processes (default 1)")
    p.add_argument("--cluster", default=None, metavar="ADDRESS",
                   help="evaluate on a Dask cluster: scheduler address (tcp://host:8786) or file (.json)")  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue the run in DIR without evaluating again")
    p.add_argument("--no-rrd", action="store_true", help="do not write the Rerun recording")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Optimise, write the outputs, print a summary."""
    # the library when the command runs, not for `--help`: impactlog.optimize (~1.2 s, and the simulator)
    from impactlog.optimize import load_problem, make_executor, optimize, write_report

    problem = load_problem(args.task)
    with make_executor(jobs=args.jobs, cluster=args.cluster) as ex:
        result = optimize(
            problem,
            args.out,
            budget=args.budget,
            executor=ex,
            resume=args.resume,
            progress=False if args.quiet else None,
        )
    files = write_report(result, rrd=not args.no_rrd)
    b, i = result.best.evaluation, result.initial.evaluation
    n_feas = sum(r.evaluation.feasible for r in result.records)
    print(
        f"{len(result.records)} evaluations ({n_feas} feasible; {result.evaluated} run now on {result.executor}, "
        f"{result.wall_s:.1f} s); stopped: {result.stopped}"
    )
    print(
        f"best #{result.best.eval_id}: {problem.spec.objective_text()} = {b.objective:.6g} "
        f"(initial {i.objective:.6g}{'' if i.feasible else ', infeasible: ' + i.reason.split(';')[0]})"
    )
    print("  " + ", ".join(f"{k} = {v:.6g}" for k, v in b.applied.items()))
    for n in files.notes + result.notes:
        print(f"note: {n}")
    for name, why in files.skipped.items():
        print(f"skipped {name}: {why}", file=sys.stderr)
    print(f"wrote {result.table_path}")
    print(f"wrote {files.report}")
    return 0
