"""The evaluations table: one row per evaluation, in ``DIR/evaluations.parquet``.

Every finished evaluation is appended at once (the file is rewritten under a temporary name and
renamed, so a crash leaves the previous table whole), which is what ``--resume`` continues from.
pandas, DuckDB or Polars read it directly (``pd.read_parquet("DIR/evaluations.parquet")``,
``SELECT * FROM 'DIR/evaluations.parquet' WHERE feasible ORDER BY objective DESC``).

Columns:

| column | type | meaning |
|---|---|---|
| ``eval_id`` | int64 | 1-based evaluation number (the initial design is 1) |
| ``generation``, ``candidate`` | int64 | CMA-ES generation (-1: the initial design) and index in it |
| ``kind`` | string | ``initial`` or ``cma`` |
| ``var_<name>`` | float64 | each variable as proposed (its unit: ``variables.VARIABLES``) |
| ``applied_<name>`` | float64 | the value the task got (``t_f`` on the sample grid...) |
| ``objective`` | float64 | the weighted sum (NaN: not measured) |
| ``feasible`` | bool | every constraint holds |
| ``violation`` | float64 | 0 when feasible, normalised total, inf when it could not be measured |
| ``stage`` | string | ``design``, ``simulation``, ``analysis`` or ``done`` |
| ``reason`` | string | why it is infeasible (empty when feasible) |
| ``m_<metric>`` | float64 | the metrics (``spec.METRICS``, ``evaluation.EXTRA_METRICS``; SI units) |
| ``c_<check>`` | float64 | each constraint's measured value (``constraints.COLUMNS``; NaN: not checked) |
| ``wall_s``, ``cpu_s`` | float64 | time of the evaluation [s] |
| ``worker`` | string | host:pid that ran it |
| ``finished_at`` | timestamp[us, UTC] | when it finished |

The file's schema metadata holds the run's fingerprint and the variables' order.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from impactlog.errors import OptimizeError
from impactlog.optimize.constraints import COLUMNS as CHECKS
from impactlog.optimize.evaluation import EXTRA_METRICS, Evaluation
from impactlog.optimize.spec import METRICS

TABLE_NAME = "evaluations.parquet"
KINDS = ("initial", "cma")


@dataclass(frozen=True)
class Record:
    """One row: an evaluation and where it belongs in the run.

    Attributes:
        eval_id: 1-based evaluation number.
        generation: CMA-ES generation (-1: the initial design).
        candidate: index in the generation.
        kind: ``initial`` or ``cma``.
        evaluation: the numbers.
        finished_at_s: when it finished (Unix time [s]).
    """

    eval_id: int
    generation: int
    candidate: int
    kind: str
    evaluation: Evaluation
    finished_at_s: float


def _schema(names: Sequence[str]) -> Any:

    f = [
        pa.field("eval_id", pa.int64()),
        pa.field("generation", pa.int64()),
        pa.field("candidate", pa.int64()),
        pa.field("kind", pa.string()),
    ]
    f += [pa.field(f"var_{n}", pa.float64()) for n in names]
    f += [pa.field(f"applied_{n}", pa.float64()) for n in names]
    f += [
        pa.field("objective", pa.float64()),
        pa.field("feasible", pa.bool_()),
        pa.field("violation", pa.float64()),
        pa.field("stage", pa.string()),
        pa.field("reason", pa.string()),
    ]
    f += [pa.field(f"m_{m}", pa.float64()) for m in (*METRICS, *EXTRA_METRICS)]
    f += [pa.field(f"c_{c}", pa.float64()) for c in CHECKS]
    f += [
        pa.field("wall_s", pa.float64()),
        pa.field("cpu_s", pa.float64()),
        pa.field("worker", pa.string()),
        pa.field("finished_at", pa.timestamp("us", tz="UTC")),
    ]
    return pa.schema(f)


class EvaluationTable:
    """The table of one run, kept in memory and rewritten on every append.

    Args:
        out_dir: the run's directory (created).
        names: the variables, in order.
        fingerprint: the run's fingerprint (``spec.fingerprint``), kept in the file's metadata.
    """

    def __init__(self, out_dir: str | os.PathLike[str], names: Sequence[str], fingerprint: str) -> None:
        self.path = Path(out_dir) / TABLE_NAME
        self.names = tuple(names)
        self.fingerprint = fingerprint
        self.records: list[Record] = []

    def exists(self) -> bool:
        """The file is there."""
        return self.path.exists()

    def load(self) -> list[Record]:
        """Read the file (it must be this run's: same fingerprint and variables).

        Raises:
            OptimizeError: damaged file, or a table of another run (names the file).
        """
        # pyarrow.parquet: ~0.04 CPU-s after this module (load 10), only to read or write the table
        import pyarrow.parquet as pq

        try:
            tab = pq.read_table(self.path)
        except (OSError, ValueError) as exc:
            raise OptimizeError(f"cannot read the evaluations table ({exc}): {self.path}") from exc
        meta = {k.decode(): v.decode() for k, v in (tab.schema.metadata or {}).items()}
        found = meta.get("impactlog.fingerprint", "")
        if found != self.fingerprint:
            raise OptimizeError(
                f"the evaluations table belongs to another problem (fingerprint {found or 'none'}, this task and "
                f"[optimize] table: {self.fingerprint}): the task or its [optimize] table changed since; use "
                f"another -o DIR: {self.path}"
            )
        want = _schema(self.names)
        if tab.schema.remove_metadata() != want:
            raise OptimizeError(
                f"the evaluations table has other columns than this run writes (variables "
                f"{meta.get('impactlog.variables', '?')}, expected {', '.join(self.names)}): {self.path}"
            )
        self.records = [record_of(r, self.names) for r in tab.to_pylist()]
        return self.records

    def append(self, rec: Record) -> None:
        """Add a row and rewrite the file (atomically)."""
        self.records.append(rec)
        self.write()

    def write(self) -> Path:
        """Write every record, sorted by ``eval_id``, under a temporary name, then rename."""
        # pyarrow.parquet: ~0.04 CPU-s after this module (load 2), only to read or write the table
        import pyarrow.parquet as pq

        self.path.parent.mkdir(parents=True, exist_ok=True)
        rows = [row_of(r, self.names) for r in sorted(self.records, key=lambda r: r.eval_id)]
        schema = _schema(self.names).with_metadata(
            {
                "impactlog.fingerprint": self.fingerprint,
                "impactlog.variables": json.dumps(list(self.names)),
            }
        )
        tab = pa.Table.from_pylist(rows, schema=schema)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.part")
        try:
            pq.write_table(tab, tmp)
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return self.path


def row_of(r: Record, names: Sequence[str]) -> dict[str, Any]:
    """The table row of a record."""

    e = r.evaluation
    row: dict[str, Any] = {"eval_id": r.eval_id, "generation": r.generation, "candidate": r.candidate, "kind": r.kind}
    row.update({f"var_{n}": float(e.values.get(n, math.nan)) for n in names})
    row.update({f"applied_{n}": float(e.applied.get(n, math.nan)) for n in names})
    row.update(
        {
            "objective": float(e.objective),
            "feasible": bool(e.feasible),
            "violation": float(e.violation),
            "stage": e.stage,
            "reason": e.reason,
        }
    )
    row.update({f"m_{m}": float(e.metrics.get(m, math.nan)) for m in (*METRICS, *EXTRA_METRICS)})
    row.update({f"c_{c}": float(e.checks.get(c, math.nan)) for c in CHECKS})
    row.update(
        {
            "wall_s": float(e.wall_s),
            "cpu_s": float(e.cpu_s),
            "worker": e.worker,
            "finished_at": dt.datetime.fromtimestamp(r.finished_at_s, tz=dt.UTC),
        }
    )
    return row


def record_of(row: dict[str, Any], names: Sequence[str]) -> Record:
    """The record of a table row (the inverse of ``row_of``; checks the row's types)."""
    try:
        ev = Evaluation(
            values={n: float(row[f"var_{n}"]) for n in names},
            applied={n: float(row[f"applied_{n}"]) for n in names if not np.isnan(row[f"applied_{n}"])},
            feasible=bool(row["feasible"]),
            reason=str(row["reason"]),
            stage=str(row["stage"]),
            objective=float(row["objective"]),
            metrics={m: float(row[f"m_{m}"]) for m in (*METRICS, *EXTRA_METRICS)},
            checks={c: float(row[f"c_{c}"]) for c in CHECKS if not np.isnan(row[f"c_{c}"])},
            violation=float(row["violation"]),
            wall_s=float(row["wall_s"]),
            cpu_s=float(row["cpu_s"]),
            worker=str(row["worker"]),
        )
        kind = str(row["kind"])
        if kind not in KINDS:
            raise ValueError(f"kind {kind!r}")
        return Record(
            int(row["eval_id"]),
            int(row["generation"]),
            int(row["candidate"]),
            kind,
            ev,
            row["finished_at"].timestamp(),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise OptimizeError(f"damaged evaluations table row {row.get('eval_id', '?')}: {exc}") from exc


def read_evaluations(out_dir: str | os.PathLike[str]) -> Any:
    """The table of a run as a pandas DataFrame (sorted by ``eval_id``)."""
    # pandas: ~0.31 CPU-s after this module (load 10), only for read_evaluations
    import pandas as pd

    p = Path(out_dir)
    p = p / TABLE_NAME if p.is_dir() else p
    if not p.exists():
        raise OptimizeError(f"no evaluations table: {p}")
    return pd.read_parquet(p).sort_values("eval_id", ignore_index=True)
