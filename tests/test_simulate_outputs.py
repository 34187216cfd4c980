"""Outputs of a simulation: the DataLogger set parses back into the same Trial, the CLI runs end to end."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.cli import main
from impactlog.errors import SimulationError
from impactlog.robot import load_robot
from impactlog.simulate import EVENT_CODES, NailScene, SimulationOptions, simple_blow, simulate, summarize
from impactlog.simulate.outputs import DATALOGGER_SIGNALS, datalogger_prefix, load_motion, write_datalogger
from impactlog.store import Signal, Trial


@cache
def _sim() -> Trial:
    robot = load_robot()
    blow = simple_blow(robot, approach_s=0.5, hold_s=0.1, swing_back_s=0.4, end_hold_s=0.1)
    return simulate(
        robot,
        blow.motion,
        scene=NailScene(nail_point=blow.nail_point),
        options=SimulationOptions(settle_s=0.1, tail_s=0.1),
    )


def test_datalogger_parses_back_into_the_same_trial(tmp_path: Path) -> None:
    """Every hrpsys port reads back with the same names, clock and columns, values within %.6f."""
    trial = _sim()
    files = write_datalogger(trial, tmp_path / "run", robot=load_robot())
    assert {f.name for f in files} >= {
        f"run.{datalogger_prefix(load_robot())}_q",
        "run.sh_qOut",
        "run.tetsu(Robot)0_rhsensor",
        "run.tetsu(Robot)0_WAIST",
    }
    back = parsers.read(tmp_path / "run")
    expected = [
        s.name
        for s in trial
        if s.name in DATALOGGER_SIGNALS or s.name.startswith((names.WRENCH_PREFIX, names.IMU_PREFIX))
    ]
    assert sorted(back.signals) == sorted(expected)
    for name in expected:
        a, b = trial[name], back[name]
        assert b.columns == a.columns, name
        assert np.array_equal(b.t_ns, a.t_ns), name
        assert (b.unit, b.frame, b.kind) == (a.unit, a.frame, a.kind), name
        va, vb = a.values, b.values
        if name == names.BASE:  # written as x y z r p y: the quaternion may come back negated
            flip = np.sum(va[:, 3:] * vb[:, 3:], axis=1) < 0
            vb = vb.copy()
            vb[flip, 3:] *= -1
            tol = 2e-6
        elif name in (names.ZMP, names.ZMP_REF):  # printed in the base-link frame, back with the printed base
            tol = 1e-5
        else:
            tol = 5.0000001e-7  # half the last printed digit
        assert np.abs(va - vb).max() <= tol, name


def test_load_motion_reads_a_saved_designed_trial(tmp_path: Path) -> None:
    """A saved designed trial loads as the motion, with its nail point from the metadata."""
    blow = simple_blow(load_robot())
    motion = blow.motion.with_signals(blow.motion)
    motion.meta["nail_point"] = list(blow.nail_point)
    motion.save(tmp_path / "motion")
    inp = load_motion(tmp_path / "motion", robot=load_robot())
    assert inp.scene is not None and inp.scene.nail_point == pytest.approx(blow.nail_point)
    assert inp.motion[names.Q_REF].identical(blow.motion[names.Q_REF])


def test_load_motion_without_joints_is_refused(tmp_path: Path) -> None:
    """An input with no joint trajectory is refused, naming what it holds."""
    sig = Signal.canonical(names.ZMP, np.arange(3, dtype=np.int64), np.zeros((3, 3)), names.XYZ)
    Trial(signals={sig.name: sig}, role=names.ROLE_DESIGNED).save(tmp_path / "zmp_only")
    with pytest.raises(
        SimulationError,
        match=r"holds no joint trajectory \(expected a signal 'q_ref' or 'q'; "
        r"it has: zmp\)",
    ):
        load_motion(tmp_path / "zmp_only", robot=load_robot())


def test_cli_simulate_writes_trial_and_datalogger(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``impactlog simulate`` writes the trial and the DataLogger set and reports the impact."""
    blow = simple_blow(load_robot(), approach_s=0.5, hold_s=0.1, swing_back_s=0.4, end_hold_s=0.1)
    motion = blow.motion.with_signals(blow.motion)
    motion.save(tmp_path / "motion")
    x, y, z = (f"{v:.6f}" for v in blow.nail_point)
    code = main(
        [
            "simulate",
            str(tmp_path / "motion"),
            "-o",
            str(tmp_path / "sim"),
            "--nail-point",
            x,
            y,
            z,
            "--datalogger",
            str(tmp_path / "dl" / "run"),
            "--mcap",
            str(tmp_path / "run.mcap"),
            "--quiet",
            "--seed",
            "3",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "1 blow(s), 1 impact(s), peak forces" in out
    assert "nail driven" in out
    sim = Trial.load(tmp_path / "sim")
    assert sim.role == names.ROLE_SIMULATED
    assert sim.meta["options"]["seed"] == 3
    # the report is simulate's summary of the saved trial, its figures the trial's own
    summary = summarize(sim)
    assert summary.blows == 1 and len(summary.impact_s) == 1
    ev = sim[names.EVENTS]
    assert summary.impact_peak_n[0] == ev.values[ev.column("code") == EVENT_CODES.index("impact")][0, 2]
    assert summary.nail_depth_m == pytest.approx(float(sim["nail_depth"].values.max()))
    assert all(line in out for line in summary.lines()[1:])
    assert summary.lines()[0].split(": ", 1)[1] in out
    assert (tmp_path / "dl" / "run.tetsu(Robot)0_q").is_file()
    mcap = parsers.read(tmp_path / "run.mcap")
    assert np.abs(mcap[names.Q].values - sim[names.Q].values).max() < 1e-12
    assert np.array_equal(mcap[names.Q].t_ns, sim[names.Q].t_ns)
    code = main(["simulate", str(tmp_path / "motion"), "-o", str(tmp_path / "bad"), "--rate", "300", "--quiet"])
    assert code == 1
    assert "whole number of physics steps" in capsys.readouterr().err
    code = main(["simulate", str(tmp_path / "motion"), "-o", str(tmp_path / "bad"), "--start", "nope", "--quiet"])
    assert code == 1
    assert (
        "--start 'nope': not a time in seconds nor an event of the motion; its events: impact_start, impact"
        in capsys.readouterr().err
    )


def test_the_designed_nailing_task_hits_its_nail() -> None:
    """examples/nailing.toml through the designer: the hammer hits the task's nail at the designed time."""
    task = Path(__file__).parents[1] / "examples" / "nailing.toml"
    inp = load_motion(task, robot=load_robot())
    assert inp.scene is not None and inp.scene.nail_point == pytest.approx((0.53, 0.23, 1.5))
    trial = simulate(load_robot(), inp.motion, scene=inp.scene, options=SimulationOptions(settle_s=0.2, tail_s=0.0))
    ev = trial[names.EVENTS]
    codes = ev.attrs["codes"]
    impacts = ev.t_s[ev.column("code") == codes.index("impact")]
    designed = ev.t_s[ev.column("code") == codes.index("designed_impact")]
    assert designed.size == 1 and impacts.size == 1
    assert abs(impacts[0] - designed[0]) < 0.02
    assert trial["nail_depth"].values[-1, 0] > 0.3e-3


def test_a_task_is_simulated_from_its_cached_design(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The second load of an unchanged task reads the design from the cache (keyed by the file's content) and
    gives the same motion, nail and trigger as designing it again; an edited task is designed again."""
    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    task = tmp_path / "nailing.toml"
    src = (Path(__file__).parents[1] / "examples" / "nailing.toml").read_text()
    task.write_text(src)
    fresh = load_motion(task, cache=False)
    load_motion(task)  # fills the cache
    cached = load_motion(task)
    assert any("from the cache" in n for n in cached.motion.notes)
    assert not any("from the cache" in n for n in fresh.motion.notes)
    assert cached.scene == fresh.scene and cached.swing_back == fresh.swing_back
    assert cached.robot is not None and fresh.robot is not None and cached.robot.name == fresh.robot.name
    assert cached.motion.role == names.ROLE_DESIGNED
    for name in (names.Q_REF if names.Q_REF in fresh.motion else names.Q, names.BASE):
        np.testing.assert_array_equal(cached.motion[name].values, fresh.motion[name].values)
        np.testing.assert_array_equal(cached.motion[name].t_ns, fresh.motion[name].t_ns)
    task.write_text(src + "\n# edited\n")
    edited = load_motion(task)
    assert not any("from the cache" in n for n in edited.motion.notes)


def test_the_simulate_command_imports_no_designer_solver_nor_pandas(tmp_path: Path) -> None:
    """What the whole ``simulate`` command pays before it runs (issue 22: >= 5x real time end to end): with a
    cached design it needs neither scipy.optimize (the designer's IK solver, ~0.75 s), pandas (~0.5 s) nor
    pyarrow.dataset (~0.35 s); imported by the command's own path, they would be paid on every run."""
    import subprocess
    import sys

    _sim().save(tmp_path / "trial")
    code = (
        "import sys, impactlog.cli, impactlog.commands.simulate as c, impactlog.simulate, impactlog.simulate.outputs;"
        "from impactlog.store import Trial;"
        f"Trial.load({str(tmp_path / 'trial')!r});"
        "print(' '.join(m for m in ('scipy.optimize', 'pandas', 'pyarrow.dataset') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"imported on the simulate command's path: {out}"
