"""Impact detection on a force signal: contact start, peak and end of every impact in a log.

The force of a wrist (or any) F/T sensor during a swing holds a constant offset, the slowly varying
inertial and gravity forces of the tool and noise; an impact is a short, steep pulse on top. The
detector

1. removes a running-median baseline (window ``baseline_window_s``, several times an impact's
   duration, so the pulse does not move it; the offset and the inertial bump of the swing go with it),
2. finds the samples where the magnitude of the residual force exceeds an adaptive threshold
   (median + ``k_high`` robust standard deviations of the residual magnitude, never below
   ``min_peak_force_n``) and grows each run down to the low threshold (``k_low``) on both sides,
3. computes the baseline again with every candidate's pulse taken out (a quadratic fitted to the
   force on both sides) and a quadratic Savitzky-Golay smoother over the baseline window (it follows
   the top of a swing's force where the median flattens it), and bounds each candidate on this
   residual where the force falls below ``edge_fraction`` of its peak,
4. keeps a candidate only when its rising edge is steep (the Savitzky-Golay rate of change of the
   residual magnitude exceeds median + ``k_rate`` robust standard deviations of the rate, and the
   rise from contact to peak is shorter than ``max_rise_s``) and, when the tool speed is known, when
   the tool speed drops across it by at least ``min_speed_drop`` (a fraction of the speed before),
   and, when the tool velocity is known in the force's frame, when the force pushes the robot back
   against the motion (the arm stopping the tool by itself pulls it forward instead),
5. refines contact start and end to a sub-sample time by extending the edges to zero force.

Every threshold is reported with the result, and every rejected candidate with the reason.
The work is column-wise (the median and Savitzky-Golay filters of ``analysis.filters``); only the candidate
runs, a handful per log, are visited in Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impactlog.analysis.filters import median_filter, savgol_filter
from impactlog.errors import AnalysisError
from impactlog.spatial import row_norms

MAD_TO_SIGMA = 1.4826  # robust standard deviation of Gaussian noise from its median absolute deviation


@dataclass(frozen=True)
class DetectionParams:
    """Tuning of ``detect_impacts``; the defaults suit a wrist F/T sensor at 200 Hz to 10 kHz.

    Args:
        baseline_window_s: running-median window [s] of the baseline; must exceed twice the longest
            impact, and be shorter than the swing's inertial force changes.
        rate_window_s: Savitzky-Golay window [s] of the rate of change (at least 5 samples).
        k_high: detection threshold, robust standard deviations of the residual magnitude above its median.
        k_low: threshold [same units] that bounds contact start and end.
        k_rate: rate threshold, robust standard deviations of the rate of change above its median.
        min_peak_force_n: smallest peak [N] reported as an impact, whatever the noise.
        max_rise_s: longest contact-to-peak time [s] of an impact; slower rises are inertial forces.
        merge_gap_s: candidates closer than this [s] are one impact (rebounds, ringing).
        min_speed_drop: fraction of the tool speed before contact that must be lost across the
            contact when a speed is given (0 disables the check).
        speed_window_s: averaging window [s] of the speeds just before contact and just after.
        edge_fraction: contact start and end are where the force falls below this fraction of the
            peak (or the low threshold, whichever is higher), so that the ringing of the arm after a
            stiff contact does not lengthen it; rebounds within ``merge_gap_s`` stay in.
        direction_check: with a tool velocity, reject a force that pulls the robot along the motion.
    """

    baseline_window_s: float = 0.25
    rate_window_s: float = 0.005
    k_high: float = 8.0
    k_low: float = 3.0
    k_rate: float = 6.0
    min_peak_force_n: float = 5.0
    max_rise_s: float = 0.04
    merge_gap_s: float = 0.01
    min_speed_drop: float = 0.2
    speed_window_s: float = 0.01
    edge_fraction: float = 0.1
    direction_check: bool = True


@dataclass(frozen=True)
class ContactWindow:
    """One detected impact: sample indices and times into the force clock.

    Args:
        i_start: first sample in contact.
        i_peak: sample of the largest (lightly smoothed) residual force magnitude.
        i_end: last sample in contact.
        t_contact_s: time of contact start [s].
        t_peak_s: time of the force peak [s].
        t_end_s: time of contact end [s].
        peak_rate_n_per_s: largest rate of change of the force magnitude on the rising edge (the
            Savitzky-Golay derivative of the rate test, over at least 5 samples) [N/s].
    """

    i_start: int
    i_peak: int
    i_end: int
    t_contact_s: float
    t_peak_s: float
    t_end_s: float
    peak_rate_n_per_s: float

    @property
    def duration_s(self) -> float:
        """Contact duration [s]."""
        return self.t_end_s - self.t_contact_s


@dataclass(frozen=True)
class Rejected:
    """A candidate that crossed the force threshold but is not an impact, and why."""

    t_contact_s: float
    t_peak_s: float
    peak_force_n: float
    reason: str


@dataclass(frozen=True, eq=False)
class Detection:
    """Result of ``detect_impacts``.

    Args:
        windows: the impacts, in time order.
        rejected: candidates that failed the rate, rise-time or speed test.
        residual: (n, k) force minus baseline [N] (the baseline computed with the impacts taken out).
        baseline: (n, k) baseline [N].
        high_n: detection threshold on the residual magnitude [N].
        low_n: contact start/end threshold [N].
        rate_threshold_n_per_s: rate-of-change threshold [N/s].
        noise_n: robust standard deviation of the residual magnitude [N].
    """

    windows: tuple[ContactWindow, ...]
    rejected: tuple[Rejected, ...]
    residual: np.ndarray = field(repr=False)
    baseline: np.ndarray = field(repr=False)
    high_n: float
    low_n: float
    rate_threshold_n_per_s: float
    noise_n: float

    @property
    def magnitude(self) -> np.ndarray:
        """(n,) residual force magnitude [N]."""
        return row_norms(self.residual)


EXACT_MEDIAN_MAX = 63  # windows up to this many samples are filtered exactly


def running_median(x: np.ndarray, win: int) -> np.ndarray:
    """Running median of (n, k) ``x`` over ``win`` samples along axis 0 (ends: nearest value).

    Windows of up to 63 samples use the exact median filter (``analysis.filters.median_filter``, equal
    to scipy's). Longer ones (a 0.25 s baseline at 1 kHz is 251 samples; the exact filter costs
    O(n win)) take the median of blocks of about
    ``win / 16`` samples, the running median of those block medians over the window, and linear
    interpolation back to every sample: O(n log b), a few ms per 100 k samples, and as robust to a
    short pulse (it moves at most ``ceil(pulse / b) + 1`` of the ~16 blocks in a window).
    """
    n = x.shape[0]
    if win <= EXACT_MEDIAN_MAX or n < 4 * win:
        return median_filter(x, win)
    b = max(1, win // 16)
    nb = -(-n // b)
    pad = np.concatenate([x, np.repeat(x[-1:], nb * b - n, axis=0)])
    blocks = np.median(pad.reshape(nb, b, x.shape[1]), axis=1)
    bw = max(3, (win // b) | 1)
    smooth = median_filter(blocks, bw)
    centres = (np.arange(nb) * b + 0.5 * (b - 1)).astype(np.float64)
    out = np.empty_like(x)
    idx = np.arange(n, dtype=np.float64)
    for j in range(x.shape[1]):  # columns (force components), not samples
        out[:, j] = np.interp(idx, centres, smooth[:, j])
    return out


def _robust(x: np.ndarray) -> tuple[float, float]:
    """Median and robust standard deviation (1.4826 MAD) of ``x``."""
    med = float(np.median(x))
    return med, MAD_TO_SIGMA * float(np.median(np.abs(x - med)))


def _as_2d(force: np.ndarray, n: int) -> np.ndarray:
    f = np.asarray(force, dtype=np.float64)
    if f.ndim == 1:
        f = f[:, None]
    if f.ndim != 2 or f.shape[0] != n:
        raise AnalysisError(f"force: expected shape ({n},) or ({n}, k) to match the {n} times, found {f.shape}")
    return f


def _bridge_quadratic(x: np.ndarray, lo: int, hi: int, context: int) -> None:
    """Replace ``x[lo:hi+1]`` (in place) by a quadratic fitted (least squares, per column) to the
    ``context`` samples on each side; a straight line between the ends without enough context."""
    n = x.shape[0]
    left = np.arange(max(lo - context, 0), lo)
    right = np.arange(hi + 1, min(hi + 1 + context, n))
    if left.size < 3 or right.size < 3:
        _bridge(x, max(lo - 1, 0), min(hi + 1, n - 1))
        return
    idx = np.concatenate([left, right])
    c = 0.5 * (lo + hi)
    u = (idx - c) / max(hi - lo, 1)
    a = np.stack([np.ones_like(u), u, u * u], axis=1)
    coef, *_ = np.linalg.lstsq(a, x[idx], rcond=None)
    uu = (np.arange(lo, hi + 1) - c) / max(hi - lo, 1)
    x[lo : hi + 1] = np.stack([np.ones_like(uu), uu, uu * uu], axis=1) @ coef


def _bridge(x: np.ndarray, lo: int, hi: int) -> None:
    """Replace ``x[lo:hi+1]`` (in place) by the straight line between its end samples."""
    if hi - lo < 2:
        return
    w = np.linspace(0.0, 1.0, hi - lo + 1)[:, None]
    x[lo : hi + 1] = x[lo] * (1.0 - w) + x[hi] * w


def _edge_time(t: np.ndarray, mag: np.ndarray, a: int, b: int, *, rising: bool) -> float:
    """Sub-sample time where the force of an edge starts (rising) or ends (falling) [s].

    A straight line is fitted to the edge between 10 % and 60 % of the peak and extended to zero
    force; the result stays within three samples (or a quarter of the edge) outside the threshold
    crossing (``t[a]`` rising, ``t[b]`` falling), else the crossing is kept. An edge of one or two
    samples is extended by a line through the crossing sample and its neighbour outside the contact.
    """
    seg = slice(a, b + 1)
    tt, mm = t[seg], mag[seg]
    peak = float(mag[b] if rising else mag[a])
    # the edge is the run of samples from the peak outwards down to the first one below 10 %: a noise
    # sample above 10 % after the force has gone (which may extend the contact to the threshold
    # crossing, see _main_pulse) is not part of the edge's line
    low = np.flatnonzero((mm[::-1] if rising else mm) < 0.1 * peak)
    edge = np.zeros(mm.shape[0], dtype=bool)
    stop = int(low[0]) if low.size else mm.shape[0]
    (edge[::-1] if rising else edge)[:stop] = True
    sel = edge & (mm >= 0.1 * peak) & (mm <= 0.6 * peak)
    crossing = float(t[a] if rising else t[b])
    if np.count_nonzero(sel) < 2:
        # too few samples on the edge (a stiff contact of a few samples): the line through the crossing
        # sample and its neighbour outside, extended to zero force, stays between the two samples
        j = a - 1 if rising else b + 1
        if j < 0 or j >= t.shape[0]:
            return crossing
        k = a if rising else b
        dm = float(mag[k] - mag[j])
        if dm <= 0:
            return crossing
        t_zero = float(t[k] + (t[j] - t[k]) * mag[k] / dm)
        return float(np.clip(t_zero, min(t[j], t[k]), max(t[j], t[k])))
    slope, icpt = np.polyfit(tt[sel], mm[sel], 1)
    if (slope <= 0) if rising else (slope >= 0):
        return crossing
    t_zero = float(-icpt / slope)
    reach = max(3 * float(t[1] - t[0]), 0.25 * abs(float(t[b] - t[a])))
    if rising and crossing - reach <= t_zero <= crossing:
        return t_zero
    if not rising and crossing <= t_zero <= crossing + reach:
        return t_zero
    return crossing


def _main_pulse(mag: np.ndarray, lo: int, hi: int, ip: int, bound: float, gap: int, strong: float) -> tuple[int, int]:
    """Shrink ``[lo, hi]`` to the run of samples above ``bound`` around the peak ``ip`` (one sample
    below it does not break the run), plus the runs that follow within ``gap`` samples and reach
    ``strong`` (rebounds; a noise spike just above ``bound`` does not lengthen the contact)."""
    idx = np.flatnonzero(mag[lo : hi + 1] > bound) + lo
    if not idx.size:
        return lo, hi
    groups = np.split(idx, np.flatnonzero(np.diff(idx) > 2) + 1)
    k = next((j for j, g in enumerate(groups) if g[0] <= ip <= g[-1]), None)
    if k is None:
        return lo, hi
    first, last = k, k
    while (
        last + 1 < len(groups)
        and groups[last + 1][0] - groups[last][-1] <= gap + 1
        and (mag[groups[last + 1]].max() >= strong)
    ):
        last += 1
    while first > 0 and groups[first][0] - groups[first - 1][-1] <= gap + 1 and mag[groups[first - 1]].max() >= strong:
        first -= 1
    return int(groups[first][0]), int(groups[last][-1])


def _along_motion(
    t: np.ndarray, velocity: np.ndarray, residual: np.ndarray, lo: int, ip: int, window_s: float
) -> float | None:
    """The residual force at the peak projected on the unit tool velocity just before contact [N]."""
    i0 = min(int(np.searchsorted(t, t[lo] - window_s, side="left")), max(lo - 1, 0))
    seg = velocity[i0:lo]
    if not seg.size or not np.isfinite(seg).all():
        return None
    d = seg.mean(axis=0)
    norm = float(np.linalg.norm(d))
    return float(residual[ip] @ d / norm) if norm > 0 else None


def speed_before_after(
    t_s: np.ndarray, speed: np.ndarray, t_contact_s: float, t_end_s: float, window_s: float
) -> tuple[float, float]:
    """Mean speed over ``window_s`` just before contact and just after its end.

    Args:
        t_s: (n,) times [s].
        speed: (n,) tool speed [m/s] (NaN where unknown).
        t_contact_s: contact start [s].
        t_end_s: contact end [s].
        window_s: averaging window [s]; at least one sample is always used.

    Returns:
        (before, after) [m/s], NaN where no sample is available.
    """
    i0 = int(np.searchsorted(t_s, t_contact_s, side="left"))
    i1 = int(np.searchsorted(t_s, t_end_s, side="right"))
    lo = min(int(np.searchsorted(t_s, t_contact_s - window_s, side="left")), max(i0 - 1, 0))
    hi = max(int(np.searchsorted(t_s, t_end_s + window_s, side="right")), min(i1 + 1, len(t_s)))
    before = speed[lo:i0]
    after = speed[i1:hi]
    b = float(np.nanmean(before)) if before.size and np.isfinite(before).any() else float("nan")
    a = float(np.nanmean(after)) if after.size and np.isfinite(after).any() else float("nan")
    return b, a


@dataclass(frozen=True, eq=False)
class ForceStage:
    """What ``detect_impacts`` finds from the force alone (steps 1-3 and the bounds of step 4): every
    candidate pulse and the thresholds. The speed and direction tests (and nothing else) need the tool
    motion, and only at the candidates' samples (``pulses``), so a caller can compute it there alone.

    Args:
        t: (n,) times [s]; f: (n, k) force [N]; dt: median sample period [s].
        baseline: (n, k) baseline with the candidates taken out [N].
        mag, rate: (n,) residual magnitude [N] and its Savitzky-Golay rate of change [N/s].
        pulses: per candidate (lo, peak, hi) sample indices of its main pulse, in time order.
    """

    t: np.ndarray = field(repr=False)
    f: np.ndarray = field(repr=False)
    dt: float
    baseline: np.ndarray = field(repr=False)
    mag: np.ndarray = field(repr=False)
    rate: np.ndarray = field(repr=False)
    pulses: tuple[tuple[int, int, int], ...]
    high_n: float
    low_n: float
    rate_threshold_n_per_s: float
    noise_n: float


def _checked_force(t_s: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    t = np.asarray(t_s, dtype=np.float64)
    n = t.shape[0]
    f = _as_2d(force, n)
    if n < 8:
        raise AnalysisError(f"impact detection needs at least 8 force samples, found {n}")
    if not np.isfinite(f).all():
        bad = int(np.flatnonzero(~np.isfinite(f).all(axis=1))[0])
        raise AnalysisError(f"force is not finite at sample {bad} (t={t[bad]:.6f} s); fill or cut the gap first")
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise AnalysisError("force times must be strictly increasing")
    return t, f, dt


def force_stage(t_s: np.ndarray, force: np.ndarray, params: DetectionParams | None = None) -> ForceStage:
    """The force-only part of :func:`detect_impacts` (see :class:`ForceStage`)."""
    p = params or DetectionParams()
    t, f, dt = _checked_force(t_s, force)
    n = t.shape[0]
    win = max(3, int(round(p.baseline_window_s / dt)) | 1)
    baseline = running_median(f, win)
    residual = f - baseline
    mag = row_norms(residual)
    med, sigma = _robust(mag)
    high = max(med + p.k_high * sigma, p.min_peak_force_n)
    low = min(med + p.k_low * sigma, 0.5 * high)

    rwin = max(5, int(round(p.rate_window_s / dt)) | 1)
    if rwin > n:
        rwin = n if n % 2 else n - 1
    rate = savgol_filter(mag, rwin, 2, deriv=1, delta=dt)
    smooth = savgol_filter(mag, rwin, 2)  # the peak's time, less moved by the noise
    rmed, rsigma = _robust(rate)
    rate_thr = rmed + p.k_rate * rsigma

    above = mag > high
    pulses: list[tuple[int, int, int]] = []
    if above.any():
        # runs of samples above `high`, grown down to `low`; merged when they touch or nearly touch
        edges = np.flatnonzero(np.diff(np.concatenate(([0], above.astype(np.int8), [0]))))
        runs = edges.reshape(-1, 2)  # [start, stop) of each run above high
        below_low = np.flatnonzero(mag <= low)
        merged: list[list[int]] = []
        gap = int(round(p.merge_gap_s / dt))
        for r0, r1 in runs:
            k = int(np.searchsorted(below_low, r0)) - 1
            lo = int(below_low[k]) + 1 if k >= 0 else 0
            k = int(np.searchsorted(below_low, r1 - 1))
            hi = int(below_low[k]) - 1 if k < below_low.size else n - 1
            if merged and lo <= merged[-1][1] + gap:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        cands = []
        for lo0, hi0 in merged:
            ip = lo0 + int(np.argmax(smooth[lo0 : hi0 + 1]))
            # the pulse's core (above half its peak) widened by half its width on each side: the part
            # to take out of the baseline (not the whole run, which may sit on a slow inertial force)
            c0, c1 = _main_pulse(mag, lo0, hi0, ip, 0.5 * float(mag[ip]), 0, np.inf)
            ext = (c1 - c0) // 2 + 2
            cands.append((max(c0 - ext, lo0), min(c1 + ext, hi0), ip))
        # second pass: take the candidates out (a quadratic fitted to the force on both sides of
        # each one) and smooth what is left with a quadratic Savitzky-Golay filter over the
        # baseline window, which follows the curvature of the swing's forces where the median
        # flattens their tops; then bound each candidate again on this better residual
        clean = f.copy()
        margin = max(1, gap)
        for lo, hi, _ in cands:
            a, b = max(lo - margin, 0), min(hi + margin, n - 1)
            _bridge_quadratic(clean, a, b, max(b - a, win // 4))
        sg = min(win, n if n % 2 else n - 1)
        baseline = savgol_filter(clean, sg, 2) if sg > 3 else running_median(clean, win)
        mag = row_norms(f - baseline)
        smooth = savgol_filter(mag, rwin, 2)
        rate = savgol_filter(mag, rwin, 2, deriv=1, delta=dt)
        for lo1, hi1, _ in cands:
            span = max(hi1 - lo1, 1)
            ip = lo1 + int(np.argmax(smooth[lo1 : hi1 + 1]))
            lo, hi = _main_pulse(
                mag,
                max(lo1 - span, 0),
                min(hi1 + span, n - 1),
                ip,
                max(low, p.edge_fraction * float(mag[ip])),
                gap,
                max(high, 0.25 * float(mag[ip])),
            )
            pulses.append((lo, ip, hi))
    return ForceStage(
        t, f, dt, baseline, mag, rate, tuple(pulses), float(high), float(low), float(rate_thr), float(sigma)
    )


def force_rejection(stage: ForceStage, lo: int, ip: int, params: DetectionParams | None = None) -> str:
    """Why the candidate of ``stage`` from sample ``lo`` to its peak ``ip`` is no impact by its force alone
    (a slow rise: the rate below the stage's threshold, or longer than ``max_rise_s``), "" when its force is
    an impact's: the tool's speed and direction decide then (:func:`detect_impacts`)."""
    p = params or DetectionParams()
    peak_rate = float(np.max(stage.rate[lo : ip + 1]))
    rise = stage.t[ip] - stage.t[lo]
    if peak_rate < stage.rate_threshold_n_per_s:
        return (
            f"rate of change {peak_rate:.0f} N/s is below the threshold {stage.rate_threshold_n_per_s:.0f} N/s "
            "(a slow force: inertia of the swing?)"
        )
    if rise > p.max_rise_s:
        return f"rise from contact to peak takes {rise:.3f} s, more than max_rise_s={p.max_rise_s} s"
    return ""


def detect_impacts(
    t_s: np.ndarray,
    force: np.ndarray,
    *,
    speed: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    params: DetectionParams | None = None,
    stage: ForceStage | None = None,
) -> Detection:
    """Find every impact in a force signal.

    Args:
        t_s: (n,) strictly increasing sample times [s], about uniformly spaced.
        force: (n,) or (n, k) force [N] (the three force components of a wrench, any frame).
        speed: optional (n,) tool speed [m/s] on the same clock; an impact must slow the tool down.
        velocity: optional (n, k) tool velocity [m/s] in the force's frame (its norm replaces ``speed``);
            with it an impact's force must push the robot back against the tool's motion, as a
            collision does (the wrench is the force exerted on the robot, hrpsys's convention), while
            the arm stopping the tool by itself pulls the robot forward.
        params: thresholds and windows (``DetectionParams()`` when None).
        stage: :func:`force_stage` of this force and these params, already computed (None: computed here).
            The speed and velocity are read only within ``speed_window_s`` of its ``pulses`` (NaN
            elsewhere is fine).

    Returns:
        The impacts (possibly none), the rejected candidates, the baseline-free force and the thresholds.

    Raises:
        AnalysisError: too few samples, non-finite force, or shapes that do not match.
    """
    p = params or DetectionParams()
    if stage is None:
        stage = force_stage(t_s, force, p)
    t, f = stage.t, stage.f
    n = t.shape[0]
    if velocity is not None:
        velocity = np.asarray(velocity, dtype=np.float64)
        if velocity.ndim != 2 or velocity.shape != f.shape:
            raise AnalysisError(f"velocity: expected shape {f.shape} like the force, found {velocity.shape}")
        speed = row_norms(velocity)
    if speed is not None:
        speed = np.asarray(speed, dtype=np.float64).reshape(-1)
        if speed.shape[0] != n:
            raise AnalysisError(f"speed: expected {n} samples on the force clock, found {speed.shape[0]}")
    baseline, mag, rate = stage.baseline, stage.mag, stage.rate
    rate_thr = stage.rate_threshold_n_per_s
    windows: list[ContactWindow] = []
    rejected: list[Rejected] = []
    residual = f - baseline  # once (per candidate it was most of the detection's time on a long log)
    for lo, ip, hi in stage.pulses:
        peak_rate = float(np.max(rate[lo : ip + 1]))
        reason = force_rejection(stage, lo, ip, p)
        if not reason and speed is not None and p.min_speed_drop > 0:
            before, after = speed_before_after(t, speed, t[lo], t[hi], p.speed_window_s)
            if np.isfinite(before) and np.isfinite(after) and before > 0 and after > before * (1 - p.min_speed_drop):
                reason = (
                    f"tool speed does not drop across it ({before:.3f} -> {after:.3f} m/s; needs a drop "
                    f"of {100 * p.min_speed_drop:.0f}%)"
                )
        if not reason and velocity is not None and p.direction_check:
            along = _along_motion(t, velocity, residual, lo, ip, p.speed_window_s)
            if along is not None and along > 0.5 * float(mag[ip]):
                reason = (
                    f"the force pulls the robot along the tool's motion ({along:+.1f} N of {mag[ip]:.1f} N): "
                    "the arm stopping the tool (inertia), not a collision"
                )
        if reason:
            rejected.append(Rejected(float(t[lo]), float(t[ip]), float(mag[ip]), reason))
            continue
        t0 = _edge_time(t, mag, lo, ip, rising=True)
        t1 = _edge_time(t, mag, ip, hi, rising=False)
        windows.append(ContactWindow(lo, ip, hi, t0, float(t[ip]), t1, peak_rate))

    return Detection(
        tuple(windows),
        tuple(rejected),
        residual,
        baseline,
        stage.high_n,
        stage.low_n,
        rate_thr,
        stage.noise_n,
    )
