"""One base error for impactlog and one subclass per kind of failure.

Messages say what was expected, what was found and where (file:line, signal, joint, time), and list
the valid choices. The CLI prints them as one line and exits 1; ``--debug`` shows the traceback.
"""

from __future__ import annotations


class ImpactlogError(Exception):
    """Base class of every error impactlog raises on purpose."""


class StoreError(ImpactlogError):
    """A saved trial cannot be written or read (missing file, damaged Parquet, bad manifest)."""


class ValidationError(ImpactlogError):
    """A Signal or Trial breaks the store contract (time order, shapes, column names)."""


class UnknownSignalError(ValidationError, KeyError):
    """A signal name that the trial does not hold."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ParseError(ImpactlogError):
    """An input file is malformed: names the file, the line or record, expected and found."""


class FormatError(ImpactlogError):
    """No parser or writer for the requested input or output."""


class ModelError(ImpactlogError):
    """A robot model cannot be loaded or does not have a joint, frame or sensor asked for."""


class DesignError(ImpactlogError):
    """A task file is invalid or the designed motion is infeasible (IK, profile, limits)."""


class SimulationError(ImpactlogError):
    """The dynamics simulation failed (the robot fell, the model cannot be built)."""


class AnalysisError(ImpactlogError):
    """Impact analysis cannot be done on the given trial (missing signals, no robot)."""


class ViewerError(ImpactlogError):
    """The Rerun streamer or a blueprint cannot be built."""


class ClusterError(ImpactlogError):
    """A distributed engine (Dask scheduler) cannot be reached or a task on it failed to run."""


class CatalogError(ImpactlogError):
    """A catalog cannot be built, read or queried (bad SQL, unknown column, damaged dataset)."""


class OptimizeError(ImpactlogError):
    """An optimisation cannot run or found nothing feasible (bad [optimize] table, resume mismatch)."""


#: the first line of a Git LFS pointer file (what a clone without ``git lfs pull`` holds)
LFS_POINTER = b"version https://git-lfs.github.com/spec/v1"


def check_not_lfs_pointer(path: object, head: bytes | None = None, error: type[ImpactlogError] = ParseError) -> None:
    """Raise ``error`` when ``path`` (or its first bytes ``head``) is a Git LFS pointer file: the large
    file was never pulled. Every reader calls this on every file it opens."""
    if head is None:
        try:
            with open(str(path), "rb") as f:
                head = f.read(len(LFS_POINTER))
        except OSError:
            return  # the reader says what is wrong with it
    if head.startswith(LFS_POINTER):
        raise error(f"a Git LFS pointer, not the file: run git lfs pull: {path}")
