"""``Trial``: signals sharing one clock and what they are; saving and loading a trial directory."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog.atomic import OutputBusy, clean_leftovers, leftovers, replace_dir, target_lock
from impactlog.errors import StoreError, UnknownSignalError, ValidationError
from impactlog.names import NS_PER_S, ROLE_MEASURED, ROLES
from impactlog.store.files import (
    FORMAT_VERSION,
    MANIFEST,
    _check_manifest,
    _file_name,
    _read_parquet,
    _write_parquet,
    signal_entry,
)
from impactlog.store.signal import TIME_COLUMN, ResampleMethod, Signal

if TYPE_CHECKING:  # pandas (~0.5 s to import) is loaded by the DataFrame methods only
    import pandas as pd


_MANIFEST_FIELDS = ("role", "robot", "sources", "start_ns", "notes", "meta")
"""The Trial's fields a manifest holds besides its signals (``Trial._manifest_meta`` writes them, ``load``
reads them back by these names)."""


@dataclass(eq=False)
class Trial:
    """Signals that share one clock, plus what they are.

    Args:
        signals: by name.
        role: ``designed``, ``measured`` or ``simulated``.
        robot: name of the robot model the joints belong to ("" if unknown).
        sources: the files the trial was read from.
        start_ns: absolute time of ``t_ns == 0`` [ns since the Unix epoch], None if unknown.
        notes: human-readable remarks (skipped rows, warnings of the parser...).
        meta: other JSON-serialisable metadata (alignment offsets, task parameters...).
    """

    signals: dict[str, Signal] = field(default_factory=dict)
    role: str = ROLE_MEASURED
    robot: str = ""
    sources: list[str] = field(default_factory=list)
    start_ns: int | None = None
    notes: list[str] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValidationError(f"unknown trial role '{self.role}'; expected one of: {', '.join(ROLES)}")
        if isinstance(self.signals, Mapping):
            sigs = dict(self.signals)
        else:
            sigs = {s.name: s for s in self.signals}
        for key, sig in sigs.items():
            if key != sig.name:
                raise ValidationError(f"signal stored under '{key}' is named '{sig.name}'")
        self.signals = sigs

    # --- access --------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> Signal:
        try:
            return self.signals[name]
        except KeyError:
            known = ", ".join(sorted(self.signals)) or "(none)"
            raise UnknownSignalError(f"unknown signal '{name}'; the trial has: {known}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    def __iter__(self) -> Iterator[Signal]:
        return iter(self.signals.values())

    def __len__(self) -> int:
        return len(self.signals)

    def get(self, name: str) -> Signal | None:
        """The signal ``name`` or None."""
        return self.signals.get(name)

    def add(self, signal: Signal, *, replace_existing: bool = False) -> None:
        """Add a signal; an existing name is an error unless ``replace_existing``."""
        if signal.name in self.signals and not replace_existing:
            raise ValidationError(f"the trial already has a signal '{signal.name}'")
        self.signals[signal.name] = signal

    def with_signals(self, signals: Iterable[Signal]) -> Trial:
        """A copy of the metadata holding ``signals`` instead."""
        return replace(
            self,
            signals={s.name: s for s in signals},
            sources=list(self.sources),
            notes=list(self.notes),
            meta=dict(self.meta),
        )

    @property
    def t_start_ns(self) -> int:
        """Earliest sample time over all signals (0 for an empty trial)."""
        starts = [int(s.t_ns[0]) for s in self if s.rows]
        return min(starts) if starts else 0

    @property
    def t_end_ns(self) -> int:
        """Latest sample time over all signals (0 for an empty trial)."""
        ends = [int(s.t_ns[-1]) for s in self if s.rows]
        return max(ends) if ends else 0

    @property
    def duration_s(self) -> float:
        """Time between the first and the last sample of any signal [s]."""
        return (self.t_end_ns - self.t_start_ns) / NS_PER_S

    # --- time operations -----------------------------------------------------------------------
    def window(self, t0_ns: int | None = None, t1_ns: int | None = None) -> Trial:
        """Every signal restricted to ``t0_ns <= t < t1_ns``."""
        return self.with_signals(s.window(t0_ns, t1_ns) for s in self)

    def shifted(self, offset_ns: int) -> Trial:
        """Every signal ``offset_ns`` later; the absolute start moves the other way so that
        absolute times are unchanged."""
        out = self.with_signals(s.shifted(offset_ns) for s in self)
        if out.start_ns is not None:
            out.start_ns = int(out.start_ns) - int(offset_ns)
        return out

    def resample(self, t_ns: np.ndarray, *, method: ResampleMethod, names_: Iterable[str] | None = None) -> Trial:
        """Signals (all, or ``names_``) resampled onto one clock ``t_ns`` (see ``Signal.resample``)."""
        chosen = list(self.signals) if names_ is None else list(names_)
        return self.with_signals(self[n].resample(t_ns, method=method) for n in chosen)

    def join(self, other: Trial, *, offset_ns: int = 0, prefix: str = "") -> Trial:
        """This trial plus ``other``'s signals shifted by ``offset_ns`` and renamed ``prefix + name``.

        The usual use is designed vs measured: ``measured.join(designed, offset_ns=off, prefix="design/")``.
        """
        out = self.with_signals(self)
        for sig in other:
            new = sig.shifted(offset_ns).renamed(prefix + sig.name)
            out.add(new)
        out.sources = list(self.sources) + [s for s in other.sources if s not in self.sources]
        out.meta = {
            **self.meta,
            "joined": [
                *self.meta.get("joined", []),
                {"prefix": prefix, "offset_ns": int(offset_ns), "role": other.role},
            ],
        }
        return out

    # --- pandas --------------------------------------------------------------------------------
    def to_dataframe(self, names_: Iterable[str] | None = None) -> pd.DataFrame:
        """A wide DataFrame: index ``t_ns`` (union of all clocks), columns (signal, column).

        Where a signal has no sample at a time the cell is NaN; use ``resample`` first for a
        common clock.
        """
        # pandas (~0.5 s): the DataFrame methods only (see the TYPE_CHECKING note)
        import pandas as pd

        chosen = list(self.signals) if names_ is None else list(names_)
        frames = {n: self[n].to_dataframe() for n in chosen}
        if not frames:
            return pd.DataFrame(index=pd.Index([], dtype=np.int64, name=TIME_COLUMN))
        df = pd.concat(frames, axis=1, sort=True)
        df.index.name = TIME_COLUMN
        return df

    @classmethod
    def from_dataframe(cls, df: pd.DataFrame, **meta: Any) -> Trial:
        """The inverse of ``to_dataframe``; rows where a signal is all NaN are taken as absent."""
        # pandas (~0.5 s): the DataFrame methods only (see the TYPE_CHECKING note)
        import pandas as pd

        if not isinstance(df.columns, pd.MultiIndex) or df.columns.nlevels != 2:
            raise ValidationError("expected a DataFrame with (signal, column) MultiIndex columns")
        sigs = []
        for name in dict.fromkeys(df.columns.get_level_values(0)):
            part = df[name]
            part = part[~part.isna().all(axis=1)]
            sigs.append(Signal.from_dataframe(str(name), part))
        return cls(signals={s.name: s for s in sigs}, **meta)

    # --- comparison ----------------------------------------------------------------------------
    def identical(self, other: Trial) -> bool:
        """True when both trials hold the same signals bit for bit and the same metadata."""
        return (
            list(self.signals) == list(other.signals)
            and all(self.signals[n].identical(other.signals[n]) for n in self.signals)
            and self._manifest_meta() == other._manifest_meta()
        )

    def _manifest_meta(self) -> dict[str, Any]:
        """The manifest's entries of this trial's own fields (``_MANIFEST_FIELDS``), as JSON takes them."""
        return {
            "role": self.role,
            "robot": self.robot,
            "sources": list(self.sources),
            "start_ns": None if self.start_ns is None else int(self.start_ns),
            "notes": list(self.notes),
            "meta": self.meta,
        }

    # --- disk ----------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the trial to directory ``path`` atomically.

        Everything is written into a temporary sibling directory that is renamed into place, so a
        crash or an error never leaves a half-written trial. An existing trial directory (or empty
        directory) at ``path`` is replaced; any other existing path is refused.
        """
        return save_trial_directory(path, self._write_signals)

    def _write_signals(self, tmp: Path) -> tuple[Trial, list[dict[str, Any]]]:
        """Write every signal into ``tmp``: (the trial whose metadata the manifest takes, its entries)."""
        entries = []
        used: set[str] = set()
        for sig in self:
            fname = _file_name(sig.name, used)
            _write_parquet(sig, tmp / fname)
            entries.append(signal_entry(sig, fname, sig.rows))
        return self, entries

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trial:
        """Read a trial saved by ``save``; a damaged file is named in the error."""
        root = Path(path)
        mpath = root / MANIFEST
        if not mpath.is_file():
            aside = [p for p in leftovers(root) if p.name.startswith(f".{root.name}.old-")]
            hint = (
                f"; an interrupted save left the previous trial at {aside[-1]} (saving again restores it)"
                if aside
                else ""
            )
            raise StoreError(f"not a saved trial (no {MANIFEST}){hint}: {root}")
        try:
            manifest = json.loads(mpath.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError, OSError) as exc:
            raise StoreError(f"damaged trial manifest ({exc}): {mpath}") from None
        _check_manifest(manifest, mpath)
        sigs: dict[str, Signal] = {}
        for e in manifest["signals"]:
            fpath = root / e["file"]
            t, v = _read_parquet(fpath, e["columns"])
            if t.shape[0] != e["rows"]:
                raise StoreError(f"damaged signal file: manifest says {e['rows']} rows, found {t.shape[0]}: {fpath}")
            try:
                sigs[e["name"]] = Signal(
                    e["name"],
                    t,
                    v,
                    tuple(e["columns"]),
                    unit=e["unit"],
                    frame=e["frame"],
                    kind=e["kind"],
                    attrs=e.get("attrs", {}),
                )
            except ValidationError as exc:
                raise StoreError(f"damaged signal file ({exc}): {fpath}") from exc
        try:
            return cls(signals=sigs, **{k: manifest[k] for k in _MANIFEST_FIELDS})
        except ValidationError as exc:
            raise StoreError(f"damaged trial manifest ({exc}): {mpath}") from None

    def __repr__(self) -> str:
        return (
            f"Trial(role={self.role!r}, robot={self.robot!r}, signals=[{', '.join(self.signals)}], "
            f"duration_s={self.duration_s:.3f})"
        )


def save_trial_directory(
    path: str | os.PathLike[str], write_signals: Callable[[Path], tuple[Trial, list[dict[str, Any]]]]
) -> Path:
    """Write a trial directory at ``path`` atomically (``Trial.save`` and the windowed save).

    ``write_signals(tmp)`` writes the signal files into a temporary sibling directory and returns the
    trial whose metadata the manifest takes and the signals' manifest entries; the manifest is written and
    the directory renamed into place in one step, so a crash or an error never leaves a half-written
    trial. An existing trial directory (or empty directory) at ``path`` is replaced; any other existing
    path is refused; concurrent writers are serialised by a lock file.
    """
    dest = Path(path)
    if dest.exists() and not (dest.is_dir() and ((dest / MANIFEST).exists() or not any(dest.iterdir()))):
        raise StoreError(f"refusing to overwrite '{dest}': it exists and is not a saved trial")
    dest.parent.mkdir(parents=True, exist_ok=True)
    try:
        with target_lock(dest):
            clean_leftovers(dest)  # an interrupted earlier save: its copies go (or the old one back)
            tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
            umask = os.umask(0)
            os.umask(umask)
            tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private (0700); a trial is an ordinary directory
            try:
                trial, entries = write_signals(tmp)
                manifest = {
                    "format": "impactlog-trial",
                    "version": FORMAT_VERSION,
                    **trial._manifest_meta(),
                    "signals": entries,
                }
                try:
                    text = json.dumps(manifest, indent=2, allow_nan=False)
                except (TypeError, ValueError) as exc:
                    raise StoreError(f"trial metadata is not JSON-serialisable: {exc}") from exc
                (tmp / MANIFEST).write_text(text + "\n", encoding="utf-8")
                replace_dir(tmp, dest)  # one step: the name holds the old trial or the new one
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
    except OutputBusy as exc:
        raise StoreError(f"{exc}; try again when it has finished") from None
    return dest
