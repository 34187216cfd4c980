"""Where impactlog keeps what it can compute again (layer 0: imports nothing of ours).

One rule for every cache: ``$IMPACTLOG_CACHE_DIR/<kind>``, else ``$XDG_CACHE_HOME/impactlog/<kind>``,
else ``~/.cache/impactlog/<kind>``. Used by the VRML conversion (``vrml``) and the designed tasks
(``design``).
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(kind: str) -> Path:
    """The cache directory of ``kind`` (``vrml``, ``design``) by the rule above (not created here)."""
    env = os.environ.get("IMPACTLOG_CACHE_DIR")
    if env:
        return Path(env) / kind
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "impactlog" / kind
