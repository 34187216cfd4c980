"""Impact analysis: find every impact in a force signal, measure it, compare design and result.

- ``detection``: ``detect_impacts`` (rate of change, adaptive threshold, tool speed drop).
- ``metrics``: force, impulse, energy, ZMP before/during/after, margin, delay, excursion (plain arrays).
- ``compare``: designed vs measured (alignment, contact offset, joint tracking), with vs without collision.
- ``events``: impacts and phases as the store's ``events`` signal.
- ``report``: the frozen ``Impact`` / ``ImpactReport`` values and their JSON, table and Markdown forms.
- ``trial``: ``analyze_trial`` (a Trial and a robot model) and ``analyze_arrays`` (no robot).
- ``source``: ``analyze_source`` (one input path -> its report: what ``impactlog analyze`` runs).
- ``time_at``: where to open a recording (``--at impact:2`` or ``--at 0.655``) and the events it knows.
- ``plots``: matplotlib PNGs (Agg) for the Markdown report.
"""

from __future__ import annotations

from impactlog.analysis.arrays import AnalysisParams, analyze_arrays
from impactlog.analysis.compare import (
    DesignComparison,
    JointTracking,
    ZmpComparison,
    align_offset_s,
    compare_zmp_responses,
    tracking_errors,
)
from impactlog.analysis.design_comparison import design_offset_s
from impactlog.analysis.detection import ContactWindow, Detection, DetectionParams, Rejected, detect_impacts
from impactlog.analysis.events import EVENT_CODES, event_labels, events_signal, merge_events, swing_phases
from impactlog.analysis.metrics import (
    ForceMetrics,
    ZmpMetrics,
    convex_margin,
    force_metrics,
    kinetic_energy_j,
    zmp_delay,
    zmp_metrics,
)
from impactlog.analysis.report import Impact, ImpactReport, format_markdown, format_text
from impactlog.analysis.source import SourceOptions, analyze_source, choose_robot
from impactlog.analysis.time_at import TimeAt, resolve_at, trial_events, with_detected_events
from impactlog.analysis.trial import analyze_trial
from impactlog.analysis.trial_arrays import TrialArrays, trial_arrays

__all__ = [
    "EVENT_CODES",
    "AnalysisParams",
    "ContactWindow",
    "DesignComparison",
    "Detection",
    "DetectionParams",
    "ForceMetrics",
    "Impact",
    "ImpactReport",
    "JointTracking",
    "Rejected",
    "SourceOptions",
    "TimeAt",
    "TrialArrays",
    "ZmpComparison",
    "ZmpMetrics",
    "align_offset_s",
    "analyze_arrays",
    "analyze_source",
    "analyze_trial",
    "choose_robot",
    "compare_zmp_responses",
    "convex_margin",
    "design_offset_s",
    "detect_impacts",
    "event_labels",
    "events_signal",
    "format_markdown",
    "format_text",
    "force_metrics",
    "kinetic_energy_j",
    "merge_events",
    "resolve_at",
    "swing_phases",
    "tracking_errors",
    "trial_arrays",
    "trial_events",
    "with_detected_events",
    "zmp_delay",
    "zmp_metrics",
]
