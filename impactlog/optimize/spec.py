"""The task's ``[optimize]`` table: objective, variables with bounds, constraints, search settings.

```toml
[optimize]
objective = "nail_depth"        # a metric, or weights of a sum: { nail_depth = 1.0, peak_torque = -1e-4 }
sense = "maximize"              # or "minimize"
budget = 60                     # evaluations, the initial design's included (--budget overrides)
seed = 0                        # CMA-ES and the simulator's sensor noise
population = 0                  # CMA-ES population (0: its default 4 + 3 ln n)
sigma0 = 0.3                    # initial step, a fraction of each variable's range
blows = 1                       # simulated blows per evaluation

[optimize.variables]            # name = [lower, upper] or { lower, upper, initial }
t_f = [0.40, 0.60]
speed_scale = [0.8, 1.2]

[optimize.constraints]
min_zmp_margin_mm = 10.0        # the SIMULATED ZMP margin over the whole run
contact_window_s = [-0.03, 0.05]
```

Every key is validated; an error names it (``task key 'optimize.variables.t_f': ...: FILE``). The
variables' names and meanings are in ``impactlog.optimize.variables.VARIABLES``, the metrics in
``METRICS`` below.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from impactlog.design.task import MAX_PHASE_S, TableReader, Task, parse_task, read_task_file
from impactlog.errors import OptimizeError
from impactlog.optimize.variables import VARIABLES, check_bound, is_gain

METRICS: dict[str, str] = {
    "nail_depth": "how far the nail was driven over the simulated blows [m]",
    "impulse": "mean impulse of the detected impacts, |integral F dt| over each contact [N s]",
    "peak_force": "mean peak force of the detected impacts [N]",
    "head_speed": "mean tool (hammer head) speed just before each contact [m/s]",
    "zmp_margin": "smallest simulated ZMP margin inside the support polygon over the run [m]",
    "peak_torque": "largest simulated joint torque magnitude over the run [N m]",
}
"""Metric name -> meaning [unit]: what an objective may weigh (all measured on the simulated run)."""
SENSES = ("maximize", "minimize")


@dataclass(frozen=True)
class Bound:
    """One variable's search interval.

    Attributes:
        name: a key of ``impactlog.optimize.variables.VARIABLES``.
        lower, upper: bounds in the variable's unit.
        initial: the start value; None: the task's own value (offsets 0, scales 1).
    """

    name: str
    lower: float
    upper: float
    initial: float | None = None


@dataclass(frozen=True)
class Constraints:
    """What makes a design feasible (each checked explicitly; a broken one rejects the design).

    Attributes:
        design_limits: the designer's own checks: joint position, velocity and acceleration limits and
            the designed ZMP margin (the task's ``[checks]``).
        self_collision: no self-collision of the designed motion (the designer's collision shapes).
        min_zmp_margin_m: smallest accepted SIMULATED ZMP margin over the whole run [m] (None: off).
        joint_limits: the simulated joint angles stay within their limits and the speeds within theirs.
        max_torque_ratio: largest accepted |tau| / effort limit of any joint in the simulation (the
            servos saturate at 1.0: a ratio of 1 means a saturated joint).
        max_saturation_s: how long a joint may stay above ``max_torque_ratio`` (its recorded samples
            times the sample period, the worst joint) [s]; 0: not at all. The servos of the arm that
            holds the hammer saturate for a sample or two when the nail stops the head.
        contact_window_s: (lo, hi): the first hammer contact of each blow must come within
            [designed impact + lo, designed impact + hi] [s]; None: any contact will do.
        min_impacts: impacts the analysis must find per simulated blow (1: every blow hits).

    Not optional: the robot must not fall (the simulator's fall detection).
    """

    design_limits: bool = True
    self_collision: bool = True
    min_zmp_margin_m: float | None = 0.01
    joint_limits: bool = True
    max_torque_ratio: float | None = 0.999
    max_saturation_s: float = 0.0
    contact_window_s: tuple[float, float] | None = (-0.05, 0.05)
    min_impacts: int = 1


@dataclass(frozen=True)
class SimulationSettings:
    """How each candidate is simulated (short runs: the blow itself, from its start posture).

    Attributes:
        blows: blows per evaluation.
        start: ``impact_start`` (start in the raised posture, skip the approach) or ``start``.
        settle_s: standing time before the first blow [s].
        tail_s: time recorded after the last blow [s].
        noise: sensor noise (seeded by the optimisation's seed).
        stabilizer: run the simulator's balance controller (its gains: the ``stabilizer_*`` variables,
            else its defaults).
    """

    blows: int = 1
    start: str = "impact_start"
    settle_s: float = 0.2
    tail_s: float = 0.0
    noise: bool = False
    stabilizer: bool = True


@dataclass(frozen=True)
class OptimizeSpec:
    """An optimisation problem over a task.

    Attributes:
        objective: metric name -> weight of the weighted sum.
        sense: ``maximize`` or ``minimize`` the weighted sum.
        variables: the search variables with bounds.
        constraints: what makes a design feasible.
        simulation: how each candidate is simulated.
        budget: evaluations, the initial design's included.
        seed: seed of CMA-ES and of the simulator's noise.
        population: CMA-ES population (0: its default).
        sigma0: CMA-ES initial step as a fraction of each range.
    """

    objective: tuple[tuple[str, float], ...]
    variables: tuple[Bound, ...]
    sense: str = "maximize"
    constraints: Constraints = field(default_factory=Constraints)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    budget: int = 60
    seed: int = 0
    population: int = 0
    sigma0: float = 0.3

    @property
    def names(self) -> tuple[str, ...]:
        """The variables' names, in search order."""
        return tuple(b.name for b in self.variables)

    def objective_text(self) -> str:
        """``maximize nail_depth`` / ``maximize 1 nail_depth - 0.0001 peak_torque``."""
        if len(self.objective) == 1 and self.objective[0][1] == 1.0:
            return f"{self.sense} {self.objective[0][0]}"
        terms = " ".join(f"{'+' if w >= 0 else '-'} {abs(w):g} {m}" for m, w in self.objective)
        return f"{self.sense} {terms.removeprefix('+ ')}"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able form (what ``fingerprint`` hashes)."""
        d = asdict(self)
        d["objective"] = [list(t) for t in self.objective]
        return d


# --- reading ---------------------------------------------------------------------------------------

#: upper bounds on what an [optimize] table may ask for (issue 16): blows per simulation, evaluations,
#: CMA-ES population
MAX_BLOWS = 100
MAX_BUDGET = 100_000
MAX_POPULATION = 10_000
_TOP = ("objective", "sense", "budget", "seed", "population", "sigma0", "variables", "constraints", "simulation")
_CONSTRAINTS = (
    "design_limits",
    "self_collision",
    "min_zmp_margin_mm",
    "joint_limits",
    "max_torque_ratio",
    "max_saturation_s",
    "contact_window_s",
    "min_impacts",
)
_SIMULATION = ("blows", "start", "settle_s", "tail_s", "noise", "stabilizer")


class _Keys(TableReader):
    """Key paths and messages for one table of ``[optimize]``."""

    def __init__(self, table: Any, where: str, file: str, allowed: tuple[str, ...]):
        self.where, self.file = where, file
        if not isinstance(table, dict):
            raise self.error("", f"expected a table, found {type(table).__name__} {table!r}")
        self.t = table
        for k in table:
            if k not in allowed:
                raise self.error(k, f"unknown key; valid keys in {where}: {', '.join(allowed)}")

    def error(self, k: str, what: str) -> OptimizeError:
        key = f"{self.where}.{k}" if k else self.where
        return OptimizeError(f"task key '{key}': {what}: {self.file}")

    def number(
        self, k: str, default: float, *, lo: float | None = None, lo_open: bool = False, hi: float | None = None
    ) -> float:
        v = self.t.get(k, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.error(k, f"expected a finite number, found {v!r}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise self.error(k, f"expected a number {'>' if lo_open else '>='} {lo:g}, found {v:g}")
        if hi is not None and v > hi:
            raise self.error(k, f"expected a number <= {hi:g}, found {v:g}")
        return float(v)

    def pair(self, k: str) -> tuple[float, float]:
        v = self.t[k]
        ok = isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)
        if not ok:
            raise self.error(k, f"expected a list of 2 finite numbers [lower, upper], found {v!r}")
        lo, hi = float(v[0]), float(v[1])
        if not lo < hi:
            raise self.error(k, f"expected lower < upper, found [{lo:g}, {hi:g}]")
        return lo, hi


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def parse_spec(table: Mapping[str, Any], *, file: str = "<task>") -> OptimizeSpec:
    """An OptimizeSpec from the task's ``[optimize]`` table (parsed TOML).

    Raises:
        OptimizeError: a missing or invalid key (named, with what was expected and found, then the file).
    """

    top = _Keys(dict(table), "optimize", file, _TOP)
    # objective
    raw = top.t.get("objective", "nail_depth")
    if isinstance(raw, str):
        raw = {raw: 1.0}
    if not isinstance(raw, dict) or not raw:
        raise top.error("objective", f"expected a metric name or a table metric = weight, found {raw!r}")
    objective = []
    for m, w in raw.items():
        if m not in METRICS:
            raise top.error("objective", f"unknown metric {m!r}; the metrics are: {', '.join(METRICS)}")
        if not _is_number(w) or w == 0:
            raise top.error(f"objective.{m}", f"expected a non-zero finite weight, found {w!r}")
        objective.append((m, float(w)))
    sense = top.t.get("sense", "maximize")
    if sense not in SENSES:
        raise top.error("sense", f"expected one of {', '.join(SENSES)}, found {sense!r}")
    # variables
    vt = top.t.get("variables")
    if not isinstance(vt, dict) or not vt:
        raise top.error(
            "variables",
            f"expected a table of variables name = [lower, upper]; the variables are: {', '.join(VARIABLES)}",
        )
    vk = _Keys(vt, "optimize.variables", file, tuple(VARIABLES))
    bounds = []
    for name, v in vt.items():
        if isinstance(v, list):
            lo, hi = vk.pair(name)
            initial = None
        else:
            b = _Keys(v, f"optimize.variables.{name}", file, ("lower", "upper", "initial"))
            for k in ("lower", "upper"):
                if k not in b.t:
                    raise b.error(k, "missing; expected a number")
            lo, hi = b.number("lower", 0.0), b.number("upper", 0.0)
            if not lo < hi:
                raise vk.error(name, f"expected lower < upper, found [{lo:g}, {hi:g}]")
            initial = b.number("initial", 0.0) if "initial" in b.t else None
            if initial is not None and not lo <= initial <= hi:
                raise b.error("initial", f"expected a value in [{lo:g}, {hi:g}], found {initial:g}")
        why = check_bound(name, lo, hi)
        if why:
            raise vk.error(name, why)
        bounds.append(Bound(name, lo, hi, initial))
    if len(bounds) < 2:
        raise top.error("variables", f"CMA-ES needs at least 2 variables, found {len(bounds)} ({', '.join(vt)})")
    # constraints
    ct = _Keys(top.t.get("constraints", {}), "optimize.constraints", file, _CONSTRAINTS)
    c = Constraints()
    zmp = c.min_zmp_margin_m
    if "min_zmp_margin_mm" in ct.t:
        zmp = None if ct.t["min_zmp_margin_mm"] is False else ct.number("min_zmp_margin_mm", 0.0) / 1000.0
    torque = c.max_torque_ratio
    if "max_torque_ratio" in ct.t:
        torque = None if ct.t["max_torque_ratio"] is False else ct.number("max_torque_ratio", 1.0, lo=0.0, lo_open=True)
    window = c.contact_window_s
    if "contact_window_s" in ct.t:
        window = None if ct.t["contact_window_s"] is False else ct.pair("contact_window_s")
    constraints = Constraints(
        design_limits=ct.boolean("design_limits", c.design_limits),
        self_collision=ct.boolean("self_collision", c.self_collision),
        min_zmp_margin_m=zmp,
        joint_limits=ct.boolean("joint_limits", c.joint_limits),
        max_torque_ratio=torque,
        max_saturation_s=ct.number("max_saturation_s", c.max_saturation_s, lo=0.0),
        contact_window_s=window,
        min_impacts=ct.integer("min_impacts", c.min_impacts, lo=0),
    )
    # simulation
    st = _Keys(top.t.get("simulation", {}), "optimize.simulation", file, _SIMULATION)
    s = SimulationSettings()
    start = st.t.get("start", s.start)
    if start not in ("impact_start", "start"):
        raise st.error("start", f"expected 'impact_start' or 'start', found {start!r}")
    simulation = SimulationSettings(
        blows=st.integer("blows", s.blows, lo=1, hi=MAX_BLOWS),
        start=start,
        settle_s=st.number("settle_s", s.settle_s, lo=0.0, hi=MAX_PHASE_S),
        tail_s=st.number("tail_s", s.tail_s, lo=0.0, hi=MAX_PHASE_S),
        noise=st.boolean("noise", s.noise),
        stabilizer=st.boolean("stabilizer", s.stabilizer),
    )
    gains = [b.name for b in bounds if is_gain(b.name)]
    if gains and not simulation.stabilizer:
        what = f"the variables {', '.join(gains)} are stabilizer gains: expected true, found false"
        raise st.error("stabilizer", what)
    return OptimizeSpec(
        objective=tuple(objective),
        variables=tuple(bounds),
        sense=sense,
        constraints=constraints,
        simulation=simulation,
        budget=top.integer("budget", 60, lo=1, hi=MAX_BUDGET),
        seed=top.integer("seed", 0, lo=0),
        population=top.integer("population", 0, lo=0, hi=MAX_POPULATION),
        sigma0=top.number("sigma0", 0.3, lo=0.0, lo_open=True),
    )


@dataclass(frozen=True)
class Problem:
    """A task, its ``[optimize]`` table and what identifies them.

    Attributes:
        task: the task as the designer reads it.
        spec: the optimisation problem.
        fingerprint: hash of the task file's content and the spec without the budget (``--resume``
            continues only a run with the same one).
    """

    task: Task
    spec: OptimizeSpec
    fingerprint: str


def load_problem(path: str | Path) -> Problem:
    """The task and its ``[optimize]`` table from a task file.

    Raises:
        OptimizeError: the file has no ``[optimize]`` table or it is invalid; DesignError for the task.
    """
    p = Path(path)
    data = read_task_file(p)
    if "optimize" not in data:
        raise OptimizeError(
            "the task has no [optimize] table (objective, variables, constraints; "
            f"see examples/nailing_optimize.toml): {p}"
        )
    task = parse_task(data, file=str(p), path=p)
    spec = parse_spec(data["optimize"], file=str(p))
    return Problem(task, spec, fingerprint(data, spec))


def fingerprint(data: Mapping[str, Any], spec: OptimizeSpec) -> str:
    """A hash of what decides the evaluations: the task file's tables (without ``optimize.budget``)
    and the spec without the budget."""
    d = {k: v for k, v in data.items() if k != "optimize"}
    sd = spec.to_dict()
    sd.pop("budget")
    text = json.dumps({"task": d, "spec": sd}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
