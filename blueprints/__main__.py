"""``python -m impactlog.blueprints [DIR]``: write every layout as ``DIR/<name>.rbl`` (default: this package)."""

from __future__ import annotations

import sys

from impactlog.blueprints import RBL_DIR, save_all

if __name__ == "__main__":
    for p in save_all(sys.argv[1] if len(sys.argv) > 1 else RBL_DIR):
        print(p)
