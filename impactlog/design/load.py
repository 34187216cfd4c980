"""A designed motion from wherever it is: a task file (``.toml``, designed here) or anything the
parsers read (a trial directory, a SequencePlayer pattern set ``.pos``, a Choreonoid ``.seq``, MCAP).

The one place that decides between the two (``impactlog view --design``, ``impactlog analyze
--design``, ``impactlog convert --design`` and ``impactlog simulate`` all go through it).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from impactlog import parsers
from impactlog.caches import cache_dir
from impactlog.design.motion import Design, design
from impactlog.design.task import Task, load_task, task_robot
from impactlog.errors import ImpactlogError
from impactlog.names import ROLE_DESIGNED
from impactlog.robot import load_robot
from impactlog.store import Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

TASK_SUFFIX = ".toml"
"""A file with this suffix (any case) is a task file; anything else is read by the parsers."""


@dataclass(frozen=True)
class LoadedDesign:
    """A designed motion and where it came from.

    Args:
        trial: the designed Trial (role ``designed``); a task's broken limits are in its ``notes``.
        source: the path it was loaded from.
        design: the design (task files only), with its report; None for a motion read from a file.
        robot: the RobotModel the task was designed for (task files only; None otherwise).
    """

    trial: Trial
    source: str
    design: Design | None = None
    robot: RobotModel | None = None

    @property
    def task(self) -> Task | None:
        """The task file's task (None for a motion read from a file)."""
        return None if self.design is None else self.design.task


def is_task_file(path: str | os.PathLike[str]) -> bool:
    """True for a task file (``.toml``): designed, not read."""
    return Path(path).suffix.lower() == TASK_SUFFIX


def read_design(path: str | os.PathLike[str], *, robot: Any = None, collision_pairs: Any = None) -> LoadedDesign:
    """The designed motion of ``path``: a task file designed here, or a motion the parsers read.

    Args:
        path: a task file (``.toml``) or a motion (a trial directory, ``.pos`` pattern set, ...).
        robot: a RobotModel, a model name or path, or None: for a task, the task's robot; for a
            motion file, the model that names its joint columns (None: the shipped humanoid).
        collision_pairs: for a task, the simulator's self-collision pairs (or the function giving them,
            ``impactlog.simulate.self_collision_pairs``), required while its ``checks.self_collision`` is on.

    Returns:
        The motion, role ``designed`` (whatever the file said); limits a task breaks are listed in the
        trial's notes, not raised.

    Raises:
        DesignError: a task that cannot be designed; ParseError / FormatError from the parsers.
    """
    p = Path(path)
    if is_task_file(p):
        task = load_task(p)
        if isinstance(robot, str | os.PathLike):
            robot = load_robot(os.fspath(robot))
        model = task_robot(task) if robot is None else robot
        d = design(task, robot=model, collision_pairs=collision_pairs)
        trial = d.trial
        trial.notes.extend(v.message for v in d.violations)
        target = task.posture(task.impact.target)
        if target.tool is not None and target.tool.position is not None:  # the task's nail: the viewer draws it
            trial.meta.setdefault("scene", {"nail_point": [float(v) for v in target.tool.position], "nail": True})
        loaded = LoadedDesign(trial=trial, source=str(p), design=d, robot=model)
    else:
        loaded = LoadedDesign(trial=parsers.read(p, robot=robot), source=str(p))
    if loaded.trial.role != ROLE_DESIGNED:
        loaded.trial.role = ROLE_DESIGNED
    return loaded


DESIGN_CACHE_VERSION = "1"
"""Bump when a designed trial for the same task and code would differ (the key also hashes the designer's code)."""


def design_cache_dir() -> Path:
    """Where ``load_design`` keeps designed tasks: ``$IMPACTLOG_CACHE_DIR/design``, else
    ``$XDG_CACHE_HOME/impactlog/design``, else ``~/.cache/impactlog/design`` (``impactlog.caches``)."""
    return cache_dir("design")


def _design_key(task_file: Path, robot: Any) -> str | None:
    """SHA-256 of the task file's bytes, the robot (name, or its URDF's bytes) and the designer's code;
    None when the robot cannot be named (an in-memory model without a file)."""
    h = hashlib.sha256(DESIGN_CACHE_VERSION.encode())
    h.update(task_file.read_bytes())
    if robot is None or isinstance(robot, str | os.PathLike):
        h.update(repr(None if robot is None else os.fspath(robot)).encode())
        if robot is not None and Path(os.fspath(robot)).is_file():
            h.update(Path(os.fspath(robot)).read_bytes())
    else:
        urdf = getattr(robot, "urdf_path", None)
        if not urdf or not Path(urdf).is_file():
            return None
        h.update(Path(urdf).read_bytes())
    for f in _designer_code_files():  # a change to the designer or anything it uses is a new design
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:24]


def _designer_code_files() -> list[Path]:
    """Every source file a design can depend on: the whole ``impactlog`` package (the designer, and
    the kinematics, dynamics, robot, spatial and simulate modules it calls) and the parsers (about
    170 files, 2 MB: hashed in a few ms). Hashing only ``impactlog/design`` served a stale design after
    a change to, e.g., the kinematics or the collision pairs."""
    roots = {Path(__file__).resolve().parents[1], Path(parsers.__file__).resolve().parent}
    return sorted({f for r in roots for f in r.rglob("*.py")})


def load_design(
    path: str | os.PathLike[str], *, robot: Any = None, cache: bool = True, collision_pairs: Any = None
) -> Trial:
    """The designed Trial of ``path`` (a task file or a motion file); see ``read_design``.

    A task file's design is kept in ``design_cache_dir()`` under a hash of the file's content, the robot
    and the designer's code (``cache=False``: design again and keep nothing): an unchanged task opens
    at once (``impactlog view LOG --design TASK.toml``: 8 s -> under 1 s), any edit designs it again.
    """
    p = Path(path)
    key = _design_key(p, robot) if cache and is_task_file(p) and p.is_file() else None
    if key is None:
        return read_design(path, robot=robot, collision_pairs=collision_pairs).trial
    entry = design_cache_dir() / key
    if entry.is_dir():
        try:
            trial = Trial.load(entry)
            trial.notes.append(f"design of {p.name} from the cache ({entry})")
            return trial
        except ImpactlogError:  # a damaged entry: design again and replace it
            pass
    with tqdm(total=1, desc=f"design {p.name}", unit="task", leave=False, disable=None) as bar:
        trial = read_design(path, robot=robot, collision_pairs=collision_pairs).trial
        bar.update()
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        trial.save(entry)
    except (OSError, ImpactlogError):  # a read-only cache costs only the time
        pass
    return trial
