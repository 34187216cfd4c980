"""The layouts: their views, contents and playback speed, read back from .rbl files with RrdReader."""

from __future__ import annotations

from pathlib import Path

import pytest
from impactlog.blueprints._common import MARGIN_COLOUR_KEY, ZMP_COLOUR_KEY  # noqa: E402
from rerun.chunk import RrdReader

from impactlog import blueprints
from impactlog import entities as E
from impactlog.errors import ViewerError

EXPECTED = {
    "impact": {
        ("force model", "3D"),
        ("torque model", "3D"),
        ("rfsensor force [N] (xyz: RGB)", "TimeSeries"),
        ("lhsensor torque [N m] (xyz: RGB)", "TimeSeries"),
        ("events", "StateTimeline"),
    },
    "stability": {
        ("floor (top-down)", "3D"),
        (f"ZMP x [m] and polygon bounds: {ZMP_COLOUR_KEY}", "TimeSeries"),
        (f"ZMP y [m] and polygon bounds: {ZMP_COLOUR_KEY}", "TimeSeries"),
        (f"ZMP margin [m] (negative: outside; {MARGIN_COLOUR_KEY})", "TimeSeries"),
    },
    "compare": {
        ("designed (ghost) over measured", "3D"),
        ("tracking error [rad]: rarm", "TimeSeries"),
        ("tracking error [rad]: lleg", "TimeSeries"),
        ("joints, designed (light) vs measured [rad]: rarm", "TimeSeries"),
        ("joints, designed (light) vs measured [rad]: torso", "TimeSeries"),
        ("joint colours of the limb plots (designed: lighter)", "TextDocument"),
    },
    "design": {
        ("designed motion", "3D"),
        (f"ZMP margin [m] (negative: outside; {MARGIN_COLOUR_KEY})", "TimeSeries"),
        ("joint velocity / limit (|x| > 1 is over the limit)", "TimeSeries"),
    },
    "blows": {
        ("robots (one per blow: show it in the blueprint panel)", "3D"),
        ("wrist force |F| [N]", "TimeSeries"),
        ("tool speed [m/s]", "TimeSeries"),
        ("ZMP x [m]", "TimeSeries"),
        ("ZMP y [m]", "TimeSeries"),
    },
}


def _first(v):
    return v[0] if isinstance(v, list) and v else v


def read_blueprint(path: Path) -> dict:
    """Views (name, class, origin, contents), playback speed and application id of a .rbl/.rrd blueprint."""
    reader = RrdReader(path)
    store = reader.blueprints()[0]
    views: dict[str, dict] = {}
    contents: dict[str, list[str]] = {}
    out = {"app": store.application_id, "speed": None, "timeline": None}
    for chunk in reader.stream(store=store):
        rb = chunk.to_record_batch()
        cols = rb.schema.names
        if "ViewBlueprint:display_name" in cols:
            views[chunk.entity_path] = {
                "name": _first(rb.column("ViewBlueprint:display_name").to_pylist()[-1]),
                "class": _first(rb.column("ViewBlueprint:class_identifier").to_pylist()[-1]),
                "origin": _first(rb.column("ViewBlueprint:space_origin").to_pylist()[-1]),
            }
        if "ViewContents:query" in cols:
            contents[chunk.entity_path.rsplit("/ViewContents", 1)[0]] = rb.column("ViewContents:query").to_pylist()[-1]
        if "TimePanelBlueprint:playback_speed" in cols:
            out["speed"] = _first(rb.column("TimePanelBlueprint:playback_speed").to_pylist()[-1])
            out["timeline"] = _first(rb.column("TimePanelBlueprint:timeline").to_pylist()[-1])
    for path, v in views.items():
        v["contents"] = contents.get(path, [])
    out["views"] = list(views.values())
    return out


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_layout_views_and_speed(name, tmp_path):
    """Each layout saved as .rbl holds its views, for impactlog recordings, on 'time' at the chosen speed."""
    bp = read_blueprint(blueprints.save(name, tmp_path / f"{name}.rbl", speed=0.0625))
    assert bp["app"] == blueprints.APPLICATION_ID
    assert bp["speed"] == pytest.approx(0.0625) and bp["timeline"] == E.TIMELINE
    assert EXPECTED[name] <= {(v["name"], v["class"]) for v in bp["views"]}


def test_impact_views_show_the_right_robot_copies(tmp_path):
    """The force view shows the measured robot with the force arrows, the torque view its copy with the torques."""
    bp = read_blueprint(blueprints.save("impact", tmp_path / "i.rbl"))
    by_name = {v["name"]: v for v in bp["views"]}
    force, torque = " ".join(by_name["force model"]["contents"]), " ".join(by_name["torque model"]["contents"])
    assert f"+ {E.robot_root(E.MEASURED)}/**" in force and f"+ {E.FORCES}/**" in force
    assert f"+ {E.robot_root(E.TORQUE_MODEL)}/**" in torque and f"+ {E.TORQUES}/**" in torque
    assert E.DESIGNED not in force + torque and E.TORQUES not in force
    assert by_name["rfsensor force [N] (xyz: RGB)"]["origin"] == E.wrench_component_plot("rfsensor", "force")


def test_impact_layout_of_a_designed_trial_draws_the_designed_robot(tmp_path):
    """designed_only=True: both 3-D views of the impact layout draw the designed copy (a .pos or .seq alone)."""
    bp = read_blueprint(blueprints.save("impact", tmp_path / "d.rbl", designed_only=True))
    views = [v for v in bp["views"] if v["class"] == "3D"]
    assert len(views) == 2 and all(f"+ {E.robot_root(E.DESIGNED)}/**" in " ".join(v["contents"]) for v in views)


def test_design_layout_shows_the_design_alone_with_its_scene(tmp_path):
    """The design layout's 3-D view draws the designed robot and the task scene (nail target), not a measured robot."""
    bp = read_blueprint(blueprints.save("design", tmp_path / "d.rbl"))
    text = " ".join(next(v for v in bp["views"] if v["class"] == "3D")["contents"])
    assert f"+ {E.robot_root(E.DESIGNED)}/**" in text and f"+ {E.SCENE}/**" in text
    assert E.robot_root(E.MEASURED) not in text


def test_compare_shows_ghost_and_measured(tmp_path):
    """The compare overlay draws both the measured robot and the designed ghost."""
    bp = read_blueprint(blueprints.save("compare", tmp_path / "c.rbl"))
    overlay = next(v for v in bp["views"] if v["class"] == "3D")
    text = " ".join(overlay["contents"])
    assert f"+ {E.robot_root(E.MEASURED)}/**" in text and f"+ {E.robot_root(E.DESIGNED)}/**" in text


def test_committed_rbl_files_are_current():
    """The .rbl files shipped in blueprints/ have the views of today's layouts."""
    for name, expected in EXPECTED.items():
        shipped = read_blueprint(blueprints.RBL_DIR / f"{name}.rbl")
        assert expected <= {(v["name"], v["class"]) for v in shipped["views"]}, name
        assert shipped["speed"] == pytest.approx(blueprints.DEFAULT_SPEED)


def test_unknown_layout_lists_the_valid_ones():
    """An unknown layout name is an error that lists the layouts."""
    with pytest.raises(ViewerError, match=r"unknown blueprint 'impakt'; available: impact, stability, compare, design"):
        blueprints.get("impakt")


def test_speed_must_be_positive():
    """A playback speed of zero or less is refused with the expected range."""
    with pytest.raises(ViewerError, match=r"playback speed must be > 0 \(1.0 = real time, 0.125 = 1/8\), found -1"):
        blueprints.get("impact", speed=-1)


def test_unknown_option_is_reported():
    """An option the layout does not take is named in the error."""
    with pytest.raises(ViewerError, match=r"blueprint 'compare': .*unexpected keyword argument 'zoom'"):
        blueprints.get("compare", zoom=2)
