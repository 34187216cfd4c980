"""The designed motion at every blow: one design (one blow) repeated on a multi-blow log's clock.

A task designs one blow; a log holds as many as the robot struck. The design is aligned once
(``impactlog.analysis.trial.design_offset_s``: least squares on the joint velocities, or a given offset),
which picks the blow it matches; every other blow gets the same design shifted by the spacing of the
log's impacts (its ``events`` signal, or those ``impactlog.analysis`` detects), so ``--at impact:N``
compares blow N. Each copy is cut where the next one starts; between copies the ghost is hidden.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from impactlog import names
from impactlog.store import Signal, Trial

IMPACT_CODES = ("impact", "designed_impact")
"""Event codes that mark an impact (a log's detected ones first)."""


def event_times_ns(trial: Trial, code: str) -> np.ndarray:
    """Start times [ns] of the events of kind ``code`` in ``trial``'s ``events`` signal (empty if none)."""
    ev = trial.get(names.EVENTS)
    if ev is None or ev.rows == 0 or "code" not in ev.columns:
        return np.zeros(0, dtype=np.int64)
    codes = ev.attrs.get("codes", [])
    labels = [str(codes[int(c)]) if 0 <= int(c) < len(codes) else str(int(c)) for c in ev.column("code")]
    sel = np.array([lab == code for lab in labels], dtype=bool)
    return np.asarray(ev.t_ns[sel], dtype=np.int64)


def blow_offsets_ns(measured: Trial, designed: Trial, offset_ns: int) -> tuple[list[int], str | None]:
    """Shifts [ns] of the designed motion, one per blow of ``measured`` (``offset_ns`` for the blow it matches).

    Returns:
        The offsets (``[offset_ns]`` when the log has one impact or none, or the design has no impact
        event) and a note of what was done (None when nothing was repeated).
    """
    measured_impacts = event_times_ns(measured, "impact")
    design_impacts = np.concatenate([event_times_ns(designed, c) for c in IMPACT_CODES])
    if measured_impacts.size < 2 or design_impacts.size != 1:
        return [int(offset_ns)], None
    at = int(design_impacts[0]) + int(offset_ns)  # where the aligned design strikes on the log's clock
    ref = int(measured_impacts[np.argmin(np.abs(measured_impacts - at))])
    offsets = [int(offset_ns) + int(t - ref) for t in measured_impacts]
    return offsets, (
        f"designed motion repeated at each of the log's {measured_impacts.size} impacts "
        f"(shifts {', '.join(f'{o / names.NS_PER_S:+.3f}' for o in offsets)} s)"
    )


def repeat_design(
    designed: Trial, offsets_ns: Sequence[int], keep: Sequence[str]
) -> tuple[Trial, list[tuple[int, int]]]:
    """``designed`` shifted by each offset and joined, signals ``keep`` only; each copy ends where the next starts.

    Returns:
        The joined trial and each copy's span (first, last sample time) [ns] on the new clock.
    """
    offsets = sorted(int(o) for o in offsets_ns)
    t0, t1 = designed.t_start_ns, designed.t_end_ns
    starts = [t0 + o for o in offsets]
    spans: list[tuple[int, int]] = []
    out: list[Signal] = []
    for name in keep:
        sig = designed.get(name)
        if sig is None:
            continue
        parts_t, parts_v = [], []
        for k, o in enumerate(offsets):
            t = sig.t_ns + o
            if k + 1 < len(offsets):
                sel = t < starts[k + 1]
                t = t[sel]
                vals = sig.values[sel]
            else:
                vals = sig.values
            parts_t.append(t)
            parts_v.append(vals)
        out.append(
            Signal(
                sig.name,
                np.concatenate(parts_t),
                np.concatenate(parts_v),
                sig.columns,
                unit=sig.unit,
                frame=sig.frame,
                kind=sig.kind,
                attrs=dict(sig.attrs),
            )
        )
    for k, o in enumerate(offsets):
        end = t1 + o if k + 1 == len(offsets) else min(t1 + o, starts[k + 1] - 1)
        spans.append((t0 + o, end))
    return designed.with_signals(out), spans
