"""Whole-output replacement (issue 16 items 3 and 5): saved trials checked on load, file sets and trial
directories replaced as a whole, leftovers cleaned, concurrent writers serialised."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from impactlog.parsers._common import JointNaming
from impactlog.parsers.datalogger import read_datalogger, write_datalogger
from impactlog.parsers.seqplay import write_pattern

from impactlog import atomic, names
from impactlog.errors import FormatError, StoreError
from impactlog.store import MANIFEST, Signal, Trial

JOINTS = ("A", "B", "C")


def _trial(n: int = 50, value: float = 0.0, extra: bool = True) -> Trial:
    t = np.arange(n, dtype=np.int64) * 5_000_000
    tr = Trial(start_ns=1_403_256_789_000_000_000)
    tr.add(Signal.canonical("q", t, np.full((n, 3), value) + np.arange(3), JOINTS))
    if extra:
        tr.add(Signal.canonical("imu/gyrometer/gyro", t, np.ones((n, 3)) * value, ("wx", "wy", "wz")))
        tr.add(Signal.canonical("wrench/rfsensor", t, np.ones((n, 6)) * value, names.WRENCH_COLUMNS))
    return tr


# --- saved trials: checked on load ---------------------------------------------------------------------
def test_flipped_parquet_bytes_are_found(tmp_path: Path) -> None:
    """Two flipped bytes inside a Parquet data page: a StoreError naming the file (page CRC), not a
    silently changed joint angle."""
    dest = tmp_path / "t"
    rng = np.random.default_rng(0)
    t = np.arange(2000, dtype=np.int64) * 5_000_000
    Trial({"q": Signal.canonical("q", t, rng.normal(size=(2000, 3)), JOINTS)}).save(dest)
    f = dest / "q.parquet"
    data = bytearray(f.read_bytes())
    at = len(data) // 3  # inside a column's data page
    data[at] ^= 0x01
    data[at + 1] ^= 0x01
    f.write_bytes(bytes(data))
    with pytest.raises(StoreError, match=r"damaged or missing signal file \(.*(CRC|checksum).*\): .*q\.parquet$"):
        Trial.load(dest)


def _manifest(dest: Path) -> dict:
    return json.loads((dest / MANIFEST).read_text())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m.pop("signals"), r"'signals' is missing"),
        (lambda m: m.update(robot=3), r"'robot' must be a string, found int"),
        (lambda m: m.update(start_ns="x"), r"'start_ns' must be an integer or null, found a string"),
        (lambda m: m.update(notes=[1]), r"'notes' must be a list of strings"),
        (lambda m: m.update(meta=[]), r"'meta' must be an object, found a list"),
        (lambda m: m["signals"][0].pop("rows"), r"signals\[0\]\.'rows' is missing"),
        (lambda m: m["signals"][0].update(rows=True), r"signals\[0\]\.'rows' must be an integer, found a boolean"),
        (lambda m: m["signals"][0].update(columns="abc"), r"signals\[0\]\.'columns' must be a list of strings"),
        (lambda m: m["signals"][1].update(name="q"), r"signals\[1\]\.'name' 'q' is given twice"),
        (lambda m: m["signals"][1].update(file="q.parquet"), r"signals\[1\]\.'file' 'q.parquet' is given twice"),
        (lambda m: m["signals"].__setitem__(0, 7), r"signals\[0\] must be an object, found int"),
        (lambda m: m.update(role="robot"), r"damaged trial manifest \(unknown trial role 'robot'"),
    ],
)
def test_manifest_schema(tmp_path: Path, edit: object, message: str) -> None:
    """Each kind of missing or mistyped manifest key: one line naming the key and the manifest."""
    dest = tmp_path / "t"
    _trial(5).save(dest)
    m = _manifest(dest)
    edit(m)  # type: ignore[operator]
    (dest / MANIFEST).write_text(json.dumps(m))
    with pytest.raises(StoreError, match=message + r".*trial\.json$"):
        Trial.load(dest)


@pytest.mark.parametrize("bad", ["/etc/passwd", "../../etc/passwd", "../t2/q.parquet", "sub/q.parquet", ".."])
def test_manifest_file_confined_to_the_trial(tmp_path: Path, bad: str) -> None:
    """``file`` must name a file inside the trial directory: absolute paths and ../ are refused unopened."""
    dest = tmp_path / "t"
    _trial(5).save(dest)
    _trial(5, value=9.0).save(tmp_path / "t2")
    m = _manifest(dest)
    m["signals"][0]["file"] = bad
    (dest / MANIFEST).write_text(json.dumps(m))
    with pytest.raises(
        StoreError, match=rf"signals\[0\]\.'file' '{bad}' is not a file name inside the trial directory: .*trial\.json$"
    ):
        Trial.load(dest)


# --- trial directories: replaced as a whole ------------------------------------------------------------
def test_save_crash_between_steps_keeps_a_trial_under_the_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A save killed at the exchange leaves the old trial; the fallback's crash between its two renames
    is repaired by the next save (the old trial put back, leftovers removed)."""
    dest = tmp_path / "t"
    _trial(5, value=1.0).save(dest)

    def die(*a: object) -> bool:
        raise KeyboardInterrupt  # the process stops here

    monkeypatch.setattr(atomic, "_exchange", die)
    with pytest.raises(KeyboardInterrupt):
        _trial(5, value=2.0).save(dest)
    assert Trial.load(dest)["q"].values[0, 0] == 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]

    # no RENAME_EXCHANGE: two renames; stop between them (the old trial aside, the new one in its temp)
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    real = os.replace
    calls = []

    def replace_once(a: object, b: object) -> None:
        calls.append((a, b))
        real(a, b)
        if len(calls) == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "replace", replace_once)
    with pytest.raises(KeyboardInterrupt):
        _trial(5, value=3.0).save(dest)
    monkeypatch.setattr(atomic.os, "replace", real)
    with pytest.raises(StoreError, match=r"an interrupted save left the previous trial at .*\.t\.old-\d+"):
        Trial.load(dest)
    _trial(5, value=4.0).save(dest)
    assert Trial.load(dest)["q"].values[0, 0] == 4.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]


def test_save_with_real_exchange_replaces_in_one_step(tmp_path: Path) -> None:
    """On this system the exchange is one rename(2) call: the old trial is replaced, no leftovers."""
    dest = tmp_path / "t"
    _trial(5, value=1.0).save(dest)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    if not atomic._exchange(a, b):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    assert (b / "x").read_text() == "a"
    _trial(5, value=2.0).save(dest)
    assert Trial.load(dest)["q"].values[0, 0] == 2.0


def test_second_writer_is_refused_while_the_first_holds_the_lock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two writers to one path: the second waits for the lock, then is refused with a clear message."""
    dest = tmp_path / "t"
    monkeypatch.setattr(atomic, "LOCK_WAIT_S", 0.2)
    with atomic.target_lock(dest):
        with pytest.raises(StoreError, match=r"another process is writing .*t \(it holds .*\.t\.lock\); waited 0\.2 s"):
            _trial(5).save(dest)
    with atomic.target_lock(tmp_path / "run"):
        with pytest.raises(FormatError, match=r"another process is writing .*run \(it holds .*\.run\.lock\)"):
            write_datalogger(_trial(5), tmp_path / "run")
    _trial(5).save(dest)  # once released, it goes through
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]
    write_datalogger(_trial(5), tmp_path / "run")


def test_lock_is_exclusive_across_processes(tmp_path: Path) -> None:
    """The lock is an OS lock: a child process cannot take it while we hold it."""
    import subprocess
    import sys

    code = (
        "import sys; from pathlib import Path; from impactlog import atomic\n"
        "try:\n    with atomic.target_lock(Path(sys.argv[1]), wait_s=0.1): print('got')\n"
        "except atomic.OutputBusy as e: print('busy')\n"
    )
    with atomic.target_lock(tmp_path / "t"):
        out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "t")], capture_output=True, text=True)
    assert out.stdout.strip() == "busy", out.stderr
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "t")], capture_output=True, text=True)
    assert out.stdout.strip() == "got"


# --- file sets: replaced as a whole -------------------------------------------------------------------
def test_datalogger_set_replaces_the_old_set(tmp_path: Path) -> None:
    """A smaller set written onto a basename removes the old set's other ports (no 7 s/120 s mix)."""
    write_datalogger(_trial(50, value=1.0), tmp_path / "run")
    assert len(list(tmp_path.glob("run.*"))) == 3
    write_datalogger(_trial(20, value=2.0, extra=False), tmp_path / "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.RobotHardware0_q"]
    assert set(read_datalogger(tmp_path / "run", naming=JointNaming(JOINTS, "toy")).signals) == {"q"}


def test_set_crash_mid_commit_reads_the_new_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Killed after one of three renames: the journal is there, so the reader completes the commit and
    sees the new set whole (never 1 new + 2 old ports); the next write cleans up."""
    write_datalogger(_trial(50, value=1.0), tmp_path / "run")
    real = os.replace
    n = []

    def replace(a: object, b: object) -> None:
        if str(b).endswith(".commit"):
            return real(a, b)
        n.append(b)
        if len(n) == 2:
            raise KeyboardInterrupt
        return real(a, b)

    monkeypatch.setattr(atomic.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        write_datalogger(_trial(30, value=2.0), tmp_path / "run")
    monkeypatch.setattr(atomic.os, "replace", real)
    assert (tmp_path / ".run.commit").exists()
    trial = read_datalogger(tmp_path / "run", naming=JointNaming(JOINTS, "toy"))
    assert {s.rows for s in trial} == {30} and trial["imu/gyrometer/gyro"].values[0, 0] == 2.0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["run.RobotHardware0_q", "run.RobotHardware0_gyrometer", "run.RobotHardware0_rfsensor"]
    )


def test_set_crash_before_commit_keeps_the_old_set_and_cleans_temps(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Killed while writing the temporary files: the old set is untouched; the next write removes the
    temporaries left behind."""
    write_pattern(_trial(50, value=1.0), tmp_path / "p")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    monkeypatch.setattr(atomic, "commit_files", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        write_pattern(_trial(30, value=2.0), tmp_path / "p")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if not p.name.startswith(".")} == before
    monkeypatch.undo()
    write_pattern(_trial(30, value=2.0), tmp_path / "p")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
