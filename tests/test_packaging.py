"""The wheel's package list in pyproject.toml names every package of the source tree.

``[tool.setuptools] packages`` is explicit (``parsers/`` and ``blueprints/`` live outside ``impactlog/``
and are mapped by ``package-dir``), so a new sub-package that is not added there works in an editable
install and is missing from a regular one. The oracle is the file system: every folder with an
``__init__.py`` under a mapped root.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_source_package_is_in_the_wheel() -> None:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found: set[str] = set()
    for name, folder in cfg["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base).parts
            if "__pycache__" in rel:
                continue
            dotted = ".".join((name, *rel))
            # a sub-folder of a mapped root that is itself mapped elsewhere is counted under its own name
            if not any(
                dotted == n or dotted.startswith(n + ".")
                for n in cfg["package-dir"]
                if n != name and n.startswith(name + ".")
            ):
                found.add(dotted)
    missing = sorted(found - listed)
    stale = sorted(listed - found)
    assert not missing, f"packages missing from pyproject.toml [tool.setuptools] packages: {missing}"
    assert not stale, f"pyproject.toml lists packages with no __init__.py: {stale}"
