"""MCAP -> .rrd: ``impactlog convert BAG -o x.rrd`` against ``rerun mcap convert BAG -o y.rrd`` (issue 22).

    .venv/bin/python benchmarks/bench_mcap_rrd.py [--minutes 10] [--repeat 2] [--dir DIR]

Writes the parsers benchmark's bag (``bench_parsers.make_trial``: JointState q/dq/tau of 30 joints and 4
WrenchStamped at 1 kHz, about 3 M messages for 10 min) into a temporary directory, then runs both
commands in cold processes, alternated: wall time, the child's CPU time and peak RSS from ``wait4``, the
load average before and after, and the size of each ``.rrd``. The two do not write the same thing:
``rerun mcap convert`` stores the messages as Rerun reads them (each field as a column, no robot); ours
holds the robot (meshes, 200 Hz transforms), the wrench arrows, the floor and every signal's plot.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_analyze import _run  # noqa: E402
from bench_parsers import make_trial  # noqa: E402

from impactlog import names  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--dir", type=Path, default=None)
    a = ap.parse_args()
    from impactlog.parsers.ros2_mcap import write_mcap

    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if rerun is None:
        sys.exit("no `rerun` executable (rerun-sdk) next to this Python")
    with tempfile.TemporaryDirectory(dir=a.dir, prefix="impactlog-mcap-") as tmp:
        bag = Path(tmp) / "bench.mcap"
        t0 = time.perf_counter()
        full = make_trial(a.minutes)
        keep = [names.Q, names.DQ, names.TAU, *(names.wrench(s) for s in names.FORCE_SENSORS)]
        write_mcap(full.with_signals(full[k] for k in keep), bag)
        del full
        print(
            json.dumps(
                {
                    "minutes": a.minutes,
                    "mcap_mb": round(bag.stat().st_size / 1e6),
                    "written_s": round(time.perf_counter() - t0, 1),
                }
            ),
            flush=True,
        )
        cmds = {
            "impactlog": [sys.executable, "-m", "impactlog", "convert", str(bag), "-o", str(Path(tmp) / "ours.rrd")],
            "rerun": [rerun, "mcap", "convert", str(bag), "-o", str(Path(tmp) / "rerun.rrd")],
        }
        for k in range(a.repeat):
            for name, cmd in cmds.items():
                out = Path(cmd[-1])
                out.unlink(missing_ok=True)
                r = _run(cmd)
                r["rrd_mb"] = round(out.stat().st_size / 1e6)
                print(json.dumps({"minutes": a.minutes, "run": k, "tool": name, **r}), flush=True)


if __name__ == "__main__":
    main()
