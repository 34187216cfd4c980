"""``impactlog catalog build|query|plot``: every trial and impact of a lab's archive in one table."""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import datetime
from typing import Any

from impactlog.commands import analyze
from impactlog.commands.common import add_clock_option, add_input_options


def run_build(args: argparse.Namespace) -> int:
    """Build (or update) the catalog and print what was done; errors of sources are listed, not fatal."""
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s)
    from impactlog.catalog import BuildOptions, build_catalog

    opts = BuildOptions(
        jobs=args.jobs, cluster=args.cluster, analysis=analyze.source_options(args), store_trials=not args.no_store
    )

    # tqdm (~0.1 s) only for a build
    from tqdm import tqdm

    bar = tqdm(desc="catalog", unit="source", leave=False, disable=None)  # stderr; off when not a terminal

    def progress(done: int, total: int, rec: dict[str, Any]) -> None:
        bar.total = total
        bar.update(done - bar.n)
        if args.verbose:
            bar.write(f"[{done}/{total}] {rec['status']}: {rec['source']}", file=sys.stderr)

    try:
        res = build_catalog(args.dirs, args.output, opts, progress=progress)
    finally:
        bar.close()
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s)
    from impactlog.catalog import query

    for row in query(res.catalog, "SELECT source, stage, message FROM errors ORDER BY source").to_pylist():
        print(f"  error ({row['stage']}): {row['message']} [{row['source']}]", file=sys.stderr)
    where = f"on {args.cluster}" if args.cluster else f"with {args.jobs} job{'s' if args.jobs != 1 else ''}"
    print(
        f"catalog {res.catalog}: {res.sources} sources ({len(res.redone)} converted and analysed, {res.reused} "
        f"unchanged{f', {len(res.rehashed)} touched but identical' if res.rehashed else ''}), {res.trials} trials, "
        f"{res.impacts} impacts, {res.errors} errors; {res.elapsed_s:.1f} s {where}"
    )
    return 1 if args.strict and res.errors else 0


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, datetime):
        return v.isoformat()
    if isinstance(v, list):
        return [_plain(x) for x in v]
    return v


def run_query(args: argparse.Namespace) -> int:
    """Run one SQL statement over the catalog; print a table, JSON rows or CSV."""
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s)
    from impactlog.catalog import query

    tab = query(args.catalog, args.sql)
    rows = [{k: _plain(v) for k, v in r.items()} for r in tab.to_pylist()]
    if args.json:
        print(json.dumps(rows, indent=2, allow_nan=False))
        return 0
    # the library when the command runs, not for `--help`: pandas (~1.3 s)
    import pandas as pd

    df = pd.DataFrame(rows, columns=tab.column_names)
    for c in df.columns:  # lists (ZMP points, signal names) as JSON text in a CSV cell
        if df[c].map(lambda v: isinstance(v, list)).any():
            df[c] = df[c].map(lambda v: json.dumps(v) if isinstance(v, list) else v)
    if args.csv:
        df.to_csv(sys.stdout, index=False)
    elif df.empty:
        print(f"(no rows; columns: {', '.join(tab.column_names)})")
    else:
        with pd.option_context("display.max_columns", None, "display.width", 250, "display.max_colwidth", 60):
            print(df.to_string(index=False))
    return 0


def run_plot(args: argparse.Namespace) -> int:
    """Write the scatter PNG and say how many points each group has."""
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s)
    from impactlog.catalog import scatter

    out = args.output or f"{args.y}_vs_{args.x}.png".replace("/", "_").replace(" ", "")
    res = scatter(args.catalog, args.x, args.y, out, by=args.by or None, where=args.where)
    groups = ", ".join(f"{k} {v}" for k, v in res.groups.items()) or "no points"
    skipped = f"; {res.skipped} impacts without a value left out" if res.skipped else ""
    print(f"wrote {res.path} ({groups}{skipped})")
    return 0


def run_publish(args: argparse.Namespace) -> int:
    """Copy the datasets and the manifest to a URI (object storage) or another directory."""
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s)
    from impactlog.catalog import publish

    written = publish(args.catalog, args.destination)
    print(f"published {args.catalog} to {args.destination}: {len(written)} files (query it there with the same SQL)")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog catalog`` (its parser, help line and description: ``impactlog.cli``)."""
    cs = p.add_subparsers(dest="catalog_command", metavar="ACTION", required=True)

    b = cs.add_parser("build", help="find, convert and analyse every log under DIR... (only what changed)")
    b.add_argument("dirs", nargs="+", metavar="DIR")
    b.add_argument("-o", "--output", required=True, metavar="CATALOG", help="catalog directory (created or updated)")
    b.add_argument("--jobs", "-j", type=int, default=1, metavar="J", help="local worker processes (default 1)")
    b.add_argument(
        "--cluster", metavar="ADDRESS", help="run on a Dask scheduler (tcp://host:8786); workers share the paths"
    )
    b.add_argument("--no-store", action="store_true", help="do not keep converted trials in CATALOG/store/")
    b.add_argument("--strict", action="store_true", help="exit 1 when any source failed (they are listed either way)")
    b.add_argument("--verbose", "-v", action="store_true", help="one line per source as it is done")
    b.add_argument("--sensor", default=None, help="F/T sensor (default: rhsensor, lhsensor, or the only wrench)")
    b.add_argument("--tool", default=None, help="robot tool whose speed is measured (default: the robot's first)")
    b.add_argument("--tool-mass", type=float, metavar="KG", default=None, help="tool mass for the energies [kg]")
    b.add_argument("--min-force", type=float, metavar="N", default=None, help="smallest peak force of an impact [N]")
    b.add_argument("--no-direction-check", action="store_true", help="as `impactlog analyze --no-direction-check`")
    b.add_argument("--no-robot", action="store_true", help="do not use a robot model (force and ZMP signal only)")
    add_input_options(b)
    add_clock_option(b)
    b.set_defaults(func=run_build)

    q = cs.add_parser("query", help="run SQL over the views trials, impacts, errors (DuckDB)")
    q.add_argument("catalog", metavar="CATALOG", help="catalog directory or URI (s3://bucket/path, ...)")
    q.add_argument("sql", metavar="SQL")
    fmt = q.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="rows as a JSON list of objects")
    fmt.add_argument("--csv", action="store_true", help="rows as CSV (lists as JSON text)")
    q.set_defaults(func=run_query)

    pl = cs.add_parser("plot", help="PNG scatter of two impact metrics, coloured by a column (default role)")
    pl.add_argument("catalog", metavar="CATALOG")
    pl.add_argument("x", metavar="X", help="impact column or SQL expression (e.g. tool_speed_before_mps)")
    pl.add_argument("y", metavar="Y", help="impact column or SQL expression (e.g. peak_force_n)")
    pl.add_argument("--by", default="role", help="column that colours the points (default role; '' for none)")
    pl.add_argument("--where", metavar="SQL", help="condition on the impacts (i.) and trials (t.)")
    pl.add_argument("-o", "--output", metavar="PNG", help="output file (default Y_vs_X.png)")
    pl.set_defaults(func=run_plot)

    pu = cs.add_parser("publish", help="copy the datasets to object storage (s3://, gs://, file://, fsspec URIs)")
    pu.add_argument("catalog", metavar="CATALOG")
    pu.add_argument("destination", metavar="URI")
    pu.set_defaults(func=run_publish)
