"""Tests of the impactlog command line (impactlog.cli) and the installed package layout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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


SAMPLE_WRL = REPO.parent / "shared" / "data" / "openhrp-samplerobot" / "sample.wrl"


@pytest.mark.skipif(not SAMPLE_WRL.exists(), reason="shared data not present")
def test_robot_export_urdf_loads_in_pinocchio(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`impactlog robot sample.wrl --export-urdf DIR` writes a URDF that Pinocchio loads with 29 joints + root."""
    import pinocchio as pin

    assert main(["robot", str(SAMPLE_WRL), "--export-urdf", str(tmp_path / "out")]) == 0
    urdf = tmp_path / "out" / "sample.urdf"
    assert capsys.readouterr().out.strip() == f"wrote {urdf}"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert model.njoints - 2 == 29  # universe and the free root


def test_export_urdf_needs_a_vrml_model(capsys: pytest.CaptureFixture[str]) -> None:
    """--export-urdf on a URDF or no model is a one-line error."""
    assert main(["robot", "--export-urdf", "x"]) == 1
    assert "converts an OpenHRP VRML model (.wrl); found 'None'" in capsys.readouterr().err
