"""Loading an OpenHRP VRML robot as a RobotModel through a cached URDF conversion."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from impactlog import caches
from impactlog.robot.model import RobotModel
from impactlog.robot.vrml.export import _safe, export_urdf
from impactlog.robot.vrml.reader import read_vrml

EXPORT_VERSION = "2"  # bump when the URDF written for a given VRML changes (2: rpy from impactlog.spatial)
_LOADED: dict[tuple[str, str, str, bool, bool], Any] = {}


def cache_dir() -> Path:
    """Where :func:`load_vrml` keeps converted models: ``$IMPACTLOG_CACHE_DIR/vrml``, else
    ``$XDG_CACHE_HOME/impactlog/vrml``, else ``~/.cache/impactlog/vrml`` (``impactlog.caches``)."""
    return caches.cache_dir("vrml")


def load_vrml(
    path: str | Path,
    *,
    out_dir: str | Path | None = None,
    mapping: str | Path | None = None,
    strict: bool = False,
    allow_outside_paths: bool = False,
) -> RobotModel:
    """Load an OpenHRP VRML model as a :class:`~impactlog.robot.RobotModel` (what ``load_robot("x.wrl")``
    returns).

    The model is converted with :func:`export_urdf` into ``out_dir``, by default a cache directory
    (:func:`cache_dir`) named after the model and a hash of every file it reads, so a changed file or
    Inline part gives a fresh conversion and an unchanged one is converted once. ``mapping`` replaces
    the mapping the conversion writes beside the URDF; ``strict`` and ``allow_outside_paths`` are those
    of :class:`~impactlog.robot.RobotModel`.

    Raises:
        ParseError, ModelError: The VRML cannot be read or converted.
    """
    model = read_vrml(path, allow_outside_paths=allow_outside_paths)
    h = hashlib.sha256(EXPORT_VERSION.encode())
    for f in model.files:
        h.update(str(f.name).encode())
        h.update(Path(f).read_bytes())
    digest = h.hexdigest()[:16]
    target = Path(out_dir) if out_dir is not None else cache_dir() / f"{_safe(model.name) or 'robot'}-{digest}"
    key = (str(target.resolve()), digest, str(mapping), strict, allow_outside_paths)
    if key in _LOADED:
        return _LOADED[key]
    urdf = target / f"{_safe(model.name) or 'robot'}.urdf"
    if out_dir is not None or not urdf.is_file():
        urdf = export_urdf(model, target)
    robot = RobotModel(urdf, mapping, strict=strict, allow_outside_paths=allow_outside_paths)
    _LOADED[key] = robot
    return robot
