"""hrpsys-base DataLogger logs: one text file per logged port, ``<basename>.<port>``.

Reads all three port-name generations (bare ``q``/``rfsensor`` before Dec 2013, ``RobotHardware0_q``
since, and the simulators' ``<ROBOT>(Robot)0_q`` / ``RobotHardware_choreonoid0_q``) into canonical
signals, each file on its own clock (files of one save may hold different sample counts: they are
never joined on line index). Writes a Trial back as DataLogger would print it (formats.md §1.2):
``%.6f`` time, every value with 6 decimals (or ``log_precision`` scientific digits), one space after
every value.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
from impactlog.parsers._common import (
    NS_PER_S,
    AtomicOutput,
    JointNaming,
    base_at,
    point_to_base,
    point_to_world,
    recover,
    safe_suffix,
    warn,
)
from impactlog.parsers._printf import COMPILED_MIN_VALUES, write_rows
from impactlog.parsers._text import NumericBlocks, NumericText, read_numeric_text, skipped_notes

from impactlog import names
from impactlog.errors import FormatError, ParseError
from impactlog.spatial import matrix_to_quat, matrix_to_rpy, quat_to_matrix, rpy_to_matrix
from impactlog.store import Signal, Trial

# <RTC instance>_<port>: real robot, hrpsys-simulator, hrpsys + Choreonoid
_RH = re.compile(r"^(?P<rtc>RobotHardware0|RobotHardware_choreonoid0|[^.]*\(Robot\)0)_(?P<port>.+)$")
JOINT_PORTS = frozenset(
    {"q", "dq", "tau", "sh_qOut", "sh_tqOut", "ic_q", "el_q", "abc_q", "st_q", "qRef", "qOut", "seq_qRef", "seq_tqRef"}
)
ACC_SENSORS = frozenset({"gsensor", "accelerometer"})
GYRO_SENSORS = frozenset({"gyrometer", "gyro"})
#: joint ports of torques and of commanded (reference) joints, which the impact analysis does not read
TORQUE_PORTS = frozenset({"tau", "sh_tqOut", "seq_tqRef"})
COMMAND_PORTS = frozenset({"sh_qOut", "qRef", "qOut", "seq_qRef", "ic_q", "el_q", "abc_q", "st_q"})
#: ports that are never DataLogger ports (so that ``run42.csv`` next to ``run42.sh_qOut`` is ignored)
_FOREIGN = frozenset(
    {
        "csv",
        "tsv",
        "txt",
        "mcap",
        "seq",
        "rrd",
        "json",
        "toml",
        "yaml",
        "md",
        "py",
        "png",
        "pos",
        "zmp",
        "waist",
        "hip",
        "gsens",
        "torque",
        "wrenches",
        "optionaldata",
        "log",
        "bin",
    }
)
DEFAULT_PREFIX = "RobotHardware0"
EPOCH_2000_NS = 946_684_800 * NS_PER_S


def find_set(path: str | os.PathLike[str]) -> tuple[str, list[Path]]:
    """The basename and the files of one save, from the basename or any one of its files.

    Raises:
        ParseError: nothing matches (says what was looked for).
    """
    p = Path(path)
    if p.is_file():
        stem = p.name.rsplit(".", 1)[0] if "." in p.name else p.name
        base = str(p.with_name(stem))
    else:
        base = str(p)
    recover(base)  # a save that a crash interrupted is completed first
    files = _members(Path(base))
    if not files:
        raise ParseError(
            f"no DataLogger files match '{Path(base).name}.*' (looked for <basename>.<port> such as "
            f"{Path(base).name}.RobotHardware0_q or {Path(base).name}.sh_qOut in "
            f"{Path(base).parent.resolve()})"
        )
    return base, files


def _members(base: Path) -> list[Path]:
    """The DataLogger files of the set ``base.*``."""
    files = sorted(Path(f) for f in glob.glob(glob.escape(str(base)) + ".*"))
    return [f for f in files if f.is_file() and is_port_file(f.name[len(base.name) + 1 :])]


def is_port_file(port: str) -> bool:
    """Whether ``port`` (the part after the basename) can be a DataLogger port name."""
    return bool(port) and "." not in port and port not in _FOREIGN and not port.endswith(".tmp")


def looks_like_set(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a DataLogger file or a basename with DataLogger files."""
    try:
        find_set(path)
    except ParseError:
        return False
    return True


def read_datalogger(
    path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    naming: JointNaming,
    lenient: bool = False,
    ports: Callable[[str], bool] | None = None,
) -> Trial:
    """Read one DataLogger save.

    Args:
        path: the basename (``run42``), any one file of the set, or an explicit list of its files.
        naming: joint names of the robot (see ``parsers.resolve_robot``).
        lenient: skip and count damaged lines instead of failing.
        ports: read only the ports whose leaf name (the port without its RobotHardware prefix) it
            accepts; of the others only the first block is parsed, for the save's t = 0 (the earliest
            first sample of every port, as in a whole read), and they are listed in
            ``meta["ports_not_read"]``.

    Returns:
        A Trial (role "simulated" when the ports are a simulator's, ``<ROBOT>(Robot)0_*`` or
        ``RobotHardware_choreonoid0_*``; "measured" otherwise): canonical signals (``q dq tau q_ref
        wrench/<s> imu/<s>/acc imu/<s>/gyro base zmp_ref zmp``) and every other port under its own name.
        ``start_ns`` is the first sample's epoch time when the log's clock is the Unix epoch; otherwise
        (simulation time) ``meta["time_origin_ns"]`` holds the log-clock time of t = 0.
    """
    if isinstance(path, str | os.PathLike):
        base, files = find_set(path)
    else:
        files = [Path(f) for f in path]
        base = str(files[0].with_name(files[0].name.rsplit(".", 1)[0]))
        stem0 = Path(base).name
        files = [f for f in files if f.name.startswith(stem0 + ".") and is_port_file(f.name[len(stem0) + 1 :])]
        if not files:
            raise ParseError(f"none of the given files is a DataLogger port file of '{stem0}': {Path(base).parent}")
    stem = Path(base).name
    notes: list[str] = []
    warned: set[str] = set()
    skipped_total = 0
    raw: dict[str, tuple[np.ndarray, np.ndarray, Path]] = {}
    not_read: list[str] = []
    firsts: list[int] = []
    if ports is not None:
        for f in [f for f in files if not ports(_split(f.name[len(stem) + 1 :])[1])]:
            try:
                first = NumericBlocks(f, lenient=lenient).next()
            except ParseError as exc:
                if lenient and "empty file" in str(exc):
                    continue
                raise
            if first is not None and first[0].shape[0]:
                firsts.append(int(first[0][0]))
            not_read.append(f.name[len(stem) + 1 :])
        files = [f for f in files if ports(_split(f.name[len(stem) + 1 :])[1])]

    def parse(f: Path) -> NumericText | ParseError:
        try:
            return read_numeric_text(f, lenient=lenient, what="values")
        except ParseError as exc:
            return exc

    for f, r in zip(files, _one_ahead(parse, files), strict=True):
        port = f.name[len(stem) + 1 :]
        if isinstance(r, ParseError):
            if lenient and "empty file" in str(r):
                warn(notes, f"skipped empty file {f}")
                continue
            raise r
        notes.extend(skipped_notes(f.name, r.skipped))
        if r.skipped:
            skipped_total += len(r.skipped)
            warn(notes, f"{f}: {len(r.skipped)} line(s) skipped")
            notes.pop()
        raw[port] = (r.t_ns, r.values, f)
    if not raw:
        raise ParseError(f"no readable DataLogger files in the set '{stem}.*': {Path(base).parent}")
    t0 = min([int(t[0]) for t, _, _ in raw.values()] + firsts)
    start_ns = t0 if t0 >= EPOCH_2000_NS else None
    # a simulator's RobotHardware instance (<ROBOT>(Robot)0, RobotHardware_choreonoid0) says who logged it
    simulated = any(_split(p)[0] not in (None, DEFAULT_PREFIX) for p in raw)
    trial = Trial(
        role=names.ROLE_SIMULATED if simulated else names.ROLE_MEASURED,
        robot=naming.robot,
        sources=[str(f) for f in files],
        start_ns=start_ns,
        notes=notes,
    )
    if start_ns is None:
        trial.meta["time_origin_ns"] = t0
    trial.meta["format"] = "datalogger"
    trial.meta["skipped_rows"] = skipped_total
    if ports is not None:
        trial.meta["ports_not_read"] = not_read
    sigs = _map_ports(raw, t0, naming, notes, warned)
    for s in sigs:
        trial.add(s)
    return trial


def iter_datalogger(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    window_ns: int,
    margin_ns: int,
    lenient: bool = False,
    ports: Callable[[str], bool] | None = None,
) -> Iterator[tuple[int, int, Trial]]:
    """One DataLogger save read in time windows: ``(lo, hi, trial)`` per window of ``window_ns``.

    ``trial`` is what ``read_datalogger`` gives, restricted to the samples at ``lo - margin_ns <= t <
    hi + margin_ns`` (t on the whole save's clock, t = 0 at its first sample): the margins let what is
    derived near a window's edges (filters, differences, trails) come out as from the whole log. Each
    file is parsed in blocks (``_text.NumericBlocks``), so the memory is a few windows', not the log's.
    The last window's ``hi`` is past every sample. ``ports``: read only the ports whose leaf name (the
    port without its RobotHardware prefix) it accepts (none accepted: no window).
    """
    base, files = find_set(path)
    stem = Path(base).name
    if ports is not None:
        files = [f for f in files if ports(_split(f.name[len(stem) + 1 :])[1])]
        if not files:
            return  # none of the ports asked for (a log without F/T sensors): no window
    if not files:
        raise ParseError(f"no DataLogger port of '{stem}' to read here: {Path(base).parent}")
    blocks: dict[str, NumericBlocks] = {}
    pending: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for f in files:
        try:
            blocks[f.name[len(stem) + 1 :]] = NumericBlocks(f, lenient=lenient)
        except ParseError as exc:
            if lenient and "empty file" in str(exc):
                continue
            raise
    if not blocks:
        raise ParseError(f"no readable DataLogger files in the set '{stem}.*': {Path(base).parent}")
    for port, b in blocks.items():
        got = b.next()
        pending[port] = [got] if got is not None and got[0].shape[0] else []
    firsts = [int(v[0][0][0]) for v in pending.values() if v]
    if not firsts:
        raise ParseError(f"no samples in the DataLogger set '{stem}.*': {Path(base).parent}")
    t0 = min(firsts)
    start_ns = t0 if t0 >= EPOCH_2000_NS else None
    simulated = any(_split(p)[0] not in (None, DEFAULT_PREFIX) for p in blocks)
    warned: set[str] = set()
    said: set[str] = set()
    lo = 0
    while True:
        hi = lo + int(window_ns)
        need = t0 + hi + int(margin_ns)  # absolute: rows before this time, and one past it, are in hand
        raw: dict[str, tuple[np.ndarray, np.ndarray, Path]] = {}
        more = False
        for port, b in blocks.items():
            parts = pending[port]
            while not parts or int(parts[-1][0][-1]) < need:
                got = b.next()
                if got is None:
                    break
                if got[0].shape[0]:
                    parts.append(got)
            if len(parts) > 1:
                parts[:] = [(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))]
            if not parts:
                continue
            t, v = parts[0]
            a, z = np.searchsorted(t, [t0 + lo - int(margin_ns), need], side="left")
            if z > a:
                raw[port] = (t[a:z], v[a:z], b.path)
            if z < t.shape[0] or not b._done:
                more = True
            keep = int(np.searchsorted(t, t0 + hi - int(margin_ns), side="left"))  # what the next window needs
            # a copy, so that the block it was cut from is freed now, not when the next block is joined
            parts[:] = [(t[keep:].copy(), v[keep:].copy(order="K"))] if keep < t.shape[0] else []
        notes: list[str] = []
        if not more:
            for b in blocks.values():
                notes.extend(skipped_notes(b.path.name, b.skipped))
                if b.skipped:
                    warn(notes, f"{b.path}: {len(b.skipped)} line(s) skipped")
                    notes.pop()
        trial = Trial(
            role=names.ROLE_SIMULATED if simulated else names.ROLE_MEASURED,
            robot=naming.robot,
            sources=[str(b.path) for b in blocks.values()],
            start_ns=start_ns,
            notes=notes,
        )
        if start_ns is None:
            trial.meta["time_origin_ns"] = t0
        trial.meta["format"] = "datalogger"
        trial.meta["skipped_rows"] = sum(len(b.skipped) for b in blocks.values())
        if raw:
            mapped: list[str] = []
            for sig in _map_ports(raw, t0, naming, mapped, warned):
                trial.add(sig)
            trial.notes.extend(n for n in mapped if n not in said)
            said.update(mapped)
        yield lo, (hi if more else max(hi, _last_ns(trial) + 1)), trial
        if not more:
            return
        lo = hi


def _last_ns(trial: Trial) -> int:
    return max((int(s.t_ns[-1]) for s in trial if s.rows), default=0)


def _one_ahead(fn: Callable[[Path], NumericText | ParseError], files: list[Path]) -> Iterator[NumericText | ParseError]:
    """``fn`` over ``files`` in order, two files in flight: the next one parses while this one finishes.

    pyarrow's reader is multi-threaded itself but has serial stretches (the first block, the column
    copy into the Fortran-order block, which holds no GIL either); a second file in flight fills them.
    Never more than two: memory stays bounded and the first bad file stops the read (at most one file
    beyond it was parsed).
    """
    if len(files) < 2:
        yield from map(fn, files)
        return
    with ThreadPoolExecutor(max_workers=2) as pool:
        ahead: Future[NumericText | ParseError] = pool.submit(fn, files[0])
        for nxt in files[1:]:
            following = pool.submit(fn, nxt)
            yield ahead.result()
            ahead = following
        yield ahead.result()


def _split(port: str) -> tuple[str | None, str]:
    m = _RH.match(port)
    return (m.group("rtc"), m.group("port")) if m else (None, port)


def _map_ports(
    raw: dict[str, tuple[np.ndarray, np.ndarray, Path]],
    t0: int,
    naming: JointNaming,
    notes: list[str],
    warned: set[str],
) -> list[Signal]:
    out: dict[str, Signal] = {}
    taken: set[str] = set()

    def put(sig: Signal, port: str) -> None:
        if sig.name in out:
            warn(
                notes,
                f"both {out[sig.name].attrs.get('port')} and {port} map to '{sig.name}'; "
                f"keeping the second under its port name",
            )
            sig = Signal(
                port, sig.t_ns, sig.values, sig.columns, unit=sig.unit, frame=sig.frame, kind=sig.kind, attrs=sig.attrs
            )
        out[sig.name] = sig
        taken.add(port)

    def rel(port: str) -> np.ndarray:
        return raw[port][0] - np.int64(t0)

    # base first: the ZMPs need it
    base_port = _pick_base(raw)
    base: Signal | None = None
    if base_port is not None:
        base = _base_signal(base_port, raw, rel)
        put(base, "+".join(base_port) if isinstance(base_port, tuple) else base_port)
        for p in base_port if isinstance(base_port, tuple) else (base_port,):
            taken.add(p)
    have_sh_q = any(_split(p)[1] == "sh_qOut" for p in raw)
    for port, (_, v, f) in raw.items():
        if port in taken:
            continue
        rtc, leaf = _split(port)
        m = v.shape[1]
        attrs = {"port": port}
        t = rel(port)
        hw = rtc is not None or "_" not in leaf  # a RobotHardware port (bare names before Dec 2013)
        if leaf in JOINT_PORTS:
            cols = naming.columns(m, source=f"'{f.name}'", notes=notes, warned=warned)
            canon = {"q": names.Q, "dq": names.DQ, "tau": names.TAU}.get(leaf) if hw else None
            if leaf == "sh_qOut" or (leaf == "qRef" and not have_sh_q):
                canon = names.Q_REF
            if canon:
                put(Signal.canonical(canon, t, v, cols, attrs=attrs), port)
            else:
                unit, kind = names.CANONICAL[names.TAU if "tq" in leaf or leaf == "tau" else names.Q]
                put(Signal(port, t, v, cols, unit=unit, kind=kind, attrs=attrs), port)
        elif hw and leaf.endswith("sensor") and leaf not in ACC_SENSORS and m == 6:
            put(Signal.canonical(names.wrench(leaf), t, v, names.WRENCH_COLUMNS, frame=leaf, attrs=attrs), port)
        elif hw and leaf in ACC_SENSORS and m == 3:
            put(Signal.canonical(names.imu_acc(leaf), t, v, ("ax", "ay", "az"), frame=leaf, attrs=attrs), port)
        elif hw and leaf in GYRO_SENSORS and m == 3:
            put(Signal.canonical(names.imu_gyro(leaf), t, v, ("wx", "wy", "wz"), frame=leaf, attrs=attrs), port)
        elif port in ("sh_zmpOut", "st_zmp") and m == 3:
            canon = names.ZMP_REF if port == "sh_zmpOut" else names.ZMP
            put(_zmp_signal(canon, t, v, base, attrs), port)
        else:
            put(Signal(port, t, v, _generic_columns(leaf, m), attrs=attrs), port)
    return list(out.values())


def _generic_columns(leaf: str, m: int) -> tuple[str, ...]:
    low = leaf.lower()
    if m == 3 and "rpy" in low:
        return ("r", "p", "y")
    if m == 3:
        return names.XYZ
    if m == 6 and (low.endswith("sensor") or low.endswith("sensorout") or "wrench" in low):
        return names.WRENCH_COLUMNS
    return tuple(f"v{j}" for j in range(m))


def _pick_base(raw: dict[str, tuple[np.ndarray, np.ndarray, Path]]) -> str | tuple[str, str] | None:
    """The port(s) the base pose comes from: the simulator's WAIST, then abc_baseTformOut, then
    sh_basePosOut + sh_baseRpyOut."""
    for port, (_, v, _) in raw.items():
        if _split(port)[1] == "WAIST" and v.shape[1] in (6, 12):
            return port
    for port in ("abc_baseTformOut", "sh_baseTformOut"):
        if port in raw and raw[port][1].shape[1] == 12:
            return port
    if "sh_basePosOut" in raw and "sh_baseRpyOut" in raw:
        return ("sh_basePosOut", "sh_baseRpyOut")
    return None


def _base_signal(
    port: str | tuple[str, str], raw: dict[str, tuple[np.ndarray, np.ndarray, Path]], rel: object
) -> Signal:
    relf = rel  # callable
    if isinstance(port, tuple):
        (tp, vp, _), (tr, vr, _) = raw[port[0]], raw[port[1]]
        common, ip, ir = np.intersect1d(tp, tr, assume_unique=True, return_indices=True)
        pos, quat = vp[ip], matrix_to_quat(rpy_to_matrix(vr[ir]))
        t = common - (tp[0] - relf(port[0])[0])  # type: ignore[operator]
        src = f"{port[0]} + {port[1]} (joined on time)"
    else:
        _, v, _ = raw[port]
        t = relf(port)  # type: ignore[operator]
        if v.shape[1] == 6:
            pos, quat = v[:, 0:3], matrix_to_quat(rpy_to_matrix(v[:, 3:6]))
        else:
            pos, quat = v[:, 0:3], matrix_to_quat(v[:, 3:12].reshape(-1, 3, 3))
        src = port
    return Signal.canonical(
        names.BASE, t, np.hstack([pos, quat]), names.POSE_COLUMNS, frame="world", attrs={"port": src}
    )


def _zmp_signal(canon: str, t: np.ndarray, v: np.ndarray, base: Signal | None, attrs: dict) -> Signal:
    """A ZMP printed in the base-link frame, in the world when the base pose is known."""
    if base is None:
        return Signal.canonical(canon, t, v, names.XYZ, frame="base_link", attrs=attrs)
    world = point_to_world(v, base_at(base.t_ns, base.values, t))
    return Signal.canonical(canon, t, world, names.XYZ, frame="world", attrs={**attrs, "converted_from": "base_link"})


# --- writer --------------------------------------------------------------------------------------------
def write_datalogger(
    trial: Trial,
    basename: str | os.PathLike[str],
    *,
    robot_prefix: str = DEFAULT_PREFIX,
    precision: int = 0,
) -> list[Path]:
    """Write ``trial`` as the files one DataLogger ``save(basename)`` produces.

    Port names: ``<robot_prefix>_q _dq _tau _<force sensor> _gsensor _gyrometer`` for RobotHardware
    ports (``robot_prefix`` is ``RobotHardware0`` on a real robot, ``<ROBOT>(Robot)0`` in
    hrpsys-simulator, ``""`` for the pre-2013 bare names), ``sh_qOut`` for ``q_ref``, ``sh_zmpOut`` /
    ``st_zmp`` for ``zmp_ref`` / ``zmp`` (printed in the base-link frame), the base pose as the
    simulator's ``<prefix>_WAIST`` (x y z r p y) when the prefix is a simulator's, else as
    ``abc_baseTformOut`` (x y z + row-major rotation). Other signals go to a port named after them.

    Args:
        trial: what to write; absolute times are ``start_ns`` (or ``meta["time_origin_ns"]``) + t.
        basename: path prefix of the files.
        robot_prefix: RobotHardware instance name.
        precision: DataLogger's ``log_precision``: 0 prints values ``fixed`` with 6 decimals, n > 0
            prints them ``scientific`` with n digits (17 keeps float64 bit for bit).

    Returns:
        The files written (all renamed into place only when every one was written).
    """
    base_path = Path(basename)
    origin = trial.start_ns if trial.start_ns is not None else int(trial.meta.get("time_origin_ns", 0))
    rh = (robot_prefix + "_") if robot_prefix else ""
    base = trial.get(names.BASE)
    plan: list[tuple[str, np.ndarray, np.ndarray]] = []
    for sig in trial:
        name = sig.name
        if name in (names.Q, names.DQ, names.TAU):
            port = rh + name
        elif name == names.Q_REF:
            port = "sh_qOut"
        elif name.startswith(names.WRENCH_PREFIX):
            port = rh + name[len(names.WRENCH_PREFIX) :]
        elif name.startswith(names.IMU_PREFIX) and (name.endswith("/acc") or name.endswith("/gyro")):
            port = rh + name[len(names.IMU_PREFIX) :].rsplit("/", 1)[0]
        elif name == names.BASE:
            continue
        elif name in (names.ZMP_REF, names.ZMP):
            port = "sh_zmpOut" if name == names.ZMP_REF else "st_zmp"
            plan.append((port, sig.t_ns, _zmp_in_base(sig, base)))
            continue
        else:
            port = safe_suffix(name)
        plan.append((port, sig.t_ns, sig.values))
    if base is not None:
        if "(Robot)0" in robot_prefix:
            rpy = matrix_to_rpy(quat_to_matrix(base.values[:, 3:7]))
            plan.append((rh + "WAIST", base.t_ns, np.hstack([base.values[:, 0:3], rpy])))
        else:
            rot = quat_to_matrix(base.values[:, 3:7]).reshape(-1, 9)
            plan.append(("abc_baseTformOut", base.t_ns, np.hstack([base.values[:, 0:3], rot])))
    ports = [p for p, _, _ in plan]
    dup = sorted({p for p in ports if ports.count(p) > 1})
    if dup:
        raise FormatError(f"two signals would be written to the same DataLogger port: {', '.join(dup)}")
    # the compiled printer pays off for the whole set (numba loads once), not file by file
    compiled = sum(v.size + v.shape[0] for _, _, v in plan) >= COMPILED_MIN_VALUES
    # the set replaces the previous one as a whole: ports the new set lacks are removed
    with AtomicOutput(group=base_path, replaces=_members(base_path)) as out:
        for port, t, v in plan:
            final = base_path.with_name(f"{base_path.name}.{port}")
            _write_port(out.path(final), t + np.int64(origin), v, precision, compiled=compiled)
    return out.finals


def _zmp_in_base(sig: Signal, base: Signal | None) -> np.ndarray:
    if sig.frame in ("base_link", "WAIST", "base"):
        return sig.values
    if base is None:
        raise FormatError(
            f"signal '{sig.name}' is in frame '{sig.frame or 'world'}' but DataLogger prints ZMPs in "
            "the base-link frame and the trial has no 'base' pose to convert it"
        )
    return point_to_base(sig.values, base_at(base.t_ns, base.values, sig.t_ns))


def _write_port(path: Path, t_abs_ns: np.ndarray, values: np.ndarray, precision: int, *, compiled: bool) -> None:
    """Lines as LoggerPort::dumpLog prints them: ``%.6f`` of ``sec + nsec/1e9``, each value + one space
    (``compiled``: with the compiled printer, the same bytes)."""
    sec, nsec = np.divmod(t_abs_ns, NS_PER_S)
    t_s = sec.astype(np.float64) + nsec.astype(np.float64) / 1e9  # the C++ double expression
    with open(path, "wb") as f:
        write_rows(f, t_s, values, fmt=f"%.{precision}e " if precision > 0 else "%.6f ", compiled=compiled)
