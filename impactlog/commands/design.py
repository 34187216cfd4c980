"""``impactlog design TASK.toml -o OUTDIR [--json] [--force]``: design an impact motion and export it.

Writes ``OUTDIR/<task>.trial`` (the store), ``<task>.pos .waist .zmp .hip`` (hrpsys SequencePlayer),
``<task>.seq`` (Choreonoid), ``<task>.mcap`` and the Rerun preview ``<task>.rrd`` (``design``
blueprint). Rerun's flags (``--connect``, ``--serve``, ``--save FILE``, ``--stdout``) send the preview
there instead; ``--headless`` skips it. A motion that breaks a limit is written only with ``--force``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

from impactlog.commands.common import add_rerun_args, add_robot_options, add_viewer_address_args
from impactlog.errors import DesignError

if TYPE_CHECKING:
    from impactlog.design.motion import Design

# export.OUTPUTS, spelled here so that `impactlog design --help` does not import the designer (Pinocchio,
# SciPy); tests/test_cli.py checks they agree
OUTPUTS_HELP = "trial,hrpsys-seq,choreonoid-seq,ros2-mcap,rrd"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog design`` (its parser, help line and description: ``impactlog.cli``)."""
    p.add_argument("task", metavar="TASK.toml", help="the task file (see examples/nailing.toml)")
    p.add_argument("-o", "--out", metavar="OUTDIR", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--force", action="store_true", help="write the motion even if it breaks a limit")
    p.add_argument("--robot", metavar="MODEL", default=None, help="robot model (overrides the task's 'robot')")
    add_robot_options(p)
    p.add_argument(
        "--adjust-start",
        action="store_true",
        help="move the impact joints' start angles into their feasible bands (as impact.adjust_start = true)",
    )
    p.add_argument(
        "--outputs",
        default=None,
        help=f"comma-separated outputs to write (default: all of {OUTPUTS_HELP})",
    )
    add_rerun_args(p)
    add_viewer_address_args(p)
    p.set_defaults(func=run)


def _wants_sink(args: argparse.Namespace) -> bool:
    return bool(
        getattr(args, "stdout", False)
        or getattr(args, "serve", False)
        or getattr(args, "connect", False)
        or getattr(args, "save", None) is not None
    )


def run(args: argparse.Namespace) -> int:
    """Design, check, write, print."""
    # the library when the command runs, not for `--help`: impactlog.design (~1.4 s), impactlog.simulate (MuJoCo, ~2 s)
    from impactlog.design import export, load_task
    from impactlog.design.motion import design
    from impactlog.simulate import self_collision_pairs

    task = load_task(args.task)
    robot = None
    if args.robot:
        # the library when the command runs, not for `--help`: impactlog.robot (~0.5 s)
        from impactlog.robot import load_robot

        robot = load_robot(args.robot)
    d = design(
        task,
        robot=robot,
        adjust_start=True if args.adjust_start else None,
        collision_pairs=self_collision_pairs,
    )
    outputs = export.OUTPUTS if args.outputs is None else tuple(o.strip() for o in args.outputs.split(",") if o.strip())
    if getattr(args, "headless", False):
        outputs = tuple(o for o in outputs if o != "rrd")
    if d.violations and not args.force:
        if args.json:
            print(json.dumps(d.summary(), indent=2, allow_nan=False, default=_json_default))
        lines = "; ".join(v.message for v in d.violations[:8])
        more = f" (and {len(d.violations) - 8} more)" if len(d.violations) > 8 else ""
        raise DesignError(
            f"task '{task.name}': the motion breaks {len(d.violations)} limit(s): {lines}{more}; "
            f"nothing written (use --force to write it anyway)"
        )
    recording = None
    where = ""
    if "rrd" in outputs and _wants_sink(args):
        # the preview only: Rerun (~2 s) when a viewer or a file is asked for
        from impactlog import blueprints
        from impactlog.commands.view import open_sink

        recording, where = open_sink(
            args, recording_id=f"design-{task.name}", blueprint=blueprints.get("design"),
            fallback_save=f"{args.out}/{task.name}.rrd",
        )  # fmt: skip
    preview: export.Preview | None = None
    if "rrd" in outputs:  # the streamer (Rerun, ~0.7 s) only when a preview is asked for
        # the preview only: impactlog.stream (Rerun, ~3 s)
        from impactlog.stream import design_preview

        preview = design_preview
    res = export.write_outputs(d, args.out, outputs=outputs, recording=recording, preview=preview)
    if recording is not None:
        recording.flush()
    out = sys.stderr if getattr(args, "stdout", False) else sys.stdout  # stdout carries the recording
    if args.json:
        s = d.summary(files=res.files)
        print(json.dumps(s, indent=2, allow_nan=False, default=_json_default), file=out)
    else:
        print(report(d), file=out)
        for f in res.files:
            print(f"wrote {f}", file=out)
        if where:
            print(f"preview: {where}", file=out)
    return 0


def _json_default(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    return str(x)


def report(d: Design) -> str:
    """A human-readable report of a design."""
    lines = [
        f"task {d.task.name}: {d.trial.duration_s:.3f} s at {d.task.rate_hz:g} Hz, impact at {d.impact_time_s:.3f} s",
        f"tool speed at impact {d.tool_speed_at_impact_mps:.3f} m/s along the impact direction; "
        f"tool {d.tool_position_error_m * 1000:.3f} mm from its target",
        f"minimum ZMP margin {d.min_zmp_margin_m * 1000:.1f} mm",
        "impact joints:  dq_impact [rad/s]  ti [s]  peak |dq| / limit [rad/s]  peak |tau| / limit [N m]",
    ]
    for j in d.joints:
        if j.name in d.impact_joints:
            ti = "rest" if j.t_rise_s is None else f"{j.t_rise_s:.3f}"
            lines.append(
                f"  {j.name:<14} {j.dq_impact:+8.3f}  {ti:>6}  {j.peak_velocity:6.3f} / {j.velocity_limit:.3f}"
                f"  {j.peak_torque:7.1f} / {j.torque_limit:.1f}"
            )
    worst = max(d.joints, key=lambda j: j.peak_torque / j.torque_limit if j.torque_limit > 0 else 0.0, default=None)
    if worst is not None:
        lines.append(
            f"torques (inverse dynamics, feet on the floor): highest share of its limit {worst.name} "
            f"{worst.peak_torque:.1f} / {worst.torque_limit:.1f} N m"
        )
    for step in d.velocity_steps:
        lines.append(
            f"impact step: {step.joint} {step.before:+.3f} -> {step.after:+.3f} rad/s at t = {step.time_s:.3f} s "
            f"({step.step:+.3f} rad/s in one sample, {step.implied_acceleration:.0f} rad/s^2 implied vs the "
            f"{step.acceleration_limit:g} rad/s^2 limit of the smooth motion): "
            "the instantaneous impact the design models"
        )
    sc = d.closest_approach
    if sc is not None:
        lines.append(
            f"self-collision: none over {sc['pairs']} link pairs (the simulator's); closest "
            f"{sc['links'][0]} / {sc['links'][1]} at {sc['distance_m'] * 1000:.1f} mm"
            if sc["distance_m"] > 0
            else f"self-collision: {sc['links'][0]} / {sc['links'][1]} overlap by {-sc['distance_m'] * 1000:.1f} mm"
        )
    ft = float(d.trial.meta.get("follow_through_s", 0.0))
    if ft > 0:
        lines.append(
            f"follow-through: {ft:.3f} s after the impact to rest (no velocity step at tf), then the swing-back"
        )
    for c in d.changes:
        lines.append(f"changed from the task: {c['message']}")
    for n in d.notes:
        lines.append(f"note: {n}")
    for v in d.violations:
        lines.append(f"LIMIT: {v.message}")
    for v in d.warnings:
        lines.append(f"warning: {v.message}")
    if not d.violations:
        lines.append("all limits respected")
    return "\n".join(lines)
