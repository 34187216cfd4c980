"""Impact analysis of the committed sample logs (simulated nailing, three formats, and the swing without nail)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.analysis import analyze_trial
from impactlog.robot import load_robot

SAMPLES = Path(__file__).parents[1] / "sample_logs"
NAILING = ["nailing_trial", "nailing_datalogger/nailing", "nailing_mcap/nailing.mcap"]


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid the samples were simulated with."""
    return load_robot()


def simulator_contacts() -> np.ndarray:
    """The simulator's own head-contact times [s] from the trial sample's events."""
    ev = parsers.read(SAMPLES / "nailing_trial")[names.EVENTS]
    return ev.t_s[ev.values[:, 0] == ev.attrs["codes"].index("impact")]


@pytest.mark.parametrize("sample", NAILING)
def test_three_blows_found_in_every_format(robot, sample: str) -> None:
    """Trial, DataLogger and MCAP samples: the three blows within one 5 ms sample of the simulator's contacts."""
    rep = analyze_trial(parsers.read(SAMPLES / sample), robot=robot)
    contacts = simulator_contacts()
    assert len(rep.impacts) == contacts.size == 3
    for imp, t_sim in zip(rep.impacts, contacts, strict=True):
        assert abs(imp.t_contact_s - t_sim) <= rep.thresholds["sample_period_s"]
        # the nail pushes back (a gentle blow on balsa: the wrist sensor's force is mostly across the motion,
        # its share along it small: 7-11 % at the peak with the collision-free start of examples/nailing.toml)
        assert imp.peak_force_along_motion_n < 0.15 * imp.peak_force_n
        assert imp.tool_speed_after_mps < 0.2 * imp.tool_speed_before_mps
        assert imp.zmp_margin_min_m > 0
        # the swing starts ~0.5 s before contact; the swing-back (about 1 s of motion) ends well after it
        assert 0.3 < imp.t_contact_s - imp.swing_start_s < 0.7 and imp.swing_back_end_s - imp.t_end_s > 0.6


def test_swing_without_nail_has_no_impact_and_differs_from_the_nailing(robot) -> None:
    """The swing in the air has no impact; aligned on the first blow, its ZMP response differs by > 1 cm."""
    swing = parsers.read(SAMPLES / "swing_no_nail" / "swing")
    assert analyze_trial(swing, robot=robot).impacts == ()
    rep = analyze_trial(
        parsers.read(SAMPLES / "nailing_trial"),
        robot=robot,
        no_contact=swing,
        design=parsers.read(SAMPLES / "nailing_design"),
    )
    assert rep.no_contact is not None and rep.no_contact.max_difference_m > 0.01
    assert rep.design is not None and abs(rep.design.contact_time_offset_s) <= 0.005
    assert rep.design.t_contact_designed_s == pytest.approx(rep.impacts[0].t_contact_s, abs=0.005)


def test_zmp_excursion_along_the_swing_on_both_samples(robot) -> None:
    """Along the hammer's motion (+x) from the pre-contact mean: forward with and without the nail (the same
    sign: the motion's own inertia), the nail's effect (with - without) about -10 cm some 70 ms after
    contact, as its reaction pushes the robot back; the swing_no_nail README says these very figures."""
    from impactlog.analysis import format_text

    swing = parsers.read(SAMPLES / "swing_no_nail" / "swing")
    nailing = parsers.read(SAMPLES / "nailing_trial")
    rep = analyze_trial(nailing, robot=robot, no_contact=swing)
    z = rep.no_contact
    assert z is not None and z.axis_source == "tool motion at contact" and z.axis[0] > 0.99
    # the same figures from the raw ZMP of each sample, minus its mean over the last 10 ms before contact
    for trial, tc, value in (
        (nailing, z.t_contact_with_s, z.excursion_along_with_m),
        (swing, z.t_contact_without_s, z.excursion_along_without_m),
    ):
        zmp = trial[names.ZMP]
        t, xy = zmp.t_s, zmp.values[:, :2]
        dxy = xy[(t >= tc) & (t <= tc + 0.3)] - xy[(t >= tc - 0.01) & (t < tc)].mean(axis=0)
        dx = dxy @ np.asarray(z.axis)  # along the tool's motion, as the report signs it
        assert value == pytest.approx(dx[np.argmax(np.abs(dx))], abs=0.003)
    assert 0.02 < z.excursion_along_with_m < z.excursion_along_without_m and not z.opposite_sign
    assert z.effect_along_m < -0.02 and 0.03 < z.effect_along_at_s < 0.12
    text = format_text(rep)
    assert "ZMP excursion along the tool's motion (x +1.00, y +0.00) from the pre-contact mean" in text
    assert f"{z.effect_along_m * 1e3:+.1f} mm at {z.effect_along_at_s:+.3f} s" in text and "(same sign)" in text
    readme = (SAMPLES / "swing_no_nail" / "README.md").read_text(encoding="utf-8")
    assert "opposite sign" not in readme
    for figure in (
        f"{z.excursion_along_with_m * 1e3:+.1f} mm with the nail",
        f"{z.excursion_along_without_m * 1e3:+.1f} mm without",
        "the same sign",
        f"{z.effect_along_m * 1e3:+.1f} mm along the tool's motion",
    ):
        assert figure in readme, figure
