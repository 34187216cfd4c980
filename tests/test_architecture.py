"""The house is one-way: layers, no import cycle, the library never imports the CLI (scripts/import_graph.py)."""

from __future__ import annotations

import ast
import importlib.util
import io
import re
import sys
import tokenize
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
MAX_LINES = 650
"""A library module longer than this must be listed in docs/architecture.md ("about 600 lines")."""


def _load_checker() -> ModuleType:
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "scripts" / "import_graph.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up by name
    spec.loader.exec_module(mod)
    return mod


ig = _load_checker()


@pytest.fixture(scope="module")
def edges() -> list:
    return ig.module_edges(ROOT)


def _block(name: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    m = re.search(rf"<!-- {name}:begin -->\n(.*?)<!-- {name}:end -->", text, re.S)
    assert m is not None, f"docs/architecture.md has no <!-- {name}:begin/end --> block"
    return m.group(1)


def test_the_package_keeps_its_layers_and_has_no_cycle(edges) -> None:
    """No import of a higher layer, no library module importing impactlog.commands, no cycle, every unit placed."""
    assert ig.violations(edges) == []


def test_the_walk_sees_every_kind_of_import(tmp_path: Path) -> None:
    """Top-level, function-local, TYPE_CHECKING and relative imports all count; a library import of the CLI fails."""
    pkg = tmp_path / "impactlog"
    (pkg / "commands").mkdir(parents=True)
    (pkg / "stream").mkdir()
    for f in ("__init__.py", "commands/__init__.py", "commands/view.py", "stream/__init__.py", "names.py"):
        (pkg / f).write_text("")
    (pkg / "store.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "from . import names\n"  # relative
        "if TYPE_CHECKING:\n"
        "    from impactlog.stream import x\n"  # type-only, and upward
        "def f():\n"
        "    from impactlog.commands.view import run\n"  # function-local, and the CLI
    )
    edges = ig.module_edges(tmp_path)
    found = {(e.source, e.target, e.line) for e in edges if e.kind == "import"}
    assert {(e.source, e.target, e.line) for e in edges if e.kind == "namespace"} == {
        ("impactlog.store", "impactlog", 2)  # `from . import names` reads names from impactlog's namespace
    }
    assert found == {
        ("impactlog.store", "impactlog.names", 2),
        ("impactlog.store", "impactlog.stream", 4),
        ("impactlog.store", "impactlog.commands.view", 6),
    }
    problems = ig.violations(edges)
    assert (
        "impactlog/store.py:6: library module impactlog.store imports the command line (impactlog.commands.view)"
        in (problems)
    )
    assert any(
        p.startswith("impactlog/store.py:4: impactlog.store (layer 1, store) imports impactlog.stream")
        for p in problems
    )


def test_a_lazy_import_in_a_package_init_is_a_cycle(tmp_path: Path) -> None:
    """A package ``__init__`` importing its module inside a function (PEP 562 ``__getattr__``), while the
    module reads a sibling through the package (``from pkg import x``, ``import pkg.x as y``), is a cycle;
    ``from pkg.x import name`` is not."""
    pkg = tmp_path / "impactlog"
    (pkg / "catalog").mkdir(parents=True)
    (pkg / "names.py").write_text("")
    (pkg / "catalog" / "cache.py").write_text("")
    (pkg / "__init__.py").write_text("def __getattr__(name):\n    from impactlog import store\n    return store\n")
    (pkg / "catalog" / "__init__.py").write_text("from impactlog.catalog.build import run\n")
    cases = [  # (store.py, catalog/build.py, a cycle)
        ("from impactlog import names\n", "from impactlog.catalog import cache\n", True),
        ("import impactlog.names as names\n", "import impactlog.catalog.cache as cache\n", True),
        ("from impactlog.names import NS\n", "from impactlog.catalog.cache import x\n", False),
        ("import impactlog.names\n", "import impactlog.catalog.cache\n", False),  # reads nothing at import
    ]
    for store, build, cycle in cases:
        (pkg / "store.py").write_text(store)
        (pkg / "catalog" / "build.py").write_text(build)
        problems = ig.violations(ig.module_edges(tmp_path), [("names", "store", "impactlog", "catalog")])
        want = (
            ["import cycle: impactlog -> impactlog.store -> impactlog",
             "import cycle: impactlog.catalog -> impactlog.catalog.build -> impactlog.catalog"]
            if cycle else []
        )  # fmt: skip
        assert problems == want, (store, build)


def test_the_checker_fails_on_each_kind_of_violation() -> None:
    """A synthetic graph with a cycle, an upward import, a CLI import and an unplaced unit gives one line each."""
    e = ig.Edge
    graph = [
        e("impactlog.kinematics", "impactlog.robot.model", "impactlog/kinematics.py", 3),
        e("impactlog.robot.model", "impactlog.kinematics", "impactlog/robot/model.py", 9),  # cycle + upward
        e("impactlog.design.load", "impactlog.commands.common", "impactlog/design/load.py", 5),
        e("impactlog.gizmo", "impactlog.errors", "impactlog/gizmo.py", 1),
        e("impactlog.analysis.a", "impactlog.design.b", "impactlog/analysis/a.py", 1),  # a package cycle only:
        e("impactlog.design.c", "impactlog.analysis.d", "impactlog/design/c.py", 1),  # no module cycle
    ]
    problems = ig.violations(graph)
    assert problems == [
        "unit 'impactlog.gizmo' has no layer: add it to LAYERS in scripts/import_graph.py "
        "(and to the table in docs/architecture.md)",
        "impactlog/robot/model.py:9: impactlog.robot.model (layer 2, robot) imports impactlog.kinematics "
        "(layer 3, kinematics): a lower layer may not import a higher one",
        "impactlog/design/load.py:5: library module impactlog.design.load imports the command line "
        "(impactlog.commands.common)",
        "import cycle: impactlog.kinematics -> impactlog.robot.model -> impactlog.kinematics",
        "package cycle: analysis -> design -> analysis (each imports the other; no module cycle needed)",
        "package cycle: kinematics -> robot -> kinematics (each imports the other; no module cycle needed)",
    ]
    assert ig.violations(graph[2:3] + graph[3:4])[1:] == [problems[2]]  # the CLI import alone still fails


def test_cycles_are_found_however_long() -> None:
    """A three-module ring is one cycle; a diamond (two paths, no way back) is none."""
    e = ig.Edge
    ring = [
        e("impactlog.a", "impactlog.b", "", 0),
        e("impactlog.b", "impactlog.c", "", 0),
        e("impactlog.c", "impactlog.a", "", 0),
    ]
    assert ig.cycles(ring) == [["impactlog.a", "impactlog.b", "impactlog.c", "impactlog.a"]]
    diamond = [e("x.a", "x.b", "", 0), e("x.a", "x.c", "", 0), e("x.b", "x.d", "", 0), e("x.c", "x.d", "", 0)]
    assert ig.cycles(diamond) == []
    assert ig.reduced({"a": {"b", "c", "d"}, "b": {"d"}, "c": {"d"}, "d": set()}) == {
        "a": {"b", "c"},
        "b": {"d"},
        "c": {"d"},
        "d": set(),
    }


def test_the_picture_in_the_docs_is_the_code(edges) -> None:
    """docs/architecture.md's Mermaid block is what scripts/import_graph.py prints for the tree today."""
    want = "```mermaid\n" + ig.mermaid(edges) + "```\n"
    assert _block("import-graph") == want, (
        "docs/architecture.md's picture is out of date: run `python scripts/import_graph.py --update-doc`"
    )


def test_large_modules_are_the_listed_ones() -> None:
    """Every library module over ~600 lines is listed (with its reason) in docs/architecture.md, and only those."""
    listed = set(re.findall(r"^\| `([^`]+\.py)` \|", _block("large-modules"), re.M))
    big = set()
    for folder in ig.SOURCES.values():
        for f in (ROOT / folder).rglob("*.py"):
            n = len(f.read_text(encoding="utf-8").splitlines())
            if n > MAX_LINES:
                big.add(str(f.relative_to(ROOT)))
    assert big - listed == set(), f"modules over {MAX_LINES} lines not listed in docs/architecture.md: {big - listed}"
    assert listed - big == set(), f"listed in docs/architecture.md but now {MAX_LINES} lines or fewer: {listed - big}"


def _local_imports_without_a_reason(path: Path) -> list[int]:
    """Lines of ``path``'s function-local import blocks (consecutive import statements in one body) with no
    comment saying why they are local: on one of their lines or on the comment lines directly above."""
    src = path.read_text(encoding="utf-8")
    comments = {
        t.start[0]: t.string
        for t in tokenize.generate_tokens(io.StringIO(src).readline)
        if t.type == tokenize.COMMENT
        and re.sub(r"noqa(: ?[A-Z0-9, ]+)?|type: ?ignore(\[[^]]*\])?|fmt: ?\w+", "", t.string).strip("# ()")
    }
    lines = src.splitlines()
    bare = set()
    for fn in ast.walk(ast.parse(src)):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            for body in (getattr(node, f, None) for f in ("body", "orelse", "finalbody")):
                if not isinstance(body, list):
                    continue
                block: list[ast.stmt] = []
                for st in [*body, None]:
                    if isinstance(st, ast.Import | ast.ImportFrom):
                        block.append(st)
                        continue
                    if block:
                        first, last = block[0].lineno, block[-1].end_lineno or block[-1].lineno
                        above = first - 1
                        while above >= 1 and lines[above - 1].lstrip().startswith("#") and above not in comments:
                            above -= 1  # a pragma-only line (# fmt: off) does not say why
                        said = any(i in comments for i in range(first, last + 1)) or above in comments
                        if not said:
                            bare.add(first)
                        block = []
    return sorted(bare)


def test_every_function_local_import_says_why_it_is_local() -> None:
    """Issue 14: a function-local import only where it saves measured start-up time (or breaks an import
    circle: none is left), with a comment saying so on its line or just above; else it goes to the top."""
    bare = [
        f"{f.relative_to(ROOT)}:{line}"
        for folder in ig.SOURCES.values()
        for f in sorted((ROOT / folder).rglob("*.py"))
        for line in _local_imports_without_a_reason(f)
    ]
    assert bare == [], f"function-local imports with no comment saying why they are local: {bare}"


def test_the_local_import_check_sees_a_bare_block(tmp_path: Path) -> None:
    """A bare block fails; a comment on its line or just above passes; a pragma alone is no reason."""
    f = tmp_path / "m.py"
    f.write_text(
        "import os\n"
        "def a():\n"
        "    import json\n"  # 3: bare
        "    import csv  # noqa: F401\n"  # same block: a pragma only
        "    x = 1\n"
        "    # scipy: ~1 s, only here\n"
        "    import scipy\n"
        "    from numpy import pi\n"
        "    if x:\n"
        "        import pandas  # ~1.3 s\n"
        "    else:\n"
        "        import yaml\n"  # 12: bare, in an else
        "    def inner():\n"
        "        import zlib\n"  # 14: bare, nested\n"
        "class C:\n"
        "    def m(self):\n"
        "        # fmt: off\n"
        "        import toml\n"  # 18: a pragma line above only
    )
    assert _local_imports_without_a_reason(f) == [3, 12, 14, 18]
