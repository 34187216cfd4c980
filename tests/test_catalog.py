"""Tests of impactlog.catalog: a mixed-format archive built, queried and compared with `analyze --json`."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from impactlog import parsers
from impactlog.catalog import BuildOptions, build_catalog, discover, publish, query, scatter
from impactlog.cli import main
from impactlog.cluster import cluster_client
from impactlog.errors import CatalogError
from impactlog.store import Signal, Trial

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
BLOW_1_NS = 2_600_000_000  # the first 2.6 s of the simulated sample hold its first blow (contact at 1.0 s)


def _first_blow(scale: float = 1.0, *, role: str = "simulated", start_ns: int | None = None) -> Trial:
    """The sample trial's first blow, its wrist force scaled by ``scale`` (a different blow, same motion)."""
    t = Trial.load(SAMPLES / "nailing_trial").window(0, BLOW_1_NS)
    keep = ["q", "dq", "base", "wrench/rfsensor", "wrench/lfsensor"]
    rh = t["wrench/rhsensor"]
    force = Signal.canonical("wrench/rhsensor", rh.t_ns, rh.values * scale, rh.columns, frame=rh.frame)
    return Trial(
        signals={**{n: t[n] for n in keep}, "wrench/rhsensor": force},
        role=role,
        robot="tetsu",
        start_ns=start_ns,
        notes=[f"first sample blow, force x{scale}"],
    )


def make_archive(root: Path) -> dict[str, str]:
    """A lab's tree of logs in six formats plus a damaged bag and files that are not logs; source -> format."""
    (root / "robot" / "2026-03").mkdir(parents=True)
    for f in (SAMPLES / "nailing_datalogger").glob("nailing.*"):
        shutil.copy(f, root / "robot" / "2026-03" / f.name)
    (root / "ros").mkdir()
    shutil.copy(SAMPLES / "nailing_mcap" / "nailing.mcap", root / "ros" / "nailing.mcap")
    _first_blow(1.3).save(root / "sim" / "blow_strong")
    parsers.write(_first_blow(0.8, role="measured", start_ns=1_767_000_000_000_000_000), root / "tables" / "blow.csv")
    parsers.write(Trial.load(SAMPLES / "nailing_design"), root / "designs" / "nailing.seq")
    for f in (SAMPLES / "nailing_pattern").glob("nailing.*"):
        shutil.copy(f, root / "designs" / f.name)
    (root / "damaged").mkdir()
    data = (SAMPLES / "nailing_mcap" / "nailing.mcap").read_bytes()
    (root / "damaged" / "cut.mcap").write_bytes(data[: len(data) // 3])  # a bag cut short (disk full)
    (root / "robot" / "README.md").write_text("run log of March\n")
    (root / "robot" / ".hidden").write_text("x")
    return {
        str(root / "robot" / "2026-03" / "nailing"): "datalogger",
        str(root / "ros" / "nailing.mcap"): "ros2-mcap",
        str(root / "sim" / "blow_strong"): "trial",
        str(root / "tables" / "blow.csv"): "table",
        str(root / "designs" / "nailing.seq"): "choreonoid-seq",
        str(root / "designs" / "nailing"): "hrpsys-seq",
        str(root / "damaged" / "cut.mcap"): "ros2-mcap",
    }


@pytest.fixture(scope="module")
def archive(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, str]]:
    """The archive and its catalog, built once in this process."""
    root = tmp_path_factory.mktemp("archive")
    expected = make_archive(root)
    cat = root / "catalog"  # inside the tree: it must not catalog itself on a rebuild
    build_catalog([root], cat)
    return root, cat, expected


def _rows(cat: Path, sql: str) -> list[dict]:
    return query(cat, sql).to_pylist()


def test_discover_finds_one_source_per_log(archive: tuple[Path, Path, dict[str, str]]) -> None:
    """Every log of the tree is one source with its format; READMEs, hidden files and the catalog are not."""
    root, _, expected = archive
    assert {s.path: s.format for s in discover([root])} == expected
    dl = next(s for s in discover([root]) if s.format == "datalogger")
    assert len(dl.files) == 13 and all(Path(f).name.startswith("nailing.") for f in dl.files)


def test_counts_and_metrics_equal_analyze_json(
    archive: tuple[Path, Path, dict[str, str]], capsys: pytest.CaptureFixture[str]
) -> None:
    """Each log's impact rows hold exactly what `impactlog analyze LOG --json` prints for it."""
    root, cat, expected = archive
    trials = {r["source"]: r for r in _rows(cat, "SELECT * FROM trials")}
    assert set(trials) == set(expected) - {str(root / "damaged" / "cut.mcap")}
    analysed = [s for s in trials if trials[s]["n_impacts"] is not None]
    assert sorted(analysed) == sorted(
        str(root / p) for p in ("robot/2026-03/nailing", "ros/nailing.mcap", "sim/blow_strong", "tables/blow.csv")
    )
    assert _rows(cat, "SELECT count(*) AS n FROM impacts") == [{"n": 3 + 3 + 1 + 1}]
    for src in analysed:
        capsys.readouterr()
        assert main(["analyze", src, "--json"]) == 0
        ref = json.loads(capsys.readouterr().out)
        tid = trials[src]["trial_id"]
        rows = _rows(cat, f"SELECT * FROM impacts WHERE trial_id = '{tid}' ORDER BY blow")
        assert trials[src]["n_impacts"] == ref["n_impacts"] == len(rows) > 0
        assert trials[src]["n_rejected"] == len(ref["rejected"])
        for row, imp in zip(rows, ref["impacts"], strict=True):
            assert {k: row[k] for k in imp} == imp  # every metric, bit for bit (None where analyze says null)
            assert row["blow"] == imp["index"]
            assert {k: row[k] for k in ("robot", "sensor", "force_frame", "tool", "speed_source", "zmp_source")} == {
                k: ref[k] for k in ("robot", "sensor", "force_frame", "tool", "speed_source", "zmp_source")
            }
    strong = _rows(cat, f"SELECT peak_force_n FROM impacts WHERE source = '{root / 'sim' / 'blow_strong'}'")
    weak = _rows(cat, f"SELECT peak_force_n FROM impacts WHERE source = '{root / 'tables' / 'blow.csv'}'")
    assert strong[0]["peak_force_n"] / weak[0]["peak_force_n"] == pytest.approx(1.3 / 0.8, rel=1e-6)


def test_trials_rows_describe_each_trial(archive: tuple[Path, Path, dict[str, str]]) -> None:
    """A trial row has the log's format, role, robot, start time, duration and signals."""
    root, cat, _ = archive
    t = {r["source"]: r for r in _rows(cat, "SELECT * FROM trials")}
    csv = t[str(root / "tables" / "blow.csv")]
    assert (csv["format"], csv["role"], csv["robot"]) == ("table", "measured", "tetsu")
    assert int(csv["start_time"].timestamp()) == 1_767_000_000
    assert csv["duration_s"] == pytest.approx(2.595)
    assert "wrench/rhsensor" in csv["signals"]
    design = t[str(root / "designs" / "nailing.seq")]
    assert design["role"] == "designed" and design["n_impacts"] is None
    assert any("no wrench signal" in n for n in design["analysis_notes"])
    assert Trial.load(design["trial_path"]).identical(parsers.read(root / "designs" / "nailing.seq"))
    roles = _rows(cat, "SELECT role, count(*) AS n FROM trials GROUP BY role ORDER BY role")
    assert roles == [{"role": "designed", "n": 2}, {"role": "measured", "n": 2}, {"role": "simulated", "n": 2}]


def test_damaged_file_is_in_errors(archive: tuple[Path, Path, dict[str, str]]) -> None:
    """The cut bag is one row of `errors` (read stage, the parser's message naming it); the build went on."""
    root, cat, _ = archive
    errs = _rows(cat, "SELECT * FROM errors")
    assert len(errs) == 1
    e = errs[0]
    assert (e["source"], e["format"], e["stage"], e["kind"]) == (
        str(root / "damaged" / "cut.mcap"),
        "ros2-mcap",
        "read",
        "ParseError",
    )
    assert "cut.mcap" in e["message"]
    with pytest.raises(Exception) as exc:
        parsers.read(root / "damaged" / "cut.mcap")
    assert str(exc.value) == e["message"]


def test_datasets_are_partitioned_by_role(archive: tuple[Path, Path, dict[str, str]]) -> None:
    """trials/ and impacts/ are hive-partitioned Parquet that pyarrow reads without impactlog."""
    import pyarrow.dataset as ds

    _, cat, _ = archive
    assert sorted(p.name for p in (cat / "impacts").iterdir()) == ["role=measured", "role=simulated"]
    imp = ds.dataset(cat / "impacts", format="parquet", partitioning="hive").to_table()
    assert imp.num_rows == 8 and sorted(set(imp.column("role").to_pylist())) == ["measured", "simulated"]
    assert json.loads((cat / "catalog.json").read_text())["counts"] == {"trials": 6, "impacts": 8, "errors": 1}


def _small_tree(root: Path) -> None:
    parsers.write(_first_blow(1.0, role="measured"), root / "a.csv")
    parsers.write(_first_blow(1.1, role="measured"), root / "b.csv")
    _first_blow(0.9).save(root / "c")


def test_rebuild_redoes_only_the_changed_file(tmp_path: Path) -> None:
    """A second build redoes nothing; after one file changes, only it; a file touched with the same content, not."""
    _small_tree(tmp_path / "logs")
    cat = tmp_path / "cat"
    first = build_catalog([tmp_path / "logs"], cat)
    assert len(first.redone) == 3 and first.impacts == 3
    again = build_catalog([tmp_path / "logs"], cat)
    assert again.redone == () and again.reused == 3
    before = _rows(cat, "SELECT * FROM impacts ORDER BY source")
    parsers.write(_first_blow(1.5, role="measured"), tmp_path / "logs" / "b.csv")  # new content
    st = os.stat(tmp_path / "logs" / "a.csv")
    os.utime(tmp_path / "logs" / "a.csv", ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))  # touched only
    third = build_catalog([tmp_path / "logs"], cat)
    assert third.redone == (str(tmp_path / "logs" / "b.csv"),)
    assert third.rehashed == (str(tmp_path / "logs" / "a.csv"),)
    after = _rows(cat, "SELECT * FROM impacts ORDER BY source")
    assert [r for r in after if not r["source"].endswith("b.csv")] == [
        r for r in before if not r["source"].endswith("b.csv")
    ]
    b_old = next(r for r in before if r["source"].endswith("b.csv"))["peak_force_n"]
    b_new = next(r for r in after if r["source"].endswith("b.csv"))["peak_force_n"]
    assert b_new / b_old == pytest.approx(1.5 / 1.1, rel=1e-6)
    assert build_catalog([tmp_path / "logs"], cat).redone == ()  # the touched file's new time was remembered
    shutil.rmtree(tmp_path / "logs" / "c")
    gone = build_catalog([tmp_path / "logs"], cat)
    assert (gone.trials, gone.impacts) == (2, 2)
    assert len(list((cat / "cache").glob("*.json"))) == 2


def test_cluster_path_equals_local_path(tmp_path: Path) -> None:
    """A build on a Dask LocalCluster (by its scheduler address) and one in this process give the same datasets."""
    _small_tree(tmp_path / "logs")
    (tmp_path / "logs" / "broken.csv").write_text("t,wrench/rhsensor:fx\n0,1\n0.005,oops\n")
    local = build_catalog([tmp_path / "logs"], tmp_path / "local")
    with cluster_client(None, n_workers=1) as client:  # one worker process: tests/test_cluster.py runs two
        remote = build_catalog([tmp_path / "logs"], tmp_path / "remote", BuildOptions(cluster=client.scheduler.address))
    assert (remote.trials, remote.impacts, remote.errors) == (local.trials, local.impacts, local.errors) == (3, 3, 1)
    for name, cols in (("trials", "* EXCLUDE (trial_path)"), ("impacts", "*"), ("errors", "*")):
        sql = f"SELECT {cols} FROM {name} ORDER BY source"
        assert _rows(tmp_path / "remote", sql) == _rows(tmp_path / "local", sql)
    paths = _rows(tmp_path / "remote", "SELECT trial_path FROM trials WHERE format = 'table'")
    assert all(Path(p["trial_path"]).is_relative_to(tmp_path / "remote" / "store") for p in paths)


def test_plot_scatter_by_role(archive: tuple[Path, Path, dict[str, str]], tmp_path: Path) -> None:
    """The scatter has one group per role with the number of impacts the query counts."""
    _, cat, _ = archive
    res = scatter(cat, "tool_speed_before_mps", "peak_force_n", tmp_path / "p.png", by="role")
    counts = {r["role"]: r["n"] for r in _rows(cat, "SELECT role, count(*) AS n FROM impacts GROUP BY role")}
    assert res.groups == counts == {"measured": 4, "simulated": 4}
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(CatalogError, match=r"the x axis 'zmp_before_m' is not a number"):
        scatter(cat, "zmp_before_m", "peak_force_n", tmp_path / "q.png")
    with pytest.raises(CatalogError, match=r"unknown column 'rool' to group by; impacts has: trial_id, blow"):
        scatter(cat, "tool_speed_before_mps", "peak_force_n", tmp_path / "q.png", by="rool")


def test_query_errors_are_one_line(archive: tuple[Path, Path, dict[str, str]], tmp_path: Path) -> None:
    """Bad SQL, a directory that is not a catalog, --jobs 0, a missing root: a CatalogError saying what and where."""
    _, cat, _ = archive
    with pytest.raises(CatalogError, match=r'catalog query failed: .*"peak_froce_n".*; trials: trial_id'):
        query(cat, "SELECT peak_froce_n FROM impacts")
    with pytest.raises(CatalogError, match=r"not a catalog \(no catalog.json"):
        query(tmp_path, "SELECT 1")
    with pytest.raises(CatalogError, match=r"worker processes must be at least 1, got --jobs 0"):
        build_catalog([tmp_path], tmp_path / "c", BuildOptions(jobs=0))
    with pytest.raises(CatalogError, match=r"no such directory to catalog: .*nowhere"):
        build_catalog([tmp_path / "nowhere"], tmp_path / "c")


def test_cli_build_query_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`impactlog catalog build/query/plot` print a summary, JSON rows, CSV, and write the PNG."""
    _small_tree(tmp_path / "logs")
    cat = tmp_path / "cat"
    assert main(["catalog", "build", str(tmp_path / "logs"), "-o", str(cat)]) == 0
    out = capsys.readouterr().out
    assert "3 sources (3 converted and analysed, 0 unchanged), 3 trials, 3 impacts, 0 errors" in out
    sql = "SELECT blow, peak_force_n, zmp_before_m FROM impacts ORDER BY peak_force_n"
    assert main(["catalog", "query", str(cat), sql, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["blow"] for r in rows] == [1, 1, 1] and np.all(np.diff([r["peak_force_n"] for r in rows]) > 0)
    assert main(["catalog", "query", str(cat), sql, "--csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "blow,peak_force_n,zmp_before_m" and len(lines) == 4 and lines[1].endswith(']"')
    assert main(["catalog", "query", str(cat), "SELECT count(*) AS n FROM errors"]) == 0
    assert capsys.readouterr().out.split() == ["n", "0"]
    png = tmp_path / "s.png"
    assert main(["catalog", "plot", str(cat), "tool_speed_before_mps", "peak_force_n", "-o", str(png)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {png} (measured 2, simulated 1)"
    assert main(["catalog", "query", str(cat), "SELEC 1"]) == 1
    assert capsys.readouterr().err.startswith("impactlog: error: catalog query failed: Parser Error")


def test_publish_to_object_storage_and_query_it_there(
    archive: tuple[Path, Path, dict[str, str]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A catalog copied to an fsspec memory:// store and to a file:// URI answers the same SQL as the original."""
    _, cat, _ = archive
    written = publish(cat, "memory://lab/nailing")
    assert written[-1] == "/lab/nailing/catalog.json" and len(written) == 1 + 2 + 3 + 1  # errors, trials x3, impacts x2
    sql = "SELECT * FROM impacts ORDER BY source, blow"
    assert query("memory://lab/nailing", sql) == query(cat, sql)
    assert main(["catalog", "publish", str(cat), (tmp_path / "pub").as_uri()]) == 0
    assert "7 files" in capsys.readouterr().out
    assert query((tmp_path / "pub").as_uri(), "SELECT * FROM errors") == query(cat, "SELECT * FROM errors")
    assert not (tmp_path / "pub" / "cache").exists() and not (tmp_path / "pub" / "store").exists()
    with pytest.raises(CatalogError, match=r"not a catalog \(no catalog.json.*\): memory://lab/none"):
        query("memory://lab/none", "SELECT 1")


def test_select_blows_aligns_each_at_its_contact(archive: tuple[Path, Path, dict[str, str]]) -> None:
    """The blows an SQL condition selects, cut to -0.4..0.6 s around their contact, at most the limit."""
    from impactlog.catalog.blows import select_blows

    root, cat, _ = archive
    sel = select_blows(cat, "t.role = 'simulated'", limit=2)
    assert (sel.matched, len(sel.blows)) == (4, 2)  # the DataLogger set's 3 blows + the trial dir's 1, by source
    rows = _rows(cat, "SELECT source, blow, t_contact_s, t_peak_s, t_end_s FROM impacts WHERE role = 'simulated' "
                 "ORDER BY source, blow")[:2]  # fmt: skip
    for b, r in zip(sel.blows, rows, strict=True):
        assert (b.source, b.blow, b.t_contact_s) == (r["source"], r["blow"], r["t_contact_s"])
        assert b.t_s[0] == pytest.approx(-0.4, abs=0.006) and b.t_s[-1] == pytest.approx(0.6, abs=0.006)  # 1 sample
        peak = b.t_s[np.argmax(b.force_n)]
        assert r["t_contact_s"] - 0.005 <= peak + r["t_contact_s"] <= r["t_end_s"] + 0.005  # the pulse is at t=0
        assert b.trial.t_start_ns >= -400_000_000 and b.trial.t_end_ns <= 600_000_000
        assert b.tool_speed_mps is not None and b.zmp_xy is not None and b.zmp_xy.shape == (b.t_s.size, 2)
    assert [b.key for b in sel.blows] == ["b01", "b02"]
    with pytest.raises(CatalogError, match=r"no impact matches \"t.role = 'designed'\" \(the catalog has 8 impacts\)"):
        select_blows(cat, "t.role = 'designed'")
