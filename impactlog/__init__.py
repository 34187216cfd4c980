"""impactlog: design and analyse impact motions of humanoid robots."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from impactlog.errors import ImpactlogError

if TYPE_CHECKING:
    from impactlog.store import Signal, Trial

__all__ = ["ImpactlogError", "Signal", "Trial", "__version__"]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """``Signal`` and ``Trial`` on first use: ``impactlog --help`` need not import pandas (0.3 s)."""
    if name in ("Signal", "Trial"):
        # on first use: `impactlog --help` does not load the store's pandas (~0.3 s)
        from impactlog import store

        return getattr(store, name)
    raise AttributeError(f"module 'impactlog' has no attribute {name!r}")
