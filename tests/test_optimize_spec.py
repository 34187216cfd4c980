"""Tests of the [optimize] table, the variables applied to a task, the checks and the ranking (no simulation)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from impactlog.design.task import load_task
from impactlog.errors import OptimizeError
from impactlog.optimize import Problem, apply_variables, parse_spec
from impactlog.optimize.constraints import simulation_checks
from impactlog.optimize.evaluation import Evaluation
from impactlog.optimize.optimizer import best_record, rank_key
from impactlog.optimize.spec import Constraints, load_problem
from impactlog.optimize.table import Record

REPO = Path(__file__).resolve().parents[1]
NAILING = REPO / "examples" / "nailing.toml"
TASK = load_task(NAILING)


def test_example_task_loads_and_designs_ignore_the_table() -> None:
    """examples/nailing_optimize.toml is the nailing task (its raised hand pitched up 30 deg, clear of the
    shoulder) plus a valid [optimize] table."""
    prob = load_problem(REPO / "examples" / "nailing_optimize.toml")
    assert prob.spec.names == (
        "t_f",
        "speed_scale",
        "start_pitch_deg",
        "stabilizer_k_dcm",
        "stabilizer_ankle_damping_nms_per_rad",
    )
    assert prob.spec.objective == (("nail_depth", 1.0),) and prob.spec.sense == "maximize"
    assert prob.spec.constraints.self_collision and prob.spec.constraints.min_zmp_margin_m == pytest.approx(0.01)
    assert prob.task.impact == TASK.impact and prob.task.feet == TASK.feet and prob.task.swing_back == TASK.swing_back
    raised, paper = prob.task.postures["raised"], TASK.postures["raised"]
    assert raised.hand is not None and paper.hand is not None and paper.hand.rpy_deg is not None
    assert raised.hand.position == paper.hand.position
    assert raised.hand.rpy_deg == (0.0, paper.hand.rpy_deg[1] + 30.0, 0.0)
    assert {k: v for k, v in prob.task.postures.items() if k != "raised"} == {
        k: v for k, v in TASK.postures.items() if k != "raised"
    }
    assert len(prob.fingerprint) == 16


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            {"variables": {"t_f": [0.4, 0.6]}},
            "task key 'optimize.variables': CMA-ES needs at least 2 variables, found 1",
        ),
        ({"variables": {"t_f": [0.6, 0.4], "speed_scale": [1, 2]}}, "'optimize.variables.t_f': expected lower < upper"),
        (
            {"variables": {"t_f": "fast", "speed_scale": [1, 2]}},
            "'optimize.variables.t_f': expected a table, found str",
        ),
        (
            {"objective": "depth", "variables": {}},
            "'optimize.objective': unknown metric 'depth'; the metrics are: nail_depth",
        ),
        (
            {"objective": {"impulse": 0}, "variables": {}},
            "'optimize.objective.impulse': expected a non-zero finite weight",
        ),
        ({"sense": "max", "variables": {}}, "'optimize.sense': expected one of maximize, minimize, found 'max'"),
        (
            {"budget": 0, "variables": {"t_f": [0.4, 0.6], "speed_scale": [1, 2]}},
            "'optimize.budget': expected an integer >= 1",
        ),
        (
            {"variables": {"t_f": [0.4, 0.6], "speed_scale": [1, 2]}, "constraints": {"zmp": 3}},
            "'optimize.constraints.zmp': unknown key",
        ),
    ],
)
def test_bad_tables_name_the_key(table: dict, message: str) -> None:
    """Each invalid [optimize] entry is an OptimizeError naming the key, what was expected, and the file."""
    with pytest.raises(OptimizeError) as exc:
        parse_spec(table, file="t.toml")
    assert message in str(exc.value) and str(exc.value).endswith(": t.toml")


def test_t_f_and_swing_back_are_snapped_to_the_grid() -> None:
    """t_f and swing_back_s land on the task's 1/200 s grid; the applied values say so."""
    task, applied = apply_variables(TASK, {"t_f": 0.4812, "swing_back_s": 0.8037, "swing_back_velocity": 1.7})
    assert task.impact.duration_s == applied["t_f"] == 0.48
    assert task.swing_back.duration_s == applied["swing_back_s"] == 0.805
    assert task.swing_back.start_velocity == applied["swing_back_velocity"] == 1.0  # clipped to [-1, 1]
    assert TASK.impact.duration_s == 0.5  # the task itself is untouched


def test_speed_scale_and_direction_turn_the_twist() -> None:
    """speed_scale scales |v| and |w|; impact_pitch_deg turns v about Yb by that angle (w along Yb stays)."""
    task, _ = apply_variables(TASK, {"speed_scale": 1.2, "impact_pitch_deg": 30.0, "impact_yaw_deg": 0.0})
    v0, w0 = np.array(TASK.impact.linear_velocity_mps), np.array(TASK.impact.angular_velocity_rad_s)
    v, w = np.array(task.impact.linear_velocity_mps), np.array(task.impact.angular_velocity_rad_s)
    assert np.linalg.norm(v) == pytest.approx(1.2 * np.linalg.norm(v0), rel=1e-12)
    assert math.degrees(math.acos(v @ v0 / np.linalg.norm(v) / np.linalg.norm(v0))) == pytest.approx(30.0)
    assert v[2] < 0  # +30 deg about +Yb tips +Xb towards -Zb (right-hand rule)
    np.testing.assert_allclose(w, 1.2 * w0, atol=1e-12)
    task, _ = apply_variables(TASK, {"impact_yaw_deg": 90.0, "speed_scale": 1.0})
    np.testing.assert_allclose(task.impact.linear_velocity_mps, [0.0, 0.3, 0.0], atol=1e-12)


def test_start_offsets_and_placement_move_targets() -> None:
    """start_* move the raised posture's hand target; feet_* move both soles; other postures stay."""
    task, _ = apply_variables(
        TASK, {"start_dx_m": 0.01, "start_dz_m": -0.02, "start_pitch_deg": 15.0, "feet_dy_m": 0.03}
    )
    hand0, hand = TASK.postures["raised"].hand, task.postures["raised"].hand
    assert hand0 is not None and hand is not None and hand0.position is not None and hand.position is not None
    np.testing.assert_allclose(hand.position, np.add(hand0.position, [0.01, 0.0, -0.02]), atol=1e-15)
    assert hand.rpy_deg == (0.0, -155.0, 0.0)
    assert task.postures["strike"] == TASK.postures["strike"]
    np.testing.assert_allclose([f.position for f in task.feet], [(0.1, 0.415), (0.1, 0.605)], atol=1e-15)


def test_variables_the_task_cannot_have() -> None:
    """An unknown variable or one the task has nothing to apply to is refused with the reason."""
    with pytest.raises(OptimizeError, match="unknown variable 'tf'; the variables are: t_f, speed_scale"):
        apply_variables(TASK, {"tf": 0.5})
    from dataclasses import replace

    no_hand = replace(TASK, impact=replace(TASK.impact, start="half_sitting"))
    with pytest.raises(OptimizeError, match="built-in posture 'half_sitting', which has no target"):
        apply_variables(no_hand, {"start_dz_m": 0.01})


def test_contact_window_and_torque_checks() -> None:
    """A blow without a contact, or a late one, or a saturated joint fails its check with a violation > 0."""
    c = Constraints()
    kw = {"blows": 2, "zmp_margin_m": 0.05, "q_excess_rad": 0.0, "dq_ratio": 0.5, "torque_ratio": 0.5}
    kw["saturation_s"] = 0.0
    ok = {k.name: k for k in simulation_checks(c, **kw, contact_offsets_s=[0.002, -0.01], impacts_per_blow=[1, 1])}
    assert all(k.ok and k.violation == 0 for k in ok.values())
    bad = {k.name: k for k in simulation_checks(c, **kw, contact_offsets_s=[0.002, math.nan], impacts_per_blow=[1, 0])}
    assert not bad["contact_window"].ok and "touched nothing in 1 of 2 blow(s)" in bad["contact_window"].message
    assert not bad["impacts"].ok and bad["impacts"].violation == 1.0
    late = {k.name: k for k in simulation_checks(c, **kw, contact_offsets_s=[0.075, 0.0], impacts_per_blow=[1, 1])}
    assert late["contact_window"].violation == pytest.approx(0.025 / 0.1)
    kw["torque_ratio"], kw["saturation_s"] = 1.0, 0.005
    sat = {k.name: k for k in simulation_checks(c, **kw, contact_offsets_s=[0.0, 0.0], impacts_per_blow=[1, 1])}
    assert not sat["torque"].ok and "1.000 x its effort limit for 5 ms (allowed 0.999)" in sat["torque"].message
    # a saturation allowed for 10 ms: 5 ms passes, 20 ms fails by (20 - 10) / 10
    c10 = replace(c, max_saturation_s=0.01)
    short = {k.name: k for k in simulation_checks(c10, **kw, contact_offsets_s=[0.0, 0.0], impacts_per_blow=[1, 1])}
    assert short["torque"].ok and short["torque"].violation == 0.0
    kw["saturation_s"] = 0.02
    long = {k.name: k for k in simulation_checks(c10, **kw, contact_offsets_s=[0.0, 0.0], impacts_per_blow=[1, 1])}
    assert not long["torque"].ok and long["torque"].violation == pytest.approx(1.0 + 1e-3)
    assert "for 20 ms (allowed 0.999 for 10 ms)" in long["torque"].message


def _rec(i: int, feasible: bool, objective: float, violation: float) -> Record:
    ev = Evaluation(
        {"t_f": 0.5, "speed_scale": 1.0}, {}, feasible, "" if feasible else "x: y", "done", objective, {}, {}, violation
    )
    return Record(i, 0, i, "cma", ev, 0.0)


def test_feasibility_ranking_never_prefers_an_infeasible_design() -> None:
    """Deb's rules: feasible by objective first, then infeasible by violation (inf last); best is feasible."""
    prob = Problem(TASK, parse_spec({"variables": {"t_f": [0.4, 0.6], "speed_scale": [0.8, 1.2]}}), "r")
    recs = [
        _rec(1, False, 9.0, 0.5),
        _rec(2, True, 1.0, 0.0),
        _rec(3, True, 2.0, 0.0),
        _rec(4, False, math.nan, math.inf),
        _rec(5, False, 5.0, 0.1),
    ]
    order = sorted(recs, key=lambda r: rank_key(prob, r.evaluation))
    assert [r.eval_id for r in order] == [3, 2, 5, 1, 4]
    best = best_record(prob, recs)
    assert best is not None and best.eval_id == 3  # not #1 with the higher objective: it is infeasible
    assert best_record(prob, [recs[0], recs[3]]) is None


def test_stabilizer_gains_are_simulation_variables() -> None:
    """stabilizer_<gain> variables: one per StabilizerGains field, initial = its default, ignored by the
    task, turned into the simulator's gains; a range the stabilizer refuses is an error naming the key."""
    from dataclasses import fields

    from impactlog.optimize.variables import VARIABLES, stabilizer_gains, task_values
    from impactlog.simulate import StabilizerGains

    assert {f"stabilizer_{f.name}" for f in fields(StabilizerGains)} <= set(VARIABLES)
    spec = parse_spec({"variables": {"t_f": [0.4, 0.6], "stabilizer_k_dcm": [0.5, 4.0]}}, file="t.toml")
    assert spec.simulation.stabilizer
    values = {"t_f": 0.5, "stabilizer_k_dcm": 3.25}
    task, applied = apply_variables(TASK, values)
    assert task == TASK and applied == {"t_f": 0.5}  # the gains do not change the task (nor its design)
    assert task_values(values) == {"t_f": 0.5}
    gains, applied = stabilizer_gains(values)
    assert gains == StabilizerGains(k_dcm=3.25) and applied == {"stabilizer_k_dcm": 3.25}
    with pytest.raises(OptimizeError) as exc:
        parse_spec({"variables": {"t_f": [0.4, 0.6], "stabilizer_k_tpcc_p": [-0.1, 0.5]}}, file="t.toml")
    assert str(exc.value).startswith("task key 'optimize.variables.stabilizer_k_tpcc_p': the range [-0.1, 0.5]")
    assert "k_tpcc_p must be >= 0, found -0.1" in str(exc.value) and str(exc.value).endswith(": t.toml")
    with pytest.raises(OptimizeError, match="'optimize.variables.stabilizer_k_brot_tc': the range \\[0, 2\\]"):
        parse_spec({"variables": {"t_f": [0.4, 0.6], "stabilizer_k_brot_tc": [0.0, 2.0]}}, file="t.toml")
    with pytest.raises(OptimizeError, match="'optimize.simulation.stabilizer': the variables stabilizer_k_dcm are"):
        parse_spec(
            {"variables": {"t_f": [0.4, 0.6], "stabilizer_k_dcm": [0.5, 4.0]}, "simulation": {"stabilizer": False}},
            file="t.toml",
        )
