"""The outputs of a run: the best motion in every export format, the report, its plot, the recording.

Written into the run's directory:

| file | what |
|---|---|
| ``report.md`` | problem, search, initial vs best side by side, variables, infeasibility reasons |
| ``convergence.png`` | objective of every evaluation (infeasible ones marked) and the best so far |
| ``best.json`` | the best's variables, applied values, metrics, checks |
| ``best/<task>_best.*`` | the best design in every export format (trial, .pos .waist .zmp .hip, .seq, .mcap, .rrd) |
| ``best_blow.trial/`` | the best design's simulated run (what ``impactlog analyze`` reads) |
| ``best_blow.rrd`` | that run in Rerun, the initial design as the ghost (``compare`` blueprint) |

The initial and the best design are evaluated again here (in this process) to get their motions;
a result that differs from the table's is reported in ``notes`` (the evaluations are deterministic).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.errors import ImpactlogError
from impactlog.optimize.evaluation import EXTRA_METRICS, Outcome, evaluator_for
from impactlog.optimize.optimizer import OptimizeResult, better, in_bounds, reasons_summary
from impactlog.optimize.spec import METRICS
from impactlog.optimize.variables import VARIABLES, is_gain

REPORT = "report.md"
CONVERGENCE = "convergence.png"
BEST_JSON = "best.json"
BEST_DIR = "best"
BEST_TRIAL = "best_blow.trial"
BEST_RRD = "best_blow.rrd"

# (metric, label, scale, format) of the side-by-side table
SIDE_BY_SIDE = (
    ("head_speed", "head speed before contact [m/s]", 1.0, ".3f"),
    ("impulse", "impulse [N s]", 1.0, ".3f"),
    ("peak_force", "peak force [N]", 1.0, ".0f"),
    ("nail_depth", "nail depth [mm]", 1e3, ".3f"),
    ("zmp_margin", "simulated ZMP margin [mm]", 1e3, ".1f"),
    ("peak_torque", "peak joint torque [N m]", 1.0, ".1f"),
    ("torque_ratio", "peak torque / effort limit", 1.0, ".3f"),
    ("designed_tool_speed", "designed tool speed at impact [m/s]", 1.0, ".3f"),
    ("designed_zmp_margin", "designed ZMP margin [mm]", 1e3, ".1f"),
)


@dataclass
class ReportFiles:
    """What ``write_report`` wrote.

    Attributes:
        report: ``report.md``.
        files: every file written.
        skipped: output -> why it was not written.
        notes: remarks (a re-evaluation that differs from the table...).
    """

    report: Path
    files: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _fmt(v: float, scale: float, f: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v * scale, f)


def _atomic_text(path: Path, text: str) -> Path:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def convergence_plot(result: OptimizeResult, path: str | os.PathLike[str]) -> Path:
    """The objective of every evaluation (dots: feasible, crosses at the bottom: infeasible, with the
    objective where it was measured) and the best feasible so far (line); PNG."""
    # matplotlib: ~0.19 CPU-s after this module (load 10), pyplot ~0.57 more: only for the report's plot
    import matplotlib

    matplotlib.use("Agg", force=True)
    # pyplot: ~0.55 CPU-s after matplotlib (load 10), only when a plot is drawn
    import matplotlib.pyplot as plt

    p = Path(path)
    recs = result.records
    ids = np.array([r.eval_id for r in recs])
    obj = np.array([r.evaluation.objective for r in recs])
    feas = np.array([r.evaluation.feasible for r in recs])
    fig, ax = plt.subplots(figsize=(8, 4))
    finite = np.isfinite(obj)
    ax.scatter(ids[feas & finite], obj[feas & finite], s=18, color="tab:blue", label="feasible", zorder=3)
    ax.scatter(ids[~feas & finite], obj[~feas & finite], s=18, marker="x", color="tab:red",
               label="infeasible (measured)", zorder=2)  # fmt: skip
    lo = np.nanmin(obj[finite]) if finite.any() else 0.0
    hi = np.nanmax(obj[finite]) if finite.any() else 1.0
    pad = 0.05 * (hi - lo or 1.0)
    rugs = ids[~feas & ~finite]
    ax.scatter(rugs, np.full(rugs.size, lo - pad), s=12, marker="|", color="tab:gray",
               label="infeasible (not simulated / fell)", zorder=1)  # fmt: skip
    best, best_line = None, []
    for r in recs:
        e = r.evaluation
        if (
            e.feasible
            and in_bounds(result.problem, e.values)
            and (best is None or better(result.problem, e.objective, best))
        ):
            best = e.objective
        best_line.append(np.nan if best is None else best)
    ax.step(ids, best_line, where="post", color="k", lw=1.2, label="best feasible so far")
    init = result.initial.evaluation.objective
    if math.isfinite(init):
        ax.axhline(init, color="tab:orange", ls="--", lw=1, label="initial design")
    ax.set_xlabel("evaluation")
    spec = result.problem.spec
    units = {"nail_depth": "m", "impulse": "N s", "peak_force": "N", "head_speed": "m/s", "zmp_margin": "m",
             "peak_torque": "N m"}  # fmt: skip
    one = spec.objective[0][0] if len(spec.objective) == 1 and spec.objective[0][1] == 1.0 else None
    ax.set_ylabel(f"{one} [{units[one]}] ({spec.sense})" if one else spec.objective_text())
    ax.set_title(f"{result.problem.task.name}: {len(recs)} evaluations, {int(feas.sum())} feasible")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    tmp = p.with_name(f".{p.stem}.{os.getpid()}.part.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, p)
    return p


def _rerun(result: OptimizeResult, outcome: Outcome, tag: str, notes: list[str]) -> Outcome:
    """Evaluate a recorded design again (full) and note a difference from the table."""
    out = evaluator_for(result.problem).run(outcome.evaluation.values, full=True)
    a, b = outcome.evaluation, out.evaluation
    same = a.feasible == b.feasible and (
        a.objective == b.objective or (math.isnan(a.objective) and math.isnan(b.objective))
    )
    if not same:
        notes.append(
            f"the {tag} design evaluated again gives objective {b.objective:.6g} (feasible {b.feasible}); "
            f"the table has {a.objective:.6g} (feasible {a.feasible})"
        )
    return out


def write_report(result: OptimizeResult, *, rrd: bool = True, exports: bool = True) -> ReportFiles:
    """Write the run's outputs (module docstring) into ``result.out_dir``.

    Args:
        result: the run (``optimizer.optimize``).
        rrd: write the Rerun recording ``best_blow.rrd``.
        exports: write the best design's export files into ``best/``.
    """
    out = result.out_dir
    prob = result.problem
    res = ReportFiles(report=out / REPORT)
    init = _rerun(result, Outcome(result.initial.evaluation), "initial", res.notes)
    best = _rerun(result, Outcome(result.best.evaluation), "best", res.notes)
    # the best's motion in every format the designer writes
    if exports and best.design is not None:
        from impactlog.design.export import write_outputs
        from impactlog.stream import design_preview  # the designer is given the streamer's preview

        res.files += write_outputs(
            best.design, out / BEST_DIR, basename=f"{prob.task.name}_best", preview=design_preview
        ).files
    if best.simulated is not None:
        best.simulated.sources = [f"impactlog optimize: evaluation #{result.best.eval_id}"]
        res.files.append(best.simulated.save(out / BEST_TRIAL))
    if rrd and best.simulated is not None and init.design is not None:
        try:
            res.files.append(_recording(result, best, init, out / BEST_RRD))
        except ImpactlogError as exc:
            res.skipped["rrd"] = str(exc)
    res.files.append(convergence_plot(result, out / CONVERGENCE))
    res.files.append(_atomic_text(out / BEST_JSON, json.dumps(_best_json(result), indent=2, allow_nan=True)))
    res.files.append(_atomic_text(res.report, markdown(result, res)))
    return res


def _recording(result: OptimizeResult, best: Outcome, init: Outcome, path: Path) -> Path:
    """The best blow (simulated) with the initial design as the ghost, aligned on the blow's start."""
    # impactlog.stream (Rerun): ~0.5 CPU-s after this module (load 10), only for the best blow's recording
    from impactlog.stream import rrd_file, send_layout, stream_trials

    assert best.simulated is not None and init.design is not None
    sim = result.problem.spec.simulation
    init_start = float(init.design.trial.meta.get("impact_start_s", 0.0)) if sim.start == "impact_start" else 0.0
    offset = sim.settle_s - init_start  # the initial design's blow starts when the best's does
    contact = best.report.impacts[0].t_contact_s if best.report is not None and best.report.impacts else None
    sel = (max(contact - 0.4, 0.0), contact + 0.4) if contact is not None else None
    with rrd_file(path, f"optimize-{result.problem.task.name}", None) as rec:
        summary = stream_trials([best.simulated, init.design.trial], recording=rec,
                                robot=evaluator_for(result.problem).robot, design_offset_s=offset)  # fmt: skip
        # the layout after the data: the plots' y ranges from what was sent, the window about the contact
        send_layout(rec, "compare", summary.extents, speed=0.25, selection_s=sel, focus_s=contact)
    return path


def _best_json(result: OptimizeResult) -> dict[str, Any]:
    b = result.best
    e = b.evaluation
    return {
        "eval_id": b.eval_id,
        "objective": e.objective,
        "objective_text": result.problem.spec.objective_text(),
        "values": e.values,
        "applied": e.applied,
        "metrics": e.metrics,
        "checks": e.checks,
        "initial": {
            "values": result.initial.evaluation.values,
            "objective": result.initial.evaluation.objective,
            "feasible": result.initial.evaluation.feasible,
            "reason": result.initial.evaluation.reason,
            "metrics": result.initial.evaluation.metrics,
        },
        "evaluations": len(result.records),
        "feasible": sum(r.evaluation.feasible for r in result.records),
        "fingerprint": result.problem.fingerprint,
    }


def markdown(result: OptimizeResult, files: ReportFiles | None = None) -> str:
    """The report as Markdown (links relative to the run's directory)."""
    prob, spec = result.problem, result.problem.spec
    recs = result.records
    n_feas = sum(r.evaluation.feasible for r in recs)
    i, b = result.initial.evaluation, result.best.evaluation
    cpu = [r.evaluation.cpu_s for r in recs if r.evaluation.cpu_s > 0]
    lines = [
        f"# Optimisation of `{prob.task.name}`",
        "",
        f"- objective: **{spec.objective_text()}** ("
        + "; ".join(f"{m}: {METRICS[m]}" for m, _ in spec.objective)
        + ")",
        f"- {len(recs)} evaluations ({n_feas} feasible), CMA-ES seed {spec.seed}, "
        f"{spec.simulation.blows} simulated blow(s) each; stopped: {result.stopped}",
        f"- this call: {result.evaluated} evaluated on {result.executor} in {result.wall_s:.1f} s"
        + (f"; CPU per evaluation median {np.median(cpu):.2f} s (max {max(cpu):.2f} s)" if cpu else ""),
        f"- best: evaluation #{result.best.eval_id}, objective {b.objective:.6g} "
        f"(initial {i.objective:.6g}, {'feasible' if i.feasible else 'infeasible'})",
        "",
        f"![convergence]({CONVERGENCE})",
        "",
        "## Initial vs best",
        "",
        "| | initial | best |",
        "|---|---|---|",
        f"| objective | {_fmt(i.objective, 1.0, '.6g')} | {_fmt(b.objective, 1.0, '.6g')} |",
    ]
    for m, label, scale, f in SIDE_BY_SIDE:
        lines.append(
            f"| {label} | {_fmt(i.metrics.get(m, math.nan), scale, f)} | {_fmt(b.metrics.get(m, math.nan), scale, f)} |"
        )
    lines.append(f"| feasible | {'yes' if i.feasible else 'no: ' + i.reason} | yes |")
    lines += [
        "",
        "## Variables",
        "",
        "| variable | unit | bounds | initial | best (applied) |",
        "|---|---|---|---|---|",
    ]
    for v in spec.variables:
        applied = b.applied.get(v.name, b.values[v.name])
        lines.append(
            f"| `{v.name}` | {VARIABLES[v.name].unit} | [{v.lower:g}, {v.upper:g}] | {i.values[v.name]:.6g} | "
            f"{b.values[v.name]:.6g} ({applied:.6g}) |"
        )
    if any(is_gain(v.name) for v in spec.variables):
        lines += [
            "",
            "The `stabilizer_*` variables are gains of the simulator's balance controller (StabilizerGains): "
            "they shape the simulated blow, not the designed motion, so the exports in `best/` do not hold them "
            "(`best.json` does).",
        ]
    c = spec.constraints
    lines += [
        "",
        "## Constraints",
        "",
        f"- designer's limits (position, velocity, acceleration, designed ZMP): {'on' if c.design_limits else 'off'}; "
        f"self-collision: {'forbidden' if c.self_collision else 'allowed'}",
        "- simulated ZMP margin >= "
        + (f"{c.min_zmp_margin_m * 1e3:g} mm" if c.min_zmp_margin_m is not None else "(off)")
        + f"; simulated joint limits: {'on' if c.joint_limits else 'off'}; |tau| / effort limit <= "
        + (f"{c.max_torque_ratio:g}" if c.max_torque_ratio is not None else "(off)")
        + (
            f" (or above it for at most {c.max_saturation_s * 1e3:g} ms)"
            if c.max_torque_ratio is not None and c.max_saturation_s > 0
            else ""
        ),
        "- first contact within "
        + (
            f"[{c.contact_window_s[0] * 1e3:+g}, {c.contact_window_s[1] * 1e3:+g}] ms of the designed impact"
            if c.contact_window_s is not None
            else "(any time)"
        )
        + f"; at least {c.min_impacts} analysed impact(s) per blow; no fall",
    ]
    infeasible = [r for r in recs if not r.evaluation.feasible]
    if infeasible:
        lines += ["", f"Infeasible: {len(infeasible)} ({reasons_summary(recs, limit=8)})."]
    lines += ["", "## Files", ""]
    lines.append(
        "- `evaluations.parquet`: every evaluation (pandas: `pd.read_parquet`, "
        "DuckDB: `SELECT * FROM 'evaluations.parquet'`)"
    )
    if files is not None:
        for f_ in files.files:
            rel = os.path.relpath(f_, result.out_dir)
            lines.append(f"- `{rel}`")
        for name, why in files.skipped.items():
            lines.append(f"- skipped {name}: {why}")
        for n in files.notes:
            lines.append(f"- note: {n}")
    for n in result.notes:
        lines.append(f"- note: {n}")
    extra = ", ".join(f"`{k}` {v}" for k, v in EXTRA_METRICS.items())
    lines += ["", f"Metrics besides the objective's: {extra}."]
    return "\n".join(lines) + "\n"
