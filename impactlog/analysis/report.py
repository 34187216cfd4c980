"""The values an analysis produces (``Impact``, ``ImpactReport``) and their JSON, table and Markdown forms.

The JSON keys are stable (documented in the README's analysis section): a value that cannot be
computed is ``null``, never a missing key, and floats are plain numbers (NaN becomes ``null``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from impactlog.analysis.compare import DesignComparison, ZmpComparison

REPORT_VERSION = 1


@dataclass(frozen=True)
class Impact:
    """One impact and its metrics. Times are on the analysed trial's clock [s]; None = not computed.

    Args:
        index: 1-based number in the log.
        t_contact_s: contact start [s].
        t_peak_s: force peak [s].
        t_end_s: contact end [s].
        duration_s: contact duration [s].
        t_to_peak_s: contact start to peak [s].
        peak_force_n: peak magnitude of the baseline-free force [N].
        peak_force_along_motion_n: that force on the tool's unit velocity before contact [N] (negative: opposes it).
        impulse_ns: magnitude of the impulse over the contact [N s].
        impulse_along_motion_ns: impulse along the tool's motion [N s].
        rise_rate_n_per_s: mean rate of rise of the force, peak / time from contact to peak [N/s].
        tool_speed_before_mps: tool speed just before contact [m/s].
        tool_speed_after_mps: tool speed just after the contact [m/s].
        tool_energy_before_j: ½ m v² of the tool before [J].
        tool_energy_after_j: ½ m v² after [J].
        zmp_before_m: mean ZMP (x, y) before contact [m].
        zmp_during_m: mean ZMP during the contact [m].
        zmp_after_m: mean ZMP after the contact [m].
        zmp_margin_before_m: smallest ZMP margin to the support polygon before [m] (negative outside).
        zmp_margin_during_m: during [m].
        zmp_margin_after_m: after [m].
        zmp_margin_min_m: smallest of the three [m].
        zmp_delay_s: force peak to the ZMP deflection, by cross-correlation [s].
        zmp_excursion_m: largest distance (unsigned) of the ZMP from its pre-contact mean (the last
            10 ms before), contact start to 0.3 s after [m]; the signed excursion along the tool's motion
            is in the comparison with a run without collision (``ZmpComparison``).
        zmp_excursion_delay_s: time of that largest distance after the force peak [s].
        swing_start_s: start of the swing that ended in this impact [s].
        swing_back_end_s: end of the swing-back after it [s].
    """

    index: int
    t_contact_s: float
    t_peak_s: float
    t_end_s: float
    duration_s: float
    t_to_peak_s: float
    peak_force_n: float
    peak_force_along_motion_n: float | None
    impulse_ns: float
    impulse_along_motion_ns: float | None
    rise_rate_n_per_s: float
    tool_speed_before_mps: float | None = None
    tool_speed_after_mps: float | None = None
    tool_energy_before_j: float | None = None
    tool_energy_after_j: float | None = None
    zmp_before_m: tuple[float, float] | None = None
    zmp_during_m: tuple[float, float] | None = None
    zmp_after_m: tuple[float, float] | None = None
    zmp_margin_before_m: float | None = None
    zmp_margin_during_m: float | None = None
    zmp_margin_after_m: float | None = None
    zmp_margin_min_m: float | None = None
    zmp_delay_s: float | None = None
    zmp_excursion_m: float | None = None
    zmp_excursion_delay_s: float | None = None
    swing_start_s: float | None = None
    swing_back_end_s: float | None = None


@dataclass(frozen=True)
class ImpactReport:
    """Everything ``analyze`` found in one trial.

    Args:
        source: what was analysed (path or trial description).
        robot: robot model name ("" without one).
        sensor: the F/T sensor whose force was used.
        force_frame: frame of the analysed force ("world" when rotated with the robot, else the sensor's).
        tool: tool frame whose speed was measured ("" without).
        tool_mass_kg: mass used for the energies (None: unknown).
        speed_source: how the tool speed was obtained ("jacobian x filtered dq", ...; "" none).
        zmp_source: where the ZMP came from ("foot wrenches", "zmp signal", "multibody", "" none).
        impacts: the impacts in time order.
        rejected: candidates that were not impacts, as (t_contact_s, peak_force_n, reason).
        thresholds: detection thresholds: high_n, low_n, rate_n_per_s, noise_n, and the force's
            sample_period_s (the resolution of every time and duration).
        design: designed vs measured, when a design was given.
        no_contact: ZMP with vs without the collision, when a run without it was given.
        notes: what could not be computed, and why.
    """

    source: str
    robot: str
    sensor: str
    force_frame: str
    tool: str
    tool_mass_kg: float | None
    speed_source: str
    zmp_source: str
    impacts: tuple[Impact, ...]
    rejected: tuple[tuple[float, float, str], ...] = ()
    thresholds: dict[str, float] = field(default_factory=dict)
    design: DesignComparison | None = None
    no_contact: ZmpComparison | None = None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data with stable keys (see the README's analysis section)."""
        design = None
        if self.design is not None:
            d = asdict(self.design)
            d["tracking"] = [asdict(j) for j in self.design.tracking]
            d["tracking_rms_max_rad"] = self.design.tracking_rms_max_rad
            design = d
        return _clean(
            {
                "version": REPORT_VERSION,
                "source": self.source,
                "robot": self.robot,
                "sensor": self.sensor,
                "force_frame": self.force_frame,
                "tool": self.tool,
                "tool_mass_kg": self.tool_mass_kg,
                "speed_source": self.speed_source,
                "zmp_source": self.zmp_source,
                "n_impacts": len(self.impacts),
                "impacts": [asdict(i) for i in self.impacts],
                "rejected": [{"t_contact_s": t, "peak_force_n": f, "reason": r} for t, f, r in self.rejected],
                "thresholds": dict(self.thresholds),
                "design": design,
                "no_contact": None if self.no_contact is None else asdict(self.no_contact),
                "notes": list(self.notes),
            }
        )


def _clean(x: Any) -> Any:
    """NaN/inf -> None, tuples -> lists, numpy scalars -> Python numbers (recursively)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int):
        return x
    try:
        v = float(x)
    except (TypeError, ValueError):
        return x
    return v if math.isfinite(v) else None


# --- text --------------------------------------------------------------------------------------


def _f(v: Any, fmt: str, scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v * scale, fmt)


TABLE_COLUMNS: tuple[tuple[str, str, str, float], ...] = (
    # (header, Impact field, format, scale)
    ("#", "index", "d", 1),
    ("contact [s]", "t_contact_s", ".4f", 1),
    ("dur [ms]", "duration_s", ".1f", 1e3),
    ("to peak [ms]", "t_to_peak_s", ".1f", 1e3),
    ("peak [N]", "peak_force_n", ".1f", 1),
    ("along [N]", "peak_force_along_motion_n", ".1f", 1),
    ("impulse [N s]", "impulse_ns", ".3f", 1),
    ("v before [m/s]", "tool_speed_before_mps", ".3f", 1),
    ("v after [m/s]", "tool_speed_after_mps", ".3f", 1),
    ("ZMP margin [mm]", "zmp_margin_min_m", ".1f", 1e3),
    ("ZMP delay [ms]", "zmp_delay_s", ".1f", 1e3),
    ("ZMP max dist [mm]", "zmp_excursion_m", ".1f", 1e3),
)


def _axis(z: ZmpComparison) -> str:
    """``the tool's motion (x +1.00, y +0.00)`` or ``world x``."""
    what = "the tool's motion" if z.axis_source == "tool motion at contact" else z.axis_source
    x, y = (round(c, 2) + 0.0 for c in z.axis)  # + 0.0: no "-0.00"
    return f"{what} (x {x:+.2f}, y {y:+.2f})"


def _mm_at(v: float, t: float) -> str:
    """``+46.0 mm at +0.150 s`` (after the contact)."""
    return "n/a" if not math.isfinite(v) else f"{v * 1e3:+.1f} mm at {t:+.3f} s"


def _table(rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]


DETAIL_COLUMNS: tuple[tuple[str, str, str, float], ...] = (
    ("#", "index", "d", 1),
    ("peak [s]", "t_peak_s", ".4f", 1),
    ("end [s]", "t_end_s", ".4f", 1),
    ("impulse along [N s]", "impulse_along_motion_ns", ".3f", 1),
    ("rise [kN/s]", "rise_rate_n_per_s", ".1f", 1e-3),
    ("E before [J]", "tool_energy_before_j", ".4f", 1),
    ("E after [J]", "tool_energy_after_j", ".4f", 1),
    ("ZMP x before/during/after [mm]", "zmp_x", "", 1),
    ("margin before/during/after [mm]", "zmp_margins", "", 1),
    ("ZMP max dist at [ms]", "zmp_excursion_delay_s", ".1f", 1e3),
    ("swing [s]", "swing_start_s", ".3f", 1),
    ("swing-back end [s]", "swing_back_end_s", ".3f", 1),
)


def _cell(imp: Impact, key: str, fmt: str, scale: float) -> str:
    if key == "zmp_x":
        xs = [None if p is None else p[0] for p in (imp.zmp_before_m, imp.zmp_during_m, imp.zmp_after_m)]
        return " / ".join(_f(x, ".1f", 1e3) for x in xs)
    if key == "zmp_margins":
        ms = (imp.zmp_margin_before_m, imp.zmp_margin_during_m, imp.zmp_margin_after_m)
        return " / ".join(_f(m, ".1f", 1e3) for m in ms)
    return _f(getattr(imp, key), fmt, scale)


def impact_rows(
    impacts: Sequence[Impact], columns: tuple[tuple[str, str, str, float], ...] = TABLE_COLUMNS
) -> list[list[str]]:
    """Header and one row of formatted cells per impact (``TABLE_COLUMNS`` or ``DETAIL_COLUMNS``)."""
    rows = [[h for h, _, _, _ in columns]]
    for imp in impacts:
        rows.append([_cell(imp, k, fmt, s) for _, k, fmt, s in columns])
    return rows


def format_text(report: ImpactReport) -> str:
    """A terminal summary: one table row per impact, then design and no-collision comparisons."""
    lines = [
        f"{report.source}: sensor {report.sensor} (force in {report.force_frame}), "
        f"{len(report.impacts)} impact{'s' if len(report.impacts) != 1 else ''}"
    ]
    if not report.impacts:
        lines.append(
            "  no impact found (threshold "
            f"{report.thresholds.get('high_n', float('nan')):.1f} N on the baseline-free force)"
        )
    else:
        lines += ["  " + s for s in _table(impact_rows(report.impacts))]
    for t, f, why in report.rejected:
        lines.append(f"  not an impact at {t:.4f} s ({f:.1f} N): {why}")
    if report.design is not None:
        d = report.design
        lines.append(
            f"  design: t=0 at {d.offset_s:.4f} s ({d.aligned_by}); contact "
            f"{_f(d.contact_time_offset_s, '+.1f', 1e3)} ms vs designed "
            f"({_f(d.t_contact_designed_s, '.4f')} s); tool speed {_f(d.tool_speed_measured_mps, '.3f')} "
            f"m/s measured vs {_f(d.tool_speed_designed_mps, '.3f')} designed"
        )
        if d.tracking:
            worst = sorted(d.tracking, key=lambda j: -j.rms_rad)[:5]
            lines.append(
                f"  tracking over {d.swing_s[0]:.3f}..{d.swing_s[1]:.3f} s, worst RMS [deg]: "
                + ", ".join(
                    f"{j.joint} {math.degrees(j.rms_rad):.2f} (max {math.degrees(j.max_rad):.2f})" for j in worst
                )
            )
    if report.no_contact is not None:
        z = report.no_contact
        lines.append(
            f"  ZMP vs run without collision: RMS diff {z.rms_difference_m * 1e3:.1f} mm, max "
            f"{z.max_difference_m * 1e3:.1f} mm; ZMP excursion along {_axis(z)} from the pre-contact mean: "
            f"{_mm_at(z.excursion_along_with_m, z.excursion_along_with_at_s)} with, "
            f"{_mm_at(z.excursion_along_without_m, z.excursion_along_without_at_s)} without"
            + (" (opposite sign)" if z.opposite_sign else " (same sign)")
            + f"; the collision's effect (with - without) {_mm_at(z.effect_along_m, z.effect_along_at_s)}"
        )
    for note in report.notes:
        lines.append(f"  note: {note}")
    return "\n".join(lines)


def format_markdown(report: ImpactReport, images: Sequence[Path] = (), *, relative_to: Path | None = None) -> str:
    """A Markdown report (tables and the PNG plots) for papers and lab notes."""
    out = [f"# Impact analysis: {report.source}", ""]
    out.append(
        f"- sensor: `{report.sensor}` (force in `{report.force_frame}`); robot: {report.robot or '-'}; "
        f"tool: {report.tool or '-'} (mass {_f(report.tool_mass_kg, '.3f')} kg)"
    )
    out.append(f"- tool speed from: {report.speed_source or '-'}; ZMP from: {report.zmp_source or '-'}")
    th = report.thresholds
    out.append(
        f"- detection: threshold {_f(th.get('high_n'), '.1f')} N, contact bound {_f(th.get('low_n'), '.1f')} N,"
        f" rate {_f(th.get('rate_n_per_s'), '.0f')} N/s, noise {_f(th.get('noise_n'), '.2f')} N,"
        f" force sampled every {_f(th.get('sample_period_s'), '.1f', 1e3)} ms"
    )
    out.append("")
    out.append(f"## Impacts ({len(report.impacts)})")
    out.append("")
    if report.impacts:
        rows = impact_rows(report.impacts)
        out.append("| " + " | ".join(rows[0]) + " |")
        out.append("|" + "---:|" * len(rows[0]))
        out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
        rows = impact_rows(report.impacts, DETAIL_COLUMNS)
        out += ["", "| " + " | ".join(rows[0]) + " |", "|" + "---:|" * len(rows[0])]
        out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    else:
        out.append("No impact found.")
    if report.rejected:
        out += ["", "Candidates that are not impacts:", ""]
        out += [f"- {t:.4f} s, {f:.1f} N: {why}" for t, f, why in report.rejected]
    if report.design is not None:
        d = report.design
        out += [
            "",
            "## Designed vs measured",
            "",
            f"- designed t = 0 at {d.offset_s:.4f} s on the measured clock ({d.aligned_by})",
            f"- contact: measured minus designed {_f(d.contact_time_offset_s, '+.1f', 1e3)} ms",
            f"- tool speed at contact: measured {_f(d.tool_speed_measured_mps, '.3f')} m/s, designed "
            f"{_f(d.tool_speed_designed_mps, '.3f')} m/s",
        ]
        if d.tracking:
            out += [
                "",
                f"Joint tracking over {d.swing_s[0]:.3f} .. {d.swing_s[1]:.3f} s:",
                "",
                "| joint | RMS [deg] | max [deg] |",
                "|---|---:|---:|",
            ]
            out += [
                f"| {j.joint} | {math.degrees(j.rms_rad):.3f} | {math.degrees(j.max_rad):.3f} |" for j in d.tracking
            ]
    if report.no_contact is not None:
        z = report.no_contact
        out += [
            "",
            "## With vs without the collision",
            "",
            f"- ZMP difference: RMS {z.rms_difference_m * 1e3:.2f} mm, max {z.max_difference_m * 1e3:.2f} mm",
            f"- ZMP excursion along {_axis(z)} from the pre-contact mean: with the collision "
            f"{_mm_at(z.excursion_along_with_m, z.excursion_along_with_at_s)}, without "
            f"{_mm_at(z.excursion_along_without_m, z.excursion_along_without_at_s)}"
            + (" (opposite sign)" if z.opposite_sign else " (same sign: the motion's own inertia dominates)"),
            f"- the collision's effect (with - without, along the same axis): "
            f"{_mm_at(z.effect_along_m, z.effect_along_at_s)}",
        ]
    if images:
        out += ["", "## Plots", ""]
        for p in images:
            rel = Path(p)
            if relative_to is not None:
                try:
                    rel = Path(p).resolve().relative_to(relative_to.resolve())
                except ValueError:
                    rel = Path(p).resolve()
            out.append(f"![{rel.stem}]({rel.as_posix()})")
            out.append("")
    if report.notes:
        out += ["", "## Notes", ""] + [f"- {n}" for n in report.notes]
    return "\n".join(out).rstrip() + "\n"
