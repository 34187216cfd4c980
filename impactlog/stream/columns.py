"""Arrow columns for ``rr.send_columns``, built straight from numpy blocks.

The archetypes' own ``columns`` validate and convert every block; these wrap the float arrays as the
arrow data Rerun stores (float64 scalars, float32 vectors) without a copy or a check per block.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr


@dataclass(frozen=True)
class _ArrowBatch:
    """An arrow array as a component batch (``rr.ComponentBatchLike``)."""

    array: pa.Array

    def as_arrow_array(self) -> pa.Array:
        return self.array


def scalar_column(v: np.ndarray) -> rr.ComponentColumn:
    """The ``Scalars:scalars`` column of a (rows, m) block, one m-value batch per row: the same arrow data
    as ``rr.Scalars.columns(scalars=v)``, wrapping the float64 rows without copying them."""
    flat = np.ascontiguousarray(v, dtype=np.float64).reshape(-1)
    offsets = np.arange(0, flat.size + 1, v.shape[1], dtype=np.int32)
    return rr.ComponentColumn(rr.Scalars.descriptor_scalars(), _ArrowBatch(pa.array(flat)), offsets=offsets)


def vec_column(descriptor: Any, v: np.ndarray, per_row: int = 1) -> rr.ComponentColumn:
    """A column of float32 d-vectors (``Translation3D``, ``Quaternion``, ``Vector3D``, ``Position3D``...)
    from a (rows * per_row, d) array, ``per_row`` instances a row: the arrow data the archetype's
    ``columns`` builds, without its per-block validation and conversion (float32, as Rerun stores them)."""
    flat = np.ascontiguousarray(v, dtype=np.float32)
    d = int(flat.shape[-1])
    values = pa.FixedSizeListArray.from_arrays(
        pa.array(flat.reshape(-1)), type=pa.list_(pa.field("item", pa.float32(), nullable=False), d)
    )
    offsets = np.arange(0, len(values) + 1, per_row, dtype=np.int32)
    return rr.ComponentColumn(descriptor, _ArrowBatch(values), offsets=offsets)


def transform_columns(tr: np.ndarray, qu: np.ndarray) -> list[rr.ComponentColumn]:
    """``Transform3D`` translation and xyzw quaternion columns, one transform a row."""
    return [
        vec_column(rr.Transform3D.descriptor_translation(), tr),
        vec_column(rr.Transform3D.descriptor_quaternion(), qu),
    ]


@dataclass(frozen=True)
class TimeSlice:
    """A block of an already converted time column (``rr.TimeColumnLike``: no per-block conversion)."""

    name: str
    times: pa.Array

    def timeline_name(self) -> str:
        return self.name

    def as_arrow_array(self) -> pa.Array:
        return self.times
