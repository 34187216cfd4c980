"""analysis.outputs.analyze_inputs: what `impactlog analyze` runs, called as a library (no argparse)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from impactlog import names
from impactlog.analysis.events import events_signal, merge_events
from impactlog.analysis.outputs import AnalyzeOptions, analyze_inputs
from impactlog.analysis.source import SourceOptions, analyze_source
from impactlog.store import Trial

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "nailing_trial"


def test_analyze_inputs_writes_what_it_is_asked_and_reports_as_analyze_source(tmp_path: Path) -> None:
    """Two inputs: one report each, equal to analyze_source's; the trials saved with their events; one
    Markdown file holding both reports, with their plots in one folder per input."""
    src = SourceOptions(no_robot=True)
    one, _, _ = analyze_source(SAMPLE, src)
    assert one.impacts, "the sample has blows"
    notes: list[str] = []
    md = tmp_path / "report.md"
    reports = analyze_inputs(
        [str(SAMPLE), str(SAMPLE)],
        AnalyzeOptions(source=src, markdown=md, events_out=tmp_path / "ev"),
        note=notes.append,
    )
    assert [r.to_dict() for r in reports] == [one.to_dict(), one.to_dict()]
    saved = Trial.load(tmp_path / "ev" / SAMPLE.name)
    ev = saved[names.EVENTS]
    original = Trial.load(SAMPLE)
    want = merge_events(original.get(names.EVENTS), events_signal(one.impacts, sensor=one.sensor))
    np.testing.assert_array_equal(ev.t_ns, want.t_ns)  # the documented merge of the log's events and ours
    np.testing.assert_array_equal(ev.values, want.values)
    for sig in original:  # the other signals saved as they were
        if sig.name != names.EVENTS:
            np.testing.assert_array_equal(saved[sig.name].values, sig.values)
    assert notes == [f"wrote {tmp_path / 'ev' / SAMPLE.name} (events: {len(one.impacts)} impacts)"] * 2
    text = md.read_text(encoding="utf-8")
    assert text.count(f"# Impact analysis: {SAMPLE}\n") == 2
    # a Markdown report brings its plots, beside it, one folder per input when there are several
    images = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
    assert {Path(i).parent for i in images} == {Path(f"report_plots/{k:02d}_{SAMPLE.name}") for k in (1, 2)}
    assert all((md.parent / i).stat().st_size > 0 for i in images)


def test_analyze_inputs_writes_nothing_unless_asked(tmp_path: Path) -> None:
    """No plots, Markdown or events folder: the reports only, and the working folder untouched."""
    reports = analyze_inputs([str(SAMPLE)], AnalyzeOptions(source=SourceOptions(no_robot=True)))
    assert len(reports) == 1 and reports[0].impacts
    assert list(tmp_path.iterdir()) == []
