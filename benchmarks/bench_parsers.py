"""Parser benchmarks: DataLogger text vs pandas.read_csv(engine="c"), MCAP column-wise vs mcap_ros2.

    .venv/bin/python benchmarks/bench_parsers.py [--minutes 0.1667 1 10] [--only datalogger|mcap] [--dir DIR]
        [--runs 5]

1. DataLogger, in one process, for each ``--minutes``: a 1 kHz save (q, dq, tau, sh_qOut for 30 joints,
   4 F/T sensors, gsensor, gyrometer, sh_zmpOut), written with ``write_datalogger``. First the reader's
   first call in the process, cold (``parsers.read``: it loads the robot model that names the joints and
   the modules it imports on demand), against pandas' first ``read_csv`` of the process. Then ``--runs``
   rounds, alternated (ours first in odd rounds, pandas first in even ones): ``read_datalogger`` against
   ``pandas.read_csv(sep=" ", header=None, engine="c")`` of the same files, pandas both dropping each
   DataFrame at once and keeping them all (what a reader that returns the data pays: fresh memory for
   every file). Each run prints its wall and CPU time (``process_time``: every thread of the process) and
   the load before and after; the summary gives the medians and ours / pandas (below 1: ours is faster).
   Peak memory of our read is measured in a child process (VmHWM above the post-import baseline) and
   compared with the parsed numeric size.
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


def _timed(fn) -> dict:  # noqa: ANN001
    """Wall and CPU time of ``fn()`` (CPU: every thread of this process), with the load before and after."""
    load = open("/proc/loadavg").read().split()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return {
        "wall_s": round(time.perf_counter() - t0, 3),
        "cpu_s": round(time.process_time() - c0, 3),
        "load": float(load),
        "load_after": float(open("/proc/loadavg").read().split()[0]),
    }


def bench_datalogger(d: Path, minutes: float, runs: int = 5) -> dict:
    """Write the set, then time our reader and pandas side by side; measure our peak memory."""
    base = d / f"bench{round(minutes * 60)}s"
    if not Path(f"{base}.RobotHardware0_q").exists():
        t0 = time.perf_counter()
        trial = make_trial(minutes)
        files = write_datalogger(trial, base)
        del trial
        print(
            f"wrote {len(files)} files ({sum(f.stat().st_size for f in files) / 1e6:.0f} MB) in "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    files = sorted(d.glob(f"{base.name}.*"))
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    naming = JointNaming(JOINTS, "hrp2")
    # the first read of each in a fresh process: ours loads the robot model and its on-demand modules
    first = {}
    for who, code in (
        ("ours", f"from impactlog import parsers\nparsers.read({str(base)!r})"),
        ("pandas", f"[pd.read_csv(f, sep=' ', header=None, engine='c') for f in {[str(f) for f in files]!r}]"),
    ):
        pre = "from impactlog import parsers" if who == "ours" else "import pandas as pd"
        child = (
            f"import json, time\n{pre}\nt0, c0 = time.perf_counter(), time.process_time()\n{code}\n"
            "print(json.dumps([time.perf_counter() - t0, time.process_time() - c0]))\n"
        )
        out = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, check=True).stdout
        wall, cpu = json.loads(out.strip().splitlines()[-1])
        first[who] = {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}

    def ours() -> None:
        read_datalogger(base, naming=naming)

    def pandas_c() -> None:  # each DataFrame dropped at once: pandas reuses the same memory for every file
        for f in files:
            pd.read_csv(f, sep=" ", header=None, engine="c")

    def pandas_keep() -> None:  # all DataFrames kept, as a reader that returns the data must
        frames = [pd.read_csv(f, sep=" ", header=None, engine="c") for f in files]
        del frames

    ours()  # warm: modules imported, the compiled kernel loaded, as for every read after the first
    pandas_keep()
    rounds = []
    for k in range(runs):  # alternated: the box is shared, so the load changes between runs
        order = [("ours", ours), ("pandas", pandas_c), ("pandas_keep", pandas_keep)]
        got = {name: _timed(fn) for name, fn in (order if k % 2 == 0 else order[::-1])}
        rounds.append(got)
        print("DataLogger run:", json.dumps({"minutes": minutes, "round": k, **got}), flush=True)

    def med(who: str, what: str) -> float:
        return round(float(np.median([r[who][what] for r in rounds])), 3)

    def ratio(who: str, what: str) -> float:  # ours / baseline, per round, median
        return round(float(np.median([r["ours"][what] / r[who][what] for r in rounds])), 2)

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
    loads = [r[w][k] for r in rounds for w in r for k in ("load", "load_after")]
    res = {
        "minutes": minutes,
        "files": len(files),
        "text_MB": round(size_mb, 1),
        "rows_per_file": trial["q"].rows,
        "first_read_in_process": first,
        "first_read_ours_over_pandas_cpu": round(first["ours"]["cpu_s"] / first["pandas"]["cpu_s"], 2),
        "median_s_cpu": {w: med(w, "cpu_s") for w in ("ours", "pandas", "pandas_keep")},
        "median_s_wall": {w: med(w, "wall_s") for w in ("ours", "pandas", "pandas_keep")},
        "ours_over_pandas_keep_cpu": ratio("pandas_keep", "cpu_s"),
        "ours_over_pandas_keep_wall": ratio("pandas_keep", "wall_s"),
        "ours_over_pandas_cpu": ratio("pandas", "cpu_s"),
        "ours_over_pandas_wall": ratio("pandas", "wall_s"),
        "load_1min_range": [min(loads), max(loads)],
        "throughput_MB_s": round(size_mb / med("ours", "wall_s"), 1),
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
    ap.add_argument("--minutes", type=float, nargs="+", default=[10.0])
    ap.add_argument("--runs", type=int, default=5, help="alternated rounds per size (DataLogger)")
    ap.add_argument("--only", choices=["datalogger", "mcap"], default=None)
    ap.add_argument("--dir", type=Path, default=None, help="keep the generated inputs here (reused if present)")
    args = ap.parse_args()
    ctx = tempfile.TemporaryDirectory() if args.dir is None else None
    d = Path(ctx.name) if ctx else args.dir
    d.mkdir(parents=True, exist_ok=True)
    try:
        if args.only in (None, "datalogger"):
            for minutes in args.minutes:
                bench_datalogger(d, minutes, args.runs)
        if args.only in (None, "mcap"):
            bench_mcap(d, args.minutes[0])
    finally:
        if ctx:
            ctx.cleanup()


if __name__ == "__main__":
    main()
