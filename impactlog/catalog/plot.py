"""A scatter of two impact metrics over the whole catalog, one colour per group (matplotlib, Agg).

``scatter(catalog, "tool_speed_before_mps", "peak_force_n", "out.png", by="role")``: X and Y are
columns of ``impacts`` (or any SQL expression over it, such as ``zmp_margin_min_m * 1000``); ``by`` a
column of ``impacts`` or ``trials`` (joined on ``trial_id``) that colours the points.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impactlog.catalog.datasets import IMPACTS, TRIALS
from impactlog.catalog.query import query
from impactlog.errors import CatalogError

#: units of the metrics whose names carry them, for the axis labels
_UNITS = {"_mps": "m/s", "_n_per_s": "N/s", "_ns": "N s", "_n": "N", "_m": "m", "_s": "s", "_j": "J", "_kg": "kg"}


@dataclass(frozen=True)
class ScatterResult:
    """What was drawn: the PNG, the number of points per group, rows left out (a NULL X or Y)."""

    path: Path
    groups: dict[str, int]
    skipped: int


def _label(expr: str) -> str:
    for suffix, unit in _UNITS.items():
        if expr.endswith(suffix):
            return f"{expr} [{unit}]"
    return expr


def _column(expr: str, by: bool = False) -> str:
    """``expr`` qualified for the join: a bare trials-only column comes from ``t``, else from ``i``."""
    name = expr.strip()
    if name in IMPACTS.names:
        return f"i.{name}"
    if name in TRIALS.names:
        return f"t.{name}"
    if by and name.isidentifier():
        raise CatalogError(
            f"unknown column '{name}' to group by; impacts has: {', '.join(IMPACTS.names)}; "
            f"trials has: {', '.join(TRIALS.names)}"
        )
    return f"({expr})"


def scatter(
    catalog: str | os.PathLike[str],
    x: str,
    y: str,
    out: str | os.PathLike[str],
    *,
    by: str | None = "role",
    where: str | None = None,
    title: str | None = None,
) -> ScatterResult:
    """Write a PNG scatter of ``y`` against ``x`` over the catalog's impacts.

    Args:
        catalog: the catalog directory.
        x, y: impact columns or SQL expressions over them (units from the name's suffix).
        out: the PNG to write (its directory is created).
        by: the column that colours the points (None: one colour).
        where: an SQL condition selecting the impacts (``i.`` impacts, ``t.`` trials).
        title: the plot title (default: the catalog's name and the number of impacts).

    Raises:
        CatalogError: unknown columns, a non-numeric X or Y, or bad SQL.
    """
    import matplotlib  # here: 1.8 s of start-up (see analysis.plots._pyplot), for `catalog plot` only

    matplotlib.use("Agg")
    # pyplot with matplotlib above: `catalog plot` only
    import matplotlib.pyplot as plt

    g = _column(by, by=True) if by else "'all'"
    cond = f" WHERE {where}" if where else ""
    sql = (
        f"SELECT {_column(x)} AS x, {_column(y)} AS y, CAST({g} AS VARCHAR) AS g "
        f"FROM impacts i JOIN trials t USING (trial_id){cond}"
    )
    tab = query(catalog, sql)
    for axis, expr in (("x", x), ("y", y)):
        typ = tab.schema.field(axis).type
        if not (str(typ).startswith(("double", "float", "int", "uint", "decimal"))):
            raise CatalogError(f"the {axis} axis '{expr}' is not a number (its type is {typ}); pick a numeric column")
    xs = np.asarray(tab.column("x").to_numpy(zero_copy_only=False), dtype=float)
    ys = np.asarray(tab.column("y").to_numpy(zero_copy_only=False), dtype=float)
    gs = np.asarray([str(v) for v in tab.column("g").to_pylist()])
    ok = np.isfinite(xs) & np.isfinite(ys)
    fig, ax = plt.subplots(figsize=(7.0, 5.0), dpi=110)
    groups: dict[str, int] = {}
    for name in sorted(set(gs[ok].tolist())):
        m = ok & (gs == name)
        groups[name] = int(m.sum())
        ax.scatter(xs[m], ys[m], s=22, alpha=0.75, label=f"{name} ({groups[name]})")
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    ax.grid(True, alpha=0.3)
    if groups and by:
        ax.legend(title=by)
    ax.set_title(title or f"{Path(catalog).name}: {int(ok.sum())} impacts")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return ScatterResult(path=path, groups=groups, skipped=int((~ok).sum()))
