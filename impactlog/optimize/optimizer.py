"""The search: CMA-ES (``cma``) over the variables, constraints by feasibility rules, every evaluation kept.

1. The initial design (the task's own values) is evaluation 1, measured in full (simulated even when
   the designer's checks reject it), as the reference of the report.
2. CMA-ES works on the variables scaled to [0, 1] by their bounds (``cma``'s bound handling keeps
   every candidate inside), starting at the initial values (clipped into the bounds) with step
   ``sigma0``, population ``population`` (0: CMA-ES's default 4 + 3 ln n), seeded.
3. Each generation is evaluated in parallel on the executor; the candidates are then ranked by
   Deb's feasibility rules, and CMA-ES is told the ranks (it only ever uses the ranking): every
   feasible candidate before every infeasible one, feasible ones by objective, infeasible ones by
   their normalised constraint violation (the designer refused or the robot fell: last). So an
   infeasible design is never "best", and no penalty weight is tuned.
4. Every finished evaluation is appended to the table. ``resume=True`` replays the search from the
   seed: a candidate already in the table is taken from it (checked to be the same point) instead of
   evaluated, so a resumed run is the run that would have happened without the interruption.

The best design is the feasible one with the best objective (ties: the earlier one). None feasible
after the budget: ``OptimizeError`` with the reasons counted (the table stays for inspection).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from impactlog.errors import OptimizeError
from impactlog.optimize.evaluation import Evaluation, evaluator_for
from impactlog.optimize.executors import Executor
from impactlog.optimize.spec import Problem
from impactlog.optimize.table import TABLE_NAME, EvaluationTable, Record

RUN_FILE = "optimize.json"
"""The run's description in DIR: fingerprint, spec, task path (written at the start)."""
SEED_OFFSET = 1
"""CMA-ES is seeded with ``seed + 1``: ``cma`` reads seed 0 as "seed from the clock"."""
MATCH_ATOL = 1e-12
"""A resumed candidate must equal the table's to this (scaled) tolerance."""


@dataclass
class OptimizeResult:
    """What a run found.

    Attributes:
        problem: the problem.
        out_dir: the run's directory.
        records: every evaluation, by ``eval_id``.
        initial: the initial design's record.
        best: the best feasible record.
        evaluated: evaluations run by this call (the others came from the table).
        stopped: why the search ended (``budget``, or CMA-ES's termination criteria).
        wall_s: duration of this call [s].
        executor: where the evaluations ran.
    """

    problem: Problem
    out_dir: Path
    records: list[Record]
    initial: Record
    best: Record
    evaluated: int
    stopped: str
    wall_s: float
    executor: str
    notes: list[str] = field(default_factory=list)

    @property
    def table_path(self) -> Path:
        """The evaluations table."""
        return self.out_dir / TABLE_NAME


def better(problem: Problem, a: float, b: float) -> bool:
    """Objective ``a`` is strictly better than ``b`` for the problem's sense."""
    return a > b if problem.spec.sense == "maximize" else a < b


def rank_key(problem: Problem, ev: Evaluation) -> tuple[int, float]:
    """Deb's feasibility rules as a sort key (smaller is better)."""
    if ev.feasible:
        return (0, -ev.objective if problem.spec.sense == "maximize" else ev.objective)
    return (1, ev.violation if not math.isnan(ev.violation) else math.inf)


def in_bounds(problem: Problem, values: dict[str, float]) -> bool:
    """Every variable inside its bounds."""
    return all(b.lower <= values[b.name] <= b.upper for b in problem.spec.variables)


def best_record(problem: Problem, records: list[Record]) -> Record | None:
    """The feasible record with the best objective, inside the bounds (ties: the earliest)."""
    best: Record | None = None
    for r in sorted(records, key=lambda r: r.eval_id):
        e = r.evaluation
        if not e.feasible or not in_bounds(problem, e.values):
            continue
        if best is None or better(problem, e.objective, best.evaluation.objective):
            best = r
    return best


def reasons_summary(records: list[Record], limit: int = 4) -> str:
    """``7x design_limits, 3x fell, ...`` over the infeasible records (the first failing check of each)."""
    c: Counter[str] = Counter()
    for r in records:
        e = r.evaluation
        if e.feasible:
            continue
        if e.stage == "simulation" and math.isinf(e.violation):
            c["the robot fell or the simulation failed"] += 1
        elif e.stage == "design" and math.isinf(e.violation):
            c["the designer refused the task"] += 1
        else:
            c[e.reason.split(":", 1)[0] or e.stage] += 1
    return ", ".join(f"{n}x {what}" for what, n in c.most_common(limit))


class _Scale:
    """Variables <-> the unit cube CMA-ES works in."""

    def __init__(self, problem: Problem) -> None:
        b = problem.spec.variables
        self.names = [v.name for v in b]
        self.lo = np.array([v.lower for v in b])
        self.hi = np.array([v.upper for v in b])

    def to_unit(self, values: dict[str, float]) -> np.ndarray:
        x = np.array([values[n] for n in self.names])
        return np.clip((x - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    def values(self, u: np.ndarray) -> dict[str, float]:
        x = self.lo + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (self.hi - self.lo)
        return {n: float(v) for n, v in zip(self.names, x, strict=True)}


def _start_table(problem: Problem, out_dir: Path, resume: bool) -> EvaluationTable:
    table = EvaluationTable(out_dir, problem.spec.names, problem.fingerprint)
    run_file = out_dir / RUN_FILE
    if table.exists() or run_file.exists():
        if not resume:
            raise OptimizeError(
                f"'{out_dir}' already holds an optimisation run ({TABLE_NAME}); pass --resume to continue it, "
                "or choose another -o DIR"
            )
        if run_file.exists():
            try:
                found = json.loads(run_file.read_text()).get("fingerprint")
            except (OSError, ValueError) as exc:
                raise OptimizeError(f"damaged run file ({exc}): {run_file}") from exc
            if found != problem.fingerprint:
                raise OptimizeError(
                    f"--resume: '{out_dir}' holds a run of another problem (fingerprint {found}, this task and "
                    f"[optimize] table: {problem.fingerprint}): the task or its [optimize] table changed; "
                    "use another -o DIR"
                )
        if table.exists():
            table.load()
    out_dir.mkdir(parents=True, exist_ok=True)
    desc = {
        "fingerprint": problem.fingerprint,
        "task": str(problem.task.path) if problem.task.path else problem.task.name,
        "spec": problem.spec.to_dict(),
    }
    tmp = run_file.with_name(f".{run_file.name}.{os.getpid()}.part")
    tmp.write_text(json.dumps(desc, indent=2))
    os.replace(tmp, run_file)
    return table


def optimize(
    problem: Problem,
    out_dir: str | os.PathLike[str],
    *,
    budget: int | None = None,
    executor: Executor | None = None,
    resume: bool = False,
    progress: bool | None = None,
    on_record: Callable[[Record], None] | None = None,
) -> OptimizeResult:
    """Search the problem's variables; every evaluation goes into ``out_dir/evaluations.parquet``.

    Args:
        problem: the task and its ``[optimize]`` table (``spec.load_problem``).
        out_dir: the run's directory (created).
        budget: evaluations in all, the initial design's included (default: the spec's); a resumed run
            continues up to this total.
        executor: where to evaluate (default: this process).
        resume: continue the run in ``out_dir`` without evaluating again what its table holds.
        progress: tqdm bar on stderr with the best so far (None: when stderr is a terminal).
        on_record: called with every new record (after it is in the table).

    Raises:
        OptimizeError: a bad budget, a run already in ``out_dir`` (without ``resume``) or of another
            problem, a resumed table that diverges, or no feasible design within the budget.
    """
    # cma: ~1.5 CPU-s after this module (load 10), only when a search runs (not for a resumed report)
    import cma

    t_start = time.perf_counter()
    spec = problem.spec
    budget = spec.budget if budget is None else int(budget)
    if budget < 2:
        raise OptimizeError(f"--budget must be >= 2 (the initial design and one candidate), found {budget}")
    out = Path(out_dir)
    table = _start_table(problem, out, resume)
    known = {(r.generation, r.candidate): r for r in table.records}
    executor = executor or Executor()
    scale = _Scale(problem)
    show = sys.stderr.isatty() if progress is None else progress

    bar = tqdm(total=budget, initial=min(len(known), budget), unit="eval", desc="optimize", disable=not show,
               file=sys.stderr, dynamic_ncols=True)  # fmt: skip
    evaluated = 0
    notes: list[str] = []

    def add(rec: Record) -> None:
        nonlocal evaluated
        table.append(rec)
        known[(rec.generation, rec.candidate)] = rec
        evaluated += 1
        best = best_record(problem, list(known.values()))
        feas = sum(r.evaluation.feasible for r in known.values())
        shown = f"best {best.evaluation.objective:.4g} (#{best.eval_id})" if best else "none feasible yet"
        bar.set_postfix_str(f"{shown}, feasible {feas}/{len(known)}", refresh=False)
        bar.update(1)
        if on_record is not None:
            on_record(rec)

    try:
        # 1. the initial design, measured in full (in this process: its outcome is needed for the report)
        local = evaluator_for(problem)
        init_values = local.initial_values()
        if (-1, 0) not in known:
            ev = local.run(init_values, full=True).evaluation
            add(Record(1, -1, 0, "initial", ev, time.time()))
        initial = known[(-1, 0)]
        # 2. CMA-ES
        opts = {"bounds": [0.0, 1.0], "seed": spec.seed + SEED_OFFSET, "verbose": -9, "verb_log": 0,
                "verb_disp": 0, "maxfevals": math.inf, "tolfun": 0.0, "tolfunhist": 0.0,
                "tolstagnation": 10**9}  # fmt: skip
        if spec.population:
            opts["popsize"] = spec.population
        es = cma.CMAEvolutionStrategy(scale.to_unit(init_values).tolist(), spec.sigma0, opts)
        next_id = 2
        stopped = "budget"
        gen = 0
        while next_id <= budget:
            cand = es.ask()
            ids = list(range(next_id, next_id + len(cand)))
            next_id += len(cand)
            batch = []
            for i, (u, eid) in enumerate(zip(cand, ids, strict=True)):
                values = scale.values(u)
                rec = known.get((gen, i))
                if rec is not None:
                    _check_same(rec, values, scale, table.path)
                elif eid <= budget:
                    batch.append((i, values))
            for i, ev in executor.run(problem, batch):
                add(Record(ids[i], gen, i, "cma", ev, time.time()))
            done = [known.get((gen, i)) for i in range(len(cand))]
            if any(r is None for r in done):
                break  # the budget ends inside this generation: it is not told
            recs = [r for r in done if r is not None]
            order = sorted(range(len(recs)), key=lambda k: (rank_key(problem, recs[k].evaluation), k))
            ranks = np.empty(len(recs))
            ranks[order] = np.arange(len(recs), dtype=float)
            es.tell(cand, ranks.tolist())
            gen += 1
            stop = {k: v for k, v in es.stop().items() if k not in ("maxfevals",)}
            if stop:
                stopped = "CMA-ES converged (" + ", ".join(f"{k}={v}" for k, v in stop.items()) + ")"
                notes.append(f"the search stopped before the budget: {stopped}")
                break
    finally:
        bar.close()
    records = sorted(known.values(), key=lambda r: r.eval_id)
    best = best_record(problem, [r for r in records if r.eval_id <= budget])
    if best is None:
        lo_hi = ", ".join(f"{b.name} in [{b.lower:g}, {b.upper:g}]" for b in spec.variables)
        raise OptimizeError(
            f"no feasible design in {len(records)} evaluation(s) with {lo_hi}: {reasons_summary(records)}; "
            f"widen or move the bounds, relax [optimize.constraints] or raise the budget "
            f"(every evaluation and its reason: {table.path})"
        )
    return OptimizeResult(
        problem=problem,
        out_dir=out,
        records=records,
        initial=initial,
        best=best,
        evaluated=evaluated,
        stopped=stopped,
        wall_s=time.perf_counter() - t_start,
        executor=executor.name,
        notes=notes,
    )


def _check_same(rec: Record, values: dict[str, float], scale: _Scale, path: Path) -> None:
    """OptimizeError if the table's candidate is not the one the replayed search proposes."""
    a = scale.to_unit(rec.evaluation.values)
    b = scale.to_unit(values)
    if not np.allclose(a, b, rtol=0.0, atol=MATCH_ATOL):
        raise OptimizeError(
            f"--resume: evaluation #{rec.eval_id} (generation {rec.generation}, candidate {rec.candidate}) in the "
            f"table is not the point this search proposes ({_fmt(rec.evaluation.values)} vs {_fmt(values)}): the "
            f"table was written by another version or seed; use another -o DIR: {path}"
        )


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:.6g}" for k, v in values.items())
