"""Outputs that replace the previous output as a whole (layer 0: imports nothing of ours).

* ``target_lock``: one writer per target at a time, through a lock file ``.<name>.lock`` beside it
  (``flock``; a second writer waits up to ``LOCK_WAIT_S`` and is then refused with a clear message).
  The lock file is removed when the write ends (unlinked while still locked; a waiter that then
  holds a lock on the removed file sees that and retries, so two writers never both hold it).
* ``replace_dir``: a complete new directory swapped with the old one in one step (Linux
  ``renameat2(RENAME_EXCHANGE)``), so the target name always holds the old or the new directory;
  where the exchange is not available, two renames, with the old one restored by the next write if
  a crash fell between them.
* ``commit_files``: a set of files (a DataLogger save, a pattern) renamed into place and the old
  set's members the new one lacks removed, through a journal ``.<base>.commit`` written before the
  first rename; whoever finds a journal (the next write, or a reader, ``roll_forward``) completes it,
  so a crash at any moment leaves the old set or, once the journal exists, the new set complete.

Guarantees are for a process that dies (kill -9, an exception); data is not fsync'ed, so a power
cut may lose the last write (the old output then stays only if the file system kept it).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import fcntl
import json
import os
import shutil
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

#: seconds a second writer waits for the first before it is refused
LOCK_WAIT_S = 30.0
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


class OutputBusy(OSError):
    """Another process holds the target's lock."""


@contextmanager
def target_lock(target: Path, *, wait_s: float | None = None) -> Iterator[Path]:
    """Hold ``.<target name>.lock`` beside ``target`` for the duration of a write.

    Raises:
        OutputBusy: another writer kept it for ``wait_s`` seconds (default ``LOCK_WAIT_S``).
    """
    wait_s = LOCK_WAIT_S if wait_s is None else wait_s
    lock = target.with_name(f".{target.name}.lock")
    deadline = time.monotonic() + wait_s
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if time.monotonic() > deadline:
                raise OutputBusy(
                    f"another process is writing {target} (it holds {lock}); waited {wait_s:g} s"
                ) from None
            time.sleep(0.05)
            continue
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed it before we got it: take the new one
    try:
        yield lock
    finally:
        try:
            os.unlink(lock)
        finally:
            os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step; False where the system cannot."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def leftovers(target: Path) -> list[Path]:
    """Temporary and previous copies an interrupted write of ``target`` may have left beside it."""
    d = target.parent
    if not d.is_dir():
        return []
    pre = f".{target.name}."
    return sorted(
        p
        for p in d.iterdir()
        if p.name.startswith(pre) and (".tmp" in p.name[len(pre) - 1 :] or p.name[len(pre) :].startswith("old-"))
    )


def clean_leftovers(target: Path) -> None:
    """Under the target's lock: put back a previous directory a crash left aside (when the target is
    missing), then remove every other leftover of an earlier write."""
    left = leftovers(target)
    olds = [p for p in left if p.name.startswith(f".{target.name}.old-") and p.is_dir()]
    if not target.exists() and olds:
        os.replace(olds[-1], target)
        left.remove(olds[-1])
    for p in left:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)


def replace_dir(tmp: Path, dest: Path) -> None:
    """Put the complete directory ``tmp`` at ``dest`` (replacing what was there) in one step."""
    if not dest.exists():
        os.replace(tmp, dest)
        return
    if _exchange(tmp, dest):
        shutil.rmtree(tmp, ignore_errors=True)  # now the old directory
        return
    old = dest.with_name(f".{dest.name}.old-{os.getpid()}")
    os.replace(dest, old)
    os.replace(tmp, dest)  # a crash between the two: clean_leftovers puts `old` back
    shutil.rmtree(old, ignore_errors=True)


def journal_path(base: Path) -> Path:
    """The commit journal of the file set ``base.*``."""
    return base.with_name(f".{base.name}.commit")


def commit_files(base: Path, renames: Sequence[tuple[Path, Path]], remove: Sequence[Path]) -> None:
    """Rename every (temporary, final) pair and remove ``remove``, as one step (see the module)."""
    journal = journal_path(base)
    body = json.dumps({"renames": [[str(a), str(b)] for a, b in renames], "remove": [str(p) for p in remove]})
    tmp = journal.with_name(journal.name + f".tmp{os.getpid()}")
    tmp.write_text(body, encoding="utf-8")
    os.replace(tmp, journal)  # from here on the new set is what the target holds
    roll_forward(base)


def roll_forward(base: Path) -> bool:
    """Complete an interrupted ``commit_files`` of ``base`` (a no-op without a journal); True when
    there was one."""
    journal = journal_path(base)
    try:
        data = json.loads(journal.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return False
    for a, b in data["renames"]:
        if os.path.lexists(a):
            os.replace(a, b)
    for p in data["remove"]:
        Path(p).unlink(missing_ok=True)
    journal.unlink(missing_ok=True)
    return True
