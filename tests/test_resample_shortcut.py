"""Signal.resample onto the signal's own clock returns its samples untouched (no interpolation)."""

from __future__ import annotations

import numpy as np
import pytest

from impactlog.store import Signal


@pytest.mark.parametrize("method", ["previous", "linear"])
def test_resample_on_its_own_clock_is_bit_identical(method):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.integers(900_000, 1_100_000, 500)).astype(np.int64)  # an irregular clock
    v = rng.normal(size=(500, 3)) * 1e3
    v[1, 0] = np.nan  # interpolating at t[0] weighs sample 1 by 0: nan * 0 would spoil sample 0
    v[7, 2] = np.inf
    sig = Signal.canonical("zmp", t, v, ("x", "y", "z"))
    out = sig.resample(t.copy(), method=method)
    assert np.array_equal(out.t_ns, t)
    assert out.values.tobytes() == v.tobytes()  # bit for bit, NaN and inf included
    assert out.values is not sig.values  # a copy: writing to the result leaves the signal alone
    assert (out.name, out.columns) == (sig.name, sig.columns)


def test_resample_on_another_clock_still_interpolates():
    t = np.arange(4, dtype=np.int64) * 1_000_000
    sig = Signal.canonical("zmp", t, np.arange(12.0).reshape(4, 3), ("x", "y", "z"))
    out = sig.resample(t + 500_000, method="linear")
    assert np.allclose(out.values[:3], np.arange(12.0).reshape(4, 3)[:3] + 1.5)
    assert np.isnan(out.values[3]).all()  # after the last sample: no extrapolation
    with pytest.raises(Exception, match="unknown resample method"):
        sig.resample(t, method="cubic")
