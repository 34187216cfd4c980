"""Legacy HRP-2 logs: the documented column layouts (labels per slot), which file of a pair is which,
and the reader's options (force sensor order, the reference ZMP's frame)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from impactlog.parsers._common import (
    NS_PER_S,
    MappingSource,
    read_mapping,
    recover,
)

from impactlog import names
from impactlog.errors import ParseError

SLOTS = 40
ASTATE, RSTATE = "astate", "rstate"
SUFFIX = {ASTATE: "-astate.log", RSTATE: "-rstate.log"}
#: the order of sot-torque-control's reader (forceRL, forceLL, forceRA, forceLA)
DEFAULT_FORCE_SENSORS = names.FORCE_SENSORS
ACC_SENSORS = (names.GSENSOR, "gsensor1")
GYRO_SENSORS = (names.GYROMETER, "gyrometer1")
CHOREONOID_RATE_HZ = 200  # HrpsysLogLoader's frame rate for label files without a clock column
ZMP_FRAMES = ("auto", "world", "base_link")
EPOCH_2000_NS = 946_684_800 * NS_PER_S
_MAP_KEYS = {"force_sensors", "zmp_frame"}


def _matrix_labels(prefix: str) -> list[str]:
    return [f"{prefix}{i}{j}" for i in range(3) for j in range(3)]


def _xyz(prefix: str, suffix: str = "") -> list[str]:
    return [f"{prefix}{a}{suffix}" for a in "XYZ"]


def layout_labels(role: str) -> list[str]:
    """The documented column labels of a ``-astate.log`` (176) or ``-rstate.log`` (100), as the writer's
    ``%`` header spells them (``attM00..`` and ``waistM00..`` are the 3x3 matrices, row-major)."""
    joints = [f"JA{i}" for i in range(SLOTS)]
    if role == ASTATE:
        wrenches = [f"{c}{a}{s}" for s in range(4) for c in "FM" for a in "XYZ"]
        return [
            *joints,
            *(f"TQ{i}" for i in range(SLOTS)),
            *(f"SS{i}" for i in range(SLOTS)),
            *wrenches,
            *_xyz("A", "0"),
            *_xyz("A", "1"),
            *_xyz("W", "0"),
            *_matrix_labels("attM"),
            *_xyz("waistP"),
            *_matrix_labels("waistM"),
            "clockv2",
            "ControlTimeV2",
        ]
    return [
        *joints,
        *(f"JV{i}" for i in range(SLOTS)),
        *_xyz("accRef"),
        *_xyz("zmp"),
        *_xyz("waistP"),
        *_matrix_labels("waistM"),
        "clockv2",
        "ControlTimeV2",
    ]


WIDTH = {ASTATE: len(layout_labels(ASTATE)), RSTATE: len(layout_labels(RSTATE))}
assert WIDTH == {ASTATE: 176, RSTATE: 100}


# --- which file is which ---------------------------------------------------------------------------
def find_pair(path: str | os.PathLike[str]) -> tuple[str, dict[str, Path]]:
    """The basename and the files (``astate``, ``rstate``) selected by a basename or either file.

    A ``.log`` that is neither (a Choreonoid label file) counts as an actual-state file.

    Raises:
        ParseError: nothing matches (says what was looked for).
    """
    p = Path(path)
    for suf in SUFFIX.values():
        if p.name.endswith(suf):
            base = p.with_name(p.name[: -len(suf)])
            break
    else:
        if p.is_file():
            return str(p.with_suffix("")), {ASTATE: p}
        base = p
    recover(base)  # a write that a crash interrupted is completed first
    found = {r: base.with_name(base.name + s) for r, s in SUFFIX.items()}
    found = {r: f for r, f in found.items() if f.is_file()}
    if not found:
        raise ParseError(
            f"no legacy HRP-2 log matches '{base.name}' (looked for {base.name}-astate.log and "
            f"{base.name}-rstate.log in {base.parent.resolve()})"
        )
    return str(base), found


def looks_like_legacy(path: str | os.PathLike[str]) -> bool:
    """True for ``*-astate.log`` / ``*-rstate.log``, a basename with one of them, or a text ``.log``
    whose first non-blank character is ``%`` (Choreonoid's label variant)."""
    p = Path(path)
    if p.name.endswith(tuple(SUFFIX.values())):
        return True
    if p.suffix.lower() == ".log" and p.is_file():
        with open(p, "rb") as f:
            return f.read(4096).lstrip().startswith(b"%")
    return not p.is_file() and any(p.with_name(p.name + s).is_file() for s in SUFFIX.values())


@dataclass(frozen=True)
class _Options:
    force_sensors: tuple[str, ...]
    zmp_frame: str


def _options(
    mapping: MappingSource,
    force_sensors: Sequence[str] | None,
    zmp_frame: str | None,
) -> _Options:
    cfg, src = read_mapping(mapping, sorted(_MAP_KEYS), "legacy HRP-2 log mapping")
    fs = tuple(force_sensors if force_sensors is not None else cfg.get("force_sensors", DEFAULT_FORCE_SENSORS))
    if len(fs) != 4 or len(set(fs)) != 4 or not all(isinstance(s, str) and s for s in fs):
        raise ParseError(f"force_sensors must be 4 distinct sensor names (slots 0..3), found {list(fs)}: {src}")
    zf = zmp_frame if zmp_frame is not None else cfg.get("zmp_frame", "auto")
    if zf not in ZMP_FRAMES:
        raise ParseError(f"zmp_frame must be one of {', '.join(ZMP_FRAMES)}, found '{zf}': {src}")
    return _Options(fs, str(zf))
