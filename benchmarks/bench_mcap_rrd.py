"""MCAP -> .rrd: ``impactlog convert BAG -o x.rrd`` against ``rerun mcap convert BAG -o y.rrd`` (issue 22).

    .venv/bin/python benchmarks/bench_mcap_rrd.py [--minutes 2.5 10] [--repeat 2] [--dir DIR] [--trial]

For each length, writes the parsers benchmark's bag (``bench_parsers.make_trial``: JointState q/dq/tau of
30 joints and 4 WrenchStamped at 1 kHz, about 3 M messages for 10 min) into a temporary directory, then
runs, in cold processes, alternated: ours in windows (the default for a bag from 64 MB), ours read whole
(``--window 0``, the baseline) and ``rerun mcap convert``; with ``--trial`` also ``convert BAG -o DIR``
in windows and whole. Per run: wall time, the child's CPU time and peak RSS from ``wait4``, the load
average before and after, and the size of each output. The two tools do not write the same thing:
``rerun mcap convert`` stores the messages as Rerun reads them (each field as a column, no robot); ours
holds the robot (meshes, 200 Hz transforms), the wrench arrows, the floor and every signal's plot.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_analyze import _run  # noqa: E402
from bench_parsers import make_trial  # noqa: E402

from impactlog import names  # noqa: E402


def _write(minutes: float, bag: Path) -> None:
    """The benchmark's bag (run in a child process: see ``_bench``)."""
    from impactlog.parsers.ros2_mcap import write_mcap

    full = make_trial(minutes)
    keep = [names.Q, names.DQ, names.TAU, *(names.wrench(s) for s in names.FORCE_SENSORS)]
    write_mcap(full.with_signals(full[k] for k in keep), bag)


def main() -> None:
    if sys.argv[1:2] == ["--write"]:
        _write(float(sys.argv[2]), Path(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[10.0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--trial", action="store_true", help="also convert BAG -o DIR (a trial directory)")
    a = ap.parse_args()
    for minutes in a.minutes:
        _bench(minutes, a.repeat, a.dir, a.trial)


def _size_mb(p: Path) -> float:
    if p.is_dir():
        return round(sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) / 1e6)
    return round(p.stat().st_size / 1e6)


def _bench(minutes: float, repeat: int, where: Path | None, trial: bool) -> None:
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if rerun is None:
        sys.exit("no `rerun` executable (rerun-sdk) next to this Python")
    with tempfile.TemporaryDirectory(dir=where, prefix="impactlog-mcap-") as tmp:
        bag = Path(tmp) / "bench.mcap"
        t0 = time.perf_counter()
        # in a child process: a process's peak RSS passes to the commands it starts (Linux keeps the
        # high-water mark of the memory an exec replaces), so this one must never hold the bag's data
        subprocess.run([sys.executable, __file__, "--write", str(minutes), str(bag)], check=True)
        print(
            json.dumps(
                {
                    "minutes": minutes,
                    "mcap_mb": round(bag.stat().st_size / 1e6),
                    "written_s": round(time.perf_counter() - t0, 1),
                    # the floor under every peak below (see above)
                    "bench_peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
                }
            ),
            flush=True,
        )
        ours = [sys.executable, "-m", "impactlog", "convert", str(bag), "-o"]
        cmds = {
            "impactlog": [*ours, str(Path(tmp) / "ours.rrd")],
            "impactlog-whole": [*ours, str(Path(tmp) / "whole.rrd"), "--window", "0"],
            "rerun": [rerun, "mcap", "convert", str(bag), "-o", str(Path(tmp) / "rerun.rrd")],
        }
        if trial:
            cmds["impactlog-trial"] = [*ours, str(Path(tmp) / "trial")]
            cmds["impactlog-trial-whole"] = [*ours, str(Path(tmp) / "trial-whole"), "--window", "0"]
        for k in range(repeat):
            for name, cmd in cmds.items():
                out = Path(cmd[cmd.index("-o") + 1])
                if out.is_dir():
                    shutil.rmtree(out)
                out.unlink(missing_ok=True)
                r = _run(cmd)
                r["out_mb"] = _size_mb(out)
                print(json.dumps({"minutes": minutes, "run": k, "tool": name, **r}), flush=True)


if __name__ == "__main__":
    main()
