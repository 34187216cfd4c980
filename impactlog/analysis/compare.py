"""Designed vs measured, and a run with the collision vs one without: alignment and differences.

All functions take plain arrays (times [s], joint angles [rad], ZMP [m]); ``impactlog.analysis.trial``
feeds them from Trials.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from impactlog.analysis.metrics import REF_S
from impactlog.errors import AnalysisError


@dataclass(frozen=True)
class JointTracking:
    """Tracking error of one joint over the swing.

    Args:
        joint: joint name.
        rms_rad: root mean square of measured minus designed angle [rad].
        max_rad: largest absolute error [rad].
    """

    joint: str
    rms_rad: float
    max_rad: float


@dataclass(frozen=True)
class DesignComparison:
    """Designed vs measured motion of one impact.

    Args:
        offset_s: time of the designed motion's t = 0 on the measured clock [s] (alignment).
        aligned_by: how the offset was found ("joints" cross-correlation, "given", "none").
        t_contact_designed_s: designed contact time on the measured clock [s]; None if the design has none.
        contact_time_offset_s: measured minus designed contact time [s] (positive: the tool hit late).
        tool_speed_designed_mps: designed tool speed at contact [m/s]; None if unknown.
        tool_speed_measured_mps: measured tool speed just before contact [m/s]; None if unknown.
        swing_s: (start, end) of the window of the tracking errors on the measured clock [s].
        tracking: per joint RMS and max error over the swing, in the design's joint order.
    """

    offset_s: float
    aligned_by: str
    t_contact_designed_s: float | None
    contact_time_offset_s: float | None
    tool_speed_designed_mps: float | None
    tool_speed_measured_mps: float | None
    swing_s: tuple[float, float]
    tracking: tuple[JointTracking, ...]

    @property
    def tracking_rms_max_rad(self) -> float | None:
        """Largest per-joint RMS error [rad]."""
        return max((j.rms_rad for j in self.tracking), default=None)


@dataclass(frozen=True)
class ZmpComparison:
    """The ZMP response with the collision vs without it, both aligned on the (expected) contact.

    Each run's ZMP is taken from its pre-contact mean (the last 10 ms before contact) and projected on
    one horizontal ``axis`` fixed by the motion, not by the data: the tool's direction of motion at
    contact (or world +x). Positive is the way the tool was going. The collision pushes the robot
    against the tool's motion, so ``effect_along_m`` (with minus without) is negative; each run's own
    excursion also holds the motion's inertia (the arm stopping the tool, the swing-back), which is the
    same in both runs and may carry both excursions the same way.

    Args:
        t_contact_with_s: contact time of the run with the collision [s].
        t_contact_without_s: the same instant on the clock of the run without it [s].
        rms_difference_m: RMS over the window of the norm of the difference of the ZMP deviations [m].
        max_difference_m: largest norm of that difference [m].
        axis: (x, y) unit horizontal axis the signed values are measured along.
        axis_source: where the axis comes from: "tool motion at contact" or "world x".
        excursion_along_with_m: ZMP excursion along ``axis`` from the pre-contact mean, run with the
            collision: the signed value of largest magnitude from contact to the window's end [m].
        excursion_along_with_at_s: when, after the contact [s].
        excursion_along_without_m: the same for the run without the collision [m].
        excursion_along_without_at_s: when, after the (expected) contact [s].
        effect_along_m: the collision's own effect, the signed extreme along ``axis`` of (with minus
            without) after contact [m]; negative: the ZMP pushed against the tool's motion.
        effect_along_at_s: when, after the contact [s].
        opposite_sign: True when the two excursions along the axis have opposite signs (the
            collision's push outweighs the motion's own inertia).
        window_s: (before, after) the contact [s] of the comparison.
        aligned_by: how the contact instant was carried to the other run ("joints", "same clock", "given").
    """

    t_contact_with_s: float
    t_contact_without_s: float
    rms_difference_m: float
    max_difference_m: float
    axis: tuple[float, float]
    axis_source: str
    excursion_along_with_m: float
    excursion_along_with_at_s: float
    excursion_along_without_m: float
    excursion_along_without_at_s: float
    effect_along_m: float
    effect_along_at_s: float
    opposite_sign: bool
    window_s: tuple[float, float]
    aligned_by: str = "given"


def _uniform(t: np.ndarray, x: np.ndarray, grid: np.ndarray, *, hold: bool = False) -> np.ndarray:
    """Linear interpolation of (n, k) ``x`` onto ``grid`` (NaN outside, or the end values with ``hold``)."""
    out = np.empty((grid.size, x.shape[1]))
    edge = None if hold else np.nan
    for j in range(x.shape[1]):  # columns (joints), not samples
        out[:, j] = np.interp(grid, t, x[:, j], left=edge, right=edge)
    return out


def align_offset_s(
    t_measured_s: np.ndarray,
    q_measured: np.ndarray,
    t_designed_s: np.ndarray,
    q_designed: np.ndarray,
    *,
    max_shift_s: float | None = None,
) -> float:
    """Time on the measured clock of the designed motion's t = 0, by least squares on joint velocities.

    The lag minimises the sum over the design of the squared difference of the joint velocities
    (both on a uniform grid, the measured log zero beyond its ends), computed for every lag at once
    with FFT correlations. When the log repeats the motion (several blows), the first good match is
    taken (the best lag among the first lags whose cost is within 5 % of the design's energy of the
    best).

    Args:
        t_measured_s: (n,) measured times [s].
        q_measured: (n, j) measured joint angles [rad], same joints and order as ``q_designed``.
        t_designed_s: (m,) designed times [s].
        q_designed: (m, j) designed joint angles [rad].
        max_shift_s: largest |offset - (t_measured[0] - t_designed[0])| searched [s]; None: any.

    Returns:
        The offset [s]: designed time ``td`` happens at measured time ``td + offset``.

    Raises:
        AnalysisError: shapes disagree, or the designed motion does not move.
    """
    qm, qd = np.asarray(q_measured, float), np.asarray(q_designed, float)
    if qm.ndim != 2 or qd.ndim != 2 or qm.shape[1] != qd.shape[1]:
        raise AnalysisError(
            f"alignment: expected measured (n, j) and designed (m, j) joints, found {qm.shape} and {qd.shape}"
        )
    dt = float(min(np.median(np.diff(t_measured_s)), np.median(np.diff(t_designed_s))))
    gm = np.arange(t_measured_s[0], t_measured_s[-1] + 0.5 * dt, dt)
    gd = np.arange(t_designed_s[0], t_designed_s[-1] + 0.5 * dt, dt)
    vm = np.gradient(_uniform(t_measured_s, qm, gm, hold=True), dt, axis=0)
    vd = np.gradient(_uniform(t_designed_s, qd, gd, hold=True), dt, axis=0)
    if not (np.isfinite(vm).all() and np.isfinite(vd).all()):
        raise AnalysisError("alignment: the joint angles are not finite; fill the gaps or give the offset")
    if not np.abs(vd).max() > 0:
        raise AnalysisError("alignment: the designed motion does not move; give the offset instead")
    # least squares, not the bare correlation (a longer measured log has parts with more energy):
    # sum over the design of (vm[n + lag] - vd[n])^2 = energy of vm under the design - 2 corr + const
    c = np.zeros(gm.size + gd.size - 1)
    ones = np.ones(gd.size)
    from scipy.signal import correlate  # lazy: with --no-contact only (see analysis.filters)

    for j in range(qm.shape[1]):  # one FFT correlation per joint
        c += 2 * correlate(vm[:, j], vd[:, j], mode="full", method="fft")
        c -= correlate(vm[:, j] ** 2, ones, mode="full", method="fft")
    lags = np.arange(-(gd.size - 1), gm.size)  # measured index = designed index + lag
    if max_shift_s is not None:
        c = np.where(np.abs(lags) * dt <= max_shift_s, c, -np.inf)
    # a log of several blows matches the design several times about equally well: take the first
    # match, the best lag of the first run of lags within 5 % of the design's energy of the best fit
    energy = float(np.sum(vd**2))
    near = np.flatnonzero(c >= c.max() - 0.05 * energy)
    run = near[: int(np.argmax(np.diff(np.append(near, near[-1] + 2)) > 1)) + 1]
    k = int(run[np.argmax(c[run])])
    shift = 0.0
    if 0 < k < c.size - 1 and np.isfinite(c[k - 1]) and np.isfinite(c[k + 1]):
        denom = c[k - 1] - 2 * c[k] + c[k + 1]
        if denom < 0:
            shift = 0.5 * (c[k - 1] - c[k + 1]) / denom
    return float(gm[0] - gd[0] + (lags[k] + shift) * dt)


def tracking_errors(
    t_measured_s: np.ndarray,
    q_measured: np.ndarray,
    t_designed_s: np.ndarray,
    q_designed: np.ndarray,
    joints: Sequence[str],
    *,
    offset_s: float,
    window_s: tuple[float, float],
) -> tuple[JointTracking, ...]:
    """RMS and max of measured minus designed joint angles over a window of the measured clock.

    Args:
        t_measured_s: (n,) measured times [s].
        q_measured: (n, j) measured angles [rad].
        t_designed_s: (m,) designed times [s].
        q_designed: (m, j) designed angles [rad], same joints.
        joints: the j joint names.
        offset_s: designed t = 0 on the measured clock [s].
        window_s: (start, end) on the measured clock [s].

    Raises:
        AnalysisError: no measured sample in the window overlaps the design.
    """
    t = np.asarray(t_measured_s, float)
    sel = (t >= window_s[0]) & (t <= window_s[1])
    des = _uniform(np.asarray(t_designed_s, float) + offset_s, np.asarray(q_designed, float), t[sel])
    err = np.asarray(q_measured, float)[sel] - des
    ok = np.isfinite(err).all(axis=1)
    if not ok.any():
        raise AnalysisError(
            f"tracking: no measured sample between {window_s[0]:.3f} and {window_s[1]:.3f} s "
            "overlaps the designed motion"
        )
    err = err[ok]
    rms = np.sqrt(np.mean(err**2, axis=0))
    mx = np.abs(err).max(axis=0)
    return tuple(JointTracking(str(n), float(r), float(m)) for n, r, m in zip(joints, rms, mx, strict=True))


def compare_zmp_responses(
    t_with_s: np.ndarray,
    zmp_with: np.ndarray,
    t_contact_with_s: float,
    t_without_s: np.ndarray,
    zmp_without: np.ndarray,
    t_contact_without_s: float,
    *,
    pre_s: float = 0.1,
    post_s: float = 0.3,
    axis: tuple[float, float] | None = None,
    axis_source: str = "",
) -> ZmpComparison:
    """Difference of the ZMP responses of two runs of one motion, with and without the collision.

    Each ZMP is taken relative to where it is at the (expected) contact (its mean over the last
    10 ms before) and put on a common clock relative to that contact, from ``pre_s`` before to
    ``post_s`` after; the excursions are signed along ``axis`` (see ``ZmpComparison``).

    Args:
        t_with_s: (n,) times of the run with the collision [s].
        zmp_with: (n, 2) its ZMP [m].
        t_contact_with_s: its contact time [s].
        t_without_s: (m,) times of the run without the collision [s].
        zmp_without: (m, 2) its ZMP [m].
        t_contact_without_s: the instant the contact would have happened on its clock [s].
        pre_s: window before contact [s].
        post_s: window after contact [s].
        axis: (x, y) horizontal direction the excursions are signed along (normalised here), e.g. the
            tool's direction of motion at contact; None: world +x.
        axis_source: what ``axis`` is, for the report (default: "world x" when ``axis`` is None).

    Raises:
        AnalysisError: a run has no ZMP sample around the contact.
    """
    dt = float(np.median(np.diff(t_with_s)))
    # whole multiples of dt: the contact is exactly 0 (np.arange(-pre_s, ..., dt) puts it at -2e-15, which
    # counted the contact sample as "before")
    rel = np.arange(-round(pre_s / dt), round(post_s / dt) + 1) * dt
    za = _uniform(np.asarray(t_with_s, float) - t_contact_with_s, np.asarray(zmp_with, float)[:, :2], rel)
    zb = _uniform(np.asarray(t_without_s, float) - t_contact_without_s, np.asarray(zmp_without, float)[:, :2], rel)
    pre = rel < 0
    for name, z in (("with the collision", za), ("without the collision", zb)):
        if not np.isfinite(z[pre]).all(axis=1).any() or not np.isfinite(z[~pre]).all(axis=1).any():
            raise AnalysisError(
                f"ZMP comparison: the run {name} has no ZMP from {pre_s:.3f} s before to "
                f"{post_s:.3f} s after the contact"
            )
    if axis is None:
        axis, axis_source = (1.0, 0.0), axis_source or "world x"
    u = np.asarray(axis, dtype=np.float64)[:2]
    if not np.isfinite(u).all() or np.linalg.norm(u) == 0.0:
        raise AnalysisError(f"ZMP comparison: the axis {tuple(axis)} has no horizontal direction")
    u = u / np.linalg.norm(u)
    ref = (rel < 0) & (rel >= -REF_S - 0.5 * dt)  # where each ZMP is at the contact (it moves in the swing)
    if not ref.any():
        ref = pre & (rel == rel[pre].max())
    da = za - np.nanmean(za[ref], axis=0)
    db = zb - np.nanmean(zb[ref], axis=0)
    diff = np.linalg.norm(da - db, axis=1)
    after = rel[~pre]
    pa, pb = da[~pre] @ u, db[~pre] @ u

    def extreme(p: np.ndarray) -> tuple[float, float]:
        """The signed value of largest magnitude and its time after contact (NaN when none)."""
        ok = np.isfinite(p)
        if not ok.any():
            return float("nan"), float("nan")
        k = int(np.argmax(np.where(ok, np.abs(p), -1.0)))
        return float(p[k]), float(after[k])

    (ea, ta), (eb, tb), (ed, td) = extreme(pa), extreme(pb), extreme(pa - pb)
    return ZmpComparison(
        t_contact_with_s=float(t_contact_with_s),
        t_contact_without_s=float(t_contact_without_s),
        rms_difference_m=float(np.sqrt(np.nanmean(diff**2))),
        max_difference_m=float(np.nanmax(diff)),
        axis=(float(u[0]), float(u[1])),
        axis_source=axis_source or "given",
        excursion_along_with_m=ea,
        excursion_along_with_at_s=ta,
        excursion_along_without_m=eb,
        excursion_along_without_at_s=tb,
        effect_along_m=ed,
        effect_along_at_s=td,
        opposite_sign=bool(np.sign(ea) * np.sign(eb) < 0),
        window_s=(float(pre_s), float(post_s)),
    )
