"""Regenerate ``sample_logs/``: simulated logs of the nailing task in the formats the robot world uses.

Run from the repository root: ``.venv/bin/python scripts/make_samples.py [--out sample_logs]``.

1. ``examples/nailing.toml`` is designed with ``impactlog.design`` (the shipped humanoid "tetsu");
2. ``nailing_pattern/``: the designed motion as hrpsys SequencePlayer pattern files (``.pos .waist .zmp``);
   the simulations below read the motion back from these files (exactly: shortest round-trip floats),
   so ``--keep-pattern`` re-simulates the committed pattern without designing again;
3. ``nailing_datalogger/``: the motion simulated in MuJoCo with the nail, 3 blows from the raised posture
   (the task's impact start), seed 0, written as the DataLogger set hrpsys-simulator writes
   (``nailing.tetsu(Robot)0_q`` ...);
4. ``nailing_mcap/``: the same simulated trial as a ROS 2 MCAP file;
5. ``swing_no_nail/``: the same motion, 1 blow, without the nail (the with/without-collision comparison
   of the ZMP analysis), as a DataLogger set.

Every folder gets a README.md saying how it was made, that it is simulated, and the SHA-256 of each file.
Everything is deterministic: running the script twice gives the same bytes. ``tests/test_samples.py``
re-simulates the committed pattern and compares every file with the committed ones, and designs the task
again and compares the pattern: after a change to the robot model, the designer or the simulator, run
this script again and commit ``sample_logs/``.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import sys
import tempfile
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from impactlog import names, parsers
from impactlog.robot import load_robot
from impactlog.simulate import (
    NailScene,
    SimulationOptions,
    event_times,
    load_motion,
    simulate,
    write_datalogger,
    write_mcap,
)
from impactlog.store import Signal, Trial

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "examples" / "nailing.toml"
BLOWS = 3
SEED = 0
# start in the raised posture (the motion's impact_start) so that the samples stay small: the approach
# from half-sitting is in the pattern files; blows every 2.3 s
# self-collision acts as contact (the simulator's default): the designer keeps the motion free of it
# (examples/nailing.toml's start is chosen in the feasible bands with 5 mm clearance)
OPTIONS = {"settle_s": 0.5, "return_s": 0.3, "tail_s": 0.2}


@dataclass(frozen=True)
class Sample:
    """One sample folder: its name, the command line that makes the same data, what it holds, and whether
    it is simulated (else designed)."""

    folder: str
    title: str
    command: str
    what: str
    simulated: bool = True


SIMULATED = (
    "**Simulated data**, not a robot experiment: made by `scripts/make_samples.py` with impactlog's MuJoCo "
    "closed-loop simulation (MuJoCo {mujoco}, 1 kHz physics, joint PD servos of the hrpsys class under an "
    "hrpsys-class stabilizer, rubber-bush feet, a compliant grip, self-collision, a balsa nail whose resistance "
    "grows with its embedded length) of the shipped HRP-2-class humanoid *tetsu*, whose masses and inertias are "
    "documented approximations. Sensor noise is added from a fixed seed; the force/torque and IMU samples are "
    "means over each 5 ms period."
)
DESIGNED = (
    "**Designed data**, not a robot experiment: made by `scripts/make_samples.py` with impactlog's designer "
    "(`impactlog.design`: whole-body IK and the velocity-domain impact profile) from `examples/nailing.toml`, "
    "for the shipped HRP-2-class humanoid *tetsu*. It is the reference motion that the simulated samples play."
)


SAMPLES = (
    Sample(
        "nailing_pattern",
        "Nailing task: the designed motion as hrpsys SequencePlayer pattern files",
        "impactlog design examples/nailing.toml -o nailing_pattern --outputs hrpsys-seq --headless   "
        "(the script writes only .pos .waist .zmp)",
        "`nailing.pos` (time + 30 joint angles [rad], tetsu's joint order = HRP-2's ids 0-29), `nailing.waist` "
        "(time x y z roll pitch yaw of the base link in the world [m, rad]) and `nailing.zmp` (the designed ZMP "
        "in the base-link frame [m]), 200 Hz. Load with hrpsys `seq.loadPattern('nailing', 3.0)` or "
        "`impactlog.parsers.read('nailing.pos')`. Designed, not measured: this is the reference motion.",
        simulated=False,
    ),
    Sample(
        "nailing_datalogger",
        f"Nailing task: {BLOWS} blows on the nail, simulated, as an hrpsys DataLogger set",
        f"impactlog simulate examples/nailing.toml -o nailing_trial --blows {BLOWS} --seed {SEED} "
        "--start impact_start --datalogger nailing_datalogger/nailing",
        "One file per port as hrpsys-simulator's DataLogger writes them (`%.6f` values, trailing space, simulation "
        "time in s): `nailing.tetsu(Robot)0_q`, `_dq`, `_tau` (30 joints), `_rfsensor _lfsensor _rhsensor _lhsensor` "
        "(fx fy fz tx ty tz [N, N m], sensor frame, force the environment applies to the robot), `_gsensor` "
        "(acceleration with gravity [m/s^2]), `_gyrometer` [rad/s], `_WAIST` (base x y z r p y), `sh_qOut` (the "
        "reference), `st_zmp` (ZMP from the foot sensors, base-link frame), 200 Hz. Read with "
        "`impactlog.parsers.read('nailing')`; view with `impactlog demo`.",
    ),
    Sample(
        "nailing_mcap",
        f"Nailing task: the same {BLOWS}-blow simulation as a ROS 2 MCAP file",
        f"impactlog simulate examples/nailing.toml -o nailing_trial --blows {BLOWS} --seed {SEED} "
        "--start impact_start --mcap nailing_mcap/nailing.mcap",
        "The simulated trial (joints, wrenches, IMU, base, ZMP) as ROS 2 messages (profile ros2, cdr), written by "
        "`impactlog.parsers` (format ros2-mcap). The contact events and the nail depth have no ROS 2 message and "
        "are not in it (they are in `nailing_trial/`). Read with `impactlog.parsers.read('nailing.mcap')`.",
    ),
    Sample(
        "nailing_trial",
        f"Nailing task: the same {BLOWS}-blow simulation as an impactlog trial, with the simulator's ground truth",
        "impactlog convert nailing_datalogger/nailing -o nailing_trial   (+ the simulator's events and nail depth)",
        "The DataLogger set above read into impactlog's store (one Parquet file per signal + `trial.json`, role "
        "`simulated`), plus what no hrpsys port carries: `events` (each blow, each contact of the hammer head "
        "with its peak force and duration, the designed impact times) and `nail_depth` [m]. `impactlog demo` "
        "opens it with the designed motion (`nailing_design/`) as the ghost.",
    ),
    Sample(
        "nailing_design",
        "Nailing task: the designed motion as an impactlog trial",
        "impactlog convert nailing_pattern/nailing.pos -o nailing_design   (then, in the script: the window from the "
        "impact start, the task's events, the time shift)",
        "The blow of `nailing_pattern/` (from the task's impact start on: impact segment, swing-back, hold) read "
        "into the store (`q`, `base`, `zmp_ref`, role `designed`) with its `impact` event: the ghost that "
        "`impactlog demo` draws beside the simulated robot. Its times are shifted so that the designed impact "
        "start falls on the first simulated blow (the simulation starts in the raised posture, after the approach).",
        simulated=False,
    ),
    Sample(
        "swing_no_nail",
        "Nailing motion without the nail: 1 blow in the air, simulated, as an hrpsys DataLogger set",
        f"impactlog simulate examples/nailing.toml -o swing_trial --no-nail --seed {SEED} "
        "--start impact_start --datalogger swing_no_nail/swing",
        "The same ports as `nailing_datalogger/`, for the swing with no nail and no block: the hammer passes the "
        "nail point at the designed speed and nothing stops it, so the arm alone stops the hammer. Compare its "
        "ZMP with the nailing trial's after the expected impact (`impactlog analyze nailing_trial --no-contact "
        "swing_no_nail/swing`); the figures below are that comparison's.",
    ),
)


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _readme(sample: Sample, folder: Path, extra: str) -> str:
    files = sorted(p for p in folder.iterdir() if p.name != "README.md")
    lines = [
        f"# {sample.title}",
        "",
        (SIMULATED.format(mujoco=mujoco.__version__) if sample.simulated else DESIGNED),
        "",
        "## What it holds",
        "",
        sample.what,
        "",
        "## How it was made",
        "",
        "```",
        ".venv/bin/python scripts/make_samples.py",
        "```",
        "",
        "The same data from the command line:",
        "",
        "```",
        sample.command,
        "```",
        "",
        extra,
        "",
        "## Files (SHA-256)",
        "",
        "`tests/test_samples.py` re-simulates the committed pattern and checks the result against these files: "
        "file lists, formats, headers, metadata, times and events exactly, the simulated values within "
        "tolerances stated there (a fifth of the simulated sensor noise; 1e-5 rad or m for joints, base and "
        "ZMP), so that float noise of another CPU passes and a changed scene does not; it also designs the task "
        "again and checks the pattern (values within 1e-6).",
        "",
        "| file | bytes | sha256 |",
        "|---|---|---|",
    ]
    lines += [f"| `{p.name}` | {p.stat().st_size} | `{sha256(p)}` |" for p in files]
    return "\n".join(lines) + "\n"


def _summary(trial: Trial) -> str:
    ev = trial[names.EVENTS]
    codes = list(ev.attrs["codes"])
    imp = ev.values[ev.column("code") == codes.index("impact")]
    t_imp = ev.t_s[ev.column("code") == codes.index("impact")]
    t_des = ev.t_s[ev.column("code") == codes.index("designed_impact")]
    parts = [
        f"Duration {trial.duration_s:.2f} s; designed impacts at {', '.join(f'{t:.3f}' for t in t_des) or '(none)'} s; "
    ]
    if imp.size:
        parts.append(
            "simulated impacts at "
            + ", ".join(f"{t:.3f} s ({v[2]:.0f} N peak, {v[1] * 1e3:.0f} ms)" for t, v in zip(t_imp, imp, strict=True))
        )
    else:
        parts.append("no impact (nothing in the hammer's way)")
    if "nail_depth" in trial:
        parts.append(f"; the nail was driven {trial['nail_depth'].values[-1, 0] * 1e3:.2f} mm")
    coll = ev.values[ev.column("code") == codes.index("self_collision")]
    if coll.size:
        pairs = sorted({ev.attrs["self_collision_pairs"][int(v)] for v in coll[:, 2]})
        parts.append(
            f"; self-collision {', '.join(pairs)}: {coll.shape[0]} contact(s), {coll[:, 1].sum():.2f} s in all, "
            f"deepest {max(ev.attrs['self_collision_depth_m']) * 1e3:.1f} mm (reported, not acting: the designed "
            "motion passes the hammer through the robot there; `impactlog simulate` makes it a contact by default)"
        )
    sat = ev.values[ev.column("code") == codes.index("torque_saturation")]
    if sat.size:
        joints = sorted({ev.attrs["joints"][int(v)] for v in sat[:, 2]})
        parts.append(f"; torque saturation {sat[:, 1].sum() * 1e3:.0f} ms in all ({', '.join(joints)})")
    return "".join(parts) + "."


def zmp_comparison_text(nailing: Trial, swing: Trial) -> str:
    """What ``impactlog analyze nailing_trial --no-contact swing_no_nail/swing`` finds about the ZMP, in words."""
    from impactlog.analysis import analyze_trial

    z = analyze_trial(nailing, robot=load_robot(), no_contact=swing).no_contact
    assert z is not None
    x, y = (round(c, 2) + 0.0 for c in z.axis)  # + 0.0: no "-0.00"
    if z.opposite_sign:
        why = "opposite signs: the nail's reaction outweighs the motion's own inertia"
    else:
        way = "forward" if z.excursion_along_without_m > 0 else "backward"
        why = (
            f"the same sign: the motion's own inertia (the arm stopping the hammer, the swing-back) moves the ZMP "
            f"{way} in both runs"
        )
    return (
        f"ZMP excursion along the tool's motion at the first blow (x {x:+.2f}, y {y:+.2f}), from "
        f"the mean of the last 10 ms before contact: {z.excursion_along_with_m * 1e3:+.1f} mm with the nail "
        f"({z.excursion_along_with_at_s * 1e3:.0f} ms after contact), {z.excursion_along_without_m * 1e3:+.1f} mm "
        f"without ({z.excursion_along_without_at_s * 1e3:.0f} ms after): {why}. The nail's own effect is the "
        f"difference, {z.effect_along_m * 1e3:+.1f} mm along the tool's motion "
        f"{z.effect_along_at_s * 1e3:.0f} ms after contact"
        + (": its reaction pushes the robot back." if z.effect_along_m < 0 else ".")
    )


README_BEGIN = "<!-- make_samples: zmp -->"
README_END = "<!-- /make_samples: zmp -->"


def readme_zmp_paragraph(nailing: Trial, swing: Trial) -> str:
    """The top-level README's paragraph on ``impactlog analyze``'s ZMP comparison of the bundled samples."""
    from impactlog.analysis import analyze_trial

    z = analyze_trial(nailing, robot=load_robot(), no_contact=swing).no_contact
    assert z is not None
    if z.opposite_sign:
        both = "opposite signs: the nail's reaction outweighs the motion's own inertia"
    else:
        way = "forward" if z.excursion_along_without_m > 0 else "back"
        both = f"both runs move {way} (the motion's own inertia, with the stabilizer in the loop)"
    return (
        "The last line of that report compares the ZMP with the run without the nail, signed along the hammer's\n"
        f"motion: {both}: {z.excursion_along_with_m * 1e3:+.1f} mm with the nail, "
        f"{z.excursion_along_without_m * 1e3:+.1f} mm without;\n"
        f"the nail's own effect is the difference, {z.effect_along_m * 1e3:+.1f} mm"
        + (" (pushed back)" if z.effect_along_m < 0 else "")
        + f" {z.effect_along_at_s * 1e3:.0f} ms after contact."
    )


def update_readme(readme: Path, paragraph: str) -> bool:
    """Replace the text between ``README_BEGIN`` and ``README_END`` in ``readme``; False when it has no markers."""
    text = readme.read_text(encoding="utf-8")
    a, b = text.find(README_BEGIN), text.find(README_END)
    if a < 0 or b < a:
        return False
    new = text[: a + len(README_BEGIN)] + "\n" + paragraph + "\n" + text[b:]
    if new != text:
        readme.write_text(new, encoding="utf-8")
    return True


def _save(trial: Trial, folder: Path) -> None:
    """``Trial.save`` into an existing (empty) sample folder."""
    trial.save(folder)


def design_pattern(folder: Path) -> None:
    """Design ``examples/nailing.toml`` and write its pattern files ``nailing.pos .waist .zmp`` into ``folder``."""
    inp = load_motion(TASK, robot=load_robot())
    motion = inp.motion
    pattern = motion.with_signals([motion[n] for n in (names.Q, names.BASE, names.ZMP_REF)])
    parsers.write(pattern, folder / "nailing", format="hrpsys-seq")


def pattern_motion(folder: Path) -> tuple[Trial, NailScene]:
    """The designed motion read back from the pattern files (exact: they hold shortest round-trip floats),
    with the task's ``impact_start`` and ``impact`` events and the task's nail scene."""

    from impactlog.design.task import load_task

    task = load_task(TASK)
    trial = parsers.read(folder / "nailing.pos")
    motion = Trial(
        signals=dict(trial.signals), role=names.ROLE_DESIGNED, robot="tetsu", sources=[str(TASK.relative_to(ROOT))]
    )
    t0 = int(motion[names.Q].t_ns[0])
    t_start = task.approach.duration_s + task.approach.hold_s
    t_impact = t_start + task.impact.duration_s
    ev = Signal.canonical(
        names.EVENTS,
        np.array([t0 + round(t_start * names.NS_PER_S), t0 + round(t_impact * names.NS_PER_S)], dtype=np.int64),
        np.array([[0.0, task.impact.duration_s, 0.0], [1.0, 0.0, 0.0]]),
        names.EVENT_COLUMNS,
        attrs={"codes": ["impact_start", "impact"]},
    )
    motion.add(ev)
    point = task.posture(task.impact.target).tool.position
    return motion, NailScene(nail_point=point)


def make(out: Path, *, pattern_from: Path | None = None, nail: Mapping[str, Any] | None = None) -> list[Path]:
    """Write every sample folder under ``out`` (replacing them); returns the folders.

    Args:
        out: where the sample folders go.
        pattern_from: a folder with the designed pattern files to simulate (the committed
            ``sample_logs/nailing_pattern``); None designs the task afresh.
        nail: ``NailScene`` fields to change (e.g. ``{"resistance_n_per_m": 1200.0}``), for the tests that
            check what a changed scene does to the samples; None: the samples' scene.
    """
    robot = load_robot()
    folders = []
    for sample in SAMPLES:
        folder = out / sample.folder
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        folders.append(folder)
    # 1. the designed motion as pattern files (designed here, or the given ones)
    pat = out / "nailing_pattern"
    if pattern_from is None:
        design_pattern(pat)
    else:
        for ext in ("pos", "waist", "zmp"):
            shutil.copyfile(pattern_from / f"nailing.{ext}", pat / f"nailing.{ext}")
    motion, scene = pattern_motion(pat)
    if nail:
        scene = replace(scene, **nail)
    # 2./3. nailing, 3 blows from the raised posture
    start = float(event_times(motion, "impact_start")[0])
    nailing = simulate(
        robot, motion, scene=scene, options=SimulationOptions(blows=BLOWS, seed=SEED, start_s=start, **OPTIONS)
    )
    write_datalogger(nailing, out / "nailing_datalogger" / "nailing", robot=robot)
    with warnings.catch_warnings():  # said in the README: events and nail_depth have no ROS 2 message
        warnings.filterwarnings("ignore", message="not written to MCAP")
        write_mcap(nailing, out / "nailing_mcap" / "nailing.mcap")
    # 4. the swing in the air
    swing = simulate(
        robot,
        motion,
        scene=scene.without_nail(),
        options=SimulationOptions(blows=1, seed=SEED, start_s=start, **OPTIONS),
    )
    write_datalogger(swing, out / "swing_no_nail" / "swing", robot=robot)
    # 5. the trials the demo opens: the DataLogger set as read by the parsers + the simulator's ground truth

    logged = parsers.read(out / "nailing_datalogger" / "nailing")
    trial = Trial(
        signals={**logged.signals, names.EVENTS: nailing[names.EVENTS], "nail_depth": nailing["nail_depth"]},
        role=names.ROLE_SIMULATED,
        robot=robot.name,
        sources=["nailing_datalogger/nailing"],
        notes=list(nailing.notes),
        meta={k: v for k, v in nailing.meta.items() if k != "time_origin_ns"},
    )
    _save(trial, out / "nailing_trial")
    # the blow the simulation repeats (from the impact start), on the simulation's clock: the designed
    # impact start at the first simulated blow's start
    offset_ns = round((OPTIONS["settle_s"] - start) * names.NS_PER_S)
    t_start_ns = int(motion[names.Q].t_ns[0]) + round(start * names.NS_PER_S)
    design = Trial(
        signals=dict(motion.window(t_start_ns, None).signals),
        role=names.ROLE_DESIGNED,
        robot=robot.name,
        sources=["nailing_pattern/nailing.pos"],
        notes=[
            f"designed from examples/nailing.toml: the blow from the impact start ({start:g} s) on, shifted by "
            f"{offset_ns / 1e9:+.3f} s onto the clock of the first simulated blow (nailing_trial)"
        ],
        meta={"shifted_ns": offset_ns, "from_s": start},
    ).shifted(offset_ns)
    _save(design, out / "nailing_design")
    extras = {
        "nailing_pattern": f"Duration {motion.duration_s:.2f} s; the designed impact is at "
        f"{', '.join(f'{t:.3f}' for t in event_times(motion, 'impact'))} s, with the hammer head on the nail "
        f"point {tuple(scene.nail_point)} m.",
        "nailing_datalogger": _summary(nailing),
        "nailing_mcap": _summary(nailing),
        "swing_no_nail": _summary(swing)
        + "\n\n"
        + zmp_comparison_text(trial, parsers.read(out / "swing_no_nail" / "swing")),
        "nailing_trial": _summary(nailing),
        "nailing_design": f"Duration {design.duration_s:.2f} s, shifted by {offset_ns / 1e9:+.3f} s.",
    }
    for sample, folder in zip(SAMPLES, folders, strict=True):
        (folder / "README.md").write_text(_readme(sample, folder, extras[sample.folder]), encoding="utf-8")
    return folders


def main(argv: list[str] | None = None) -> int:
    """Command line: regenerate into ``--out`` (default ``sample_logs/``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "sample_logs")
    ap.add_argument(
        "--keep-pattern",
        action="store_true",
        help="simulate the committed pattern files instead of designing the task again",
    )
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:  # build beside, then move into place
        keep = args.out / "nailing_pattern" if args.keep_pattern else None
        folders = make(Path(tmp), pattern_from=keep)
        args.out.mkdir(parents=True, exist_ok=True)
        for f in folders:
            dest = args.out / f.name
            if dest.exists():
                shutil.rmtree(dest)
            shutil.move(str(f), dest)
            size = sum(p.stat().st_size for p in dest.iterdir())
            print(f"wrote {dest} ({size / 1e6:.2f} MB, {len(list(dest.iterdir()))} files)")
    readme = args.out.parent / "README.md"
    if readme.is_file():
        text = readme_zmp_paragraph(
            Trial.load(args.out / "nailing_trial"), parsers.read(args.out / "swing_no_nail" / "swing")
        )
        if update_readme(readme, text):
            print(f"updated the sample figures in {readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
