"""Streamer benchmark: a long 1 kHz HRP-2 DataLogger set -> .rrd with everything, vs pandas.read_csv.

    .venv/bin/python benchmarks/bench_stream.py [--minutes 10] [--dir DIR] [--runs 3] [--no-viewer]

1. Writes the parsers benchmark's set (``bench_parsers.make_trial``: q, dq, tau, sh_qOut for 30 joints,
   4 F/T sensors, gsensor, gyrometer, sh_zmpOut at 1 kHz) with ``write_datalogger``; with ``--dir``,
   a set already there (``DIR/bench.*``, as ``bench_parsers.py --dir`` leaves it) is reused.
2. Times ``pandas.read_csv(sep=" ", header=None, engine="c")`` over the same files two ways: each
   DataFrame dropped at once (pandas reuses the same memory for every file) and all DataFrames kept
   (what a reader that returns the data pays: fresh memory for every file; the fair baseline).
3. In a child process: reads the set (``impactlog.parsers``) and writes the ``.rrd`` with
   ``impactlog.stream.convert_to_rrd`` (robot x2 copies, arrows, ZMP/GCoM/polygon, every plot);
   prints both times (wall and CPU) and the peak memory (VmHWM) of that process.
   Steps 2 and 3 are interleaved ``--runs`` times (the box is shared): best of each, median ratio.
4. Reports the ``.rrd`` size and how long a headless 0.41 viewer takes from start to "recording
   loaded, nothing loading" and to its first rendered frame (lavapipe software rendering).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).parent))
from bench_parsers import make_trial  # noqa: E402
from impactlog.parsers.datalogger import write_datalogger  # noqa: E402

CHILD = """
import json, os, sys, threading, time
threads = {}  # tid -> (name, CPU seconds), sampled: Rerun's writer thread ends before convert_to_rrd returns
def sample():
    while True:
        for tid in os.listdir("/proc/self/task"):
            try:
                stat = open(f"/proc/self/task/{tid}/stat").read().rsplit(")", 1)[1].split()
                name = open(f"/proc/self/task/{tid}/comm").read().strip()
            except OSError:
                continue
            threads[tid] = (name, (int(stat[11]) + int(stat[12])) / os.sysconf("SC_CLK_TCK"))
        time.sleep(0.05)
threading.Thread(target=sample, daemon=True).start()
t0 = time.perf_counter()
from impactlog import parsers
from impactlog.stream import convert_to_rrd
t1, c1 = time.perf_counter(), time.process_time()
trial = parsers.read(sys.argv[1])
t2, c2 = time.perf_counter(), time.process_time()
convert_to_rrd([trial], sys.argv[2])
t3, c3 = time.perf_counter(), time.process_time()
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
writer = sum(c for n, c in threads.values() if n == "file_writer")
print(json.dumps({"import_s": t1 - t0, "read_s": t2 - t1, "stream_s": t3 - t2, "peak_mb": hwm / 1024,
                  "read_cpu_s": c2 - c1, "stream_cpu_s": c3 - c2, "rerun_writer_cpu_s": writer,
                  "rows": trial["q"].rows}))
"""


def viewer_open_s(rrd: Path) -> dict:
    """Seconds from starting a headless viewer on ``rrd`` to the recording loaded, and to a first frame."""
    import rerun_cli

    from impactlog import viewer

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    exe = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
    env = dict(os.environ, WGPU_BACKEND="vulkan")
    env.pop("DISPLAY", None)
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [
            exe,
            "--headless",
            str(rrd),
            "--port",
            str(port),
            "--bind",
            "127.0.0.1",
            "--hide-welcome-screen",
            "--renderer",
            "vulkan",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    try:
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        client = viewer.connect_client(url, proc, 60.0, poll_s=0.05)
        if client is None:
            raise TimeoutError(f"the headless viewer did not answer at {url} in 60 s")
        while True:
            st = client.get_state()
            if [r for r in st.recordings if r.store_id.startswith("Recording:")] and not st.loading:
                break
            if time.perf_counter() - t0 > 300:
                raise TimeoutError("viewer did not load the recording in 300 s")
            time.sleep(0.05)
        loaded = time.perf_counter() - t0
        client.take_screenshot()
        frame = time.perf_counter() - t0
    finally:
        viewer.stop_process(proc)
    return {"viewer_loaded_s": loaded, "viewer_first_frame_s": frame}


def _pandas(files: list[Path], keep: bool) -> tuple[float, float]:
    """Wall and CPU seconds of ``pandas.read_csv`` over ``files``, each DataFrame dropped or all kept."""
    t0, c0 = time.perf_counter(), time.process_time()
    frames = []
    for f in files:
        df = pd.read_csv(f, sep=" ", header=None, engine="c")
        if keep:
            frames.append(df)
        del df
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    del frames
    return wall, cpu


def _convert(base: Path, out: Path) -> dict:
    """One conversion in a child process (its own peak memory); ``out`` is removed first, so that no
    run pays for deleting the previous 1 GB file."""
    out.unlink(missing_ok=True)
    res = subprocess.run([sys.executable, "-c", CHILD, str(base), str(out)], capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(res.stderr)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--dir", type=Path, default=None, help="work directory; a set already there is reused")
    ap.add_argument("--runs", type=int, default=3, help="interleaved runs of pandas and the conversion")
    ap.add_argument("--no-viewer", action="store_true", help="skip the viewer open time")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=a.dir) as tmp:
        d = a.dir if a.dir is not None else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        base = d / "bench"
        files = sorted(f for f in d.glob("bench.*") if f.suffix not in (".mcap", ".rrd", ".log"))
        if not files:
            t0 = time.perf_counter()
            files = write_datalogger(make_trial(a.minutes), base)
            print(f"wrote {len(files)} DataLogger files in {time.perf_counter() - t0:.1f} s")
        print(f"{len(files)} DataLogger files, {sum(f.stat().st_size for f in files) / 1e6:.0f} MB ({base})")
        out = Path(tmp) / "bench.rrd"
        runs = []
        for _ in range(max(1, a.runs)):  # interleaved: the load of the shared box changes between runs
            drop, keep = _pandas(files, keep=False), _pandas(files, keep=True)
            r = _convert(base, out)
            runs.append((drop, keep, r))
        best = min(runs, key=lambda x: x[2]["read_s"] + x[2]["stream_s"])[2]
        pd_drop = min(x[0][0] for x in runs)
        pd_keep = min(x[1][0] for x in runs)
        totals = [x[2]["read_s"] + x[2]["stream_s"] for x in runs]
        total = min(totals)
        r = dict(best)
        r.update(
            minutes=a.minutes,
            pandas_drop_s=pd_drop,
            pandas_keep_s=pd_keep,
            pandas_drop_cpu_s=min(x[0][1] for x in runs),
            pandas_keep_cpu_s=min(x[1][1] for x in runs),
            total_s=total,
            ratio_vs_pandas_keep=total / pd_keep,
            ratio_vs_pandas_drop=total / pd_drop,
            median_ratio_keep=float(np.median([t / x[1][0] for t, x in zip(totals, runs, strict=True)])),
            median_ratio_drop=float(np.median([t / x[0][0] for t, x in zip(totals, runs, strict=True)])),
            runs_s_read_stream_pandas_drop_keep=[
                [round(x[2]["read_s"], 2), round(x[2]["stream_s"], 2), round(x[0][0], 2), round(x[1][0], 2)]
                for x in runs
            ],
            peak_mb=max(x[2]["peak_mb"] for x in runs),
            rrd_mb=out.stat().st_size / 1e6,
        )
        if not a.no_viewer:
            r.update(viewer_open_s(out))
        print(f"pandas.read_csv (C engine), all files, DataFrames kept (fair):    {pd_keep:7.2f} s")
        print(f"pandas.read_csv (C engine), all files, each DataFrame dropped:   {pd_drop:7.2f} s")
        print(f"impactlog read (parsers):              {r['read_s']:7.2f} s")
        print(f"impactlog stream -> .rrd:              {r['stream_s']:7.2f} s  ({r['rows']} samples)")
        print(
            f"read + stream: {total:.2f} s = {r['ratio_vs_pandas_keep']:.2f} x pandas keeping its DataFrames "
            f"(fair; median of runs {r['median_ratio_keep']:.2f}), {r['ratio_vs_pandas_drop']:.2f} x pandas dropping "
            f"them (median {r['median_ratio_drop']:.2f}); target <= 3"
        )
        cpu = r["read_cpu_s"] + r["stream_cpu_s"]
        print(
            f"CPU seconds (all threads; steadier than wall time on a shared box): pandas kept "
            f"{r['pandas_keep_cpu_s']:.2f} / dropped {r['pandas_drop_cpu_s']:.2f}, read {r['read_cpu_s']:.2f}, "
            f"stream {r['stream_cpu_s']:.2f}, ratio {cpu / r['pandas_keep_cpu_s']:.2f} (kept)"
        )
        print(
            f"of the stream's CPU, Rerun's file_writer thread (encoding, LZ4, write; one thread): "
            f"{r['rerun_writer_cpu_s']:.2f} s (sampled every 50 ms)"
        )
        print(f"peak memory of the converting process: {r['peak_mb']:.0f} MB (target <= 4096)")
        print(f".rrd size: {r['rrd_mb']:.0f} MB")
        if "viewer_loaded_s" in r:
            print(
                f"headless viewer: recording loaded after {r['viewer_loaded_s']:.1f} s, "
                f"first frame after {r['viewer_first_frame_s']:.1f} s"
            )
        print(json.dumps(r))


if __name__ == "__main__":
    main()
