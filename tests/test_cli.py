"""Tests of the impactlog command line (impactlog.cli) and the installed package layout."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from impactlog import names
from impactlog.cli import main
from impactlog.store import Signal, Trial

REPO = Path(__file__).resolve().parents[1]


def saved_trial(tmp_path: Path) -> Path:
    t = np.arange(201, dtype=np.int64) * 5_000_000  # 1 s at 200 Hz
    q = Signal.canonical(names.Q, t, np.zeros((201, 2)), ["RLEG_JOINT0", "RLEG_JOINT1"])
    w = Signal.canonical(names.wrench("rhsensor"), t[::2], np.ones((101, 6)), names.WRENCH_COLUMNS, frame="rhsensor")
    trial = Trial({s.name: s for s in (q, w)}, role=names.ROLE_SIMULATED, robot="tetsu", start_ns=10**18)
    return trial.save(tmp_path / "trial")


def test_info_json_has_the_stable_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`info --json` prints role, robot, duration and per-signal rows/columns/rate/span/unit/frame."""
    path = saved_trial(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["role"], d["robot"], d["duration_s"]) == ("simulated", "tetsu", 1.0)
    w = d["signals"]["wrench/rhsensor"]
    assert w == {
        "rows": 101,
        "columns": list(names.WRENCH_COLUMNS),
        "rate_hz": 100.0,
        "t_start_s": 0.0,
        "t_end_s": 1.0,
        "unit": "N, N m",
        "frame": "rhsensor",
        "kind": "wrench",
    }
    assert d["signals"]["q"]["rate_hz"] == 200.0


def test_info_text_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The terminal table lists every signal with its rate."""
    main(["info", str(saved_trial(tmp_path))])
    out = capsys.readouterr().out
    assert "role simulated, robot tetsu, duration 1.000 s" in out
    assert "wrench/rhsensor  101" in out and "100.0" in out


def test_error_is_one_line_and_exit_1(tmp_path: Path) -> None:
    """An impactlog error prints one line on stderr and exits 1; --debug shows the traceback."""
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "trial.json").write_text("{")
    cmd = [sys.executable, "-m", "impactlog", "info", str(tmp_path / "t")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("impactlog: error: damaged trial manifest")
    r = subprocess.run(cmd[:3] + ["--debug"] + cmd[3:], capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" in r.stderr


def test_usage_error_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown option is a usage error: exit 2."""
    with pytest.raises(SystemExit) as exc:
        main(["info", "--no-such-option"])
    assert exc.value.code == 2


def test_non_editable_install_has_parsers_and_blueprints(tmp_path: Path) -> None:
    """A real wheel build installs impactlog.parsers and impactlog.blueprints from parsers/ and blueprints/."""
    target = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(REPO)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    code = (
        "import impactlog.parsers as p, impactlog.blueprints as b, impactlog, pathlib;"
        "print(pathlib.Path(p.__file__).parent.parent.parent, pathlib.Path(b.__file__).name)"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(target), "PATH": ""},
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(target), "__init__.py"]
    assert (target / "impactlog" / "parsers" / "py.typed").exists()
    assert (target / "impactlog" / "py.typed").exists()
    # every sub-package of the source tree is in the wheel (pyproject lists packages explicitly)
    for init in (REPO / "impactlog").rglob("__init__.py"):
        rel = init.relative_to(REPO)
        assert (target / rel).exists(), f"{rel.parent} is missing from the wheel: add it to pyproject packages"


SAMPLE_WRL = REPO / "sample_logs" / "openhrp_samplerobot" / "sample.wrl"


def test_robot_export_urdf_loads_in_pinocchio(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`impactlog robot sample.wrl --export-urdf DIR` writes a URDF that Pinocchio loads with 29 joints + root."""
    import pinocchio as pin

    assert main(["robot", str(SAMPLE_WRL), "--export-urdf", str(tmp_path / "out")]) == 0
    urdf = tmp_path / "out" / "sample.urdf"
    assert capsys.readouterr().out.strip() == f"wrote {urdf}"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert model.njoints - 2 == 29  # universe and the free root


def _described(urdf: Path) -> dict[str, Any]:
    from impactlog.commands.robot import describe
    from impactlog.robot import load_robot

    d = describe(load_robot(urdf))
    d.pop("urdf")
    return d


def test_export_urdf_of_the_shipped_robot_and_any_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--export-urdf DIR for the shipped robot, a URDF whose meshes are package:// references and the VRML
    model's exported URDF: a folder that loads, moved anywhere, as the same robot (joints, limits, mass,
    half-sitting CoM, sensors, soles, tools), with its meshes beside it."""
    import shutil

    from impactlog.commands.robot import describe
    from impactlog.robot import load_robot

    shipped = describe(load_robot())
    shipped.pop("urdf")
    assert main(["robot", "--export-urdf", str(tmp_path / "a")]) == 0
    assert capsys.readouterr().out == f"wrote {tmp_path / 'a' / 'tetsu.urdf'}\n"
    shutil.move(tmp_path / "a", tmp_path / "moved")  # self-contained
    assert _described(tmp_path / "moved" / "tetsu.urdf") == shipped
    assert len(list((tmp_path / "moved" / "meshes").glob("*.stl"))) == 32
    # a URDF in a ROS-style package, meshes named package://tetsu_description/meshes/...
    pkg = tmp_path / "ws" / "tetsu_description"
    shutil.copytree(tmp_path / "moved" / "meshes", pkg / "meshes")
    text = (
        (tmp_path / "moved" / "tetsu.urdf")
        .read_text()
        .replace('filename="meshes/', 'filename="package://tetsu_description/meshes/')
    )
    (pkg / "urdf").mkdir()
    (pkg / "urdf" / "tetsu.urdf").write_text(text)
    shutil.copy(tmp_path / "moved" / "tetsu.toml", pkg / "urdf" / "tetsu.toml")
    assert main(["robot", str(pkg / "urdf" / "tetsu.urdf"), "--export-urdf", str(tmp_path / "b")]) == 0
    assert 'filename="meshes/RLEG_LINK0.stl"' in (tmp_path / "b" / "tetsu.urdf").read_text()
    shutil.rmtree(tmp_path / "ws")
    assert _described(tmp_path / "b" / "tetsu.urdf") == shipped
    # the VRML model: once through the converter, then its URDF exported again
    assert main(["robot", str(SAMPLE_WRL), "--export-urdf", str(tmp_path / "c")]) == 0
    assert main(["robot", str(tmp_path / "c" / "sample.urdf"), "--export-urdf", str(tmp_path / "d")]) == 0
    assert _described(tmp_path / "d" / "sample.urdf") == _described(tmp_path / "c" / "sample.urdf")


def test_export_urdf_of_a_missing_model_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robot", str(tmp_path / "nope.urdf"), "--export-urdf", str(tmp_path / "x")]) == 1
    assert "unknown robot" in capsys.readouterr().err and not (tmp_path / "x").exists()


HEAVY = ("rerun", "pinocchio", "scipy", "mujoco")
# view and demo (and convert, whose .rrd options come from commands/view.py) import Rerun at module
# top: commands/view.py belongs to the viewer's work; commands.common.add_rerun_args is the cheap
# replacement for rr.script_add_args there. Listed here when they are cheap.
CHEAP_HELP = ("", "info", "robot", "design", "simulate", "analyze", "view", "demo", "convert", "optimize")


@pytest.mark.parametrize("command", CHEAP_HELP)
def test_help_imports_no_heavy_library(command: str) -> None:
    """`impactlog [COMMAND] --help` prints the help without importing Rerun, Pinocchio, SciPy or MuJoCo."""
    argv = [command, "--help"] if command else ["--help"]
    code = (
        "import sys\n"
        "from impactlog.cli import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit as exc:\n"
        "    assert exc.code == 0, exc.code\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    *help_text, heavy = r.stdout.splitlines()
    assert heavy == "", f"`impactlog {command} --help` imported {heavy}"
    assert help_text[0].startswith(f"usage: impactlog {command}".rstrip())


def test_top_level_help_imports_no_numeric_library() -> None:
    """`impactlog --help` lists the commands without importing pandas, pyarrow or numpy (Trial is lazy)."""
    code = (
        "import sys\n"
        "from impactlog.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(','.join(m for m in ('pandas', 'pyarrow', 'numpy') if m in sys.modules))\n"
        "import impactlog\n"
        "print(impactlog.Trial.__module__)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    *_, loaded, trial_module = r.stdout.splitlines()
    assert loaded == "" and trial_module == "impactlog.store"


def test_command_list_matches_the_modules() -> None:
    """The help lines of `impactlog --help` (cli.COMMANDS) are the ones each command module registers."""
    from impactlog.cli import COMMANDS, build_parser

    parser = build_parser()  # every command in full
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert {a.dest: a.help for a in sub._choices_actions} == COMMANDS
    assert list(sub.choices) == list(COMMANDS)


def test_only_the_named_command_is_built() -> None:
    """build_parser(argv) gives the named command its options; the others are names without options."""
    from impactlog.cli import build_parser, command_of

    assert command_of(["--debug", "info", "x"]) == "info"
    assert command_of(["--version"]) is None and command_of(["nosuch"]) is None
    argv = ["--debug", "info", "t", "--json"]
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    assert (args.command, args.paths, args.json, args.debug) == ("info", ["t"], True, True)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert [a.dest for a in sub.choices["view"]._actions] == []  # listed only: not imported


def test_rerun_flags_match_script_add_args() -> None:
    """commands.common.add_rerun_args declares exactly rr.script_add_args' options (dest, default, help)."""
    import rerun as rr

    from impactlog.commands.common import add_rerun_args

    def options(add: Any) -> list[tuple[Any, ...]]:
        p = argparse.ArgumentParser(add_help=False)
        add(p)
        return [(a.option_strings, a.dest, a.default, a.type, a.nargs, a.const, a.help) for a in p._actions]

    assert options(add_rerun_args) == options(rr.script_add_args)


def test_spelled_defaults_agree_with_the_library() -> None:
    """The defaults that the analyze and design help spell out (not to import SciPy/Pinocchio) are the library's."""
    from impactlog.analysis import DetectionParams
    from impactlog.commands import analyze, design
    from impactlog.design import export

    assert analyze.MIN_FORCE_HELP_N == DetectionParams().min_peak_force_n
    assert design.OUTPUTS_HELP == ",".join(export.OUTPUTS)
