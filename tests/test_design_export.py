"""Tests of impactlog.design.export and ``impactlog design``: files read back by our parsers and Rerun."""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.cli import main
from impactlog.design import design, load_task
from impactlog.design.export import pattern_trial, write_outputs
from impactlog.errors import DesignError
from impactlog.store import Trial
from impactlog.stream import design_preview

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(scope="module")
def nailing():
    """The designed nailing example (no self-collision check: the motion tests cover it)."""
    task = load_task(EXAMPLES / "nailing.toml")
    return design(dc.replace(task, checks=dc.replace(task.checks, self_collision=False)))


def test_pattern_files_read_back_equal(nailing, tmp_path):
    """The exported .pos/.zmp/.waist read back by our parser equal the designed Trial at 200 Hz."""
    out = write_outputs(nailing, tmp_path, outputs=("hrpsys-seq",))
    assert sorted(p.suffix for p in out.files) == [".hip", ".pos", ".waist", ".zmp"]
    back = parsers.read(tmp_path / "nailing.pos")
    des = nailing.trial
    assert back["q"].columns == des["q"].columns
    np.testing.assert_array_equal(back["q"].t_ns, des["q"].t_ns)
    assert np.all(np.diff(back["q"].t_ns) == 5_000_000)
    np.testing.assert_array_equal(back["q"].values, des["q"].values)  # bit for bit
    np.testing.assert_allclose(back["base"].values[:, :3], des["base"].values[:, :3], atol=1e-12)
    qb, qd = back["base"].values[:, 3:], des["base"].values[:, 3:]
    np.testing.assert_allclose(np.abs(np.sum(qb * qd, axis=1)), 1.0, atol=1e-12)  # same rotation
    np.testing.assert_allclose(back[names.ZMP_REF].values, des[names.ZMP_REF].values, atol=1e-12)
    # the .zmp file itself is in the base-link frame (hrpsys): R^T (p_world - p_base)
    from scipy.spatial.transform import Rotation

    rows = np.loadtxt(tmp_path / "nailing.zmp")
    b = des["base"].values
    local = Rotation.from_quat(b[:, 3:]).inv().apply(des[names.ZMP_REF].values - b[:, :3])
    np.testing.assert_allclose(rows[:, 1:], local, atol=1e-9)
    assert np.all(rows[:, 3] < -0.6)  # about minus the waist height


def test_pattern_trial_hip_is_base_rpy(nailing):
    """.hip holds the base roll pitch yaw."""
    tr = pattern_trial(nailing)
    assert set(tr.signals) == {"q", "base", "zmp_ref", "hip"}
    assert np.abs(tr["hip"].values).max() < 0.2  # the body stays nearly upright


def test_trial_and_rrd_outputs(nailing, tmp_path):
    """The saved trial loads identical; the .rrd preview is a real Rerun recording with the designed robot."""
    out = write_outputs(nailing, tmp_path, outputs=("trial", "rrd"), preview=design_preview)
    loaded = Trial.load(tmp_path / "nailing.trial")
    assert loaded.identical(nailing.trial)
    rrd = tmp_path / "nailing.rrd"
    assert rrd in out.files and rrd.stat().st_size > 10_000
    from rerun.chunk import RrdReader

    t_imp = round(nailing.impact_time_s * names.NS_PER_S)
    paths, speed = set(), {}
    for chunk in RrdReader(rrd).stream():
        paths.add(chunk.entity_path)
        if chunk.entity_path.startswith("/plots/tool_speed") and not chunk.is_static:
            rb = chunk.to_record_batch()
            col = next(c for c in rb.schema.names if c.endswith(":scalars"))
            t = rb.column("time").cast("int64").to_pylist()
            speed.update({ti: row[0] for ti, row in zip(t, rb.column(col).to_pylist(), strict=True) if row})
    assert any(p.startswith("/designed") for p in paths)
    # the streamed |v| of the head at impact is the designed head speed (all along Xb at impact)
    assert speed[t_imp] == pytest.approx(np.linalg.norm(nailing.tool_velocity_at_impact[:3]), abs=1e-4)


def test_unknown_output_name(nailing, tmp_path):
    """An unknown output name lists the valid ones."""
    with pytest.raises(DesignError, match=r"unknown output\(s\) pdf; expected some of: trial, hrpsys-seq"):
        write_outputs(nailing, tmp_path, outputs=("pdf",))


def test_cli_design_json(tmp_path, capsys):
    """`impactlog design nailing.toml -o OUT --json --headless` prints the summary and writes the files."""
    code = main(["design", str(EXAMPLES / "nailing.toml"), "-o", str(tmp_path), "--json", "--headless",
                 "--outputs", "trial,hrpsys-seq"])  # fmt: skip
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["tool_speed_at_impact_mps"] == pytest.approx(1.33, abs=0.05)
    assert s["impact_time_s"] == pytest.approx(3.2)
    assert s["min_zmp_margin_m"] > 0.005
    assert {j["name"] for j in s["joints"]} >= {f"RARM_JOINT{i}" for i in range(6)}
    assert str(tmp_path / "nailing.pos") in s["files"]
    assert (tmp_path / "nailing.trial" / "trial.json").is_file()


def test_cli_refuses_limit_breaking_motion_without_force(tmp_path, capsys):
    """A motion over a limit is not written without --force; with --force it is."""
    text = (
        (EXAMPLES / "nailing.toml")
        .read_text()
        .replace("[checks]\n", "[checks]\nvelocity_scale = 0.5\nself_collision = false\n")
    )
    task = tmp_path / "fast.toml"
    task.write_text(text)
    out = tmp_path / "out"
    code = main(["design", str(task), "-o", str(out), "--headless", "--outputs", "hrpsys-seq"])
    err = capsys.readouterr().err
    assert code == 1
    assert "impactlog: error: task 'nailing': the motion breaks " in err
    assert "RARM_JOINT3 velocity 3.039 rad/s exceeds its limit 2.500 rad/s" in err
    assert "nothing written (use --force to write it anyway)" in err
    assert not (out / "nailing.pos").exists()
    code = main(["design", str(task), "-o", str(out), "--headless", "--outputs", "hrpsys-seq", "--force"])
    assert code == 0 and (out / "nailing.pos").is_file()
    assert "LIMIT: RARM_JOINT3 velocity" in capsys.readouterr().out


def test_choreonoid_and_mcap_read_back(nailing, tmp_path):
    """The .seq (Choreonoid BodyMotion) and .mcap (ROS 2) outputs read back with the designed joints."""
    out = write_outputs(nailing, tmp_path, outputs=("choreonoid-seq", "ros2-mcap"))
    assert [f.name for f in out.files] == ["nailing.seq", "nailing.mcap"]
    des = nailing.trial
    seq = parsers.read(tmp_path / "nailing.seq")
    np.testing.assert_array_equal(seq["q"].values, des["q"].values)
    np.testing.assert_array_equal(seq["q"].t_ns, des["q"].t_ns)
    mc = parsers.read(tmp_path / "nailing.mcap")
    np.testing.assert_array_equal(mc["q"].values, des["q"].select(mc["q"].columns).values)
    np.testing.assert_array_equal(mc["q"].t_ns - mc["q"].t_ns[0], des["q"].t_ns)
    assert "tool_position" in mc


def test_outputs_do_not_clobber_other_data(nailing, tmp_path):
    """An existing directory that is not a saved trial is never replaced; nothing is written then."""
    (tmp_path / "nailing.trial").mkdir()
    (tmp_path / "nailing.trial" / "notes.txt").write_text("mine")
    with pytest.raises(
        DesignError, match=r"refusing to overwrite '.*nailing\.trial': it exists and is not a saved trial"
    ):
        write_outputs(nailing, tmp_path, outputs=("trial", "hrpsys-seq"))
    assert (tmp_path / "nailing.trial" / "notes.txt").read_text() == "mine"
    assert not (tmp_path / "nailing.pos").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nailing.trial"]  # no scratch directory left
    out = write_outputs(nailing, tmp_path / "again", outputs=("trial", "hrpsys-seq"))
    again = write_outputs(nailing, tmp_path / "again", outputs=("trial", "hrpsys-seq"))  # replaces its own
    assert [p.name for p in again.files] == [p.name for p in out.files]
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == sorted(p.name for p in out.files)


def test_rrd_output_needs_the_streamer(nailing, tmp_path):
    """The designer does not import the streamer: 'rrd' without a preview is refused, and nothing is written."""
    with pytest.raises(DesignError, match=r"pass preview=impactlog.stream.design_preview"):
        write_outputs(nailing, tmp_path / "out", outputs=("trial", "rrd"))
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
