"""Rerun layouts (installed as impactlog.blueprints): functions that return a blueprint and log nothing.

Each layout is one module with a ``blueprint(*, speed=..., ...)`` function; entity paths come from
``impactlog.entities``, shared with the streamer. Choose one by name::

    from impactlog import blueprints
    bp = blueprints.get("impact", speed=0.125)

Adding a layout: (1) a module here with ``blueprint(*, speed)``; (2) its name in ``LAYOUTS``;
(3) ``python -m impactlog.blueprints`` to regenerate the ``.rbl`` files; (4) a test in
``tests/test_blueprints.py`` that reads the views back.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from impactlog.errors import ViewerError

if TYPE_CHECKING:
    import rerun.blueprint as rrb

APPLICATION_ID = "impactlog"
"""Application id of every recording the streamer writes; a ``.rbl`` applies to recordings with this id."""
DEFAULT_SPEED = 1.0
"""Default playback speed of a layout (× real time)."""
LAYOUTS: tuple[str, ...] = ("impact", "stability", "compare", "design", "blows")
"""The layouts, each the module of that name here. ``impact`` is the default of ``impactlog view`` and
``impactlog demo``; ``blows`` is the layout of ``impactlog view --catalog``. The modules (and Rerun)
load when a layout is built, so that the commands' help, which lists these names, does not load Rerun."""

DEFAULT = "impact"
RBL_DIR = Path(__file__).parent

__all__ = ["APPLICATION_ID", "DEFAULT", "DEFAULT_SPEED", "LAYOUTS", "get", "names", "save", "save_all"]


def names() -> tuple[str, ...]:
    """Names of the available layouts."""
    return LAYOUTS


def get(name: str = DEFAULT, **opts: Any) -> rrb.Blueprint:
    """The layout ``name`` built with ``opts`` (``speed=0.125``...).

    Raises:
        ViewerError: unknown layout name (the message lists the valid ones) or bad option.
    """
    if name not in LAYOUTS:
        raise ViewerError(f"unknown blueprint '{name}'; available: {', '.join(LAYOUTS)}")
    factory = importlib.import_module(f"impactlog.blueprints.{name}").blueprint
    try:
        return factory(**opts)
    except TypeError as exc:
        raise ViewerError(f"blueprint '{name}': {exc}") from None


def save(name: str, path: str | Path, **opts: Any) -> Path:
    """Write layout ``name`` as a ``.rbl`` file that the viewer applies to impactlog recordings
    (``rerun run.rrd impact.rbl``)."""
    out = Path(path)
    get(name, **opts).save(APPLICATION_ID, str(out))
    return out


def save_all(directory: str | Path = RBL_DIR) -> list[Path]:
    """Write every layout as ``<directory>/<name>.rbl`` (default speed)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    return [save(n, d / f"{n}.rbl") for n in LAYOUTS]
