"""The plots' axes as the 0.41 viewer draws them, read back from the recordings' blueprints (RrdReader).

The viewer labels a time tick only when the next one is ``LABEL_SPACING_PX`` (80) points away, with
ticks at powers of ten of a second; a value tick when the next is 20-30 points away, at powers of ten.
The layouts size their windows and ranges from their plots' sizes in the reference window (1600x1000):
these tests check the arithmetic of those rules on what the recordings hold, and that the event view
has room for every kind of event the bundled samples carry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from impactlog.blueprints import _common as C
from rerun.chunk import RrdReader

from impactlog import blueprints, names, parsers
from impactlog import entities as E
from impactlog.stream import RrdOptions, convert_to_rrd

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "sample_logs" / "nailing_trial"
PLOT_PX = {"impact": 300, "stability": 760, "compare": 300, "design": 600, "blows": 440}


def _union_kind(arr: pa.Array, i: int) -> str:
    code = arr.type_codes[i].as_py()
    return arr.type.field(arr.type.type_codes.index(code)).name


def blueprint_columns(path: Path) -> dict[str, list]:
    """column -> every value logged under it in the blueprint store (the last row of each entity)."""
    reader = RrdReader(path)
    out: dict[str, list] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        rb = chunk.to_record_batch()
        for name in rb.schema.names:
            if name == "TimeAxis:view_range":
                rng = rb.column(name)[rb.num_rows - 1].values
                start, end = rng.field("start"), rng.field("end")
                out.setdefault(name, []).append(
                    (_union_kind(start, 0), start[0].as_py(), _union_kind(end, 0), end[0].as_py())
                )
            elif name in ("ScalarAxis:range", "ContainerBlueprint:row_shares"):
                out.setdefault(name, []).append((chunk.entity_path, rb.column(name).to_pylist()[-1]))
            elif name == "ViewBlueprint:space_origin":
                out.setdefault(name, []).append((chunk.entity_path, rb.column(name).to_pylist()[-1]))
    return out


@pytest.mark.parametrize("layout", sorted(PLOT_PX))
def test_at_window_has_labelled_100ms_ticks_in_every_plot(layout, tmp_path):
    """--at: every plot and the event lanes of a layout get one absolute window, holding the event,
    whose 100 ms ticks are at least 80 points apart at the layout's plot width with 15 % to spare,
    with no tick within a quarter tick of either end (the labels just outside stay hidden)."""
    extra = {"blows": ["b01"]} if layout == "blows" else {}
    path = blueprints.save(layout, tmp_path / "l.rbl", selection_s=(0.751, 1.351), focus_s=1.001, **extra)
    ranges = set(blueprint_columns(path)["TimeAxis:view_range"])
    assert len(ranges) == 1, ranges  # one window: the cursor sits at the same place in every plot
    ks, t0, ke, t1 = next(iter(ranges))
    assert ks == ke == "Absolute" and t0 < 1_001_000_000 < t1
    tick = 100_000_000
    n_ticks = math.floor(t1 / tick) - math.ceil(t0 / tick) + 1
    assert n_ticks >= 2
    assert PLOT_PX[layout] * 0.85 * tick / (t1 - t0) >= C.LABEL_SPACING_PX  # px between two ticks
    for edge in (t0, t1):
        assert min(edge % tick, tick - edge % tick) >= tick // 4


@pytest.mark.parametrize("layout", ["impact", "stability", "compare", "design"])
def test_without_at_the_plots_follow_the_cursor_with_1s_ticks(layout, tmp_path):
    """No --at: a window relative to the cursor, in whole seconds, its 1 s ticks >= 80 points apart (a whole
    7-10 s trial in a 300-point plot got a single "+0s" label), the cursor inside, a third before it."""
    path = blueprints.save(layout, tmp_path / "l.rbl")
    ranges = set(blueprint_columns(path)["TimeAxis:view_range"])
    assert len(ranges) == 1
    ks, a, ke, b = next(iter(ranges))
    assert ks == ke == "CursorRelative" and a < 0 < b
    assert a % names.NS_PER_S == 0 and b % names.NS_PER_S == 0
    assert PLOT_PX[layout] * 0.85 * names.NS_PER_S / (b - a) >= C.LABEL_SPACING_PX
    assert -a <= (b - a) / 2


def test_at_window_arithmetic():
    """The impact layout's window around an impact at 1.001 s: 0.875-1.125 s (ticks at 0.9, 1.0, 1.1)."""
    assert C.at_window((0.751, 1.351), 1.001, plot_px=300) == pytest.approx((0.875, 1.125))
    assert C.at_window((0.751, 1.351), 1.001, plot_px=760) == pytest.approx((0.775, 1.325))  # 6 ticks: the selection
    assert C.follow_window(300) == (-1.0, 2.0)


@pytest.mark.parametrize(
    ("lo", "hi", "must_hold"),
    [(-7.48, 5.12, (-10.0, 0.0)), (-0.13, 0.23, (-0.1, 0.0, 0.1, 0.2)), (274.0, 293.5, (280.0, 290.0))],
)
def test_readable_range_has_three_labelled_ticks(lo, hi, must_hold):
    """The y range holds the data and at least three multiples of the power-of-ten tick the viewer labels
    (20+ points apart in a 108-point plot): a 12 N m spike over 0 gets "-10" and "10" besides "0"."""
    a, b = C.readable_range(lo, hi, 108.0)
    assert a < lo and b > hi
    for v in must_hold:
        assert a < v < b
    step = 10.0 ** math.ceil(math.log10(C.Y_LABEL_PX * (b - a) / 108.0))
    assert step * 108.0 / (b - a) >= 20.0
    assert math.floor(b / step) - math.ceil(a / step) + 1 >= 3


@pytest.mark.parametrize("height", [60.0, 91.0, 108.0, 185.0, 421.0])
def test_readable_range_three_ticks_for_any_data(height):
    """Random extents over 12 decades, flat lines and spikes: always the data inside, >= 3 labelled ticks
    (the viewer's rule, recomputed here from the range's own span), each 20+ points apart."""
    rng = np.random.default_rng(7)
    for _ in range(400):
        scale = 10.0 ** rng.uniform(-6, 6)
        lo = rng.normal() * scale
        hi = lo + abs(rng.normal()) * scale * rng.choice([0.0, 1e-3, 1.0, 30.0])
        a, b = C.readable_range(lo, hi, height)
        assert a < lo <= hi < b
        step = 10.0 ** math.ceil(math.log10(C.Y_LABEL_PX * (b - a) / height))
        assert step * height / (b - a) >= 20.0
        assert math.floor(b / step) - math.ceil(a / step) + 1 >= 3, (lo, hi, a, b)


def test_readable_range_refuses_nan():
    with pytest.raises(Exception, match=r"plot range: expected finite lo, hi and height > 0, found nan"):
        C.readable_range(float("nan"), 1.0, 100.0)


@pytest.fixture(scope="module")
def impact_rrd(tmp_path_factory):
    out = tmp_path_factory.mktemp("axes") / "impact.rrd"
    trial = parsers.read(str(SAMPLE))
    return trial, convert_to_rrd([trial], out, RrdOptions(blueprint="impact", at="impact:1"))


def wrench_ranges(rrd: Path) -> dict[str, tuple[float, float] | None]:
    """origin -> the y range of its view in the recording's blueprint."""
    cols = blueprint_columns(rrd)
    origins = dict(cols["ViewBlueprint:space_origin"])
    ranges = {path.rsplit("/ScalarAxis", 1)[0]: r for path, r in cols["ScalarAxis:range"]}
    out = {}
    for p, o in origins.items():
        r = ranges.get(p)
        out[o[0] if isinstance(o, list) else o] = None if r is None else tuple(r[0] if isinstance(r[0], list) else r)
    return out


def test_wrench_plots_y_ranges_hold_the_data_with_three_labels(impact_rrd):
    """Every wrench plot of the written impact layout has a y range holding its sensor's raw extremes
    (read from the log, not from the streamer) and >= 3 labelled ticks at its 108-point height."""
    trial, rrd = impact_rrd
    cols = blueprint_columns(rrd)
    origins = dict(cols["ViewBlueprint:space_origin"])
    ranges = {path.rsplit("/ScalarAxis", 1)[0]: r for path, r in cols["ScalarAxis:range"]}
    by_origin = {(o[0] if isinstance(o, list) else o): ranges.get(p) for p, o in origins.items()}
    checked = 0
    for sig in trial:
        if not sig.name.startswith(names.WRENCH_PREFIX):
            continue
        sensor = sig.name[len(names.WRENCH_PREFIX) :]
        for group, cols6 in (("force", ["fx", "fy", "fz"]), ("torque", ["tx", "ty", "tz"])):
            r = by_origin[E.wrench_component_plot(sensor, group)]
            assert r is not None, (sensor, group)
            (a, b) = r[0] if isinstance(r[0], list) else r
            v = sig.select(cols6).values
            assert a < np.nanmin(v) and b > np.nanmax(v)
            step = 10.0 ** math.ceil(math.log10(C.Y_LABEL_PX * (b - a) / 108.0))
            assert math.floor(b / step) - math.ceil(a / step) + 1 >= 3
            checked += 1
    assert checked == 8


def test_rhsensor_torque_range_shows_spike_and_baseline(impact_rrd):
    """The wrist torque plot that showed only "0": its range in the recording holds the impact's spike and
    the 0 baseline, and a third labelled tick."""
    trial, rrd = impact_rrd
    rng = wrench_ranges(rrd)[E.wrench_component_plot("rhsensor", "torque")]
    assert rng is not None
    a, b = rng
    # the oracle: the sample's own torque samples (the spike's value moves when the samples are regenerated,
    # the rule does not)
    raw = trial[names.wrench(names.RHSENSOR)].select(["tx", "ty", "tz"]).values
    assert float(np.nanmin(raw)) < -2.0  # a spike, not noise
    assert a < float(np.nanmin(raw)) and b > float(np.nanmax(raw))
    assert a < 0.0 < b
    assert len(C.labelled_ticks(a, b, 108.0)) >= 3


def test_event_view_has_room_for_every_lane_of_the_samples(impact_rrd, tmp_path):
    """The samples' recording has one lane per kind of event; every layout's event view gets the height
    of that many lanes (41 points each, measured) in the reference column, so none is cut off."""
    _, rrd = impact_rrd
    reader = RrdReader(rrd)
    lanes = set()
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path.startswith(E.EVENT_STATE + "/"):
            lanes.add(chunk.entity_path)
    assert 4 <= len(lanes) <= C.EVENT_LANES
    for layout in ("impact", "stability", "compare", "design"):
        shares = [
            s
            for _, s in blueprint_columns(blueprints.save(layout, tmp_path / f"{layout}.rbl"))[
                "ContainerBlueprint:row_shares"
            ]
            if s
        ]
        column = next(s for s in shares if s[-1] == pytest.approx(C.events_px()))  # the column with the events
        assert C.CONTENT_PX * column[-1] / sum(column) >= C.EVENT_HEADER_PX + len(lanes) * C.EVENT_LANE_PX - 0.01
