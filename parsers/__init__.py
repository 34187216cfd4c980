"""Parsers: every log and motion format into the store, and back out (installed as impactlog.parsers).

One registry (``FORMATS``) and three entry points::

    from impactlog import parsers
    trial = parsers.read("run42")                   # a DataLogger basename (or any of its files)
    trial = parsers.read("walk.pos")                # a SequencePlayer pattern set
    trial = parsers.read("bag.mcap", mapping="topics.toml")
    parsers.write(trial, "out.mcap")                # -> [Path("out.mcap")]
    parsers.write(trial, "walk", format="hrpsys-seq")
    parsers.formats()                               # what reads and writes what

Adding a parser: (1) a module ``parsers/<format>.py`` with ``read_<x>(path, *, naming, lenient, ...)``
and/or ``write_<x>(trial, out, ...)``; (2) one ``Format`` entry below (name, extensions, functions,
the pip line of any optional dependency); (3) detection in ``detect`` if the extension alone is not
enough; (4) tests ``tests/test_parsers_<format>.py`` with a hypothesis write -> read identity.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from impactlog.parsers._common import JointNaming, MappingSource, ParserWarning, resolve_robot

from impactlog.errors import FormatError, ParseError, check_not_lfs_pointer
from impactlog.store import Trial, is_trial_dir

__all__ = [
    "FORMATS",
    "Format",
    "ParserWarning",
    "check_clock",
    "check_not_lfs_pointer",
    "detect",
    "formats",
    "read",
    "resolve_robot",
    "write",
]


@dataclass(frozen=True)
class Format:
    """One file format the parsers know.

    Args:
        name: the name used by ``format=`` and ``--to``.
        description: one line for ``formats()`` and the CLI help.
        extensions: file extensions (without the dot) that select it.
        module: module in ``impactlog.parsers`` that implements it.
        reader: name of the read function in ``module`` (None: not readable).
        writer: name of the write function in ``module`` (None: not writable).
        requires: pip line of optional dependencies ("" if none).
    """

    name: str
    description: str
    extensions: tuple[str, ...]
    module: str
    reader: str | None
    writer: str | None
    requires: str = ""

    def load(self, attr: str) -> Any:
        """The function ``attr`` of the implementing module (soft import with the pip line on failure)."""
        try:
            mod = importlib.import_module(f"impactlog.parsers.{self.module}")
        except ImportError as exc:
            hint = f"; install it with: pip install {self.requires}" if self.requires else ""
            raise FormatError(f"the {self.name} parser needs a missing package ({exc.name}){hint}") from exc
        return getattr(mod, attr)


FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format(
            "datalogger",
            "hrpsys DataLogger log set <basename>.<port> (read, write)",
            (),
            "datalogger",
            "read_datalogger",
            "write_datalogger",
        ),
        Format(
            "hrpsys-seq",
            "hrpsys SequencePlayer pattern .pos .zmp .waist .hip .gsens .torque .wrenches .optionaldata (read, write)",
            ("pos", "zmp", "waist", "hip", "gsens", "torque", "wrenches", "optionaldata"),
            "seqplay",
            "read_pattern",
            "write_pattern",
        ),
        Format(
            "choreonoid-seq",
            "Choreonoid BodyMotion .seq, versions 1-4 (read), version 4 (write)",
            ("seq",),
            "choreonoid",
            "read_body_motion",
            "write_body_motion",
        ),
        Format(
            "choreonoid-pseq",
            "Choreonoid PoseSeq .pseq key poses, interpolated as Choreonoid does (read)",
            ("pseq",),
            "choreonoid_pseq",
            "read_pose_seq",
            None,
        ),
        Format(
            "ros2-mcap",
            "ROS 2 MCAP (cdr JointState, WrenchStamped, Imu, TFMessage, PointStamped; Foxglove JSON) (read, write)",
            ("mcap",),
            "ros2_mcap",
            "read_mcap",
            "write_mcap",
            requires="'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<0.7'",
        ),
        Format(
            "table",
            "CSV / TSV table with a time column and a column mapping (read, write)",
            ("csv", "tsv"),
            "table",
            "read_table",
            "write_table",
        ),
        Format(
            "hrp2-legacy",
            "legacy HRP-2 log <name>-astate.log + <name>-rstate.log, Choreonoid %-label .log (read, write)",
            (),
            "hrp2_legacy",
            "read_hrp2_legacy",
            "write_hrp2_legacy",
        ),
        Format(
            "mc-rtc",
            "mc_rtc binary log .bin, versions 0 and 1 (read)",
            ("bin",),
            "mc_rtc",
            "read_mc_rtc",
            None,
            requires="'msgpack>=1.0,<2'",
        ),
        Format(
            "choreonoid-worldlog",
            "Choreonoid WorldLogFile .log (binary simulation log) (read)",
            (),
            "choreonoid_worldlog",
            "read_worldlog",
            None,
        ),
        Format("trial", "impactlog trial directory (Parquet + trial.json) (read, write)", (), "", None, None),
    )
}


def formats() -> list[dict[str, Any]]:
    """Every format: name, description, extensions, whether it reads and writes."""
    return [
        {
            "name": f.name,
            "description": f.description,
            "extensions": list(f.extensions),
            "read": f.reader is not None or f.name == "trial",
            "write": f.writer is not None or f.name == "trial",
        }
        for f in FORMATS.values()
    ]


def _by_name(name: str) -> Format:
    try:
        return FORMATS[name]
    except KeyError:
        raise FormatError(f"unknown format '{name}'; known formats: {', '.join(FORMATS)}") from None


def check_clock(clock: str | None, fmt: str, path: str | os.PathLike[str]) -> None:
    """A ``--clock`` choice other than auto applies to MCAP files only (``FormatError`` for format ``fmt``)."""
    if clock not in (None, "auto") and fmt != "ros2-mcap":
        raise FormatError(
            f"--clock {clock} applies to MCAP files (header stamps or log time); {path} is {fmt}, "
            "which has one time per row"
        )


def detect(path: str | os.PathLike[str]) -> Format:
    """The format of an input path (a file, a trial directory or a DataLogger / pattern basename).

    Raises:
        ParseError: a path that exists as nothing and matches no file set (says what was looked for).
    """
    p = Path(path)
    if p.is_dir():
        if is_trial_dir(p):
            return FORMATS["trial"]
        raise FormatError(f"a directory that is not a saved trial (no trial.json): {p}")
    ext = p.suffix.lstrip(".").lower()
    for f in FORMATS.values():
        if ext and ext in f.extensions:
            return f
    from impactlog.parsers._legacy_layout import looks_like_legacy  # not hrp2_legacy: its reader imports pyarrow.csv

    if looks_like_legacy(p):
        return FORMATS["hrp2-legacy"]
    if ext == "log" and p.is_file():
        return FORMATS["choreonoid-worldlog"]
    if p.is_file():
        check_not_lfs_pointer(p)
        first = _first_line(p)
        if first is None or _is_number(first.split()[0]):  # <basename>.<port>: lines of numbers
            return FORMATS["datalogger"]
        raise FormatError(
            f"unknown format: {p} ('{p.suffix or p.name}' is no known extension, and the file is not a "
            f"DataLogger port <basename>.<port> of numbers: its first line is '{first[:40]}'); "
            f"known formats: {known_formats()}"
        )
    # one format's module on demand (datalogger ~0.9 s)
    from impactlog.parsers import datalogger, seqplay

    pattern = [p.with_name(f"{p.name}.{e}") for e in seqplay.EXTENSIONS]
    if any(f.is_file() for f in pattern):
        return FORMATS["hrpsys-seq"]
    if datalogger.looks_like_set(p):
        return FORMATS["datalogger"]
    raise ParseError(
        f"nothing to read at '{p}': no such file, trial directory, DataLogger set '{p.name}.<port>' "
        f"or pattern set '{p.name}.pos/.zmp/.waist/...' (looked in {p.parent.resolve()})"
    )


def known_formats() -> str:
    """The readable formats, with their extensions, for messages: ``hrpsys-seq (.pos .zmp ...), ...``."""
    parts = []
    for f in FORMATS.values():
        if f.reader is None and f.name != "trial":
            continue
        how = " ".join(f".{e}" for e in f.extensions) or {
            "datalogger": "<basename>.<port> such as run42.sh_qOut",
            "hrp2-legacy": "<name>-astate.log, %-label .log",
            "choreonoid-worldlog": ".log",
            "trial": "a directory with trial.json",
        }.get(f.name, "")
        parts.append(f"{f.name} ({how})")
    return ", ".join(parts)


def _first_line(p: Path) -> str | None:
    """The first non-blank line of a text file's first 4 kB (None: blank)."""
    with open(p, "rb") as f:
        head = f.read(4096)
    for line in head.splitlines():
        if line.strip():
            return line.decode("utf-8", "replace").strip()
    return None


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def read(
    path_or_paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    robot: Any = None,
    lenient: bool = False,
    format: str | None = None,
    mapping: MappingSource = None,
    clock: str | None = None,
    ports: Callable[[str], bool] | None = None,
) -> Trial:
    """Read any supported input into a Trial.

    Args:
        path_or_paths: a file, a basename of a file set (``run42`` for ``run42.*``), a trial directory, or
            several files of one set.
        robot: names the joint columns: None (the shipped humanoid), a model name or path, a RobotModel,
            or a plain list of joint names. A joint count that does not match gives a warning and
            columns ``j0, j1, ...``.
        lenient: skip damaged rows / records (counted in ``trial.meta["skipped_rows"]`` and the notes)
            instead of failing.
        format: force a format by name (see ``formats()``); default: detected.
        mapping: topic / column mapping (a dict or a TOML file) for MCAP and tables.
        clock: MCAP only: ``"auto"`` (default), ``"header"`` or ``"log"``, the clock of every channel
            (see ``parsers._mcap_clock``). The other formats have one time per row.
        ports: DataLogger sets only: read only the ports whose leaf name it accepts
            (``datalogger.read_datalogger``); a FormatError for any other format.

    Returns:
        The Trial, with ``sources`` and ``notes`` filled.

    Raises:
        ParseError: malformed input (names file and line / record); FormatError: unknown format.
    """
    if isinstance(path_or_paths, str | os.PathLike):
        paths = [path_or_paths]
    else:
        paths = list(path_or_paths)
        if not paths:
            raise ParseError("no input path given")
    fmt = _by_name(format) if format else detect(paths[0])
    if ports is not None and fmt.name != "datalogger":
        raise FormatError(f"a choice of ports applies to DataLogger sets; {paths[0]} is {fmt.name}")
    if fmt.name == "trial":
        if len(paths) != 1:
            raise FormatError(f"give one trial directory at a time, found {len(paths)} paths")
        return Trial.load(paths[0])
    if fmt.reader is None:
        raise FormatError(f"the {fmt.name} format cannot be read")
    for p in paths:  # a file named by its extension must exist (file sets are looked up by their readers)
        if Path(p).suffix.lstrip(".").lower() in fmt.extensions and not Path(p).exists():
            raise ParseError(f"no such file (to read as {fmt.name}): {p}")
        if Path(p).is_file():
            check_not_lfs_pointer(p)
    check_clock(clock, fmt.name, paths[0])
    fn = fmt.load(fmt.reader)
    naming: JointNaming = resolve_robot(robot)
    target: Any = paths[0] if len(paths) == 1 else paths
    kwargs: dict[str, Any] = {"naming": naming, "lenient": lenient}
    if mapping is not None:
        kwargs["mapping"] = mapping
    elif fmt.name in ("ros2-mcap", "table"):
        kwargs["mapping"] = None
    if clock is not None and fmt.name == "ros2-mcap":
        kwargs["clock"] = clock
    if ports is not None:
        kwargs["ports"] = ports
    trial = fn(target, **kwargs)
    if not trial.signals:
        where = ", ".join(str(p) for p in paths)
        raise ParseError(f"nothing read from {where} (no signal in it{_unread_hint(trial)})")
    return trial


def _unread_hint(trial: Trial) -> str:
    unknown = trial.meta.get("unknown_topics")
    if unknown:
        return f"; topics of unknown types: {', '.join(f'{k} [{v}]' for k, v in unknown.items())}"
    return ""


def write(trial: Trial, out: str | os.PathLike[str], *, format: str | None = None, **options: Any) -> list[Path]:
    """Write ``trial`` to ``out``.

    Args:
        trial: what to write.
        out: ``.mcap``, ``.seq``, ``.csv``/``.tsv`` file; a basename with ``format="hrpsys-seq"`` or
            ``"datalogger"``; otherwise a trial directory.
        format: force the format (see ``formats()``).
        options: passed to the writer (``robot_prefix=`` for DataLogger...).

    Returns:
        The paths written.
    """
    p = Path(out)
    if format:
        fmt = _by_name(format)
    else:
        ext = p.suffix.lstrip(".").lower()
        fmt = next(
            (f for f in FORMATS.values() if ext and ext in f.extensions and f.name != "hrpsys-seq"), FORMATS["trial"]
        )
        if ext == "rrd":
            raise FormatError(
                "'.rrd' is a Rerun recording: use `impactlog convert ... -o out.rrd` or impactlog.stream.convert_to_rrd"
            )
    if fmt.name == "trial":
        return [trial.save(p)]
    if fmt.writer is None:
        raise FormatError(
            f"the {fmt.name} format cannot be written; writable formats: "
            f"{', '.join(f.name for f in FORMATS.values() if f.writer or f.name == 'trial')}"
        )
    writer = fmt.load(fmt.writer)
    created = _make_parents(p)
    try:
        return list(writer(trial, p, **options))
    except BaseException:
        for d in reversed(created):  # a failed write leaves nothing behind, not even the directories
            try:
                d.rmdir()
            except OSError:
                break
        raise


def _make_parents(out: Path) -> list[Path]:
    """Create the missing directories above the output ``out`` (a file or a basename); the ones created.

    As ``Trial.save`` and ``impactlog design -o`` do: ``write(trial, "runs/42/run", format="datalogger")``
    makes ``runs/42/``.
    """
    missing = [d for d in (out.parent, *out.parent.parents) if not d.exists()][::-1]
    for d in missing:
        try:
            d.mkdir()
        except FileExistsError as exc:  # a file (or a dangling link) has the directory's name
            raise FormatError(f"cannot create the directory for {out.name}: {d} exists and is not a directory") from exc
        except NotADirectoryError as exc:
            raise FormatError(f"cannot create the directory for {out.name}: a file is in the way: {d}") from exc
        except OSError as exc:
            raise FormatError(f"cannot create the directory for {out.name} ({exc.strerror}): {d}") from exc
    bad = out.parent
    if not bad.is_dir():
        raise FormatError(f"cannot write {out.name}: {bad} is not a directory")
    return missing
