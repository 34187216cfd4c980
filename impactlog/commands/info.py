"""``impactlog info PATH... [--json]``: what a trial or a raw log holds."""

from __future__ import annotations

import argparse
import json
import warnings
from typing import Any

from impactlog import parsers
from impactlog.commands.common import add_clock_option, add_input_options
from impactlog.names import NS_PER_S
from impactlog.store import Trial


def describe(trial: Trial) -> dict[str, Any]:
    """A JSON-ready summary: role, robot, duration and per signal rows, columns, rate, span, unit, frame."""
    signals = {}
    for s in trial:
        signals[s.name] = {
            "rows": s.rows,
            "columns": list(s.columns),
            "rate_hz": None if s.rows < 2 else round(s.rate_hz, 6),
            "t_start_s": None if not s.rows else s.t_ns[0] / NS_PER_S,
            "t_end_s": None if not s.rows else s.t_ns[-1] / NS_PER_S,
            "unit": s.unit,
            "frame": s.frame,
            "kind": s.kind,
        }
    return {
        "role": trial.role,
        "robot": trial.robot,
        "duration_s": trial.duration_s,
        "start_ns": trial.start_ns,
        "sources": list(trial.sources),
        "notes": list(trial.notes),
        "meta": trial.meta,
        "signals": signals,
    }


def format_text(path: str, d: dict[str, Any]) -> str:
    """The summary as an aligned table for the terminal."""
    lines = [
        f"{path}",
        f"  role {d['role']}, robot {d['robot'] or '?'}, duration {d['duration_s']:.3f} s"
        + (f", starts at {d['start_ns']} ns (epoch)" if d["start_ns"] is not None else ""),
    ]
    for note in d["notes"]:
        lines.append(f"  note: {note}")
    rows = [("signal", "rows", "cols", "rate [Hz]", "t [s]", "unit", "frame", "columns")]
    for name, s in d["signals"].items():
        cols = s["columns"]
        shown = ", ".join(cols[:6]) + (f", ... (+{len(cols) - 6})" if len(cols) > 6 else "")
        span = "-" if s["t_start_s"] is None else f"{s['t_start_s']:.3f}..{s['t_end_s']:.3f}"
        rate = "-" if s["rate_hz"] is None else f"{s['rate_hz']:.1f}"
        rows.append((name, str(s["rows"]), str(len(cols)), rate, span, s["unit"], s["frame"], shown))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r[:-1], widths, strict=False)) + "  " + r[-1])
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the summary of every PATH."""
    out = {}
    for path in args.paths:
        with warnings.catch_warnings():  # the notes are in the summary; no second copy on stderr
            warnings.simplefilter("ignore", parsers.ParserWarning)
            out[path] = describe(parsers.read(path, robot=args.robot, lenient=args.lenient, clock=args.clock))
    if args.json:
        print(json.dumps(out[args.paths[0]] if len(args.paths) == 1 else out, indent=2))
    else:
        print("\n\n".join(format_text(p, d) for p, d in out.items()))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog info`` (its parser, help line and description: ``impactlog.cli``)."""
    p.add_argument("paths", nargs="+", metavar="PATH")
    p.add_argument("--json", action="store_true", help="print one JSON object (keyed by path when several)")
    add_input_options(p)
    add_clock_option(p)
    p.set_defaults(func=run)
