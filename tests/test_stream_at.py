"""``view --at EVENT[:N]|SECONDS``: the time selection in the written blueprint and a live viewer's cursor."""

from __future__ import annotations

import glob
import os
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from impactlog import blueprints, names, viewer
from impactlog import entities as E
from impactlog.cli import main
from impactlog.errors import ViewerError
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial

DT_NS = 5_000_000  # 200 Hz
N = 200  # 0.995 s
PLAYING, SELECTION = 2, 2  # rerun.blueprint.components.PlayState.Playing, LoopMode.Selection


def _trial(tmp: Path, name: str, *, events: bool = True) -> Path:
    """Half-sitting, feet loaded; a 300 N, 40 ms half-sine push on the right hand at 0.5 s; events if asked."""
    robot = load_robot()
    t_ns = np.arange(N, dtype=np.int64) * DT_NS
    t = t_ns / 1e9
    q = np.tile(robot.half_sitting(), (N, 1))
    sigs = {names.Q: Signal.canonical(names.Q, t_ns, q, robot.joint_names)}
    pulse = np.where((t >= 0.5) & (t <= 0.54), 300.0 * np.sin(np.pi * (t - 0.5) / 0.04), 0.0)
    for s in names.FORCE_SENSORS:
        w = np.zeros((N, 6))
        w[:, 2] = 290.0 if s in names.FOOT_SENSORS else 0.0
        if s == "rhsensor":
            w[:, 0] = -pulse  # against the (resting) tool: a collision, not the arm stopping it
        sigs[names.wrench(s)] = Signal.canonical(names.wrench(s), t_ns, w, names.WRENCH_COLUMNS, frame=s)
    if events:
        sigs[names.EVENTS] = Signal.canonical(
            names.EVENTS,
            np.array([100, 300, 700], dtype=np.int64) * 1_000_000,
            np.array([[0.0, 0.5, 1.0], [1.0, 0.0, 300.0], [1.0, 0.0, 280.0]]),
            names.EVENT_COLUMNS,
            attrs={"codes": ["blow", "impact"]},
        )
    return Trial(sigs, role="measured", robot="tetsu").save(tmp / name)


def _time_panel(path: Path) -> dict:
    """The time panel components of the blueprint in a .rrd/.rbl (temporal and static chunks merged)."""
    reader = RrdReader(path)
    out: dict = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        rb = chunk.to_record_batch()
        for c in rb.schema.names:
            if c.startswith("TimePanelBlueprint:"):
                v = rb.column(c).to_pylist()[-1]
                out[c.split(":", 1)[1]] = v[0] if isinstance(v, list) and v else v
    return out


def test_at_event_selects_a_window_around_it_and_plays_it(tmp_path, capsys):
    """``--at impact:2`` -> selection 0.45..0.995 s (0.25 s before, 0.35 s after, clipped), looped at the speed."""
    out = tmp_path / "x.rrd"
    assert main(["view", str(_trial(tmp_path, "x")), "--save", str(out), "--at", "impact:2", "--speed", "0.125"]) == 0
    assert "--at impact:2: impact 2 of 2 at 0.700 s (events signal); selection 0.450-0.995 s" in capsys.readouterr().out
    tp = _time_panel(out)
    assert tp["time_selection"] == {"min": 450_000_000, "max": 995_000_000}
    assert tp["play_state"] == PLAYING and tp["loop_mode"] == SELECTION
    assert tp["playback_speed"] == pytest.approx(0.125) and tp["timeline"] == E.TIMELINE
    assert any(c.entity_path.startswith("/measured/kin/") for c in RrdReader(out).stream())


def test_at_seconds_and_default_n(tmp_path, capsys):
    """``--at 0.2`` selects 0.0 (clipped)..0.55 s; ``--at blow`` is the first blow, its 0.5 s duration included."""
    src = _trial(tmp_path, "x")
    out = tmp_path / "s.rrd"
    assert main(["view", str(src), "--save", str(out), "--at", "0.2"]) == 0
    assert _time_panel(out)["time_selection"] == {"min": 0, "max": 550_000_000}
    assert main(["view", str(src), "--save", str(out), "--at", "blow"]) == 0
    assert _time_panel(out)["time_selection"] == {"min": 0, "max": 950_000_000}
    assert "blow 1 of 1 at 0.100 s" in capsys.readouterr().out


def test_without_at_the_layout_stays_paused_with_no_selection(tmp_path):
    """No ``--at``: paused, no time selection (the layouts as before)."""
    out = tmp_path / "p.rrd"
    assert main(["view", str(_trial(tmp_path, "p")), "--save", str(out)]) == 0
    tp = _time_panel(out)
    assert "time_selection" not in tp and tp["play_state"] == 1


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "impact:3",
            "--at impact:3: only 2 'impact' event(s), not 3 in the trial (events signal); "
            "its events: blow (1), impact (2)",
        ),
        ("nail", "--at nail: no 'nail' event in the trial (events signal); its events: blow (1), impact (2)"),
        ("2.5", "--at 2.5: 2.500 s is outside the trial, which runs from 0.000 to 0.995 s"),
        (
            "impact:x",
            "--at: expected EVENT[:N] (e.g. impact:2, the 2nd impact) or SECONDS (e.g. 0.655), found 'impact:x'",
        ),
    ],
)
def test_at_errors_name_what_the_trial_has(tmp_path, capsys, spec, message):
    """A bad ``--at`` fails before anything is written, saying what was expected and what the trial has."""
    out = tmp_path / "e.rrd"
    assert main(["view", str(_trial(tmp_path, "e")), "--save", str(out), "--at", spec]) == 1
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_at_without_events_runs_the_impact_detection(tmp_path, capsys):
    """No events signal: the analysis finds the 300 N push; ``--at impact`` is its peak (0.52 s, within 2 samples)."""
    out = tmp_path / "d.rrd"
    assert main(["view", str(_trial(tmp_path, "d", events=False)), "--save", str(out), "--at", "impact"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "--at impact" in x)
    assert "impact 1 of 1" in line and "(impact analysis on rhsensor)" in line
    sel = _time_panel(out)["time_selection"]
    t_at = sel["min"] + int(0.25e9)
    assert abs(t_at - 520_000_000) <= 2 * DT_NS


def test_layout_selection_must_be_a_range():
    """A reversed selection is refused with both ends in the message."""
    with pytest.raises(ViewerError, match=r"time selection must end after it starts, found 2 \.\. 1 s"):
        blueprints.get("impact", selection_s=(2.0, 1.0))


def test_demo_opens_at_the_first_impact_in_slow_motion(tmp_path, capsys):
    """Plain ``demo``: the sample's first impact (its own events: start and duration) selected from 0.25 s
    before it to 0.35 s after its end, at 1/8 speed."""
    ev = Trial.load(Path(__file__).parents[1] / "sample_logs" / "nailing_trial")[names.EVENTS]
    first = int(np.flatnonzero(ev.column("code") == list(ev.attrs["codes"]).index("impact"))[0])
    t0, dur = int(ev.t_ns[first]), float(ev.column("duration_s")[first])
    out = tmp_path / "demo.rrd"
    assert main(["demo", "--save", str(out)]) == 0
    assert f"--at impact: impact 1 of 3 at {t0 / 1e9:.3f} s" in capsys.readouterr().out
    tp = _time_panel(out)
    sel = tp["time_selection"]
    assert sel["min"] == t0 - 250_000_000
    assert abs(sel["max"] - (t0 + round(dur * 1e9) + 350_000_000)) <= 1_000  # the event's duration, to the us
    assert tp["playback_speed"] == pytest.approx(0.125) and tp["play_state"] == PLAYING


def test_demo_at_none_opens_at_the_start(tmp_path, capsys):
    """``demo --at none --speed 1``: no selection, paused, real time."""
    out = tmp_path / "demo.rrd"
    assert main(["demo", "--save", str(out), "--at", "none", "--speed", "1"]) == 0
    assert "--at" not in capsys.readouterr().out
    tp = _time_panel(out)
    assert "time_selection" not in tp and tp["play_state"] == 1 and tp["playback_speed"] == pytest.approx(1.0)


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def headless_viewer():
    """A headless Rerun 0.41 viewer on a free port (software Vulkan); stopped by its pid."""
    if not (glob.glob("/usr/share/vulkan/icd.d/*.json") or glob.glob("/etc/vulkan/icd.d/*.json")):
        pytest.skip("no Vulkan driver for a headless viewer")
    import rerun_cli

    port = _free_port()
    tmp = tempfile.mkdtemp(prefix="impactlog-viewer-")
    env = dict(os.environ, XDG_CONFIG_HOME=tmp, XDG_DATA_HOME=tmp, WGPU_BACKEND="vulkan")
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    binary = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
    proc = subprocess.Popen(
        [binary, "--headless", "--port", str(port), "--bind", "127.0.0.1", "--hide-welcome-screen"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    try:
        client = viewer.connect_client(url, proc, 30.0)
        if client is None:
            pytest.skip("the headless viewer did not start")
        yield url, client
    finally:
        viewer.stop_process(proc)


def test_at_moves_a_connected_viewers_cursor_to_the_event(tmp_path, capsys, headless_viewer):
    """``view --connect --at impact:2``: the live viewer's cursor is at 0.700 s on 'time', paused."""
    url, client = headless_viewer
    assert main(["view", str(_trial(tmp_path, "live")), "--connect", "--url", url, "--at", "impact:2"]) == 0
    assert "time cursor at 0.700 s, paused" in capsys.readouterr().out
    rec = next(r for r in client.get_state().recordings if "live" in str(r.store_id))
    time.sleep(0.5)  # paused: the cursor stays
    rec = next(r for r in client.get_state().recordings if r.store_id == rec.store_id)
    assert rec.current_timeline == E.TIMELINE and rec.current_time == 700_000_000


def test_convert_to_rrd_at_an_event(tmp_path):
    """``convert TRIAL -o OUT.rrd --at impact`` embeds the selection around the first impact (0.30 s)."""
    out = tmp_path / "c.rrd"
    assert main(["convert", str(_trial(tmp_path, "c")), "-o", str(out), "--at", "impact"]) == 0
    assert _time_panel(out)["time_selection"] == {"min": 50_000_000, "max": 650_000_000}
