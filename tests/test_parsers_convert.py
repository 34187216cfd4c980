"""Tests of the parser registry (parsers/__init__.py) and the ``impactlog convert`` / ``info`` commands."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from impactlog.parsers.datalogger import write_datalogger

from impactlog import names, parsers
from impactlog.cli import main
from impactlog.errors import FormatError
from impactlog.store import Signal, Trial

DATA = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot"
J4 = ("A0", "A1", "A2", "A3")


def _trial() -> Trial:
    t = np.arange(5, dtype=np.int64) * 1_000_000
    trial = Trial(start_ns=1_403_256_789_123_457_000)
    trial.add(Signal.canonical("q", t, np.linspace(-1, 1, 20).reshape(5, 4).round(6), J4))
    trial.add(Signal.canonical("wrench/rfsensor", t, np.ones((5, 6)), names.WRENCH_COLUMNS, frame="rfsensor"))
    trial.add(
        Signal.canonical("base", t, np.tile([0, 0, 0.7, 0, 0, 0, 1.0], (5, 1)), names.POSE_COLUMNS, frame="world")
    )
    trial.add(Signal.canonical("zmp_ref", t, np.tile([0.01, 0, 0.0], (5, 1)), names.XYZ, frame="world"))
    return trial


def test_formats_and_detection(tmp_path: Path) -> None:
    """formats() lists every reader and writer; detect() picks them by extension or file set."""
    fm = {f["name"]: f for f in parsers.formats()}
    read_only = {"mc-rtc", "choreonoid-worldlog", "choreonoid-pseq"}
    assert (
        set(fm)
        == {"datalogger", "hrpsys-seq", "choreonoid-seq", "ros2-mcap", "table", "hrp2-legacy", "trial"} | read_only
    )
    assert all(f["read"] and f["write"] != (n in read_only) for n, f in fm.items())
    write_datalogger(_trial(), tmp_path / "run")
    assert parsers.detect(tmp_path / "run").name == "datalogger"
    assert parsers.detect(tmp_path / "run.sh_zmpOut").name == "datalogger"
    assert parsers.detect(tmp_path / "x.mcap").name == "ros2-mcap"
    assert parsers.detect(tmp_path / "walk.waist").name == "hrpsys-seq"
    with pytest.raises(
        FormatError,
        match=re.escape(
            "unknown format 'hdf5'; known formats: datalogger, hrpsys-seq, choreonoid-seq, choreonoid-pseq, "
            "ros2-mcap, table, hrp2-legacy, mc-rtc, choreonoid-worldlog, trial"
        ),
    ):
        parsers.read(tmp_path / "run", format="hdf5")


def test_every_writer_reads_back_through_the_registry(tmp_path: Path) -> None:
    """parsers.write to each format, parsers.read back: the joint angles survive every format."""
    trial = _trial()
    outs = {
        "trial": tmp_path / "t",
        "ros2-mcap": tmp_path / "o.mcap",
        "choreonoid-seq": tmp_path / "o.seq",
        "table": tmp_path / "o.csv",
        "hrpsys-seq": tmp_path / "pat",
        "datalogger": tmp_path / "dl",
    }
    for fmt, out in outs.items():
        written = parsers.write(trial, out, format=fmt)
        assert written and all(Path(p).exists() for p in written), fmt
        back = parsers.read(out if fmt not in ("hrpsys-seq",) else tmp_path / "pat.pos", robot=list(J4))
        assert np.array_equal(back["q"].values, trial["q"].values), fmt
        assert np.array_equal(back["q"].t_ns, trial["q"].t_ns), fmt


def test_cli_convert_and_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """impactlog convert DataLogger -> MCAP -> pattern set, and impactlog info on the raw logs."""
    write_datalogger(_trial(), tmp_path / "run")
    assert (
        main(
            [
                "convert",
                str(tmp_path / "run.RobotHardware0_q"),
                "-o",
                str(tmp_path / "run.mcap"),
                "--robot",
                str(tmp_path / "nonexistent.urdf"),
            ]
        )
        == 1
    )
    assert "impactlog: error:" in capsys.readouterr().err
    assert main(["convert", str(tmp_path / "run"), "-o", str(tmp_path / "run.mcap")]) == 0
    assert f"wrote {tmp_path / 'run.mcap'}" in capsys.readouterr().out
    assert main(["convert", str(tmp_path / "run.mcap"), "-o", str(tmp_path / "pat"), "--to", "hrpsys-seq"]) == 0
    out = capsys.readouterr().out
    assert "pat.pos" in out and "pat.waist" in out and "pat.zmp" in out
    assert main(["info", str(tmp_path / "run"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["signals"]["q"]["rows"] == 5 and info["start_ns"] == 1_403_256_789_123_457_000
    assert main(["info", str(tmp_path / "pat.pos"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["role"] == "designed"


def test_cli_convert_missing_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A basename that matches nothing: one error line saying what was looked for; nothing written."""
    assert main(["convert", str(tmp_path / "nothing"), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "nothing to read at" in err and "DataLogger set 'nothing.<port>'" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["gone.csv", "gone.tsv", "gone.mcap", "gone.seq", "gone.bin"])
def test_cli_info_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str) -> None:
    """A file named by its extension that does not exist: one error line naming it, no traceback."""
    assert main(["info", str(tmp_path / name)]) == 1
    err = capsys.readouterr().err
    assert "no such file (to read as " in err and err.rstrip().endswith(str(tmp_path / name))
    assert "Traceback" not in err


def test_cli_info_real_pattern(capsys: pytest.CaptureFixture[str]) -> None:
    """impactlog info on the real samplerobot pattern prints its signals and the joint-count note."""
    assert main(["info", str(DATA / "samplerobot-gopos000")]) == 0
    out = capsys.readouterr().out
    assert "zmp_ref" in out and "1999" in out and "has 30 joints but" in out


def test_missing_optional_dependency_gives_pip_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A parser whose package is missing fails with a FormatError that gives the pip install line."""
    import importlib

    real = importlib.import_module

    def fake(name: str, *a: object) -> object:
        if name == "impactlog.parsers.ros2_mcap":
            raise ImportError("No module named 'mcap'", name="mcap")
        return real(name, *a)

    monkeypatch.setattr(importlib, "import_module", fake)
    (tmp_path / "b.mcap").write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(
        FormatError,
        match=re.escape(
            "the ros2-mcap parser needs a missing package (mcap); install it "
            "with: pip install 'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<0.7'"
        ),
    ):
        parsers.read(tmp_path / "b.mcap")


def test_cli_convert_lenient(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A damaged line fails the conversion with file:line; --lenient converts and prints the skipped-line note."""
    write_datalogger(_trial(), tmp_path / "run")
    f = tmp_path / "run.RobotHardware0_rfsensor"
    lines = f.read_text().split("\n")
    lines[2] = lines[2].replace("1.000000", "one", 1)
    f.write_text("\n".join(lines))
    assert main(["convert", str(tmp_path / "run"), "-o", str(tmp_path / "t1"), "--robot", "tetsu"]) == 1
    assert f"'one' is not a number (use --lenient to skip bad lines): {f}:3" in capsys.readouterr().err
    assert not (tmp_path / "t1").exists()
    assert main(["convert", str(tmp_path / "run"), "-o", str(tmp_path / "t2"), "--lenient"]) == 0
    out = capsys.readouterr().out
    assert "note: skipped run.RobotHardware0_rfsensor:3:" in out and f"wrote {tmp_path / 't2'}" in out
