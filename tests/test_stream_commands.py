"""``impactlog view``, ``demo`` and ``convert ... .rrd``: what the written recordings hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from impactlog import entities as E
from impactlog import names
from impactlog.cli import main
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial

DT_NS = 5_000_000  # 200 Hz


def _trial(tmp: Path, name: str, n: int = 80, role: str = "measured") -> Path:
    robot = load_robot()
    t_ns = np.arange(n, dtype=np.int64) * DT_NS
    q = np.tile(robot.half_sitting(), (n, 1))
    q[:, robot.joint_names.index("RARM_JOINT0")] -= np.linspace(0.0, 1.0, n)
    sigs = {"q": Signal.canonical("q", t_ns, q, robot.joint_names)}
    if role == "measured":
        for s in names.FORCE_SENSORS:
            w = np.tile([1.0, 2.0, 290.0 if s in names.FOOT_SENSORS else 5.0, 0.5, 0.4, 0.3], (n, 1))
            sigs[names.wrench(s)] = Signal.canonical(names.wrench(s), t_ns, w, names.WRENCH_COLUMNS, frame=s)
    return Trial(sigs, role=role, robot="tetsu").save(tmp / name)


def _entities(path: Path, recording: int = 0) -> set[str]:
    reader = RrdReader(path)
    return {c.entity_path for c in reader.stream(store=reader.recordings()[recording])}


def _views(path: Path) -> tuple[set[str], float]:
    reader = RrdReader(path)
    names_, speed = set(), None
    for c in reader.stream(store=reader.blueprints()[0]):
        rb = c.to_record_batch()
        if "ViewBlueprint:display_name" in rb.schema.names:
            names_.add(rb.column("ViewBlueprint:display_name").to_pylist()[-1][0])
        if "TimePanelBlueprint:playback_speed" in rb.schema.names:
            speed = rb.column("TimePanelBlueprint:playback_speed").to_pylist()[-1][0]
    return names_, speed


def test_view_save_writes_the_recording_with_its_layout(tmp_path, capsys):
    """``view TRIAL --save`` writes the robot, the arrows and the chosen layout at the chosen speed."""
    src = _trial(tmp_path, "run42")
    out = tmp_path / "run42.rrd"
    assert main(["view", str(src), "--save", str(out), "--blueprint", "stability", "--speed", "0.5"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    ents = _entities(out)
    assert E.force_arrow("rhsensor") in ents and E.ZMP_FT in ents and E.SUPPORT_POLYGON in ents
    assert any(p.startswith("/measured/kin/WAIST_LINK/") for p in ents)
    assert RrdReader(out).recordings()[0].recording_id == "run42"
    views, speed = _views(out)
    assert "floor (top-down)" in views and speed == pytest.approx(0.5)


def test_view_with_a_design_draws_the_ghost(tmp_path):
    """``view LOG --design TRIAL`` adds the designed copy."""
    out = tmp_path / "x.rrd"
    src, des = _trial(tmp_path, "m"), _trial(tmp_path, "d", n=60, role="designed")
    assert main(["view", str(src), "--design", str(des), "--save", str(out), "--design-offset", "0.1"]) == 0
    assert any(p.startswith("/designed/kin/") for p in _entities(out))


def test_view_without_display_writes_a_file_and_says_so(tmp_path, capsys, monkeypatch):
    """With no display and no Rerun flag, view writes <input>.rrd in the working directory, in one line."""
    src = _trial(tmp_path, "walk")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    assert main(["view", str(src)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert "no display (DISPLAY/WAYLAND_DISPLAY unset): wrote walk.rrd instead" in line
    assert (tmp_path / "walk.rrd").stat().st_size > 10_000


def test_view_refuses_several_inputs_into_one_file(tmp_path, capsys):
    """--save takes one input; the message points at convert."""
    a, b = _trial(tmp_path, "a"), _trial(tmp_path, "b")
    assert main(["view", str(a), str(b), "--save", str(tmp_path / "x.rrd")]) == 1
    assert "--save/--serve/--stdout take one INPUT, found 2; use `impactlog convert INPUT... -o OUT.rrd`" in (
        capsys.readouterr().err
    )


def test_view_save_blueprint_only(tmp_path):
    """``view --blueprint compare --save-blueprint F.rbl`` writes the layout without any input."""
    rbl = tmp_path / "compare.rbl"
    assert main(["view", "--blueprint", "compare", "--save-blueprint", str(rbl)]) == 0
    assert "designed (ghost) over measured" in _views(rbl)[0]


def test_convert_each_merged_and_per_input(tmp_path):
    """``convert A B --each -o all.rrd`` merges two recordings; ``-o DIR`` writes one file each."""
    a, b = _trial(tmp_path, "blow1"), _trial(tmp_path, "blow2")
    merged = tmp_path / "all.rrd"
    assert main(["convert", str(a), str(b), "--each", "-o", str(merged)]) == 0
    assert sorted(r.recording_id for r in RrdReader(merged).recordings()) == ["blow1", "blow2"]
    assert E.force_arrow("lfsensor") in _entities(merged, 1)
    outdir = tmp_path / "rrds"
    assert main(["convert", str(a), str(b), "--each", "-o", str(outdir), "--jobs", "2"]) == 0
    assert sorted(p.name for p in outdir.iterdir()) == ["blow1.rrd", "blow2.rrd"]


def test_convert_single_rrd_with_layout(tmp_path):
    """``convert TRIAL -o OUT.rrd --blueprint compare --speed 0.125`` embeds that layout."""
    out = tmp_path / "one.rrd"
    assert (
        main(["convert", str(_trial(tmp_path, "one")), "-o", str(out), "--blueprint", "compare", "--speed", "0.125"])
        == 0
    )
    views, speed = _views(out)
    assert "tracking error [rad]: rarm" in views and speed == pytest.approx(0.125)


def test_demo_save(tmp_path, capsys):
    """``demo --save`` writes a simulated blow with its design as the ghost, force arrows and impact events."""
    out = tmp_path / "demo.rrd"
    assert main(["demo", "--save", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    ents = _entities(out)
    assert {E.force_arrow("rhsensor"), E.torque_arrows("rfsensor"), f"{E.EVENT_STATE}/impact", E.ZMP_FT} <= ents
    assert any(p.startswith("/designed/kin/") for p in ents) and any(p.startswith("/measured/kin/") for p in ents)
    assert "force model" in _views(out)[0]


def test_view_of_a_log_without_events_draws_the_detected_impacts(tmp_path, capsys):
    """A DataLogger log has no events: view detects the impacts and draws their lanes and markers."""
    log = Path(__file__).resolve().parents[1] / "sample_logs" / "nailing_datalogger" / "nailing"
    out = tmp_path / "v.rrd"
    assert main(["view", str(log), "--save", str(out)]) == 0
    assert "events: 3 impact(s) and their phases detected on rhsensor" in capsys.readouterr().out
    ents = _entities(out)
    assert any(e.startswith(E.EVENT_STATE + "/impact") for e in ents), sorted(e for e in ents if "event" in e)
    assert E.EVENT_MARKERS in ents


def _root_rows(path: Path) -> int:
    """Temporal transform rows of the measured robot's floating base."""
    return sum(
        c.num_rows
        for c in RrdReader(path).stream()
        if c.entity_path == f"{E.kinematic_root(E.MEASURED)}/WAIST_LINK" and not c.is_static
    )


@pytest.mark.parametrize(("rate", "rows"), [(None, 80), ("50", 20), ("0", 80)])
def test_scene_rate_flag_thins_the_scene_not_the_plots(tmp_path, rate, rows):
    """``--scene-rate 50`` on a 200 Hz log sends every 4th pose; the wrench plots keep all 80 samples."""
    src = _trial(tmp_path, "run")
    out = tmp_path / "run.rrd"
    argv = ["convert", str(src), "-o", str(out)] + (["--scene-rate", rate] if rate is not None else [])
    assert main(argv) == 0
    assert _root_rows(out) == rows
    plot = E.wrench_component_plot("rfsensor", "force")
    assert sum(c.num_rows for c in RrdReader(out).stream() if c.entity_path == plot and not c.is_static) == 80


def test_scene_rate_must_not_be_negative(tmp_path, capsys):
    """A negative ``--scene-rate`` is refused with the accepted range."""
    src = _trial(tmp_path, "run")
    assert main(["convert", str(src), "-o", str(tmp_path / "r.rrd"), "--scene-rate", "-5"]) != 0
    assert "--scene-rate must be a rate in Hz >= 0 (0 = every sample), found -5.0" in capsys.readouterr().err
