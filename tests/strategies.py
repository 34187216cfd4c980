"""Hypothesis strategies and settings shared by the readers' property tests: clocks, value matrices."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st


def increasing_ns(n: int) -> st.SearchStrategy[np.ndarray]:
    """``n`` strictly increasing int64 times [ns] from 0, irregular steps of 1 ns to 1 s."""
    steps = st.lists(st.integers(1, 10**9), min_size=n - 1, max_size=n - 1)
    return steps.map(lambda d: np.cumsum([0] + d).astype(np.int64))


def matrices(n: int, k: int, elements: st.SearchStrategy[float]) -> st.SearchStrategy[np.ndarray]:
    """(n, k) float arrays of ``elements``."""
    return st.lists(st.lists(elements, min_size=k, max_size=k), min_size=n, max_size=n).map(np.array)


FILE_PROPERTIES = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
"""The settings of the properties that write files (write -> read, damaged inputs): 25 examples, no
deadline (each example writes and reads files), and a ``tmp_path_factory`` fixture (a folder per example)."""
