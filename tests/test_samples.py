"""The committed sample logs: every one opens through the public API, its README lists its files with
their checksums, and scripts/make_samples.py regenerates them: exactly what must be exact (file lists,
formats, headers, metadata, times, events), the simulated floats within tolerances stated below."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot
from impactlog.store import Trial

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
    """The README of each folder lists every file in it with its size and SHA-256 (the made samples and the
    shipped third-party OpenHRP sample robot)."""
    row = re.compile(r"^\| `(?P<name>[^`]+)` \| (?P<size>\d+) \| `(?P<sha>[0-9a-f]{64})` \|$", re.M)
    for name in (*FOLDERS, "openhrp_samplerobot"):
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
        # the nail pushes the hand back (a gentle blow: balsa holds it with 35-45 N; the wrist sees 19-26 N along
        # -Xb, less on each blow as the nail goes in)
        assert fx[window].min() < -15.0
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


# How far a regenerated simulated value may be from the committed one. A harmless change (another CPU's
# floating point, a reordered sum in the simulator, a MuJoCo patch release) moves the values by float
# round-off, which the closed-loop simulation keeps small: moving the nail by 1 nm moves every value by
# less than 4e-5 N and 1e-6 rad (printed resolution). The tolerances sit far above that and below anything
# the data can show: 1/5 of the simulated sensor noise (F/T sigma 0.5 N / 0.02 N m, accelerometer
# 0.02 m/s^2, gyro 0.002 rad/s), and for the noiseless kinematics 10 units of DataLogger's 6th decimal
# (1e-5 rad, m); the ZMP from the feet's torques inherits 0.004 N m / 560 N = 7e-6 m -> 1e-5 m. A real
# change does not pass: the nail's resistance +5 % moves the wrist force by 5.6 N and q by 1.5e-4 rad
# (test_a_changed_nail_fails_the_comparison).
FORCE_N, TORQUE_NM = 0.1, 0.004
TOLERANCE: dict[str, float | tuple[float, ...]] = {
    names.Q: 1e-5,  # rad
    names.Q_REF: 1e-5,
    names.DQ: 1e-4,  # rad/s: the joint velocity, 10x the angles' tolerance per second of the servo's bandwidth
    names.TAU: 0.01,  # N m: the servo's torque, the wrist F/T's 0.004 N m times the arm's lever
    names.BASE: 1e-5,  # m, quaternion
    names.ZMP: 1e-5,  # m
    names.ZMP_REF: 1e-5,
    names.imu_acc("gsensor"): 0.004,  # m/s^2
    names.imu_gyro("gyrometer"): 4e-4,  # rad/s
    "nail_depth": 1e-6,  # m: a micrometre of a millimetre-per-blow drive
    **{names.wrench(s): (FORCE_N,) * 3 + (TORQUE_NM,) * 3 for s in names.FORCE_SENSORS},
    names.EVENTS: (0.0, 0.0, FORCE_N),  # code and duration exact (physics steps), the contact's peak force
}


def _signal_problems(made: Any, committed: Any, where: str) -> list[str]:
    """What differs between two Trials beyond the tolerances (names, columns, frames, times exact)."""
    out = []
    if set(made.signals) != set(committed.signals):
        return [f"{where}: signals {sorted(made.signals)} != {sorted(committed.signals)}"]
    for s in committed:
        m = made[s.name]
        if (m.columns, m.unit, m.frame, m.kind, m.attrs) != (s.columns, s.unit, s.frame, s.kind, s.attrs):
            out.append(f"{where}/{s.name}: columns, unit, frame, kind or attrs differ")
        elif not np.array_equal(m.t_ns, s.t_ns):
            out.append(f"{where}/{s.name}: times differ")
        else:
            tol = np.broadcast_to(np.asarray(TOLERANCE.get(s.name, 0.0), dtype=np.float64), (s.values.shape[1],))
            both_nan = np.isnan(m.values) & np.isnan(s.values)
            excess = np.where(both_nan, 0.0, np.abs(m.values - s.values)) - tol
            if not (excess <= 0).all():  # NaN (one side only) fails too
                j = int(np.nanargmax(np.where(np.isnan(excess), np.inf, excess).max(axis=0)))
                d = np.nanmax(np.abs(m.values[:, j] - s.values[:, j]))
                out.append(f"{where}/{s.name}: column {s.columns[j]} differs by {d:.3g} (tolerance {tol[j]:g})")
    return out


# A file's size in a README's file table: within 5 % of the committed one. Sizes and hashes are not what the
# physics or the format fix: a compressed file (MCAP zstd/lz4 chunks, Parquet pages) moves by bytes with the
# float noise TOLERANCE admits (MuJoCo 4.0.1 -> 4.2.0: the 1.8 MB MCAP by 203 bytes, 0.01 %) and by more with
# another compressor or pyarrow version; a DataLogger line moves by a byte where a value within tolerance
# flips its sign at 0. What the files hold is compared by reading them (_signal_problems), which a size
# cannot replace; the 5 % only catches a file that became another kind of file (uncompressed, a column lost).
SIZE_REL = 0.05
_FILE_ROW = re.compile(r"^(\| `[^`]+` \| )(\d+)( \| `)[0-9a-f]{64}(` \|)$", re.M)


def _sizes(text: str) -> dict[str, int]:
    """The sizes in a README's file table by file name."""
    return {m[1].split("`")[1]: int(m[2]) for m in _FILE_ROW.finditer(text)}


def _numbers_masked(text: str) -> tuple[str, list[str]]:
    """Text with every number replaced by '#', and the numbers (simulated figures are compared apart). The
    file table's sizes and hashes are masked apart (see SIZE_REL) and are not among the numbers."""
    text = _FILE_ROW.sub(r"\1bytes\3sha256\4", text)
    text = re.sub(r"MuJoCo [\d.]+|mujoco [\d.]+", "MuJoCo x", text)  # the version is recorded, not compared
    nums = re.findall(r"[-+]?\d+(?:\.\d+)?", text)
    return re.sub(r"[-+]?\d+(?:\.\d+)?", "#", text), nums


def _close(a: str, b: str) -> bool:
    """Two printed figures within one unit of their last digit (a value at a rounding edge may flip)."""
    decimals = len(a.partition(".")[2])
    return abs(float(a) - float(b)) <= 1.01 * 10.0**-decimals


def _text_table(path: Path) -> tuple[list[bytes], list[int]]:
    """A DataLogger file's time fields (exact text) and field count of every line."""
    lines = path.read_bytes().split(b"\n")
    return [ln.split(b" ", 1)[0] for ln in lines], [ln.count(b" ") for ln in lines]


def _mcap_layout(path: Path) -> list[tuple[str, str, str, int]]:
    """(topic, schema, encoding, messages) of every channel of an MCAP file."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    return sorted(
        (c.topic, summary.schemas[c.schema_id].name, c.message_encoding, counts[c.id])
        for c in summary.channels.values()
    )


def compare_samples(made_dir: Path, committed_dir: Path, *, data_only: bool = False) -> list[str]:
    """Every difference between a regenerated sample set and the committed one that matters (see TOLERANCE).

    Args:
        made_dir: the regenerated ``sample_logs``-like directory.
        committed_dir: the committed one.
        data_only: compare the logged data only (not trial.json nor the README texts), for runs whose
            scene was changed on purpose.
    """
    from impactlog.store import Trial

    out: list[str] = []
    for name in FOLDERS:
        made, committed = made_dir / name, committed_dir / name
        mf, cf = {p.name for p in _files(made)}, {p.name for p in _files(committed)}
        if mf != cf:
            out.append(f"{name}: files {sorted(mf ^ cf)} only on one side")
            continue
        readers: list[tuple[str, Callable[[Path], Any]]] = []
        for fname in sorted(cf):
            a, b = made / fname, committed / fname
            if fname == "README.md":
                if data_only:
                    continue
                (ta, na), (tb, nb) = _numbers_masked(a.read_text()), _numbers_masked(b.read_text())
                if ta != tb:
                    out.append(f"{name}/README.md: the text differs (numbers aside)")
                elif not all(_close(x, y) for x, y in zip(na, nb, strict=True)):
                    bad = next((x, y) for x, y in zip(na, nb, strict=True) if not _close(x, y))
                    out.append(f"{name}/README.md: figure {bad[0]} != {bad[1]}")
                sa, sb = _sizes(a.read_text()), _sizes(b.read_text())
                for file, size in sb.items():  # the same names (the masked texts are equal)
                    if abs(sa[file] - size) > SIZE_REL * size:
                        out.append(f"{name}/README.md: {file} is {sa[file]} bytes, committed {size} (> {SIZE_REL:.0%})")
            elif fname == "trial.json":
                if not data_only:
                    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
                    for j in (ja, jb):  # the MuJoCo version is recorded, not compared
                        j.get("meta", {}).pop("simulator", None)
                        j["notes"] = [_numbers_masked(n)[0] if "MuJoCo" in n else n for n in j.get("notes", [])]
                    if ja != jb:
                        out.append(f"{name}/trial.json: the manifest differs (metadata, signal list, scene)")
                readers.append((name, Trial.load))
            elif fname.endswith(".parquet"):
                continue  # read through trial.json
            elif fname.endswith(".mcap"):
                if _mcap_layout(a) != _mcap_layout(b):
                    out.append(f"{name}/{fname}: channels, schemas or message counts differ")
                readers.append((f"{name}/{fname}", lambda d, f=fname: parsers.read(d / f)))
            elif "." in fname and name != "nailing_pattern":  # a DataLogger port file (the pattern: bytes)
                (ta, ca), (tb, cb) = _text_table(a), _text_table(b)
                if ta != tb or ca != cb:
                    out.append(f"{name}/{fname}: lines, fields or time stamps differ")
            elif a.read_bytes() != b.read_bytes():
                out.append(f"{name}/{fname}: differs (must be byte for byte)")
        if name in ("nailing_datalogger", "swing_no_nail"):
            stem = next(iter(cf - {"README.md"})).split(".", 1)[0]
            readers.append((f"{name}/{stem}", lambda d, s=stem: parsers.read(d / s)))
        for where, read in readers:
            out += _signal_problems(read(made), read(committed), where)
    return out


def test_samples_match_what_the_script_makes(tmp_path: Path) -> None:
    """Re-simulating the committed pattern gives every committed sample: exact where it must be, the
    simulated values within TOLERANCE."""
    folders = _script().make(tmp_path, pattern_from=SAMPLES / "nailing_pattern")
    assert [f.name for f in folders] == list(FOLDERS)
    assert compare_samples(tmp_path, SAMPLES) == []


def test_a_changed_nail_fails_the_comparison(tmp_path: Path) -> None:
    """The nail's resistance 5 % higher (35 -> 36.75 N at the start) changes the simulated forces and joints
    beyond the tolerances (the swing without nail is unchanged); moving the nail by 1 nm (float-level noise)
    stays within them."""
    script = _script()
    p = script.pattern_motion(SAMPLES / "nailing_pattern")[1].nail_point
    script.make(
        tmp_path / "nm", pattern_from=SAMPLES / "nailing_pattern", nail={"nail_point": (p[0] + 1e-9, p[1], p[2])}
    )
    assert compare_samples(tmp_path / "nm", SAMPLES, data_only=True) == []
    script.make(tmp_path / "harder", pattern_from=SAMPLES / "nailing_pattern", nail={"tip_resistance_n": 33.25})
    problems = compare_samples(tmp_path / "harder", SAMPLES)
    assert "nailing_trial/trial.json: the manifest differs (metadata, signal list, scene)" in problems
    data = compare_samples(tmp_path / "harder", SAMPLES, data_only=True)
    for where in ("nailing_datalogger/nailing", "nailing_mcap/nailing.mcap", "nailing_trial"):
        assert any(d.startswith(f"{where}/wrench/rhsensor: column") for d in data), where
        assert any(d.startswith(f"{where}/q: column") for d in data), where
    assert not any(d.startswith("swing_no_nail") for d in data)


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


def test_a_file_size_is_compared_within_its_tolerance(tmp_path: Path) -> None:
    """A README's file size may move within SIZE_REL (a compressor's version, float noise) but not beyond;
    its hash is not compared (the files' contents are, by reading them)."""
    import shutil

    shutil.copytree(SAMPLES, tmp_path / "s")
    readme = tmp_path / "s" / "nailing_mcap" / "README.md"
    size = _sizes(readme.read_text())["nailing.mcap"]
    text = readme.read_text()
    readme.write_text(_FILE_ROW.sub(lambda m: f"{m[1]}{round(size * 1.04)}{m[3]}{'0' * 64}{m[4]}", text))
    assert compare_samples(tmp_path / "s", SAMPLES) == []
    readme.write_text(_FILE_ROW.sub(lambda m: f"{m[1]}{round(size * 1.06)}{m[3]}{'0' * 64}{m[4]}", text))
    assert compare_samples(tmp_path / "s", SAMPLES) == [
        f"nailing_mcap/README.md: nailing.mcap is {round(size * 1.06)} bytes, committed {size} (> 5%)"
    ]


def test_readme_sample_figures_are_the_samples_own() -> None:
    """The top-level README's ZMP figures on the bundled samples are what scripts/make_samples.py computes from
    the committed samples (it writes them between its markers)."""
    mod = _script()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    a, b = readme.index(mod.README_BEGIN) + len(mod.README_BEGIN), readme.index(mod.README_END)
    made = mod.readme_zmp_paragraph(
        Trial.load(SAMPLES / "nailing_trial"), parsers.read(SAMPLES / "swing_no_nail" / "swing")
    )
    assert readme[a:b].strip() == made
