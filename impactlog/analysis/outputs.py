"""An analysis of several inputs and the files it writes: PNG plots, one Markdown report, and each
trial saved with its impacts and phases added to its ``events`` signal (``impactlog analyze``).

The command line turns its flags into :class:`AnalyzeOptions` and prints the reports this returns.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from impactlog.analysis.events import events_signal, merge_events
from impactlog.analysis.plots import write_plots
from impactlog.analysis.report import ImpactReport, format_markdown
from impactlog.analysis.source import SourceOptions, analyze_source
from impactlog.analysis.trial_arrays import trial_arrays
from impactlog.names import EVENTS
from impactlog.store import Trial


@dataclass(frozen=True)
class AnalyzeOptions:
    """What to analyse every input with, and which files to write.

    Args:
        source: how each input is read and analysed (robot, sensor, tool, thresholds).
        design: the designed motion, already read (``impactlog.design.load_design``), for every input.
        design_offset_s: designed t = 0 on the measured clock [s]; None aligns by the joints.
        no_contact: a run of the same motion without the collision, for every input.
        plots_dir: write the PNG plots here (one sub-folder per input when there are several).
        markdown: write one Markdown report here (its plots beside it in ``<stem>_plots/`` unless
            ``plots_dir`` is given).
        events_out: save each trial with its impacts and phases in its ``events`` signal here (a
            folder per input, named after the input, when there are several).
    """

    source: SourceOptions = field(default_factory=SourceOptions)
    design: Trial | None = None
    design_offset_s: float | None = None
    no_contact: Trial | None = None
    plots_dir: str | os.PathLike[str] | None = None
    markdown: str | os.PathLike[str] | None = None
    events_out: str | os.PathLike[str] | None = None


def _plot_dir(options: AnalyzeOptions, i: int, path: str, many: bool) -> Path | None:
    if options.plots_dir is not None:
        out = Path(options.plots_dir)
    elif options.markdown is not None:
        md = Path(options.markdown)
        out = md.with_suffix("").parent / (md.stem + "_plots")
    else:
        return None
    return out / f"{i + 1:02d}_{Path(path).name}" if many else out


def save_with_events(trial: Trial, report: ImpactReport, out: str | os.PathLike[str]) -> None:
    """Save ``trial`` at ``out`` with the report's impacts and phases merged into its ``events`` signal."""
    with_events = trial.with_signals(list(trial))
    ev = merge_events(trial.get(EVENTS), events_signal(report.impacts, sensor=report.sensor))
    with_events.add(ev, replace_existing=True)
    with_events.save(out)


class _NoBar:
    """The progress bar when none is shown (stderr not a terminal): tqdm is not imported for it."""

    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: int = 1) -> None:
        return None

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        return None


def analyze_inputs(
    inputs: Sequence[str],
    options: AnalyzeOptions,
    *,
    note: Callable[[str], None] | None = None,
    progress: bool | None = None,
) -> list[ImpactReport]:
    """The report of every input, in order, with the files ``options`` asks for written as it goes.

    ``note`` is told each trial saved with its events (``wrote DIR (events: N impacts)``). ``progress``:
    a tqdm bar on stderr over the stages of every input (read + analysis, plots, events, Markdown: 5-9 s
    warm for a sample with ``--markdown``); None: when stderr is a terminal.
    """
    many = len(inputs) > 1
    reports: list[ImpactReport] = []
    stages = 1 + (options.plots_dir is not None or options.markdown is not None)
    stages += (options.events_out is not None) + (options.markdown is not None)
    bar: Any = _NoBar()
    if progress or (progress is None and sys.stderr.isatty()):  # tqdm's own rule; imported only then (~0.1 CPU-s)
        from tqdm import tqdm

        bar = tqdm(total=stages * len(inputs), desc="analyze", unit="stage", leave=False)
    with bar:
        for i, path in enumerate(inputs):
            bar.set_postfix_str(f"read+analyze {Path(path).name}", refresh=True)
            report, trial, robot = analyze_source(
                path,
                options.source,
                design=options.design,
                design_offset_s=options.design_offset_s,
                no_contact=options.no_contact,
                # the whole trial only when it is saved again (with its events)
                whole_trial=options.events_out is not None,
            )
            bar.update()
            reports.append(report)
            images: list[Path] = []
            plot_dir = _plot_dir(options, i, path, many)
            if plot_dir is not None:
                bar.set_postfix_str(f"plots {Path(path).name}", refresh=True)
                src = options.source
                arr = trial_arrays(trial, robot=robot, sensor=src.sensor, tool=src.tool, params=src.params())
                images = write_plots(report, arr, plot_dir)
                bar.update()
            if options.events_out is not None:
                out = Path(options.events_out) / Path(path).name if many else Path(options.events_out)
                save_with_events(trial, report, out)
                bar.update()
                if note is not None:
                    note(f"wrote {out} (events: {len(report.impacts)} impacts)")
            if options.markdown is not None:
                md = Path(options.markdown)
                text = format_markdown(report, images, relative_to=md.parent)
                md.parent.mkdir(parents=True, exist_ok=True)
                with md.open("w" if i == 0 else "a", encoding="utf-8") as fh:
                    fh.write(("\n" if i else "") + text)
                bar.update()
    return reports
