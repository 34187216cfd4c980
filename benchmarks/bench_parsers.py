"""Parser benchmarks: DataLogger text vs pandas.read_csv(engine="c"), MCAP column-wise vs mcap_ros2.

    .venv/bin/python benchmarks/bench_parsers.py [--minutes 10] [--only datalogger|mcap] [--dir DIR]

1. DataLogger: a ``--minutes`` long 1 kHz save (q, dq, tau, sh_qOut for 30 joints, 4 F/T sensors,
   gsensor, gyrometer, sh_zmpOut), written with ``write_datalogger``; ``read_datalogger`` and
   ``pandas.read_csv(sep=" ", header=None, engine="c")`` read the same files side by side (best of 5
   interleaved runs), pandas both dropping each DataFrame at once (the ratio the target is stated in)
   and keeping them all (what a reader that returns the data pays: fresh memory for every file).
   Peak memory of our read is measured in a child process (ru_maxrss above the post-import baseline)
   and compared with the parsed numeric size.
2. MCAP: the same duration of JointState (30 joints) at 1 kHz + 4 WrenchStamped topics at 1 kHz,
   written with our numpy CDR serialiser; our reader vs plain ``mcap_ros2`` decoding
   (``make_reader(..., decoder_factories=[DecoderFactory()]).iter_decoded_messages()`` with the
   fields copied out) in the same run. Plain decoding is timed on the first 10 % of the messages and
   scaled (it takes minutes for the whole file); the figure printed says so.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from impactlog.parsers._common import JointNaming
from impactlog.parsers.datalogger import read_datalogger, write_datalogger

from impactlog import names
from impactlog.store import Signal, Trial

JOINTS = tuple(
    [f"RLEG_JOINT{i}" for i in range(6)]
    + [f"LLEG_JOINT{i}" for i in range(6)]
    + ["CHEST_JOINT0", "CHEST_JOINT1"]
    + ["HEAD_JOINT0", "HEAD_JOINT1"]
    + [f"RARM_JOINT{i}" for i in range(7)]
    + [f"LARM_JOINT{i}" for i in range(7)]
)


def make_trial(minutes: float, rate_hz: int = 1000) -> Trial:
    """A measured trial with the benchmark's signals (smooth random motion, realistic magnitudes)."""
    n = int(minutes * 60 * rate_hz)
    t = np.arange(n, dtype=np.int64) * (1_000_000_000 // rate_hz)
    rng = np.random.default_rng(0)
    ts = t / 1e9
    phase = rng.uniform(0, 2 * np.pi, 30)
    q = 0.5 * np.sin(2 * np.pi * 0.3 * ts[:, None] + phase) + 1e-4 * rng.standard_normal((n, 30))
    trial = Trial(start_ns=1_403_256_789_123_457_000)
    trial.add(Signal.canonical(names.Q, t, q, JOINTS))
    trial.add(Signal.canonical(names.DQ, t, np.gradient(q, axis=0) * rate_hz, JOINTS))
    trial.add(Signal.canonical(names.TAU, t, 20 * q + rng.standard_normal((n, 30)), JOINTS))
    trial.add(Signal.canonical(names.Q_REF, t, q + 1e-3, JOINTS))
    for s in names.FORCE_SENSORS:
        w = np.array([5, 5, 300, 2, 2, 0.5]) * (1 + 0.1 * rng.standard_normal((n, 6)))
        trial.add(Signal.canonical(names.wrench(s), t, w, names.WRENCH_COLUMNS, frame=s))
    trial.add(
        Signal.canonical(
            names.imu_acc("gsensor"), t, [0, 0, 9.80665] + 0.05 * rng.standard_normal((n, 3)), ("ax", "ay", "az")
        )
    )
    trial.add(Signal.canonical(names.imu_gyro("gyrometer"), t, 0.01 * rng.standard_normal((n, 3)), ("wx", "wy", "wz")))
    trial.add(
        Signal.canonical(
            names.ZMP_REF, t, [0.01, 0, -0.65] + 1e-3 * rng.standard_normal((n, 3)), names.XYZ, frame="base_link"
        )
    )
    return trial


def _best(fn, repeat: int = 3) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_datalogger(d: Path, minutes: float) -> dict:
    """Write the set, then time our reader and pandas side by side; measure our peak memory."""
    base = d / "bench"
    if not Path(f"{base}.RobotHardware0_q").exists():
        t0 = time.perf_counter()
        trial = make_trial(minutes)
        files = write_datalogger(trial, base)
        print(
            f"wrote {len(files)} files ({sum(f.stat().st_size for f in files) / 1e6:.0f} MB) in "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    files = sorted(d.glob("bench.*[!p]"))  # not bench.mcap
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    naming = JointNaming(JOINTS, "hrp2")

    def ours() -> None:
        read_datalogger(base, naming=naming)

    def pandas_c() -> None:  # each DataFrame dropped at once: pandas reuses the same memory for every file
        for f in files:
            pd.read_csv(f, sep=" ", header=None, engine="c")

    def pandas_keep() -> None:  # all DataFrames kept, as a reader that returns the data must
        frames = [pd.read_csv(f, sep=" ", header=None, engine="c") for f in files]
        del frames

    triples = []
    for _ in range(5):  # interleaved: the box is shared, so the load changes between runs
        triples.append((_best(ours, 1), _best(pandas_c, 1), _best(pandas_keep, 1)))
    t_ours = min(p[0] for p in triples)
    t_pd = min(p[1] for p in triples)
    t_pd_keep = min(p[2] for p in triples)
    pair_ratio = float(np.median([p[1] / p[0] for p in triples]))
    trial = read_datalogger(base, naming=naming)
    numeric = sum(s.values.nbytes + s.t_ns.nbytes for s in trial)
    # child process: warm up on a tiny set first (loads pyarrow's code pages), then measure the peak RSS
    warm = d / "warm"
    write_datalogger(make_trial(0.001), warm)
    # VmHWM, not ru_maxrss: Linux keeps ru_maxrss across fork + exec, so the child would report the parent's peak
    code = (
        "import json, re\n"
        "def hwm():\n"
        "    return int(re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1))\n"
        "from impactlog.parsers.datalogger import read_datalogger\n"
        "from impactlog.parsers._common import JointNaming\n"
        "nm = JointNaming(tuple(f'j{i}' for i in range(30)))\n"
        f"read_datalogger({str(warm)!r}, naming=nm)\n"
        "b = hwm()\n"
        f"t = read_datalogger({str(base)!r}, naming=nm)\n"
        "print(json.dumps([b, hwm()]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    before, after = json.loads(out.strip().splitlines()[-1])
    peak = (after - before) * 1024
    res = {
        "files": len(files),
        "text_MB": round(size_mb, 1),
        "rows_per_file": trial["q"].rows,
        "ours_s": round(t_ours, 3),
        "pandas_c_s": round(t_pd, 3),
        "pandas_c_keep_s": round(t_pd_keep, 3),
        "speed_ratio_ours_vs_pandas": round(t_pd / t_ours, 2),
        "speed_ratio_ours_vs_pandas_keep": round(t_pd_keep / t_ours, 2),
        "median_ratio_of_runs": round(pair_ratio, 2),
        "runs_s_ours_pandas_pandas_keep": [[round(x, 2) for x in p] for p in triples],
        "throughput_MB_s": round(size_mb / t_ours, 1),
        "numeric_MB": round(numeric / 1e6, 1),
        "peak_rss_above_baseline_MB": round(peak / 1e6, 1),
        "rss_kb": [before, after],
        "memory_ratio": round(peak / numeric, 2),
    }
    print("DataLogger:", json.dumps(res), flush=True)
    return res


def bench_mcap(d: Path, minutes: float) -> dict:
    """Write a JointState + 4 WrenchStamped bag, then time our reader and plain mcap_ros2 decoding."""
    from impactlog.parsers.ros2_mcap import read_mcap, write_mcap
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = d / "bench.mcap"
    if not path.exists():
        t0 = time.perf_counter()
        full = make_trial(minutes)
        keep = [names.Q, names.DQ, names.TAU, *(names.wrench(s) for s in names.FORCE_SENSORS)]
        write_mcap(full.with_signals(full[k] for k in keep), path)
        print(f"wrote {path.stat().st_size / 1e6:.0f} MB MCAP in {time.perf_counter() - t0:.1f} s", flush=True)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    total = summary.statistics.message_count if summary and summary.statistics else 0
    naming = JointNaming(JOINTS, "hrp2")
    t_ours = _best(lambda: read_mcap(path, naming=naming), repeat=2)
    frac = 0.1
    limit = int(total * frac)

    rows: dict[str, list] = {}

    def plain() -> None:
        rows.clear()
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for i, (_, channel, _message, msg) in enumerate(reader.iter_decoded_messages(log_time_order=False)):
                if i >= limit:
                    break
                if hasattr(msg, "position"):
                    row = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.position, msg.velocity, msg.effort)
                else:
                    w = msg.wrench
                    row = (
                        msg.header.stamp.sec,
                        msg.header.stamp.nanosec,
                        w.force.x,
                        w.force.y,
                        w.force.z,
                        w.torque.x,
                        w.torque.y,
                        w.torque.z,
                    )
                rows.setdefault(channel.topic, []).append(row)

    t_plain = _best(plain, repeat=1) / frac
    # the decoded prefix must agree with ours, value for value
    ours = read_mcap(path, naming=naming)
    js = rows["/joint_states"]
    k = len(js)
    ref_t = np.array([r[0] * 1_000_000_000 + r[1] for r in js], dtype=np.int64) - ours.start_ns
    same = np.array_equal(ours["q"].t_ns[:k], np.sort(ref_t)) and np.array_equal(
        ours["q"].values[:k], np.array([r[2] for r in js])[np.argsort(ref_t, kind="stable")]
    )
    wr = rows.get("/wrench/rfsensor", [])
    same = same and np.array_equal(ours["wrench/rfsensor"].values[: len(wr)], np.array([r[2:8] for r in wr]))
    res = {
        "messages": total,
        "MB": round(path.stat().st_size / 1e6, 1),
        "ours_s": round(t_ours, 2),
        "ours_msgs_per_s": round(total / t_ours),
        "mcap_ros2_s_scaled": round(t_plain, 1),
        "mcap_ros2_msgs_per_s": round(total / t_plain),
        "speedup": round(t_plain / t_ours, 1),
        "note": f"mcap_ros2 timed on the first {frac:.0%} of the messages and scaled",
        "values_equal_mcap_ros2": bool(same),
    }
    print("MCAP:", json.dumps(res), flush=True)
    return res


def main() -> None:
    """Run the benchmarks and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--only", choices=["datalogger", "mcap"], default=None)
    ap.add_argument("--dir", type=Path, default=None, help="keep the generated inputs here (reused if present)")
    args = ap.parse_args()
    ctx = tempfile.TemporaryDirectory() if args.dir is None else None
    d = Path(ctx.name) if ctx else args.dir
    d.mkdir(parents=True, exist_ok=True)
    try:
        if args.only in (None, "datalogger"):
            bench_datalogger(d, args.minutes)
        if args.only in (None, "mcap"):
            bench_mcap(d, args.minutes)
    finally:
        if ctx:
            ctx.cleanup()


if __name__ == "__main__":
    main()
