"""The import graph of impactlog, read from the source with ``ast`` (nothing is imported or run).

    .venv/bin/python scripts/import_graph.py            # the package graph as a Mermaid flowchart
    .venv/bin/python scripts/import_graph.py --check    # the layer rules: exit 1 and list what breaks them
    .venv/bin/python scripts/import_graph.py --modules  # every module-to-module edge, one a line
    .venv/bin/python scripts/import_graph.py --update-doc  # rewrite the picture in docs/architecture.md

Every ``import`` statement counts, wherever it stands (module top, inside a function, under
``if TYPE_CHECKING:``): a function-local import still ties the two modules together. The three
source trees install as one package (``[tool.setuptools.package-dir]``): ``impactlog/`` as
``impactlog``, ``parsers/`` as ``impactlog.parsers`` and ``blueprints/`` as ``impactlog.blueprints``.

An import names the module it reads from: ``from impactlog.analysis.events import x`` is an edge to
``impactlog.analysis.events`` (not to the package ``impactlog.analysis``, whose ``__init__`` Python also
runs: counting that would make every package a cycle with its own modules); ``from impactlog import
names`` is an edge to the module ``impactlog.names``; ``from impactlog.analysis import analyze_trial`` an
edge to ``impactlog.analysis`` (its ``__init__``).

One more edge, for cycles only: a module that reads a module through a package's namespace (``from
impactlog.catalog import cache``, ``from impactlog import names``, ``import impactlog.design.ik as ikm``:
Python's IMPORT_FROM takes the attribute of the package) depends on that package's ``__init__``, so it is
also an edge to the ``__init__`` (``kind="namespace"``). If that ``__init__`` imports the module back,
eagerly or inside a function (the lazy PEP 562 ``__getattr__`` of ``impactlog``), it is a cycle, which a
half-initialised package survives only through ``sys.modules``. ``from impactlog.catalog.cache import x``
and a plain ``import impactlog.catalog.cache`` read nothing from ``impactlog.catalog``: no such edge.
Namespace edges take part in the cycle search only (not in the layer rules nor the picture): the
``__init__`` of ``impactlog`` is on layer 1, but a layer-0 module importing ``names`` through it uses
``names``, not the store.

A *unit* is a top-level module or sub-package of ``impactlog`` (``impactlog.store``,
``impactlog.stream``...). ``LAYERS`` puts every unit on a layer; a unit may import units of its own
layer or of a lower one, never of a higher one (``check``). Cycles are looked for between modules.
Used by ``tests/test_architecture.py`` and for the picture in ``docs/architecture.md``.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = {"impactlog": "impactlog", "impactlog.parsers": "parsers", "impactlog.blueprints": "blueprints"}
"""Installed package name -> source folder (relative to the repository), as pyproject's package-dir."""
PACKAGE = "impactlog"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "names", "spatial", "derivatives", "entities", "cluster", "atomic", "caches", "_native"),
    ("store", "impactlog"),
    ("robot", "parsers"),
    ("kinematics", "dynamics", "contacts", "_contacts_kernel", "_contacts_c"),
    ("analysis", "design", "simulate", "catalog"),
    ("stream", "blueprints", "viewer", "optimize"),
    ("commands", "cli", "__main__"),
)
"""The layers, lowest first; each unit may import its own layer and the ones before it. ``impactlog`` is
the package's ``__init__`` (it re-exports the store's ``Signal`` and ``Trial``); ``entities`` holds the
entity paths the streamer and the blueprints share; ``cluster`` the distributed engine (Dask is imported
inside it); ``caches`` where the caches live (one rule); ``derivatives`` the time derivatives and low-pass of sampled
signals; ``atomic`` the outputs replaced as a whole
(lock files, directory swaps, file-set journals); ``catalog`` (an archive of trials and impacts) builds
on ``analysis`` and ``cluster``; ``contacts`` estimates the floating base of a motion without one from
its soles' contacts; ``viewer`` starts the Rerun viewer processes (bound to 127.0.0.1 unless asked);
``optimize`` designs, simulates, analyses and records the best blow (so it sits with the streamer)."""
COMMAND_UNITS = ("commands", "cli", "__main__")
"""The command line: nothing else may import these."""


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` imports ``target`` at ``path:line``. ``kind``: ``import`` (the module
    reads ``target``) or ``namespace`` (it reads a sibling module through the package ``target``'s
    ``__init__``; counted for cycles only)."""

    source: str
    target: str
    path: str
    line: int
    kind: str = "import"


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the installed package, by dotted name (``impactlog.parsers.table`` ...)."""
    out: dict[str, Path] = {}
    for package, folder in SOURCES.items():
        base = root / folder
        for f in sorted(base.rglob("*.py")):
            rel = f.relative_to(base).with_suffix("")
            if "__pycache__" in rel.parts or any(not p.isidentifier() for p in rel.parts):
                continue
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join((package, *parts))] = f
    # a folder of one tree inside another (parsers/ under impactlog/ would be) is not expected
    return out


def _resolve(name: str, modules: Mapping[str, Path]) -> str | None:
    """The longest prefix of the dotted ``name`` that is one of ``modules`` (None: not ours)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in modules:
            return cand
    return None


def module_edges(root: Path = ROOT) -> list[Edge]:
    """Every import of one of our modules by one of our modules, with where it stands."""
    modules = module_files(root)
    edges: list[Edge] = []
    for mod, path in modules.items():
        is_pkg = path.name == "__init__.py"
        rel = str(path.relative_to(root))
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
                for a in node.names:  # `import p.q.m as x` reads q from p and m from p.q (IMPORT_FROM)
                    parts = a.name.split(".") if a.asname else []  # plain `import p.q.m` reads nothing
                    for k in range(1, len(parts)):
                        pkg = ".".join(parts[:k])
                        if pkg in modules and pkg != mod:
                            edges.append(Edge(mod, pkg, rel, node.lineno, "namespace"))
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: from the module's package
                    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    pkg = pkg[: len(pkg) - (node.level - 1)]
                    base = ".".join([*pkg, node.module] if node.module else pkg)
                else:
                    base = node.module or ""
                # `from a import b`: b may be a module of a (an edge to a.b) or a name in a (to a)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
                if base in modules and base != mod and any(t != base for t in targets):
                    # a sibling read through its package's namespace: the package's __init__ must have run
                    edges.append(Edge(mod, base, rel, node.lineno, "namespace"))
            for t in targets:
                hit = _resolve(t, modules)
                if hit is not None and hit != mod:
                    edges.append(Edge(mod, hit, rel, node.lineno))
    return sorted(set(edges), key=lambda e: (e.source, e.target, e.line))


def unit_of(module: str) -> str:
    """The unit of a module: ``impactlog.analysis.trial`` -> ``analysis``; ``impactlog`` -> ``impactlog``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def layer_of(layers: Iterable[Iterable[str]] = LAYERS) -> dict[str, int]:
    """Unit -> its layer number (0 lowest)."""
    return {u: i for i, units in enumerate(layers) for u in units}


def cycles(edges: Iterable[Edge]) -> list[list[str]]:
    """The import cycles: each strongly connected group of modules (more than one, or one importing
    itself), with one cycle through it, as a list of modules that starts and ends with the same one."""
    graph: dict[str, set[str]] = {}
    for e in edges:
        graph.setdefault(e.source, set()).add(e.target)
        graph.setdefault(e.target, set())
    # Tarjan's strongly connected components, iterative
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    groups: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                group = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    group.append(m)
                    if m == node:
                        break
                if len(group) > 1 or node in graph[node]:
                    groups.append(sorted(group))
    out = []
    for group in sorted(groups):
        members = set(group)
        path, seen = [group[0]], {group[0]}
        while True:  # walk inside the group until a module repeats: that closes a cycle
            step = next(t for t in sorted(graph[path[-1]]) if t in members)
            if step in seen:
                out.append([*path[path.index(step) :], step])
                break
            path.append(step)
            seen.add(step)
    return out


def violations(edges: Iterable[Edge], layers: Iterable[Iterable[str]] = LAYERS) -> list[str]:
    """What breaks the rules, one line each: a unit with no layer, a library module importing the
    command line, an import of a higher layer, and every import cycle."""
    edges = list(edges)
    every = edges  # the cycle search sees namespace edges too
    edges = [e for e in edges if e.kind == "import"]
    level = layer_of(layers)
    problems: list[str] = []
    units = sorted({unit_of(m) for e in edges for m in (e.source, e.target)})
    for u in units:
        if u not in level:
            problems.append(
                f"unit '{PACKAGE}.{u}' has no layer: add it to LAYERS in scripts/import_graph.py "
                f"(and to the table in docs/architecture.md)"
            )
    for e in edges:
        su, tu = unit_of(e.source), unit_of(e.target)
        if su not in level or tu not in level or su == tu:
            continue
        if tu in COMMAND_UNITS and su not in COMMAND_UNITS:
            problems.append(f"{e.path}:{e.line}: library module {e.source} imports the command line ({e.target})")
        elif level[tu] > level[su]:
            problems.append(
                f"{e.path}:{e.line}: {e.source} (layer {level[su]}, {su}) imports {e.target} "
                f"(layer {level[tu]}, {tu}): a lower layer may not import a higher one"
            )
    for c in cycles(every):
        problems.append("import cycle: " + " -> ".join(c))
    unit_graph = [Edge(u, t, "", 0) for u, ts in unit_edges(edges).items() for t in ts]
    for c in cycles(unit_graph):
        problems.append("package cycle: " + " -> ".join(c) + " (each imports the other; no module cycle needed)")
    return problems


def unit_edges(edges: Iterable[Edge]) -> dict[str, set[str]]:
    """Unit -> the other units it imports."""
    out: dict[str, set[str]] = {}
    for e in edges:
        if e.kind != "import":
            continue
        su, tu = unit_of(e.source), unit_of(e.target)
        out.setdefault(su, set())
        out.setdefault(tu, set())
        if su != tu:
            out[su].add(tu)
    return out


def reduced(graph: Mapping[str, set[str]]) -> dict[str, set[str]]:
    """The transitive reduction of an acyclic unit graph: an edge u -> v is left out when v is reached
    from u through another unit (the picture then shows each dependency once, by its shortest story)."""

    def reach(start: str, skip: tuple[str, str]) -> set[str]:
        seen: set[str] = set()
        todo = [start]
        while todo:
            u = todo.pop()
            for t in graph[u]:
                if (u, t) != skip and t not in seen:
                    seen.add(t)
                    todo.append(t)
        return seen

    return {u: {v for v in vs if v not in reach(u, (u, v))} for u, vs in graph.items()}


def mermaid(edges: Iterable[Edge], layers: Iterable[Iterable[str]] = LAYERS, *, full: bool = False) -> str:
    """The unit graph as a Mermaid flowchart, one subgraph per layer (highest first), edges sorted;
    transitively reduced (an import implied by a chain of others is not drawn) unless ``full``."""
    graph = unit_edges(edges)
    if not full:
        graph = reduced(graph)
    lines = ["flowchart TD"]
    for i, units in reversed(list(enumerate(layers))):
        present = [u for u in units if u in graph]
        if not present:
            continue
        lines.append(f"  subgraph L{i}[layer {i}]")
        lines += [f"    {_node(u)}[{u}]" for u in present]
        lines.append("  end")
    for u in sorted(graph):
        lines += [f"  {_node(u)} --> {_node(t)}" for t in sorted(graph[u])]
    return "\n".join(lines) + "\n"


def _node(unit: str) -> str:
    return unit.strip("_") or unit


DOC = ROOT / "docs" / "architecture.md"
DOC_BEGIN, DOC_END = "<!-- import-graph:begin -->\n", "<!-- import-graph:end -->"


def update_doc(picture: str, doc: Path = DOC) -> bool:
    """Put ``picture`` (Mermaid) between the markers of ``doc``; returns whether the file changed."""
    text = doc.read_text(encoding="utf-8")
    a, b = text.index(DOC_BEGIN) + len(DOC_BEGIN), text.index(DOC_END)
    new = text[:a] + "```mermaid\n" + picture + "```\n" + text[b:]
    if new != text:
        doc.write_text(new, encoding="utf-8")
    return new != text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="check the layer rules and cycles; exit 1 on a violation")
    ap.add_argument("--modules", action="store_true", help="print every module-to-module edge")
    ap.add_argument("--full", action="store_true", help="draw every unit-to-unit import (not the reduction)")
    ap.add_argument("--update-doc", action="store_true", help="rewrite the picture in docs/architecture.md")
    a = ap.parse_args(argv)
    edges = module_edges()
    if a.check:
        problems = violations(edges)
        for p in problems:
            print(p)
        print(f"{len(problems)} violation(s)" if problems else "layers respected, no import cycle")
        return 1 if problems else 0
    if a.modules:
        for e in edges:
            print(f"{e.source} -> {e.target}  ({e.path}:{e.line})" + ("  [namespace]" if e.kind != "import" else ""))
        return 0
    if a.update_doc:
        changed = update_doc(mermaid(edges))
        print(f"{DOC}: {'picture updated' if changed else 'picture already up to date'}")
        return 0
    sys.stdout.write(mermaid(edges, full=a.full))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
