"""Benchmark of the whole ``impactlog analyze`` command on long DataLogger sets (issue 22, item 4).

    .venv/bin/python benchmarks/bench_analyze.py [--minutes 1 10] [--repeat 2] [--baseline-exe EXE] [--dir DIR]
        [--set BASE] [--no-inner] [--first-run] [--no-bytecode-cache]

For each size it writes the size sweep's 1 kHz HRP-2 set (``bench_sizes.write_set``: 11 files, about
1.7 MB of text per logged second, into a temporary directory) and runs ``impactlog analyze SET`` in
cold processes, alternating this tree and, with ``--baseline-exe``, another tree's ``impactlog``
(e.g. ``/work/main/.venv/bin/impactlog`` before a change): wall time, the child's CPU time (user +
system) and peak RSS from ``wait4``, the load average before and after each run. Then, in this
process, the inner loop alone (``analyze_trial`` of the trial already read, around the impacts and over
the whole log) and the read (``read_source`` of the ports the analysis uses, and of the whole set).
``--set BASE`` analyses an existing set (e.g. one ``bench_sizes.write_set`` wrote before) instead of
writing one per size. The children write and use Python's bytecode cache (``PYTHONDONTWRITEBYTECODE``
removed; ``--no-bytecode-cache`` keeps it), after one untimed run per tree; ``--first-run`` first times
one run per tree with empty impactlog and numba caches (the first run after an install). Prints one
JSON line per run. ``--blows-every S`` (default 10 s: 60 blows in 10 minutes) puts a hammer blow on the
right wrist force every S seconds (``bench_sizes._chunk``), so the analysis computes the tool velocity and
the ZMP around real candidates; ``--blows-every 0`` writes the set without impacts (noise on 300 N: the
detection runs on every sample and nothing else), as on a log whose blows are rare.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sizes import write_set  # noqa: E402


def _load() -> str:
    return " ".join(open("/proc/loadavg").read().split()[:3])


def _env(bytecode: bool, fresh: Path | None = None) -> dict[str, str]:
    """The children's environment: Python's bytecode cache written and used as in an ordinary install
    (``PYTHONDONTWRITEBYTECODE`` removed: with it every run compiles the package's sources again, ~0.2-0.3
    CPU-s) unless ``bytecode`` is False; ``fresh``: empty impactlog and numba caches there (the first run
    after an install: the C loops built, numba's kernels compiled)."""
    env = dict(os.environ)
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    if fresh is not None:
        env["IMPACTLOG_CACHE_DIR"] = str(fresh / "impactlog")
        env["NUMBA_CACHE_DIR"] = str(fresh / "numba")
    return env


def _run(cmd: list[str], env: dict[str, str] | None = None) -> dict:
    """Wall [s], CPU [s] (the child's and its children's: a C build's compiler too) and peak RSS [MB] of
    a cold process, with the load before and after."""
    before = _load()
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read()  # type: ignore[union-attr]
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd[:3])} failed: {err.strip().splitlines()[-1:]}")
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(ru.ru_utime + ru.ru_stime, 2),
        "peak_mb": round(ru.ru_maxrss / 1024),
        "load_before": before,
        "load_after": _load(),
    }


def _inner(base: Path) -> list[dict]:
    """In this process: the read (analysed ports / whole set) and analyze_trial (around impacts / whole log)."""
    from impactlog.analysis import analyze_trial
    from impactlog.analysis.source import read_source
    from impactlog.robot import load_robot

    out = []
    robot = load_robot()
    for only in (True, False):
        t0 = time.perf_counter()
        trial = read_source(base, only_analysed=only)
        out.append({"what": "read", "only_analysed": only, "s": round(time.perf_counter() - t0, 2), "load": _load()})
    for around in (True, False):
        t0 = time.perf_counter()
        rep = analyze_trial(trial, robot=robot, around_impacts=around)
        dt = time.perf_counter() - t0
        out.append(
            {
                "what": "analyze_trial",
                "around_impacts": around,
                "s": round(dt, 2),
                "impacts": len(rep.impacts),
                "load": _load(),
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1.0, 10.0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--baseline-exe", default=None, help="another tree's impactlog executable, run alternately")
    ap.add_argument("--dir", type=Path, default=None, help="work directory (a temporary one inside it)")
    ap.add_argument("--no-inner", action="store_true", help="skip the in-process figures")
    ap.add_argument("--set", type=Path, default=None, help="an existing DataLogger set (its base path) to analyse")
    ap.add_argument("--blows-every", type=float, default=10.0, help="seconds between blows in the set (0: none)")
    ap.add_argument(
        "--no-bytecode-cache",
        action="store_true",
        help="keep PYTHONDONTWRITEBYTECODE if set (sources compiled each run)",
    )
    ap.add_argument(
        "--first-run",
        action="store_true",
        help="first one run per tree with empty caches (the first run after an install)",
    )
    a = ap.parse_args()
    exes = {"this": [sys.executable, "-m", "impactlog"]}
    if a.baseline_exe:
        exes["baseline"] = [a.baseline_exe]
    if a.set is not None:
        _sweep(a, exes, a.set, None)
        return
    for minutes in a.minutes:
        with tempfile.TemporaryDirectory(dir=a.dir, prefix="impactlog-analyze-") as tmp:
            base = Path(tmp) / "bench"
            write_set(base, minutes, blow_every_s=a.blows_every or None)
            _sweep(a, exes, base, minutes)


def _sweep(a: argparse.Namespace, exes: dict[str, list[str]], base: Path, minutes: float | None) -> None:
    """The cold runs of every tree alternated ``a.repeat`` times on the set at ``base``, then the inner loop."""
    files = sorted(base.parent.glob(base.name + ".*"))
    mb = sum(f.stat().st_size for f in files) / 1e6
    print(json.dumps({"set": str(base), "minutes": minutes, "files": len(files), "text_mb": round(mb)}), flush=True)
    env = _env(not a.no_bytecode_cache)
    if a.first_run:
        for name, exe in exes.items():
            with tempfile.TemporaryDirectory(prefix="impactlog-caches-") as fresh:
                r = _run([*exe, "analyze", str(base)], _env(not a.no_bytecode_cache, Path(fresh)))
            print(json.dumps({"minutes": minutes, "run": "first (empty caches)", "tree": name, **r}), flush=True)
    for exe in exes.values():  # untimed: the bytecode cache written, the kernels' caches warm
        _run([*exe, "analyze", str(base)], env)
    for k in range(a.repeat):
        for name, exe in exes.items():
            r = _run([*exe, "analyze", str(base)], env)
            print(json.dumps({"minutes": minutes, "run": k, "tree": name, **r}), flush=True)
    if not a.no_inner:
        for r in _inner(base):
            print(json.dumps({"minutes": minutes, **r}), flush=True)


if __name__ == "__main__":
    main()
