"""Typed access to the TOML tables of a task file: numbers within bounds, strings among choices, vectors,
sub-tables with their allowed keys; every error names the key path (``impact.duration_s``) and the file."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from impactlog.errors import DesignError, ImpactlogError


class TableReader:
    """Typed access to the keys of one TOML table ``t``; a subclass words the errors (``error``).

    Shared by the task reader (``TaskTable``) and ``impactlog.optimize.spec`` (the ``[optimize]`` tables)."""

    t: Mapping[str, Any]

    def error(self, k: str, what: str) -> ImpactlogError:
        raise NotImplementedError

    def integer(self, k: str, default: int, *, lo: int = 1, hi: int | None = None) -> int:
        v = self.t.get(k, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise self.error(k, f"expected an integer >= {lo}, found {v!r}")
        if hi is not None and v > hi:
            raise self.error(k, f"expected an integer <= {hi}, found {v!r}")
        return int(v)

    def boolean(self, k: str, default: bool) -> bool:
        v = self.t.get(k, default)
        if not isinstance(v, bool):
            raise self.error(k, f"expected true or false, found {v!r}")
        return v


class TaskTable(TableReader):
    """Typed access to one table of a task file: every error names the key path and the file."""

    def __init__(self, table: Mapping[str, Any], where: str, file: str, allowed: tuple[str, ...]):
        self.t, self.where, self.file = table, where, file
        unknown = [k for k in table if k not in allowed]
        if unknown:
            raise self.error(
                unknown[0], f"unknown key; valid keys{' in ' + where if where else ''}: {', '.join(allowed)}"
            )

    def key(self, k: str) -> str:
        return f"{self.where}.{k}" if self.where else k

    def error(self, k: str, what: str) -> DesignError:
        return DesignError(f"task key '{self.key(k)}': {what}: {self.file}")

    def has(self, k: str) -> bool:
        return k in self.t

    def raw(self, k: str, default: Any = None) -> Any:
        return self.t.get(k, default)

    def string(self, k: str, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
        if k not in self.t:
            if default is None:
                raise self.error(k, "missing; expected a string")
            return default
        v = self.t[k]
        if not isinstance(v, str):
            raise self.error(k, f"expected a string, found {type(v).__name__} {v!r}")
        if choices and v not in choices:
            raise self.error(k, f"expected one of {', '.join(choices)}, found {v!r}")
        return v

    def number(
        self,
        k: str,
        default: float | None = None,
        *,
        lo: float | None = None,
        lo_open: bool = False,
        hi: float | None = None,
    ) -> float:
        if k not in self.t:
            if default is None:
                raise self.error(k, "missing; expected a number")
            return float(default)
        v = self.t[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.error(k, f"expected a finite number, found {type(v).__name__} {v!r}")
        v = float(v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise self.error(k, f"expected a number {'>' if lo_open else '>='} {lo:g}, found {v:g}")
        if hi is not None and v > hi:
            raise self.error(k, f"expected a number <= {hi:g}, found {v:g}")
        return v

    def vector(self, k: str, n: int, default: tuple[float, ...] | None = None) -> tuple[float, ...]:
        if k not in self.t:
            if default is None:
                raise self.error(k, f"missing; expected a list of {n} numbers")
            return default
        v = self.t[k]
        ok = (
            isinstance(v, list)
            and len(v) == n
            and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)
        )
        if not ok:
            raise self.error(k, f"expected a list of {n} finite numbers, found {v!r}")
        return tuple(float(x) for x in v)

    def table(self, k: str, allowed: tuple[str, ...], required: bool = False) -> TaskTable | None:
        if k not in self.t:
            if required:
                raise self.error(k, f"missing table; expected keys: {', '.join(allowed)}")
            return None
        v = self.t[k]
        if not isinstance(v, dict):
            raise self.error(k, f"expected a table, found {type(v).__name__} {v!r}")
        return TaskTable(v, self.key(k), self.file, allowed)
