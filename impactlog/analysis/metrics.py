"""Per-impact metrics from plain arrays: force, impulse, tool speed and energy, ZMP and its margin.

Every function takes arrays on one clock (``t_s`` [s]) and a ``ContactWindow`` from
``impactlog.analysis.detection``, so that they run on synthetic data without a robot model; the
robot-dependent inputs (tool velocity, world ZMP, support polygon) are made in
``impactlog.analysis.trial``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog.analysis.detection import ContactWindow
from impactlog.analysis.filters import savgol_filter
from impactlog.errors import AnalysisError


@dataclass(frozen=True)
class ForceMetrics:
    """Force of one impact.

    Args:
        peak_force_n: largest magnitude of the baseline-free force [N].
        peak_force_along_motion_n: that force projected on the unit tool velocity just before contact
            [N] (signed: negative when the force opposes the motion); None without a direction.
        t_to_peak_s: time from contact start to the peak [s].
        impulse_ns: magnitude of the impulse vector, the integral of the force over the contact [N s].
        impulse_along_motion_ns: the impulse projected on the tool direction [N s]; None without one.
    """

    peak_force_n: float
    peak_force_along_motion_n: float | None
    t_to_peak_s: float
    impulse_ns: float
    impulse_along_motion_ns: float | None


def force_metrics(
    t_s: np.ndarray, residual: np.ndarray, window: ContactWindow, *, direction: np.ndarray | None = None
) -> ForceMetrics:
    """Peak, time to peak and impulse of one impact.

    Args:
        t_s: (n,) times [s].
        residual: (n, k) baseline-free force [N] (``Detection.residual``).
        window: the impact.
        direction: (k,) direction of the tool motion just before contact in the force's frame
            (normalised here), or None.

    Returns:
        The force metrics. The impulse integrates (trapezoid) from the sample before contact to the
        sample after its end, where the residual force is back at the noise level.
    """
    r = np.asarray(residual, dtype=np.float64)
    if r.ndim == 1:
        r = r[:, None]
    n = r.shape[0]
    lo, hi = max(window.i_start - 1, 0), min(window.i_end + 1, n - 1)
    seg_t = t_s[lo : hi + 1]
    impulse = np.trapezoid(r[lo : hi + 1], seg_t, axis=0)
    peak_vec = r[window.i_peak]
    u = None
    if direction is not None:
        d = np.asarray(direction, dtype=np.float64).reshape(-1)
        if d.shape[0] != r.shape[1]:
            raise AnalysisError(f"direction: expected {r.shape[1]} components like the force, found {d.shape[0]}")
        norm = float(np.linalg.norm(d))
        u = d / norm if norm > 0 and np.isfinite(norm) else None
    return ForceMetrics(
        peak_force_n=float(np.linalg.norm(peak_vec)),
        peak_force_along_motion_n=None if u is None else float(peak_vec @ u),
        t_to_peak_s=float(window.t_peak_s - window.t_contact_s),
        impulse_ns=float(np.linalg.norm(impulse)),
        impulse_along_motion_ns=None if u is None else float(impulse @ u),
    )


def kinetic_energy_j(mass_kg: float | None, speed_mps: float | None) -> float | None:
    """Translational kinetic energy ½ m v² [J] of the tool; None when either is unknown."""
    if mass_kg is None or speed_mps is None or not np.isfinite(speed_mps):
        return None
    return 0.5 * float(mass_kg) * float(speed_mps) ** 2


# --- ZMP ---------------------------------------------------------------------------------------


def convex_margin(points_xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distance [m] from each point to the boundary of a convex polygon (negative outside).

    Args:
        points_xy: (n, 2) points [m].
        polygon: (k, 2) vertices of a convex polygon [m], either orientation, k >= 3.

    Returns:
        (n,) distance to the nearest edge, positive inside, negative outside.
    """
    # dynamics.zmp_margin is the robot module's version (per-sample polygons); this one keeps the
    # metrics free of the robot stack (no pinocchio import), and test_analysis_robot checks they agree.
    poly = np.asarray(polygon, dtype=np.float64)
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise AnalysisError(f"support polygon: expected (k >= 3, 2) vertices, found shape {poly.shape}")
    a = poly
    b = np.roll(poly, -1, axis=0)
    area2 = float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    if area2 == 0:
        raise AnalysisError("support polygon has zero area")
    e = b - a  # (k, 2) edges
    el = np.linalg.norm(e, axis=1)
    # signed distance to each edge line, positive on the inner side
    cross = e[None, :, 0] * (pts[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (pts[:, None, 0] - a[None, :, 0])
    side = cross / el[None, :] * np.sign(area2)
    inside = (side >= 0).all(axis=1)
    # distance to the segments (for outside points the nearest segment, not line, matters)
    w = pts[:, None, :] - a[None, :, :]
    s = np.clip(np.sum(w * e[None], axis=2) / (el**2)[None, :], 0.0, 1.0)
    nearest = a[None] + s[..., None] * e[None]
    dist = np.linalg.norm(pts[:, None, :] - nearest, axis=2).min(axis=1)
    return np.where(inside, side.min(axis=1), -dist)


REF_S = 0.01  # ZMP excursions are measured from its mean over this window just before contact [s]


@dataclass(frozen=True)
class ZmpMetrics:
    """The ZMP around one impact.

    Args:
        before_m: mean ZMP (x, y) [m] over ``pre_s`` before contact.
        during_m: mean ZMP over the contact.
        after_m: mean ZMP over ``post_s`` after the contact.
        margin_before_m: smallest margin to the support polygon before contact [m]; None without polygon.
        margin_during_m: smallest margin during the contact.
        margin_after_m: smallest margin after the contact.
        margin_min_m: smallest of the three.
        excursion_m: largest distance of the ZMP from where it is at contact (its mean over the last
            10 ms before), from contact start to ``post_s`` after the end [m].
        excursion_delay_s: time of that largest excursion after the force peak [s].
        delay_s: delay from the force peak to the ZMP's deflection [s], by cross-correlation
            (``zmp_delay``); None when it cannot be estimated.
    """

    before_m: tuple[float, float]
    during_m: tuple[float, float]
    after_m: tuple[float, float]
    margin_before_m: float | None
    margin_during_m: float | None
    margin_after_m: float | None
    margin_min_m: float | None
    excursion_m: float
    excursion_delay_s: float
    delay_s: float | None


def _span(t_s: np.ndarray, t0: float, t1: float) -> slice:
    return slice(int(np.searchsorted(t_s, t0, side="left")), int(np.searchsorted(t_s, t1, side="right")))


def _mean_xy(z: np.ndarray) -> tuple[float, float]:
    if not z.size or not np.isfinite(z).any():
        return (float("nan"), float("nan"))
    m = np.nanmean(z, axis=0)
    return (float(m[0]), float(m[1]))


TREND_S = 0.02  # the ZMP's velocity just before contact, removed as the swing's own trend [s]
EARLY_FRACTION = 0.3  # the delay is the first correlation peak reaching this fraction of the largest


def zmp_delay(
    t_s: np.ndarray,
    force: np.ndarray,
    zmp_xy: np.ndarray,
    window: ContactWindow,
    *,
    max_lag_s: float = 0.3,
    pre_s: float = 0.1,
) -> float | None:
    """Delay [s] from the force peak to the ZMP's deflection, by cross-correlation.

    The ZMP's own motion of the swing is removed first: its velocity over the last 20 ms before
    contact is extrapolated as a straight line, and the deflection is the departure from it. The
    force magnitude over the contact (zero outside) is cross-correlated with the rate of change of
    that deflection along its main direction: the deflection moves fastest where the force acts, so a
    delayed step of the ZMP correlates best at its delay (the correlation is then the force pulse
    itself, centred on ``t_zmp - t_peak``). Lags run from contact start (the ZMP cannot answer
    before the contact) to ``max_lag_s``; the delay is the first local maximum of the correlation
    that reaches 30 % of the largest (a later, larger one is the swing-back or the robot's sway; a kink,
    where the ZMP stops following its trend, correlates about equally from its onset on), refined
    by a parabola through its neighbours. When the correlation does not fall after that peak (a
    kink: the ZMP leaves its trend and stays off it, so the correlation is a ramp to a plateau), the
    delay is the middle of the ramp, where the correlation reaches half the plateau.

    Args:
        t_s: (n,) times [s], uniform.
        force: (n,) force magnitude or (n, k) force [N] (its magnitude is used).
        zmp_xy: (n, 2) ZMP [m] (NaN where unknown).
        window: the impact.
        max_lag_s: longest delay searched [s].
        pre_s: window before contact [s] that must hold ZMP samples.

    Returns:
        The delay [s], or None when the ZMP is flat or unknown around the impact.
    """

    t = np.asarray(t_s, dtype=np.float64)
    seg = np.asarray(force, dtype=np.float64)[window.i_start : window.i_end + 1]  # only the contact's samples
    mag = np.linalg.norm(seg, axis=1) if seg.ndim == 2 else np.abs(seg)
    z = np.asarray(zmp_xy, dtype=np.float64).reshape(len(t), -1)
    i = window.i_start
    dt = float(np.median(np.diff(t[max(i - 50, 0) : i + 50])))
    pre = _span(t, window.t_contact_s - pre_s, window.t_contact_s - 0.5 * dt)
    post = _span(t, window.t_contact_s, window.t_end_s + max_lag_s + 2 * (window.t_end_s - window.t_contact_s))
    if pre.stop - pre.start < 2 or post.stop - post.start < 5:
        return None
    lo, hi = max(pre.start, 0), min(post.stop, len(t))
    zz = z[lo:hi]
    if not np.isfinite(zz).all():
        return None
    rw = max(5, int(round(0.01 / dt)) | 1)
    if rw > zz.shape[0]:
        return None
    vel = savgol_filter(zz, rw, 2, deriv=1, delta=dt)  # (m, 2) ZMP velocity
    tr = _span(t, window.t_contact_s - TREND_S, window.t_contact_s - 0.5 * dt)
    trs = slice(max(tr.start - lo, 0), max(tr.stop - lo, 1))
    v0 = vel[trs].mean(axis=0)
    tc = t[window.i_start]
    z_c = zz[max(window.i_start - 1 - lo, 0)]
    trend = z_c + np.outer(t[lo:hi] - tc, v0)
    dev = np.where((t[lo:hi] >= tc)[:, None], zz - trend, 0.0)  # departure from the swing's own motion
    k = int(np.argmax(np.linalg.norm(dev, axis=1)))
    nrm = float(np.linalg.norm(dev[k]))
    if not nrm > 0:
        return None
    u = dev[k] / nrm
    rate = (vel - v0) @ u
    rate[t[lo:hi] < tc - 0.5 * dt] = 0.0
    pulse = np.zeros(hi - lo)
    i0, i1 = window.i_start - lo, window.i_end - lo
    pulse[max(i0, 0) : i1 + 1] = mag
    if not pulse.any():
        return None
    # correlation c[L] = sum_t pulse[t] * rate[t + L], for L from contact start to max_lag samples
    lead = int(np.ceil((window.t_peak_s - window.t_contact_s) / dt)) + 1
    lags = np.arange(-lead, int(round(max_lag_s / dt)) + 1)
    idx = np.flatnonzero(pulse)
    tt = idx[None, :] + lags[:, None]
    ok = (tt >= 0) & (tt < rate.size)
    vals = np.where(ok, rate[np.clip(tt, 0, rate.size - 1)], 0.0)
    c = vals @ pulse[idx]
    if not c.max() > 0:
        return None
    # the first local maximum that reaches EARLY_FRACTION of the largest one (a later, larger one is the
    # swing-back or the robot's sway, not the answer to the impact)
    padded = np.concatenate([[-np.inf], c, [-np.inf]])
    is_max = (c >= padded[:-2]) & (c >= padded[2:]) & (c >= EARLY_FRACTION * c.max())
    j = int(np.flatnonzero(is_max)[0])
    # a kink (the ZMP leaves its trend and stays off it) makes the correlation a ramp to a plateau,
    # not a peak: its delay is the middle of the ramp, where the correlation reaches half the plateau
    width = (window.i_end - window.i_start + 1) + rw
    if j + 2 * width < c.size and bool(np.all(c[j : j + 2 * width] >= 0.8 * c[j])):
        below = np.flatnonzero(c[: j + 1] < 0.5 * c[j])
        if below.size:
            b = int(below[-1])
            frac = (0.5 * c[j] - c[b]) / (c[b + 1] - c[b])
            return float((lags[b] + frac) * dt)
    shift = 0.0
    if 0 < j < c.size - 1:
        denom = c[j - 1] - 2 * c[j] + c[j + 1]
        if denom < 0:
            shift = 0.5 * (c[j - 1] - c[j + 1]) / denom
    return float((lags[j] + shift) * dt)


def zmp_metrics(
    t_s: np.ndarray,
    zmp_xy: np.ndarray,
    window: ContactWindow,
    *,
    force: np.ndarray | None = None,
    polygon: np.ndarray | None = None,
    pre_s: float = 0.1,
    post_s: float = 0.3,
    max_lag_s: float = 0.3,
) -> ZmpMetrics:
    """ZMP before, during and after one impact, its margin, excursion and delay.

    Args:
        t_s: (n,) times [s].
        zmp_xy: (n, 2) ZMP [m] on the same clock (world, or any frame the polygon shares).
        window: the impact.
        force: (n,) or (n, k) baseline-free force [N] for the delay; None skips the delay.
        polygon: (k, 2) support polygon [m] in the ZMP's frame; None skips the margins.
        pre_s: window before contact [s].
        post_s: window after the contact [s].
        max_lag_s: longest ZMP delay searched [s].
    """
    t = np.asarray(t_s, dtype=np.float64)
    z = np.asarray(zmp_xy, dtype=np.float64)
    if z.ndim != 2 or z.shape[0] != t.shape[0] or z.shape[1] < 2:
        raise AnalysisError(f"zmp: expected shape ({t.shape[0]}, 2) on the force clock, found {z.shape}")
    z = z[:, :2]
    before = _span(t, window.t_contact_s - pre_s, window.t_contact_s - 1e-12)
    during = _span(t, window.t_contact_s, window.t_end_s)
    after = _span(t, window.t_end_s + 1e-12, window.t_end_s + post_s)
    # the deflection is measured from where the ZMP is at contact (it moves during the swing):
    # the mean over the last REF_S before contact (at least one sample)
    ref = _span(t, window.t_contact_s - REF_S, window.t_contact_s - 1e-12)
    if ref.stop - ref.start < 1:
        ref = slice(max(before.stop - 1, 0), before.stop)
    z0 = np.asarray(_mean_xy(z[ref]))
    seg = slice(during.start, after.stop)
    dev = np.linalg.norm(z[seg] - z0, axis=1)
    if dev.size and np.isfinite(dev).any():
        k = int(np.nanargmax(dev))
        exc, exc_t = float(dev[k]), float(t[seg.start + k] - window.t_peak_s)
    else:
        exc, exc_t = float("nan"), float("nan")
    margins: list[float | None] = [None, None, None]
    mmin = None
    if polygon is not None:
        for i, part in enumerate((before, during, after)):
            pts = z[part]
            pts = pts[np.isfinite(pts).all(axis=1)]
            margins[i] = float(convex_margin(pts, polygon).min()) if pts.size else None
        known = [m for m in margins if m is not None]
        mmin = min(known) if known else None
    delay = None if force is None else zmp_delay(t, force, z, window, max_lag_s=max_lag_s, pre_s=pre_s)
    return ZmpMetrics(
        _mean_xy(z[before]),
        _mean_xy(z[during]),
        _mean_xy(z[after]),
        margins[0],
        margins[1],
        margins[2],
        mmin,
        exc,
        exc_t,
        delay,
    )
