"""Building a catalog: every source found, converted to a trial and analysed (only what changed), then
the datasets written.

``build_catalog(["logs/"], "catalog")`` walks the roots (:mod:`impactlog.catalog.sources`), reuses the
cached rows of each source whose files did not change (:mod:`impactlog.catalog.cache`), and runs the
others, in this process, a local pool (``jobs``) or on a Dask cluster (``cluster``), through
:func:`process_source`: ``parsers.read``, a stored copy of the trial, and
``impactlog.analysis.analyze_source`` (the function behind ``impactlog analyze --json``). One bad
source never stops the build: its error becomes a row of the ``errors`` dataset.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import impactlog.parsers as parsers
from impactlog.analysis.source import SourceOptions, analyze_source
from impactlog.catalog.cache import (
    CACHE_DIR,
    FileStamp,
    hashed,
    load_record,
    same_content,
    same_stat,
    save_record,
    stamps_from_json,
    stamps_to_json,
    stat_files,
)
from impactlog.catalog.datasets import DATASETS, table, write_datasets
from impactlog.catalog.sources import Source, discover
from impactlog.cluster import cluster_client, map_unordered
from impactlog.errors import CatalogError, ImpactlogError
from impactlog.names import WRENCH_PREFIX

STORE_DIR = "store"


@dataclass(frozen=True)
class BuildOptions:
    """How a catalog is built.

    Args:
        jobs: local worker processes (1: this process).
        cluster: a Dask scheduler address to run on instead (``tcp://host:8786``); its workers must see
            the sources and the catalog at the same paths (a shared file system).
        analysis: how each source is read and analysed (``impactlog analyze``'s options).
        store_trials: keep each converted trial under ``CATALOG/store/<id>`` (saved trials are not copied).
    """

    jobs: int = 1
    cluster: str | None = None
    analysis: SourceOptions = field(default_factory=SourceOptions)
    store_trials: bool = True


@dataclass(frozen=True)
class BuildResult:
    """What a build did.

    Args:
        catalog: the catalog directory.
        sources: sources found.
        redone: paths of the sources converted and analysed this time.
        reused: sources whose cached rows were kept (unchanged size and time, or unchanged content).
        rehashed: paths whose size or time changed but whose content hash did not (not redone).
        trials, impacts, errors: rows of the three datasets.
        elapsed_s: wall time of the build [s].
    """

    catalog: Path
    sources: int
    redone: tuple[str, ...]
    reused: int
    rehashed: tuple[str, ...]
    trials: int
    impacts: int
    errors: int
    elapsed_s: float


@dataclass(frozen=True)
class Task:
    """One source to (re)do, as sent to a worker."""

    source: Source
    source_id: str
    catalog: str
    options: SourceOptions
    store_trials: bool
    stamps: tuple[FileStamp, ...]
    previous: tuple[FileStamp, ...] | None


def source_id(path: str) -> str:
    """The stable id of a source: 16 hex digits of the SHA-1 of its absolute path."""
    return hashlib.sha1(os.path.abspath(path).encode()).hexdigest()[:16]


def _error(src: Source, stage: str, exc: BaseException) -> dict[str, Any]:
    kind = type(exc).__name__
    msg = str(exc) if isinstance(exc, ImpactlogError) else f"{kind}: {exc}"
    return {"source": src.path, "format": src.format, "stage": stage, "kind": kind, "message": msg}


def process_source(task: Task) -> dict[str, Any]:
    """Convert and analyse one source (runs on a worker); its cache record, failures included.

    Returns ``{"status": "same"}`` with the stamps when the content hash shows it did not change.
    """
    t0 = time.perf_counter()
    src, o = task.source, task.options
    stamps = hashed(task.stamps)
    base: dict[str, Any] = {
        "source": src.path,
        "format": src.format,
        "source_id": task.source_id,
        "stamps": stamps_to_json(stamps),
        "analysis": dict(vars(o)),  # a source is reused only under the same options (--clock, --robot...)
    }
    if task.previous is not None and same_content(task.previous, stamps):
        return {**base, "status": "same"}
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        try:
            trial = parsers.read(
                src.path, format=src.format, robot=o.robot, lenient=o.lenient, clock=o.clock_for(src.format)
            )
        except Exception as exc:  # one bad source never stops the build: its error is a row
            return {**base, "status": "error", "trial": None, "impacts": [], "errors": [_error(src, "read", exc)]}
        trial_path = str(Path(src.path).resolve())
        if task.store_trials and src.format != "trial":
            out = Path(task.catalog) / STORE_DIR / task.source_id
            try:
                trial.save(out)
                trial_path = str(out.resolve())
            except Exception as exc:
                return {**base, "status": "error", "trial": None, "impacts": [], "errors": [_error(src, "store", exc)]}
        errors: list[dict[str, Any]] = []
        report: dict[str, Any] | None = None
        if not any(s.name.startswith(WRENCH_PREFIX) for s in trial):  # a designed motion, a pattern: no F/T
            caught.append("not analysed: no wrench signal (wrench/<sensor>) to find impacts in")
        else:
            try:
                report = analyze_source(src.path, o, trial=trial)[0].to_dict()
            except Exception as exc:  # the trial is catalogued; its analysis failure is a row too
                errors.append(_error(src, "analyze", exc))
        caught += [f"{m.category.__name__}: {m.message}" for m in w]
    row = {
        "trial_id": task.source_id,
        "source": src.path,
        "format": src.format,
        "robot": trial.robot,
        "role": trial.role,
        "start_time": trial.start_ns,
        "duration_s": trial.duration_s if len(trial) else None,
        "signals": sorted(s.name for s in trial),
        "notes": list(trial.notes),
        "n_impacts": None if report is None else report["n_impacts"],
        "n_rejected": None if report is None else len(report["rejected"]),
        "sensor": None if report is None else report["sensor"],
        "analysis_notes": ([] if report is None else list(report["notes"])) + caught,
        "trial_path": trial_path,
        "files": list(src.files),
        "bytes": sum(max(s.size, 0) for s in stamps),
    }
    impacts = []
    if report is not None:
        for imp in report["impacts"]:
            extra = {k: report[k] for k in ("robot", "sensor", "force_frame", "tool", "tool_mass_kg")}
            extra |= {"speed_source": report["speed_source"], "zmp_source": report["zmp_source"]}
            impacts.append(
                {
                    "trial_id": task.source_id,
                    "blow": imp["index"],
                    "source": src.path,
                    "role": trial.role,
                    **extra,
                    **imp,
                }
            )
    return {
        **base,
        "status": "ok" if not errors else "error",
        "trial": row,
        "impacts": impacts,
        "errors": errors,
        "elapsed_s": time.perf_counter() - t0,
    }


def _forget(catalog: Path, keep: set[str]) -> None:
    """Drop the cache records and stored trials of sources that are gone."""
    for p in (catalog / CACHE_DIR).glob("*.json") if (catalog / CACHE_DIR).is_dir() else ():
        if p.stem not in keep:
            p.unlink(missing_ok=True)
            shutil.rmtree(catalog / STORE_DIR / p.stem, ignore_errors=True)


def build_catalog(
    roots: Sequence[str | os.PathLike[str]],
    catalog: str | os.PathLike[str],
    options: BuildOptions | None = None,
    *,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> BuildResult:
    """Find every log under ``roots`` and (re)build the catalog's datasets in ``catalog``.

    Args:
        roots: directories (or single logs) to walk.
        catalog: the catalog directory (created; never walked into as a source).
        options: jobs, cluster, analysis options.
        progress: called as ``progress(done, to_do, record)`` after each source that was (re)done.

    Raises:
        CatalogError: a missing root, a catalog directory that cannot be written.
        ClusterError: the cluster cannot be reached.
    """
    t0 = time.perf_counter()
    o = options or BuildOptions()
    if o.jobs < 1:
        raise CatalogError(f"the number of worker processes must be at least 1, got --jobs {o.jobs}")
    out = Path(catalog)
    if out.exists() and not out.is_dir():
        raise CatalogError(f"the catalog must be a directory, found a file: {out}")
    out_real = out.resolve()
    sources = [s for s in discover(roots) if not Path(s.path).resolve().is_relative_to(out_real)]
    records: dict[str, dict[str, Any]] = {}
    tasks: list[Task] = []
    for src in sources:
        sid = source_id(src.path)
        stamps = stat_files(src.files)
        rec = load_record(out, sid)
        if rec is not None and rec.get("analysis") != dict(vars(o.analysis)):
            rec = None  # read and analysed with other options: done again
        prev = stamps_from_json(rec["stamps"]) if rec else None
        if rec is not None and prev is not None and same_stat(prev, stamps):
            records[sid] = rec
        else:
            tasks.append(Task(src, sid, str(out), o.analysis, o.store_trials, stamps, prev))
    redone: list[str] = []
    rehashed: list[str] = []

    def collect(results: Any) -> None:
        for done, (i, res) in enumerate(results, start=1):
            sid = tasks[i].source_id
            if res["status"] == "same":
                old = load_record(out, sid) or {}
                res = {**old, "stamps": res["stamps"]}
                rehashed.append(tasks[i].source.path)
            else:
                redone.append(tasks[i].source.path)
            save_record(out, sid, res)
            records[sid] = res
            if progress is not None:
                progress(done, len(tasks), res)

    if tasks:
        out.mkdir(parents=True, exist_ok=True)
        if o.cluster:
            with cluster_client(o.cluster) as client:
                collect(map_unordered(process_source, tasks, client=client))
        else:
            collect(map_unordered(process_source, tasks, jobs=o.jobs))
    _forget(out, set(records))
    ordered = [records[k] for k in sorted(records, key=lambda k: records[k]["source"])]
    rows: dict[str, list[dict[str, Any]]] = {name: [] for name in DATASETS}
    for rec in ordered:
        if rec.get("trial"):
            rows["trials"].append(rec["trial"])
        rows["impacts"] += rec.get("impacts", [])
        rows["errors"] += rec.get("errors", [])
    tables = {name: table(name, rows[name]) for name in DATASETS}
    manifest = {
        "roots": [str(r) for r in roots],
        "built_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "sources": len(sources),
        "counts": {name: tables[name].num_rows for name in DATASETS},
        "analysis": {k: v for k, v in vars(o.analysis).items()},
        "partitioning": {"trials": ["role"], "impacts": ["role"], "errors": []},
    }
    write_datasets(out, tables, manifest)
    return BuildResult(
        catalog=out,
        sources=len(sources),
        redone=tuple(sorted(redone)),
        reused=len(sources) - len(redone),
        rehashed=tuple(sorted(rehashed)),
        trials=tables["trials"].num_rows,
        impacts=tables["impacts"].num_rows,
        errors=tables["errors"].num_rows,
        elapsed_s=time.perf_counter() - t0,
    )
