"""Writer benchmarks: a trial out to DataLogger text and to a ROS 2 MCAP.

    .venv/bin/python benchmarks/bench_writers.py [--minutes 10] [--only datalogger|mcap] [--dir DIR]

The trial is ``bench_parsers.make_trial``: ``--minutes`` at 1 kHz of q, dq, tau, q_ref (30 joints),
4 F/T sensors, gsensor, gyrometer and zmp_ref.

1. DataLogger: ``write_datalogger`` (9 files, ``%.6f`` text); prints the seconds, MB/s of text and
   values/s, and checks the first and last 5000 lines of every file against Python's ``%`` formatting
   (the reference the format fixes).
2. MCAP: ``write_mcap`` of the whole trial (JointState q/dq/tau, JointState q_ref, 4 WrenchStamped,
   Imu, PointStamped zmp_ref: 8 messages per ms); prints the seconds, messages/s and MB/s (file and
   uncompressed message bytes), checks the file with the stock ``mcap`` reader's summary and reads it
   back with ``read_mcap`` (bit-identical arrays).

Each write is timed best of ``--repeat`` (default 2) runs; the box is shared, so runs vary.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_parsers import JOINTS, _best, make_trial  # noqa: E402  (the parsers benchmark's data set and timer)
from impactlog.parsers._common import JointNaming  # noqa: E402
from impactlog.parsers.datalogger import write_datalogger  # noqa: E402
from impactlog.parsers.ros2_mcap import read_mcap, write_mcap  # noqa: E402

from impactlog import names  # noqa: E402
from impactlog.store import Trial  # noqa: E402


def _port_signal(port: str) -> str:
    """The trial signal a benchmark port file holds (``RobotHardware0_q`` -> ``q``, ``sh_qOut`` -> ``q_ref``)."""
    fixed = {"sh_qOut": names.Q_REF, "sh_zmpOut": names.ZMP_REF}
    if port in fixed:
        return fixed[port]
    leaf = port.removeprefix("RobotHardware0_")
    if leaf in names.FORCE_SENSORS:
        return names.wrench(leaf)
    return {"gsensor": names.imu_acc("gsensor"), "gyrometer": names.imu_gyro("gyrometer")}.get(leaf, leaf)


def _check_lines(path: Path, trial: Trial, k: int) -> bool:
    """The first and last ``k`` lines of a port file equal Python's ``"%.6f "`` of the trial's values."""
    sig = trial[_port_signal(path.name.split(".", 1)[1])]
    lines = path.read_bytes().split(b"\n")
    if lines[-1] != b"" or len(lines) - 1 != sig.rows:
        return False
    t_abs = sig.t_ns + np.int64(trial.start_ns or 0)
    t_s = (t_abs // 10**9).astype(np.float64) + (t_abs % 10**9).astype(np.float64) / 1e9
    rows = [*range(min(k, sig.rows)), *range(max(k, sig.rows - k), sig.rows)]
    for i in rows:
        ref = "%.6f " % t_s[i] + "".join("%.6f " % v for v in sig.values[i])  # noqa: UP031 - % is the reference
        if lines[i] != ref.encode():
            return False
    return True


def bench_datalogger(trial: Trial, d: Path, repeat: int) -> dict:
    """Time write_datalogger on the trial; check a sample of lines against Python's formatting."""
    base = d / "w"
    t = _best(lambda: write_datalogger(trial, base), repeat)
    files = sorted(d.glob("w.*"))
    size = sum(f.stat().st_size for f in files)
    values = sum(s.values.size + s.rows for s in trial)
    exact = all(_check_lines(f, trial, 5000) for f in files)
    res = {
        "files": len(files),
        "text_MB": round(size / 1e6, 1),
        "seconds": round(t, 3),
        "MB_per_s": round(size / 1e6 / t, 1),
        "s_per_GB": round(t / (size / 1e9), 2),
        "values_per_s": f"{values / t:.3g}",
        "sampled_lines_equal_python_percent": exact,
    }
    print("DataLogger:", json.dumps(res), flush=True)
    return res


def bench_mcap(trial: Trial, d: Path, repeat: int) -> dict:
    """Time write_mcap on the trial; check it with the stock reader and read it back bit for bit."""
    from mcap.reader import make_reader

    path = d / "w.mcap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the notes of signals MCAP has no message for
        t = _best(lambda: write_mcap(trial, path), repeat)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    n = summary.statistics.message_count
    usize = sum(c.uncompressed_size for c in summary.chunk_indexes)
    t0 = time.perf_counter()
    back = read_mcap(path, naming=JointNaming(JOINTS, "hrp2"))
    t_read = time.perf_counter() - t0
    same = all(
        np.array_equal(back[s.name].values, s.values) and np.array_equal(back[s.name].t_ns, s.t_ns)
        for s in trial
        if s.name in back.signals
    )
    res = {
        "messages": n,
        "chunks": len(summary.chunk_indexes),
        "file_MB": round(path.stat().st_size / 1e6, 1),
        "uncompressed_MB": round(usize / 1e6, 1),
        "seconds": round(t, 3),
        "messages_per_s": f"{n / t:.3g}",
        "file_MB_per_s": round(path.stat().st_size / 1e6 / t, 1),
        "uncompressed_MB_per_s": round(usize / 1e6 / t, 1),
        "read_back_s": round(t_read, 2),
        "read_back_identical": same,
        "signals_read_back": len(back.signals),
    }
    print("MCAP:", json.dumps(res), flush=True)
    return res


def main() -> None:
    """Build the trial, run the chosen benchmarks, print the figures as JSON lines."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--only", choices=("datalogger", "mcap"), default=None)
    ap.add_argument("--dir", default=None, help="scratch directory (default: a temporary one)")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    t0 = time.perf_counter()
    trial = make_trial(args.minutes)
    print(
        f"trial: {args.minutes:g} min at 1 kHz, {len(trial.signals)} signals, built in {time.perf_counter() - t0:.1f} s"
    )
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        d = Path(tmp)
        if args.only in (None, "datalogger"):
            bench_datalogger(trial, d, args.repeat)
        if args.only in (None, "mcap"):
            bench_mcap(trial, d, args.repeat)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    print(f"peak RSS of the process (trial included): {peak:.0f} MB")


if __name__ == "__main__":
    main()
