"""Size sweep (issue 22): DataLogger sets of 10 s to 60 min -> read, -> trial, -> .rrd, against pandas.

    .venv/bin/python benchmarks/bench_sizes.py [--minutes 0.1667 1 2.5 5 10 20 60] [--pairs 3] [--dir DIR]
        [--only pandas read info trial rrd] [--skip-whole-from 90]

For each size it writes, into a temporary directory (never the repository), the parsers benchmark's 1 kHz
HRP-2 set (q dq tau sh_qOut for 30 joints, 4 F/T sensors, gsensor, gyrometer, sh_zmpOut: 11 files, about
1.7 MB of text per logged second), 30 s at a time so that writing a 60-minute set holds 30 s in memory.
Then, each in its own cold process (wall time, the child's CPU time and peak RSS from ``wait4``, the load
average before and after each run):

- ``pandas``: ``python -c`` ``pandas.read_csv(sep=" ", header=None, engine="c")`` of every file, all frames
  kept (the baseline);
- ``read``: ``python -c`` ``impactlog.parsers.read`` of the set (the whole-log reader);
- ``info``: the whole command ``impactlog info SET`` (the read, a summary printed);
- ``trial``: the whole command ``impactlog convert SET -o DIR/trial`` (windowed from 64 MB);
- ``rrd``: the whole command ``impactlog convert SET -o DIR/x.rrd`` (windowed from 64 MB) and its size.

``pandas``, ``read`` and ``info`` run in ``--pairs`` rounds, alternated (pandas first in odd rounds, last in
even ones, so a load that drifts favours neither); ``pandas`` and ``read`` also print their in-process read
(after the imports: wall and CPU). ``trial`` and ``rrd`` run once. One JSON line per run, then per size a
``summary`` line: the median CPU and wall of each and the ratios ours / pandas (below 1: ours is faster) for
the cold process and the in-process read, with the range of the load. The whole-log ``read``/``pandas``/``info``
runs hold the whole log in memory (about 1.3 GB per 10 minutes each), so they are skipped from
``--skip-whole-from`` minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# Nothing heavy at the top: this process stays small, because Linux starts a child's ru_maxrss (the peak
# RSS that wait4 reports) at its parent's, so a parent that had numpy and a written set in memory would
# floor every child's peak. The sets are written by a child process (``--write``).

START_NS = 1_403_256_789_123_457_000


def _chunk(k: int, seconds: float, rate_hz: int = 1000, blow_every_s: float | None = None) -> Any:
    """Second ``k * seconds`` onwards of the benchmark log (smooth motion, realistic magnitudes).

    ``blow_every_s``: a hammer blow on the right wrist sensor every that many seconds (the first at half
    the period): a 600 N pulse along the sensor's z, peaking 5 ms after contact and decaying over about
    45 ms (the paper's shape, ``A (t/tau) exp(1 - t/tau)``, tau = 5 ms), so a long log has its impacts.
    """
    import numpy as np
    from bench_parsers import JOINTS

    from impactlog import names
    from impactlog.store import Signal, Trial

    n = int(seconds * rate_hz)
    t = (np.arange(n, dtype=np.int64) + k * n) * (1_000_000_000 // rate_hz)
    rng = np.random.default_rng(k)
    ts = t / 1e9
    phase = np.random.default_rng(0).uniform(0, 2 * np.pi, 30)
    q = 0.5 * np.sin(2 * np.pi * 0.3 * ts[:, None] + phase) + 1e-4 * rng.standard_normal((n, 30))
    dq = 0.5 * 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * ts[:, None] + phase)
    if blow_every_s:
        # the right arm (RARM_JOINT0-6) strikes: still, then a 0.4-s accelerating swing that stops at the
        # contact, 0.2 s held, a slow return (so the tool's speed drops across every blow, as a blow's does)
        u = np.mod(ts - blow_every_s / 2, blow_every_s)  # seconds since the last contact
        swing, hold = 0.4, 0.2
        back = np.clip((u - hold) / (blow_every_s - swing - hold), 0.0, 1.0)
        ds_back = np.where((u > hold) & (u < blow_every_s - swing), -1.0 / (blow_every_s - swing - hold), 0.0)
        x = np.clip((u - (blow_every_s - swing)) / swing, 0.0, 1.0)
        stroke = np.where(u >= blow_every_s - swing, x**2, 1.0 - back)
        d_stroke = np.where(u >= blow_every_s - swing, 2 * x / swing, ds_back)
        gain = np.array([-0.8, 0.0, 0.0, -0.5, 0.0, 0.0, 0.0])
        q[:, 16:23] = 0.5 * np.sin(phase[16:23]) + stroke[:, None] * gain
        dq[:, 16:23] = d_stroke[:, None] * gain
    trial = Trial(start_ns=START_NS)
    trial.add(Signal.canonical(names.Q, t, q, JOINTS))
    trial.add(Signal.canonical(names.DQ, t, dq, JOINTS))
    trial.add(Signal.canonical(names.TAU, t, 20 * q + rng.standard_normal((n, 30)), JOINTS))
    trial.add(Signal.canonical(names.Q_REF, t, q + 1e-3, JOINTS))
    for s in names.FORCE_SENSORS:
        w = np.array([5, 5, 300, 2, 2, 0.5]) * (1 + 0.1 * rng.standard_normal((n, 6)))
        if blow_every_s and s == "rhsensor":
            since = np.mod(ts - blow_every_s / 2, blow_every_s)  # seconds since the last blow's contact
            tau = 0.005
            w[:, 2] += np.where(since < 0.1, 600.0 * (since / tau) * np.exp(1 - since / tau), 0.0)
        trial.add(Signal.canonical(names.wrench(s), t, w, names.WRENCH_COLUMNS, frame=s))
    acc = [0, 0, 9.80665] + 0.05 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.imu_acc("gsensor"), t, acc, ("ax", "ay", "az")))
    trial.add(Signal.canonical(names.imu_gyro("gyrometer"), t, 0.01 * rng.standard_normal((n, 3)), ("wx", "wy", "wz")))
    zmp = [0.01, 0, -0.65] + 1e-3 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.ZMP_REF, t, zmp, names.XYZ, frame="base_link"))
    return trial


def write_set(base: Path, minutes: float, chunk_s: float = 30.0, blow_every_s: float | None = None) -> list[Path]:
    """The benchmark set of ``minutes`` at ``base``, written ``chunk_s`` at a time (bounded memory);
    ``blow_every_s``: a blow on the right wrist that often (``_chunk``)."""
    from impactlog.parsers.datalogger import write_datalogger

    chunk_s = min(chunk_s, minutes * 60)
    total = int(round(minutes * 60 / chunk_s))
    finals: dict[str, Path] = {}
    with tempfile.TemporaryDirectory(dir=base.parent) as tmp:
        for k in range(total):
            for f in write_datalogger(_chunk(k, chunk_s, blow_every_s=blow_every_s), Path(tmp) / "part"):
                final = base.with_name(base.name + f.name[len("part") :])
                with open(final, "ab" if k else "wb") as out, open(f, "rb") as src:
                    shutil.copyfileobj(src, out, 16 << 20)
                finals[final.name] = final
    return sorted(finals.values())


PANDAS = """
import sys, time, pandas as pd
t0, c0 = time.perf_counter(), time.process_time()
frames = [pd.read_csv(f, sep=" ", header=None, engine="c") for f in sys.argv[1:]]
print(time.perf_counter() - t0, time.process_time() - c0)
"""
READ = """
import sys, time
from impactlog import parsers
t0, c0 = time.perf_counter(), time.process_time()
trial = parsers.read(sys.argv[1])
print(time.perf_counter() - t0, time.process_time() - c0)
"""


#: the children's environment: bytecode may be written (as an installed package has it), so that after
#: the warm-up no run compiles our modules from source
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _load() -> str:
    return " ".join(open("/proc/loadavg").read().split()[:3])


def _run(cmd: list[str]) -> dict:
    """Wall time [s], CPU time [s], peak RSS [MB] and the last stdout line of a cold child process, with the
    load before and after it."""
    load = _load()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=out, stderr=err, text=True, env=_ENV)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        text, error = out.read(), err.read()
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd[:4])} failed: {error.strip().splitlines()[-1:]}")
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(ru.ru_utime + ru.ru_stime, 2),
        "peak_mb": round(ru.ru_maxrss / 1024),
        "out": text.strip().splitlines()[-1] if text.strip() else "",
        "load": load,
        "load_after": _load(),
    }


def _med(xs: list[float]) -> float:
    return round(float(statistics.median(xs)), 2)


def _summary(minutes: float, runs: dict[str, list[dict]]) -> dict:
    """Medians per measurement and the ratios ours / pandas (cold process, in-process), with the load range."""
    med = {k: {f: _med([r[f] for r in v]) for f in ("cpu_s", "wall_s")} for k, v in runs.items()}
    out: dict = {"minutes": minutes, "what": "summary", "median": med}
    loads = [float(r[k].split()[0]) for v in runs.values() for r in v for k in ("load", "load_after")]
    out["load_1min_range"] = [min(loads), max(loads)] if loads else None
    base = runs.get("pandas")
    if not base:
        return out
    for what in ("read", "info"):  # each run against the pandas run of its round
        pairs = list(zip(runs.get(what, []), base, strict=False))
        if pairs:
            out[f"{what}_over_pandas_cpu"] = _med([a["cpu_s"] / b["cpu_s"] for a, b in pairs])
            out[f"{what}_over_pandas_wall"] = _med([a["wall_s"] / b["wall_s"] for a, b in pairs])
    pairs = list(zip(runs.get("read", []), base, strict=False))
    if pairs:
        out["inner_read_over_pandas_cpu"] = _med([a["inner_cpu_s"] / b["inner_cpu_s"] for a, b in pairs])
        out["inner_read_over_pandas_wall"] = _med([a["inner_wall_s"] / b["inner_wall_s"] for a, b in pairs])
        out["inner_median_cpu_wall_s"] = {
            k: [_med([r["inner_cpu_s"] for r in runs[k]]), _med([r["inner_wall_s"] for r in runs[k]])]
            for k in ("pandas", "read")
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1 / 6, 1, 2.5, 5, 10, 20, 60])
    ap.add_argument("--dir", type=Path, default=None, help="work directory (a temporary one inside it)")
    ap.add_argument("--pairs", type=int, default=3, help="alternated rounds of pandas / read / info per size")
    ap.add_argument("--skip-whole-from", type=float, default=90.0, help="no whole-log runs from this many minutes")
    ap.add_argument("--only", nargs="+", default=["pandas", "read", "info", "trial", "rrd"])
    ap.add_argument("--write", nargs=2, metavar=("BASE", "MINUTES"), help=argparse.SUPPRESS)  # the child's job
    ap.add_argument("--no-warm-up", action="store_true", help="time the first runs too (compiles, caches)")
    a = ap.parse_args()
    if a.write:
        files = write_set(Path(a.write[0]), float(a.write[1]))
        print(json.dumps([str(f) for f in files]))
        return
    exe = [sys.executable, "-m", "impactlog"]
    for minutes in a.minutes:
        minutes = round(minutes, 4)
        with tempfile.TemporaryDirectory(dir=a.dir, prefix="impactlog-sizes-") as tmp:
            base = Path(tmp) / "bench"
            t0 = time.perf_counter()
            job = [sys.executable, __file__, "--write", str(base), str(minutes)]
            wrote = subprocess.run(job, capture_output=True, text=True, check=True)
            files = [Path(f) for f in json.loads(wrote.stdout.strip().splitlines()[-1])]
            mb = sum(f.stat().st_size for f in files) / 1e6
            print(
                json.dumps(
                    {
                        "minutes": minutes,
                        "seconds": round(minutes * 60, 1),
                        "files": len(files),
                        "text_mb": round(mb, 1),
                        "written_s": round(time.perf_counter() - t0, 1),
                    }
                ),
                flush=True,
            )
            whole = minutes < a.skip_whole_from
            cold = {
                "pandas": [sys.executable, "-c", PANDAS, *map(str, files)],
                "read": [sys.executable, "-c", READ, str(base)],
                "info": [*exe, "info", str(base)],
            }
            cold = {k: v for k, v in cold.items() if k in a.only and whole}
            runs: dict[str, list[dict]] = {k: [] for k in cold}
            if not a.no_warm_up:  # bytecode written, C kernel built: what every run after the first finds
                for cmd in cold.values():
                    _run(cmd)
            for round_ in range(a.pairs if cold else 0):
                order = list(cold) if round_ % 2 == 0 else list(cold)[::-1]
                for what in order:
                    r = _run(cold[what])
                    out = r.pop("out")
                    if what in ("pandas", "read"):
                        wall, cpu = out.split()
                        r["inner_wall_s"], r["inner_cpu_s"] = round(float(wall), 2), round(float(cpu), 2)
                    runs[what].append(r)
                    print(json.dumps({"minutes": minutes, "what": what, "round": round_, **r}), flush=True)
            if runs:
                print(json.dumps(_summary(minutes, runs)), flush=True)
            once = {
                "trial": [*exe, "convert", str(base), "-o", str(Path(tmp) / "trial")],  # windowed from 64 MB
                "rrd": [*exe, "convert", str(base), "-o", str(Path(tmp) / "x.rrd")],
            }
            for what, cmd in once.items():
                if what not in a.only:
                    continue
                r = _run(cmd)
                r.pop("out")
                if what == "rrd":
                    size = (Path(tmp) / "x.rrd").stat().st_size
                    r["rrd_mb"] = round(size / 1e6)
                    r["rrd_mb_per_logged_s"] = round(size / 1e6 / (minutes * 60), 3)
                print(json.dumps({"minutes": minutes, "what": what, **r}), flush=True)


if __name__ == "__main__":
    main()
