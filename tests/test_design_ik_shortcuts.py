"""The IK's cycle shortcut ends where the full iteration budget would. A trust-region- or limit-bounded
Gauss-Newton iteration can alternate between two postures for good: in the soft phase (the strike
posture of the optimiser's example at many candidates) or in the polish (the start posture re-solved
inside its feasible bands, with the clearance rows). On a cycle the phase jumps to the posture its budget
would end on; the key postures, the design and the iteration counts are those of the whole budget, for a
fraction of the iterations actually run.

And a clearance-keeping solve whose polish has stalled far from an unreachable target gives up: its
result was to be dropped anyway (solve_posture solves again without the clearance rows), the design is
the same."""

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
    period2 = [s[0], s[1], s[0]]  # the states after the last iterations; now s[1] again
    assert (
        _cycle(period2, s[1], 0)[0] == 1.0 and _cycle(period2, s[1], 1)[0] == 0.0 and _cycle(period2, s[1], 4)[0] == 1.0
    )
    period3 = [s[0], s[1], s[2], s[0], s[1]]
    assert [_cycle(period3, s[2], k)[0] for k in (1, 2, 3, 4)] == [0.0, 1.0, 2.0, 0.0]
    assert _cycle([s[0], s[1]], s[2], 5) is None  # no repeat
    assert _cycle([s[0], s[1], s[2], s[3], s[4]], s[0], 1) is None  # period 5 > CYCLE_MAX: not recognised
    assert _cycle([s[0]], s[0] + 1e-11, 3) is None  # not the same state


def _design(
    values: dict[str, float], monkeypatch: pytest.MonkeyPatch, shortcuts: bool, log: list, give_up: bool = True
) -> object:
    prob = load_problem(EXAMPLE)
    task, _ = apply_variables(prob.task, values)
    solve = ik_module.solve_ik

    def spy(*args, **kw):
        kw["give_up_stalled"] = kw.get("give_up_stalled", False) and give_up
        rows = kw.get("extra_rows")
        run = [0]
        if rows is not None:

            def counted(*a):
                run[0] += 1
                return rows(*a)

            kw["extra_rows"] = counted
        res = solve(*args, **kw)
        log.append((kw.get("name"), len(kw["free_joints"]), rows is not None, res.iterations, run[0]))
        return res

    monkeypatch.setattr("impactlog.design.posture.solve_ik", spy)
    monkeypatch.setattr(ik_module, "CYCLE_MAX", 4 if shortcuts else 0)
    return design(task, collision_pairs=self_collision_pairs)


@pytest.mark.parametrize(
    "values",
    [
        # the strike posture's soft phase alternates between two postures (0.245 rad apart)
        {"t_f": 0.5631707108243065, "speed_scale": 0.701369250085074, "start_pitch_deg": 2.148085531751388},
        # and the polish of the start posture held in its bands, with the clearance rows (0.1 mrad apart)
        {"t_f": 0.5780548704009585, "speed_scale": 0.8135787967666899, "start_pitch_deg": -2.5362571062791517},
    ],
)
def test_a_cycle_ends_where_the_budget_would(values: dict[str, float], monkeypatch: pytest.MonkeyPatch) -> None:
    fast, full = [], []
    a = _design(values, monkeypatch, True, fast)
    b = _design(values, monkeypatch, False, full)
    for k, p in a.postures.items():
        np.testing.assert_allclose(p.q, b.postures[k].q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.trial[names.Q].values, b.trial[names.Q].values, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.trial[names.BASE].values, b.trial[names.BASE].values, rtol=0, atol=1e-10)
    assert [(v.kind, v.what, v.time_s) for v in a.violations] == [(v.kind, v.what, v.time_s) for v in b.violations]
    assert [v.value for v in a.violations] == pytest.approx([v.value for v in b.violations], abs=1e-9)
    assert a.closest_approach["links"] == b.closest_approach["links"]
    assert a.closest_approach["distance_m"] == pytest.approx(b.closest_approach["distance_m"], abs=1e-9)
    assert [x[:4] for x in fast] == [x[:4] for x in full]  # the same solves, the same iteration counts
    cycled = [(f, x) for f, x in zip(fast, full, strict=True) if x[2] and x[3] in (154, 300)]
    assert cycled  # a solve with the clearance rows ran a whole phase's budget ...
    assert all(f[4] < x[4] - 100 for f, x in cycled)  # ... and the shortcut ran a fraction of it


def test_a_stalled_polish_gives_up_on_a_result_that_is_dropped(monkeypatch: pytest.MonkeyPatch) -> None:
    """The start posture held in its bands cannot reach its hand target (0.31 m away): with the clearance
    rows its polish wanders by 0.01 mrad steps for its whole budget, unconverged, and solve_posture solves
    again without the rows. Giving up once it has stalled designs the same motion (here: the same refusal)."""
    from impactlog.errors import DesignError

    values = {"t_f": 0.48257926853617855, "speed_scale": 1.109060485485455, "start_pitch_deg": -2.4698707516049296}
    fast, full = [], []
    with pytest.raises(DesignError) as a:
        _design(values, monkeypatch, True, fast)
    with pytest.raises(DesignError) as b:
        _design(values, monkeypatch, True, full, give_up=False)
    assert str(a.value) == str(b.value) and "no posture of" in str(a.value)
    assert [x[:3] for x in fast] == [x[:3] for x in full]
    stalled = [(f, x) for f, x in zip(fast, full, strict=True) if x[2] and x[3] == 300]
    assert stalled and all(f[3] < 100 for f, _ in stalled)
    assert [f[3] for f, x in zip(fast, full, strict=True) if (f, x) not in stalled] == [
        x[3] for f, x in zip(fast, full, strict=True) if (f, x) not in stalled
    ]
