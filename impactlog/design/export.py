"""Outputs of a designed motion: the store, hrpsys SequencePlayer files, Choreonoid .seq, MCAP, Rerun.

The file formats are the parsers' (``impactlog.parsers.write``); the preview is the streamer's
(``impactlog.stream.design_preview``, passed in as ``preview``: the streamer sits above the designer).
Nothing here knows a format.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import impactlog.parsers as parsers
from impactlog import names
from impactlog.design.motion import Design
from impactlog.errors import DesignError
from impactlog.spatial import matrix_to_rpy, quat_to_matrix
from impactlog.store import Signal, Trial, is_trial_dir


class Preview(Protocol):
    """Writes a designed trial's Rerun preview into ``recording``, or else into the ``.rrd`` file ``path``;
    returns the files written (``impactlog.stream.design_preview``)."""

    def __call__(self, trial: Trial, path: Path | None, *, recording_id: str, recording: Any = None) -> list[Path]: ...


OUTPUTS = ("trial", "hrpsys-seq", "choreonoid-seq", "ros2-mcap", "rrd")
"""Every output ``write_outputs`` can produce, by name."""


@dataclass
class Outputs:
    """What ``write_outputs`` wrote.

    Attributes:
        files: paths written (a trial directory counts as one path).
    """

    files: list[Path] = field(default_factory=list)


def pattern_trial(d: Design) -> Trial:
    """The signals an hrpsys SequencePlayer pattern holds: ``q`` (.pos), ``base`` (.waist), ``zmp_ref``
    (.zmp, written in the base-link frame by the parsers' writer) and ``hip`` (.hip: base roll pitch yaw).

    Note that hrpsys ``loadPattern`` ignores ``.waist`` when ``.hip`` exists; both are written because
    other loaders (Choreonoid's HRPSYS-SEQ-FILE-SET import) read ``.hip``.
    """
    tr = d.trial
    base = tr[names.BASE]
    rpy = matrix_to_rpy(quat_to_matrix(base.values[:, 3:7]))
    hip = Signal("hip", base.t_ns, rpy, ("r", "p", "y"), unit="rad", frame="world")
    return tr.with_signals([tr[names.Q], base, tr[names.ZMP_REF], hip])


def mcap_trial(d: Design) -> Trial:
    """The signals that have a ROS 2 message: ``q dq`` (/joint_states), ``base`` (/tf), ``com zmp_ref``
    and ``tool_position`` (PointStamped, the tool frame's origin in the world)."""
    tr = d.trial
    sigs = [tr[names.Q], tr[names.DQ], tr[names.BASE], tr[names.COM], tr[names.ZMP_REF]]
    pose = tr.get(names.TOOL_POSE)
    if pose is not None:
        sigs.append(Signal("tool_position", pose.t_ns, pose.values[:, :3], names.XYZ, unit="m", frame="world",
                           kind=names.KIND_POINT, attrs=dict(pose.attrs)))  # fmt: skip
    return tr.with_signals(sigs)


def write_outputs(
    d: Design,
    out_dir: str | os.PathLike[str],
    *,
    basename: str | None = None,
    outputs: tuple[str, ...] = OUTPUTS,
    recording: Any = None,
    preview: Preview | None = None,
) -> Outputs:
    """Write the designed motion into ``out_dir``.

    Args:
        d: the design.
        out_dir: output directory (created).
        basename: file stem (default: the task name).
        outputs: which of ``OUTPUTS`` to write.
        recording: a Rerun RecordingStream to stream the preview into instead of ``<basename>.rrd``.
        preview: what writes the ``rrd`` output (``impactlog.stream.design_preview``: the streamer sits
            above the designer, so it is passed in, not imported); needed when ``outputs`` has ``rrd``.

    Returns:
        The files written. A writer that fails (a FormatError for a writer missing from this
        installation included) fails the whole export: nothing is written then.

    Raises:
        DesignError: an unknown output name, or ``rrd`` without a ``preview``.
    """
    bad = [o for o in outputs if o not in OUTPUTS]
    if bad:
        raise DesignError(f"unknown output(s) {', '.join(bad)}; expected some of: {', '.join(OUTPUTS)}")
    if "rrd" in outputs and preview is None:
        raise DesignError(
            "the 'rrd' output is the streamer's: pass preview=impactlog.stream.design_preview "
            "(or leave 'rrd' out of the outputs)"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = basename or d.task.name
    res = Outputs()
    if "trial" in outputs:
        dest = out / f"{stem}.trial"
        if dest.exists() and not (dest.is_dir() and (is_trial_dir(dest) or not any(dest.iterdir()))):
            raise DesignError(f"refusing to overwrite '{dest}': it exists and is not a saved trial")
    # everything goes into a scratch directory first and is moved into place at the end, so that a
    # failure leaves no half-written set behind (a pattern without its .zmp, a truncated .mcap...)
    tmp = Path(tempfile.mkdtemp(prefix=f".{stem}.", suffix=".tmp", dir=out))
    written: list[Path] = []
    try:
        if "trial" in outputs:
            written.append(d.trial.save(tmp / f"{stem}.trial"))
        if "hrpsys-seq" in outputs:
            written += parsers.write(pattern_trial(d), tmp / stem, format="hrpsys-seq")
        tr = d.trial
        subsets = {
            "choreonoid-seq": ("seq", tr.with_signals([tr[names.Q], tr[names.BASE], tr[names.ZMP_REF]])),
            "ros2-mcap": ("mcap", mcap_trial(d)),
        }
        for name, (ext, sub) in subsets.items():
            if name in outputs:
                written += parsers.write(sub, tmp / f"{stem}.{ext}", format=name)
        if "rrd" in outputs and preview is not None:  # (None with "rrd" was refused above)
            written += preview(d.trial, tmp / f"{stem}.rrd", recording_id=f"design-{d.task.name}", recording=recording)
        for w in written:
            final = out / w.name
            if final.is_dir():
                shutil.rmtree(final)
            os.replace(w, final)
            res.files.append(final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return res
