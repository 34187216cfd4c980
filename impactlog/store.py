"""The unified time-series store: ``Signal`` (one stream) and ``Trial`` (signals sharing a clock).

A Signal holds a strictly increasing ``int64`` time in nanoseconds since the trial's time origin and
a 2-D ``float64`` array with named columns. What a parser read is what the store holds, bit for bit.
On disk a Trial is a directory with one Parquet file per signal and a human-readable ``trial.json``
manifest; pandas, DuckDB or Polars read it without impactlog.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from impactlog.atomic import OutputBusy, clean_leftovers, leftovers, replace_dir, target_lock
from impactlog.errors import StoreError, UnknownSignalError, ValidationError, check_not_lfs_pointer
from impactlog.names import KIND_OTHER, NS_PER_S, ROLE_MEASURED, ROLES, canonical_unit_kind

if TYPE_CHECKING:  # pandas (~0.5 s to import) is loaded by the DataFrame methods only
    import pandas as pd

MANIFEST = "trial.json"
FORMAT_VERSION = 1
TIME_COLUMN = "t_ns"
ResampleMethod = Literal["previous", "linear"]


@dataclass(frozen=True, eq=False)
class Signal:
    """One time series: ``t_ns`` (n,) int64 strictly increasing, ``values`` (n, m) float64.

    Args:
        name: canonical name (``q``, ``wrench/rhsensor``...) or the source's own.
        t_ns: sample times [ns] relative to the trial's time origin.
        values: samples, one row per time, one column per name in ``columns``.
        columns: column names (joint names, ``fx fy fz tx ty tz``...), unique.
        unit: SI unit of the values ("rad", "N, N m"...).
        frame: frame the values are expressed in ("world", a sensor or link name, "" if none).
        kind: what the values are (see ``impactlog.names.KIND_*``).
        attrs: small JSON-serialisable metadata (event codes, source port name...).
    """

    name: str
    t_ns: np.ndarray
    values: np.ndarray
    columns: tuple[str, ...]
    unit: str = ""
    frame: str = ""
    kind: str = KIND_OTHER
    attrs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_ns)
        if t.dtype.kind not in "iu":
            raise ValidationError(f"signal '{self.name}': time must be int64 nanoseconds, found dtype {t.dtype}")
        t = np.ascontiguousarray(t, dtype=np.int64)
        v = np.asarray(self.values)
        if v.dtype.kind not in "fiub":
            raise ValidationError(f"signal '{self.name}': values must be numeric, found dtype {v.dtype}")
        if v.ndim == 1:
            v = v.reshape(-1, 1)
        # Either memory order is fine (Parquet columns load fastest into Fortran order).
        v = np.asarray(v, dtype=np.float64) if v.flags.forc else np.ascontiguousarray(v, dtype=np.float64)
        cols = tuple(str(c) for c in self.columns)
        if t.ndim != 1:
            raise ValidationError(f"signal '{self.name}': time must be 1-D, found shape {t.shape}")
        if v.ndim != 2 or v.shape[0] != t.shape[0]:
            raise ValidationError(
                f"signal '{self.name}': expected values of shape ({t.shape[0]}, {len(cols)}) "
                f"(one row per time), found {v.shape}"
            )
        if v.shape[1] != len(cols):
            raise ValidationError(f"signal '{self.name}': {len(cols)} column names for {v.shape[1]} value columns")
        if len(set(cols)) != len(cols):
            dup = sorted({c for c in cols if cols.count(c) > 1})
            raise ValidationError(f"signal '{self.name}': duplicate column names: {', '.join(dup)}")
        if TIME_COLUMN in cols:
            raise ValidationError(f"signal '{self.name}': '{TIME_COLUMN}' is reserved for the time column")
        if t.shape[0] > 1:
            bad = np.flatnonzero(np.diff(t) <= 0)
            if bad.size:
                i = int(bad[0]) + 1
                what = "duplicate" if t[i] == t[i - 1] else "non-monotonic"
                raise ValidationError(
                    f"signal '{self.name}': {what} time at sample {i}: t={t[i]} ns is not after "
                    f"sample {i - 1} (t={t[i - 1]} ns); time must be strictly increasing"
                )
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "columns", cols)
        object.__setattr__(self, "attrs", dict(self.attrs))

    # --- construction --------------------------------------------------------------------------
    @classmethod
    def canonical(cls, name: str, t_ns: np.ndarray, values: np.ndarray, columns: Iterable[str], **kw: Any) -> Signal:
        """A signal whose unit and kind default to the canonical ones for ``name``."""
        unit, kind = canonical_unit_kind(name)
        kw.setdefault("unit", unit)
        kw.setdefault("kind", kind)
        return cls(name, t_ns, values, tuple(columns), **kw)

    # --- properties ----------------------------------------------------------------------------
    @property
    def rows(self) -> int:
        """Number of samples."""
        return int(self.t_ns.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        """Sample times [s] as float64."""
        return self.t_ns / NS_PER_S

    @property
    def rate_hz(self) -> float:
        """Median sample rate [Hz]; nan with fewer than two samples."""
        if self.rows < 2:
            return float("nan")
        return float(NS_PER_S / np.median(np.diff(self.t_ns)))

    def column(self, name: str) -> np.ndarray:
        """Values of one column (a view)."""
        try:
            return self.values[:, self.columns.index(name)]
        except ValueError:
            raise UnknownSignalError(
                f"signal '{self.name}' has no column '{name}'; it has: {', '.join(self.columns)}"
            ) from None

    def select(self, columns: Iterable[str]) -> Signal:
        """A signal with only ``columns``, in that order."""
        cols = tuple(columns)
        idx = [self.columns.index(c) if c in self.columns else -1 for c in cols]
        missing = [c for c, i in zip(cols, idx, strict=True) if i < 0]
        if missing:
            raise UnknownSignalError(
                f"signal '{self.name}' has no column(s) {', '.join(missing)}; it has: {', '.join(self.columns)}"
            )
        return replace(self, values=self.values[:, idx], columns=cols)

    def renamed(self, name: str) -> Signal:
        """The same data under another name."""
        return replace(self, name=name)

    # --- time operations -----------------------------------------------------------------------
    def window(self, t0_ns: int | None = None, t1_ns: int | None = None) -> Signal:
        """Samples with ``t0_ns <= t < t1_ns`` (either bound may be None)."""
        lo = 0 if t0_ns is None else int(np.searchsorted(self.t_ns, t0_ns, side="left"))
        hi = self.rows if t1_ns is None else int(np.searchsorted(self.t_ns, t1_ns, side="left"))
        return replace(self, t_ns=self.t_ns[lo:hi], values=self.values[lo:hi])

    def shifted(self, offset_ns: int) -> Signal:
        """The same samples ``offset_ns`` later."""
        return replace(self, t_ns=self.t_ns + np.int64(offset_ns))

    def resample(self, t_ns: np.ndarray, *, method: ResampleMethod) -> Signal:
        """Values on the clock ``t_ns``.

        Args:
            t_ns: strictly increasing target times [ns].
            method: ``"previous"`` holds the last sample at or before each time (a zero-order hold,
                right for commands and states); ``"linear"`` interpolates between the two neighbours.
                Times before the first sample (and, for linear, after the last) are NaN: no
                extrapolation.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        if method not in ("previous", "linear"):
            raise ValidationError(f"unknown resample method '{method}'; expected 'previous' or 'linear'")
        if t.shape[0] == self.rows and np.array_equal(t, self.t_ns):
            return replace(self, t_ns=t, values=self.values.copy())  # same clock: every sample as it is
        out = np.full((t.shape[0], self.values.shape[1]), np.nan)
        if self.rows == 0:
            return replace(self, t_ns=t, values=out)
        if method == "previous":
            idx = np.searchsorted(self.t_ns, t, side="right") - 1
            ok = idx >= 0
            out[ok] = self.values[idx[ok]]
        elif method == "linear":
            ok = (t >= self.t_ns[0]) & (t <= self.t_ns[-1])
            tq = t[ok]
            hi = np.clip(np.searchsorted(self.t_ns, tq, side="left"), 1, max(self.rows - 1, 1))
            if self.rows == 1:
                out[ok] = self.values[0]
            else:
                lo = hi - 1
                t_lo, t_hi = self.t_ns[lo], self.t_ns[hi]
                w = ((tq - t_lo) / (t_hi - t_lo))[:, None]
                out[ok] = self.values[lo] * (1.0 - w) + self.values[hi] * w
                exact = tq == t_hi  # keep samples bit-exact where the clocks meet
                out[np.flatnonzero(ok)[exact]] = self.values[hi[exact]]
        else:
            raise ValidationError(f"unknown resample method '{method}'; expected 'previous' or 'linear'")
        return replace(self, t_ns=t, values=out)

    # --- pandas --------------------------------------------------------------------------------
    def to_dataframe(self) -> pd.DataFrame:
        """A DataFrame indexed by ``t_ns`` with one column per signal column."""
        import pandas as pd

        return pd.DataFrame(self.values, index=pd.Index(self.t_ns, name=TIME_COLUMN), columns=list(self.columns))

    @classmethod
    def from_dataframe(cls, name: str, df: pd.DataFrame, **kw: Any) -> Signal:
        """A signal from a DataFrame indexed by int64 ns (or with a ``t_ns`` column)."""
        if TIME_COLUMN in df.columns:
            df = df.set_index(TIME_COLUMN)
        return cls.canonical(name, df.index.to_numpy(), df.to_numpy(dtype=np.float64), df.columns, **kw)

    # --- comparison ----------------------------------------------------------------------------
    def identical(self, other: Signal) -> bool:
        """True when both signals are the same bit for bit, metadata included (NaN == NaN)."""
        return (
            self.name == other.name
            and self.columns == other.columns
            and (self.unit, self.frame, self.kind) == (other.unit, other.frame, other.kind)
            and dict(self.attrs) == dict(other.attrs)
            and np.array_equal(self.t_ns, other.t_ns)
            and self.values.shape == other.values.shape
            and np.array_equal(self.values.view(np.uint64), other.values.view(np.uint64))
        )

    def __repr__(self) -> str:
        return (
            f"Signal({self.name!r}, rows={self.rows}, columns={len(self.columns)}, "
            f"unit={self.unit!r}, frame={self.frame!r}, kind={self.kind!r})"
        )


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
            return cls(
                signals=sigs,
                role=manifest["role"],
                robot=manifest["robot"],
                sources=manifest["sources"],
                start_ns=manifest["start_ns"],
                notes=manifest["notes"],
                meta=manifest["meta"],
            )
        except ValidationError as exc:
            raise StoreError(f"damaged trial manifest ({exc}): {mpath}") from None

    def __repr__(self) -> str:
        return (
            f"Trial(role={self.role!r}, robot={self.robot!r}, signals=[{', '.join(self.signals)}], "
            f"duration_s={self.duration_s:.3f})"
        )


def is_trial_dir(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a directory written by ``Trial.save``."""
    return (Path(path) / MANIFEST).is_file()


def _file_name(name: str, used: set[str]) -> str:
    stem = "".join(c if c.isalnum() or c in "-_." else "__" if c == "/" else "_" for c in name) or "signal"
    fname, k = f"{stem}.parquet", 1
    while fname.lower() in used:
        k += 1
        fname = f"{stem}.{k}.parquet"
    used.add(fname.lower())
    return fname


#: the manifest's schema: key -> (accepted types, what a message calls them); every key is required
_TOP: dict[str, tuple[tuple[type, ...], str]] = {
    "format": ((str,), "a string"),
    "version": ((int,), "an integer"),
    "role": ((str,), "a string"),
    "robot": ((str,), "a string"),
    "sources": ((list,), "a list of strings"),
    "start_ns": ((int, type(None)), "an integer or null"),
    "notes": ((list,), "a list of strings"),
    "meta": ((dict,), "an object"),
    "signals": ((list,), "a list of signal entries"),
}
_ENTRY: dict[str, tuple[tuple[type, ...], str]] = {
    "name": ((str,), "a string"),
    "file": ((str,), "a string"),
    "rows": ((int,), "an integer"),
    "columns": ((list,), "a list of strings"),
    "unit": ((str,), "a string"),
    "frame": ((str,), "a string"),
    "kind": ((str,), "a string"),
}


def _check_manifest(m: Any, mpath: Path) -> None:
    """The one schema of ``trial.json``: types, required keys, unique names and files, and every
    ``file`` a plain name inside the trial directory (no absolute path, no ``..``, no subfolder)."""

    def bad(where: str, what: str) -> StoreError:
        return StoreError(f"damaged trial manifest: {where} {what}: {mpath}")

    def kind(v: Any) -> str:
        return (
            "null"
            if v is None
            else {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(type(v), type(v).__name__)
        )

    def check(obj: dict, schema: dict, prefix: str) -> None:
        for key, (types, what) in schema.items():
            if key not in obj:
                raise bad(f"{prefix}'{key}'", "is missing")
            v = obj[key]
            if isinstance(v, bool) or not isinstance(v, types):
                raise bad(f"{prefix}'{key}'", f"must be {what}, found {kind(v)}")

    if not isinstance(m, dict):
        raise bad("the top level", f"must be an object, found {kind(m)}")
    if m.get("format") != "impactlog-trial" or m.get("version") != FORMAT_VERSION:
        raise StoreError(
            f"unsupported manifest: expected format 'impactlog-trial' version {FORMAT_VERSION}, "
            f"found {m.get('format')!r} version {m.get('version')!r}: {mpath}"
        )
    check(m, _TOP, "")
    for key in ("sources", "notes"):
        if not all(isinstance(x, str) for x in m[key]):
            raise bad(f"'{key}'", "must be a list of strings")
    names_seen: set[str] = set()
    files_seen: set[str] = set()
    for i, e in enumerate(m["signals"]):
        where = f"signals[{i}]"
        if not isinstance(e, dict):
            raise bad(where, f"must be an object, found {kind(e)}")
        check(e, _ENTRY, f"{where}.")
        if "attrs" in e and not isinstance(e["attrs"], dict):
            raise bad(f"{where}.'attrs'", f"must be an object, found {kind(e['attrs'])}")
        if not all(isinstance(c, str) for c in e["columns"]):
            raise bad(f"{where}.'columns'", "must be a list of strings")
        if e["rows"] < 0:
            raise bad(f"{where}.'rows'", f"must not be negative, found {e['rows']}")
        if e["name"] in names_seen:
            raise bad(f"{where}.'name'", f"'{e['name']}' is given twice")
        f = e["file"]
        if f in ("", ".", "..") or "/" in f or "\\" in f or "\0" in f or Path(f).is_absolute():
            raise bad(f"{where}.'file'", f"'{f}' is not a file name inside the trial directory")
        if f.lower() in files_seen:
            raise bad(f"{where}.'file'", f"'{f}' is given twice")
        names_seen.add(e["name"])
        files_seen.add(f.lower())


def _write_parquet(sig: Signal, path: Path) -> None:
    # Dictionary encoding would hash floats (merging NaN payloads and -0.0/0.0); plain keeps bits.
    # Page CRCs (pyarrow >= 15) so that a damaged page is found on load (``page_checksum_verification``).
    arrays = [pa.array(sig.t_ns, type=pa.int64())] + [pa.array(sig.values[:, j]) for j in range(sig.values.shape[1])]
    table = pa.Table.from_arrays(arrays, names=[TIME_COLUMN, *sig.columns])
    pq.write_table(
        table, path, use_dictionary=False, compression="snappy", write_statistics=False, write_page_checksum=True
    )


def _column_numpy(col: pa.ChunkedArray) -> np.ndarray:
    """A numeric column without nulls as numpy from its Arrow buffers (``to_numpy`` imports pandas)."""
    if col.null_count or not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)):
        return col.to_numpy()
    dt = np.dtype(col.type.to_pandas_dtype())
    parts = [np.frombuffer(c.buffers()[1], dt, len(c), c.offset * dt.itemsize) for c in col.chunks if len(c)]
    return parts[0] if len(parts) == 1 else np.concatenate([np.empty(0, dt), *parts])


def _read_parquet(path: Path, columns: list[str]) -> tuple[np.ndarray, np.ndarray]:
    check_not_lfs_pointer(path, error=StoreError)
    try:
        # ParquetFile, not read_table: the same table without importing pyarrow.dataset (~0.35 s)
        with pq.ParquetFile(path, page_checksum_verification=True) as pf:
            table = pf.read(use_threads=True)
    except (OSError, pa.ArrowException) as exc:
        raise StoreError(f"damaged or missing signal file ({exc}): {path}") from exc
    if table.column_names != [TIME_COLUMN, *columns]:
        raise StoreError(
            f"damaged signal file: expected columns {[TIME_COLUMN, *columns]}, found {table.column_names}: {path}"
        )
    for j, name in enumerate(columns):
        col = table.column(j + 1)
        if col.type != pa.float64() or col.null_count:
            raise StoreError(
                f"damaged signal file: column '{name}' is {col.type} with {col.null_count} "
                f"nulls, expected float64 without nulls: {path}"
            )
    t = _column_numpy(table.column(0))  # (n, m) Fortran-order values, from the Arrow buffers (no pandas)
    v = np.array([_column_numpy(table.column(j + 1)) for j in range(len(columns))]).reshape(len(columns), len(t)).T
    return t, v


def signal_entry(sig: Signal, fname: str, rows: int) -> dict[str, Any]:
    """The manifest entry of ``sig`` stored in ``fname`` with ``rows`` rows."""
    return {
        "name": sig.name,
        "file": fname,
        "rows": rows,
        "columns": list(sig.columns),
        "unit": sig.unit,
        "frame": sig.frame,
        "kind": sig.kind,
        "attrs": dict(sig.attrs),
    }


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
