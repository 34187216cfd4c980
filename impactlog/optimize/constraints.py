"""The feasibility checks of one candidate, each with a value, a limit and a normalised violation.

A design is feasible when every check passes. A check that fails gives a violation >= 0 in units of
its own scale (how far past the limit, over the limit or a natural size), so that the optimiser can
rank infeasible candidates by how far they are from feasibility (Deb's feasibility rules) without ever
mixing them with feasible ones; a candidate that could not be measured at all (the designer refused
it, the robot fell) has an infinite violation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from impactlog.optimize.spec import Constraints

if TYPE_CHECKING:
    from impactlog.design.checks import Violation

FAILED = math.inf
"""Violation of a candidate that could not be measured (design error, fall)."""


@dataclass(frozen=True)
class Check:
    """One constraint on one candidate.

    Attributes:
        name: ``design_limits``, ``self_collision``, ``zmp_margin``, ``joint_position``,
            ``joint_velocity``, ``torque``, ``contact_window``, ``impacts``.
        value: what was measured (its unit in ``COLUMNS``).
        ok: the constraint holds.
        violation: 0 when it holds, else how far past the limit, normalised (>= 0).
        message: one line saying what is wrong (empty when it holds).
    """

    name: str
    value: float
    ok: bool
    violation: float
    message: str = ""


COLUMNS: dict[str, str] = {
    "design_limits": "number of limits the designed motion breaks",
    "self_collision": "seconds of self-contact of the designed motion, summed over the colliding pairs [s]",
    "zmp_margin": "smallest simulated ZMP margin over the run [m]",
    "joint_position": "largest excursion of a simulated joint past its position limits [rad]",
    "joint_velocity": "largest simulated |dq| / velocity limit",
    "torque": "largest simulated |tau| / effort limit",
    "contact_window": "worst first-contact time offset from the designed impact [s]",
    "impacts": "impacts found by the analysis per simulated blow (smallest)",
}
"""Check name -> what its value is (the table's ``c_<name>`` columns)."""


def design_checks(c: Constraints, violations: Sequence[Violation], collisions: Sequence[Violation]) -> list[Check]:
    """The designer's findings as checks.

    Args:
        c: the constraints.
        violations: ``Design.violations`` (objects with kind, value, limit, message).
        collisions: the designer's self-collision findings (``Design.warnings`` of kind ``collision``,
            and violations of that kind).
    """
    out = []
    if c.design_limits:
        lim = [v for v in violations if v.kind != "collision"]
        size = 0.0
        for v in lim:
            if v.kind == "zmp":
                size += (v.limit - v.value) / max(abs(v.limit), 0.01)
            elif v.kind == "position":
                size += abs(v.value - v.limit)
            else:
                size += max(abs(v.value) - abs(v.limit), 0.0) / max(abs(v.limit), 1e-9)
        msg = "; ".join(v.message for v in lim[:3]) + (f" (and {len(lim) - 3} more)" if len(lim) > 3 else "")
        out.append(Check("design_limits", float(len(lim)), not lim, max(size, 1e-6) if lim else 0.0, msg))
    if c.self_collision:
        secs = float(sum(v.value for v in collisions))
        msg = "; ".join(v.message for v in list(collisions)[:2])
        out.append(Check("self_collision", secs, not collisions, max(secs, 1e-3) if collisions else 0.0, msg))
    return out


def simulation_checks(
    c: Constraints,
    *,
    blows: int,
    zmp_margin_m: float,
    q_excess_rad: float,
    dq_ratio: float,
    torque_ratio: float,
    saturation_s: float,
    contact_offsets_s: Sequence[float],
    impacts_per_blow: Sequence[int],
) -> list[Check]:
    """The checks on a simulated run.

    Args:
        c: the constraints.
        blows: blows simulated.
        zmp_margin_m: smallest simulated ZMP margin [m] (NaN: no ZMP).
        q_excess_rad: largest excursion of a joint past its limits [rad] (0 inside).
        dq_ratio: largest |dq| / velocity limit.
        torque_ratio: largest |tau| / effort limit.
        saturation_s: longest time a joint spends above ``c.max_torque_ratio`` x its effort limit [s].
        contact_offsets_s: first hammer contact of each blow minus its designed impact [s] (NaN: none).
        impacts_per_blow: impacts the analysis found in each blow.
    """
    out = []
    if c.min_zmp_margin_m is not None:
        lim = c.min_zmp_margin_m
        ok = bool(np.isfinite(zmp_margin_m) and zmp_margin_m >= lim)
        out.append(
            Check(
                "zmp_margin",
                zmp_margin_m,
                ok,
                0.0 if ok else (lim - zmp_margin_m if np.isfinite(zmp_margin_m) else 1.0) / max(abs(lim), 0.005),
                "" if ok else f"simulated ZMP margin {zmp_margin_m * 1e3:.1f} mm < {lim * 1e3:g} mm",
            )
        )
    if c.joint_limits:
        ok = q_excess_rad <= 1e-4
        out.append(
            Check(
                "joint_position",
                q_excess_rad,
                ok,
                0.0 if ok else q_excess_rad,
                "" if ok else f"a simulated joint leaves its limits by {math.degrees(q_excess_rad):.2f} deg",
            )
        )
        ok = dq_ratio <= 1.0
        out.append(
            Check(
                "joint_velocity",
                dq_ratio,
                ok,
                0.0 if ok else dq_ratio - 1.0,
                "" if ok else f"a simulated joint reaches {dq_ratio:.2f} x its velocity limit",
            )
        )
    if c.max_torque_ratio is not None:
        over = torque_ratio > c.max_torque_ratio
        ok = not over or saturation_s <= c.max_saturation_s + 1e-9
        if c.max_saturation_s > 0:
            allowed = f"allowed {c.max_torque_ratio:g} for {c.max_saturation_s * 1e3:g} ms"
            size = (saturation_s - c.max_saturation_s) / c.max_saturation_s
        else:
            allowed = f"allowed {c.max_torque_ratio:g}"
            size = (torque_ratio - c.max_torque_ratio) / c.max_torque_ratio
        out.append(
            Check(
                "torque",
                torque_ratio,
                ok,
                0.0 if ok else size + 1e-3,
                ""
                if ok
                else f"a simulated joint torque reaches {torque_ratio:.3f} x its effort limit for "
                f"{saturation_s * 1e3:.0f} ms ({allowed})",
            )
        )
    if c.contact_window_s is not None:
        lo, hi = c.contact_window_s
        offs = np.asarray(contact_offsets_s, dtype=float)
        missing = int(np.count_nonzero(~np.isfinite(offs)))
        ok_offs = offs[np.isfinite(offs)]
        outside = np.maximum(lo - ok_offs, ok_offs - hi).clip(min=0.0) if ok_offs.size else np.zeros(0)
        worst = float(ok_offs[np.argmax(np.abs(ok_offs))]) if ok_offs.size else math.nan
        ok = missing == 0 and not np.any(outside > 0)
        msg = ""
        if missing:
            msg = f"the hammer touched nothing in {missing} of {blows} blow(s)"
        elif not ok:
            msg = (
                f"first contact {worst * 1e3:+.1f} ms from the designed impact (window {lo * 1e3:+g}..{hi * 1e3:+g} ms)"
            )
        out.append(
            Check(
                "contact_window",
                worst,
                ok,
                0.0 if ok else float(missing + outside.sum() / (hi - lo)),
                msg,
            )
        )
    if c.min_impacts > 0:
        found = min(impacts_per_blow) if len(impacts_per_blow) else 0
        ok = found >= c.min_impacts
        out.append(
            Check(
                "impacts",
                float(found),
                ok,
                0.0 if ok else float(c.min_impacts - found),
                "" if ok else f"the analysis found {found} impact(s) in a blow (needs {c.min_impacts})",
            )
        )
    return out
