"""Choreonoid BodyMotion ``.seq`` files (formats.md §3.1): read format versions 1-4, write version 4.

The file is YAML (JSON is also legal). PyYAML is not a dependency, so ``_yaml_load`` reads the subset
Choreonoid's YAMLWriter produces (block mappings and sequences, one-line flow sequences, plain and
quoted scalars); the big ``frames`` blocks go straight to numpy. Components: ``JointDisplacement``
(``JointPosition`` in v1) -> ``q``; ``LinkPosition`` (MultiSE3Seq; ``SE3Format`` XYZQWQXQYQZ,
XYZRPY, XYZQXQYQZQW) -> ``base`` (root link) and ``link/<i>``; ``ZMP`` / ``RelativeZMP`` ->
``zmp_ref`` (world, or converted from the root link frame when relative); any other numeric
component is kept under its content name.
"""

from __future__ import annotations

import json
import os
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import NS_PER_S, AtomicOutput, JointNaming, base_at, format_time_s, point_to_world, warn
from impactlog.parsers._text import shown

from impactlog import names
from impactlog.errors import FormatError, ParseError, check_not_lfs_pointer
from impactlog.spatial import matrix_to_quat, rpy_to_matrix
from impactlog.store import Signal, Trial

JOINT_CONTENTS = ("JointDisplacement", "JointPosition", "MultiJointDisplacementSeq")
LINK_CONTENTS = ("LinkPosition", "MultiLinkPositionSeq")
ZMP_CONTENTS = ("ZMP", "RelativeZMP", "RelativeZmp", "ZMPSeq")


# --- a small YAML subset reader -----------------------------------------------------------------------
# Kept instead of PyYAML for a measured reason (benchmarks/bench_seq_yaml.py, 2026-12, load ~9 on 2 cores):
# 10k frames x 30 joints (6.3 MB) read whole in 0.65 s here (frames parsed as one numpy block), while
# yaml.load with libyaml's CSafeLoader takes 10.8 s to parse alone (16.7x). Debt: the subset covers what
# Choreonoid writes (block mappings/sequences, flow lists, scalars, JSON); anchors, tags and multi-line
# strings are not read. A file it cannot parse is a ParseError naming the line, never a wrong value.
class _Frames:
    """The ``frames`` block: the flow rows as text lines, parsed to numpy on demand."""

    def __init__(self, rows: list[str], lineno: int) -> None:
        self.rows = rows
        self.lineno = lineno


def _scalar(text: str) -> Any:
    t = text.strip()
    if not t or t in ("~", "null", "Null", "NULL"):
        return None
    if t[0] in "\"'" and t[-1] == t[0] and len(t) >= 2:
        return t[1:-1]
    if t in ("true", "True", "TRUE", "yes"):
        return True
    if t in ("false", "False", "FALSE", "no"):
        return False
    low = t.lower()
    if low in (".nan", "nan"):
        return float("nan")
    if low in (".inf", "+.inf", "inf"):
        return float("inf")
    if low in ("-.inf", "-inf"):
        return float("-inf")
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


_FLOW_TOKEN = re.compile(r'\s*(\[|\]|,|"[^"]*"|\'[^\']*\'|[^,\[\]]+)')


def _flow(text: str, where: str) -> Any:
    pos = 0
    stack: list[list[Any]] = []
    cur: list[Any] | None = None
    out: list[Any] | None = None
    while pos < len(text):
        m = _FLOW_TOKEN.match(text, pos)
        if not m:
            break
        tok = m.group(1)
        pos = m.end()
        if tok == "[":
            new: list[Any] = []
            if cur is not None:
                cur.append(new)
                stack.append(cur)
            cur = new
            if out is None:
                out = new
        elif tok == "]":
            if cur is None:
                raise ParseError(f"unbalanced ']' in a flow sequence: {where}")
            cur = stack.pop() if stack else None
        elif tok == ",":
            continue
        elif tok.strip():
            if cur is None:
                raise ParseError(f"text outside a flow sequence '{shown(tok.strip())}': {where}")
            cur.append(_scalar(tok))
    if cur is not None or out is None:
        raise ParseError(f"unterminated flow sequence (expected ']'): {where}")
    return out


def _yaml_load(text: str, path: Path) -> Any:
    """Parse Choreonoid's YAML subset (or JSON) into dicts, lists, scalars and ``_Frames``."""
    stripped = text.lstrip()
    if stripped.startswith("{"):
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise ParseError(f"invalid JSON body motion ({exc.msg} at line {exc.lineno}): {path}") from exc
    lines: list[tuple[int, int, str]] = []  # (lineno, indent, content)
    for i, raw in enumerate(text.splitlines(), start=1):
        content = raw.rstrip()
        if not content.strip() or content.lstrip().startswith("#") or content.strip() in ("---", "..."):
            continue
        if "#" in content and not re.search(r"[\"']", content):
            content = re.sub(r"\s+#.*$", "", content)
        lines.append((i, len(content) - len(content.lstrip(" ")), content.strip()))

    def block(k: int, indent: int) -> tuple[Any, int]:
        if lines[k][2].startswith("-"):
            return seq(k, indent)
        return mapping(k, indent)

    def seq(k: int, indent: int) -> tuple[list[Any], int]:
        items: list[Any] = []
        while k < len(lines) and lines[k][1] == indent and lines[k][2].startswith("-"):
            lineno, _, content = lines[k]
            rest = content[1:].strip()
            if not rest:
                if k + 1 < len(lines) and lines[k + 1][1] > indent:
                    item, k = block(k + 1, lines[k + 1][1])
                else:
                    item, k = None, k + 1
            elif rest.startswith("["):
                item, k = _flow(rest, f"{path}:{lineno}"), k + 1
            elif re.match(r"^[^\[\]{}\"']+:(\s|$)", rest):
                sub = indent + (len(content) - len(rest))
                lines[k] = (lineno, sub, rest)
                item, k = mapping(k, sub)
            else:
                item, k = _scalar(rest), k + 1
            items.append(item)
        return items, k

    def mapping(k: int, indent: int) -> tuple[dict[str, Any], int]:
        out: dict[str, Any] = {}
        while k < len(lines) and lines[k][1] == indent and not lines[k][2].startswith("- "):
            lineno, _, content = lines[k]
            m = re.match(r'^("[^"]*"|\'[^\']*\'|[^:]+?)\s*:(?:\s+(.*))?$', content)
            if not m:
                raise ParseError(f"expected 'key: value', found '{shown(content)}': {path}:{lineno}")
            key = m.group(1).strip("\"'")
            rest = (m.group(2) or "").strip()
            k += 1
            if rest:
                if rest.startswith("["):
                    while rest.count("[") > rest.count("]") and k < len(lines):
                        rest += " " + lines[k][2]
                        k += 1
                    out[key] = _flow(rest, f"{path}:{lineno}")
                else:
                    out[key] = _scalar(rest)
            elif k < len(lines) and (lines[k][1] > indent or (lines[k][1] == indent and lines[k][2].startswith("-"))):
                child_indent = lines[k][1]
                if key == "frames" and lines[k][2].startswith("-"):
                    rows = []
                    start = lines[k][0]
                    while k < len(lines) and lines[k][1] == child_indent and lines[k][2].startswith("-"):
                        rows.append(lines[k][2][1:])
                        k += 1
                    out[key] = _Frames(rows, start)
                else:
                    out[key], k = block(k, child_indent)
            else:
                out[key] = None
        return out, k

    if not lines:
        raise ParseError(f"empty file (no body motion): {path}")
    doc, k = block(0, lines[0][1])
    if k < len(lines):
        raise ParseError(f"unexpected indentation of '{shown(lines[k][2])}': {path}:{lines[k][0]}")
    return doc


def read_yaml_file(path: Path) -> Any:
    """The YAML document of a Choreonoid file (BodyMotion, PoseSeq): read as UTF-8 text (a BOM, which
    YAML allows, is not part of the text), checked not to be a Git LFS pointer, parsed by ``_yaml_load``."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ParseError(f"cannot read ({exc.strerror}): {path}") from None
    except UnicodeDecodeError as exc:
        raise ParseError(f"not a text file (byte {exc.start + 1} is not UTF-8; a binary file?): {path}") from None
    check_not_lfs_pointer(path, text[:64].encode())
    return _yaml_load(text, path)


def _frames_array(frames: Any, per_frame: int | None, path: Path, what: str) -> np.ndarray:
    """A (n, m) float64 array from a frames block (flow rows, nested lists or JSON lists)."""
    if frames is None:
        return np.zeros((0, per_frame or 0))
    if isinstance(frames, _Frames):
        rows = frames.rows
        for i, r in enumerate(rows):  # each frame one closed flow list: a cut last line is not a frame
            t = r.strip()
            flat_t = t.replace("[", " ").replace("]", " ")
            if not (t.startswith("[") and t.endswith("]") and t.count("[") == t.count("]")) or (
                "," in flat_t and not all(x.strip() for x in flat_t.split(","))
            ):
                raise ParseError(
                    f"{what}: frame {i} is not one list '[ v1, v2, ... ]' (found '{shown(t)}'; a cut file?): "
                    f"{path}:{frames.lineno + i}"
                )
        text = " ".join(rows).replace("[", " ").replace("]", " ").replace(",", " ")
        try:
            flat = np.array(text.split(), dtype=np.float64)
        except ValueError:
            bad = next(i for i, r in enumerate(rows) if not _numeric_row(r))
            raise ParseError(f"{what}: frame {bad} is not a list of numbers: {path}:{frames.lineno + bad}") from None
        n = len(rows)
    else:
        if not isinstance(frames, list):
            raise ParseError(f"{what}: 'frames' must be a list of frames, found {type(frames).__name__}: {path}")
        try:
            rows_l = [np.ravel(np.asarray(r, dtype=np.float64)) for r in frames]
        except (TypeError, ValueError):
            raise ParseError(f"{what}: a frame is not a list of numbers: {path}") from None
        n = len(rows_l)
        flat = np.concatenate(rows_l) if rows_l else np.zeros(0)
    if n == 0:
        return np.zeros((0, per_frame or 0))
    if flat.size % n or (per_frame is not None and flat.size != per_frame * n):
        raise ParseError(f"{what}: {flat.size} numbers in {n} frames; expected {per_frame or '?'} per frame: {path}")
    return flat.reshape(n, flat.size // n)


def _numeric_row(r: str) -> bool:
    try:
        [float(x) for x in r.replace("[", " ").replace("]", " ").replace(",", " ").split()]
    except ValueError:
        return False
    return True


def _number(value: Any, key: str, where: str, path: Path, kind: type = float) -> Any:
    """``value`` as int or float, or a ParseError naming the key."""
    try:
        if isinstance(value, bool):
            raise ValueError
        return kind(value) if kind is not Fraction else Fraction(str(value))
    except (TypeError, ValueError, ZeroDivisionError):
        raise ParseError(f"{where}: '{key}' must be a number, found '{shown(str(value))}': {path}") from None


def _get(d: dict[str, Any], *keys: str, default: Any = None) -> Any:
    for k in keys:
        if k in d:
            return d[k]
    return default


# --- reading -------------------------------------------------------------------------------------------
def read_body_motion(path: str | os.PathLike[str], *, naming: JointNaming, lenient: bool = False) -> Trial:
    """Read a BodyMotion ``.seq`` (format versions 1 to 4).

    Args:
        path: the file.
        naming: joint names for the JointDisplacement parts.
        lenient: unused (a YAML document is read whole); accepted for the common signature.

    Returns:
        A designed Trial with ``q``, ``base``, ``link/<i>``, ``zmp_ref`` and any other numeric component.

    Raises:
        ParseError: not a BodyMotion, version >= 5, frames that do not fit ``num_parts``.
    """
    path = Path(path)
    doc = read_yaml_file(path)
    if not isinstance(doc, dict):
        raise ParseError(f"expected a mapping at the top of a BodyMotion file, found {type(doc).__name__}: {path}")
    version = _number(_get(doc, "format_version", "formatVersion", default=1.0), "format_version", "top", path)
    if version >= 5:
        raise ParseError(f"BodyMotion format version {version:g} is not supported (1 to 4 are): {path}")
    top_type = doc.get("type")
    if top_type not in ("CompositeSeq", "BodyMotion", "MultiValueSeq"):
        raise ParseError(f"expected type CompositeSeq or BodyMotion, found '{top_type}': {path}")
    comps = doc.get("components") if top_type != "MultiValueSeq" else [doc]
    if not isinstance(comps, list) or not comps:
        raise ParseError(f"a BodyMotion needs a non-empty 'components' list: {path}")
    notes: list[str] = []
    warned: set[str] = set()
    trial = Trial(role=names.ROLE_DESIGNED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta.update({"format": "choreonoid-seq", "format_version": version})
    pending_zmp: list[tuple[np.ndarray, np.ndarray, bool]] = []
    for i, comp in enumerate(comps):
        if not isinstance(comp, dict):
            raise ParseError(f"component {i} is not a mapping: {path}")
        merged = {**{k: v for k, v in doc.items() if k != "components"}, **comp}
        content = _get(comp, "content", "purpose", default="")
        ctype = comp.get("type", "")
        where = f"component {i} ({content or ctype})"
        rate_raw = _get(merged, "frame_rate", "frameRate")
        offset = _number(_get(merged, "time_offset", "offsetTime", "offset", default=0.0) or 0.0, "offset", where, path)
        has_time = bool(_get(merged, "has_frame_time", "hasFrameTime", default=False))
        parts = _get(comp, "num_parts", "numParts")
        if parts is not None:
            parts = _number(parts, "num_parts", where, path, int)
            if parts < 1:
                raise ParseError(f"{where}: num_parts must be at least 1, found {parts}: {path}")
        if content in JOINT_CONTENTS or ctype in ("MultiJointDisplacementSeq",):
            kind = "joints"
            per = None if parts is None else int(parts) + (1 if has_time else 0)
        elif content in LINK_CONTENTS or ctype in (
            "MultiSE3Seq",
            "MultiSe3Seq",
            "MultiAffine3Seq",
            "MultiLinkPositionSeq",
        ):
            kind = "links"
            per = None
        elif content in ZMP_CONTENTS or ctype in ("Vector3Seq", "ZMPSeq"):
            kind = "zmp" if content in ZMP_CONTENTS or ctype == "ZMPSeq" else "vector3"
            per = 3 + (1 if has_time else 0)
        elif ctype in ("MultiValueSeq",):
            kind = "values"
            per = None if parts is None else int(parts) + (1 if has_time else 0)
        else:
            warn(notes, f"{where}: unknown component type '{ctype}' skipped: {path}")
            continue
        arr = _frames_array(comp.get("frames"), per if kind != "links" else None, path, where)
        t_ns, arr = _times(arr, rate_raw, offset, has_time, path, where)
        if kind == "joints":
            cols = naming.columns(arr.shape[1], source=f"'{path.name}' ({content})", notes=notes, warned=warned)
            trial.add(Signal.canonical(names.Q, t_ns, arr, cols, attrs={"content": content}))
        elif kind == "links":
            fmt = str(_get(comp, "SE3Format", "format", default="XYZQWQXQYQZ"))
            poses = _se3(arr, fmt, int(parts or 1), path, where)
            labels = _get(comp, "part_labels", "partLabels") or []
            for j, pose in enumerate(poses):
                name = names.BASE if j == 0 else f"link/{labels[j] if j < len(labels) else j}"
                trial.add(
                    Signal.canonical(
                        name, t_ns, pose, names.POSE_COLUMNS, frame="world", attrs={"content": content, "part": j}
                    )
                )
        elif kind == "zmp":
            rel = bool(_get(comp, "is_root_relative", "isRootRelative", default=False)) or content in (
                "RelativeZMP",
                "RelativeZmp",
            )
            pending_zmp.append((t_ns, arr, rel))
        else:
            label = str(content or ctype or f"component{i}")
            cols = tuple(names.XYZ) if arr.shape[1] == 3 else tuple(f"v{j}" for j in range(arr.shape[1]))
            trial.add(Signal(label, t_ns, arr, cols, attrs={"content": content, "type": ctype}))
    for t_ns, arr, rel in pending_zmp:
        base = trial.get(names.BASE)
        if rel and base is not None:
            world = point_to_world(arr, base_at(base.t_ns, base.values, t_ns))
            trial.add(
                Signal.canonical(
                    names.ZMP_REF, t_ns, world, names.XYZ, frame="world", attrs={"converted_from": "root_link"}
                )
            )
        else:
            trial.add(Signal.canonical(names.ZMP_REF, t_ns, arr, names.XYZ, frame="base_link" if rel else "world"))
    return trial


def _times(
    arr: np.ndarray, rate_raw: Any, offset: float, has_time: bool, path: Path, where: str
) -> tuple[np.ndarray, np.ndarray]:
    n = arr.shape[0]
    if has_time and arr.shape[1] == 0:  # no frames and no numParts: nothing to take a time from
        return np.zeros(0, dtype=np.int64), arr
    if has_time:
        if not np.all(np.isfinite(arr[:, 0])):
            raise ParseError(f"{where}: a frame time is not a finite number: {path}")
        t = np.round((arr[:, 0] - offset) * NS_PER_S).astype(np.int64)
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise ParseError(
                f"{where}: frame {bad[0] + 1} has time {float(arr[bad[0] + 1, 0])!r} s, not after frame "
                f"{bad[0]}'s {float(arr[bad[0], 0])!r} s: {path}"
            )
        return t, np.ascontiguousarray(arr[:, 1:])
    if rate_raw is None:
        raise ParseError(f"{where}: no frame_rate: {path}")
    rate = _number(rate_raw, "frame_rate", where, path, Fraction)
    if rate <= 0:
        raise ParseError(f"{where}: frame_rate must be positive, found {rate_raw}: {path}")
    if rate.denominator == 1 and NS_PER_S % rate.numerator == 0:
        t = np.arange(n, dtype=np.int64) * (NS_PER_S // rate.numerator)
    else:
        step = NS_PER_S / float(rate)
        t = np.round(np.arange(n) * step).astype(np.int64)
    return t + np.int64(round(offset * NS_PER_S)), arr


def _se3(arr: np.ndarray, fmt: str, parts: int, path: Path, where: str) -> list[np.ndarray]:
    width = {"XYZQWQXQYQZ": 7, "XYZQXQYQZQW": 7, "XYZRPY": 6}.get(fmt)
    if width is None:
        raise ParseError(f"{where}: unknown SE3Format '{fmt}'; known: XYZQWQXQYQZ, XYZQXQYQZQW, XYZRPY: {path}")
    if arr.shape[1] != width * parts:
        raise ParseError(f"{where}: {arr.shape[1]} numbers per frame, expected {width} x {parts} parts ({fmt}): {path}")
    out = []
    for j in range(parts):
        a = arr[:, width * j : width * (j + 1)]
        if fmt == "XYZQWQXQYQZ":
            pose = np.hstack([a[:, 0:3], a[:, 4:7], a[:, 3:4]])
        elif fmt == "XYZQXQYQZQW":
            pose = a.copy()
        else:
            pose = np.hstack([a[:, 0:3], matrix_to_quat(rpy_to_matrix(a[:, 3:6]))])
        out.append(pose)
    return out


# --- writing ---------------------------------------------------------------------------------------------
def _num(v: float) -> str:
    if v != v:
        return ".nan"
    if v in (float("inf"), float("-inf")):
        return ".inf" if v > 0 else "-.inf"
    return repr(float(v))


def _clock(t_ns: np.ndarray) -> tuple[str | None, str]:
    """('frame_rate' text or None when irregular, description)."""
    if t_ns.size < 2:
        return "1000", "one frame"
    d = np.diff(t_ns)
    if np.all(d == d[0]) and t_ns[0] == 0:
        rate = Fraction(NS_PER_S, int(d[0]))
        return (str(rate.numerator) if rate.denominator == 1 else repr(float(rate))), "uniform"
    return None, "irregular"


def write_body_motion(trial: Trial, out: str | os.PathLike[str]) -> list[Path]:
    """Write a BodyMotion ``.seq`` in format version 4, the way Choreonoid >= 2.1 writes it.

    ``q`` (or ``q_ref``) -> JointDisplacement, ``base`` -> LinkPosition (one part, XYZQWQXQYQZ),
    ``zmp_ref`` (or ``zmp``) -> ZMP (``is_root_relative`` when its frame is the base link). Numbers are
    written with Python's shortest round-trip repr (Choreonoid writes %.9g), so a read gives the same
    float64. A component whose clock is not uniform from t = 0 is written with ``has_frame_time``.

    Returns:
        ``[out]`` (written atomically).
    """
    out = Path(out)
    q = trial.get(names.Q) or trial.get(names.Q_REF)
    comps: list[tuple[str, str, Signal, list[str]]] = []
    if q is not None:
        comps.append(("MultiValueSeq", "JointDisplacement", q, [f"num_parts: {q.values.shape[1]}"]))
    base = trial.get(names.BASE)
    if base is not None:
        comps.append(("MultiSE3Seq", "LinkPosition", base, ["num_parts: 1", "SE3Format: XYZQWQXQYQZ"]))
    zmp = trial.get(names.ZMP_REF) or trial.get(names.ZMP)
    if zmp is not None and zmp.frame not in ("world", "", "base_link", "root_link", "WAIST"):
        raise FormatError(
            f"signal '{zmp.name}' is in frame '{zmp.frame}'; a BodyMotion ZMP is in the world or the root link frame"
        )
    if zmp is not None:
        extra = ["is_root_relative: true"] if zmp.frame in ("base_link", "root_link", "WAIST") else []
        comps.append(("Vector3Seq", "ZMP", zmp, extra))
    if not comps:
        raise FormatError(
            f"nothing to write as a BodyMotion: the trial has none of q, q_ref, base, zmp_ref, zmp "
            f"(it has: {', '.join(trial.signals) or 'no signals'})"
        )
    top_rate, _ = _clock(comps[0][2].t_ns)
    lines = [
        "type: CompositeSeq",
        "content: BodyMotion",
        "format_version: 4",
        f"frame_rate: {top_rate or 1000}",
        f"num_frames: {comps[0][2].rows}",
        "components:",
    ]
    for ctype, content, sig, extra in comps:
        rate, _ = _clock(sig.t_ns)
        lines += [
            "  -",
            f"    type: {ctype}",
            f"    content: {content}",
            f"    frame_rate: {rate or top_rate or 1000}",
            f"    num_frames: {sig.rows}",
        ]
        lines += [f"    {e}" for e in extra]
        if rate is None:
            lines.append("    has_frame_time: true")
        lines.append("    frames:")
        v = sig.values
        if content == "LinkPosition":
            p = sig.select(names.POSE_COLUMNS).values
            v = np.hstack([p[:, 0:3], p[:, 6:7], p[:, 3:6]])
        times = format_time_s(sig.t_ns) if rate is None else None
        for i, row in enumerate(v.tolist()):
            body = ", ".join(_num(x) for x in row)
            if content == "LinkPosition":
                body = f"[ {body} ]"
            if times is not None:
                body = f"{times[i]}, {body}"
            lines.append(f"      - [ {body} ]")
    with AtomicOutput() as atomic:
        atomic.path(out).write_text("\n".join(lines) + "\n")
    return atomic.finals
