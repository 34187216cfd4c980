"""Issue 15 item 5: inputs that used to read as nothing (or as the wrong thing) are errors that say why,
and a parser's warning prints once, as a note."""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from mcap_ros2.writer import Writer as Ros2Writer

from impactlog import cli, parsers
from impactlog.errors import FormatError, ModelError, ParseError

# the head of a Choreonoid PoseSeq (.pseq), as its choreography tool saves it
PSEQ = """type: PoseSeq
name: "walk"
targetBody: "SR1"
refs:
  -
    time: 0
    refer:
      type: Pose
      name: ""
      joints: [ 0, 1, 2 ]
"""
LFS = (
    "version https://git-lfs.github.com/spec/v1\n"
    "oid sha256:4d7a214614ab2935c943f9e0ff69d22eadbb8f32b1258daaa5e2ca24d17e2393\n"
    "size 12345\n"
)


def _port(path: Path, width: int = 2) -> None:
    path.write_text(
        "".join(f"{0.005 * i:.6f} " + " ".join(f"{0.1 * j}" for j in range(width)) + "\n" for i in range(4))
    )


def test_unknown_extension_is_an_error_listing_the_known_formats(tmp_path: Path) -> None:
    """A Choreonoid key-pose file under a foreign extension (``.pseq`` itself is read now)."""
    (tmp_path / "walk.yaml").write_text(PSEQ)
    with pytest.raises(FormatError) as e:
        parsers.read(tmp_path / "walk.yaml")
    msg = str(e.value)
    assert msg.startswith(f"unknown format: {tmp_path / 'walk.yaml'} ('.yaml' is no known extension")
    assert "its first line is 'type: PoseSeq'" in msg
    assert "choreonoid-pseq (.pseq)" in msg
    for name in (
        "hrpsys-seq (.pos .zmp",
        "choreonoid-seq (.seq)",
        "ros2-mcap (.mcap)",
        "datalogger (<basename>.<port>",
    ):
        assert name in msg
    assert "not a number" not in msg


@pytest.mark.parametrize("port", ["q", "rhsensor", "sh_qOut", "RobotHardware0_q"])
def test_datalogger_ports_still_read_next_to_a_foreign_file(tmp_path: Path, port: str) -> None:
    """A port file is ``<basename>.<port>`` of numbers, whatever the port's name."""
    _port(tmp_path / f"run.{port}")
    trial = parsers.read(tmp_path / f"run.{port}", robot=["a", "b"])
    assert trial.meta["format"] == "datalogger" and trial.signals
    assert next(iter(trial.signals.values())).rows == 4


def test_git_lfs_pointer_is_an_error(tmp_path: Path) -> None:
    for name in ("bag.mcap", "walk.seq", "run.sh_qOut", "walk.pseq"):
        (tmp_path / name).write_text(LFS)
        with pytest.raises(
            ParseError, match=re.escape(f"a Git LFS pointer, not the file: run git lfs pull: {tmp_path / name}")
        ):
            parsers.read(tmp_path / name)


def _chatter_bag(path: Path) -> None:
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        s = w.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(3):
            w.write_message("/chatter", s, {"data": "hello"}, log_time=1_700_000_000_000_000_000 + i)
        w.finish()


def test_mapped_topic_of_an_unreadable_type_is_an_error(tmp_path: Path) -> None:
    _chatter_bag(tmp_path / "b.mcap")
    with pytest.raises(ParseError) as e:
        parsers.read(tmp_path / "b.mcap", mapping={"topics": {"/chatter": "q"}})
    msg = str(e.value)
    assert msg.startswith(
        "topic /chatter is mapped to 'q' but impactlog cannot read its message type std_msgs/msg/String"
    )
    assert "sensor_msgs/JointState" in msg and msg.endswith(str(tmp_path / "b.mcap"))


def test_empty_result_is_an_error(tmp_path: Path) -> None:
    """An MCAP with only topics impactlog does not read used to be an empty trial and exit 0."""
    _chatter_bag(tmp_path / "b.mcap")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        with pytest.raises(ParseError) as e:
            parsers.read(tmp_path / "b.mcap")
    assert str(e.value) == (
        f"nothing read from {tmp_path / 'b.mcap'} (no signal in it; topics of unknown types: "
        "/chatter [std_msgs/msg/String])"
    )
    assert cli.main(["info", str(tmp_path / "b.mcap")]) == 1


def test_parser_warning_prints_once_as_a_note(tmp_path: Path) -> None:
    """``info`` of a log whose joint count does not match the robot: the warning once, as a note, no
    Python warning line (``path:line: ParserWarning: ...`` and its source line). A real process: pytest
    would capture the Python warning."""
    _port(tmp_path / "run.sh_qOut", width=3)
    r = subprocess.run(
        [sys.executable, "-m", "impactlog", "info", str(tmp_path / "run.sh_qOut")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    both = r.stdout + r.stderr
    assert "ParserWarning" not in both and "naming.columns(" not in both
    notes = [line.strip() for line in both.splitlines() if "has 3 joint columns" in line]
    assert len(notes) == 1 and notes[0].startswith("note: robot ")


def test_cli_prints_impactlog_warnings_as_notes_once(capsys: pytest.CaptureFixture[str]) -> None:
    """What every command gets from ``cli.main``: an impactlog warning is one ``note:`` line on stderr,
    printed once however often it is raised; a foreign warning keeps Python's format."""
    shown: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = cli._note_once(lambda m, *a, **k: shown.append(str(m)))
        for _ in range(3):
            warnings.warn("q: 3 columns, robot has 2 joints", parsers.ParserWarning, stacklevel=1)
        warnings.warn("a foreign one", DeprecationWarning, stacklevel=1)
    assert capsys.readouterr().err == "note: q: 3 columns, robot has 2 joints\n"
    assert shown == ["a foreign one"]


def test_git_lfs_pointer_anywhere_in_a_set_or_a_trial(tmp_path: Path) -> None:
    """Every file a reader opens is checked, not only the one given: another port of a DataLogger set,
    the second file of a pattern set, a signal file of a saved trial."""
    _port(tmp_path / "run.sh_qOut")
    (tmp_path / "run.rhsensor").write_text(LFS)
    with pytest.raises(ParseError, match=re.escape(f"a Git LFS pointer, not the file: run git lfs pull: {tmp_path}")):
        parsers.read(tmp_path / "run.sh_qOut", robot=["a", "b"])
    with pytest.raises(ParseError, match=r"a Git LFS pointer, not the file: run git lfs pull: .*run\.rhsensor$"):
        parsers.read(tmp_path / "run", robot=["a", "b"])
    _port(tmp_path / "walk.pos")
    (tmp_path / "walk.zmp").write_text(LFS)
    with pytest.raises(ParseError, match=r"a Git LFS pointer, not the file: run git lfs pull: .*walk\.zmp$"):
        parsers.read(tmp_path / "walk.pos", robot=["a", "b"])
    from impactlog.errors import StoreError

    (tmp_path / "run.rhsensor").unlink()
    trial = parsers.read(tmp_path / "run.sh_qOut", robot=["a", "b"])
    saved = trial.save(tmp_path / "t.trial")
    part = next(saved.glob("*.parquet"))
    part.write_text(LFS)
    with pytest.raises(StoreError, match=re.escape(f"a Git LFS pointer, not the file: run git lfs pull: {part}")):
        parsers.read(saved)


def test_mapped_topic_absent_from_the_bag_is_a_warning(tmp_path: Path) -> None:
    """A mapping that names a topic the bag does not have (a typo, a renamed topic) used to say
    nothing; now a note names it (the topics that are there still read)."""
    from test_mcap_clock import _bag

    _bag(tmp_path / "b.mcap", js_offset=0, imu_offset=0)
    with pytest.warns(
        parsers.ParserWarning, match=re.escape("mapped topic(s) not in the bag: /ft/rigth (-> rfsensor)")
    ):
        trial = parsers.read(tmp_path / "b.mcap", robot=["A0"], mapping={"topics": {"/ft/rigth": "rfsensor"}})
    assert "q" in trial and any(n.startswith("mapped topic(s) not in the bag") for n in trial.notes)


def test_git_lfs_pointer_robot_files(tmp_path: Path, capsys) -> None:
    """The robot loader and the mesh resolver refuse a Git LFS pointer where a URDF, its mapping, a mesh or
    a VRML model should be, naming the file (the URDF was 'malformed at line 1', a mesh a quiet warning);
    the command line prints it as one line and exits 1."""
    import shutil

    from impactlog.cli import main
    from impactlog.errors import ImpactlogError
    from impactlog.robot import load_robot
    from impactlog.robot.data import tetsu

    msg = "a Git LFS pointer, not the file: run git lfs pull: "
    urdf = tmp_path / "bot.urdf"
    urdf.write_text(LFS)
    with pytest.raises(ModelError, match=re.escape(msg + str(urdf.resolve()))):
        load_robot(str(urdf))
    assert main(["robot", str(urdf)]) == 1
    assert capsys.readouterr().err.strip() == f"impactlog: error: {msg}{urdf.resolve()}"

    shipped = Path(tetsu.__file__).parent
    copy = tmp_path / "tetsu"
    shutil.copytree(shipped, copy)
    mapping = tmp_path / "map.toml"
    mapping.write_text(LFS)
    with pytest.raises(ModelError, match=re.escape(msg + str(mapping))):
        load_robot(str(copy / "tetsu.urdf"), mapping=mapping)
    mesh = sorted((copy / "meshes").rglob("*.*"))[0]
    mesh.write_text(LFS)
    with pytest.raises(ModelError, match=re.escape(msg + str(mesh))):
        load_robot(str(copy / "tetsu.urdf"))

    wrl = tmp_path / "robot.wrl"
    wrl.write_text(LFS)
    with pytest.raises(ImpactlogError, match=re.escape(msg) + ".*robot.wrl"):
        load_robot(str(wrl))
