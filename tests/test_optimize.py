"""Tests of impactlog.optimize on the nailing task: the search, its table, resume, the outputs, errors."""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from impactlog.cli import main
from impactlog.design.task import load_task, read_task_file
from impactlog.errors import OptimizeError
from impactlog.optimize import (
    DaskExecutor,
    Problem,
    ProcessExecutor,
    optimize,
    parse_spec,
    read_evaluations,
    write_report,
)
from impactlog.optimize.optimizer import OptimizeResult
from impactlog.optimize.table import EvaluationTable, row_of

REPO = Path(__file__).resolve().parents[1]
NAILING = REPO / "examples" / "nailing.toml"
EXAMPLE = REPO / "examples" / "nailing_optimize.toml"
BUDGET = 8
SHORT = 5  # the initial design and the first 4 candidates: the parallel runs' budget

# The nailing task of examples/nailing_optimize.toml (nailing.toml with the raised hand clear of the
# shoulder) with two of its variables and ALL its constraints: no self-collision, every designed and
# simulated joint limit, the simulated ZMP 10 mm inside the feet, no joint saturated longer than the
# 10 ms the nail's stop takes, contact within 50 ms of the designed impact, no fall. Its initial design
# (the paper's tf and v_f, w_f) is feasible, so the search must do at least as well.
SPEC = {
    **{k: v for k, v in read_task_file(EXAMPLE)["optimize"].items() if k == "constraints"},
    "objective": "nail_depth",
    "budget": BUDGET,
    "seed": 3,
    "population": 3,
    "sigma0": 0.4,
    "variables": {"t_f": [0.45, 0.55], "speed_scale": [0.9, 1.15]},
    "simulation": {"blows": 1, "settle_s": 0.1},
}


def problem(**changes: object) -> Problem:
    spec = parse_spec({**SPEC, **changes}, file=str(EXAMPLE))
    return Problem(load_task(EXAMPLE), spec, f"test-{sorted(changes.items())!r}")


def same_rows(a: list, b: list, names: tuple[str, ...]) -> None:
    """Every column but the timings and the worker is equal (NaN equal to NaN)."""
    skip = {"wall_s", "cpu_s", "worker", "finished_at"}
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        da, db = row_of(ra, names), row_of(rb, names)
        for k in da:
            if k in skip:
                continue
            va, vb = da[k], db[k]
            if isinstance(va, float) and math.isnan(va):
                assert isinstance(vb, float) and math.isnan(vb), (ra.eval_id, k, va, vb)
            else:
                assert va == vb, (ra.eval_id, k, va, vb)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> OptimizeResult:
    return optimize(problem(), tmp_path_factory.mktemp("opt") / "run", progress=False)


def test_best_is_feasible_and_at_least_the_initial(run: OptimizeResult) -> None:
    """On the nailing task the best design is feasible, inside the bounds and no worse than the initial one."""
    assert len(run.records) == BUDGET and run.evaluated == BUDGET
    init, best = run.initial.evaluation, run.best.evaluation
    assert run.initial.eval_id == 1 and init.values == {"t_f": 0.5, "speed_scale": 1.0}
    assert init.feasible, init.reason
    assert best.feasible and best.reason == ""
    # its measured constraint values, against the limits of the table (not the checks' own verdicts)
    c = run.problem.spec.constraints
    assert c.self_collision and best.checks["self_collision"] == 0.0 and best.checks["design_limits"] == 0.0
    assert c.min_zmp_margin_m == 0.01 and best.metrics["zmp_margin"] >= 0.01
    assert best.metrics["saturation_s"] <= 0.01 + 1e-9 and best.checks["joint_velocity"] <= 1.0
    assert abs(best.checks["contact_window"]) <= 0.05 and best.metrics["n_impacts"] >= 1
    assert any(not r.evaluation.feasible for r in run.records)  # the constraints do bite in these bounds
    assert 0.45 <= best.values["t_f"] <= 0.55 and 0.9 <= best.values["speed_scale"] <= 1.15
    assert best.objective >= init.objective > 0.0
    feasible = [r.evaluation.objective for r in run.records if r.evaluation.feasible]
    assert best.objective == max(feasible)
    # the simulated nail depth is physical: a fraction of a millimetre to a few per blow (docs/simulate.md)
    assert 2e-4 < best.objective < 5e-3
    # t_f went onto the 200 Hz grid
    assert best.applied["t_f"] * 200 == pytest.approx(round(best.applied["t_f"] * 200), abs=1e-9)


def test_every_row_of_the_table_reloads(run: OptimizeResult) -> None:
    """The Parquet table holds one row per evaluation; pandas, DuckDB and the table reader give back every value."""
    df = read_evaluations(run.out_dir)
    assert list(df["eval_id"]) == list(range(1, BUDGET + 1))
    assert list(df["kind"]) == ["initial"] + ["cma"] * (BUDGET - 1)
    assert df["var_t_f"].dtype == np.float64 and df["feasible"].dtype == bool
    for rec, (_, row) in zip(run.records, df.iterrows(), strict=True):
        e = rec.evaluation
        assert row["var_t_f"] == e.values["t_f"] and row["var_speed_scale"] == e.values["speed_scale"]
        assert (row["objective"] == e.objective) or (math.isnan(row["objective"]) and math.isnan(e.objective))
        assert row["feasible"] == e.feasible and row["reason"] == e.reason and row["stage"] == e.stage
        assert row["m_nail_depth"] == e.metrics["nail_depth"] or math.isnan(e.metrics["nail_depth"])
        assert row["cpu_s"] == e.cpu_s > 0.0
    table = EvaluationTable(run.out_dir, ("t_f", "speed_scale"), run.problem.fingerprint)
    same_rows(table.load(), run.records, ("t_f", "speed_scale"))
    duckdb = pytest.importorskip("duckdb")
    path = run.out_dir / "evaluations.parquet"
    rows = duckdb.sql(f"SELECT eval_id, objective, feasible FROM '{path}' ORDER BY eval_id").fetchall()
    assert [r[0] for r in rows] == list(range(1, BUDGET + 1))
    for (_, obj, feas), rec in zip(rows, run.records, strict=True):
        e = rec.evaluation
        assert feas == e.feasible and (
            obj == e.objective or (obj is None or math.isnan(obj)) and math.isnan(e.objective)
        )


def test_resume_continues_without_evaluating_again(run: OptimizeResult, tmp_path: Path) -> None:
    """A run interrupted after 5 evaluations and resumed to 8 evaluates 3 and ends as the uninterrupted run."""
    out = tmp_path / "resumed"
    out.mkdir()
    shutil.copy(run.out_dir / "optimize.json", out)
    cut = EvaluationTable(out, ("t_f", "speed_scale"), run.problem.fingerprint)
    cut.records = run.records[:5]  # what the file held when the run was interrupted
    cut.write()
    with pytest.raises(OptimizeError, match="already holds an optimisation run.*--resume"):
        optimize(run.problem, out, budget=BUDGET, progress=False)
    second = optimize(run.problem, out, budget=BUDGET, resume=True, progress=False)
    assert second.evaluated == BUDGET - 5
    same_rows(second.records, run.records, ("t_f", "speed_scale"))
    assert second.best.eval_id == run.best.eval_id
    # resumed again with nothing left to do: no evaluation
    third = optimize(run.problem, out, budget=BUDGET, resume=True, progress=False)
    assert third.evaluated == 0 and len(read_evaluations(out)) == BUDGET


def test_resume_refuses_another_problem(run: OptimizeResult, tmp_path: Path) -> None:
    """--resume on the directory of another problem (other bounds) is refused, naming both fingerprints."""
    out = tmp_path / "copy"
    shutil.copytree(run.out_dir, out)
    other = problem(variables={"t_f": [0.45, 0.56], "speed_scale": [0.9, 1.15]})
    with pytest.raises(OptimizeError, match=r"holds a run of another problem \(fingerprint"):
        optimize(other, out, resume=True, progress=False)


def test_outputs_of_the_best(run: OptimizeResult) -> None:
    """write_report: report.md side by side, convergence PNG, the best in every export format, its
    simulated blow (whose nail depth is the objective) and the Rerun recording."""
    from impactlog.design.export import OUTPUTS
    from impactlog.store import Trial

    files = write_report(run)
    assert files.notes == []  # the initial and the best evaluated again give the table's numbers
    text = files.report.read_text()
    for label in (
        "head speed before contact",
        "impulse [N s]",
        "nail depth [mm]",
        "simulated ZMP margin",
        "peak joint torque",
    ):
        assert label in text
    assert f"best: evaluation #{run.best.eval_id}" in text
    assert (run.out_dir / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stem = run.out_dir / "best" / f"{run.problem.task.name}_best"
    expected = {"trial": ".trial", "hrpsys-seq": ".pos", "choreonoid-seq": ".seq", "ros2-mcap": ".mcap", "rrd": ".rrd"}
    assert set(expected) == set(OUTPUTS)
    for ext in expected.values():
        assert stem.with_name(stem.name + ext).exists(), ext
    sim = Trial.load(run.out_dir / "best_blow.trial")
    assert float(np.max(sim["nail_depth"].values)) == run.best.evaluation.objective
    assert (run.out_dir / "best_blow.rrd").stat().st_size > 100_000
    from rerun.chunk import RrdReader

    reader = RrdReader(run.out_dir / "best_blow.rrd")  # one layout, sent after the data: with y ranges
    (store,) = reader.blueprints()
    axes = [c for c in reader.stream(store=store) if c.entity_path.endswith("/ScalarAxis")]
    assert len(axes) >= 9  # the tracking errors, joints per limb and the tool speed of the compare layout
    # the best blow (the simulated robot) and the initial design as the ghost, both moving
    roots = {c.entity_path.split("/")[1] for c in reader.stream() if c.entity_path.count("/") > 3}
    assert {"measured", "designed"} <= roots, roots


def test_infeasible_bounds_are_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Bounds where every design is infeasible end in a one-line error with the reasons, never a 'best'."""
    task = tmp_path / "fast.toml"
    extra = (
        "\n[optimize]\nbudget = 4\npopulation = 3\n[optimize.variables]\n"
        "t_f = [0.45, 0.55]\nspeed_scale = [2.5, 3.0]\n[optimize.constraints]\nself_collision = false\n"
    )
    task.write_text(NAILING.read_text() + extra)
    out = tmp_path / "out"
    assert main(["optimize", str(task), "-o", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(
        "impactlog: error: no feasible design in 4 evaluation(s) with t_f in [0.45, 0.55], speed_scale in [2.5, 3]:"
    )
    assert "3x the designer refused the task" in err and "widen or move the bounds" in err
    df = read_evaluations(out)
    assert len(df) == 4 and not df["feasible"][1:].any()
    assert df["reason"][1:].str.contains("no start angle inside its limits makes the impact profile feasible").all()
    assert not (out / "report.md").exists()


def test_bad_optimize_table_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown variable in the task's [optimize] table is a one-line error naming the key and the file."""
    task = tmp_path / "bad.toml"
    task.write_text(NAILING.read_text() + "\n[optimize.variables]\nt_f = [0.4, 0.6]\nspeed = [0.9, 1.1]\n")
    assert main(["optimize", str(task), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("impactlog: error: task key 'optimize.variables.speed': unknown key; valid keys in ")
    assert err.rstrip().endswith(str(task))


def test_dask_local_cluster_gives_the_jobs_1_evaluations(run: OptimizeResult, tmp_path: Path) -> None:
    """On a LocalCluster (a worker process), reached by its address, the run has the same evaluations
    (variables, objective, constraint values, reasons) as in this process (the first 5 of `run`), for the same seed."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with DaskExecutor(cl.scheduler_address) as ex:
            res = optimize(problem(), tmp_path / "dask", budget=SHORT, executor=ex, progress=False)
    assert res.executor.startswith("Dask cluster tcp://")
    same_rows(res.records, run.records[:SHORT], ("t_f", "speed_scale"))
    workers = {r.evaluation.worker.rsplit(":", 1)[1] for r in res.records if r.kind == "cma"}
    assert str(os.getpid()) not in workers  # the candidates ran on the cluster's workers


def test_local_processes_give_the_jobs_1_evaluations(run: OptimizeResult, tmp_path: Path) -> None:
    """--jobs 2 (two processes forked from this one, its Evaluator built) gives the same evaluations as --jobs 1."""
    with ProcessExecutor(2) as ex:
        assert ex.start_method == "fork"
        res = optimize(problem(), tmp_path / "jobs2", budget=SHORT, executor=ex, progress=False)
    same_rows(res.records, run.records[:SHORT], ("t_f", "speed_scale"))
    workers = {r.evaluation.worker.rsplit(":", 1)[1] for r in res.records if r.kind == "cma"}
    assert str(os.getpid()) not in workers and 1 <= len(workers) <= 2


def test_start_method_must_exist() -> None:
    """An unknown start method for the --jobs workers is refused, naming the ones there are."""
    with pytest.raises(OptimizeError, match=r"start method 'threads' is not available here \(.*fork"):
        ProcessExecutor(2, start_method="threads")


def test_stabilizer_gains_reach_the_simulation() -> None:
    """Two candidates that differ only in a stabilizer gain share one design (not designed again) and are
    simulated with their own gains: the simulator logs them, and the stabilizer acts differently."""
    from impactlog.optimize import Evaluator
    from impactlog.simulate import STABILIZER

    spec = parse_spec(
        {**SPEC, "variables": {"speed_scale": [0.9, 1.15], "stabilizer_ankle_damping_nms_per_rad": [50.0, 400.0]}}
    )
    ev = Evaluator(Problem(load_task(EXAMPLE), spec, "gains"))
    soft = ev.run({"speed_scale": 1.0, "stabilizer_ankle_damping_nms_per_rad": 50.0})
    stiff = ev.run({"speed_scale": 1.0, "stabilizer_ankle_damping_nms_per_rad": 400.0})
    assert soft.design is not None and soft.design is stiff.design
    states = []
    for out, damping in ((soft, 50.0), (stiff, 400.0)):
        assert out.simulated is not None, out.evaluation.reason
        assert out.evaluation.applied["stabilizer_ankle_damping_nms_per_rad"] == damping
        st = out.simulated[STABILIZER]
        assert st.attrs["gains"]["ankle_damping_nms_per_rad"] == damping
        assert st.attrs["gains"]["k_dcm"] == 2.0  # the others keep the stabilizer's defaults
        states.append(st.values)
    # the ankle damping control integrates (tau - tau_ref) / D: 8x the damping, a smaller sole rotation
    sole = [i for i, c in enumerate(soft.simulated[STABILIZER].columns) if c.endswith("_dpitch") and i >= 4]
    peak_soft, peak_stiff = (float(np.abs(s[:, sole]).max()) for s in states)
    assert peak_stiff < 0.5 * peak_soft
