"""Finding the logs under a directory tree: one :class:`Source` per trial, whatever its format.

A source is what ``impactlog.parsers.read`` takes (a file, a DataLogger or pattern basename, a
trial directory) with the files it is made of. The walk is by name only, cheap on a big archive:

- a directory with ``trial.json`` is a saved trial (not descended into);
- ``.mcap`` ROS 2 bags, ``.seq`` Choreonoid motions, ``.csv``/``.tsv`` tables, ``.bin`` mc_rtc logs;
- ``<base>.pos/.zmp/.waist/...``: one SequencePlayer pattern set per basename;
- ``<base>-astate.log`` + ``-rstate.log`` (and a ``.log`` starting with ``%``): legacy HRP-2 logs;
  any other ``.log``: a Choreonoid world log;
- ``<base>.<port>`` (a DataLogger port name, see ``parsers.datalogger.is_port_file``): one DataLogger
  set per basename;
- a catalog directory (``catalog.json``) is skipped;
- everything else (READMEs, images, hidden files, notes) is not a log and is skipped.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from impactlog.errors import CatalogError
from impactlog.parsers import datalogger, seqplay
from impactlog.parsers.hrp2_legacy import SUFFIX as LEGACY_SUFFIX
from impactlog.store import MANIFEST

#: extensions of files that hold one trial each, and the parser format that reads them
SINGLE_FILE_FORMATS = {"mcap": "ros2-mcap", "seq": "choreonoid-seq", "csv": "table", "tsv": "table", "bin": "mc-rtc"}
#: the manifest that marks a catalog directory (never walked into: its stored trials are not new sources)
CATALOG_MANIFEST = "catalog.json"
#: files that are never logs (docs, images, configs, recordings, our own outputs)
NOT_LOGS = frozenset(
    {"md", "txt", "rst", "json", "toml", "yaml", "yml", "py", "png", "jpg", "svg", "rrd", "rbl", "pdf"}
)


@dataclass(frozen=True)
class Source:
    """One trial to read.

    Args:
        path: what ``parsers.read`` takes (a file, a set's basename, a trial directory).
        format: the parser format name (``datalogger``, ``ros2-mcap``, ``trial``...).
        files: the files it is made of, sorted (their size, time and hash decide whether it changed).
    """

    path: str
    format: str
    files: tuple[str, ...]


def _trial_files(d: Path) -> tuple[str, ...]:
    return tuple(sorted(str(f) for f in d.iterdir() if f.is_file() and not f.name.startswith(".")))


def _log_format(f: Path) -> str:
    with open(f, "rb") as fh:
        return "hrp2-legacy" if fh.read(4096).lstrip().startswith(b"%") else "choreonoid-worldlog"


def _scan_dir(d: Path, names: Sequence[str]) -> list[Source]:
    """The sources made of the files ``names`` of directory ``d``."""
    out: list[Source] = []
    sets: dict[tuple[str, str], list[str]] = {}  # (format, basename path) -> files
    for name in sorted(names):
        if name.startswith("."):
            continue
        f = d / name
        ext = name.rsplit(".", 1)[1].lower() if "." in name else ""
        if name.endswith(tuple(LEGACY_SUFFIX.values())):
            base = next(name[: -len(s)] for s in LEGACY_SUFFIX.values() if name.endswith(s))
            sets.setdefault(("hrp2-legacy", str(d / base)), []).append(str(f))
        elif ext in SINGLE_FILE_FORMATS:
            out.append(Source(str(f), SINGLE_FILE_FORMATS[ext], (str(f),)))
        elif ext == "log":
            out.append(Source(str(f), _log_format(f), (str(f),)))
        elif ext in seqplay.EXTENSIONS:
            sets.setdefault(("hrpsys-seq", str(f.with_suffix(""))), []).append(str(f))
        elif ext and ext not in NOT_LOGS and datalogger.is_port_file(name.rsplit(".", 1)[1]):
            sets.setdefault(("datalogger", str(d / name.rsplit(".", 1)[0])), []).append(str(f))
    out += [Source(base, fmt, tuple(sorted(files))) for (fmt, base), files in sets.items()]
    return out


def discover(roots: Iterable[str | os.PathLike[str]]) -> list[Source]:
    """Every source under the directories (or files) ``roots``, sorted by path; one path once.

    Raises:
        CatalogError: a root that does not exist.
    """
    found: dict[str, Source] = {}
    for root in roots:
        r = Path(root)
        if not r.exists():
            raise CatalogError(f"no such directory to catalog: {r}")
        if r.is_file():
            srcs = _scan_dir(r.parent, [r.name])
            if not srcs:
                raise CatalogError(f"not a log impactlog reads (by its name): {r}")
            found.update((s.path, s) for s in srcs)
            continue
        if (r / MANIFEST).is_file():
            found[str(r)] = Source(str(r), "trial", _trial_files(r))
            continue
        for dirpath, dirnames, filenames in os.walk(r):
            d = Path(dirpath)
            keep = []
            for sub in sorted(dirnames):
                if sub.startswith(".") or (d / sub / CATALOG_MANIFEST).is_file():
                    continue
                if (d / sub / MANIFEST).is_file():
                    found[str(d / sub)] = Source(str(d / sub), "trial", _trial_files(d / sub))
                else:
                    keep.append(sub)
            dirnames[:] = keep
            found.update((s.path, s) for s in _scan_dir(d, filenames))
    return [found[k] for k in sorted(found)]
