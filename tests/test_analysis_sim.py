"""Impact analysis of real MuJoCo simulations of a hammer blow, with and without the nail."""

from __future__ import annotations

import numpy as np
import pytest

from impactlog import names
from impactlog.analysis import analyze_trial
from impactlog.robot import load_robot
from impactlog.simulate import NailScene, SimulationOptions, simple_blow, simulate


@pytest.fixture(scope="module")
def runs():
    """The shipped humanoid, its simple blow, and two simulated runs of it: with the nail and without."""
    robot = load_robot()
    blow = simple_blow(robot, approach_s=0.8, hold_s=0.2, swing_back_s=0.6, end_hold_s=0.2)
    opts = SimulationOptions(blows=1)
    with_nail = simulate(robot, blow.motion, scene=NailScene(nail_point=blow.nail_point), options=opts)
    without = simulate(robot, blow.motion, scene=NailScene(nail_point=blow.nail_point, nail=False), options=opts)
    return robot, blow, with_nail, without


def sim_contacts(trial) -> np.ndarray:
    """Start times [s] of the simulator's own hammer-head contacts (its touch sensor, code 'impact')."""
    ev = trial[names.EVENTS]
    return ev.t_s[ev.values[:, 0] == ev.attrs["codes"].index("impact")]


def test_simulated_blow_is_found_at_the_simulators_contact(runs) -> None:
    """One impact within one 200 Hz sample of the head's contact; head speed within 3 % of the design; force opposes."""
    robot, blow, with_nail, _ = runs
    rep = analyze_trial(with_nail, robot=robot)
    (t_sim,) = sim_contacts(with_nail)
    assert len(rep.impacts) == 1
    imp = rep.impacts[0]
    period = rep.thresholds["sample_period_s"]
    assert period == pytest.approx(0.005)
    assert abs(imp.t_contact_s - t_sim) <= period
    assert imp.tool_speed_before_mps == pytest.approx(blow.head_speed_mps, rel=0.03)
    assert imp.tool_speed_after_mps < 0.3 * imp.tool_speed_before_mps
    assert imp.peak_force_along_motion_n < -0.5 * imp.peak_force_n  # the nail pushes the robot back
    assert imp.tool_energy_before_j == pytest.approx(0.5 * 0.44 * imp.tool_speed_before_mps**2)
    assert imp.zmp_margin_min_m is not None and imp.zmp_margin_min_m > 0  # the robot stays up


def test_simulated_swing_without_nail_has_no_impact(runs) -> None:
    """Without the nail the arm's own stop is rejected: its force pulls the robot along the motion."""
    robot, _, _, without = runs
    assert sim_contacts(without).size == 0
    rep = analyze_trial(without, robot=robot)
    assert rep.impacts == ()
    assert any("pulls the robot along the tool's motion" in why for _, _, why in rep.rejected)


def test_simulated_design_and_no_collision_comparisons(runs) -> None:
    """The design is found where the simulator started it (settle 0.5 s), the run without nail aligned on it."""
    robot, blow, with_nail, without = runs
    rep = analyze_trial(with_nail, robot=robot, design=blow.motion, no_contact=without)
    d, z = rep.design, rep.no_contact
    assert d is not None and z is not None
    assert d.offset_s == pytest.approx(SimulationOptions().settle_s, abs=0.005)
    assert d.t_contact_designed_s == pytest.approx(d.offset_s + blow.impact_s, abs=1e-9)
    assert abs(d.contact_time_offset_s) <= 0.01
    assert d.tool_speed_designed_mps == pytest.approx(blow.head_speed_mps, rel=0.02)
    assert z.aligned_by == "joints (q_ref)" and z.t_contact_without_s == pytest.approx(z.t_contact_with_s, abs=0.005)
    assert z.max_difference_m > 0.005  # the collision changes the ZMP response


def test_analyze_reads_the_simulators_datalogger_files(runs, tmp_path, capsys) -> None:
    """The run written as hrpsys DataLogger files and analysed by the CLI gives the trial's impact (to 1 µs)."""
    import json

    from impactlog.cli import main
    from impactlog.simulate import write_datalogger

    robot, _, with_nail, _ = runs
    write_datalogger(with_nail, tmp_path / "run42", robot=robot)
    assert main(["analyze", str(tmp_path / "run42"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    want = analyze_trial(with_nail, robot=robot).impacts[0]
    (got,) = d["impacts"]
    assert got["t_contact_s"] == pytest.approx(want.t_contact_s, abs=1e-6)
    assert got["peak_force_n"] == pytest.approx(want.peak_force_n, rel=1e-4)
    assert got["tool_speed_before_mps"] == pytest.approx(want.tool_speed_before_mps, rel=1e-4)


def test_events_merge_with_the_simulators_and_are_replaced_on_reanalysis(runs) -> None:
    """The analysis's events join the simulator's (its 'impact' kept, ours renamed); merging twice changes nothing."""
    from impactlog.analysis import events_signal, merge_events

    robot, _, with_nail, _ = runs
    rep = analyze_trial(with_nail, robot=robot)
    sim_ev = with_nail[names.EVENTS]
    merged = merge_events(sim_ev, events_signal(rep.impacts, sensor="rhsensor"))
    codes = merged.attrs["codes"]
    assert codes[: len(sim_ev.attrs["codes"])] == sim_ev.attrs["codes"]
    assert {"swing", "contact", "impact (analysis)", "swing_back"} <= set(codes)
    assert merged.rows == sim_ev.rows + 4 and np.all(np.diff(merged.t_ns) > 0)
    again = merge_events(merged, events_signal(rep.impacts, sensor="rhsensor"))
    assert again.identical(merged)
    ours = merged.values[merged.values[:, 0] == codes.index("impact (analysis)")]
    assert ours[0, 2] == pytest.approx(rep.impacts[0].peak_force_n)
