"""Tests of impactlog.derivatives: central differences exact for quadratics, the low-pass equal to scipy's."""

from __future__ import annotations

import numpy as np
import pytest

from impactlog import derivatives, kinematics
from impactlog.errors import ModelError


def test_kinematics_takes_them_from_here() -> None:
    """``kinematics.differentiate`` and ``kinematics.lowpass`` (public there since before) are these."""
    assert kinematics.differentiate is derivatives.differentiate and kinematics.lowpass is derivatives.lowpass


def test_differentiate_exact_for_quadratic_and_errors() -> None:
    """Central differences are exact for quadratics on non-uniform times; bad inputs are named."""
    t = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.5e-3, 1.5e-3, 50)])
    x = 3 * t**2 - t + 2
    np.testing.assert_allclose(derivatives.differentiate(t, x), 6 * t - 1, atol=1e-9)
    np.testing.assert_allclose(derivatives.differentiate(t, x, order=2), 6.0, atol=1e-5)
    with pytest.raises(ModelError, match="need >= 3 samples"):
        derivatives.differentiate(t[:2], x[:2])
    with pytest.raises(ModelError, match="times must increase strictly; sample 3 does not"):
        derivatives.differentiate(np.array([0.0, 1, 2, 2, 3]), np.zeros(5))
    with pytest.raises(ModelError, match="a cutoff needs uniform sampling"):
        derivatives.differentiate(t, x, cutoff_hz=10.0)
    with pytest.raises(ModelError, match=r"cutoff 600.0 Hz must be in \(0, 500\) Hz"):
        derivatives.differentiate(np.arange(10) * 1e-3, np.zeros(10), cutoff_hz=600.0)
    with pytest.raises(ModelError, match=r"^differentiate: need >= 3 samples"):
        derivatives.differentiate(t[:2], x[:2])
    with pytest.raises(ModelError, match=r"^lowpass: need >= 3 samples"):  # the filter names itself
        derivatives.lowpass(t[:2], x[:2], 10.0)
    with pytest.raises(ModelError, match=r"^lowpass: a cutoff needs uniform sampling"):
        derivatives.lowpass(t, x, 10.0)


@pytest.mark.parametrize(("n", "cutoff_hz", "rate_hz"), [(300, 50.0, 1000.0), (20, 5.0, 100.0), (4000, 0.5, 1000.0)])
def test_lowpass_equals_scipy_zero_phase_butterworth(n, cutoff_hz, rate_hz) -> None:
    """The numpy lowpass equals scipy's zero-phase 4th-order Butterworth (sosfiltfilt, same odd padding)."""
    from scipy.signal import butter, filtfilt, sosfiltfilt

    rng = np.random.default_rng(11)
    t = np.arange(n) / rate_hz
    x = np.cumsum(rng.standard_normal((n, 2, 3)), axis=0) + np.sin(2 * np.pi * t)[:, None, None]
    pad = min(n - 1, max(15, round(3.0 / (cutoff_hz / rate_hz))))
    wn = cutoff_hz / (rate_hz / 2)
    want = sosfiltfilt(butter(4, wn, output="sos"), x, axis=0, padlen=pad)
    got = derivatives.lowpass(t, x, cutoff_hz)
    assert got.shape == x.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * np.ptp(x))
    if wn > 0.01:  # the (b, a) form is exact enough there too
        np.testing.assert_allclose(got, filtfilt(*butter(4, wn), x, axis=0, padlen=pad), rtol=0, atol=1e-11 * np.ptp(x))
