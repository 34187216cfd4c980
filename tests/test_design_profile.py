"""Tests of impactlog.design.profile: the velocity-domain impact profile and the quintics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from impactlog.design.profile import (
    check_impact_feasibility,
    impact_profile,
    quintic,
    rest_to_rest,
    rise_time,
    swing_back,
)
from impactlog.errors import DesignError

NAMES = ("RARM_JOINT0", "RARM_JOINT3", "RARM_JOINT5")


def _profile():
    qs = np.array([-2.0, -0.5, 0.3])
    dqf = np.array([2.0, -1.5, 0.8])
    tf = 0.5
    # displacements chosen inside the band [tf/2, tf) * dqf
    dq = np.array([0.7, -0.6, 0.3])
    return impact_profile(qs, qs + dq, dqf, tf, names=NAMES), qs, dq, dqf, tf


def test_rise_time_formula():
    """ti = 2 (tf dqf - dq) / dqf, the corrected formula (not the paper's /tf)."""
    assert rise_time(np.array([0.7]), np.array([2.0]), 0.5)[0] == pytest.approx(2 * (0.5 * 2.0 - 0.7) / 2.0)


def test_impact_profile_displacement_and_boundaries():
    """Displacement met to 1e-9, dq(tf) = dqf, ddq(tf) = 0, dq(0) = ddq(0) = 0."""
    prof, qs, dq, dqf, tf = _profile()
    q, v, a = prof.evaluate([0.0, tf])
    np.testing.assert_allclose(q[1] - qs, dq, atol=1e-9, rtol=0)
    np.testing.assert_allclose(q[0], qs, atol=1e-15)
    np.testing.assert_allclose(v[1], dqf, atol=1e-12)
    np.testing.assert_allclose(a[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(v[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(a[0], 0.0, atol=1e-15)


def test_impact_profile_integrates_velocity():
    """q is the integral of dq and dq of ddq (trapezoid on a fine grid)."""
    prof, qs, *_ = _profile()
    t = np.linspace(0, prof.duration_s, 20001)
    q, v, a = prof.evaluate(t)
    qi = qs + np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(t)[:, None], axis=0)
    np.testing.assert_allclose(q[1:], qi, atol=1e-8)
    vi = np.cumsum((a[1:] + a[:-1]) / 2 * np.diff(t)[:, None], axis=0)
    np.testing.assert_allclose(v[1:], vi, atol=1e-8)


def test_impact_profile_continuous_at_rise_time():
    """Position, velocity and acceleration are continuous at ti; velocity is dqf after ti."""
    prof, *_ = _profile()
    for j, ti in enumerate(prof.t_rise_s):
        q, v, a = prof.evaluate([ti - 1e-9, ti, ti + 1e-9])
        assert abs(q[0, j] - q[2, j]) < 1e-8
        assert abs(v[0, j] - v[2, j]) < 1e-7
        assert abs(a[0, j] - a[2, j]) < 1e-6
        assert v[1, j] == pytest.approx(prof.dq_final[j], abs=1e-12)
    q, v, a = prof.evaluate(np.linspace(prof.t_rise_s.max(), prof.duration_s, 5))
    np.testing.assert_allclose(v, np.broadcast_to(prof.dq_final, v.shape), atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)


def test_impact_profile_with_start_velocity():
    """A non-zero start velocity: ti = 2 (tf dqf - dq)/(dqf - dqs), displacement still met."""
    prof = impact_profile([0.0], [0.8], [2.0], 0.5, dq_start=[1.0])
    assert prof.t_rise_s[0] == pytest.approx(2 * (0.5 * 2.0 - 0.8) / (2.0 - 1.0))
    q, v, a = prof.evaluate([0.0, 0.5])
    assert q[1, 0] == pytest.approx(0.8, abs=1e-12)
    assert v[0, 0] == 1.0 and a[0, 0] == 0.0 and v[1, 0] == pytest.approx(2.0)


@settings(max_examples=200, deadline=None)
@given(
    tf=st.floats(0.1, 3.0),
    dqf=st.floats(0.05, 6.0) | st.floats(-6.0, -0.05),
    frac=st.floats(0.5, 0.999),
    qs=st.floats(-3.0, 3.0),
)
def test_impact_profile_property(tf, dqf, frac, qs):
    """For every displacement in the feasible band the profile meets all boundary conditions."""
    dq = frac * tf * dqf
    prof = impact_profile([qs], [qs + dq], [dqf], tf)
    assert 0 < prof.t_rise_s[0] <= tf * (1 + 1e-12)
    q, v, a = prof.evaluate([0.0, tf])
    assert abs(q[1, 0] - (qs + dq)) < 1e-9
    assert abs(v[1, 0] - dqf) < 1e-9 and abs(a[1, 0]) < 1e-9
    assert v[0, 0] == 0.0 and a[0, 0] == 0.0


def test_zero_velocity_joint_moves_rest_to_rest():
    """A joint with no impact velocity follows the minimum-jerk rest-to-rest motion."""
    prof = impact_profile([0.0, 0.0], [0.4, 0.3], [1.0, 0.0], 0.5, names=("a", "b"))
    assert np.isnan(prof.t_rise_s[1])
    q, v, a = prof.evaluate([0.0, 0.25, 0.5])
    assert q[2, 1] == pytest.approx(0.3, abs=1e-12)
    assert q[1, 1] == pytest.approx(0.15, abs=1e-12)  # minimum jerk is symmetric
    assert v[2, 1] == pytest.approx(0.0, abs=1e-12) and a[2, 1] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("q_final", "joint", "expected"),
    [
        pytest.param(
            0.2,
            "RARM_JOINT3",
            (
                "impact profile infeasible for 1 joint(s) (tf = 0.5 s; needs 0 < ti <= tf)",
                "joint RARM_JOINT3: rise time ti = 2 (tf dq_f - dq)/(dq_f - dq_s) = 0.8 s is outside (0, tf = 0.5] s",
                "the displacement must lie in [+0.5000, +1.0000] rad",
                "shorten tf to at most 0.2 s, lower |dq_f| to at most 0.8000 rad/s",
            ),
            id="too_small",
        ),
        pytest.param(
            1.5,
            "RARM_JOINT0",
            (
                "= -0.5 s is outside (0, tf = 0.5] s",
                "lengthen tf to more than 0.75 s, raise |dq_f| above 3.0000 rad/s",
            ),
            id="too_large",
        ),
    ],
)
def test_infeasible_displacement_message(q_final: float, joint: str, expected: tuple[str, ...]):
    """dq/dqf < tf/2 (ti > tf) is rejected naming the joint, the numbers and the fix; dq/dqf >= tf
    (ti <= 0) with the minimum tf."""
    with pytest.raises(DesignError) as exc:
        impact_profile([0.0], [q_final], [2.0], 0.5, names=(joint,))
    msg = str(exc.value)
    for part in expected:
        assert part in msg


def test_infeasible_opposite_sign_message():
    """A joint that must move one way but hit the other way is rejected with the reason."""
    rep = check_impact_feasibility([0.0, 0.0], [-0.3, 0.0], [1.0, 1.0], 0.5, names=("j1", "j2"))
    assert not rep[0].feasible and not rep[1].feasible
    assert "the displacement and the impact velocity have opposite signs" in rep[0].message
    assert "the joint does not move but must reach a non-zero impact velocity" in rep[1].message
    assert "moves forward by 0.2500..0.5000 rad" in rep[1].message


def test_bad_duration_and_shapes():
    """A non-positive tf and mismatched shapes are rejected with the expected values."""
    with pytest.raises(DesignError, match=r"travel time tf must be > 0 s, found 0"):
        impact_profile([0.0], [0.3], [1.0], 0.0)
    with pytest.raises(
        DesignError, match=r"impact velocities: expected 2 values \(one per joint\), found shape \(3,\)"
    ):
        impact_profile([0.0, 0.0], [0.3, 0.3], [1.0, 1.0, 1.0], 0.5)
    with pytest.raises(DesignError, match=r"quintic segment: duration must be > 0 s, found -1"):
        rest_to_rest([0.0], [1.0], -1)


def test_rest_to_rest_minimum_jerk():
    """Rest-to-rest: the minimum-jerk polynomial, zero velocity and acceleration at both ends."""
    r = rest_to_rest([0.0, 1.0], [1.0, -1.0], 2.0)
    t = np.array([0.0, 0.5, 1.0, 2.0])
    q, v, a = r.evaluate(t)
    s = t / 2.0
    np.testing.assert_allclose(q[:, 0], 10 * s**3 - 15 * s**4 + 6 * s**5, atol=1e-14)
    np.testing.assert_allclose(v[[0, 3]], 0.0, atol=1e-14)
    np.testing.assert_allclose(a[[0, 3]], 0.0, atol=1e-14)
    assert v[2, 0] == pytest.approx(1.875 / 2.0)  # peak velocity 15/8 dq / T


def test_swing_back_with_start_velocity():
    """Swing-back starts with the given velocity and acceleration and ends at rest at the target."""
    sb = quintic([1.0], [0.0], 1.0, dq0=[2.0], ddq0=[0.5])
    q, v, a = sb.evaluate([0.0, 1.0])
    assert (q[0, 0], v[0, 0], a[0, 0]) == pytest.approx((1.0, 2.0, 0.5))
    assert (q[1, 0], v[1, 0], a[1, 0]) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    sb2 = swing_back([1.0, 0.5], [0.0, 0.0], 0.8, dq_start=[2.0, -1.0])
    q, v, a = sb2.evaluate([0.0, 0.8])
    np.testing.assert_allclose(v[0], [2.0, -1.0])
    np.testing.assert_allclose(a[0], 0.0)
    np.testing.assert_allclose(q[1], 0.0, atol=1e-12)
