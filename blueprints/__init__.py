"""Rerun layouts (installed as impactlog.blueprints): functions that return a blueprint and log nothing.

Each layout is one module with a ``blueprint(opts: LayoutOptions, **own)`` function: ``LayoutOptions``
holds what every layout takes (speed, selection, focus, y ranges, designed only), ``own`` a layout's own
keywords (``sensors=`` of ``impact``); entity paths come from ``impactlog.entities``, shared with the
streamer. Choose one by name, with every option as a keyword::

    from impactlog import blueprints
    bp = blueprints.get("impact", speed=0.125)

Adding a layout: (1) a module here with ``blueprint(opts: LayoutOptions)``; (2) its name in ``LAYOUTS``;
(3) ``python -m impactlog.blueprints`` to regenerate the ``.rbl`` files; (4) a test in
``tests/test_blueprints.py`` that reads the views back.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping
from dataclasses import dataclass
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

__all__ = [
    "APPLICATION_ID",
    "DEFAULT",
    "DEFAULT_SPEED",
    "LAYOUTS",
    "LayoutOptions",
    "get",
    "names",
    "save",
    "save_all",
]


@dataclass(frozen=True)
class LayoutOptions:
    """What every layout takes (``get`` builds it from its keywords; a layout's own keywords go beside it).

    Args:
        speed: default playback speed (1.0 = real time; 0.0625 = 1/16 for the impact phase).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        focus_s: the event's time [s] in the selection (``--at``): the plots' window is placed around it.
        designed_only: the recording holds a designed motion alone (``.pos``, ``.seq``, a task): the
            layouts that draw the measured robot draw the designed one instead; the others show the
            designed robot either way.
        y_extents: (min, max) of the plots' data by entity (``StreamSummary.extents``): y ranges with at
            least three labelled ticks (``_common.readable_range``); None: the viewer's.
    """

    speed: float = DEFAULT_SPEED
    selection_s: tuple[float, float] | None = None
    focus_s: float | None = None
    designed_only: bool = False
    y_extents: Mapping[str, tuple[float, float]] | None = None


_COMMON = frozenset(f.name for f in dataclasses.fields(LayoutOptions))


def names() -> tuple[str, ...]:
    """Names of the available layouts."""
    return LAYOUTS


def get(name: str = DEFAULT, **opts: Any) -> rrb.Blueprint:
    """The layout ``name`` built with ``opts``: the ``LayoutOptions`` fields (``speed=0.125``...) and the
    layout's own keywords (``sensors=`` of ``impact``, ``blows=`` of ``blows``).

    Raises:
        ViewerError: unknown layout name (the message lists the valid ones) or bad option.
    """
    if name not in LAYOUTS:
        raise ViewerError(f"unknown blueprint '{name}'; available: {', '.join(LAYOUTS)}")
    factory = importlib.import_module(f"impactlog.blueprints.{name}").blueprint
    own = {k: v for k, v in opts.items() if k not in _COMMON}
    try:
        return factory(LayoutOptions(**{k: v for k, v in opts.items() if k in _COMMON}), **own)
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
