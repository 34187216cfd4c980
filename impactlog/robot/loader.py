"""Loading a robot by name or path: the shipped models, any URDF, an OpenHRP VRML (converted and cached)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

from impactlog.errors import ModelError
from impactlog.robot.model import RobotModel, _valid

SHIPPED_DIR = Path(__file__).parent / "data"
DEFAULT_ROBOT = "tetsu"

_CACHE: dict[tuple[str, str, bool, bool], RobotModel] = {}


@dataclass(frozen=True)
class LoadOptions:
    """How :func:`load_robot` loads a model when its caller does not say (the command-line flags
    ``--robot-mapping``, ``--strict``, ``--allow-outside-paths``)."""

    mapping: str | Path | None = None
    strict: bool = False
    allow_outside_paths: bool = False


_OPTIONS: list[LoadOptions] = [LoadOptions()]


@contextmanager
def robot_options(
    *, mapping: str | Path | None = None, strict: bool = False, allow_outside_paths: bool = False
) -> Iterator[LoadOptions]:
    """Within the block, every :func:`load_robot` without its own ``mapping`` uses ``mapping``, and
    every load is ``strict`` / ``allow_outside_paths`` as given (what a command's flags set for all the
    places it loads the robot: the parsers, the designer, the streamer).

    Raises:
        ModelError: ``mapping`` is not a file.
    """
    if mapping is not None and not Path(mapping).is_file():
        raise ModelError(f"robot mapping file not found (expected a TOML file, --robot-mapping): {mapping}")
    opts = LoadOptions(mapping, strict, allow_outside_paths)
    _OPTIONS.append(opts)
    try:
        yield opts
    finally:
        _OPTIONS.remove(opts)


def current_options() -> LoadOptions:
    """The options of the innermost :func:`robot_options` block (the defaults outside any)."""
    return _OPTIONS[-1]


def load_robot(
    model: str | Path | None = None,
    *,
    mapping: str | Path | None = None,
    strict: bool | None = None,
    allow_outside_paths: bool | None = None,
) -> RobotModel:
    """Load a robot: a shipped name ("tetsu", the default), a URDF path, or an OpenHRP VRML (.wrl) path.

    ``mapping``, ``strict`` and ``allow_outside_paths`` (see :class:`RobotModel`) default to those of the
    enclosing :func:`robot_options` block. Loaded models are cached by (path, mapping, flags); a
    RobotModel is not modified by impactlog after loading.

    Raises:
        ModelError: unknown name, missing or malformed file.
    """
    opts = _OPTIONS[-1]
    opts = replace(
        opts,
        mapping=mapping if mapping is not None else opts.mapping,
        strict=opts.strict if strict is None else strict,
        allow_outside_paths=opts.allow_outside_paths if allow_outside_paths is None else allow_outside_paths,
    )
    if model is None:
        model = DEFAULT_ROBOT
    text = str(model)
    shipped = sorted(p.name for p in SHIPPED_DIR.iterdir() if (p / f"{p.name}.urdf").is_file())
    if text in shipped:
        path = SHIPPED_DIR / text / f"{text}.urdf"
    else:
        path = Path(text)
        if path.suffix.lower() == ".wrl":
            from impactlog.robot.vrml import load_vrml  # the VRML reader and exporter only for a VRML model

            return load_vrml(
                path, mapping=opts.mapping, strict=opts.strict, allow_outside_paths=opts.allow_outside_paths
            )
        if not path.exists():
            raise ModelError(
                f"unknown robot {text!r}: not a shipped model ({_valid(shipped)}) and no such file: {path}"
            )
    key = (str(path.resolve()), str(opts.mapping), opts.strict, opts.allow_outside_paths)
    if key not in _CACHE:
        _CACHE[key] = RobotModel(path, opts.mapping, strict=opts.strict, allow_outside_paths=opts.allow_outside_paths)
    return _CACHE[key]
