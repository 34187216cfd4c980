"""The IK's cycle shortcut ends where the full iteration budget would: a soft phase that alternates
between two postures for good (a trust-region-bounded Gauss-Newton 2-cycle, the strike posture of the
optimiser's example at many candidates) jumps to the posture its budget would end on; the key postures,
the design and the iteration counts are those of the whole budget."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impactlog import names
from impactlog.design import design
from impactlog.design import ik as ik_module
from impactlog.design.ik import _cycle
from impactlog.optimize import apply_variables, load_problem
from impactlog.simulate import self_collision_pairs

EXAMPLE = Path(__file__).parents[1] / "examples" / "nailing_optimize.toml"


def test_cycle_gives_the_state_the_budget_ends_on() -> None:
    s = [np.array([float(i)]) for i in range(6)]
    period2 = [s[0], s[1], s[0], s[1]]
    assert _cycle(period2[:-1], s[1], 0) is not None and _cycle(period2[:-1], s[1], 0)[0] == 1.0  # ends here
    assert _cycle(period2[:-1], s[1], 1)[0] == 0.0 and _cycle(period2[:-1], s[1], 4)[0] == 1.0
    period3 = [s[0], s[1], s[2], s[0], s[1]]
    assert (
        _cycle(period3, s[2], 1)[0] == 0.0 and _cycle(period3, s[2], 2)[0] == 1.0 and _cycle(period3, s[2], 3)[0] == 2.0
    )
    assert _cycle([s[0], s[1]], s[2], 5) is None  # no repeat
    assert _cycle([s[0]] + [s[1], s[2], s[3], s[4]], s[0], 1) is None  # period 5 > CYCLE_MAX: not recognised
    assert _cycle([s[0]], s[0] + 1e-11, 3) is None  # not the same state


def _design(values: dict[str, float], monkeypatch: pytest.MonkeyPatch, shortcuts: bool, log: list) -> object:
    prob = load_problem(EXAMPLE)
    task, _ = apply_variables(prob.task, values)
    solve = ik_module.solve_ik

    def spy(*args, **kw):
        res = solve(*args, **kw)
        log.append((kw.get("name"), len(kw["free_joints"]), kw.get("extra_rows") is not None, res.iterations))
        return res

    monkeypatch.setattr("impactlog.design.posture.solve_ik", spy)
    monkeypatch.setattr(ik_module, "CYCLE_MAX", 4 if shortcuts else 0)
    return design(task, collision_pairs=self_collision_pairs)


def _same(a, b) -> None:
    for k, p in a.postures.items():
        np.testing.assert_allclose(p.q, b.postures[k].q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.trial[names.Q].values, b.trial[names.Q].values, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.trial[names.BASE].values, b.trial[names.BASE].values, rtol=0, atol=1e-10)
    assert [(v.kind, v.what, v.time_s) for v in a.violations] == [(v.kind, v.what, v.time_s) for v in b.violations]
    assert [v.value for v in a.violations] == pytest.approx([v.value for v in b.violations], abs=1e-9)
    assert a.closest_approach["links"] == b.closest_approach["links"]
    assert a.closest_approach["distance_m"] == pytest.approx(b.closest_approach["distance_m"], abs=1e-9)
    assert a.tool_speed_at_impact_mps == pytest.approx(b.tool_speed_at_impact_mps, abs=1e-9)


def test_a_soft_phase_cycle_ends_where_the_budget_would(monkeypatch: pytest.MonkeyPatch) -> None:
    values = {"t_f": 0.5631707108243065, "speed_scale": 0.701369250085074, "start_pitch_deg": 2.148085531751388}
    fast, full, jumps = [], [], []
    cycle = ik_module._cycle

    def spy_cycle(*args):
        out = cycle(*args)
        jumps.extend([] if out is None else [args[2]])
        return out

    monkeypatch.setattr(ik_module, "_cycle", spy_cycle)
    a = _design(values, monkeypatch, True, fast)
    b = _design(values, monkeypatch, False, full)
    _same(a, b)
    assert [x[3] for x in fast] == [x[3] for x in full]  # the same iteration counts (the budget's)
    assert any(x[3] > 150 for x in full)  # the strike posture's soft phase ran its whole budget
    assert jumps  # and the shortcut took it
