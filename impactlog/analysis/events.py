"""Impacts and motion phases as the store's ``events`` signal.

One row per event at its start time, columns ``names.EVENT_COLUMNS`` (``code``, ``duration_s``,
``value``); ``code`` indexes ``Signal.attrs["codes"]`` = ``EVENT_CODES``:

- ``swing``: from the tool leaving rest to contact; value = tool speed before contact [m/s].
- ``contact``: the contact; duration = contact duration, value = impulse [N s].
- ``impact``: the force peak (duration 0); value = peak force [N].
- ``swing_back``: from the end of contact to the tool at rest again; value = tool speed after contact [m/s].

``attrs["units"]`` names the unit of ``value`` per code. Phases need the tool speed; without it only
``contact`` and ``impact`` rows are written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from impactlog import names
from impactlog.analysis.detection import ContactWindow
from impactlog.analysis.report import Impact
from impactlog.store import Signal

EVENT_CODES = ("swing", "contact", "impact", "swing_back")
EVENT_UNITS = {"swing": "m/s", "contact": "N s", "impact": "N", "swing_back": "m/s"}
SWING, CONTACT, IMPACT, SWING_BACK = range(4)
SWING_BACK_MIN = 0.1  # a swing-back moves the tool at least this fraction of the swing's speed


def _first_rest(v: np.ndarray, fraction: float, min_peak: float = 0.0) -> int | None:
    """First index where ``v`` falls below ``fraction`` of its running maximum, once that maximum
    has reached ``min_peak`` (None: never)."""
    if not v.size:
        return None
    rm = np.maximum.accumulate(v)
    hit = np.flatnonzero((v < fraction * rm) & (rm > 0) & (rm >= min_peak))
    return int(hit[0]) if hit.size else None


def swing_phases(
    t_s: np.ndarray,
    speed: np.ndarray,
    windows: Sequence[ContactWindow],
    *,
    speed_after: np.ndarray | None = None,
    rest_fraction: float = 0.1,
) -> list[tuple[float, float]]:
    """Start of the swing before, and end of the swing-back after, each impact [s].

    Going back in time from contact, the swing starts where the tool speed first falls below
    ``rest_fraction`` of the largest speed met so far (the swing's speed); going forward from where the
    tool's speed stops falling after the contact, the swing-back ends where it first falls below
    ``rest_fraction`` of the largest speed since then, once that has reached a tenth of the swing's speed (a tool that
    stops at the contact and stays there ends its swing-back at once). Both stop at the
    neighbouring impacts and at the ends of the log.

    Args:
        t_s: (n,) times [s] (the force clock).
        speed: (n,) tool speed [m/s] (for the swing: causally filtered, not smeared back from the impact).
        windows: the impacts, in time order.
        speed_after: (n,) tool speed for the swing-back (anti-causally filtered); ``speed`` when None.
        rest_fraction: speed fraction taken as rest.

    Returns:
        One (swing_start_s, swing_back_end_s) per window.
    """
    t = np.asarray(t_s, float)
    v = np.nan_to_num(np.asarray(speed, float), nan=0.0)
    va = v if speed_after is None else np.nan_to_num(np.asarray(speed_after, float), nan=0.0)
    out = []
    for k, w in enumerate(windows):
        lo = windows[k - 1].i_end + 1 if k else 0
        hi = windows[k + 1].i_start - 1 if k + 1 < len(windows) else t.size - 1
        before = v[lo : w.i_start][::-1]  # backwards in time from contact
        r0 = _first_rest(before, rest_fraction)
        start = t[w.i_start - 1 - r0] if r0 is not None else t[lo]
        after = va[w.i_end + 1 : hi + 1]
        # the swing's speed: its largest from the swing's start to contact (not from earlier motions,
        # which a computation of the tool speed around the impacts alone would not see)
        swing = float(before[: (r0 + 1) if r0 is not None else before.size].max()) if before.size else 0.0
        # the tool may still be slowing down when the contact window ends: the swing-back starts where its
        # speed stops falling (else that tail's own running maximum would make the stop a "rest")
        rising = np.flatnonzero(np.diff(after) >= 0)
        s0 = int(rising[0]) if rising.size else 0
        # the swing-back is a motion of its own: rest counts once the tool has moved at a tenth
        # of the swing's speed (else the tool stopped at the contact and stayed: it ends there)
        r1 = _first_rest(after[s0:], rest_fraction, SWING_BACK_MIN * swing)
        if r1 is None and after.size and after[s0:].max() < SWING_BACK_MIN * swing:
            r1 = 0
        end = t[w.i_end + 1 + s0 + r1] if r1 is not None else t[hi]
        out.append((float(start), float(end)))
    return out


def event_labels(events: Signal) -> list[str]:
    """The code name of every row of an ``events`` signal (``attrs["codes"]``: a list indexed by the
    code, or a mapping from the code, as a string or a number); the number itself where none is given."""
    codes = events.attrs.get("codes", [])
    out = []
    for c in events.column("code").astype(int):
        if isinstance(codes, list | tuple) and 0 <= c < len(codes):
            out.append(str(codes[c]))
        elif isinstance(codes, Mapping):
            out.append(str(codes.get(str(c), codes.get(c, c))))
        else:
            out.append(str(c))
    return out


def events_signal(impacts: Sequence[Impact], *, name: str = names.EVENTS, sensor: str = "") -> Signal:
    """The ``events`` signal of the impacts (and their phases, where known).

    Args:
        impacts: from ``ImpactReport.impacts``.
        name: signal name.
        sensor: F/T sensor the impacts were found on (kept in ``attrs``).

    Returns:
        A canonical ``events`` signal; rows in time order (times rounded to ns, strictly increasing).
    """
    rows: list[tuple[float, int, float, float]] = []
    for imp in impacts:
        if imp.swing_start_s is not None and imp.swing_start_s < imp.t_contact_s:
            rows.append(
                (
                    imp.swing_start_s,
                    SWING,
                    imp.t_contact_s - imp.swing_start_s,
                    np.nan if imp.tool_speed_before_mps is None else imp.tool_speed_before_mps,
                )
            )
        rows.append((imp.t_contact_s, CONTACT, imp.duration_s, imp.impulse_ns))
        rows.append((imp.t_peak_s, IMPACT, 0.0, imp.peak_force_n))
        if imp.swing_back_end_s is not None and imp.swing_back_end_s > imp.t_end_s:
            rows.append(
                (
                    imp.t_end_s,
                    SWING_BACK,
                    imp.swing_back_end_s - imp.t_end_s,
                    np.nan if imp.tool_speed_after_mps is None else imp.tool_speed_after_mps,
                )
            )
    rows.sort(key=lambda r: (r[0], r[1]))
    t_ns = np.array([round(r[0] * names.NS_PER_S) for r in rows], dtype=np.int64)
    if t_ns.size > 1:  # phases may share a sample time with a neighbour: keep strict order, 1 ns apart
        t_ns = np.maximum.accumulate(t_ns - np.arange(t_ns.size)) + np.arange(t_ns.size)
    values = np.array([[r[1], r[2], r[3]] for r in rows], dtype=np.float64).reshape(-1, 3)
    attrs = {"codes": list(EVENT_CODES), "units": dict(EVENT_UNITS), "source": "impactlog.analysis"}
    if sensor:
        attrs["sensor"] = sensor
    return Signal.canonical(name, t_ns, values, names.EVENT_COLUMNS, attrs=attrs)


def merge_events(existing: Signal | None, ours: Signal) -> Signal:
    """The trial's ``events`` with the analysis's rows added (``existing`` None: ``ours``).

    Rows an earlier analysis added (their codes are listed in ``attrs["analysis_codes"]``) are
    replaced. The other rows (a simulator's contacts, a designer's impact instant...) keep their
    codes; a code of ours whose name they already use gets the suffix `` (analysis)``. Times that
    coincide are moved 1 ns apart to keep the time strictly increasing.
    """
    if existing is None or not existing.rows or existing.attrs.get("source") == ours.attrs.get("source"):
        return ours
    codes = list(existing.attrs.get("codes", []))
    prev = set(existing.attrs.get("analysis_codes", []))
    row_codes = existing.values[:, 0].astype(np.int64)
    keep = np.array([not (0 <= c < len(codes) and codes[c] in prev) for c in row_codes], dtype=bool)
    ours_codes = list(ours.attrs.get("codes", []))
    names_: list[str] = []
    for c in ours_codes:
        name = c if (c not in codes or c in prev) else f"{c} (analysis)"
        if name in codes and name not in prev:  # the suffixed name taken too (unlikely)
            name = f"{c} (impactlog analysis)"
        if name not in codes:
            codes.append(name)
        names_.append(name)
    remap = np.array([codes.index(n) for n in names_], dtype=np.float64)
    vals = ours.values.copy()
    vals[:, 0] = remap[vals[:, 0].astype(np.int64)]
    t = np.concatenate([existing.t_ns[keep], ours.t_ns])
    v = np.concatenate([existing.values[keep], vals])
    order = np.lexsort((v[:, 0], t))
    t, v = t[order], v[order]
    if t.size > 1:
        t = np.maximum.accumulate(t - np.arange(t.size)) + np.arange(t.size)
    our_units = dict(ours.attrs.get("units", {}))
    units = {
        **dict(existing.attrs.get("units", {})),
        **{n: our_units.get(c, "") for n, c in zip(names_, ours_codes, strict=True)},
    }
    attrs = {**dict(existing.attrs), "codes": codes, "units": units, "analysis_codes": names_}
    for k in ("sensor",):
        if k in ours.attrs:
            attrs[f"analysis_{k}"] = ours.attrs[k]
    return Signal.canonical(existing.name, t, v, existing.columns, attrs=attrs)
