"""Store throughput: save/load a 10-minute, 1 kHz, 30-column signal set (600k rows) against plain
pandas ``to_parquet`` / ``read_parquet`` of the same data, measured in the same run.

Run: ``python benchmarks/bench_store.py [--minutes 10] [--repeat 3]``. Prints MB/s (numeric payload,
int64 time + float64 values) and the ratio store/pandas (>= 1 means the store is at least as fast).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from bench_parsers import _best  # the benchmarks' best-of-n timer

from impactlog.store import Signal, Trial


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--columns", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    n = int(a.minutes * 60 * 1000)
    rng = np.random.default_rng(1)
    t = np.arange(n, dtype=np.int64) * 1_000_000
    values = np.cumsum(rng.normal(scale=1e-3, size=(n, a.columns)), axis=0)
    cols = [f"J{j}" for j in range(a.columns)]
    trial = Trial({"q": Signal.canonical("q", t, values, cols)})
    df = pd.DataFrame(values, columns=cols)
    df.insert(0, "t_ns", t)
    mb = (t.nbytes + values.nbytes) / 1e6
    tmp = Path(tempfile.mkdtemp())
    try:
        save = _best(lambda: trial.save(tmp / "trial"), a.repeat)
        load = _best(lambda: Trial.load(tmp / "trial"), a.repeat)
        pd_save = _best(lambda: df.to_parquet(tmp / "pandas.parquet"), a.repeat)
        pd_load = _best(lambda: pd.read_parquet(tmp / "pandas.parquet"), a.repeat)
        assert Trial.load(tmp / "trial").identical(trial)
        size_store = sum(f.stat().st_size for f in (tmp / "trial").iterdir()) / 1e6
        size_pd = (tmp / "pandas.parquet").stat().st_size / 1e6
    finally:
        shutil.rmtree(tmp)
    print(f"{n} rows x {a.columns} columns = {mb:.1f} MB numeric payload (best of {a.repeat})")
    print(
        f"store  save {save:6.3f} s  {mb / save:7.1f} MB/s   load {load:6.3f} s  {mb / load:7.1f} MB/s"
        f"   on disk {size_store:.1f} MB"
    )
    print(
        f"pandas save {pd_save:6.3f} s  {mb / pd_save:7.1f} MB/s   load {pd_load:6.3f} s  {mb / pd_load:7.1f} MB/s"
        f"   on disk {size_pd:.1f} MB"
    )
    print(f"ratio store/pandas: save {pd_save / save:.2f}x, load {pd_load / load:.2f}x (>= 1: store as fast or faster)")


if __name__ == "__main__":
    main()
