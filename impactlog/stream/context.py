"""The streaming context: one recording, one robot, and sending columns in blocks of rows.

Every stage sends through ``StreamContext.send``: blocks of at least ``CHUNK_ROWS`` rows (the viewer
loads chunks on demand), up to ``CHUNK_BYTES`` for narrow series; the time columns of a clock are
built once and sliced per block (many entities share a clock).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import rerun as rr

from impactlog import entities as E
from impactlog.stream.columns import TimeSlice, scalar_column
from impactlog.stream.scene_rate import SceneClock, scene_samples

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


SCENE_CLOCK = "/scene"
"""``StreamContext.clocks`` key of the measured 3-D scene's samples (the floor's trails pick rows on it)."""
CHUNK_ROWS = 10_000
"""Rows per ``send_columns`` block at least: the viewer loads chunks on demand, so moderate chunks open fast."""
CHUNK_BYTES = 2 << 20
"""Narrow series go in blocks of up to this many bytes (up to ``MAX_CHUNK_ROWS`` rows): Rerun's
``send_columns`` costs ~0.06 ms a call besides ~20 ns a row, while blocks of many MB make its writer
fault in fresh buffers (a 144 MB block: 7x slower than 5 MB ones)."""
MAX_CHUNK_ROWS = 200_000


@dataclass
class StreamContext:
    """What every stage of one ``stream_trials`` call shares: the recording, the robot, the trial's
    absolute start (the ``log_time`` timeline), the block size, and what was written and noted."""

    rec: rr.RecordingStream
    robot: RobotModel
    start_ns: int | None
    chunk_rows: int
    entities: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    bar: Any = None
    window: tuple[int, int] | None = None
    """A windowed conversion's window ``[lo, hi)`` [ns]: only rows in it are sent (the trial holds a margin
    around it, so that what is derived near its edges is what the whole log gives); None: every row."""
    clocks: dict[str, SceneClock] = field(default_factory=dict)
    """Per signal name, its whole clock (``scene_rate.SceneClock``), for a window's scene samples."""
    extents: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per plotted entity (``scalars``), the (min, max) of the finite values sent: the layouts' y ranges
    (``blueprints._common.y_axis``), known once the data are sent."""
    contacts: dict[str, Any] = field(default_factory=dict)
    """Per robot copy (its label), the contact state a window hands the next (``impactlog.contacts``'s
    ``TrialBase.carry``): a base estimated from contacts continues across the windows' edges."""
    # time columns of the last few whole time arrays sent (by id; the array is kept so the id stays its own)
    _times: dict[int, tuple[np.ndarray, list[tuple[str, pa.Array]]]] = field(default_factory=dict)

    def step(self, done: str) -> None:
        """Advance the progress bar (long trials) past the stage ``done``."""
        if self.bar is not None:
            self.bar.set_postfix_str(done, refresh=False)
            self.bar.update()

    def scene_samples(self, signal: str, t_ns: np.ndarray, max_rate_hz: float | None) -> slice | np.ndarray:
        """``scene_rate.scene_samples`` of the signal named ``signal`` (on its whole clock in a window)."""
        return scene_samples(t_ns, max_rate_hz, clock=self.clocks.get(signal))

    def rows(self, t_ns: np.ndarray) -> slice:
        """The rows of the sorted times ``t_ns`` that this context sends (the window's, else all)."""
        if self.window is None:
            return slice(None)
        a, b = np.searchsorted(t_ns, self.window, side="left")
        return slice(int(a), int(b))

    def send(self, path: str, t_ns: np.ndarray, build: Callable[..., Iterable[Any]], **arrays: Any) -> None:
        """``send_columns`` in blocks: ``build(**block)`` makes the columns of one block of rows (in a window,
        of the rows inside it)."""
        lo, n = 0, int(t_ns.shape[0])
        if self.window is not None:
            r = self.rows(t_ns)
            lo, n = int(r.start), int(r.stop)
        if n <= lo:
            return
        cached = self._times.get(id(t_ns))
        if cached is None or cached[0] is not t_ns:
            # the time columns of the whole array once (many entities share a clock), sliced per block
            cached = (t_ns, [(c.timeline_name(), c.as_arrow_array()) for c in self.index(t_ns)])
            while len(self._times) >= 4:  # consecutive sends share clocks; keep the memory bounded
                del self._times[next(iter(self._times))]
            self._times[id(t_ns)] = cached
        row_bytes = sum(v.nbytes // max(1, v.shape[0]) for v in arrays.values() if isinstance(v, np.ndarray))
        step = max(self.chunk_rows, min(MAX_CHUNK_ROWS, CHUNK_BYTES // max(1, row_bytes)))
        for a in range(lo, n, step):
            b = min(n, a + step)
            block = {k: (v[a:b] if isinstance(v, np.ndarray | list) else v) for k, v in arrays.items()}
            index = [TimeSlice(nm, col.slice(a, b - a)) for nm, col in cached[1]]
            self.rec.send_columns(path, indexes=index, columns=build(**block))
        self.entities[path] = self.entities.get(path, 0) + n - lo

    def index(self, t_ns: np.ndarray) -> list[rr.TimeColumn]:
        """The ``time`` (and ``log_time``) columns of samples at ``t_ns``."""
        cols = [rr.TimeColumn(E.TIMELINE, duration=np.asarray(t_ns, dtype=np.int64).astype("timedelta64[ns]"))]
        if self.start_ns is not None:
            ts = (np.int64(self.start_ns) + np.asarray(t_ns, dtype=np.int64)).astype("datetime64[ns]")
            cols.append(rr.TimeColumn(E.LOG_TIME, timestamp=ts))
        return cols

    def scalars(
        self,
        path: str,
        t_ns: np.ndarray,
        values: np.ndarray,
        series: Sequence[str],
        colors: Sequence[Sequence[int]] | None = None,
    ) -> None:
        """A (n, m) array as m named series of one entity. Where the viewer draws several samples per
        pixel it keeps their min and max (``MinMax``; its default averages them: the sample's -7.5 N m wrist torque
        spike showed as -3 N m in a whole-trial plot)."""
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1:
            v = v[:, None]
        self.rec.log(path, rr.SeriesLines(names=list(series), colors=colors, aggregation_policy="MinMax"), static=True)
        self.send(path, t_ns, lambda v: [scalar_column(v)], v=v)
        self.note_extent(path, v[self.rows(t_ns)])

    def note_extent(self, path: str, values: np.ndarray) -> None:
        """Widen ``extents[path]`` to hold the finite ``values`` (nothing when there is none)."""
        if not values.size:
            return
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN block
            lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
        if not (np.isfinite(lo) and np.isfinite(hi)):  # +-inf among the values (or all NaN): the finite ones
            finite = values[np.isfinite(values)]
            if not finite.size:
                return
            lo, hi = float(finite.min()), float(finite.max())
        if path in self.extents:
            lo, hi = min(lo, self.extents[path][0]), max(hi, self.extents[path][1])
        self.extents[path] = (lo, hi)
