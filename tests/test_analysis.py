"""Impact analysis on synthetic signals with known answers (no robot model needed)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from impactlog import names
from impactlog.analysis import (
    EVENT_CODES,
    AnalysisParams,
    DetectionParams,
    align_offset_s,
    analyze_arrays,
    analyze_trial,
    compare_zmp_responses,
    convex_margin,
    detect_impacts,
    events_signal,
    format_markdown,
    format_text,
    tracking_errors,
)
from impactlog.analysis.trial_signals import pick_sensor
from impactlog.errors import AnalysisError
from impactlog.store import Signal, Trial

FS = 1000.0
SQUARE = np.array([[-0.1, -0.2], [0.15, -0.2], [0.15, 0.2], [-0.1, 0.2]])


def clock(duration_s: float = 2.0, fs: float = FS) -> np.ndarray:
    """Uniform sample times [s]."""
    return np.arange(0.0, duration_s, 1.0 / fs)


def half_sine(t: np.ndarray, t0: float, duration: float, peak: float) -> np.ndarray:
    """(n,) half-sine pulse starting at t0."""
    x = np.zeros_like(t)
    m = (t >= t0) & (t < t0 + duration)
    x[m] = peak * np.sin(np.pi * (t[m] - t0) / duration)
    return x


def wrist_force(
    t: np.ndarray,
    pulses: list[tuple[float, float, float, tuple[float, float, float]]],
    *,
    noise: float = 1.0,
    offset: tuple[float, float, float] = (3.0, -2.0, -4.3),
    bump: float = 6.0,
    seed: int = 0,
) -> np.ndarray:
    """(n, 3) force: sensor offset + Gaussian noise + inertial bump of the swing + half-sine impacts."""
    rng = np.random.default_rng(seed)
    f = np.tile(np.asarray(offset, float), (t.size, 1)) + rng.normal(0.0, noise, (t.size, 3))
    f[:, 0] += bump * np.exp(-0.5 * ((t - 0.4) / 0.08) ** 2)  # the swing's inertial force
    f[:, 2] += 0.5 * bump * np.sin(2 * np.pi * 0.8 * t)  # the tool's weight turning with the wrist
    for t0, dur, peak, d in pulses:
        f += np.outer(half_sine(t, t0, dur, peak), np.asarray(d, float) / np.linalg.norm(d))
    return f


def test_half_sine_pulse_metrics_on_noise_offset_and_bump() -> None:
    """A 45 ms, 100 N half-sine on noise, offset and inertial bump: times within 2 ms, peak, impulse within 3 %."""
    t = clock()
    t0, dur, peak = 0.655, 0.045, 100.0
    rep = analyze_arrays(t, wrist_force(t, [(t0, dur, peak, (-1, 0, 0))]))
    assert len(rep.impacts) == 1
    imp = rep.impacts[0]
    assert imp.t_contact_s == pytest.approx(t0, abs=0.002)
    assert imp.t_end_s == pytest.approx(t0 + dur, abs=0.002)
    assert imp.duration_s == pytest.approx(dur, abs=0.002)
    assert imp.t_to_peak_s == pytest.approx(dur / 2, abs=0.004)
    assert imp.peak_force_n == pytest.approx(peak, rel=0.03)
    assert imp.impulse_ns == pytest.approx(2 * peak * dur / np.pi, rel=0.03)  # integral of the half-sine
    assert imp.rise_rate_n_per_s == pytest.approx(peak / (dur / 2), rel=0.1)  # mean slope of the rising half
    assert imp.tool_speed_before_mps is None and imp.peak_force_along_motion_n is None


def test_short_stiff_impact_like_the_simulated_nail() -> None:
    """A 4 ms, 393 N pulse (the simulated nail) is found with its duration within 1.5 ms."""
    t = clock(1.0)
    rep = analyze_arrays(t, wrist_force(t, [(0.5, 0.004, 393.0, (-1, 0, 0.2))], bump=0.0))
    assert len(rep.impacts) == 1
    assert rep.impacts[0].duration_s == pytest.approx(0.004, abs=0.0015)
    assert rep.impacts[0].peak_force_n == pytest.approx(393.0, rel=0.05)
    assert rep.impacts[0].impulse_ns == pytest.approx(2 * 393 * 0.004 / np.pi, rel=0.08)


def test_several_impacts_in_one_log() -> None:
    """Three blows of different strength and direction are found in order, each with its own peak."""
    t = clock(3.0)
    blows = [(0.6, 0.04, 80.0, (-1, 0, 0)), (1.4, 0.03, 150.0, (-1, 0.3, 0)), (2.3, 0.05, 40.0, (0, 0, 1))]
    rep = analyze_arrays(t, wrist_force(t, blows, seed=3))
    assert [i.index for i in rep.impacts] == [1, 2, 3]
    for imp, (t0, dur, peak, _) in zip(rep.impacts, blows, strict=True):
        assert imp.t_contact_s == pytest.approx(t0, abs=0.002)
        assert imp.duration_s == pytest.approx(dur, abs=0.003)
        assert imp.peak_force_n == pytest.approx(peak, rel=0.05)


def test_no_impact_is_reported_as_none() -> None:
    """Noise, offset and the swing's inertial forces alone give no impact, and the text says so."""
    t = clock()
    rep = analyze_arrays(t, wrist_force(t, [], bump=8.0), source="quiet.log")
    assert rep.impacts == ()
    assert "no impact found" in format_text(rep)
    assert rep.to_dict()["n_impacts"] == 0 and rep.to_dict()["impacts"] == []


def test_slow_inertial_force_is_rejected_by_the_rate_of_change() -> None:
    """A 40 N force rising over 60 ms crosses the force threshold but is rejected for its slow rise."""
    t = clock()
    f = wrist_force(t, [], bump=0.0)
    f[:, 0] += 40.0 * np.exp(-0.5 * ((t - 1.0) / 0.03) ** 2)
    det = detect_impacts(t, f)
    assert det.windows == ()
    assert len(det.rejected) == 1 and det.rejected[0].t_peak_s == pytest.approx(1.0, abs=0.01)
    assert "rate of change" in det.rejected[0].reason or "rise from contact to peak" in det.rejected[0].reason


def test_tool_at_known_speed_gives_speed_energy_and_force_along_motion() -> None:
    """Tool at 1.2 m/s along +x before, 0.3 m/s after: speeds exact, energies ½mv², force along motion = -peak."""
    t = clock()
    t0, dur, peak = 1.0, 0.03, 120.0
    vel = np.zeros((t.size, 3))
    vel[t < t0, 0] = 1.2
    vel[t >= t0 + dur, 0] = 0.3
    ramp = (t >= t0) & (t < t0 + dur)
    vel[ramp, 0] = np.interp(t[ramp], [t0, t0 + dur], [1.2, 0.3])
    rep = analyze_arrays(
        t, wrist_force(t, [(t0, dur, peak, (-1, 0, 0))], bump=0.0), tool_velocity=vel, tool_mass_kg=0.44
    )
    imp = rep.impacts[0]
    assert imp.tool_speed_before_mps == pytest.approx(1.2, abs=0.02)
    assert imp.tool_speed_after_mps == pytest.approx(0.3, abs=0.02)
    assert imp.tool_energy_before_j == pytest.approx(0.5 * 0.44 * imp.tool_speed_before_mps**2, rel=1e-12)
    assert imp.tool_energy_after_j == pytest.approx(0.5 * 0.44 * imp.tool_speed_after_mps**2, rel=1e-12)
    assert imp.peak_force_along_motion_n == pytest.approx(-peak, rel=0.04)
    assert imp.impulse_along_motion_ns == pytest.approx(-2 * peak * dur / np.pi, rel=0.04)
    assert imp.swing_start_s == pytest.approx(0.0) and imp.swing_back_end_s is not None


def test_tool_speed_that_does_not_drop_rejects_the_candidate() -> None:
    """A steep force while the tool keeps its speed (no collision) is not an impact, and the reason says so."""
    t = clock()
    vel = np.tile([1.0, 0.0, 0.0], (t.size, 1))
    det = detect_impacts(t, wrist_force(t, [(1.0, 0.03, 60.0, (1, 0, 0))], bump=0.0), speed=np.linalg.norm(vel, axis=1))
    assert det.windows == ()
    assert "tool speed does not drop across it (1.000 -> 1.000 m/s; needs a drop of 20%)" in det.rejected[0].reason


def zmp_step(t: np.ndarray, t_step: float, *, x0: float = 0.05, x1: float = 0.01, seed: int = 1) -> np.ndarray:
    """(n, 2) ZMP stepping in x from x0 to x1 at t_step (4 ms logistic edge), y = 0.01, 0.5 mm noise."""
    rng = np.random.default_rng(seed)
    x = x0 + (x1 - x0) / (1.0 + np.exp(-(t - t_step) / 0.004)) + rng.normal(0.0, 5e-4, t.size)
    return np.c_[x, np.full(t.size, 0.01)]


def test_zmp_step_with_known_delay_margins_and_excursion() -> None:
    """A ZMP step 70 ms after the force peak: delay within 3 ms, excursion 40 mm within 3 mm, margins within 2 mm."""
    t = clock(1.5)
    t0, dur = 0.655, 0.045
    z = zmp_step(t, t0 + dur / 2 + 0.07)
    rep = analyze_arrays(t, wrist_force(t, [(t0, dur, 100.0, (-1, 0, 0))], bump=0.0), zmp_xy=z, polygon=SQUARE)
    imp = rep.impacts[0]
    assert imp.zmp_delay_s == pytest.approx(0.07, abs=0.003)
    assert imp.zmp_excursion_m == pytest.approx(0.04, abs=0.003)
    assert imp.zmp_before_m[0] == pytest.approx(0.05, abs=1e-3) and imp.zmp_before_m[1] == pytest.approx(0.01)
    assert imp.zmp_margin_before_m == pytest.approx(0.10, abs=0.002)  # 0.15 - 0.05 to the front edge
    assert imp.zmp_margin_min_m == pytest.approx(0.10, abs=0.002)
    assert imp.zmp_after_m[0] < 0.03


def test_zmp_pulse_response_delay_and_excursion_time() -> None:
    """A ZMP deflection shaped like the force and 50 ms later: its largest excursion 50 ms after the peak (±2 ms),
    its fastest move (zmp_delay_s) between the two force-peak-relative bounds 30 and 50 ms."""
    t = clock(1.5)
    f = half_sine(t, 0.5, 0.04, 100.0)
    z = np.c_[0.02 - 1e-4 * half_sine(t, 0.55, 0.04, 100.0), np.zeros(t.size)]
    rep = analyze_arrays(t, f, zmp_xy=z)
    imp = rep.impacts[0]
    assert imp.zmp_excursion_delay_s == pytest.approx(0.05, abs=0.002)
    assert imp.zmp_excursion_m == pytest.approx(0.01, rel=1e-3)
    assert 0.03 < imp.zmp_delay_s < 0.05


def test_convex_margin_inside_outside_and_orientation() -> None:
    """Signed distance to a rectangle: inside positive to the nearest edge, outside negative to the nearest corner."""
    pts = np.array([[0.0, 0.0], [0.14, 0.0], [0.25, 0.3], [-0.1, 0.0]])
    m = convex_margin(pts, SQUARE)
    np.testing.assert_allclose(m, [0.1, 0.01, -np.hypot(0.1, 0.1), 0.0], atol=1e-12)
    np.testing.assert_allclose(convex_margin(pts, SQUARE[::-1]), m, atol=1e-12)


def test_align_offset_and_tracking_errors_of_a_shifted_design() -> None:
    """A design replayed 0.37 s later with a 0.01 rad sine error: offset within 1 ms, RMS 0.01/√2, max 0.01."""
    td = np.arange(0.0, 1.0, 0.005)
    qd = np.c_[0.8 * (1 - np.cos(np.pi * td)), -0.5 * td**2, 0.3 * np.sin(2 * np.pi * td)]
    tm = np.arange(0.0, 2.0, 0.002)
    qm = np.empty((tm.size, 3))
    for j in range(3):
        qm[:, j] = np.interp(tm - 0.37, td, qd[:, j])
    err = 0.01 * np.sin(2 * np.pi * 5 * (tm - 0.37))
    qm[:, 1] += err
    off = align_offset_s(tm, qm, td, qd)
    assert off == pytest.approx(0.37, abs=0.001)
    tr = tracking_errors(tm, qm, td, qd, ["a", "b", "c"], offset_s=0.37, window_s=(0.37, 1.37 - 0.005))
    assert [j.joint for j in tr] == ["a", "b", "c"]
    assert tr[0].rms_rad < 1e-3 and tr[2].max_rad < 2e-3
    assert tr[1].rms_rad == pytest.approx(0.01 / np.sqrt(2), rel=0.05)
    assert tr[1].max_rad == pytest.approx(0.01, rel=0.02)


def test_zmp_response_with_and_without_collision_has_opposite_sign() -> None:
    """With the nail the ZMP goes back 40 mm, without it forward 10 mm (inertial): the comparison says so."""
    t = clock(1.5)
    with_c = zmp_step(t, 0.75, x0=0.05, x1=0.01)
    without = zmp_step(t + 0.2, 0.75, x0=0.05, x1=0.06, seed=2)  # its clock runs 0.2 s behind
    cmp = compare_zmp_responses(t, with_c, 0.7, t, without, 0.5)
    assert (cmp.axis, cmp.axis_source) == ((1.0, 0.0), "world x")
    assert cmp.opposite_sign
    assert cmp.excursion_along_with_m == pytest.approx(-0.04, abs=0.003)
    assert cmp.excursion_along_without_m == pytest.approx(0.01, abs=0.003)
    assert cmp.effect_along_m == pytest.approx(-0.05, abs=0.004)
    assert cmp.max_difference_m == pytest.approx(0.05, abs=0.004)


def test_zmp_excursions_of_the_same_sign_and_the_collision_effect() -> None:
    """Both runs forward (40 mm with, 100 mm without): same sign, and the collision's effect is -60 mm."""
    t = clock(1.5)
    with_c = zmp_step(t, 0.75, x0=0.05, x1=0.09)
    without = zmp_step(t, 0.75, x0=0.05, x1=0.15, seed=2)
    cmp = compare_zmp_responses(t, with_c, 0.7, t, without, 0.7)
    assert not cmp.opposite_sign
    assert cmp.excursion_along_with_m == pytest.approx(0.04, abs=0.003)
    assert cmp.excursion_along_without_m == pytest.approx(0.10, abs=0.003)
    assert cmp.effect_along_m == pytest.approx(-0.06, abs=0.004)
    assert 0.0 < cmp.effect_along_at_s < 0.3


def test_zmp_excursions_are_signed_along_the_given_axis() -> None:
    """The sign follows the axis the caller fixes (the tool's motion), not the data: a reversed axis flips them."""
    t = clock(1.5)
    with_c = zmp_step(t, 0.75, x0=0.05, x1=0.01)
    without = zmp_step(t, 0.75, x0=0.05, x1=0.06, seed=2)
    back = compare_zmp_responses(
        t, with_c, 0.7, t, without, 0.7, axis=(-2.0, 0.0), axis_source="tool motion at contact"
    )
    assert back.axis == (-1.0, 0.0) and back.axis_source == "tool motion at contact"
    assert back.excursion_along_with_m == pytest.approx(0.04, abs=0.003)
    assert back.excursion_along_without_m == pytest.approx(-0.01, abs=0.003)
    with pytest.raises(AnalysisError, match=r"the axis \(0.0, 0.0\) has no horizontal direction"):
        compare_zmp_responses(t, with_c, 0.7, t, without, 0.7, axis=(0.0, 0.0))


def synthetic_trial(t: np.ndarray, force: np.ndarray, zmp: np.ndarray | None = None) -> Trial:
    """A measured trial with a right-wrist wrench (torques zero) and optionally a world ZMP."""
    t_ns = np.round(t * names.NS_PER_S).astype(np.int64)
    w = np.c_[force, np.zeros_like(force)]
    sigs = [Signal.canonical(names.wrench(names.RHSENSOR), t_ns, w, names.WRENCH_COLUMNS, frame=names.RHSENSOR)]
    if zmp is not None:
        sigs.append(Signal.canonical(names.ZMP, t_ns, np.c_[zmp, np.zeros(t.size)], names.XYZ, frame="world"))
    return Trial(signals={s.name: s for s in sigs}, sources=["synthetic"])


def test_events_signal_holds_impacts_and_phases_and_round_trips(tmp_path) -> None:
    """Two impacts with a tool speed: swing, contact, impact, swing_back rows in time order; save/load identity."""
    t = clock(3.0)
    speed = np.zeros(t.size)
    for t0 in (1.0, 2.0):  # swing up to contact, swing back after
        speed += np.where((t > t0 - 0.4) & (t < t0), (t - t0 + 0.4) / 0.4 * 1.2, 0.0)
        speed += np.where((t >= t0 + 0.03) & (t < t0 + 0.33), 0.3 * np.sin(np.pi * (t - t0 - 0.03) / 0.3), 0.0)
    rep = analyze_arrays(
        t, wrist_force(t, [(1.0, 0.03, 90.0, (-1, 0, 0)), (2.0, 0.03, 90.0, (-1, 0, 0))], bump=0), tool_velocity=speed
    )
    ev = events_signal(rep.impacts, sensor=names.RHSENSOR)
    assert ev.name == names.EVENTS and ev.columns == names.EVENT_COLUMNS
    assert ev.attrs["codes"] == list(EVENT_CODES) and ev.kind == names.KIND_EVENTS
    codes = [EVENT_CODES[int(c)] for c in ev.column("code")]
    assert codes == ["swing", "contact", "impact", "swing_back"] * 2
    assert np.all(np.diff(ev.t_ns) > 0)
    sw = ev.values[0]
    assert ev.t_s[0] == pytest.approx(0.64, abs=0.005) and sw[1] == pytest.approx(0.36, abs=0.005)  # 10 % of 1.2 m/s
    assert rep.impacts[0].swing_back_end_s == pytest.approx(1.33 - 0.3 * np.arcsin(0.1) / np.pi, abs=0.003)
    assert ev.values[2, 2] == pytest.approx(rep.impacts[0].peak_force_n)
    trial = synthetic_trial(t, np.zeros((t.size, 3)))
    trial.add(ev)
    back = Trial.load(trial.save(tmp_path / "ev"))
    assert back[names.EVENTS].identical(ev)


def test_analyze_trial_without_robot_uses_the_zmp_signal() -> None:
    """A trial with a wrist wrench and a world ZMP: impact and ZMP delay found, robot parts noted as skipped."""
    t = clock(1.5)
    f = wrist_force(t, [(0.655, 0.045, 100.0, (-1, 0, 0))], bump=0.0)
    rep = analyze_trial(synthetic_trial(t, f, zmp_step(t, 0.7475)), source="x")
    assert rep.sensor == names.RHSENSOR and rep.force_frame == names.RHSENSOR and rep.zmp_source == "zmp signal"
    assert rep.impacts[0].zmp_delay_s == pytest.approx(0.07, abs=0.003)
    assert any("no robot model" in n for n in rep.notes)
    assert any("no support polygon" in n for n in rep.notes)


JSON_IMPACT_KEYS = {
    "index",
    "t_contact_s",
    "t_peak_s",
    "t_end_s",
    "duration_s",
    "t_to_peak_s",
    "peak_force_n",
    "peak_force_along_motion_n",
    "impulse_ns",
    "impulse_along_motion_ns",
    "rise_rate_n_per_s",
    "tool_speed_before_mps",
    "tool_speed_after_mps",
    "tool_energy_before_j",
    "tool_energy_after_j",
    "zmp_before_m",
    "zmp_during_m",
    "zmp_after_m",
    "zmp_margin_before_m",
    "zmp_margin_during_m",
    "zmp_margin_after_m",
    "zmp_margin_min_m",
    "zmp_delay_s",
    "zmp_excursion_m",
    "zmp_excursion_delay_s",
    "swing_start_s",
    "swing_back_end_s",
}
JSON_TOP_KEYS = {
    "version",
    "source",
    "robot",
    "sensor",
    "force_frame",
    "tool",
    "tool_mass_kg",
    "speed_source",
    "zmp_source",
    "n_impacts",
    "impacts",
    "rejected",
    "thresholds",
    "design",
    "no_contact",
    "notes",
}


def test_json_keys_are_stable_and_strict_json() -> None:
    """The report's JSON has exactly the documented keys, nulls for what is unknown, and no NaN."""
    t = clock()
    rep = analyze_arrays(t, wrist_force(t, [(1.0, 0.03, 90.0, (-1, 0, 0))]), zmp_xy=zmp_step(t, 1.1))
    d = json.loads(json.dumps(rep.to_dict(), allow_nan=False))
    assert set(d) == JSON_TOP_KEYS
    assert set(d["impacts"][0]) == JSON_IMPACT_KEYS
    assert d["impacts"][0]["zmp_margin_min_m"] is None and d["impacts"][0]["tool_speed_before_mps"] is None
    assert isinstance(d["impacts"][0]["zmp_before_m"], list)
    assert set(d["thresholds"]) == {"high_n", "low_n", "rate_n_per_s", "noise_n", "sample_period_s"}
    assert d["thresholds"]["sample_period_s"] == pytest.approx(0.001)


def test_markdown_report_has_table_and_images(tmp_path) -> None:
    """The Markdown report holds one table row per impact and links the plots relative to itself."""
    t = clock()
    rep = analyze_arrays(t, wrist_force(t, [(1.0, 0.03, 90.0, (-1, 0, 0))]), source="run42")
    img = tmp_path / "plots" / "impact_1_force.png"
    md = format_markdown(rep, [img], relative_to=tmp_path)
    assert md.startswith("# Impact analysis: run42")
    assert "![impact_1_force](plots/impact_1_force.png)" in md
    assert sum(1 for line in md.splitlines() if line.startswith("| 1 |")) == 2  # summary and detail tables


def test_bad_inputs_raise_clear_errors() -> None:
    """NaN force, too few samples, shapes, unknown sensor, no wrench: the messages say what and where."""
    t = clock(0.1)
    f = np.zeros((t.size, 3))
    f[17, 1] = np.nan
    with pytest.raises(AnalysisError, match=r"force is not finite at sample 17 \(t=0\.017000 s\)"):
        detect_impacts(t, f)
    with pytest.raises(AnalysisError, match="at least 8 force samples, found 3"):
        detect_impacts(t[:3], f[:3])
    with pytest.raises(
        AnalysisError, match=r"expected shape \(100,\) or \(100, k\) to match the 100 times, found \(99, 3\)"
    ):
        detect_impacts(t, f[:99])
    with pytest.raises(AnalysisError, match="tool_velocity: expected 100 samples on the force clock, found 10"):
        analyze_arrays(t, np.zeros((t.size, 3)), tool_velocity=np.zeros((10, 3)))
    trial = synthetic_trial(t, np.zeros((t.size, 3)))
    with pytest.raises(AnalysisError, match="no wrench of sensor 'lhsesnor'; it has wrenches of: rhsensor"):
        pick_sensor(trial, "lhsesnor")
    empty = Trial(signals={})
    with pytest.raises(
        AnalysisError, match=r"no wrench signal \(wrench/<sensor>\) to find impacts in; the trial has: \(none\)"
    ):
        analyze_trial(empty)
    with pytest.raises(AnalysisError, match=r"support polygon: expected \(k >= 3, 2\) vertices, found shape \(2, 2\)"):
        convex_margin(np.zeros((1, 2)), SQUARE[:2])


def test_detection_params_change_the_outcome() -> None:
    """Raising min_peak_force_n above a 30 N blow hides it; the report's threshold says which was used."""
    t = clock()
    f = wrist_force(t, [(1.0, 0.03, 30.0, (-1, 0, 0))], bump=0.0)
    assert len(analyze_arrays(t, f).impacts) == 1
    rep = analyze_arrays(t, f, params=AnalysisParams(detection=DetectionParams(min_peak_force_n=50.0)))
    assert rep.impacts == () and rep.thresholds["high_n"] == 50.0


@settings(max_examples=40, deadline=None)
@given(
    t0=st.floats(0.4, 1.4),
    dur=st.floats(0.004, 0.06),
    peak=st.floats(30.0, 500.0),
    noise=st.floats(0.0, 1.5),
    rate=st.sampled_from([200.0, 500.0, 1000.0, 2000.0]),
    seed=st.integers(0, 2**16),
)
@example(t0=0.6497217242903589, dur=0.0390625, peak=30.0, noise=1.5, rate=1000.0, seed=172)
@example(t0=1.0, dur=0.0390625, peak=30.0, noise=1.5, rate=1000.0, seed=172)
# a noise sample above 10 % of the peak two samples after a 4 ms pulse ended was fitted into the falling
# edge's line: the end came 1.66 ms late (found with IMPACTLOG_HYPOTHESIS_RANDOM=1; now 1.0 ms)
@example(t0=0.4, dur=0.004, peak=30.0, noise=1.0, rate=2000.0, seed=326)
def test_detection_property_one_pulse_anywhere(
    t0: float, dur: float, peak: float, noise: float, rate: float, seed: int
) -> None:
    """Any half-sine (4-60 ms, 30-500 N, 200 Hz-2 kHz) on noise, offset, swing force: one impact, times to 2
    samples plus what the noise allows on the edges."""
    t = clock(2.0, rate)
    dt = 1.0 / rate
    # Fewer than 4 samples in the pulse: its rising edge is one or two samples, which the 5-sample
    # rate filter smears below the rate threshold for weak pulses (30 N, 14 ms at 200 Hz fails that
    # way; hypothesis seed 4). The detector's resolution is stated in docs/analysis.md.
    if dur < 4 * dt:
        return
    f = wrist_force(t, [(t0, dur, peak, (-1, 0.2, 0.1))], noise=noise, bump=8.0, seed=seed)
    rep = analyze_arrays(t, f)
    assert len(rep.impacts) == 1, rep.rejected
    imp = rep.impacts[0]
    # an edge of slope pi * peak / dur in noise sigma is located to sigma / slope at best: 4 of those on
    # top (30 N, 39 ms, 1.5 N of noise at 1 kHz: 4.3 ms off; found by hypothesis, seed 172)
    edge = 4 * noise * dur / (np.pi * peak)
    assert abs(imp.t_contact_s - t0) <= 2 * dt + 0.05 * dur + edge
    assert abs(imp.t_end_s - (t0 + dur)) <= 2 * dt + 0.05 * dur + edge
    sampled_peak = float(np.max(half_sine(t, t0, dur, peak)))  # what the samples can show
    assert imp.peak_force_n == pytest.approx(sampled_peak, rel=0.05, abs=4 * noise + 1e-9)
    sampled_impulse = float(np.trapezoid(half_sine(t, t0, dur, peak), t))  # likewise for the integral
    assert imp.impulse_ns == pytest.approx(sampled_impulse, rel=0.1, abs=3 * noise * dur + dt * 0.05 * peak)


def joint_trial(t: np.ndarray, q: np.ndarray, force: np.ndarray | None, role: str = names.ROLE_MEASURED) -> Trial:
    """A trial with joints a, b (and a right-wrist wrench when ``force`` is given)."""
    t_ns = np.round(t * names.NS_PER_S).astype(np.int64)
    sigs = [Signal.canonical(names.Q, t_ns, q, ("a", "b"))]
    if force is not None:
        sigs.append(
            Signal.canonical(
                names.wrench(names.RHSENSOR),
                t_ns,
                np.c_[force, np.zeros_like(force)],
                names.WRENCH_COLUMNS,
                frame=names.RHSENSOR,
            )
        )
    return Trial(signals={s.name: s for s in sigs}, role=role)


def test_design_comparison_without_robot_uses_the_designs_contact_event() -> None:
    """Design 0.25 s ahead with its contact event: offset, contact offset (+12 ms) and tracking found, no robot."""
    t = clock(2.0)
    q = np.c_[np.clip(t - 0.5, 0, 0.5) * 2.0, np.sin(np.clip(t - 0.5, 0, 0.5) * 3.0)]
    meas = joint_trial(t, q, wrist_force(t, [(1.012, 0.03, 90.0, (-1, 0, 0))], bump=0.0))
    td = t[t < 1.5]
    qd = np.c_[np.interp(td + 0.25, t, q[:, 0]), np.interp(td + 0.25, t, q[:, 1])]  # td happens at td + 0.25
    des = joint_trial(td, qd, None, names.ROLE_DESIGNED)
    des.add(
        Signal.canonical(
            names.EVENTS,
            np.array([round(0.75 * names.NS_PER_S)]),
            [[0.0, 0.0, 0.0]],
            names.EVENT_COLUMNS,
            attrs={"codes": ["contact"]},
        )
    )
    d = analyze_trial(meas, design=des).design
    assert d is not None
    assert d.offset_s == pytest.approx(0.25, abs=0.002)
    assert d.contact_time_offset_s == pytest.approx(0.012, abs=0.002)
    assert d.tool_speed_designed_mps is None and d.tracking_rms_max_rad < 0.01


def test_comparison_errors_name_what_is_missing() -> None:
    """A design without joints, a motionless design, a no-collision comparison without impact: clear errors."""
    t = clock(1.0)
    q = np.c_[t, t**2]
    meas = joint_trial(t, q, wrist_force(t, [], bump=0.0))
    with pytest.raises(AnalysisError, match=r"the design has no joint trajectory \('q' or 'q_ref'\); it has: \(none\)"):
        analyze_trial(meas, design=Trial(signals={}, role=names.ROLE_DESIGNED))
    still = joint_trial(t, np.zeros((t.size, 2)), None, names.ROLE_DESIGNED)
    with pytest.raises(AnalysisError, match="the designed motion does not move; give the offset instead"):
        analyze_trial(meas, design=still)
    with pytest.raises(AnalysisError, match="no impact found, so there is no response to compare"):
        analyze_trial(meas, no_contact=meas)


# the stream helper's swing fixture (tests/test_stream.py): half-sitting-like joint angles (most of them
# constant and far from 0) with a 0.4 s sin^2 swing of four joints
HALF_SITTING = np.r_[0.0, 0.0, -0.46, 0.87, -0.41, 0.0] * np.ones((2, 1))
SWING = {0: -1.2, 3: -0.7, 5: 0.4, 7: 0.2}  # column -> amplitude [rad]


def swing_joints(t: np.ndarray, t0_s: float) -> np.ndarray:
    """(n, 12) joint angles [rad]: constant non-zero angles and a 0.4 s swing of four joints from ``t0_s``."""
    q = np.tile(np.r_[HALF_SITTING.ravel()], (t.size, 1))
    s = np.clip((t - t0_s) / 0.4, 0.0, 1.0)
    for j, amp in SWING.items():
        q[:, j] += amp * np.sin(0.5 * np.pi * s) ** 2
    return q


@pytest.mark.parametrize("rate_hz", [200.0, 250.0, 1000.0])
@pytest.mark.parametrize("shift_s", [0.12, 0.1373])
def test_alignment_of_a_shifted_swing_at_several_rates(rate_hz: float, shift_s: float) -> None:
    """Issue 8: a swing shifted by 0.120 s or 0.1373 s at 200/250/1000 Hz aligns within one sample."""
    dt = 1.0 / rate_hz
    tm = np.arange(round(0.745 * rate_hz)) * dt  # 150 samples at 200 Hz, like the streamer's fixture
    td = np.arange(round(0.62 * rate_hz)) * dt
    qm = swing_joints(tm, 0.05 + shift_s)
    qd = swing_joints(td, 0.05)
    assert abs(align_offset_s(tm, qm, td, qd) - shift_s) <= dt
    # a measured clock that does not start at 0, a design at another rate (200 Hz)
    td2 = np.arange(0.0, 0.62, 0.005)
    off = align_offset_s(tm + 12.3456, qm, td2, swing_joints(td2, 0.05))
    assert abs(off - (12.3456 + shift_s)) <= dt


def test_design_offset_of_trials_is_the_viewers_offset() -> None:
    """Trial-level alignment (q_ref preferred, joints by name) = the streamer's align_offset_ns, within one sample."""
    from impactlog.analysis import design_offset_s
    from impactlog.stream import align_offset_ns

    cols = tuple(f"J{k}" for k in range(12))
    rate = 250.0
    t_ns = (np.arange(round(0.745 * rate)) * 4_000_000).astype(np.int64)
    td_ns = t_ns[: round(0.62 * rate)]
    q = swing_joints(t_ns / 1e9, 0.17)
    meas = Trial(
        {
            names.Q: Signal.canonical(names.Q, t_ns, q + 0.002, cols),  # tracking error: q_ref is used
            names.Q_REF: Signal.canonical(names.Q_REF, t_ns, q[:, ::-1], cols[::-1]),  # another order
        },
        role="measured",
    )
    des = Trial({names.Q: Signal.canonical(names.Q, td_ns, swing_joints(td_ns / 1e9, 0.05)[:, :8], cols[:8])})
    off, how = design_offset_s(meas, des)
    assert abs(off - 0.12) <= 0.004 and "q_ref" in how
    assert abs(align_offset_ns(meas, des) - 0.12e9) <= 4_000_000
    still = Trial({names.Q: Signal.canonical(names.Q, td_ns, np.tile(HALF_SITTING.ravel(), (td_ns.size, 1)), cols)})
    with pytest.raises(AnalysisError, match="does not move"):
        design_offset_s(meas, still)
    other = Trial({names.Q: Signal.canonical(names.Q, td_ns, q[: td_ns.size, :2], ("X0", "X1"))})
    with pytest.raises(AnalysisError, match="share no joint.*design q: X0, X1"):
        design_offset_s(meas, other)


def test_alignment_takes_the_first_of_repeated_blows() -> None:
    """A log repeating the designed motion at 0.3 s and 1.6 s aligns on the first repetition."""
    td = np.arange(0.0, 1.0, 0.005)
    qd = np.c_[0.8 * (1 - np.cos(2 * np.pi * td)), 0.3 * np.sin(2 * np.pi * td)]  # back at rest at the end
    tm = np.arange(0.0, 3.0, 0.005)
    qm = np.zeros((tm.size, 2))
    for start in (0.3, 1.6):
        m = (tm >= start) & (tm < start + 1.0)
        for j in range(2):
            qm[m, j] = np.interp(tm[m] - start, td, qd[:, j])
    assert align_offset_s(tm, qm, td, qd) == pytest.approx(0.3, abs=0.003)


def test_zmp_delay_of_a_kink_in_a_moving_zmp() -> None:
    """A ZMP moving with the swing that stops 20 ms after the force peak, then sways back: delay 20 ms (±5)."""
    t = clock(1.5)
    t0, dur = 0.7, 0.02
    t_kink = t0 + dur / 2 + 0.02
    x = np.where(t < t_kink, 0.8 * (t - t_kink), 0.0)  # 0.8 m/s forward, then at rest
    x -= np.clip(t - (t_kink + 0.1), 0.0, 0.1) * 1.5  # a stronger sway back 0.1 s later
    z = np.c_[0.05 + x, np.zeros(t.size)]
    rep = analyze_arrays(t, wrist_force(t, [(t0, dur, 150.0, (-1, 0, 0))], bump=0.0), zmp_xy=z)
    assert rep.impacts[0].zmp_delay_s == pytest.approx(0.02, abs=0.005)


def test_force_rejection_is_the_detections_force_only_reason() -> None:
    """``detection.force_rejection`` (which the analysis asks before computing any tool velocity) gives, for
    every candidate, the reason the detection itself records for a rejection by the force alone, and ""
    for the candidates the detection keeps or rejects by the tool's speed or direction."""
    from impactlog.analysis.detection import DetectionParams, detect_impacts, force_rejection, force_stage

    rng = np.random.default_rng(21)
    t = np.arange(20_000) * 1e-3
    f = np.c_[rng.normal(0, 1.0, (t.size, 3))]
    for k, (rise_ms, peak) in enumerate([(3, 400.0), (4, 300.0), (120, 250.0), (400, 300.0)]):
        c = 2000 + 4000 * k
        r = np.arange(rise_ms)
        f[c : c + rise_ms, 0] += peak * r / rise_ms
        f[c + rise_ms : c + 2 * rise_ms, 0] += peak * (1 - r / rise_ms)
    p = DetectionParams()
    stage = force_stage(t, f, p)
    det = detect_impacts(t, f, params=p, stage=stage)
    assert len(stage.pulses) >= 4
    by_time = {round(r.t_contact_s, 6): r.reason for r in det.rejected}
    kept = 0
    for lo, ip, _ in stage.pulses:
        reason = force_rejection(stage, lo, ip, p)
        if reason:
            assert by_time[round(float(t[lo]), 6)] == reason
        else:
            kept += 1
    assert kept == len(det.windows) >= 2 and len(det.rejected) >= 1
