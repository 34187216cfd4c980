"""Benchmark of ``impactlog catalog``: build a catalog of 1000 simulated 10-s trials, then query it.

Run: ``.venv/bin/python benchmarks/bench_catalog.py [--trials N] [--jobs 1 2] [--cluster-local J] [--data DIR]``.

The trials are made once (kept in ``--data``, default ``$TMPDIR/impactlog-bench-catalog``) from the
committed simulated sample ``sample_logs/nailing_trial`` (MuJoCo, 200 Hz): its first blow cycle
(0.5-2.8 s: swing, contact, swing-back, rest) is repeated onto a 10-s clock (rest 0-0.5 s, then four
cycles and a bit: 4 blows), and each trial gets its own wrist force scale (0.6-1.4), force noise
(0.3 N), a shift of the whole motion by 0-0.2 s and a role (measured / simulated, alternately). A
trial keeps what the analysis reads (``q``, ``base``, the wrist and foot wrenches: 0.9 MB of Parquet).

Each build starts from an empty catalog (every trial converted and analysed); then a rebuild with
nothing changed, and the aggregate query over all impacts (a fresh DuckDB connection each time).
Prints the figures with the load average (2-core box shared with other jobs: figures move ±2x).
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from impactlog.catalog import BuildOptions, build_catalog, query
from impactlog.store import Signal, Trial

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "nailing_trial"
KEEP = ("q", "base", "wrench/rhsensor", "wrench/rfsensor", "wrench/lfsensor")
CYCLE = (0.5, 2.8)  # the first blow cycle of the sample [s]
DURATION_S = 10.0
AGGREGATE = (
    "SELECT t.role, count(*) AS impacts, count(DISTINCT i.trial_id) AS trials, avg(i.peak_force_n) AS mean_peak_n, "
    "quantile_cont(i.tool_speed_before_mps, 0.5) AS median_speed_mps, min(i.zmp_margin_min_m) AS worst_margin_m, "
    "avg(i.impulse_ns) AS mean_impulse_ns FROM impacts i JOIN trials t USING (trial_id) GROUP BY t.role ORDER BY t.role"
)


def make_trial(base: Trial, k: int) -> Trial:
    """Trial ``k``: the sample's first cycle repeated over 10 s, its own force scale, noise, shift and role."""
    rng = np.random.default_rng(k)
    period_ns = base["q"].t_ns[1] - base["q"].t_ns[0]
    t_ns = np.arange(0, int(DURATION_S * 1e9), period_ns, dtype=np.int64)
    shift_s = rng.uniform(0.0, 0.2)
    t = t_ns / 1e9 - shift_s
    c0, c1 = CYCLE
    src = np.where(t < c0, np.clip(t, 0.0, None), c0 + np.mod(t - c0, c1 - c0))
    src_ns = np.round(src * 1e9 / period_ns).astype(np.int64) * period_ns  # a sample of the source clock
    scale = rng.uniform(0.6, 1.4)
    signals = {}
    for name in KEEP:
        s = base[name]
        idx = np.clip(np.searchsorted(s.t_ns, src_ns), 0, s.rows - 1)
        v = s.values[idx].copy()
        if name == "wrench/rhsensor":
            v = v * scale + rng.normal(0.0, 0.3, v.shape)
        signals[name] = Signal.canonical(name, t_ns, v, s.columns, unit=s.unit, frame=s.frame)
    return Trial(
        signals=signals,
        role="measured" if k % 2 else "simulated",
        robot="tetsu",
        notes=[f"bench_catalog trial {k}: force x{scale:.3f}, shifted {shift_s * 1e3:.0f} ms"],
    )


def make_data(data: Path, n: int) -> Path:
    """The N trials under ``data/trials-N`` (made once; reused when complete)."""
    root = data / f"trials-{n}"
    done = root / ".complete"
    if done.is_file():
        return root
    shutil.rmtree(root, ignore_errors=True)
    base = Trial.load(SAMPLE)
    t0 = time.perf_counter()
    for k in range(n):
        make_trial(base, k).save(root / f"month-{k % 12 + 1:02d}" / f"trial-{k:04d}")
    done.write_text("")
    size = sum(f.stat().st_size for f in root.rglob("*.parquet"))
    print(f"made {n} trials of {DURATION_S:g} s in {time.perf_counter() - t0:.1f} s: {size / 1e6:.0f} MB in {root}")
    return root


def load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3]) if Path("/proc/loadavg").exists() else "?"


def bench_build(root: Path, cat: Path, n: int, opts: BuildOptions, label: str) -> None:
    shutil.rmtree(cat, ignore_errors=True)
    l0 = load()
    t0 = time.perf_counter()
    res = build_catalog([root], cat, opts)
    dt = time.perf_counter() - t0
    assert res.trials == n and res.errors == 0, res
    print(
        f"build {label}: {n} trials, {res.impacts} impacts in {dt:.1f} s = {dt / n * 1e3:.0f} ms per trial "
        f"(load before {l0}, after {load()})"
    )
    t0 = time.perf_counter()
    again = build_catalog([root], cat, opts)
    assert again.redone == ()
    print(f"  rebuild, nothing changed: {time.perf_counter() - t0:.2f} s (size+mtime of {n} trials' files)")


def bench_query(cat: Path) -> None:
    t0 = time.perf_counter()
    query(cat, "SELECT count(*) FROM impacts")
    first = time.perf_counter() - t0
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        rows = query(cat, AGGREGATE).to_pylist()
        times.append(time.perf_counter() - t0)
    print(
        f"aggregate query over all impacts (new connection each): best {min(times) * 1e3:.0f} ms, worst "
        f"{max(times) * 1e3:.0f} ms; the first query of the process {first * 1e3:.0f} ms (load {load()})"
    )
    for r in rows:
        print("  ", {k: round(v, 4) if isinstance(v, float) else v for k, v in r.items()})
    assert max(times) < 1.0, times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--jobs", type=int, nargs="*", default=[2, 1], help="builds to time (none: query only)")
    ap.add_argument("--cluster-local", type=int, metavar="J", default=0, help="also build on a LocalCluster of J")
    ap.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "impactlog-bench-catalog")
    args = ap.parse_args()
    root = make_data(args.data, args.trials)
    cat = args.data / f"catalog-{args.trials}"
    if not args.jobs and not args.cluster_local and not cat.is_dir():
        bench_build(root, cat, args.trials, BuildOptions(jobs=2), "--jobs 2")
    for j in args.jobs:
        bench_build(root, cat, args.trials, BuildOptions(jobs=j), f"--jobs {j}")
    if args.cluster_local:
        from impactlog.cluster import cluster_client

        with cluster_client(None, n_workers=args.cluster_local) as client:
            opts = BuildOptions(cluster=client.scheduler.address)
            bench_build(root, cat, args.trials, opts, f"LocalCluster of {args.cluster_local}")
    bench_query(cat)
    print(f"cpu count {os.cpu_count()}")


if __name__ == "__main__":
    main()
