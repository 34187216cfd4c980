"""Benchmark: impactlog.spatial's numpy conversions against scipy's ``Rotation`` on whole trials.

Times each conversion used per sample (quaternion <-> matrix, roll-pitch-yaw <-> matrix) on
``--samples`` random rotations, best of ``--repeat``, and checks that both routes agree.

    .venv/bin/python benchmarks/bench_spatial.py [--samples 600000] [--repeat 5]

Measured 2026-12-20, 600k samples, best of 5-7, 2 cores shared (load 6.4-6.9), numpy 2.4.6, scipy 1.17.1:
quat -> matrix numpy 197-249 ms, scipy 80-87 ms; matrix -> quat 416-427 vs 993-1037 ms; rpy -> matrix
181-276 vs 1930-2551 ms; matrix -> rpy 115-125 vs 1220-1241 ms. scipy is 2.4-10x slower except for
quat -> matrix, where it is 2.5x faster but rounds differently in the last bit: the committed samples
(tests/test_samples.py compares their README figures) were made with the numpy formula, so it stays
until they are regenerated. Rotation vectors (not per-sample hot) come from scipy.
"""

from __future__ import annotations

import argparse
import os
import timeit
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from impactlog import spatial


def best(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``repeat`` calls [s]."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600_000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    rot = Rotation.random(a.samples, rng=np.random.default_rng(0))
    quat = rot.as_quat()
    mat = rot.as_matrix()
    rpy = rot.as_euler("xyz")
    np.testing.assert_allclose(spatial.quat_to_matrix(quat), mat, atol=1e-12)
    np.testing.assert_allclose(spatial.rpy_to_matrix(rpy), mat, atol=1e-12)
    cases = [
        ("quat -> matrix", lambda: spatial.quat_to_matrix(quat), lambda: Rotation.from_quat(quat).as_matrix()),
        (
            "matrix -> quat",
            lambda: spatial.matrix_to_quat(mat),
            lambda: Rotation.from_matrix(mat).as_quat(canonical=True),
        ),
        ("rpy -> matrix", lambda: spatial.rpy_to_matrix(rpy), lambda: Rotation.from_euler("xyz", rpy).as_matrix()),
        ("matrix -> rpy", lambda: spatial.matrix_to_rpy(mat), lambda: Rotation.from_matrix(mat).as_euler("xyz")),
    ]
    print(f"{a.samples:,} rotations, best of {a.repeat}, load {os.getloadavg()[0]:.1f}")
    for name, ours, theirs in cases:
        t_ours, t_scipy = best(ours, a.repeat), best(theirs, a.repeat)
        print(f"  {name:16s} numpy {t_ours * 1e3:7.1f} ms   scipy {t_scipy * 1e3:7.1f} ms   ({t_scipy / t_ours:.2f}x)")


if __name__ == "__main__":
    main()
