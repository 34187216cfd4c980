"""Re-render the viewer screenshots of the docs from the bundled samples: every layout at an impact.

Run from the repository root: ``.venv/bin/python scripts/make_screenshots.py [--out docs] [--only impact]``.

Each layout is written to an ``.rrd`` by ``impactlog.stream.convert_to_rrd`` (the same recording
``impactlog view`` sends), opened in Rerun's own viewer without a display (``rerun --headless``; on a
machine without a GPU it needs Mesa's software Vulkan driver: ``apt-get install mesa-vulkan-drivers
libvulkan1``), the time cursor put on the impact through ``rerun.experimental.ViewerClient``, and the
window captured once three consecutive frames are identical (every chunk loaded). The same approach as
a standalone ``rrd_screenshot.sh``; nothing here is needed by the tests.

=========== ====================================================== =========================
file        recording                                              time
=========== ====================================================== =========================
impact      ``sample_logs/nailing_trial`` (simulated, 3 blows)     impact 1
stability   the same                                               impact 1
compare     ``sample_logs/nailing_datalogger`` with the design     impact 2
            ``sample_logs/nailing_design`` repeated at each blow
design      ``examples/nailing.toml`` designed, alone               its impact
=========== ====================================================== =========================

Look at the PNGs after running it: a screenshot is a review, not a checksum.

``--review DIR`` renders every layout at four instants instead, as a reviewer checks a change to a
layout or the streamer: the start (0 s), just before the impact (20 ms), at it and 50 ms after, into
``DIR/<layout>_{start,before,at,after}.png`` (16 pictures; the docs' PNGs are not touched).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIZE = (1600, 1000)
SCENE_HZ = 200.0
"""The samples' 3-D scene rate: the cursor goes to the first scene sample at or after the impact (the
viewer shows the latest sample before the cursor: at the detected instant itself, the pose just before)."""


REVIEW_INSTANTS = {"start": -1e9, "before": -0.02, "at": 0.0, "after": 0.05}
"""``--review``: the instants [s] from the impact (``start``: the recording's 0)."""


def _recordings(tmp: Path) -> dict[str, tuple[Path, float]]:
    """layout -> (.rrd written, time of the cursor [s])."""
    from impactlog import parsers
    from impactlog.analysis import resolve_at, with_detected_events
    from impactlog.design import load_design
    from impactlog.simulate import self_collision_pairs
    from impactlog.stream import RrdOptions, convert_to_rrd

    sim = parsers.read(str(ROOT / "sample_logs/nailing_trial"))
    log, _ = with_detected_events(parsers.read(str(ROOT / "sample_logs/nailing_datalogger/nailing")))
    design = load_design(str(ROOT / "examples/nailing.toml"), collision_pairs=self_collision_pairs)
    out: dict[str, tuple[Path, float]] = {}
    at1 = resolve_at(sim, "impact:1")
    for name in ("impact", "stability"):
        out[name] = (convert_to_rrd([sim], tmp / f"{name}.rrd", RrdOptions(blueprint=name, at="impact:1")), at1.t_s)
    at2 = resolve_at(log, "impact:2")
    opt = RrdOptions(blueprint="compare", at="impact:2", design=str(ROOT / "sample_logs/nailing_design"))
    out["compare"] = (convert_to_rrd([log], tmp / "compare.rrd", opt), at2.t_s)
    t_imp = float(design.meta.get("impact_time_s", 0.0))
    opt = RrdOptions(blueprint="design", at="impact")  # as the designer's preview opens (stream.design_preview)
    out["design"] = (convert_to_rrd([design], tmp / "design.rrd", opt), t_imp)
    return out


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = int(s.getsockname()[1])
    s.close()
    return port


def render(rrd: Path, png: Path, t_s: float, *, timeout_s: float = 180.0) -> None:
    """Open ``rrd`` in a headless Rerun viewer, put the cursor at ``t_s`` [s] (paused) and save the window."""
    import rerun_cli

    from impactlog import viewer

    exe = Path(rerun_cli.__file__).parent / "rerun"
    port = _free_port()
    with tempfile.TemporaryDirectory(prefix="impactlog-shot-") as home:
        env = dict(os.environ, XDG_CONFIG_HOME=f"{home}/c", XDG_DATA_HOME=f"{home}/d", XDG_RUNTIME_DIR=home)
        env.pop("DISPLAY", None)
        env.pop("WAYLAND_DISPLAY", None)
        env["RUST_LOG"] = "warn"
        args = [str(exe), "--headless", str(rrd), "--window-size", f"{SIZE[0]}x{SIZE[1]}", "--port", str(port)]
        args += ["--bind", "127.0.0.1", "--hide-welcome-screen", "--renderer", "vulkan"]
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + timeout_s
            client = viewer.connect_client(f"rerun+http://127.0.0.1:{port}/proxy", proc, timeout_s)
            if client is None:
                raise SystemExit(f"make_screenshots: the viewer did not start for {rrd}")
            while True:
                state = client.get_state()
                recs = [r for r in state.recordings if str(r.store_id).startswith("Recording:")]
                if recs and not state.loading:
                    break
                if time.monotonic() > deadline:
                    raise SystemExit(f"make_screenshots: {rrd} did not load in {timeout_s:.0f} s")
                time.sleep(0.1)
            client.set_time(
                "time", duration=np.timedelta64(round(t_s * 1e9), "ns"), play_state="paused", recording=recs[0].store_id
            )
            time.sleep(2.0)
            last, same = b"", 0
            while same < 2 and time.monotonic() < deadline:
                shot = client.take_screenshot(None)
                same = same + 1 if hashlib.sha1(shot).digest() == last else 0
                last = hashlib.sha1(shot).digest()
                time.sleep(0.3)
            png.write_bytes(shot)
        finally:
            viewer.stop_process(proc)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(ROOT / "docs"), help="directory of the PNGs (default docs/)")
    p.add_argument("--only", action="append", default=None, help="render only this layout (repeatable)")
    p.add_argument("--review", metavar="DIR", default=None, help="render each layout at 4 instants into DIR")
    args = p.parse_args(argv)
    out = Path(args.review or args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="impactlog-shots-") as tmp:
        for name, (rrd, t_s) in _recordings(Path(tmp)).items():
            if args.only and name not in args.only:
                continue
            t_s = float(np.ceil(t_s * SCENE_HZ - 1e-6) / SCENE_HZ)  # the first 3-D scene sample of the impact
            shots = {f"screenshot_{name}": t_s}
            if args.review:
                shots = {f"{name}_{k}": max(0.0, t_s + dt) for k, dt in REVIEW_INSTANTS.items()}
            for stem, t in shots.items():
                png = out / f"{stem}.png"
                render(rrd, png, t)
                print(f"wrote {png} ({name} at {t:.3f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
