"""One evaluation: the variables -> a task -> design -> simulate N blows -> analyse -> checks, objective.

This module is the optimiser's only contact with the designer, the simulator and the analysis; it
calls their public entry points (``impactlog.design.design``, ``impactlog.simulate.simulate``,
``impactlog.analysis.analyze_trial``), the same the ``design``, ``simulate`` and ``analyze`` commands
call. What does not depend on the variables is built once per process and kept (``Evaluator``): the
robot model and the MuJoCo model of the scene (the nail stays where the task puts it; the placement
variables move the robot, not the scene).

The checks come in the order of their cost: the designer's own (limits, self-collision) reject a
candidate before it is simulated; a fall stops the simulation; the rest is measured on the run.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog import names
from impactlog.design import task_robot
from impactlog.dynamics import support_polygon, zmp_margin
from impactlog.errors import ImpactlogError, OptimizeError
from impactlog.optimize.constraints import FAILED, Check, design_checks, simulation_checks
from impactlog.optimize.spec import METRICS, Problem
from impactlog.optimize.variables import apply_variables, check_variables, initial_value, stabilizer_gains, task_values
from impactlog.simulate import EVENT_CODES, NAIL_DEPTH, NailScene, build_model

if TYPE_CHECKING:
    from impactlog.analysis import ImpactReport
    from impactlog.design.motion import Design
    from impactlog.store import Trial

EXTRA_METRICS: dict[str, str] = {
    "designed_tool_speed": "tool speed along the impact direction the design gives at impact [m/s]",
    "designed_zmp_margin": "smallest designed (multibody) ZMP margin [m]",
    "torque_ratio": "largest simulated |tau| / effort limit",
    "saturation_s": "longest time a joint's simulated |tau| stays above max_torque_ratio x its effort limit [s]",
    "n_impacts": "impacts found by the analysis over the run",
}
"""Measured besides ``spec.METRICS`` (the report shows them; an objective cannot weigh them)."""


@dataclass(frozen=True)
class Evaluation:
    """What one candidate gave.

    Attributes:
        values: the variables as proposed (name -> value, in their units).
        applied: the values the task got (``t_f`` on the sample grid...).
        feasible: every constraint holds.
        reason: why not (empty when feasible): the failing checks' messages, or the error that stopped
            the design or the simulation.
        stage: how far it went: ``design`` (refused or rejected by the designer's checks), ``simulation``
            (fell), ``analysis``, ``done``.
        objective: the weighted sum (NaN when the run was not measured).
        metrics: ``spec.METRICS`` and ``EXTRA_METRICS`` (NaN when not measured).
        checks: constraint name -> measured value (``constraints.COLUMNS``).
        violation: 0 when feasible, else the normalised total (inf: could not be measured).
        wall_s: wall-clock time of the evaluation [s].
        cpu_s: CPU time of the process that ran it [s].
        worker: host:pid of that process.
    """

    values: dict[str, float]
    applied: dict[str, float]
    feasible: bool
    reason: str
    stage: str
    objective: float
    metrics: dict[str, float]
    checks: dict[str, float]
    violation: float
    wall_s: float = 0.0
    cpu_s: float = 0.0
    worker: str = ""


@dataclass
class Outcome:
    """An evaluation with what it produced (for the outputs of the initial and the best design).

    Attributes:
        evaluation: the numbers.
        design: the Design (None when the designer refused the task).
        simulated: the simulated Trial (None when not simulated or it fell).
        report: the impact analysis (None when not analysed).
    """

    evaluation: Evaluation
    design: Design | None = None
    simulated: Trial | None = None
    report: ImpactReport | None = None
    task: Any = None
    notes: list[str] = field(default_factory=list)


def _reason(bad: list[Check], then: str = "") -> str:
    """The failing checks' messages (and what stopped the evaluation), as one line."""
    parts = [f"{k.name}: {k.message}" for k in bad]
    return "; ".join([*parts, then] if then else parts)


def _nan_metrics() -> dict[str, float]:
    return {k: math.nan for k in (*METRICS, *EXTRA_METRICS)}


class Evaluator:
    """Evaluates candidates of one problem; keeps what does not depend on the variables.

    Args:
        problem: the task and its ``[optimize]`` table.
        robot: the RobotModel (default: the task's robot).
    """

    def __init__(self, problem: Problem, *, robot: Any = None) -> None:

        self.problem = problem
        self.task = problem.task
        if not problem.spec.constraints.self_collision:
            # self-collision allowed by [optimize.constraints]: nobody reads the designer's findings
            # (design_checks leaves collisions out of its limits), so its check is skipped (a third of a
            # design's time), whatever the task's [checks] say
            self.task = replace(self.task, checks=replace(self.task.checks, self_collision=False))
        check_variables(self.task, problem.spec.names)
        self.robot = task_robot(self.task) if robot is None else robot
        target = self.task.posture(self.task.impact.target)
        point = target.tool.position if target.tool is not None else None
        self.scene = NailScene(nail_point=point) if point is not None else NailScene()
        self.sim = build_model(self.robot, self.scene)
        self._designs: dict[tuple[tuple[str, float], ...], Design | str] = {}
        self.warmed = False
        """True once a candidate went through the designer here (its per-robot tables are built)."""

    DESIGN_CACHE = 8
    """Designs kept (by the values they depend on): the initial design evaluated again for the report,
    candidates that differ only in the stabilizer gains."""

    def _remember(self, key: tuple[tuple[str, float], ...], value: Design | str) -> None:
        if len(self._designs) >= self.DESIGN_CACHE:
            self._designs.pop(next(iter(self._designs)))
        self._designs[key] = value

    def initial_values(self) -> dict[str, float]:
        """The variables at the task's own values (or the spec's ``initial``)."""

        return {
            b.name: b.initial if b.initial is not None else initial_value(self.task, b.name)
            for b in self.problem.spec.variables
        }

    def evaluate(self, values: dict[str, float], *, full: bool = False) -> Evaluation:
        """The Evaluation of ``values`` (never raises for an infeasible candidate: it says why).

        Args:
            values: variable name -> value.
            full: simulate and measure it even when the designer's checks reject it (the initial
                design: the report compares the best with it); default: stop at the first stage
                that rejects it.
        """
        return self.run(values, full=full).evaluation

    def run(self, values: dict[str, float], *, full: bool = False) -> Outcome:
        """Evaluate ``values`` (as ``evaluate``) and keep the design, the simulated trial and the report."""
        t0, c0 = time.perf_counter(), time.process_time()
        out = self._run(dict(values), full)
        ev = replace(
            out.evaluation,
            wall_s=time.perf_counter() - t0,
            cpu_s=time.process_time() - c0,
            worker=f"{socket.gethostname()}:{os.getpid()}",
        )
        out.evaluation = ev
        return out

    def _run(self, values: dict[str, float], full: bool) -> Outcome:
        # impactlog.analysis: ~0.09 CPU-s after this module (load 10), only when a run is evaluated
        from impactlog.analysis import analyze_trial
        from impactlog.design import design
        from impactlog.simulate import SimulationOptions, self_collision_pairs, simulate

        spec = self.problem.spec
        c = spec.constraints
        metrics = _nan_metrics()
        task, applied = apply_variables(self.task, values)
        gains, applied_gains = stabilizer_gains(values)
        applied.update(applied_gains)

        def stop(stage: str, reason: str, checks: dict[str, float], violation: float, **kw: Any) -> Outcome:
            ev = Evaluation(values, applied, False, reason, stage, math.nan, metrics, checks, violation)
            return Outcome(ev, task=task, **kw)

        # --- design (the same for candidates that differ only in what the simulation gets)
        key = tuple(sorted(task_values(applied).items()))
        cached = self._designs.get(key)
        if cached is None:
            try:
                cached = design(task, robot=self.robot, collision_pairs=self_collision_pairs)
            except ImpactlogError as exc:
                cached = f"design: {exc}"
            self.warmed = True
            self._remember(key, cached)
        if isinstance(cached, str):
            return stop("design", cached, {}, FAILED)
        d = cached
        metrics["designed_tool_speed"] = d.tool_speed_at_impact_mps
        metrics["designed_zmp_margin"] = d.min_zmp_margin_m
        collisions = [v for v in (*d.violations, *d.warnings) if v.kind == "collision"]
        checks = design_checks(c, d.violations, collisions)
        bad = [k for k in checks if not k.ok]
        table = {k.name: k.value for k in checks}
        if bad and not full:
            return stop("design", _reason(bad), table, sum(k.violation for k in bad), design=d)
        # --- simulation
        sim = spec.simulation
        start_s = float(d.trial.meta.get("impact_start_s", 0.0)) if sim.start == "impact_start" else 0.0
        options = SimulationOptions(
            blows=sim.blows,
            rate_hz=task.rate_hz,
            seed=spec.seed,
            noise=sim.noise,
            settle_s=sim.settle_s,
            tail_s=sim.tail_s,
            start_s=start_s,
            stabilizer=sim.stabilizer,
            stabilizer_gains=gains,
        )
        try:
            trial = simulate(self.robot, d.trial, scene=self.scene, options=options, sim=self.sim)
        except ImpactlogError as exc:
            return stop("simulation", _reason(bad, f"simulation: {exc}"), table, FAILED, design=d)
        # --- analysis
        try:
            rep = analyze_trial(trial, robot=self.robot, tool=task.tool or None)
        except ImpactlogError as exc:
            reason = _reason(bad, f"analysis: {exc}")
            return stop("analysis", reason, table, FAILED, design=d, simulated=trial)
        m = self._measure(trial, rep)
        metrics.update(m["metrics"])
        checks += simulation_checks(
            c,
            blows=sim.blows,
            zmp_margin_m=metrics["zmp_margin"],
            q_excess_rad=m["q_excess"],
            dq_ratio=m["dq_ratio"],
            torque_ratio=metrics["torque_ratio"],
            saturation_s=metrics["saturation_s"],
            contact_offsets_s=m["contact_offsets"],
            impacts_per_blow=m["impacts_per_blow"],
        )
        table = {k.name: k.value for k in checks}
        obj = self.objective(metrics)
        bad = [k for k in checks if not k.ok]
        reason = _reason(bad)
        if not bad and not math.isfinite(obj):
            missing = [k for k, _ in spec.objective if not math.isfinite(metrics[k])]
            reason = f"objective: not measured ({', '.join(missing)} is NaN)"
        ev = Evaluation(values, applied, not reason, reason, "done", obj, metrics, table, sum(k.violation for k in bad))
        return Outcome(ev, design=d, simulated=trial, report=rep, task=task)

    def objective(self, metrics: dict[str, float]) -> float:
        """The weighted sum of the spec's metrics (NaN if one of them is not measured)."""
        return float(sum(w * metrics[k] for k, w in self.problem.spec.objective))

    def _measure(self, trial: Trial, rep: ImpactReport) -> dict[str, Any]:
        """Metrics and raw check inputs of a simulated run."""

        robot = self.robot
        q = trial[names.Q].values
        dq = trial[names.DQ].values
        tau = trial[names.TAU].values
        base = trial[names.BASE].values
        out: dict[str, float] = {}
        out["nail_depth"] = float(np.max(trial[NAIL_DEPTH].values)) if NAIL_DEPTH in trial else math.nan
        imps = rep.impacts
        out["impulse"] = float(np.mean([i.impulse_ns for i in imps])) if imps else math.nan
        out["peak_force"] = float(np.mean([i.peak_force_n for i in imps])) if imps else math.nan
        speeds = [i.tool_speed_before_mps for i in imps if i.tool_speed_before_mps is not None]
        out["head_speed"] = float(np.mean(speeds)) if speeds else math.nan
        feet = {
            s.sensor: trial[names.wrench(s.sensor)].values
            for s in robot.soles.values()
            if names.wrench(s.sensor) in trial
        }
        margin = math.nan
        if feet and names.ZMP in trial:
            mm = np.asarray(zmp_margin(trial[names.ZMP].values, support_polygon(robot, q, base, feet)))
            margin = float(np.nanmin(mm)) if np.isfinite(mm).any() else math.nan
        out["zmp_margin"] = margin
        out["peak_torque"] = float(np.abs(tau).max())
        eff = np.asarray(robot.effort_limit, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.isfinite(eff) & (eff > 0), np.abs(tau).max(axis=0) / eff, 0.0)
        out["torque_ratio"] = float(ratio.max())
        limit = self.problem.spec.constraints.max_torque_ratio
        t_tau = trial[names.TAU].t_s
        period = float(np.median(np.diff(t_tau))) if t_tau.size > 1 else 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            over = np.abs(tau) > (0.999 if limit is None else limit) * np.where(eff > 0, eff, np.inf)
        out["saturation_s"] = float(over.sum(axis=0).max(initial=0) * period)
        out["n_impacts"] = float(len(imps))
        lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
        q_excess = float(np.maximum(lo - q, q - hi).max(initial=0.0))
        vlim = np.asarray(robot.velocity_limit, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            vr = np.where(np.isfinite(vlim) & (vlim > 0), np.abs(dq).max(axis=0) / vlim, 0.0)
        # contacts (simulator events, physics clock) and analysed impacts, per blow
        ev = trial[names.EVENTS]
        t_ev, code = ev.t_s, ev.column("code")
        contacts = t_ev[code == EVENT_CODES.index("impact")]
        designed = t_ev[code == EVENT_CODES.index("designed_impact")]
        starts = np.asarray(trial.meta.get("blow_start_s", []), dtype=float)
        ends = np.append(starts[1:], np.inf)
        offsets, per_blow = [], []
        t_imp = np.array([i.t_contact_s for i in imps])
        for s, e in zip(starts, ends, strict=True):
            dz = designed[(designed >= s) & (designed < e)]
            cz = contacts[(contacts >= s) & (contacts < e)]
            offsets.append(float(cz[0] - dz[0]) if dz.size and cz.size else math.nan)
            per_blow.append(int(np.count_nonzero((t_imp >= s) & (t_imp < e))))
        return {
            "metrics": out,
            "q_excess": q_excess,
            "dq_ratio": float(vr.max()),
            "contact_offsets": offsets,
            "impacts_per_blow": per_blow,
        }


# --- in worker processes ---------------------------------------------------------------------------

_EVALUATORS: dict[str, Evaluator] = {}


def evaluator_for(problem: Problem) -> Evaluator:
    """The Evaluator of ``problem`` in this process (built on first use, then kept)."""
    ev = _EVALUATORS.get(problem.fingerprint)
    if ev is None:
        if len(_EVALUATORS) > 4:  # a long-lived worker serving many problems keeps only the recent ones
            _EVALUATORS.pop(next(iter(_EVALUATORS)))
        ev = _EVALUATORS[problem.fingerprint] = Evaluator(problem)
    return ev


def evaluate_point(problem: Problem, values: dict[str, float]) -> Evaluation:
    """Evaluate one candidate in this process (what a local worker or a Dask worker runs)."""
    try:
        return evaluator_for(problem).evaluate(values)
    except OptimizeError:
        raise
    except ImpactlogError as exc:  # the problem itself cannot be set up in this process (robot, scene)
        raise OptimizeError(f"cannot evaluate on worker {socket.gethostname()}:{os.getpid()}: {exc}") from exc
