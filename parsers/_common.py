"""Helpers shared by the parsers: exact time text, rotations, joint naming, atomic output, warnings.

Nothing here knows a file format; every format module uses these so that times, quaternions and
joint columns mean the same thing whatever file they came from.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import tomllib
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog import atomic
from impactlog.caches import cache_dir
from impactlog.errors import FormatError, ModelError, ParseError
from impactlog.spatial import quat_to_matrix

if TYPE_CHECKING:
    import pyarrow as pa

NS_PER_S = 1_000_000_000

MappingSource = str | os.PathLike[str] | Mapping[str, Any] | None
"""What a reader's ``mapping=`` takes: the path of a TOML file, a dict already parsed, or None (no mapping)."""


class ParserWarning(UserWarning):
    """A parser read the input but something is worth knowing (joint count mismatch, skipped rows)."""


def warn(notes: list[str], message: str) -> None:
    """Record ``message`` in a trial's notes and emit it as a ``ParserWarning``."""
    notes.append(message)
    warnings.warn(message, ParserWarning, stacklevel=3)


def times_in_order(
    t_ns: np.ndarray, *, lenient: bool, refusal: Callable[[int], str], valid: np.ndarray | None = None
) -> np.ndarray | None:
    """The time rule of the binary logs (worldlog, mc_rtc): each row's time must be after the previous
    row's (of the ``valid`` rows: a bool mask, default all). None when it holds; else a ParseError with
    ``refusal(i)`` (``i``: the first row that breaks it), or with ``lenient`` the rows to keep: those whose
    time is after every earlier row's (bool (n,); the first row is kept)."""
    steps_back = np.diff(t_ns) <= 0
    bad = np.flatnonzero(steps_back if valid is None else steps_back & valid[1:])
    if not bad.size:
        return None
    if not lenient:
        raise ParseError(refusal(int(bad[0]) + 1))
    later = np.ones(t_ns.size, dtype=bool)
    later[1:] = t_ns[1:] > np.maximum.accumulate(t_ns)[:-1]
    return later


def keep_before_damage(damage: str, kept: int, unit: str, path: Path, *, lenient: bool, notes: list[str]) -> None:
    """A binary log damaged after ``kept`` intact ``unit`` (``"frames"``, ``"records"``): strict, a
    ParseError naming the damage and the file; lenient, a note and a ``ParserWarning`` that those are kept
    (the caller then returns them)."""
    if not lenient:
        raise ParseError(f"{damage} (use --lenient to keep the {kept} {unit} before it): {path}")
    message = f"{path.name}: {damage}; kept the {kept} {unit} before it"
    notes.append(message)
    warnings.warn(message, ParserWarning, stacklevel=4)  # the reader's caller, as ``warn`` from the reader


# --- exact decimal time text <-> int64 ns ----------------------------------------------------------
_DECIMAL = r"^(?P<sec>\d+)(?:\.(?P<frac>\d*))?$"


def decimal_chars_to_ns(chars: np.ndarray, digits: int = 9) -> np.ndarray | None:
    """(k, L) uint8 matrix of unsigned ``ddd.fff`` tokens of one length L to int64 (units of 10^-digits),
    by integer digit arithmetic (one vectorised step per character position); None when a token has
    another shape (no point, a sign, an exponent)."""
    k, length = chars.shape
    out = np.empty(k, dtype=np.int64)
    if k == 0:
        return out
    dot = np.argmax(chars == 46, axis=1)
    lo, hi = int(dot.min()), int(dot.max())
    for p in [lo] if lo == hi else np.unique(dot).tolist():
        sub = None if lo == hi else np.flatnonzero(dot == p)
        c = chars if sub is None else chars[sub]
        if p == 0 or p > 18:
            return None
        d = c - np.uint8(48)  # wraps below '0': one test catches every non-digit
        if np.any(d[:, :p] > 9) or np.any(d[:, p + 1 :] > 9):
            return None
        if p + digits > 19:  # more digits than int64 ns hold
            return None
        ns = np.zeros(c.shape[0], dtype=np.int64)
        for j in range(p):
            ns = ns * 10 + d[:, j]
        if np.any(ns > (2**63 - 1) // 10**digits - 1):  # beyond int64 ns: the general path says so
            return None
        frac = np.zeros(c.shape[0], dtype=np.int64)
        nf = length - p - 1
        for j in range(digits):
            frac = frac * 10 + (d[:, p + 1 + j] if j < nf else 0)
        ns = ns * 10**digits + frac
        if nf > digits:
            ns = ns + (d[:, p + 1 + digits] >= 5)
        if sub is None:
            out[:] = ns
        else:
            out[sub] = ns
    return out


def _decimal_ns_fast(arr: pa.Array, digits: int) -> np.ndarray | None:
    """Unsigned ``ddd.ffffff`` strings to ns straight from the Arrow buffers; None when any string has
    another shape (the general path then handles it)."""
    import pyarrow as pa  # here, not at the top: see parse_time_ns

    if arr.null_count or len(arr) == 0 or arr.type != pa.string():
        return None
    n = len(arr)
    offsets = np.frombuffer(arr.buffers()[1], dtype=np.int32, count=n + 1, offset=arr.offset * 4)
    data = np.frombuffer(arr.buffers()[2], dtype=np.uint8)
    lens = np.diff(offsets)
    out = np.empty(n, dtype=np.int64)
    lo, hi = int(lens.min()), int(lens.max())
    for length in [lo] if lo == hi else np.unique(lens).tolist():
        if length == 0 or length > 30:
            return None
        if lens[0] == lens[-1] == length and offsets[-1] - offsets[0] == n * length:
            rows = None
            chars = data[offsets[0] : offsets[-1]].reshape(n, length)  # one length: a view, no copy
        else:
            rows = np.flatnonzero(lens == length)
            chars = data[offsets[:-1][rows, None] + np.arange(length)]
        ns = decimal_chars_to_ns(chars, digits)
        if ns is None:
            return None
        if rows is None:
            out[:] = ns
        else:
            out[rows] = ns
    return out


def parse_time_ns(text: pa.Array | pa.ChunkedArray | Sequence[str], *, scale_ns: int = NS_PER_S) -> np.ndarray:
    """Decimal time strings to int64 [ns] without going through float.

    ``"1403256789.123457"`` is split at the point and both parts are read as integers, so the result is
    exact for up to 9 fractional digits (a 10th digit rounds half up). Other spellings (``1e-3``) fall
    back to ``round(float(s) * scale)``.

    Args:
        text: the time column as strings.
        scale_ns: nanoseconds per unit of the text (1e9 for seconds, 1e6 for ms, 1 for ns).

    Returns:
        int64 array [ns].

    Raises:
        ValueError: with ``.args[1]`` the index of the first string that is not a finite number.
    """
    # pyarrow here, not at the top: its import is 0.05 s of every command (-X importtime), and a read
    # through the compiled scanner (a DataLogger set) never needs it
    import pyarrow as pa

    arr = text if isinstance(text, pa.Array | pa.ChunkedArray) else pa.array(list(text), pa.string())
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    if arr.type != pa.string():
        arr = arr.cast(pa.string())
    digits = {NS_PER_S: 9, 1_000_000: 6, 1_000: 3, 1: 0}.get(scale_ns)
    if digits is not None:
        fast = _decimal_ns_fast(arr, digits)
        if fast is not None:
            return fast
    # here, not at the top: pyarrow.compute costs ~0.04 CPU-s to import (session 6, min of 5 cold
    # processes), which every read paid while only this rarely taken path needs it
    import pyarrow.compute as pc

    neg = pc.fill_null(pc.starts_with(arr, "-"), False)
    body = pc.utf8_ltrim(arr, "-+")
    parts = pc.extract_regex(body, _DECIMAL)
    ok = pc.fill_null(pc.is_valid(parts), False).to_numpy(zero_copy_only=False)
    out = np.zeros(len(arr), dtype=np.int64)
    if digits is not None and ok.any():
        sec = pc.struct_field(parts, "sec")
        frac = pc.fill_null(pc.struct_field(parts, "frac"), "")
        sec_s = pc.fill_null(sec, "0")
        n_dig = pc.utf8_length(sec_s)
        big = pc.or_(pc.greater(n_dig, 19), pc.and_(pc.equal(n_dig, 19), pc.greater(sec_s, "9223372036854775807")))
        long_sec = pc.fill_null(big, False).to_numpy(zero_copy_only=False)
        if long_sec.any():  # more digits than int64 holds: the range check below names it
            ok = ok & ~long_sec
            sec_s = pc.if_else(pa.array(long_sec), "0", sec_s)
        sec_np = pc.cast(sec_s, pa.int64()).to_numpy(zero_copy_only=False)
        over = ok & (sec_np > (2**63 - 1) // scale_ns - 1)
        if over.any():
            i = int(np.argmax(over))
            raise ValueError(f"'{arr[i].as_py()}' is beyond the int64 ns range (about 292 years)", i)
        ns = sec_np * np.int64(scale_ns)
        if digits:
            f = pc.utf8_rpad(pc.utf8_slice_codeunits(frac, 0, digits), digits, "0")
            f = pc.if_else(pc.equal(f, ""), "0", f)
            ns = ns + pc.cast(f, pa.int64()).to_numpy(zero_copy_only=False)
        nxt = pc.utf8_slice_codeunits(frac, digits, digits + 1)
        ns = ns + pc.fill_null(pc.greater_equal(nxt, "5"), False).to_numpy(zero_copy_only=False).astype(np.int64)
        out = np.where(ok, ns, 0)
    bad = np.flatnonzero(~ok) if digits is not None else np.arange(len(arr))
    if bad.size:
        strs = arr.take(pa.array(bad)).to_pylist()
        for i, s in zip(bad.tolist(), strs, strict=True):
            try:
                v = float(s)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise ValueError(f"'{s}' is not a time", i) from None
            if not np.isfinite(v):
                raise ValueError(f"'{s}' is not a finite time", i)
            if abs(v * scale_ns) >= 2**63:
                raise ValueError(f"'{s}' is beyond the int64 ns range (about 292 years)", i)
            out[i] = round(v * scale_ns)  # float fallback keeps its own sign
    return np.where(ok & neg.to_numpy(zero_copy_only=False), -out, out)


def format_time_s(t_ns: np.ndarray) -> list[str]:
    """int64 [ns] to exact decimal seconds (``1500000000 -> "1.5"``), shortest form."""
    t = np.asarray(t_ns, dtype=np.int64)
    sec, frac = np.divmod(np.abs(t), NS_PER_S)
    out = []
    for neg, s, f in zip((t < 0).tolist(), sec.tolist(), frac.tolist(), strict=True):
        text = f"{s}.{f:09d}".rstrip("0")
        if text.endswith("."):
            text += "0"
        out.append(("-" if neg else "") + text)
    return out


def base_at(base_t_ns: np.ndarray, base_values: np.ndarray, t_ns: np.ndarray) -> np.ndarray:
    """Base poses (x y z qx qy qz qw) held at ``t_ns``: the last sample at or before each time; times
    before the first base sample take the first one."""
    idx = np.clip(np.searchsorted(base_t_ns, t_ns, side="right") - 1, 0, len(base_t_ns) - 1)
    return base_values[idx]


def point_to_world(p: np.ndarray, base: np.ndarray) -> np.ndarray:
    """(n,3) points in the base-link frame to the world, given (n,7) base poses."""
    r = quat_to_matrix(base[:, 3:7])
    return np.einsum("nij,nj->ni", r, p) + base[:, 0:3]


def point_to_base(p: np.ndarray, base: np.ndarray) -> np.ndarray:
    """(n,3) world points to the base-link frame, given (n,7) base poses."""
    r = quat_to_matrix(base[:, 3:7])
    return np.einsum("nji,nj->ni", r, p - base[:, 0:3])


# --- joint naming ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class JointNaming:
    """The joint names a parser gives joint-vector columns, and where they came from.

    Args:
        names: joint names in the robot's order, or None when no robot model is known.
        robot: the robot's name ("" when unknown).
    """

    names: tuple[str, ...] | None
    robot: str = ""
    model: Any = field(default=None, compare=False, repr=False)
    """The RobotModel the names come from, when there is one (a reader that needs its kinematics: the
    PoseSeq's IK links); see :meth:`robot_model`."""
    load: Callable[[], Any] | None = field(default=None, compare=False, repr=False)
    """How to load ``model`` when the names came without it (a shipped model's names from the cache)."""

    def robot_model(self) -> Any:
        """``model``, loaded now when the names came from the cache (None: no model)."""
        if self.model is None and self.load is not None:
            object.__setattr__(self, "model", self.load())
        return self.model

    def columns(self, count: int, *, source: str, notes: list[str], warned: set[str]) -> tuple[str, ...]:
        """Names for ``count`` joint columns: the robot's when the counts match, else ``j0..``.

        A mismatch is warned once per read (``warned`` holds what was already said).
        """
        if self.names is not None and len(self.names) == count:
            return self.names
        if self.names is not None and "joint-count" not in warned:
            warned.add("joint-count")
            warn(
                notes,
                f"robot '{self.robot}' has {len(self.names)} joints but {source} has {count} joint "
                f"columns; naming them j0..j{count - 1} (pass --robot MODEL with the log's robot)",
            )
        elif self.names is None and "no-robot" not in warned:
            warned.add("no-robot")
            warn(notes, f"no robot model to name the {count} joint columns of {source}; naming them j0..j{count - 1}")
        return tuple(f"j{i}" for i in range(count))


def resolve_robot(robot: Any) -> JointNaming:
    """Joint naming from ``robot``: None (the shipped humanoid), a model name or path, a RobotModel, or a
    plain list of joint names."""
    if robot is not None and not isinstance(robot, str | os.PathLike) and isinstance(robot, Iterable):
        names = tuple(str(n) for n in robot)
        return JointNaming(names, "")
    if robot is not None and hasattr(robot, "joint_names"):
        return JointNaming(tuple(robot.joint_names), str(getattr(robot, "name", "")), robot)
    try:  # impactlog.robot on demand: ~0.03 CPU-s after this module (load 10) that a read given names skips
        from impactlog.robot import load_robot  # type: ignore[attr-defined]
    except ImportError:
        if robot is None:
            return JointNaming(None, "")
        raise ModelError(f"cannot load robot model '{robot}': impactlog.robot.load_robot is not available") from None

    def load() -> Any:
        return load_robot() if robot is None else load_robot(str(robot))

    memo = _shipped_names_file(robot)
    if memo is not None:
        try:
            got = json.loads(memo.read_text())
            return JointNaming(tuple(str(n) for n in got["names"]), str(got["robot"]), load=load)
        except (OSError, ValueError, KeyError, TypeError):
            pass
    model = load()
    if memo is not None:
        with contextlib.suppress(OSError):
            memo.parent.mkdir(parents=True, exist_ok=True)
            tmp = memo.with_name(f"{memo.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"names": list(model.joint_names), "robot": str(model.name)}))
            os.replace(tmp, memo)
    return JointNaming(tuple(model.joint_names), str(model.name), model)


def _shipped_names_file(robot: Any) -> Path | None:
    """Where the joint names of a shipped model (``robot`` None or its name, loaded with the default
    options) are kept once it was loaded: ``cache_dir("robot-names")``, keyed by the bytes of its URDF and
    mapping and of the code that names the joints. A read needs the names only, and loading the model
    costs ~0.15 CPU-s (Pinocchio's import most of it; session 6, load 8), more than parsing a 10-s log.
    None for any other robot (a path, a mapping or strict options in force): that one is loaded."""
    # impactlog.robot: ~0.03 CPU-s after this module (load 10), not paid by a read given joint names
    from impactlog.robot import loader, model

    if not (robot is None or isinstance(robot, str | os.PathLike)) or loader.current_options() != loader.LoadOptions():
        return None
    name = loader.DEFAULT_ROBOT if robot is None else str(robot)
    urdf = loader.SHIPPED_DIR / name / f"{name}.urdf"
    if not name.isidentifier() or not urdf.is_file():
        return None
    digest = hashlib.sha256()
    try:
        for f in (urdf, urdf.with_suffix(".toml"), Path(model.__file__), Path(loader.__file__)):
            digest.update(f.read_bytes() if f.is_file() else b"-")
    except OSError:
        return None
    return cache_dir("robot-names") / f"{name}-{digest.hexdigest()[:16]}.json"


# --- atomic multi-file output --------------------------------------------------------------------------
class AtomicOutput:
    """Files written under temporary names and put in place only when every one succeeded, as a whole.

    ``with AtomicOutput(group=base, replaces=old_members) as out: tmp = out.path(final); write(tmp)``.
    One writer per target at a time (``impactlog.atomic.target_lock`` on ``group``, else on the first
    final; a second writer waits, then gets a FormatError); leftovers of an interrupted earlier write
    are cleaned first. On success a single file is renamed into place; a set (several files, or
    members of the old set in ``replaces`` that the new one lacks, which are removed) is committed
    through a journal (``impactlog.atomic.commit_files``), so a crash leaves the old set or the new
    one. On an exception every temporary file is removed and no final file is touched.

    Args:
        group: the set's base path (``dir/basename``); readers call ``recover(group)`` first.
        replaces: files of the previous output that the new one replaces (any not rewritten is removed).
    """

    def __init__(self, *, group: str | os.PathLike[str] | None = None, replaces: Iterable[Path] = ()) -> None:
        self._pending: list[tuple[Path, Path]] = []
        self._group = Path(group) if group is not None else None
        self._replaces = [Path(p) for p in replaces]
        self._lock: Any = None

    def _take_lock(self, key: Path) -> None:
        if self._lock is not None or not key.parent.is_dir():
            return
        cm = atomic.target_lock(key)
        try:
            cm.__enter__()
        except atomic.OutputBusy as exc:
            raise FormatError(f"{exc}; try again when it has finished") from None
        self._lock = cm
        if self._group is not None:
            atomic.roll_forward(self._group)
        atomic.clean_leftovers(key)

    def path(self, final: str | os.PathLike[str]) -> Path:
        """The temporary path to write for ``final``."""
        final = Path(final)
        if any(f == final for _, f in self._pending):
            raise FormatError(f"two outputs would be written to the same file: {final}")
        self._take_lock(self._group if self._group is not None else final)
        if self._group is not None:
            atomic.clean_leftovers(final)  # a member's temporary file from an interrupted write
        tmp = final.with_name(f".{final.name}.tmp{os.getpid()}")
        self._pending.append((tmp, final))
        return tmp

    @property
    def finals(self) -> list[Path]:
        """The final paths, in registration order."""
        return [f for _, f in self._pending]

    def __enter__(self) -> AtomicOutput:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        try:
            if et is None:
                finals = set(self.finals)
                stale = [p for p in self._replaces if p not in finals and p.exists()]
                if len(self._pending) == 1 and not stale:
                    os.replace(*self._pending[0])
                elif self._pending or stale:
                    atomic.commit_files(self._group or self._pending[0][1], self._pending, stale)
            else:
                for tmp, _ in self._pending:
                    tmp.unlink(missing_ok=True)
        finally:
            if self._lock is not None:
                self._lock.__exit__(None, None, None)


def recover(group: str | os.PathLike[str]) -> None:
    """Before reading the set ``group.*``: complete a write of it that a crash interrupted.

    Raises:
        ParseError: the journal is there but cannot be completed (a read-only directory...).
    """
    base = Path(group)
    if not atomic.journal_path(base).exists():
        return
    try:
        atomic.roll_forward(base)
    except (OSError, ValueError, KeyError) as exc:
        raise ParseError(
            f"an interrupted write of this set left {atomic.journal_path(base)} and it cannot be completed "
            f"({exc}); rerun the write: {base}"
        ) from None


def safe_suffix(name: str) -> str:
    """A signal name usable as a file-name part (``/`` and other separators become ``_``)."""
    return re.sub(r"[^\w().+-]", "_", name)


def read_mapping(
    mapping: MappingSource, valid: Iterable[str], what: str, example: str = ""
) -> tuple[dict[str, Any], str]:
    """A reader's mapping (a TOML file, or a dict already parsed) with its keys checked.

    Args:
        mapping: the TOML path, a dict, or None (no mapping: ``{}``).
        valid: the keys the reader knows.
        what: how messages name it ("topic mapping", "mc_rtc mapping"...).
        example: shown after the valid keys in the unknown-key message (`` (signals = {...})``).

    Returns:
        The mapping as a dict, and what messages should name as its source (the path, or "mapping").

    Raises:
        ParseError: the file cannot be read or parsed, or a key is unknown (valid ones listed).
    """
    if mapping is None:
        return {}, "mapping"
    src = "mapping"
    if isinstance(mapping, str | os.PathLike):
        try:
            cfg = tomllib.loads(Path(mapping).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ParseError(f"cannot read the {what} ({exc}): {mapping}") from exc
        src = str(mapping)
    else:
        cfg = dict(mapping)
    unknown = sorted(set(cfg) - set(valid))
    if unknown:
        raise ParseError(
            f"unknown key(s) {', '.join(unknown)} in the {what}; valid keys: {', '.join(valid)}{example}: {src}"
        )
    return cfg, src


def is_float(tok: bytes | str) -> bool:
    """Whether ``float()`` reads the token (the line-by-line passes name the first one it does not)."""
    try:
        float(tok)
    except ValueError:
        return False
    return True


def parse_error(path: str | os.PathLike[str], line: int | None, what: str) -> ParseError:
    """A ParseError whose message ends with ``file:line`` (or the file alone)."""
    where = f"{path}:{line}" if line is not None else f"{path}"
    return ParseError(f"{what}: {where}")
