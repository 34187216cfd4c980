"""Loading a robot by name or path: the shipped models, any URDF, an OpenHRP VRML (converted and cached)."""

from __future__ import annotations

from pathlib import Path

from impactlog.errors import ModelError
from impactlog.robot.model import RobotModel, _valid
from impactlog.robot.vrml import load_vrml

SHIPPED_DIR = Path(__file__).parent / "data"
DEFAULT_ROBOT = "tetsu"

_CACHE: dict[tuple[str, str], RobotModel] = {}


def load_robot(model: str | Path | None = None, *, mapping: str | Path | None = None) -> RobotModel:
    """Load a robot: a shipped name ("tetsu", the default), a URDF path, or an OpenHRP VRML (.wrl) path.

    Loaded models are cached by (path, mapping); a RobotModel is not modified by impactlog after loading.

    Raises:
        ModelError: unknown name, missing or malformed file.
    """
    if model is None:
        model = DEFAULT_ROBOT
    text = str(model)
    shipped = sorted(p.name for p in SHIPPED_DIR.iterdir() if (p / f"{p.name}.urdf").is_file())
    if text in shipped:
        path = SHIPPED_DIR / text / f"{text}.urdf"
    else:
        path = Path(text)
        if path.suffix.lower() == ".wrl":
            return load_vrml(path)
        if not path.exists():
            raise ModelError(
                f"unknown robot {text!r}: not a shipped model ({_valid(shipped)}) and no such file: {path}"
            )
    key = (str(path.resolve()), str(mapping))
    if key not in _CACHE:
        _CACHE[key] = RobotModel(path, mapping)
    return _CACHE[key]
