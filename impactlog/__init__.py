"""impactlog: design and analyse impact motions of humanoid robots."""

from __future__ import annotations

from impactlog.errors import ImpactlogError
from impactlog.store import Signal, Trial

__all__ = ["ImpactlogError", "Signal", "Trial", "__version__"]
__version__ = "0.1.0"
