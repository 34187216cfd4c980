"""The unified time-series store: ``Signal`` (one stream) and ``Trial`` (signals sharing a clock).

A Signal holds a strictly increasing ``int64`` time in nanoseconds since the trial's time origin and
a 2-D ``float64`` array with named columns. What a parser read is what the store holds, bit for bit.
On disk a Trial is a directory with one Parquet file per signal and a human-readable ``trial.json``
manifest; pandas, DuckDB or Polars read it without impactlog.

Modules: ``signal`` (``Signal``), ``trial`` (``Trial``, saving a trial directory), ``files`` (the
manifest's schema, the Parquet files). Every public name is importable from ``impactlog.store``.
"""

from __future__ import annotations

from impactlog.store.files import FORMAT_VERSION, MANIFEST, _file_name, arrow_column, is_trial_dir, signal_entry
from impactlog.store.signal import TIME_COLUMN, ResampleMethod, Signal
from impactlog.store.trial import Trial, save_trial_directory

# the classes' public home (repr, pickles, docs): where they are imported from
Signal.__module__ = __name__
Trial.__module__ = __name__

__all__ = [
    "FORMAT_VERSION",
    "MANIFEST",
    "TIME_COLUMN",
    "ResampleMethod",
    "Signal",
    "Trial",
    "_file_name",
    "arrow_column",
    "is_trial_dir",
    "save_trial_directory",
    "signal_entry",
]
