"""The y ranges, legends and task scene of written recordings, read back with RrdReader.

The layout is sent after the data (``stream.send_layout``), so every plot's y range comes from what was
streamed. These tests read each time series view of the recording's blueprint (its contents, its y
range, its legend) and the recording's own scalar chunks, and check: the range holds the min and max
of the data the view draws, it carries at least three labelled ticks by the viewer's rule at the
layout's plot height, and no legend is drawn over a limb plot. A design given as a trial directory
(no scene in its meta) still gets the wall, block and nail at the task's target."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from impactlog.blueprints import _common as C
from rerun.chunk import RrdReader
from test_viewer_axes import blueprint_columns

from impactlog import entities as E
from impactlog import parsers
from impactlog.analysis import with_detected_events
from impactlog.design.task import load_task
from impactlog.stream import RrdOptions, convert_to_rrd

ROOT = Path(__file__).resolve().parent.parent
SIM = ROOT / "sample_logs" / "nailing_trial"
LOG = ROOT / "sample_logs" / "nailing_datalogger" / "nailing"
DESIGN_DIR = ROOT / "sample_logs" / "nailing_design"
TASK = ROOT / "examples" / "nailing.toml"


def _views(rrd: Path) -> dict[str, dict]:
    """view id -> {origin, contents, range, legend} from the recording's (only) blueprint."""
    reader = RrdReader(rrd)
    stores = reader.blueprints()
    assert len(stores) == 1, stores  # one layout: the one sent after the data
    views: dict[str, dict] = {}
    fields = {
        "ViewBlueprint:space_origin": "origin",
        "ViewBlueprint:class_identifier": "class",
        "ViewBlueprint:display_name": "name",
        "ViewContents:query": "contents",
        "ScalarAxis:range": "range",
        "PlotLegend:visible": "legend",
    }
    for chunk in reader.stream(store=stores[0]):
        parts = chunk.entity_path.split("/")
        if len(parts) < 3 or parts[1] != "view" or len(parts) > 4:
            continue
        row = chunk.to_record_batch().to_pylist()[-1]
        v = views.setdefault(parts[2], {})
        for key, name in fields.items():
            if key in row and row[key] is not None:
                val = row[key]
                v[name] = val if name in ("contents", "range") or not isinstance(val, list) else val[0]
    return views


def _data_extents(rrd: Path) -> dict[str, tuple[float, float]]:
    """entity -> (min, max) of its finite scalars, read from the recording's chunks."""
    reader = RrdReader(rrd)
    out: dict[str, tuple[float, float]] = {}
    for chunk in reader.stream(store=reader.recordings()[0]):
        rb = chunk.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names:
            continue
        v = rb.column("Scalars:scalars").flatten().to_numpy(zero_copy_only=False).astype(float)
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        lo, hi = out.get(chunk.entity_path, (math.inf, -math.inf))
        out[chunk.entity_path] = (min(lo, float(v.min())), max(hi, float(v.max())))
    return out


def _drawn(view: dict, data: dict[str, tuple[float, float]]) -> tuple[float, float] | None:
    """(min, max) of the data the time series view draws: its contents (``$origin/**`` = under its origin)."""
    roots = []
    for q in view.get("contents", ["$origin/**"]):
        q = q.replace("$origin", view["origin"].rstrip("/"))
        if q.startswith("+ ") or not q.startswith("- "):
            roots.append(q.removeprefix("+ ").removesuffix("/**"))
    hits = [e for p, e in data.items() if any(p == r or p.startswith(r + "/") for r in roots)]
    if not hits:
        return None
    return min(h[0] for h in hits), max(h[1] for h in hits)


def _check_ranges(rrd: Path, heights: dict[str, float], *, at_least: int) -> int:
    """Every time series view with data: a y range holding the data's min and max, >= 3 labelled ticks at
    the height of its view (by title prefix); returns how many views were checked."""
    views = _views(rrd)
    data = _data_extents(rrd)
    checked = 0
    for v in views.values():
        if v.get("class") != "TimeSeries":
            continue
        drawn = _drawn(v, data)
        if drawn is None:
            continue
        assert "range" in v, (v.get("name"), "no y range although the view has data")
        a, b = v["range"][0] if isinstance(v["range"][0], list) else v["range"]
        assert a < drawn[0] and b > drawn[1], (v["name"], (a, b), drawn)
        h = next(px for prefix, px in heights.items() if v["name"].startswith(prefix))
        assert len(C.labelled_ticks(a, b, h)) >= 3, (v["name"], (a, b), h)
        checked += 1
    assert checked >= at_least
    return checked


@pytest.fixture(scope="module")
def compare_rrd(tmp_path_factory):
    """The DataLogger log with the design given as a trial directory, the compare layout at impact 2."""
    out = tmp_path_factory.mktemp("ranges") / "compare.rrd"
    log, _ = with_detected_events(parsers.read(str(LOG)))
    return convert_to_rrd([log], out, RrdOptions(blueprint="compare", at="impact:2", design=str(DESIGN_DIR)))


def test_compare_plots_have_data_ranges_and_no_legend_over_the_limbs(compare_rrd):
    """Tracking error, joints per limb and tool speed: y ranges from the data (>= 3 labels); the limb
    plots draw no legend (it covered their data); the colour key is a text view of its own."""
    from impactlog.blueprints import compare

    rows = C.with_events_row(compare.ROW_SHARES)
    heights = {
        "tracking error": C.data_px(rows[0] / 2),
        "joints,": C.data_px(rows[1] - compare.TAB_BAR_PX),
        "tool speed": C.data_px(rows[2]),
    }
    assert _check_ranges(compare_rrd, heights, at_least=9) >= 9  # 4 error plots, 5 joint tabs (and the tool)
    views = _views(compare_rrd)
    limb = [v for v in views.values() if v.get("origin") == E.JOINT_PLOTS]
    assert len(limb) == 9 and all(v.get("legend") is False for v in limb)
    keys = [v for v in views.values() if v.get("origin") == E.JOINT_KEY]
    assert len(keys) == 1 and keys[0]["class"] == "TextDocument"
    reader = RrdReader(compare_rrd)
    texts = [
        c.to_record_batch().column("TextDocument:text").to_pylist()[-1]
        for c in reader.stream(store=reader.recordings()[0])
        if c.entity_path == E.JOINT_KEY
    ]
    text = texts[0][0] if isinstance(texts[0], list) else texts[0]
    assert "| rarm | RARM_JOINT0 | RARM_JOINT1 |" in text and "| limb | red | green | blue |" in text


def test_trial_directory_design_draws_the_task_scene(compare_rrd):
    """The design sample is a trial directory whose meta has no scene: the wall, block, nail and target
    are still drawn, the target at the task file's nail point (the oracle: the task's own target, not the
    streamer's forward kinematics), within a millimetre."""
    reader = RrdReader(compare_rrd)
    paths = {c.entity_path for c in reader.stream(store=reader.recordings()[0])}
    for p in (E.SCENE_WALL, E.SCENE_BLOCK, E.SCENE_TARGET, f"{E.SCENE_NAIL}/parts"):
        assert p in paths, p
    target = [
        c.to_record_batch().column("Points3D:positions").to_pylist()[-1][0]
        for c in reader.stream(store=reader.recordings()[0])
        if c.entity_path == E.SCENE_TARGET
    ][0]
    task = load_task(TASK)
    want = task.posture(task.impact.target).tool.position
    assert np.allclose(target, want, atol=1e-3), (target, want)


@pytest.mark.parametrize("layout", ["stability", "design"])
def test_zmp_and_design_plots_have_data_ranges(layout, tmp_path):
    """ZMP x / y / margin (stability) and ZMP margin, joint velocity, tool speed (design): data ranges,
    >= 3 labels at the layout's heights."""
    rows = C.with_events_row([3, 3, 2])
    if layout == "stability":
        trial = parsers.read(str(SIM))
        rrd = convert_to_rrd([trial], tmp_path / "s.rrd", RrdOptions(blueprint="stability", at="impact:1"))
        heights = {"ZMP x": C.data_px(rows[0]), "ZMP y": C.data_px(rows[1]), "ZMP margin": C.data_px(rows[2])}
        _check_ranges(rrd, heights, at_least=3)
    else:
        design = parsers.read(str(DESIGN_DIR))
        rrd = convert_to_rrd([design], tmp_path / "d.rrd", RrdOptions(blueprint="design", at="impact"))
        heights = {"ZMP margin": C.data_px(rows[0]), "joint velocity": C.data_px(rows[1]), "tool": C.data_px(rows[2])}
        _check_ranges(rrd, heights, at_least=3)


def test_windowed_conversion_gets_the_whole_conversions_layout(tmp_path):
    """A log converted in windows (2 s windows of the 7.3 s DataLogger sample) with --at impact:2 opens
    like the whole conversion: the same time window about the same impact (detected per window here, on
    the whole log there) and, view by view, the same y ranges (from the data sent)."""
    from impactlog.stream import convert_log_to_rrd

    whole, _ = convert_log_to_rrd(LOG, tmp_path / "whole.rrd", RrdOptions(window_s=0, at="impact:2"))
    win, _ = convert_log_to_rrd(LOG, tmp_path / "win.rrd", RrdOptions(window_s=2.0, at="impact:2"))

    def layout(rrd: Path) -> dict[str, tuple]:
        return {v["name"]: tuple(np.ravel(v.get("range", ()))) for v in _views(rrd).values() if "name" in v}

    a, b = layout(whole), layout(win)
    assert a.keys() == b.keys()
    ranged = [k for k, r in a.items() if r]
    assert len(ranged) >= 8  # the wrench plots of the impact layout
    for k in a:
        assert np.allclose(a[k], b[k], rtol=1e-9, atol=1e-12), (k, a[k], b[k])
    windows = [set(blueprint_columns(p)["TimeAxis:view_range"]) for p in (whole, win)]
    assert windows[0] == windows[1] and len(windows[0]) == 1
    _, t0, _, t1 = next(iter(windows[0]))
    assert t0 < 3_302_000_000 < t1  # the sample's second impact (README: 3.302 s)


def test_floor_labels_never_overlap_and_stay_out_of_side_views(tmp_path):
    """The top-down floor: every marker's label (GCoM, each ZMP) is drawn at its own row, at least 3 cm
    (a label is about 2.5 cm high there) from every other label at every sample, however close the points
    (the F/T ZMP under the GCoM wrote "ZGCoM"); the side views leave the labels out."""
    trial = parsers.read(str(SIM))
    rrd = convert_to_rrd([trial], tmp_path / "s.rrd", RrdOptions(blueprint="stability", at="impact:1"))
    reader = RrdReader(rrd)
    anchors: dict[str, np.ndarray] = {}
    for c in reader.stream(store=reader.recordings()[0]):
        if c.entity_path.startswith(E.FLOOR_LABELS + "/") and not c.entity_path.endswith("_leader"):
            rb = c.to_record_batch()
            if "Points3D:positions" in rb.schema.names and "time" in rb.schema.names:
                pos = np.array([p[0] for p in rb.column("Points3D:positions").to_pylist()])
                anchors[c.entity_path] = np.concatenate([anchors.get(c.entity_path, np.zeros((0, 3))), pos])
    assert {E.floor_label(E.GCOM), E.floor_label(E.ZMP_FT), E.floor_label(E.ZMP_MULTIBODY)} <= anchors.keys()
    keys = sorted(anchors)
    n = min(len(v) for v in anchors.values())
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            gap = np.linalg.norm(anchors[a][:n, :2] - anchors[b][:n, :2], axis=1)
            assert gap.min() >= 0.03, (a, b, gap.min())
    for v in _views(rrd).values():
        if v.get("class") == "3D" and v.get("name") != "floor (top-down)":
            assert f"- {E.FLOOR_LABELS}/**" in v["contents"] or not any(
                q.startswith(f"+ {E.FLOOR}") for q in v["contents"]
            ), v["name"]


def test_design_preview_margin_and_polygon_are_the_designers(tmp_path):
    """Deliver 7: the preview of examples/nailing.toml (opened at its impact) draws the polygon the
    designer checked against (its meta) and plots the margin the designer printed: the recording's
    smallest designed margin equals the designer's ``min_zmp_margin_m`` (the polygon found again from the
    designed feet flickered between one and two feet: 54 mm against the printed 79 mm)."""
    from impactlog.design import load_design
    from impactlog.simulate import self_collision_pairs
    from impactlog.stream import design_preview

    design = load_design(TASK, collision_pairs=self_collision_pairs, cache=False)
    (rrd,) = design_preview(design, tmp_path / "d.rrd")
    # it opens at the impact: a fixed window of 100 ms ticks holding it (the zero-length impact a visible tick)
    (window,) = set(blueprint_columns(rrd)["TimeAxis:view_range"])
    t_imp = round(design.meta["impact_time_s"] * 1e9)
    assert window[0] == window[2] == "Absolute" and window[1] < t_imp < window[3]
    assert window[3] - window[1] < 1_000_000_000
    data = _data_extents(rrd)
    lo, _ = data[f"{E.ZMP_MARGIN}/designed"]
    assert lo == pytest.approx(design.meta["min_zmp_margin_m"], abs=1e-9)
    reader = RrdReader(rrd)
    strips = [
        c.to_record_batch().column("LineStrips3D:strips").to_pylist()
        for c in reader.stream(store=reader.recordings()[0])
        if c.entity_path == E.SUPPORT_POLYGON and "LineStrips3D:strips" in c.to_record_batch().schema.names
    ]
    rows = [r for chunk in strips for r in chunk]
    assert len(rows) == 1  # one polygon for the whole motion (sent where it changes: never)
    drawn = np.array(rows[0][0])[:, :2]
    hull = np.array(design.meta["support_polygon"])
    assert all(np.min(np.linalg.norm(hull - p, axis=1)) < 1e-6 for p in drawn)  # float32 in the file
    assert all(np.min(np.linalg.norm(drawn - h, axis=1)) < 1e-6 for h in hull)


@pytest.mark.parametrize("rows", [1, 3, 12])
def test_legend_rows_get_room_above_the_data(rows):
    """The blows' force plot has a legend of one row per blow in its top corner: its y range leaves that
    many rows (23 points each, measured) free above the data's maximum, so the legend hides no data."""
    h = C.data_px(C.CONTENT_PX / 2)
    axis = C.y_axis("/p", {"/p/b01": (4.0, 45.0)}, h, legend_rows=rows)
    assert axis is not None
    a, b = np.ravel(axis.range.as_arrow_array().to_pylist()) if hasattr(axis.range, "as_arrow_array") else axis.range
    top_px = (45.0 - a) / (b - a) * h  # height of the data's maximum above the plot's bottom
    assert h - top_px >= rows * C.LEGEND_ROW_PX + C.LEGEND_PAD_PX - 1e-9
    assert a < 4.0 and len(C.labelled_ticks(a, b, h)) >= 3
