"""Impact motions optimised with the simulator in the loop (``impactlog optimize``).

- ``spec``: the task's ``[optimize]`` table (objective, variables with bounds, constraints, settings).
- ``variables``: the search variables and how their values become a task.
- ``evaluation``: one candidate = design + simulate N blows + analyse (the only coupling to them).
- ``constraints``: the feasibility checks, each with a value and a normalised violation.
- ``executors``: where evaluations run (this process, local processes, a Dask cluster).
- ``optimizer``: the CMA-ES loop with feasibility ranking, resume.
- ``table``: the evaluations table (Parquet).
- ``report``: report.md, convergence plot, the best's exports, the Rerun recording.

>>> from impactlog.optimize import load_problem, optimize, write_report
>>> result = optimize(load_problem("examples/nailing_optimize.toml"), "opt/", budget=40)
>>> result.best.evaluation.objective, result.best.evaluation.values
>>> write_report(result)
"""

from __future__ import annotations

from impactlog.optimize.evaluation import Evaluation, Evaluator
from impactlog.optimize.executors import DaskExecutor, Executor, ProcessExecutor, make_executor
from impactlog.optimize.optimizer import OptimizeResult, optimize
from impactlog.optimize.report import write_report
from impactlog.optimize.spec import Bound, Constraints, OptimizeSpec, Problem, load_problem, parse_spec
from impactlog.optimize.table import Record, read_evaluations
from impactlog.optimize.variables import VARIABLES, apply_variables

__all__ = [
    "VARIABLES",
    "Bound",
    "Constraints",
    "DaskExecutor",
    "Evaluation",
    "Evaluator",
    "Executor",
    "OptimizeResult",
    "OptimizeSpec",
    "Problem",
    "ProcessExecutor",
    "Record",
    "apply_variables",
    "load_problem",
    "make_executor",
    "optimize",
    "parse_spec",
    "read_evaluations",
    "write_report",
]
