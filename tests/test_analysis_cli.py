"""``impactlog analyze`` on saved synthetic trials: table, JSON, Markdown with PNGs, events written back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_analysis import clock, synthetic_trial, wrist_force, zmp_step  # tests/ is on sys.path (rootdir-less tests)

from impactlog import names
from impactlog.analysis import EVENT_CODES
from impactlog.cli import main
from impactlog.store import Trial


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A saved trial with two blows (80 N, 30 ms and 120 N, 40 ms) and a world ZMP."""
    t = clock(2.0)
    f = wrist_force(t, [(0.6, 0.03, 80.0, (-1, 0, 0)), (1.4, 0.04, 120.0, (-1, 0, 0))], bump=0.0)
    return synthetic_trial(t, f, zmp_step(t, 1.49)).save(tmp_path / "run42")


def test_json_output(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints the report: two impacts with the documented keys and their numbers."""
    assert main(["analyze", str(run_dir), "--json", "--no-robot"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_impacts"] == 2 and d["sensor"] == "rhsensor"
    a, b = d["impacts"]
    assert a["t_contact_s"] == pytest.approx(0.6, abs=0.002) and b["peak_force_n"] == pytest.approx(120, rel=0.04)
    assert b["impulse_ns"] == pytest.approx(2 * 120 * 0.04 / np.pi, rel=0.04)
    assert b["zmp_delay_s"] == pytest.approx(1.49 - 1.42, abs=0.004)
    for key in (
        "t_contact_s",
        "duration_s",
        "peak_force_n",
        "t_to_peak_s",
        "impulse_ns",
        "tool_speed_before_mps",
        "zmp_margin_min_m",
        "zmp_delay_s",
    ):
        assert key in a


def test_table_output_and_several_inputs(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The default table has one row per impact; two inputs give two sections, and JSON a 'reports' list."""
    t = clock(1.0)
    quiet = synthetic_trial(t, wrist_force(t, [], bump=0.0)).save(tmp_path / "quiet")
    assert main(["analyze", str(run_dir), str(quiet), "--no-robot"]) == 0
    out = capsys.readouterr().out
    assert "2 impacts" in out and "quiet: sensor rhsensor" in out and "no impact found" in out
    assert "peak [N]" in out
    assert main(["analyze", str(run_dir), str(quiet), "--no-robot", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [r["n_impacts"] for r in d["reports"]] == [2, 0]


def test_markdown_report_with_plots(run_dir: Path, tmp_path: Path) -> None:
    """--markdown writes the report and its PNGs (force per impact, ZMP, overview) beside it."""
    md = tmp_path / "report" / "run42.md"
    assert main(["analyze", str(run_dir), "--no-robot", "--markdown", str(md)]) == 0
    text = md.read_text()
    pngs = sorted(p.name for p in (md.parent / "run42_plots").glob("*.png"))
    assert pngs == [
        "impact_1_force.png",
        "impact_1_zmp.png",
        "impact_2_force.png",
        "impact_2_zmp.png",
        "overview.png",
        "zmp.png",
    ]
    assert "![impact_2_force](run42_plots/impact_2_force.png)" in text
    assert (md.parent / "run42_plots" / "zmp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_events_written_back(run_dir: Path, tmp_path: Path) -> None:
    """--events-out saves the trial with an 'events' signal holding a contact and an impact row per blow."""
    out = tmp_path / "with_events"
    assert main(["analyze", str(run_dir), "--no-robot", "--events-out", str(out)]) == 0
    tr = Trial.load(out)
    ev = tr[names.EVENTS]
    assert [EVENT_CODES[int(c)] for c in ev.column("code")] == ["contact", "impact"] * 2
    assert names.wrench("rhsensor") in tr and names.ZMP in tr


def test_bad_sensor_is_one_line_error(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown --sensor exits 1 with one line naming the sensors the trial has."""
    assert main(["analyze", str(run_dir), "--no-robot", "--sensor", "lfsensor"]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "impactlog: error: the trial has no wrench of sensor 'lfsensor'; it has wrenches of: rhsensor"


def test_design_given_as_a_task_file(capsys: pytest.CaptureFixture[str]) -> None:
    """--design TASK.toml designs the motion on the fly and compares: the sample's contact within 10 ms of it."""
    root = Path(__file__).parents[1]
    sample, task = root / "sample_logs" / "nailing_trial", root / "examples" / "nailing.toml"
    assert main(["analyze", str(sample), "--design", str(task), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["design"]
    assert d["aligned_by"].startswith("joint velocities least squares")
    assert abs(d["contact_time_offset_s"]) <= 0.01
    assert d["tool_speed_designed_mps"] == pytest.approx(1.32, abs=0.05)  # the task's designed hammer speed
