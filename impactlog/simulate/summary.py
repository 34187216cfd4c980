"""What a simulated run did, read back from its Trial (``summarize``): blows, hammer impacts and their peak
forces, self-collisions, torque saturation and the nail depth, for a command's or a script's report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog import names
from impactlog.simulate.options import EVENT_CODES, NAIL_DEPTH
from impactlog.store import Trial


@dataclass(frozen=True)
class RunSummary:
    """The figures of one simulated run.

    Args:
        duration_s: recorded duration [s].
        blows: repetitions of the motion.
        impact_s: start of each hammer impact [s].
        impact_peak_n: peak normal force of each [N].
        saturations: torque-saturation intervals (any joint).
        saturated_joints: the joints that saturated, sorted.
        self_collisions: the trial's self-collision notes (one per contact interval).
        self_collision_mode: the trial's ``self-collision: ...`` note.
        nail_depth_m: how far the nail was driven in all [m] (None: no nail).
        warnings: the trial's ``warning: ...`` notes (e.g. a follow-through played into the nail).
    """

    duration_s: float
    blows: int
    impact_s: tuple[float, ...]
    impact_peak_n: tuple[float, ...]
    saturations: int
    saturated_joints: tuple[str, ...]
    self_collisions: tuple[str, ...]
    self_collision_mode: str
    nail_depth_m: float | None
    warnings: tuple[str, ...] = ()

    def lines(self, wall_s: float | None = None) -> list[str]:
        """The report, one line per figure (``wall_s``: the run's wall-clock time, for the real-time factor)."""
        head = f"simulated {self.duration_s:.2f} s"
        if wall_s is not None and wall_s > 0:
            head += f" in {wall_s:.2f} s ({self.duration_s / wall_s:.1f}x real time)"
        head += f": {self.blows} blow(s), {len(self.impact_s)} impact(s)"
        if self.impact_peak_n:
            head += f", peak forces {', '.join(f'{v:.0f}' for v in self.impact_peak_n)} N"
        out = [head, *([self.self_collision_mode] if self.self_collision_mode else []), *self.self_collisions]
        if self.saturations:
            out.append(f"torque saturation: {self.saturations} interval(s), joints {', '.join(self.saturated_joints)}")
        if self.nail_depth_m is not None:
            out.append(f"nail driven {1e3 * self.nail_depth_m:.2f} mm")
        return [*out, *self.warnings]


def _rows(trial: Trial, code: str) -> tuple[np.ndarray, np.ndarray]:
    """(start times [s], values (n, 3)) of the simulated trial's events ``code``."""
    ev = trial.get(names.EVENTS)
    if ev is None or ev.rows == 0:
        return np.zeros(0), np.zeros((0, 3))
    sel = ev.column("code") == EVENT_CODES.index(code)
    return ev.t_s[sel], ev.values[sel]


def summarize(trial: Trial) -> RunSummary:
    """The figures of a Trial ``impactlog.simulate.simulate`` returned (or one it saved, read back)."""
    t_imp, v_imp = _rows(trial, "impact")
    _, v_sat = _rows(trial, "torque_saturation")
    ev = trial.get(names.EVENTS)
    joints = list(ev.attrs.get("joints", [])) if ev is not None else []
    sat_joints = sorted({joints[int(j)] if 0 <= int(j) < len(joints) else str(int(j)) for j in v_sat[:, 2]})
    mode = next((n for n in trial.notes if n.startswith("self-collision:")), "")
    depth = trial.get(NAIL_DEPTH)
    return RunSummary(
        duration_s=float(trial.duration_s),
        blows=len(trial.meta.get("blow_start_s", [])),
        impact_s=tuple(float(t) for t in t_imp),
        impact_peak_n=tuple(float(v) for v in v_imp[:, 2]),
        saturations=int(v_sat.shape[0]),
        saturated_joints=tuple(sat_joints),
        self_collisions=tuple(n for n in trial.notes if n.startswith("self-collision ")),
        self_collision_mode=mode,
        nail_depth_m=float(np.max(depth.values)) if depth is not None and depth.rows else None,
        warnings=tuple(n for n in trial.notes if n.startswith("warning: ")),
    )
