"""``Signal``: one time series (int64 nanoseconds, float64 columns with names, unit, frame, kind)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from impactlog.errors import UnknownSignalError, ValidationError
from impactlog.names import KIND_OTHER, NS_PER_S, canonical_unit_kind

if TYPE_CHECKING:  # pandas (~0.5 s to import) is loaded by the DataFrame methods only
    import pandas as pd


TIME_COLUMN = "t_ns"
"""The time column of a signal file and a DataFrame (a reserved column name)."""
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
        # pandas (~0.5 s): the DataFrame methods only (see the TYPE_CHECKING note)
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
