"""The ZMP and the support polygon of a Trial on a clock: from the foot wrenches with a robot (else its
``zmp`` signal, else the multibody model), the polygon of the soles in contact at any sample."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from impactlog import dynamics, names
from impactlog.analysis.arrays import PolygonAt
from impactlog.analysis.trial_signals import joints_for_analysis
from impactlog.contacts import TrialBase, trial_base
from impactlog.errors import AnalysisError, ImpactlogError
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import hold_on_clock
from impactlog.store import Trial


def zmp_and_polygon(
    trial: Trial, t_ns: np.ndarray, robot: RobotModel | None, *, base: TrialBase | None = None
) -> tuple[np.ndarray | None, PolygonAt | None, str, list[str]]:
    """ZMP (n, 2) on ``t_ns``, the support polygon, where it came from, and notes. ``base``: the trial's
    :func:`~impactlog.contacts.trial_base` on ``t_ns`` when the caller has it (else found here, its rule
    in the notes)."""
    notes: list[str] = []
    q = trial.get(names.Q)
    feet = {s: trial.get(names.wrench(s)) for s in names.FOOT_SENSORS}
    have_feet = all(v is not None for v in feet.values())
    if robot is not None and q is not None:
        qf = joints_for_analysis(robot, q, t_ns)
        tb = base
        if tb is None:
            tb = trial_base(robot, trial, t_ns, qf)
            if tb.note:
                notes.append(tb.note)
        b, foot = tb.given, tb.foot
        wrenches = None
        if have_feet:
            wrenches = {
                s: np.nan_to_num(hold_on_clock(sig.select(names.WRENCH_COLUMNS), t_ns))  # damaged samples: 0
                for s, sig in feet.items()
                if sig is not None
            }

        def polygon_at(i: int) -> np.ndarray:
            return support_polygon_at(
                robot,
                qf[i : i + 1],
                None if b is None else b[i : i + 1],
                None if wrenches is None else {s: v[i : i + 1] for s, v in wrenches.items()},
                foot,
            )

        def polygons_at(rows: Sequence[int]) -> list[np.ndarray | ImpactlogError]:
            r = np.asarray(rows, dtype=np.int64)
            w = None if wrenches is None else {s: v[r] for s, v in wrenches.items()}
            return support_polygons_at(robot, qf[r], None if b is None else b[r], w, foot)

        poly: PolygonAt | None = None
        try:
            polygon_at(0)  # fails early (no soles, no foot loaded) with the reason
            poly = PolygonAt(polygon_at, polygons_at)
        except ImpactlogError as exc:
            notes.append(f"no support polygon: {exc}")
        if wrenches is not None:
            return dynamics.zmp_from_wrenches(robot, qf, b, wrenches, foot=foot)[:, :2], poly, "foot wrenches", notes
        zsig = trial.get(names.ZMP)
        if zsig is not None and zsig.frame in ("", "world"):
            return zsig.resample(t_ns, method="linear").values[:, :2], poly, "zmp signal", notes
        z = dynamics.zmp_multibody(robot, t_ns / names.NS_PER_S, qf, b, foot=foot)[:, :2]
        notes.append("ZMP from the multibody model (joint motion only; no foot wrenches in the log)")
        return z, poly, "multibody", notes
    zsig = trial.get(names.ZMP)
    if zsig is not None:
        if zsig.frame not in ("", "world"):
            notes.append(f"ZMP signal is in frame '{zsig.frame}', used as is (no robot to move it to the world)")
        return zsig.resample(t_ns, method="linear").values[:, :2], None, "zmp signal", notes
    return None, None, "", notes


def support_polygons_at(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray] | None,
    foot: str = "rsole",
) -> list[np.ndarray | ImpactlogError]:
    """The (k, 2) support polygon [m] (counter-clockwise, world) at every sample of ``q`` (``base`` and
    ``wrenches`` on the same samples; ``dynamics.support_polygon``: the soles loaded above its contact
    force, else those on the floor), in one pass; an AnalysisError where no foot is in contact."""
    hulls = dynamics.support_polygon(robot, q, base, wrenches, foot=foot)
    out: list[np.ndarray | ImpactlogError] = []
    for i in range(len(hulls)):
        hull = hulls[i]
        if hull.shape[0] < 3:
            out.append(
                AnalysisError(
                    f"no foot in contact (vertical force < {dynamics.CONTACT_FZ_N:g} N on every sole, "
                    "or soles off the floor)"
                )
            )
        else:
            out.append(np.asarray(hull, dtype=np.float64))
    return out


def support_polygon_at(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray] | None,
    foot: str = "rsole",
) -> np.ndarray:
    """(k, 2) support polygon [m] at the first sample of ``q`` (:func:`support_polygons_at`).

    Raises:
        AnalysisError: no foot in contact there.
    """
    got = support_polygons_at(
        robot,
        q[:1],
        None if base is None else base[:1],
        None if wrenches is None else {s: v[:1] for s, v in wrenches.items()},
        foot,
    )[0]
    if isinstance(got, ImpactlogError):
        raise got
    return got
