"""The committed sample logs: every one opens through the public API, its README lists its files with
their checksums, and scripts/make_samples.py regenerates them byte for byte."""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot

ROOT = Path(__file__).parents[1]
SAMPLES = ROOT / "sample_logs"
FOLDERS = ("nailing_pattern", "nailing_datalogger", "nailing_mcap", "nailing_trial", "nailing_design", "swing_no_nail")


def _script():
    spec = importlib.util.spec_from_file_location("make_samples", ROOT / "scripts" / "make_samples.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["make_samples"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file())


def test_every_sample_folder_is_there_with_a_readme() -> None:
    """Each sample folder exists, says it is simulated (or designed), and the whole set stays small (< 8 MB)."""
    total = 0
    for name in FOLDERS:
        folder = SAMPLES / name
        readme = (folder / "README.md").read_text(encoding="utf-8")
        assert ("**Simulated data**" in readme) != ("**Designed data**" in readme)
        assert "not a robot experiment" in readme
        assert "scripts/make_samples.py" in readme
        total += sum(p.stat().st_size for p in _files(folder))
    assert total < 8_000_000


def test_readme_checksums_match_the_files() -> None:
    """The README of each folder lists every file in it with its size and SHA-256."""
    row = re.compile(r"^\| `(?P<name>[^`]+)` \| (?P<size>\d+) \| `(?P<sha>[0-9a-f]{64})` \|$", re.M)
    for name in FOLDERS:
        folder = SAMPLES / name
        listed = {m["name"]: (int(m["size"]), m["sha"]) for m in row.finditer((folder / "README.md").read_text())}
        files = {p.name: p for p in _files(folder) if p.name != "README.md"}
        assert set(listed) == set(files), name
        for fname, (size, sha) in listed.items():
            data = files[fname].read_bytes()
            assert (len(data), hashlib.sha256(data).hexdigest()) == (size, sha), f"{name}/{fname}"


def test_nailing_datalogger_opens_with_the_impacts() -> None:
    """The DataLogger set reads as a Trial whose wrist force points along -Xb at each designed impact."""
    trial = parsers.read(SAMPLES / "nailing_datalogger" / "nailing")
    assert {
        names.Q,
        names.DQ,
        names.TAU,
        names.Q_REF,
        names.BASE,
        names.ZMP,
        names.imu_acc("gsensor"),
        names.imu_gyro("gyrometer"),
    } <= set(trial.signals)
    assert all(names.wrench(s) in trial for s in names.FORCE_SENSORS)
    assert trial[names.Q].values.shape[1] == 30
    assert trial[names.Q].rate_hz == pytest.approx(200.0)
    robot = load_robot()
    rot = frame_pose(robot, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    fx = np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])[:, 0]
    t = trial[names.wrench("rhsensor")].t_s
    readme = (SAMPLES / "nailing_datalogger" / "README.md").read_text()
    designed = [float(x) for x in re.search(r"designed impacts at ([\d., ]+) s", readme)[1].split(", ")]
    assert len(designed) == 3
    for td in designed:
        window = (t > td - 0.01) & (t < td + 0.06)
        assert fx[window].min() < -50.0
    fz = trial[names.wrench("rfsensor")].column("fz") + trial[names.wrench("lfsensor")].column("fz")
    assert np.median(fz) == pytest.approx(sum(i.mass for i in robot.model.inertias) * 9.81, rel=0.05)


def test_swing_without_nail_opens_without_impact() -> None:
    """The swing in the air reads back; its wrist force along Xb at the designed impact is the hand's
    deceleration (positive), where the nailing trial shows the blow (negative)."""
    trial = parsers.read(SAMPLES / "swing_no_nail" / "swing")
    robot = load_robot()
    rot = frame_pose(robot, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    fx = np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])[:, 0]
    t = trial[names.Q].t_s
    assert fx.min() > -40.0  # the swing's own inertia only, no blow
    near = (t > 0.99) & (t < 1.05)  # the designed impact is at 1.0 s
    assert fx[near].max() > 20.0


def test_mcap_and_pattern_open() -> None:
    """The MCAP file holds the simulated joints and wrenches; the pattern set the designed motion."""
    mcap = parsers.read(SAMPLES / "nailing_mcap" / "nailing.mcap")
    dl = parsers.read(SAMPLES / "nailing_datalogger" / "nailing")
    assert mcap[names.Q].rows == dl[names.Q].rows
    assert np.abs(mcap[names.Q].values - dl[names.Q].values).max() < 1e-6
    assert names.wrench("rhsensor") in mcap
    pattern = parsers.read(SAMPLES / "nailing_pattern" / "nailing.pos")
    assert {names.Q, names.BASE} <= set(pattern.signals)
    assert pattern[names.Q].values.shape[1] == 30


def test_samples_match_what_the_script_makes(tmp_path: Path) -> None:
    """Re-simulating the committed pattern gives every committed sample file byte for byte."""
    folders = _script().make(tmp_path, pattern_from=SAMPLES / "nailing_pattern")
    assert [f.name for f in folders] == list(FOLDERS)
    for folder in folders:
        made = {p.name: p.read_bytes() for p in _files(folder)}
        committed = {p.name: p.read_bytes() for p in _files(SAMPLES / folder.name)}
        assert set(made) == set(committed), folder.name
        for fname in made:
            assert made[fname] == committed[fname], f"{folder.name}/{fname} differs from what the script makes"


def test_pattern_matches_a_fresh_design(tmp_path: Path) -> None:
    """Designing examples/nailing.toml again gives the committed pattern: same rows and times, values within
    1e-6 (rad, m) so that floating-point noise of a refactored designer passes and a changed design does
    not (then run scripts/make_samples.py and commit sample_logs/)."""
    _script().design_pattern(tmp_path)
    for ext in ("pos", "waist", "zmp"):
        made = np.loadtxt(tmp_path / f"nailing.{ext}")
        committed = np.loadtxt(SAMPLES / "nailing_pattern" / f"nailing.{ext}")
        assert made.shape == committed.shape, f"nailing.{ext}"
        assert np.array_equal(made[:, 0], committed[:, 0]), f"nailing.{ext} times"
        assert np.abs(made[:, 1:] - committed[:, 1:]).max() < 1e-6, f"nailing.{ext}"
