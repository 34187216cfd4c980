"""Size sweep (issue 22): DataLogger sets of 1 to 60 minutes -> read, -> trial, -> .rrd, against pandas.

    .venv/bin/python benchmarks/bench_sizes.py [--minutes 1 2.5 5 10 20 60] [--dir DIR] [--skip-whole-from 30]

For each size it writes, into a temporary directory (never the repository), the parsers benchmark's 1 kHz
HRP-2 set (q dq tau sh_qOut for 30 joints, 4 F/T sensors, gsensor, gyrometer, sh_zmpOut: 11 files, about
1.7 MB of text per logged second), minute by minute so that writing a 60-minute set holds one minute in
memory. Then, each in its own cold process (wall time and peak RSS from ``wait4``), with the load average
before each:

- ``pandas``: ``pandas.read_csv(sep=" ", header=None, engine="c")`` of every file, all frames kept;
- ``read``: ``impactlog.parsers.read`` of the set (the whole-log reader; in-process time printed too);
- ``trial``: the whole command ``impactlog convert SET -o DIR/trial``;
- ``rrd``: the whole command ``impactlog convert SET -o DIR/x.rrd`` (windowed from 64 MB) and its size.

Prints one JSON line per size and measurement, with the load average before and after each. The whole-log
``read``/``pandas`` runs hold the whole log in memory (about 1.3 GB per 10 minutes), so they are skipped from
``--skip-whole-from`` minutes; ``trial`` and ``rrd`` read a set of 64 MB or more in windows (bounded memory).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_parsers import JOINTS
from impactlog.parsers.datalogger import write_datalogger

from impactlog import names
from impactlog.store import Signal, Trial

START_NS = 1_403_256_789_123_457_000


def _chunk(k: int, seconds: float, rate_hz: int = 1000) -> Trial:
    """Second ``k * seconds`` onwards of the benchmark log (smooth motion, realistic magnitudes)."""
    n = int(seconds * rate_hz)
    t = (np.arange(n, dtype=np.int64) + k * n) * (1_000_000_000 // rate_hz)
    rng = np.random.default_rng(k)
    ts = t / 1e9
    phase = np.random.default_rng(0).uniform(0, 2 * np.pi, 30)
    q = 0.5 * np.sin(2 * np.pi * 0.3 * ts[:, None] + phase) + 1e-4 * rng.standard_normal((n, 30))
    dq = 0.5 * 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * ts[:, None] + phase)
    trial = Trial(start_ns=START_NS)
    trial.add(Signal.canonical(names.Q, t, q, JOINTS))
    trial.add(Signal.canonical(names.DQ, t, dq, JOINTS))
    trial.add(Signal.canonical(names.TAU, t, 20 * q + rng.standard_normal((n, 30)), JOINTS))
    trial.add(Signal.canonical(names.Q_REF, t, q + 1e-3, JOINTS))
    for s in names.FORCE_SENSORS:
        w = np.array([5, 5, 300, 2, 2, 0.5]) * (1 + 0.1 * rng.standard_normal((n, 6)))
        trial.add(Signal.canonical(names.wrench(s), t, w, names.WRENCH_COLUMNS, frame=s))
    acc = [0, 0, 9.80665] + 0.05 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.imu_acc("gsensor"), t, acc, ("ax", "ay", "az")))
    trial.add(Signal.canonical(names.imu_gyro("gyrometer"), t, 0.01 * rng.standard_normal((n, 3)), ("wx", "wy", "wz")))
    zmp = [0.01, 0, -0.65] + 1e-3 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.ZMP_REF, t, zmp, names.XYZ, frame="base_link"))
    return trial


def write_set(base: Path, minutes: float, chunk_s: float = 30.0) -> list[Path]:
    """The benchmark set of ``minutes`` at ``base``, written ``chunk_s`` at a time (bounded memory)."""
    total = int(round(minutes * 60 / chunk_s))
    finals: dict[str, Path] = {}
    with tempfile.TemporaryDirectory(dir=base.parent) as tmp:
        for k in range(total):
            for f in write_datalogger(_chunk(k, chunk_s), Path(tmp) / "part"):
                final = base.with_name(base.name + f.name[len("part") :])
                with open(final, "ab" if k else "wb") as out, open(f, "rb") as src:
                    shutil.copyfileobj(src, out, 16 << 20)
                finals[final.name] = final
    return sorted(finals.values())


PANDAS = """
import sys, time, pandas as pd
t0 = time.perf_counter()
frames = [pd.read_csv(f, sep=" ", header=None, engine="c") for f in sys.argv[1:]]
print(time.perf_counter() - t0)
"""
READ = """
import sys, time
t0 = time.perf_counter()
from impactlog import parsers
t1 = time.perf_counter()
trial = parsers.read(sys.argv[1])
print(time.perf_counter() - t1)
"""


def _run(cmd: list[str]) -> dict:
    """Wall time [s], peak RSS [MB] and the last stdout line of a cold child process, with the load before it."""
    load = open("/proc/loadavg").read().split()[:3]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    out, err = p.stdout.read(), p.stderr.read()  # type: ignore[union-attr]
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd[:4])} failed: {err.strip().splitlines()[-1:]}")
    last = out.strip().splitlines()[-1] if out.strip() else ""
    after = open("/proc/loadavg").read().split()[:3]
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(ru.ru_utime + ru.ru_stime, 2),
        "peak_mb": round(ru.ru_maxrss / 1024),
        "out": last,
        "load": " ".join(load),
        "load_after": " ".join(after),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1, 2.5, 5, 10, 20, 60])
    ap.add_argument("--dir", type=Path, default=None, help="work directory (a temporary one inside it)")
    ap.add_argument("--skip-whole-from", type=float, default=30.0, help="no whole-log runs from this many minutes")
    ap.add_argument("--only", nargs="+", default=["pandas", "read", "trial", "rrd"])
    a = ap.parse_args()
    exe = [sys.executable, "-m", "impactlog"]
    for minutes in a.minutes:
        with tempfile.TemporaryDirectory(dir=a.dir, prefix="impactlog-sizes-") as tmp:
            base = Path(tmp) / "bench"
            t0 = time.perf_counter()
            files = write_set(base, minutes)
            mb = sum(f.stat().st_size for f in files) / 1e6
            print(
                json.dumps(
                    {
                        "minutes": minutes,
                        "files": len(files),
                        "text_mb": round(mb),
                        "written_s": round(time.perf_counter() - t0, 1),
                    }
                ),
                flush=True,
            )
            whole = minutes < a.skip_whole_from
            runs = {
                "pandas": [sys.executable, "-c", PANDAS, *map(str, files)] if whole else None,
                "read": [sys.executable, "-c", READ, str(base)] if whole else None,
                "trial": [*exe, "convert", str(base), "-o", str(Path(tmp) / "trial")],  # windowed from 64 MB
                "rrd": [*exe, "convert", str(base), "-o", str(Path(tmp) / "x.rrd")],
            }
            for what, cmd in runs.items():
                if cmd is None or what not in a.only:
                    continue
                r = _run(cmd)
                if what in ("pandas", "read"):
                    r["inner_s"] = round(float(r.pop("out")), 2)
                else:
                    r.pop("out")
                if what == "rrd":
                    size = (Path(tmp) / "x.rrd").stat().st_size
                    r["rrd_mb"] = round(size / 1e6)
                    r["rrd_mb_per_logged_s"] = round(size / 1e6 / (minutes * 60), 3)
                print(json.dumps({"minutes": minutes, "what": what, **r}), flush=True)


if __name__ == "__main__":
    main()
