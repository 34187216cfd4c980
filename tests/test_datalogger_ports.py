"""Reading a DataLogger set's chosen ports only (``parsers.read(..., ports=)``, what ``impactlog analyze``
reads): the same signals as the whole read for the ports kept, on the same clock (t = 0 at the earliest
first sample of every port, read or not), and an error for a format that has no ports."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.analysis.source import analysis_ports, read_source
from impactlog.errors import FormatError

SAMPLE = Path(__file__).parents[1] / "sample_logs" / "nailing_datalogger"


def test_chosen_ports_equal_the_whole_read_and_keep_its_clock(tmp_path: Path) -> None:
    for f in SAMPLE.glob("nailing.*"):
        shutil.copy(f, tmp_path / f.name)
    # a port not read that starts 0.5 s before the others: t = 0 stays at its first sample
    tau = next(tmp_path.glob("nailing.*_tau"))
    lines = tau.read_text().splitlines()
    t_first = float(lines[0].split()[0])
    tau.write_text("\n".join([f"{t_first - 0.5:.6f} " + " ".join(lines[0].split()[1:]), *lines]) + "\n")
    whole = parsers.read(tmp_path / "nailing")
    part = read_source(tmp_path / "nailing", only_analysed=True)
    assert names.TAU in whole and names.TAU not in part
    assert names.Q_REF not in part and names.imu_acc("gsensor") not in part
    assert {names.Q, names.DQ, names.ZMP_REF, names.wrench("rhsensor"), names.BASE} <= set(part.signals)
    assert any(p.endswith("_tau") for p in part.meta["ports_not_read"])
    for name, sig in part.signals.items():
        np.testing.assert_array_equal(sig.t_ns, whole[name].t_ns)
        np.testing.assert_array_equal(sig.values, whole[name].values)
        assert sig.columns == whole[name].columns
    assert part.start_ns == whole.start_ns and part.meta.get("time_origin_ns") == whole.meta.get("time_origin_ns")
    # with the commands (a design to compare): the commanded joints are read too
    with_cmd = parsers.read(tmp_path / "nailing", ports=analysis_ports(True))
    assert names.Q_REF in with_cmd and names.TAU not in with_cmd


def test_ports_of_a_format_without_ports_is_an_error() -> None:
    with pytest.raises(FormatError, match="DataLogger"):
        parsers.read(Path(__file__).parents[1] / "sample_logs" / "nailing_trial", ports=lambda leaf: True)
    # the analysis reads any other input whole
    assert names.Q in read_source(Path(__file__).parents[1] / "sample_logs" / "nailing_trial", only_analysed=True)


def test_the_analysis_reads_one_wrist_sensor_and_reports_as_the_whole_read() -> None:
    """Only the wrist sensor analysed is read (the default one, or ``sensor``); the report is the whole
    read's, and a sensor the set does not have still gets the error that lists every wrench."""
    from impactlog.analysis.source import SourceOptions, analyze_source
    from impactlog.errors import AnalysisError

    base = SAMPLE / "nailing"
    part = read_source(base, only_analysed=True)
    assert names.wrench("rhsensor") in part and names.wrench("lhsensor") not in part
    assert any(p.endswith("_lhsensor") for p in part.meta["ports_not_read"])
    left = read_source(base, only_analysed=True, sensor="lhsensor")
    assert names.wrench("lhsensor") in left and names.wrench("rhsensor") not in left
    for sensor in (None, "lhsensor"):
        o = SourceOptions(sensor=sensor)
        got, _, _ = analyze_source(base, o, whole_trial=False)
        want, _, _ = analyze_source(base, o, whole_trial=True)
        assert got.to_dict() == want.to_dict()
    with pytest.raises(AnalysisError, match="rhsensor.*lhsensor|lhsensor.*rhsensor"):
        analyze_source(base, SourceOptions(sensor="nosensor"), whole_trial=False)
