"""The shipped robot's joint names kept in the cache (parsers._common.resolve_robot): a read names the joints
without loading the model (Pinocchio), the names are the model's, and anything that changes them (the
model's files, a mapping in force) loads the model again."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from impactlog.parsers._common import resolve_robot

from impactlog.robot import load_robot, loader, robot_options

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "nailing_datalogger" / "nailing"


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "robot-names"


def test_names_from_the_cache_are_the_models(cache: Path) -> None:
    """First the model is loaded and its names kept; then they come from the cache, the model on demand."""
    first = resolve_robot(None)
    assert first.model is not None and len(first.names or ()) == 30
    (memo,) = cache.glob("tetsu-*.json")
    again = resolve_robot(None)
    assert again.model is None and again == first  # names and robot name
    assert resolve_robot("tetsu") == first
    assert again.robot_model() is load_robot()  # loaded when a reader asks for it


def test_a_read_in_a_fresh_process_does_not_load_the_model(cache: Path, tmp_path: Path) -> None:
    """With the names kept, reading a DataLogger set imports no Pinocchio; the trial is the one read with
    the model loaded."""
    code = (
        "import sys\n"
        "from impactlog import parsers\n"
        f"t = parsers.read({str(SAMPLE)!r})\n"
        "print('pinocchio' in sys.modules)\n"
        f"t.save({str(tmp_path)!r} + '/' + sys.argv[1])\n"
    )
    env = {**os.environ, "IMPACTLOG_CACHE_DIR": str(cache.parent)}
    run = [subprocess.run([sys.executable, "-c", code, d], capture_output=True, text=True, env=env) for d in "ab"]
    assert [r.returncode for r in run] == [0, 0], [r.stderr[-500:] for r in run]
    assert [r.stdout.split()[0] for r in run] == ["True", "False"]  # loaded once, then the names kept
    from impactlog.store import Trial

    assert Trial.load(tmp_path / "b").identical(Trial.load(tmp_path / "a"))


def test_changed_files_or_a_mapping_load_the_model(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An edit of the model's mapping gives a new key (the model is loaded again, with its new name); a
    mapping in force (``--robot-mapping``) never uses the kept names."""
    shutil.copytree(loader.SHIPPED_DIR / "tetsu", tmp_path / "data" / "tetsu")
    monkeypatch.setattr(loader, "SHIPPED_DIR", tmp_path / "data")
    monkeypatch.setattr(loader, "_CACHE", {})
    assert resolve_robot(None).robot == "tetsu"
    toml = tmp_path / "data" / "tetsu" / "tetsu.toml"
    toml.write_text(toml.read_text().replace('name = "tetsu"', 'name = "tetsu-edited"', 1))
    monkeypatch.setattr(loader, "_CACHE", {})
    edited = resolve_robot(None)
    assert edited.model is not None and edited.robot == "tetsu-edited"
    assert len(list(cache.glob("tetsu-*.json"))) == 2
    assert resolve_robot(None).model is None  # the edited model's names are kept too
    with robot_options(mapping=toml):
        assert resolve_robot(None).model is not None
