"""Tests of `impactlog view --catalog`: the selected blows overlaid in Rerun, time 0 = contact."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from test_catalog import _small_tree

from impactlog import blueprints, parsers
from impactlog import entities as E
from impactlog.catalog import build_catalog, query
from impactlog.catalog.blows import DEFAULT_MAX_BLOWS
from impactlog.cli import main
from impactlog.commands.view import MAX_BLOWS


@pytest.fixture(scope="module")
def catalog(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three one-blow logs (two CSV tables measured, one trial simulated) and their catalog."""
    root = tmp_path_factory.mktemp("blows")
    _small_tree(root / "logs")
    build_catalog([root / "logs"], root / "cat")
    return root / "cat"


def _temporal(path: Path) -> dict[str, dict[str, tuple[np.ndarray, list]]]:
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            continue
        rb = chunk.to_record_batch()
        t = rb.column(E.TIMELINE).cast("int64").to_numpy()
        for c in (c for c in rb.schema.names if ":" in c):
            for ti, v in zip(t, rb.column(c).to_pylist(), strict=True):
                rows[chunk.entity_path][c].append((int(ti), v))
    return {
        e: {c: (np.array([p[0] for p in sorted(v)]), [p[1] for p in sorted(v)]) for c, v in comps.items()}
        for e, comps in rows.items()
    }


def test_view_catalog_overlays_the_selected_blows(
    catalog: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each measured blow's |F|, tool speed and ZMP go on a clock whose 0 is its contact, with its robot."""
    out = tmp_path / "blows.rrd"
    assert main(["view", "--catalog", str(catalog), "--where", "t.role = 'measured'", "--save", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == f"{catalog}: 2 blows match; wrote {out}"
    assert "  b01 measured a.csv #1" in text and "  b02 measured b.csv #1" in text
    data = _temporal(out)
    rows = query(catalog, "SELECT source, t_contact_s, t_peak_s FROM impacts WHERE role = 'measured' ORDER BY source")
    for key, row in zip(("b01", "b02"), rows.to_pylist(), strict=True):
        t, v = data[E.blow_plot("force", key)]["Scalars:scalars"]
        force = np.array([x[0] for x in v])
        w = parsers.read(row["source"])["wrench/rhsensor"]  # the oracle: |F| does not depend on the frame
        t_log = (t + round(row["t_contact_s"] * 1e9)) / 1e9
        ref = np.linalg.norm(w.values[:, :3], axis=1)[np.searchsorted(w.t_s, t_log - 1e-9)]
        np.testing.assert_allclose(force, ref, rtol=1e-12)
        assert t[0] == pytest.approx(-0.4e9, abs=6e6) and t[-1] == pytest.approx(0.6e9, abs=6e6)
        assert t[np.argmax(force)] / 1e9 == pytest.approx(row["t_peak_s"] - row["t_contact_s"], abs=0.006)
        for q in ("tool_speed", "zmp_x", "zmp_y"):
            assert np.array_equal(data[E.blow_plot(q, key)]["Scalars:scalars"][0], t)
        base = data[f"/{E.blow_copy(key)}/kin/WAIST_LINK"]["Transform3D:translation"][0]
        assert base[0] >= -0.4e9 - 6e6 and base[-1] <= 0.6e9 + 6e6 and base.size > 100
    assert not any(e.startswith(f"/{E.blow_copy('b03')}") for e in data)  # the simulated blow is not selected


def test_max_blows_cuts_and_says_so(catalog: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--max-blows 1 of 3 matching: one blow sent, the message names the limit; the default is stated."""
    out = tmp_path / "one.rrd"
    assert main(["view", "--catalog", str(catalog), "--max-blows", "1", "--save", str(out)]) == 0
    assert capsys.readouterr().out.startswith(
        f"{catalog}: 3 blows match (the first 1: --max-blows N for more); wrote {out}"
    )
    assert {e.split("/")[1] for e in _temporal(out) if e.startswith("/blow_")} == {E.blow_copy("b01")}
    assert MAX_BLOWS == DEFAULT_MAX_BLOWS == 12


def test_blows_layout_hides_all_robots_but_the_first(tmp_path: Path) -> None:
    """The blows layout: robots of b02.. hidden (selectable in the blueprint panel), four plots, one legend."""
    path = tmp_path / "b.rbl"
    blueprints.get("blows", blows=["b01", "b02", "b03"]).save(blueprints.APPLICATION_ID, str(path))
    hidden, views = set(), set()
    for chunk in RrdReader(path).stream(store=RrdReader(path).blueprints()[0]):
        rb = chunk.to_record_batch()
        if "EntityBehavior:visible" in rb.schema.names and rb.column("EntityBehavior:visible").to_pylist()[-1] in (
            [False],
            False,
        ):
            hidden.add(chunk.entity_path.split("/overrides/", 1)[1].split("/visualizers")[0].lstrip("/"))
        if "ViewBlueprint:display_name" in rb.schema.names:
            name = rb.column("ViewBlueprint:display_name").to_pylist()[-1]
            views.add(name[0] if isinstance(name, list) else name)
    assert hidden == {E.blow_copy("b02"), E.blow_copy("b03")}
    assert {"wrist force |F| [N]", "tool speed [m/s]", "ZMP x [m]", "ZMP y [m]"} <= views


def test_view_catalog_errors(catalog: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No match, an INPUT beside --catalog, --where alone: one line each, exit 1."""
    assert main(["view", "--catalog", str(catalog), "--where", "i.peak_force_n > 1e6", "--headless"]) == 1
    assert "no impact matches 'i.peak_force_n > 1e6' (the catalog has 3 impacts)" in capsys.readouterr().err
    assert main(["view", "x.csv", "--catalog", str(catalog), "--headless"]) == 1
    assert "give no INPUT with it (found x.csv)" in capsys.readouterr().err
    assert main(["view", "x.csv", "--where", "true", "--headless"]) == 1
    assert "--where selects blows of a catalog: give it with --catalog CATALOG" in capsys.readouterr().err
